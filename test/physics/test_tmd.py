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

"""The tuned mass damper: Den Hartog's optimum, the coupled passage against solve_ivp, limits."""

from dataclasses import replace
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from ved_bridge_sim.physics.bridge import PAPER_BRIDGE_1
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.outputs import output_history, output_peak
from ved_bridge_sim.physics.scenario import (load_scenario, paper_scenario, Scenario,
                                             scenario_from_mapping)
from ved_bridge_sim.physics.solver import batch_peaks, passage_peaks, time_history
from ved_bridge_sim.physics.streaming import make_streaming_engine
from ved_bridge_sim.physics.sweep import envelope
from ved_bridge_sim.physics.tmd import (build_tmd_system, den_hartog_tuning,
                                        midspan_receptance_m_per_n, optimised_tmd_tuning,
                                        tmd_peaks, tmd_time_history, TmdModalSystem,
                                        TunedMassDamper)
from ved_bridge_sim.physics.trains import hslm_a, Train

ROOT = Path(__file__).resolve().parents[2]
UNDAMPED = replace(PAPER_BRIDGE_1, damping_ratio=0.0)
SPAN = PAPER_BRIDGE_1.span_m
OMEGA_1 = PAPER_BRIDGE_1.circular_frequency_rad_per_s(1)
# two bogies of two axles, 80 m/s: a short passage the test integrates itself
SHORT_TRAIN = Train('four_axles', [0.0, 3.0, 18.0, 21.0], [1.7e5, 1.7e5, 1.6e5, 1.6e5])


def _receptance_two_dof(omega, mass, stiffness, tmd_mass, k_t, c_t, phi):
    """
    Solve the two-degree-of-freedom receptance Q / F by hand (2 x 2, Cramer).

    M q'' + K q + phi (k (phi q - u) + c (phi q' - u')) = F, m u'' + k (u - phi q)
    + c (u' - phi q') = 0 at the frequency omega.
    """
    z = k_t + 1j * omega * c_t
    a11 = stiffness - mass * omega**2 + z * phi**2
    a12 = -phi * z
    a22 = k_t - tmd_mass * omega**2 + 1j * omega * c_t
    return a22 / (a11 * a22 - a12 * a12)


@pytest.mark.parametrize('station_m, mu, f, zeta', [
    (15.0, 0.02, 0.98, 0.08), (9.0, 0.05, 0.93, 0.15), (24.0, 0.01, 1.05, 0.02)])
def test_frequency_response_matches_the_two_dof_equations(station_m, mu, f, zeta):
    host = build_modal_system(UNDAMPED)
    system = build_tmd_system(host, TunedMassDamper(station_m, mass_ratio=mu, tuning='given',
                                                    frequency_ratio=f, damping_ratio=zeta))
    mass = UNDAMPED.modal_mass_kg
    m_t = mu * mass
    omega_t = f * OMEGA_1
    phi = math.sin(math.pi * station_m / SPAN)
    omegas = np.linspace(0.5, 1.5, 401) * OMEGA_1
    expected = np.array([_receptance_two_dof(w, mass, mass * OMEGA_1**2, m_t,
                                             m_t * omega_t**2, 2 * zeta * m_t * omega_t, phi)
                         for w in omegas])
    np.testing.assert_allclose(midspan_receptance_m_per_n(system, omegas), expected,
                               rtol=1e-12)


