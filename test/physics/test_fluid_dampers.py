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

"""Fluid viscous dampers: linear against solve_ivp and the VED dashpot; nonlinear at alpha = 1."""

from dataclasses import replace
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ved_bridge_sim.physics.bridge import PAPER_BRIDGE_1
from ved_bridge_sim.physics.fluid_dampers import (add_fluid_dampers, fluid_damper_peaks,
                                                  FluidViscousDampers,
                                                  nonlinear_fluid_passage,
                                                  symmetric_fluid_dampers)
from ved_bridge_sim.physics.modal import build_modal_system, ModalSystem
from ved_bridge_sim.physics.scenario import (load_scenario, paper_scenario, Scenario,
                                             scenario_from_mapping)
from ved_bridge_sim.physics.solver import batch_peaks, passage_peaks, time_history
from ved_bridge_sim.physics.streaming import make_streaming_engine
from ved_bridge_sim.physics.tmd import TmdModalSystem, TunedMassDamper
from ved_bridge_sim.physics.trains import hslm_a, Train

ROOT = Path(__file__).resolve().parents[2]
SPAN = PAPER_BRIDGE_1.span_m
OMEGA_1 = PAPER_BRIDGE_1.circular_frequency_rad_per_s(1)
# the paper's bridge 1 mounts (Table 3): x = 2.4 m, theta = 1.05 rad, e = 1.5 m
X, THETA, ECC = 2.4, 1.05, 1.5
SHORT_TRAIN = Train('four_axles', [0.0, 3.0, 18.0, 21.0], [1.7e5, 1.7e5, 1.6e5, 1.6e5])


def _participation(n_modes):
    """Eq 5d written here: phi_i = (i pi e / L) cos(theta) cos(i pi x / L) + sin(theta) sin(.)."""
    rows = []
    for x, theta in [(X, THETA)] * 2 + [(SPAN - X, math.pi - THETA)] * 2:
        i = np.arange(1, n_modes + 1)
        rows.append(i * math.pi * ECC / SPAN * math.cos(theta) * np.cos(i * math.pi * x / SPAN)
                    + math.sin(theta) * np.sin(i * math.pi * x / SPAN))
    return np.array(rows)


def _integrated(n_modes, c, alpha, speed, times):
    """M q'' + C q' + K q + P^T c |P q'|^alpha sign(P q') = F, DOP853 between axle events."""
    modes = np.arange(1, n_modes + 1)
    mass = 0.5 * PAPER_BRIDGE_1.mass_per_length_kg_per_m * SPAN
    omega = modes**2 * OMEGA_1
    xi = PAPER_BRIDGE_1.damping_ratio
    p = _participation(n_modes)
    x_k, p_k = SHORT_TRAIN.axle_offsets_m, SHORT_TRAIN.axle_loads_n
    n = n_modes

    def rhs(t, y):
        q, qd = y[:n], y[n:]
        x = speed * t - x_k
        on = (x > 0.0) & (x < SPAN)
        force = (p_k[on, None] * np.sin(modes[None, :] * math.pi * x[on, None] / SPAN)).sum(0)
        v = p @ qd
        damper = c * np.abs(v) ** alpha * np.sign(v)
        qdd = (force - 2 * xi * omega * mass * qd - omega**2 * mass * q - p.T @ damper) / mass
        return np.concatenate([qd, qdd])

    events = np.unique(np.concatenate([x_k, x_k + SPAN]) / speed)
    bounds = np.concatenate([[0.0], events, [times[-1]]])
    y = np.zeros(2 * n)
    out = np.zeros((2 * n, times.size))
    acc = np.zeros(times.size)
    mid = np.sin(modes * math.pi / 2)
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b <= a:
            continue
        sol = solve_ivp(rhs, (a, b), y, method='DOP853', rtol=1e-12, atol=1e-16,
                        dense_output=True)
        inside = (times >= a) & (times <= b)
        out[:, inside] = sol.sol(times[inside])
        acc[inside] = [mid @ rhs(t, out[:, k])[n:]
                       for k, t in zip(np.flatnonzero(inside), times[inside])]
        y = sol.y[:, -1]
    return mid @ out[:n], acc, p @ out[:n], c * (p @ out[n:])


