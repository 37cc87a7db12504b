"""Exact maxima over segments: the lobe method against the sampling method and dense sampling."""

import numpy as np
import pytest

from ved_bridge_sim.physics import extrema, scenario, solver
from ved_bridge_sim.physics.trains import hslm_a_trains
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S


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
    """max |y| of every case on a dense grid of every segment."""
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
    assert calls == ['lobes', 'sampled', 'sampled']
    with pytest.raises(ValueError, match='stable'):
        extrema.segment_extrema(z, -mu, 0 * ones, ones)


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