@pytest.mark.parametrize('mu', [0.01, 0.02, 0.05, 0.1])
def test_den_hartog_fixed_points_are_at_sqrt_1_plus_2_over_mu_for_any_damping(mu):
    # Den Hartog 1956 ch. 3: with f = 1 / (1 + mu) the curves of every damping pass through
    # P and Q, g^2 = (1 -+ sqrt(mu / (2 + mu))) / (1 + mu), both at x1 / x_st = sqrt(1 + 2/mu)
    host = build_modal_system(UNDAMPED)
    g = np.sqrt((1.0 + np.array([-1.0, 1.0]) * math.sqrt(mu / (2.0 + mu))) / (1.0 + mu))
    for zeta in (0.01, 0.1, 0.5):
        system = build_tmd_system(host, TunedMassDamper(
            15.0, mass_ratio=mu, tuning='given', frequency_ratio=1.0 / (1.0 + mu),
            damping_ratio=zeta))
        ratio = np.abs(midspan_receptance_m_per_n(system, g * OMEGA_1)) * (
            UNDAMPED.modal_stiffness_n_per_m(1))
        np.testing.assert_allclose(ratio, math.sqrt(1.0 + 2.0 / mu), rtol=1e-12)


def _two_peaks(system):
    """Find the two maxima of |H| K over g in (0.7, 1.0) and (1.0, 1.3), refined."""
    k = UNDAMPED.modal_stiffness_n_per_m(1)

    def amplification(g):
        return float(np.abs(midspan_receptance_m_per_n(system, [g * OMEGA_1]))[0]) * k

    grid = np.linspace(0.7, 1.3, 1201)
    values = np.array([amplification(g) for g in grid])
    peaks = []
    for side in (grid < 1.0, grid > 1.0):
        i = np.flatnonzero(side)[np.argmax(values[side])]
        best = minimize_scalar(lambda g: -amplification(g), bounds=(grid[i - 1], grid[i + 1]),
                               method='bounded', options={'xatol': 1e-10})
        peaks.append(-best.fun)
    return np.array(peaks)


@pytest.mark.parametrize('mu', [0.01, 0.02, 0.05])
def test_den_hartog_tuning_gives_two_nearly_equal_peaks_at_the_fixed_point_height(mu):
    host = build_modal_system(UNDAMPED)
    tuned = build_tmd_system(host, TunedMassDamper(15.0, mass_ratio=mu))
    assert tuned.frequency_ratio == pytest.approx(1.0 / (1.0 + mu), rel=1e-12)
    assert tuned.tmd_damping_ratio == pytest.approx(
        math.sqrt(3.0 * mu / (8.0 * (1.0 + mu) ** 3)), rel=1e-12)
    peaks = _two_peaks(tuned)
    closed_form = math.sqrt(1.0 + 2.0 / mu)
    # zeta_opt is Den Hartog's average of the two horizontal-tangent conditions: the maxima
    # sit just above the fixed points and differ slightly (measured: < 0.7 % here)
    assert np.all(peaks >= closed_form * (1.0 - 1e-9))
    np.testing.assert_allclose(peaks, closed_form, rtol=0.01)
    assert abs(peaks[0] - peaks[1]) / peaks.max() < 0.01
    # detuned by 3 %, the fixed points separate and the higher peak grows well beyond
    detuned = build_tmd_system(host, TunedMassDamper(15.0, mass_ratio=mu).with_tuning(
        1.03 / (1.0 + mu), tuned.tmd_damping_ratio))
    assert _two_peaks(detuned).max() > 1.1 * peaks.max()


def test_den_hartog_tuning_of_a_station_off_mid_span_uses_the_effective_mass_ratio():
    tmd = TunedMassDamper(7.5, mass_ratio=0.04)
    phi = math.sin(math.pi * 7.5 / SPAN)
    assert tmd.effective_mass_ratio(PAPER_BRIDGE_1) == pytest.approx(0.04 * phi**2, rel=1e-14)
    assert tmd.ratios(PAPER_BRIDGE_1) == den_hartog_tuning(0.04 * phi**2)
    kg = TunedMassDamper(7.5, mass_kg=0.04 * PAPER_BRIDGE_1.modal_mass_kg)
    assert kg.ratios(PAPER_BRIDGE_1) == pytest.approx(tmd.ratios(PAPER_BRIDGE_1), rel=1e-14)