@pytest.mark.parametrize('n_modes', [1, 3])
@pytest.mark.slow
def test_linear_fluid_dampers_match_solve_ivp(n_modes):
    c, speed = 2.0e6, 80.0
    dampers = symmetric_fluid_dampers(c, 4, X, THETA, ECC, SPAN)
    system = add_fluid_dampers(build_modal_system(PAPER_BRIDGE_1, n_modes=n_modes), dampers)
    times = np.linspace(0.0, 1.6, 3201)
    disp, acc, strokes, forces = _integrated(n_modes, c, 1.0, speed, times)
    exact = time_history(system, SHORT_TRAIN, speed, times)
    for ours, theirs in ((exact.displacement_m, disp), (exact.acceleration_m_per_s2, acc)):
        assert np.max(np.abs(ours - theirs)) <= 1e-10 * np.max(np.abs(theirs))
    # exact device peaks over the passage bound the integrated samples, and are reached
    stroke, force = fluid_damper_peaks(system, dampers, SHORT_TRAIN, speed)
    dense = np.linspace(0.0, 1.6, 16001)
    _, _, strokes, forces = _integrated(n_modes, c, 1.0, speed, dense)
    for peak, values in ((stroke.peak, strokes), (force.peak, forces)):
        assert np.abs(values).max() <= peak * (1.0 + 1e-9)
        assert np.abs(values).max() >= peak * (1.0 - 1e-4)


def test_added_damping_ratio_is_eq_10_with_the_fluid_coefficient():
    c = 2.0e6
    system = add_fluid_dampers(build_modal_system(PAPER_BRIDGE_1),
                               symmetric_fluid_dampers(c, 4, X, THETA, ECC, SPAN))
    p = _participation(1)
    expected = c * float(p[:, 0] @ p[:, 0]) / (2 * PAPER_BRIDGE_1.modal_mass_kg * OMEGA_1)
    assert system.added_damping_ratio == pytest.approx(expected, rel=1e-13)
    assert system.total_damping_ratio == pytest.approx(0.01 + expected, rel=1e-13)


@pytest.mark.parametrize('n_modes', [1, 3])
def test_linear_fluid_dampers_equal_the_ved_dashpot_when_the_coefficients_agree(n_modes):
    veds = paper_scenario('paper_bridge_1', True, 'paper', n_modes=n_modes).modal_system()
    material = veds.retrofit.material
    alpha = material.fractional_order
    # Eq 5e, 8 by hand: c_eq = (eta G_E A / h) omega_b^(alpha - 1) sin(alpha pi / 2), times
    # the paper calibration's scale (the paper's tables leave the damper stiffness out)
    c_eq = (material.loss_factor * material.storage_modulus_pa * veds.retrofit.shear_area_m2
            / veds.retrofit.shear_thickness_m * OMEGA_1 ** (alpha - 1.0)
            * math.sin(alpha * math.pi / 2.0)) * veds.damping_scale
    fluid = add_fluid_dampers(build_modal_system(PAPER_BRIDGE_1, n_modes=n_modes),
                              symmetric_fluid_dampers(c_eq, 4, X, THETA, ECC, SPAN))
    np.testing.assert_allclose(fluid.damping_n_s_per_m, veds.damping_n_s_per_m, rtol=1e-12,
                               atol=1e-9 * veds.damping_n_s_per_m.max())
    assert fluid.total_damping_ratio == pytest.approx(veds.total_damping_ratio, rel=1e-12)
    trains, speeds = [hslm_a('HSLM-A1'), hslm_a('HSLM-A8')], np.array([250.0, 286.5]) / 3.6
    a, b = batch_peaks(fluid, trains, speeds), batch_peaks(veds, trains, speeds)
    np.testing.assert_allclose(a.peak_acceleration_m_per_s2, b.peak_acceleration_m_per_s2,
                               rtol=1e-10)


@pytest.mark.parametrize('n_modes', [1, 2])
def test_nonlinear_passage_at_alpha_one_is_the_exact_linear_solution(n_modes):
    bare = build_modal_system(PAPER_BRIDGE_1, n_modes=n_modes)
    dampers = symmetric_fluid_dampers(2.0e6, 4, X, THETA, ECC, SPAN)
    train, speed = hslm_a('HSLM-A8'), 286.5 / 3.6
    integrated = nonlinear_fluid_passage(bare, dampers, train, speed)
    linear = add_fluid_dampers(bare, dampers)
    exact = passage_peaks(linear, train, speed)
    ours = integrated.peaks
    assert ours.peak_acceleration_m_per_s2 == pytest.approx(exact.peak_acceleration_m_per_s2,
                                                            rel=1e-8)
    assert ours.peak_displacement_m == pytest.approx(exact.peak_displacement_m, rel=1e-8)
    assert ours.time_of_peak_acceleration_s == pytest.approx(
        exact.time_of_peak_acceleration_s, abs=1e-6)
    history = time_history(linear, train, speed, integrated.time_s)
    scale = np.abs(history.acceleration_m_per_s2).max()
    assert np.max(np.abs(integrated.acceleration_m_per_s2 - history.acceleration_m_per_s2)) \
        <= 1e-8 * scale
    stroke, force = fluid_damper_peaks(linear, dampers, train, speed)
    assert integrated.peak_damper_stroke_m == pytest.approx(stroke.peak, rel=1e-8)
    assert integrated.peak_damper_force_n == pytest.approx(force.peak, rel=1e-8)


