# Copyright 2026 ved_bridge_sim developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Eq 3: VED moduli following the dissipated energy and the temperature."""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics import fractional as fr
from ved_bridge_sim.physics import fractional_eq3 as fr_eq3
from ved_bridge_sim.physics.dampers import Eq3Coefficients
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S

# Hand case (numbers for the arithmetic only, not a material):
# A0 = 1 MPa, mu = 1, beta = 1e-6 m^3/J, nu = 1e4 J/(m^3 K), T0 = 20 C.
HAND = Eq3Coefficients(1e6, 1.0, 1e-6, 1e4, 20.0)


def test_eq3_law_by_hand():
    # W = 0, T = 40 C: G_E = 1e6 (1 + exp(-1e-6 (0 + 1e4 * 20))) = 1e6 (1 + e^-0.2)
    assert HAND.storage_modulus_pa(0.0, 40.0) == pytest.approx(1.818730753e6, rel=1e-9)
    # W = 5e5 J/m^3, T = 20 C: G_E = 1e6 (1 + e^-0.5)
    assert HAND.storage_modulus_pa(5e5, 20.0) == pytest.approx(1.606530660e6, rel=1e-9)
    # G_C = eta G_E (Eq 3)
    material = HAND.material(1.14, 0.6, 5e5, 20.0)
    assert material.loss_modulus == pytest.approx(1.14 * 1.606530660e6, rel=1e-9)


def test_material_history_follows_its_energy():
    omega, e0 = 20.0, 0.05
    step = 2.0 * math.pi / omega / 200.0
    t = np.arange(2001) * step
    history = fr_eq3.material_history(HAND, 1.14, 0.6, e0 * np.sin(omega * t), step, 30.0)
    # the modulus of each step is Eq 3 at the energy reached before it
    for i in (1, 500, 2000):
        assert history.storage_modulus_pa[i] == pytest.approx(
            HAND.storage_modulus_pa(history.energy_j_per_m3[i - 1], 30.0), rel=1e-12)
    # energy is dissipated every cycle, so the material softens
    per_cycle = history.energy_j_per_m3[200::200]
    assert np.all(np.diff(per_cycle) > 0.0)
    assert history.storage_modulus_pa[-1] < history.storage_modulus_pa[1]
    # second cycle: W ~ pi G'' e0^2, G'' from Eq 3 at the cycle's mid energy
    mid = HAND.storage_modulus_pa(history.energy_j_per_m3[300], 30.0)
    cycle = math.pi * fr_eq3.loss_modulus_pa(mid, 1.14, 0.6, omega) * e0 ** 2
    assert per_cycle[1] - per_cycle[0] == pytest.approx(cycle, rel=0.01)


def test_constant_moduli_reproduce_the_exact_solver():
    scenario = paper_scenario('paper_bridge_1', convention='consistent')
    system = fr.fractional_system(scenario)
    material = scenario.retrofit.material
    constant = Eq3Coefficients(material.storage_modulus_pa, 0.0, 0.0, 0.0, 20.0)   # mu = 0
    train = hslm_a('HSLM-A8')
    speeds = np.array([286.5, 300.0]) / KMH_PER_M_PER_S
    period = 2.0 * math.pi / system.first_circular_frequency_rad_per_s
    stepped = fr_eq3.state_dependent_history(system, constant, 20.0, train, speeds,
                                             step_s=period / 200.0)
    exact = fr.fractional_batch_peaks(system, [train], speeds)
    np.testing.assert_allclose(stepped.peak_acceleration_m_per_s2,
                               exact.peak_acceleration_m_per_s2[0], rtol=2e-3)
    np.testing.assert_allclose(stepped.peak_displacement_m, exact.peak_displacement_m[0],
                               rtol=2e-3)


def test_state_dependent_moduli_soften_with_energy_and_temperature():
    scenario = paper_scenario('paper_bridge_1', convention='consistent')
    system = fr.fractional_system(scenario)
    train = hslm_a('HSLM-A8')
    speed = [286.5 / KMH_PER_M_PER_S]
    period = 2.0 * math.pi / system.first_circular_frequency_rad_per_s
    warm = fr_eq3.state_dependent_history(system, HAND, 40.0, train, speed, step_s=period / 100.0,
                                          duration_s=4.0)
    # the moduli of each step follow Eq 3 from each damper's own energy
    i = 300
    assert warm.storage_modulus_pa[0, i, 0] == pytest.approx(
        HAND.storage_modulus_pa(warm.energy_j_per_m3[0, i - 1, 0], 40.0), rel=1e-12)
    assert warm.storage_modulus_pa[0, 0, 0] == pytest.approx(1.818730753e6, rel=1e-9)
    assert np.all(np.diff(warm.energy_j_per_m3[0, ::20, 0]) >= -1e-9)
    assert warm.storage_modulus_pa[0, -1, 0] < warm.storage_modulus_pa[0, 0, 0]
    # at T = T0 the same dampers start stiffer: G_E(0, 20 C) = A0 (1 + mu) = 2 MPa
    cold = fr_eq3.state_dependent_history(system, HAND, 20.0, train, speed, step_s=period / 100.0,
                                          duration_s=0.5)
    assert cold.storage_modulus_pa[0, 0, 0] == pytest.approx(2e6, rel=1e-12)


def test_vectorised_law_is_the_core_law():
    energies = np.array([0.0, 1e5, 5e5])
    np.testing.assert_allclose(HAND.storage_modulus_pa(energies, 35.0),
                               [HAND.storage_modulus_pa(w, 35.0) for w in energies], rtol=1e-14)