def _coupled_passage(n_modes, station_m, mu, speed, times):
    """
    Integrate the deck's modes and the TMD, written out here, with DOP853 between axle events.

    M_i q_i'' + C_i q_i' + K_i q_i - phi_i (k z + c z') = F_i, m u'' = -(k z + c z'), z = u -
    sum phi_i q_i, F_i = sum_k P_k sin(i pi (v t - x_k) / L) while axle k is on.
    """
    modes = np.arange(1, n_modes + 1)
    mass = 0.5 * PAPER_BRIDGE_1.mass_per_length_kg_per_m * SPAN
    omega = modes**2 * OMEGA_1
    xi = PAPER_BRIDGE_1.damping_ratio
    phi = np.sin(modes * math.pi * station_m / SPAN)
    m_t = mu * mass
    mu_eff = m_t * phi[0] ** 2 / mass
    f, zeta = 1.0 / (1.0 + mu_eff), math.sqrt(3.0 * mu_eff / (8.0 * (1.0 + mu_eff) ** 3))
    k_t, c_t = m_t * (f * OMEGA_1) ** 2, 2.0 * zeta * m_t * f * OMEGA_1
    x_k, p_k = SHORT_TRAIN.axle_offsets_m, SHORT_TRAIN.axle_loads_n
    n = n_modes

    def rhs(t, y):
        q, qd, u, ud = y[:n], y[n:2 * n], y[2 * n], y[2 * n + 1]
        x = speed * t - x_k
        on = (x > 0.0) & (x < SPAN)
        force = (p_k[on, None] * np.sin(modes[None, :] * math.pi * x[on, None] / SPAN)).sum(0)
        tmd = k_t * (u - phi @ q) + c_t * (ud - phi @ qd)
        qdd = (force - 2 * xi * omega * mass * qd - omega**2 * mass * q + phi * tmd) / mass
        return np.concatenate([qd, qdd, [ud, -tmd / m_t]])

    events = np.unique(np.concatenate([x_k, x_k + SPAN]) / speed)
    bounds = np.concatenate([[0.0], events, [times[-1]]])
    y = np.zeros(2 * n + 2)
    out = np.zeros((2 * n + 2, times.size))
    acc = np.zeros(times.size)
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b <= a:
            continue
        sol = solve_ivp(rhs, (a, b), y, method='DOP853', rtol=1e-12, atol=1e-16,
                        dense_output=True)
        inside = (times >= a) & (times <= b)
        out[:, inside] = sol.sol(times[inside])
        acc[inside] = [np.sin(modes * math.pi / 2) @ rhs(t, out[:, k])[n:2 * n]
                       for k, t in zip(np.flatnonzero(inside), times[inside])]
        y = sol.y[:, -1]
    mid = np.sin(modes * math.pi / 2)
    return mid @ out[:n], acc, out[2 * n] - phi @ out[:n]


@pytest.mark.parametrize('n_modes, station_m', [(1, 15.0), (3, 12.0)])
def test_passage_time_history_matches_solve_ivp_on_the_coupled_equations(n_modes, station_m):
    speed, mu = 80.0, 0.03
    host = build_modal_system(PAPER_BRIDGE_1, n_modes=n_modes)
    system = build_tmd_system(host, TunedMassDamper(station_m, mass_ratio=mu))
    times = np.linspace(0.0, 1.6, 3201)
    disp, acc, stroke = _coupled_passage(n_modes, station_m, mu, speed, times)
    exact = time_history(system, SHORT_TRAIN, speed, times)
    _, exact_stroke, _ = output_history(system, system.stroke_row(), SHORT_TRAIN, speed, times)
    for ours, theirs in ((exact.displacement_m, disp), (exact.acceleration_m_per_s2, acc),
                         (exact_stroke, stroke)):
        assert np.max(np.abs(ours - theirs)) <= 1e-10 * np.max(np.abs(theirs))
    # the exact peaks bound the dense samples from above and are reached by them
    peaks = passage_peaks(system, SHORT_TRAIN, speed)
    samples = time_history(system, SHORT_TRAIN, speed, np.linspace(0.0, 1.6, 64001))
    for peak, values in ((peaks.peak_acceleration_m_per_s2, samples.acceleration_m_per_s2),
                         (peaks.peak_displacement_m, samples.displacement_m)):
        assert np.abs(values).max() <= peak * (1.0 + 1e-12)
        assert np.abs(values).max() >= peak * (1.0 - 1e-4)