def test_nonlinear_passage_converges_and_matches_an_independent_integration():
    c, alpha, speed = 3.0e5, 0.5, 80.0
    dampers = symmetric_fluid_dampers(c, 4, X, THETA, ECC, SPAN, velocity_exponent=alpha)
    bare = build_modal_system(PAPER_BRIDGE_1)
    fine = nonlinear_fluid_passage(bare, dampers, SHORT_TRAIN, speed, rtol=1e-11)
    coarse = nonlinear_fluid_passage(bare, dampers, SHORT_TRAIN, speed, rtol=1e-8)
    assert coarse.peaks.peak_acceleration_m_per_s2 == pytest.approx(
        fine.peaks.peak_acceleration_m_per_s2, rel=1e-6)
    times = fine.time_s[fine.time_s <= 1.6]
    disp, acc, _, _ = _integrated(1, c, alpha, speed, times)
    assert np.max(np.abs(fine.acceleration_m_per_s2[:times.size] - acc)) <= \
        1e-7 * np.abs(acc).max()
    # softer than linear at small velocities: a different response, not the linear one
    linear = passage_peaks(add_fluid_dampers(bare, replace(dampers, velocity_exponent=1.0)),
                           SHORT_TRAIN, speed)
    assert abs(fine.peaks.peak_acceleration_m_per_s2 / linear.peak_acceleration_m_per_s2
               - 1.0) > 1e-3


def test_nonlinear_dampers_have_no_modal_model():
    dampers = symmetric_fluid_dampers(2.0e6, 4, X, THETA, ECC, SPAN, velocity_exponent=0.5)
    with pytest.raises(ValueError, match='velocity_exponent 0.5 < 1 is nonlinear'):
        add_fluid_dampers(build_modal_system(PAPER_BRIDGE_1), dampers)
    scenario = Scenario(PAPER_BRIDGE_1, fluid_dampers=dampers)
    with pytest.raises(ValueError, match='nonlinear_fluid_passage'):
        scenario.solver_system()
    with pytest.raises(ValueError, match='nonlinear'):
        make_streaming_engine(scenario)
    with pytest.raises(ValueError, match='point loads'):
        nonlinear_fluid_passage(build_modal_system(PAPER_BRIDGE_1), dampers,
                                replace(SHORT_TRAIN, patch_length_m=0.6), 80.0)


# ------------------------------------------------------------------------------- scenarios

def test_the_fluid_example_scenario_is_the_deck_with_c_p_t_p():
    scenario = load_scenario(ROOT / 'config' / 'bridge_1_fluid.yaml')
    system = scenario.solver_system()
    assert isinstance(system, ModalSystem)
    expected = add_fluid_dampers(build_modal_system(PAPER_BRIDGE_1),
                                 symmetric_fluid_dampers(2.0e6, 4, X, THETA, ECC, SPAN))
    np.testing.assert_array_equal(system.damping_n_s_per_m, expected.damping_n_s_per_m)
    engine = make_streaming_engine(scenario)
    train, speed = hslm_a('HSLM-A8'), 286.5 / 3.6
    for offset, load in zip(train.axle_offsets_m, train.axle_loads_n):
        engine.add_axle(offset / speed, float(load), speed)
    times = np.linspace(0.0, 8.0, 21)
    streamed = np.array([engine.evaluate(t)[2] for t in times])
    exact = time_history(expected, train, speed, times).acceleration_m_per_s2
    np.testing.assert_allclose(streamed, exact, atol=1e-9 * np.abs(exact).max())
    assert scenario.without_dampers().fluid_dampers is None


FLUID = {'n_dampers': 4, 'position_m': X, 'inclination_rad': THETA, 'eccentricity_m': ECC,
         'damping_coefficient_n_s_per_m': 2.0e6}


def test_an_imposed_total_damping_counts_the_fluid_dampers_share():
    data = {'bridge': 'paper_bridge_1', 'dampers': 'paper', 'fluid_dampers': FLUID,
            'solver': {'imposed_total_damping_ratio': 0.09}}
    system = scenario_from_mapping(data, 'my.yaml').modal_system()
    assert system.total_damping_ratio == pytest.approx(0.09, rel=1e-12)
    c11 = system.damping_n_s_per_m[0, 0]
    assert c11 / (2 * PAPER_BRIDGE_1.modal_mass_kg * OMEGA_1) == pytest.approx(0.09, rel=1e-12)
    too_low = {**data, 'solver': {'imposed_total_damping_ratio': 0.02}}
    with pytest.raises(ValueError, match="fluid dampers' "):
        scenario_from_mapping(too_low, 'my.yaml').modal_system()


