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

"""Exact maxima over segments: the lobe method against the sampling method and dense sampling."""

import numpy as np
import pytest

from ved_bridge_sim.physics import extrema, kernels, scenario, solver
from ved_bridge_sim.physics.bridge import bridge_preset
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.trains import hslm_a, hslm_a_trains
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S


@pytest.fixture(autouse=True)
def numpy_reference(monkeypatch):
    """
    Hold these tests to the numpy reference (lobes, sampling).

    physics/test_kernels*.py hold the compiled path to it.
    """
    monkeypatch.setattr(kernels, 'DEFAULT_BACKEND', 'numpy')


def continuous_cases(rng, mu, n_cases, n_segments, max_duration_s):
    """
    Random two-term responses, continuous at segment boundaries like the solver's.

    Each boundary adds a jump dc with Re(dc_0 + dc_1) = 0 to the propagated coefficients.
    """
    durations = rng.uniform(0.0, max_duration_s, (n_cases, n_segments))
    durations[:, ::7] = 0.0                                     # coincident events
    starts = np.concatenate([np.zeros((n_cases, 1)), np.cumsum(durations, axis=1)[:, :-1]],
                            axis=1)
    coef = np.empty((2, n_cases, n_segments), complex)
    current = np.zeros((2, n_cases), complex)
    for e in range(n_segments):
        jump = rng.normal(size=(2, n_cases)) + 1j * rng.normal(size=(2, n_cases))
        jump[1] = -jump[0].real + 1j * jump[1].imag
        current = current + jump
        coef[:, :, e] = current
        current = current * np.exp(mu * durations[:, e])
    return coef, starts, durations


def dense_max(coef, mu, durations, samples=4001):
    """Return max |y| of every case on a dense grid of every segment."""
    tau = np.linspace(0.0, 1.0, samples)
    best = np.zeros(coef.shape[1])
    for e in range(coef.shape[2]):
        t = durations[None, :, e, None] * tau[None, None, :]
        y = (coef[:, :, e, None] * np.exp(mu[:, :, None] * t)).real.sum(axis=0)
        best = np.maximum(best, np.abs(y).max(axis=1))
    return best


@pytest.mark.parametrize('label, fast, slow', [
    ('damped free fast, forced slow', -0.8 + 20.0j, 6.0j),
    ('forced fast, free slow', -0.5 + 4.0j, 15.0j),
    ('undamped', 20.0j, 7.0j),
    ('negative frequencies', -1.5 - 30.0j, -9.0j),
    ('heavily damped', -12.0 + 20.0j, 3.0j),
])
def test_lobe_method_equals_sampling_and_bounds_dense_samples(label, fast, slow):
    rng = np.random.default_rng(abs(hash(label)) % 2**32)
    n_cases = 60
    mu = np.array([[fast] * n_cases, [slow] * n_cases])
    mu[1] *= rng.uniform(0.5, 1.5, n_cases)               # the slow term differs per case
    coef, starts, durations = continuous_cases(rng, mu, n_cases, 40, 0.5)
    peak, time = extrema._lobe_extrema(coef, mu, starts, durations)
    sampled, _ = extrema._sampled_extrema(coef, mu, starts, durations)
    np.testing.assert_allclose(peak, sampled, rtol=1e-11)
    dense = dense_max(coef, mu, durations)
    assert np.all(peak >= dense * (1.0 - 1e-12))
    assert np.all(peak <= dense * (1.0 + 1e-4))
    # the reported time is where the value is reached
    seg = np.maximum((starts <= time[:, None]).sum(axis=1) - 1, 0)
    rows = np.arange(n_cases)
    at = (coef[:, rows, seg] * np.exp(mu * (time - starts[rows, seg]))).real.sum(axis=0)
    np.testing.assert_allclose(np.abs(at), peak, rtol=1e-10)


def test_lobe_method_keeps_corner_maxima():
    # one short segment on a slow undamped oscillation: |y| is largest at its end
    mu = np.array([[-0.1 + 50.0j], [5.0j]])
    coef = np.array([[[0.05]], [[1.0 + 0.0j]]]) * np.ones((2, 1, 1))
    starts, durations = np.zeros((1, 1)), np.full((1, 1), 0.1)
    peak, time = extrema.segment_extrema(coef, mu, starts, durations)
    dense = dense_max(coef, mu, durations, samples=200001)
    assert peak[0] == pytest.approx(dense[0], rel=1e-9)