def test_tmd_stroke_and_force_peaks_are_those_of_their_time_histories():
    system = build_tmd_system(build_modal_system(PAPER_BRIDGE_1), TunedMassDamper(
        15.0, mass_ratio=0.02))
    train, speed = hslm_a('HSLM-A8'), 286.5 / 3.6
    times = np.linspace(0.0, 12.0, 240001)
    for row in (system.stroke_row(), system.force_row()):
        peak = output_peak(system, row, train, speed)
        _, values, _ = output_history(system, row, train, speed, times)
        assert np.abs(values).max() <= peak.peak * (1.0 + 1e-12)
        assert np.abs(values).max() >= peak.peak * (1.0 - 1e-5)
    # force = k z + c z' on the same history; the TMD's own record says the same
    _, force, _ = output_history(system, system.force_row(), train, speed, times[:20000])
    history = tmd_time_history(system, train, speed, times[:20000])
    np.testing.assert_allclose(history.force_n, force, atol=1e-9 * np.abs(force).max())
    stroke, peak_force = tmd_peaks(system, train, speed)
    assert np.abs(history.stroke_m).max() <= stroke.peak * (1.0 + 1e-12)
    assert np.abs(history.force_n).max() <= peak_force.peak * (1.0 + 1e-12)


def test_a_vanishing_tmd_mass_recovers_the_bare_deck():
    bare = build_modal_system(PAPER_BRIDGE_1, n_modes=2)
    trains = [hslm_a('HSLM-A1'), hslm_a('HSLM-A8')]
    speeds = np.array([200.0, 286.5, 330.0]) / 3.6
    reference = batch_peaks(bare, trains, speeds)
    tiny = batch_peaks(build_tmd_system(bare, TunedMassDamper(15.0, mass_ratio=1e-9)),
                       trains, speeds)
    for name in ('peak_acceleration_m_per_s2', 'peak_displacement_m'):
        np.testing.assert_allclose(getattr(tiny, name), getattr(reference, name), rtol=1e-6)
    heavy = batch_peaks(build_tmd_system(bare, TunedMassDamper(15.0, mass_ratio=1e-2)),
                        trains, speeds)
    assert np.max(np.abs(heavy.peak_acceleration_m_per_s2
                         / reference.peak_acceleration_m_per_s2 - 1.0)) > 1e-2


def test_the_tmd_system_is_a_modal_model_the_envelope_runs_on():
    system = build_tmd_system(build_modal_system(PAPER_BRIDGE_1), TunedMassDamper(
        15.0, mass_ratio=0.02))
    assert isinstance(system, TmdModalSystem)
    result = envelope(system, [hslm_a('HSLM-A8')], np.arange(270.0, 300.0, 1.0))
    bare = envelope(build_modal_system(PAPER_BRIDGE_1), [hslm_a('HSLM-A8')],
                    np.arange(270.0, 300.0, 1.0))
    assert result.worst().value < 0.5 * bare.worst().value
    low, high = system.coupled_damping_ratios
    assert PAPER_BRIDGE_1.damping_ratio < low <= high
    assert system.total_damping_ratio == low