def test_veds_fluid_dampers_and_a_tmd_together():
    data = {'bridge': 'paper_bridge_1', 'dampers': 'paper', 'fluid_dampers': FLUID,
            'tmd': {'station_m': 15.0, 'mass_ratio': 0.01}, 'solver': {'convention': 'paper'}}
    system = scenario_from_mapping(data, 'my.yaml').modal_system()
    assert isinstance(system, TmdModalSystem)
    veds = paper_scenario('paper_bridge_1', True, 'paper',
                          include_damper_stiffness=True).modal_system()
    fluid = add_fluid_dampers(veds, symmetric_fluid_dampers(2.0e6, 4, X, THETA, ECC, SPAN))
    np.testing.assert_allclose(system.host.damping_n_s_per_m, fluid.damping_n_s_per_m,
                               rtol=1e-13)
    assert system.tmd == TunedMassDamper(15.0, mass_ratio=0.01)


@pytest.mark.parametrize('change, words', [
    ({'velocity_exponent': 1.5}, ['fluid_dampers.velocity_exponent', '(0, 1]', '1.5']),
    ({'n_dampers': 3}, ['fluid_dampers.n_dampers', 'multiple of 4', '3']),
    ({'n_dampers': 4.0}, ['fluid_dampers.n_dampers must be an integer', '4.0']),
    ({'damping_coefficient_n_s_per_m': -1.0}, ['fluid_dampers.damping_coefficient_n_s_per_m',
                                               '-1.0']),
    ({'damping_coefficient_n_s_per_m': None}, ['fluid_dampers.damping_coefficient_n_s_per_m',
                                               'finite number']),
    ({'position_m': 20.0}, ['fluid_dampers.position_m', '20.0']),
    ({'inclination_rad': 0.1}, ['fluid_dampers.inclination_rad', '0.1']),
    ({'damping_coeficient_n_s_per_m': 1.0}, ["unknown key 'fluid_dampers.damping_coeficient",
                                             "did you mean 'damping_coefficient_n_s_per_m'"]),
])
def test_scenario_fluid_damper_errors_name_the_field_and_value(change, words):
    spec = {**FLUID, **change}
    with pytest.raises(ValueError) as error:
        scenario_from_mapping({'bridge': 'paper_bridge_1', 'fluid_dampers': spec}, 'my.yaml')
    message = str(error.value)
    assert message.startswith('my.yaml: ') and '\n' not in message
    for word in words:
        assert word in message, (word, message)


def test_missing_fluid_damper_keys_and_bad_combinations_are_refused():
    spec = {k: v for k, v in FLUID.items() if k != 'eccentricity_m'}
    with pytest.raises(ValueError, match='fluid_dampers.eccentricity_m is missing'):
        scenario_from_mapping({'bridge': 'paper_bridge_1', 'fluid_dampers': spec}, 'my.yaml')
    with pytest.raises(ValueError, match='fluid_dampers needs solver.model linearised'):
        scenario_from_mapping({'bridge': 'paper_bridge_1', 'dampers': 'paper',
                               'fluid_dampers': FLUID, 'solver': {'model': 'fractional'}},
                              'my.yaml')
    with pytest.raises(ValueError, match='velocity_exponent must be 1 with a vehicle'):
        scenario_from_mapping({'bridge': 'paper_bridge_1', 'vehicle': {'model': 'ice3'},
                               'fluid_dampers': {**FLUID, 'velocity_exponent': 0.5}},
                              'my.yaml')
    linear_with_vehicle = scenario_from_mapping(
        {'bridge': 'paper_bridge_1', 'vehicle': {'model': 'ice3'}, 'fluid_dampers': FLUID},
        'my.yaml')
    assert isinstance(linear_with_vehicle.modal_system(), ModalSystem)


@pytest.mark.parametrize('kwargs, words', [
    ({'damping_coefficient_n_s_per_m': 0.0}, ['damping_coefficient_n_s_per_m', '0.0']),
    ({'eccentricity_m': -0.1}, ['eccentricity_m', '-0.1']),
    ({'velocity_exponent': 0.0}, ['velocity_exponent', '0.0']),
    ({'mounts': ()}, ['at least one mount']),
])
def test_the_record_refuses_bad_values_naming_them(kwargs, words):
    base = {'damping_coefficient_n_s_per_m': 1e6, 'eccentricity_m': 1.0,
            'mounts': symmetric_fluid_dampers(1e6, 4, X, THETA, ECC, SPAN).mounts}
    with pytest.raises(ValueError) as error:
        FluidViscousDampers(**{**base, **kwargs})
    for word in words:
        assert word in str(error.value)