@pytest.mark.parametrize('bridge', ['paper_bridge_1', 'paper_bridge_2'])
@pytest.mark.parametrize('order', [0, 2])
def test_solver_states_lobe_equals_sampling(bridge, order):
    system = scenario.paper_scenario(bridge, True).modal_system()
    speeds = np.array([140.0, 220.0, 286.5, 330.0, 410.0]) / KMH_PER_M_PER_S
    unit = solver.conjugate_half(solver.unit_response(system, speeds))
    trains = hslm_a_trains()[::3]
    positions, entry, leave = solver._stack_events(
        [solver.event_sequence(t, system.bridge.span_m) for t in trains])
    times, states = solver.event_states(unit, positions, entry, leave, speeds)
    n_j, n_t, n_s, n_e = states.shape
    durations = np.diff(times, axis=2, append=times[:, :, -1:]
                        + solver.free_vibration_duration_s(system)).reshape(-1, n_e)
    mu = np.broadcast_to(unit.exponents.T[:, None, :], (n_j, n_t, n_s)).reshape(n_j, -1)
    coef = states.reshape(n_j, -1, n_e) * (mu**order)[:, :, None]
    lobes, _ = extrema._lobe_extrema(coef, mu, times.reshape(-1, n_e), durations)
    sampled, _ = extrema._sampled_extrema(coef, mu, times.reshape(-1, n_e), durations)
    np.testing.assert_allclose(lobes, sampled, rtol=1e-11)


def test_large_two_exponential_batches_use_the_lobe_method_and_others_sampling(monkeypatch):
    calls = []
    monkeypatch.setattr(extrema, '_lobe_extrema', lambda *a: calls.append('lobes') or (0, 0))
    monkeypatch.setattr(extrema, '_sampled_extrema', lambda *a: calls.append('sampled') or (0, 0))
    n = extrema.LOBE_MIN_CASES
    z = np.ones((2, n, 1), complex)
    mu = np.array([[-1 + 5j] * n, [2j] * n])
    ones = np.ones((n, 1))
    extrema.segment_extrema(z, mu, 0 * ones, ones)                     # a sweep: lobes
    extrema.segment_extrema(z[:, :1], mu[:, :1], 0 * ones[:1], ones[:1])   # one passage
    extrema.segment_extrema(z[:1], mu[:1], 0 * ones, ones)             # another J
    extrema.segment_extrema(z, -mu, 0 * ones, ones, 'numpy')     # growing terms: sampling
    assert calls == ['lobes', 'sampled', 'sampled', 'sampled']


def test_cache_sized_batches_give_the_same_envelope(monkeypatch):
    system = scenario.paper_scenario('paper_bridge_2', True).modal_system()
    trains = hslm_a_trains()[:4]
    speeds = np.linspace(150.0, 400.0, 60) / KMH_PER_M_PER_S
    whole = solver.batch_peaks(system, trains, speeds)
    monkeypatch.setattr(solver, 'BATCH_SEGMENTS', 4 * 100 * 23)      # 3 chunks of 20 speeds
    chunked = solver.batch_peaks(system, trains, speeds)
    for name in solver.Peaks.__annotations__:
        np.testing.assert_allclose(getattr(chunked, name), getattr(whole, name), rtol=1e-9,
                                   atol=1e-12, err_msg=name)


def test_sweep_batch_keeps_the_early_peak_of_a_well_damped_bridge_2():
    # a case the batch once got wrong: bridge 2 at 7.5 % damping (the paper's 2 % + 5.5 %),
    # HSLM-A4 near 256 km/h. The true peak (1.24293 mm at 0.3254 s, inside a fast-term lobe
    # where the forced term dominates) was lost by the batch, which reported 1.24146 mm at
    # 5.40 s (0.12 % low):
    # Newton from the lobe's crest had not converged and the remainder zone was unsound.
    system = build_modal_system(bridge_preset('paper_bridge_2').with_damping_ratio(0.075))
    a4 = hslm_a('A4')
    speeds_kmh = np.linspace(250.0, 262.0, 81)                   # 256.0 km/h is speeds[40]
    assert speeds_kmh.size >= extrema.LOBE_MIN_CASES
    batch = solver.batch_peaks(system, [a4], speeds_kmh / KMH_PER_M_PER_S)
    for j in (0, 20, 40, 60, 80):
        one = solver.passage_peaks(system, a4, speeds_kmh[j] / KMH_PER_M_PER_S)
        assert batch.peak_displacement_m[0, j] == pytest.approx(one.peak_displacement_m,
                                                                rel=1e-12)
        assert batch.peak_acceleration_m_per_s2[0, j] == pytest.approx(
            one.peak_acceleration_m_per_s2, rel=1e-12)
    # dense evaluation of the exact response around the early peak (1 MHz)
    dense = solver.time_history(system, a4, 256.0 / KMH_PER_M_PER_S,
                                times_s=np.arange(0.30, 0.35, 1e-6))
    dense_peak = np.abs(dense.displacement_m).max()
    assert dense_peak == pytest.approx(1.242935e-3, rel=1e-6)
    assert batch.peak_displacement_m[0, 40] >= dense_peak * (1.0 - 1e-12)
    assert batch.peak_displacement_m[0, 40] <= dense_peak * (1.0 + 1e-9)
    assert batch.time_of_peak_displacement_s[0, 40] == pytest.approx(0.32537, abs=1e-5)


def cubic(slope, curvature, third, s):
    """p(s) = slope s + curvature s^2 / 2 + third s^3 / 6."""
    return s * (slope + s * (curvature / 2.0 + s * third / 6.0))