def test_optimised_tuning_does_not_lose_to_den_hartog():
    host = build_modal_system(PAPER_BRIDGE_1)
    tmd = TunedMassDamper(15.0, mass_ratio=0.02)
    trains = [hslm_a('HSLM-A1'), hslm_a('HSLM-A8')]
    found = optimised_tmd_tuning(host, tmd, trains, np.arange(270.0, 340.0, 2.0),
                                 max_evaluations=30)
    assert (found.den_hartog_frequency_ratio, found.den_hartog_damping_ratio) == \
        pytest.approx(den_hartog_tuning(0.02), rel=1e-14)
    assert found.worst_peak_acceleration_m_per_s2 <= \
        found.den_hartog_worst_peak_acceleration_m_per_s2
    again = batch_peaks(build_tmd_system(host, found.tmd(tmd)), trains,
                        np.arange(270.0, 340.0, 2.0) / 3.6)
    assert again.peak_acceleration_m_per_s2.max() == pytest.approx(
        found.worst_peak_acceleration_m_per_s2, rel=1e-12)
    assert 0.8 <= found.frequency_ratio <= 1.1 and 0.01 <= found.damping_ratio <= 0.3


# ------------------------------------------------------------------------------- scenarios

def test_the_tmd_example_scenario_is_the_coupled_model():
    scenario = load_scenario(ROOT / 'config' / 'bridge_1_tmd.yaml')
    system = scenario.solver_system()
    direct = build_tmd_system(paper_scenario('paper_bridge_1', False).modal_system(),
                              TunedMassDamper(15.0, mass_ratio=0.02))
    np.testing.assert_array_equal(system.state_matrices()[0], direct.state_matrices()[0])
    assert scenario.without_dampers().tmd is None
    assert isinstance(scenario.without_dampers().modal_system(), type(direct.host))


def test_the_streaming_engine_runs_the_tmd_scenario_exactly():
    scenario = load_scenario(ROOT / 'config' / 'bridge_1_tmd.yaml')
    engine = make_streaming_engine(scenario)
    train, speed = hslm_a('HSLM-A8'), 286.5 / 3.6
    for offset, load in zip(train.axle_offsets_m, train.axle_loads_n):
        engine.add_axle(offset / speed, float(load), speed)
    times = np.linspace(0.0, 8.0, 41)
    streamed = np.array([engine.evaluate(t) for t in times])
    exact = time_history(scenario.solver_system(), train, speed, times)
    scale = np.abs(exact.acceleration_m_per_s2).max()
    np.testing.assert_allclose(streamed[:, 2], exact.acceleration_m_per_s2, atol=1e-9 * scale)
    np.testing.assert_allclose(streamed[:, 0], exact.displacement_m,
                               atol=1e-9 * np.abs(exact.displacement_m).max())


def test_tmd_beside_veds_couples_to_the_retrofitted_deck():
    scenario = replace(paper_scenario('paper_bridge_1', True, 'paper'),
                       tmd=TunedMassDamper(15.0, mass_ratio=0.01))
    system = scenario.modal_system()
    veds = paper_scenario('paper_bridge_1', True, 'paper').modal_system()
    np.testing.assert_array_equal(system.host.damping_n_s_per_m, veds.damping_n_s_per_m)
    assert system.frequency_ratio == pytest.approx(
        den_hartog_tuning(0.01)[0], rel=1e-12)


BASE = {'bridge': 'paper_bridge_1'}


