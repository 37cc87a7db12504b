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

"""Fractional damper limits (alpha -> 1 viscous, alpha -> 0 spring) and energy per cycle."""

from dataclasses import replace
import math

import numpy as np
import pytest

from ved_bridge_sim.physics import fractional as fr
from ved_bridge_sim.physics import fractional_eq3 as fr_eq3
from ved_bridge_sim.physics.dampers import Eq3Coefficients, VedMaterial
from ved_bridge_sim.physics.modal import ModalModel, ModalSystem, state_space_eigen
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import batch_peaks
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S

SPEEDS_M_PER_S = np.array([250.0, 286.5, 330.0]) / KMH_PER_M_PER_S


def _with_order(alpha):
    scenario = paper_scenario('paper_bridge_1', convention='consistent')
    material = scenario.retrofit.material
    retrofit = replace(scenario.retrofit, material=VedMaterial(
        material.storage_modulus_pa, material.loss_factor, alpha))
    return fr.fractional_system(replace(scenario, retrofit=retrofit))


def _peaks(system):
    p = batch_peaks(system, [hslm_a('HSLM-A8')], SPEEDS_M_PER_S)
    return p.peak_acceleration_m_per_s2[0], p.peak_displacement_m[0]


def test_alpha_to_one_is_a_viscous_damper():
    system = _with_order(0.9999)
    # D^1 q = q': the damper is the dashpot F_c (Eq 11 limit)
    viscous = ModalSystem(system.bridge, 1, system.mass_kg,
                          system.damping_n_s_per_m + system.fractional_n_per_m,
                          system.stiffness_n_per_m)
    for frac, visc in zip(_peaks(system), _peaks(viscous)):
        np.testing.assert_allclose(frac, visc, rtol=5e-4)


def test_alpha_to_zero_is_a_spring():
    system = _with_order(1e-4)
    # D^0 q = q: the damper is the spring F_c
    spring = ModalSystem(system.bridge, 1, system.mass_kg, system.damping_n_s_per_m,
                         system.stiffness_n_per_m + system.fractional_n_per_m)
    for frac, elastic in zip(_peaks(system), _peaks(spring)):
        np.testing.assert_allclose(frac, elastic, rtol=5e-4)


def test_energy_per_cycle_matches_the_loss_modulus():
    g_e, eta, alpha, omega, e0 = 2.152e6, 1.14, 0.6, 20.0, 0.05
    constant = Eq3Coefficients(g_e, 0.0, 0.0, 0.0, 20.0)    # mu = 0: G_E = A0 throughout
    period = 2.0 * math.pi / omega
    step = period / 400.0
    t = np.arange(int(30 * 400) + 1) * step
    history = fr_eq3.material_history(constant, eta, alpha, e0 * np.sin(omega * t), step, 20.0)
    last = history.energy_j_per_m3[-1] - history.energy_j_per_m3[-401]
    # one cycle of eps = e0 sin(w t) dissipates pi G'' e0^2, G'' = eta G_E w^a sin(a pi / 2)
    expected = math.pi * fr_eq3.loss_modulus_pa(g_e, eta, alpha, omega) * e0 ** 2
    assert expected == pytest.approx(math.pi * eta * g_e * 20.0 ** 0.6 * 0.8090169943749475
                                     * 0.0025, rel=1e-12)
    assert last == pytest.approx(expected, rel=1e-3)


def test_loss_part_of_the_time_domain_operator():
    kernel = fr.fit_kernel(0.6, 1.0 / 60.0, 200.0)
    for omega in (1.0, 20.0, 80.0):
        # Im (i w)^a = w^a sin(a pi / 2): the dissipative part the Eq 8 dashpot matches
        assert kernel.operator(1j * omega).imag == pytest.approx(
            omega ** 0.6 * math.sin(0.3 * math.pi), rel=1e-5)


def test_both_systems_are_modal_models_with_one_eigen():
    scenario = paper_scenario('paper_bridge_1', convention='consistent')
    linear, fractional = scenario.modal_system(), fr.fractional_system(scenario)
    for system in (linear, fractional):
        assert isinstance(system, ModalModel)
        lam, vec, inv_b = system.eigen()
        a, b = system.state_matrices()
        # the diagonalisation A V = V Lambda, and V (V^-1 B) = B
        np.testing.assert_allclose(a @ vec, vec * lam, atol=1e-9 * np.abs(a).max())
        np.testing.assert_allclose(vec @ inv_b, b, atol=1e-9 * np.abs(b).max())
        assert system.eigen()[0] is lam  # cached
        fresh = state_space_eigen(system.state_matrices, {})
        np.testing.assert_array_equal(fresh[0], lam)
    assert fractional.eigen()[0].size > 2 * fractional.n_modes == linear.eigen()[0].size