def test_radius_keeps_the_cubic_below_its_slack():
    # the bug's cubic (Newton stopped at y' > 0 on a lobe the slow term dominates): no real
    # root, and the old radius (0.05 s) let p reach 2e-3 against a slack of 5e-5
    slope, curvature, third, slack = 1.16075e-3, -9.219195e-2, 97.20377, 6.575e-5
    u = extrema._radius(np.array([slope]), np.array([curvature]), np.array([third]),
                        np.array([slack]))[0]
    s = np.linspace(0.0, u, 100001)
    assert 0.0 < u and cubic(slope, curvature, third, s).max() <= slack * (1.0 + 1e-12)
    assert cubic(slope, curvature, third, 0.05) > 10.0 * slack
    rng = np.random.default_rng(7)
    n = 5000
    scale = 10.0 ** rng.uniform(-3.0, 3.0, n)                   # s ~ 1 / scale
    slope = rng.normal(size=n) * scale
    curvature = rng.normal(size=n) * scale**2
    third = np.abs(rng.normal(size=n)) * scale**3
    slack = np.abs(rng.normal(size=n)) * rng.choice([0.0, 1e-3, 1.0], n)
    u = extrema._radius(slope, curvature, third, slack)
    assert np.all(u >= 0.0)
    s = np.minimum(u, 100.0 / scale)[:, None] * np.linspace(0.0, 1.0, 1001)[None, :]
    p = cubic(slope[:, None], curvature[:, None], third[:, None], s)
    tiny = 1e-12 * (np.abs(slope[:, None] * s) + np.abs(curvature[:, None]) * s**2
                    + third[:, None] * s**3)                   # rounding of p itself
    assert np.all(p <= slack[:, None] + tiny)
    assert np.mean(u > 0.0) > 0.5                              # and it is not trivially 0


def test_zone_is_a_proof_on_two_term_responses():
    # from random points of random two-term responses: |y| <= limit on the whole zone
    rng = np.random.default_rng(11)
    n = 2000
    mu = np.stack([-rng.uniform(0.0, 15.0, n) + 1j * rng.uniform(10.0, 200.0, n),
                   -rng.uniform(0.0, 1.0, n) * rng.choice([0.0, 1.0], n)
                   + 1j * rng.uniform(0.0, 100.0, n)])
    z = rng.normal(size=(2, n)) + 1j * rng.normal(size=(2, n))
    z[0] *= rng.uniform(0.01, 1.0, n)
    reach = np.pi / mu[0].imag
    y, slope, curvature = extrema._derivatives(z, mu)
    third = (np.abs(z) * np.abs(mu) ** 3).sum(axis=0)           # Re mu <= 0: for s >= 0
    limit = np.abs(y) * rng.uniform(1.0, 1.3, n)
    margin = 1e-12 * np.abs(z).sum(axis=0)
    u = extrema._zone(y, slope, curvature, third, limit, margin, 1.0, reach)
    assert np.all((u >= 0.0) & (u <= reach))
    s = u[:, None] * np.linspace(0.0, 1.0, 1001)[None, :]
    dense = np.abs((z[:, :, None] * np.exp(mu[:, :, None] * s[None])).real.sum(axis=0))
    assert np.all(dense <= limit[:, None])
    assert np.mean(u > 0.1 * reach) > 0.3


def test_both_methods_find_a_flat_maximum_next_to_an_inflection():
    # one segment of the 10^6-case random bench (seed 1, deck 5073: span 41.15 m, 2.32 Hz,
    # 16.24 % damping, 27 axles at 316 km/h): |y| has a flat maximum at tau = 0.012281 s with
    # y'' changing sign nearby; Newton from the best sample (tau = 0.0247 s, where y'' > 0)
    # stopped at 0.01394 s and the sampling method reported 8.5e-7 too low
    z = np.array([-0.0014424339871940567 + 0.0019995189049685012j,
                  0.010080787018969249 - 0.0038080596939844974j])
    mu = np.array([-2.3662747567637674 + 14.376731742411827j, 6.701595566147814j])
    duration_s = 0.14800096750514768
    tau = np.linspace(0.0, duration_s, 2000001)
    dense = np.abs((z[:, None] * np.exp(mu[:, None] * tau)).real.sum(axis=0))
    assert tau[np.argmax(dense)] == pytest.approx(0.0122807, abs=1e-6)
    n = extrema.LOBE_MIN_CASES
    for method, cases in ((extrema._sampled_extrema, 1), (extrema._lobe_extrema, n)):
        peak, time = method(np.repeat(z[:, None, None], cases, axis=1),
                            np.repeat(mu[:, None], cases, axis=1), np.zeros((cases, 1)),
                            np.full((cases, 1), duration_s))
        assert np.all(peak >= dense.max() * (1.0 - 1e-12))
        assert np.all(peak <= dense.max() * (1.0 + 1e-12))
        np.testing.assert_allclose(time, 0.0122807, atol=1e-6)