@pytest.mark.parametrize('tmd, words', [
    ({'station_m': 15.0, 'mass_ration': 0.02}, ["unknown key 'tmd.mass_ration'",
                                                "did you mean 'mass_ratio'"]),
    ({'station_m': 40.0, 'mass_ratio': 0.02}, ['tmd.station_m', '(0, 30) m', '40.0']),
    ({'station_m': 15.0}, ['tmd', 'mass_ratio', 'mass_kg']),
    ({'station_m': 15.0, 'mass_ratio': 0.02, 'mass_kg': 7500.0}, ['mass_ratio', 'mass_kg']),
    ({'station_m': 15.0, 'mass_ratio': 0.9}, ['tmd.mass_ratio', '0.9']),
    ({'station_m': 15.0, 'mass_ratio': '2 %'}, ['tmd.mass_ratio', 'finite number', '2 %']),
    ({'station_m': 15.0, 'mass_ratio': 0.02, 'tuning': 'given', 'frequency_ratio': 0.98},
     ['tuning given', 'damping_ratio']),
    ({'station_m': 15.0, 'mass_ratio': 0.02, 'frequency_ratio': 0.98, 'damping_ratio': 0.1},
     ['den_hartog', 'tuning given']),
    ({'station_m': 15.0, 'mass_ratio': 0.02, 'tuning': 'best'}, ['tmd.tuning', 'best']),
    ({'station_m': 15.0, 'mass_ratio': 0.02, 'tuning': 'optimised'},
     ['optimised_tmd_tuning', 'tuning given']),
    ({'mass_ratio': 0.02}, ['tmd.station_m is missing']),
    ('yes', ['tmd must be null or a mapping', 'yes']),
])
def test_scenario_tmd_errors_name_the_field_and_value(tmd, words):
    with pytest.raises(ValueError) as error:
        scenario_from_mapping({**BASE, 'tmd': tmd}, 'my.yaml')
    message = str(error.value)
    assert message.startswith('my.yaml: ') and '\n' not in message
    for word in words:
        assert word in message, (word, message)


def test_a_tmd_with_the_fractional_model_or_a_vehicle_is_refused():
    tmd = {'station_m': 15.0, 'mass_ratio': 0.02}
    with pytest.raises(ValueError, match='tmd needs solver.model linearised'):
        scenario_from_mapping({'bridge': 'paper_bridge_1', 'dampers': 'paper', 'tmd': tmd,
                               'solver': {'model': 'fractional'}}, 'my.yaml')
    with pytest.raises(ValueError, match='not built with a TMD'):
        scenario_from_mapping({**BASE, 'tmd': tmd, 'vehicle': {'model': 'ice3'}}, 'my.yaml')
    with pytest.raises(ValueError, match='linearised'):
        Scenario(PAPER_BRIDGE_1, paper_scenario('paper_bridge_1').retrofit, model='fractional',
                 tmd=TunedMassDamper(15.0, mass_ratio=0.02))


@pytest.mark.parametrize('kwargs, words', [
    ({'station_m': 15.0, 'mass_ratio': 0.0}, ['mass_ratio', '0.0']),
    ({'station_m': -1.0, 'mass_ratio': 0.02}, ['station_m', '-1.0']),
    ({'station_m': 15.0, 'mass_kg': math.inf}, ['mass_kg', 'inf']),
    ({'station_m': 15.0, 'mass_ratio': 0.02, 'tuning': 'given', 'frequency_ratio': 0.98,
      'damping_ratio': 1.5}, ['damping_ratio', '1.5']),
    ({'station_m': 15.0, 'mass_ratio': 0.02, 'tuning': 'given', 'frequency_ratio': -0.98,
      'damping_ratio': 0.1}, ['frequency_ratio', '-0.98']),
])
def test_the_record_refuses_bad_values_naming_them(kwargs, words):
    with pytest.raises(ValueError) as error:
        TunedMassDamper(**kwargs)
    for word in words:
        assert word in str(error.value)


def test_den_hartog_tuning_is_refused_outside_its_range():
    for mu in (0.0, -0.1, 0.6, math.nan):
        with pytest.raises(ValueError, match='mass_ratio'):
            den_hartog_tuning(mu)


def test_the_compiled_and_numpy_paths_agree_on_the_coupled_model():
    system = build_tmd_system(build_modal_system(PAPER_BRIDGE_1, n_modes=2), TunedMassDamper(
        11.0, mass_ratio=0.02))
    trains = [hslm_a('HSLM-A3'), hslm_a('HSLM-A8')]
    speeds = np.array([220.0, 286.5, 323.0]) / 3.6
    compiled = batch_peaks(system, trains, speeds, 'numba')
    reference = batch_peaks(system, trains, speeds, 'numpy')
    for name in ('peak_acceleration_m_per_s2', 'peak_displacement_m'):
        np.testing.assert_allclose(getattr(compiled, name), getattr(reference, name),
                                   rtol=1e-12)
