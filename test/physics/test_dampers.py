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

"""VED material, geometry (Eq 5d), linearisation (Eq 8-10) and the modal assembly (Eq 4)."""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics.bridge import PAPER_BRIDGE_1, PAPER_BRIDGE_2
from ved_bridge_sim.physics.dampers import (Eq3Coefficients, equivalent_storage_stiffness,
                                            equivalent_viscous_coefficient, modal_participation,
                                            participation_matrix, symmetric_retrofit, VedMaterial)
from ved_bridge_sim.physics.modal import build_modal_system, Linearisation
from ved_bridge_sim.physics.scenario import paper_retrofit, paper_scenario, scenario_from_mapping

MATERIAL = VedMaterial(2.152e6, 1.14, 0.6)


def test_eq5d_by_hand():
    # bridge 1, Table 3: e = 1.5 m, x = 2.4 m, theta = 1.05 rad, L = 30 m
    k = math.pi / 30.0
    by_hand = k * 1.5 * math.cos(1.05) * math.cos(k * 2.4) + math.sin(1.05) * math.sin(k * 2.4)
    assert modal_participation(1, 2.4, 1.05, 1.5, 30.0) == pytest.approx(by_hand, rel=1e-15)
    assert by_hand == pytest.approx(0.2914, abs=1e-4)
    # a vertical damper at mid-span without eccentricity follows the deflection exactly
    assert modal_participation(1, 15.0, math.pi / 2, 0.0, 30.0) == pytest.approx(1.0)
    # a horizontal damper at the support only sees the rotation times the eccentricity
    assert modal_participation(2, 0.0, 0.0, 1.5, 30.0) == pytest.approx(2 * math.pi * 1.5 / 30)


def test_mirrored_dampers_share_phi_1_and_cancel_mode_2():
    retrofit = symmetric_retrofit(MATERIAL, 4, 2.4, 1.05, 0.12, 0.025, 1.5, 30.0)
    p = participation_matrix(retrofit, 30.0, 3)
    assert np.allclose(p[:, 0], p[0, 0])            # every damper: the same phi_1
    ptp = p.T @ p
    assert ptp[0, 1] == pytest.approx(0.0, abs=1e-15)   # symmetric layout: no 1-2 coupling
    assert ptp[0, 2] != 0.0                              # but modes 1 and 3 couple


def test_eq8_two_forms_and_energy_per_cycle():
    alpha, c, omega = 0.6, 11.8e6, 20.0
    ceq = equivalent_viscous_coefficient(c, alpha, omega)
    # Eq 8: (C / 2) Omega^(alpha - 1) sin((1 - alpha) pi) / sin((1 - alpha) pi / 2)
    printed = c / 2 * omega ** (alpha - 1) * math.sin((1 - alpha) * math.pi) / math.sin(
        (1 - alpha) * math.pi / 2)
    assert ceq == pytest.approx(printed, rel=1e-14)
    # energy dissipated in a cycle x = X sin(Omega t) by c D^alpha: pi X^2 Im(c (i Omega)^alpha),
    # by the dashpot: pi C_eq Omega X^2; the storage part is the real part of c (i Omega)^alpha
    complex_stiffness = c * (1j * omega) ** alpha
    assert math.pi * complex_stiffness.imag == pytest.approx(math.pi * ceq * omega, rel=1e-13)
    assert complex_stiffness.real == pytest.approx(
        equivalent_storage_stiffness(c, alpha, omega), rel=1e-13)


def test_loss_modulus_eta_ge_and_paper_value():
    # G_C = eta G_E gives 2.453 and 2.561 MPa; the paper prints a single 2.444 MPa
    gc_1 = paper_retrofit('paper_bridge_1').material.loss_modulus
    gc_2 = paper_retrofit('paper_bridge_2').material.loss_modulus
    assert gc_1 == pytest.approx(2.453e6, rel=2e-4)
    assert gc_2 == pytest.approx(2.561e6, rel=2e-4)
    assert VedMaterial(2.152e6, 1.14, 0.6, loss_modulus_pa=2.444e6).loss_modulus == 2.444e6


def test_consistent_reading_total_damping_and_frequency_shift():
    # consistent reading: about 7.5 % (bridge 1) and 8.7 % (bridge 2, G_C = eta G_E)
    s1 = paper_scenario('paper_bridge_1', True, 'consistent').modal_system()
    s2 = paper_scenario('paper_bridge_2', True, 'consistent').modal_system()
    assert s1.total_damping_ratio == pytest.approx(0.0751, abs=2e-4)
    assert s2.total_damping_ratio == pytest.approx(0.0874, abs=2e-4)
    # by hand for bridge 1: C_eq = (G_C A / h) 4 phi^2 20^-0.4 sin(0.3 pi), xi = C_eq / (2 M w)
    phi = modal_participation(1, 2.4, 1.05, 1.5, 30.0)
    ceq = 1.14 * 2.152e6 * 0.12 / 0.025 * 4 * phi**2 * 20.0**-0.4 * math.sin(0.3 * math.pi)
    assert s1.added_damping_ratio == pytest.approx(ceq / (2 * 375000.0 * 20.0), rel=1e-12)
    # with k_D = G_E A / h the resonance of A8 moves from 286.5 to 289.8 km/h (paper 3.4)
    stiff = build_modal_system(PAPER_BRIDGE_1, paper_retrofit('paper_bridge_1'),
                               Linearisation(include_damper_stiffness=True))
    assert stiff.first_frequency_hz * 25.0 * 3.6 == pytest.approx(289.8, abs=0.05)
    assert s1.first_frequency_hz * 25.0 * 3.6 == pytest.approx(286.48, abs=0.01)


def test_paper_calibration_imposes_xi_t_and_scales_with_area():
    s1 = paper_scenario('paper_bridge_1', True, 'paper').modal_system()
    assert s1.total_damping_ratio == pytest.approx(0.0386, abs=1e-12)
    s2 = paper_scenario('paper_bridge_2', True, 'paper').modal_system()
    assert s2.total_damping_ratio == pytest.approx(0.0389, abs=1e-12)
    # the same scale applies to another layout: the added damping is linear in N_d A
    half = paper_scenario('paper_bridge_1', True, 'paper', shear_area_m2=0.06).modal_system()
    assert half.added_damping_ratio == pytest.approx(s1.added_damping_ratio / 2, rel=1e-12)
    eight = paper_scenario('paper_bridge_1', True, 'paper', n_dampers=8).modal_system()
    assert eight.added_damping_ratio == pytest.approx(2 * s1.added_damping_ratio, rel=1e-12)


def test_printed_reading_is_omega_b_times_smaller():
    consistent = paper_scenario('paper_bridge_2', True, 'consistent').modal_system()
    printed = paper_scenario('paper_bridge_2', True, 'printed').modal_system()
    assert printed.added_damping_ratio == pytest.approx(consistent.added_damping_ratio / 80.42)


def test_coupled_modal_matrices_are_symmetric_and_stable():
    system = build_modal_system(PAPER_BRIDGE_2, paper_retrofit('paper_bridge_2'), n_modes=3)
    assert np.allclose(system.damping_n_s_per_m, system.damping_n_s_per_m.T)
    assert np.allclose(system.stiffness_n_per_m, system.stiffness_n_per_m.T)
    lam = system.eigen()[0]
    assert np.all(lam.real < 0.0)


def test_eq3_law_by_hand():
    coefficients = Eq3Coefficients(a0_pa=1.0e6, mu=2.0, beta_m3_per_j=1e-5, nu_j_per_m3_k=1e4,
                                   reference_temperature_c=20.0)
    # G_E = A0 {1 + mu exp(-beta [W + nu (T - T0)])}
    expected = 1.0e6 * (1 + 2.0 * math.exp(-1e-5 * (5e4 + 1e4 * 10.0)))
    assert coefficients.storage_modulus_pa(5e4, 30.0) == pytest.approx(expected, rel=1e-14)
    material = coefficients.material(1.2, 0.6, 5e4, 30.0)
    assert material.loss_modulus == pytest.approx(1.2 * expected)


@pytest.mark.parametrize('kwargs, message', [
    ({'fractional_order': 1.0}, 'alpha'), ({'fractional_order': 0.0}, 'alpha'),
    ({'storage_modulus_pa': -1.0}, 'storage_modulus_pa'), ({'loss_factor': float('nan')},
                                                           'loss_factor'),
])
def test_material_validation(kwargs, message):
    values = {'storage_modulus_pa': 2e6, 'loss_factor': 1.1, 'fractional_order': 0.6}
    values.update(kwargs)
    with pytest.raises(ValueError, match=message):
        VedMaterial(**values)


@pytest.mark.parametrize('n, x, theta, message', [
    (3, 2.4, 1.05, 'multiple of 4'), (0, 2.4, 1.05, 'multiple of 4'),
    (4, 2.4, 0.5, 'inclination_rad'), (4, 2.4, 1.7, 'inclination_rad'),
    (4, -1.0, 1.05, 'position_m'), (4, 16.0, 1.05, 'position_m'),
])
def test_layout_validation(n, x, theta, message):
    with pytest.raises(ValueError, match=message):
        symmetric_retrofit(MATERIAL, n, x, theta, 0.12, 0.025, 1.5, 30.0)


def test_scenario_mapping_errors_name_the_field():
    with pytest.raises(ValueError, match='bridge.span_m must be a finite number'):
        scenario_from_mapping({'bridge': {'preset': 'paper_bridge_1', 'span_m': 'long'}})
    with pytest.raises(ValueError, match='bridge.damping_ratio is missing'):
        scenario_from_mapping({'bridge': {'span_m': 10.0, 'bending_stiffness_n_m2': 1e9,
                                          'mass_per_length_kg_per_m': 1e4}})
    with pytest.raises(ValueError, match='dampers.position_m is missing'):
        scenario_from_mapping({'bridge': 'paper_bridge_1', 'dampers': {'n_dampers': 4}})
    with pytest.raises(ValueError, match='n_modes'):
        scenario_from_mapping({'bridge': 'paper_bridge_1', 'solver': {'n_modes': 0}})
    paper = scenario_from_mapping({'bridge': 'paper_bridge_2', 'dampers': 'paper',
                                   'solver': {'convention': 'paper', 'n_modes': 'eurocode',
                                              'include_damper_stiffness': False}})
    assert paper.n_modes == 3 and paper.retrofit.n_dampers == 4
    assert paper.modal_system().total_damping_ratio == pytest.approx(0.0389)
    assert PAPER_BRIDGE_2.span_m == paper.bridge.span_m
