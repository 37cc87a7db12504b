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

"""
The compiled path (physics/kernels.py) held to the numpy reference and to closed forms.

Random decks and irregular trains (the generators of test_extrema_random.py), the
paper's bridges with several modes and the fractional (augmented) system, and random
multi-exponential responses: the compiled peaks equal the numpy reference's to 1e-12
relative, the reported instants are where the independent closed form takes those values,
and the results do not depend on the thread count. A fresh process loads the compiled code
from numba's cache instead of compiling it.
"""

import json
import math
import os
import subprocess
import sys

import numba
import numpy as np
import pytest
from test_extrema_random import (closed_form, random_deck, random_speeds_m_per_s,
                                 random_train)

from ved_bridge_sim.physics import extrema, fractional, kernels, scenario, solver
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.trains import hslm_a, hslm_a_trains
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S

PEAKS = ('peak_acceleration_m_per_s2', 'peak_displacement_m')


def assert_same_peaks(compiled, reference, label):
    for name in PEAKS:
        np.testing.assert_allclose(getattr(compiled, name), getattr(reference, name),
                                   rtol=1e-12, atol=0.0, err_msg=f'{name}, {label}')


@pytest.mark.parametrize('seed', [11, 12])
def test_compiled_batch_equals_numpy_on_random_decks_and_trains(seed):
    rng = np.random.default_rng(seed)
    checked = 0
    for deck in range(12):
        system = random_deck(rng)
        trains = [random_train(rng), random_train(rng)]
        speeds = random_speeds_m_per_s(rng, 90)          # >= LOBE_MIN_CASES: numpy uses lobes
        compiled = solver.batch_peaks(system, trains, speeds, backend='numba')
        reference = solver.batch_peaks(system, trains, speeds, backend='numpy')
        assert_same_peaks(compiled, reference, f'deck {deck}')
        # the instants and companions: the independent closed form takes those values there
        for i, train in enumerate(trains):
            for j in range(deck % 9, speeds.size, 9):
                checked += 1
                t_disp = compiled.time_of_peak_displacement_s[i, j]
                t_acc = compiled.time_of_peak_acceleration_s[i, j]
                w, a = closed_form(system, train, speeds[j], np.array([t_disp, t_acc]))
                assert abs(w[0]) == pytest.approx(compiled.peak_displacement_m[i, j], rel=1e-9)
                assert abs(a[1]) == pytest.approx(compiled.peak_acceleration_m_per_s2[i, j],
                                                  rel=1e-9)
                size_w = compiled.peak_displacement_m[i, j]
                size_a = compiled.peak_acceleration_m_per_s2[i, j]
                assert compiled.displacement_at_peak_acceleration_m[i, j] == pytest.approx(
                    w[1], rel=1e-8, abs=1e-9 * size_w)
                assert compiled.acceleration_at_peak_displacement_m_per_s2[i, j] == (
                    pytest.approx(a[0], rel=1e-8, abs=1e-9 * size_a))
    assert checked >= 200


@pytest.mark.parametrize('name', ['paper_bridge_1', 'paper_bridge_2'])
def test_compiled_multi_mode_and_dampers_equal_numpy(name):
    trains = hslm_a_trains()[::3]
    speeds = np.linspace(150.0, 420.0, 40) / KMH_PER_M_PER_S
    for with_dampers, n_modes in ((False, 1), (True, 1), (True, 3)):
        system = scenario.paper_scenario(name, with_dampers, n_modes=n_modes).modal_system()
        assert_same_peaks(solver.batch_peaks(system, trains, speeds, backend='numba'),
                          solver.batch_peaks(system, trains, speeds, backend='numpy'),
                          f'{name}, dampers {with_dampers}, {n_modes} modes')


def test_compiled_fractional_envelope_equals_numpy():
    base = scenario.paper_scenario('paper_bridge_1', True)
    system = fractional.fractional_system(base)
    trains = [hslm_a('A1'), hslm_a('A8')]
    speeds = np.linspace(200.0, 400.0, 25) / KMH_PER_M_PER_S
    assert_same_peaks(fractional.fractional_batch_peaks(system, trains, speeds, backend='numba'),
                      fractional.fractional_batch_peaks(system, trains, speeds, backend='numpy'),
                      'fractional')


def random_responses(rng, n_j, n_cases, n_segments):
    """Continuous multi-exponential responses: each boundary adds a jump with Re sum = 0."""
    mu = (-rng.uniform(0.0, 3.0, (n_j, 1)) + 1j * rng.uniform(0.0, 60.0, (n_j, 1))) * np.ones(
        (1, n_cases))
    mu[0] = -rng.uniform(0.5, 50.0, n_cases)              # a real (diffusive) exponent
    durations = rng.uniform(0.0, 0.4, (n_cases, n_segments))
    starts = np.concatenate([np.zeros((n_cases, 1)), np.cumsum(durations, axis=1)[:, :-1]],
                            axis=1)
    coef = np.empty((n_j, n_cases, n_segments), complex)
    current = np.zeros((n_j, n_cases), complex)
    for e in range(n_segments):
        jump = rng.normal(size=(n_j, n_cases)) + 1j * rng.normal(size=(n_j, n_cases))
        jump[0] -= jump.real.sum(axis=0)
        current = current + jump
        coef[:, :, e] = current
        current = current * np.exp(mu * durations[:, e])
    return coef, mu, starts, durations


@pytest.mark.parametrize('n_j', [1, 2, 3, 5, 8])
def test_compiled_segment_extrema_equals_numpy_on_random_responses(n_j):
    rng = np.random.default_rng(100 + n_j)
    coef, mu, starts, durations = random_responses(rng, n_j, 200, 12)
    peak, time = extrema.segment_extrema(coef, mu, starts, durations, backend='numba')
    reference, _ = extrema.segment_extrema(coef, mu, starts, durations, backend='numpy')
    np.testing.assert_allclose(peak, reference, rtol=1e-12, atol=0.0)
    # the peak is a value the response takes at the reported instant
    value = solver._value_at(starts, coef, mu, time, 0)
    np.testing.assert_allclose(np.abs(value), peak, rtol=1e-12)


@pytest.mark.parametrize('seed', [21, 22])
def test_compiled_multi_mode_random_decks_equal_numpy(seed):
    # random bare decks with 2-4 modes (higher frequencies i^2 f_1 up to 480 Hz, the search's
    # long pieces) and irregular trains: the compiled peaks are the numpy reference's, and the
    # response evaluated directly at the reported instants takes those values
    rng = np.random.default_rng(seed)
    before = kernels.fallbacks()
    for deck in range(6):
        first = random_deck(rng)
        system = build_modal_system(first.bridge, n_modes=int(rng.integers(2, 5)))
        trains = [random_train(rng), random_train(rng)]
        speeds = random_speeds_m_per_s(rng, 20)
        compiled = solver.batch_peaks(system, trains, speeds, backend='numba')
        reference = solver.batch_peaks(system, trains, speeds, backend='numpy')
        assert_same_peaks(compiled, reference, f'deck {deck}, {system.n_modes} modes')
        for i, train in enumerate(trains):
            for j in range(0, speeds.size, 5):
                at = solver.time_history(system, train, speeds[j], np.array(
                    [compiled.time_of_peak_displacement_s[i, j],
                     compiled.time_of_peak_acceleration_s[i, j]]))
                assert abs(at.displacement_m[0]) == pytest.approx(
                    compiled.peak_displacement_m[i, j], rel=1e-9)
                assert abs(at.acceleration_m_per_s2[1]) == pytest.approx(
                    compiled.peak_acceleration_m_per_s2[i, j], rel=1e-9)
    assert kernels.fallbacks() == before


def long_fast_responses(rng, n_real, n_complex, n_cases, n_segments):
    """
    Draw continuous responses with several real (diffusive) and fast complex exponents.

    The real exponents' coefficients carry an imaginary part that does not count
    (y = Re sum c exp(mu tau)); the fast complex ones are on long segments (hundreds of
    samples: many pieces of the compiled search).
    """
    n_j = n_real + n_complex
    mu = np.empty((n_j, n_cases), complex)
    mu[:n_real] = -rng.uniform(0.5, 80.0, (n_real, n_cases))
    mu[n_real:] = (-rng.uniform(0.0, 2.0, (n_complex, n_cases))
                   + 1j * rng.uniform(5.0, 400.0, (n_complex, n_cases)))
    durations = rng.uniform(0.0, 1.2, (n_cases, n_segments))
    durations[:, ::4] = rng.uniform(0.0, 0.01, (n_cases, -(-n_segments // 4)))   # and short
    starts = np.concatenate([np.zeros((n_cases, 1)), np.cumsum(durations, axis=1)[:, :-1]],
                            axis=1)
    coef = np.empty((n_j, n_cases, n_segments), complex)
    current = np.zeros((n_j, n_cases), complex)
    for e in range(n_segments):
        jump = rng.normal(size=(n_j, n_cases)) + 1j * rng.normal(size=(n_j, n_cases))
        jump[0] -= jump.real.sum(axis=0)                   # y continuous at the boundary
        current = current + jump
        coef[:, :, e] = current
        current = current * np.exp(mu * durations[:, e])
    return coef, mu, starts, durations


@pytest.mark.parametrize('n_real, n_complex', [(4, 2), (6, 3), (1, 5)])
def test_compiled_search_on_long_fast_segments_and_real_exponents(n_real, n_complex):
    rng = np.random.default_rng(10 * n_real + n_complex)
    coef, mu, starts, durations = long_fast_responses(rng, n_real, n_complex, 60, 8)
    before = kernels.fallbacks()
    peak, time = extrema.segment_extrema(coef, mu, starts, durations, backend='numba')
    assert kernels.fallbacks() == before
    reference, _ = extrema.segment_extrema(coef, mu, starts, durations, backend='numpy')
    np.testing.assert_allclose(peak, reference, rtol=1e-12, atol=0.0)
    # the peak is a value of |y| at the reported instant, and no dense sample (64 per period of
    # the fastest exponential, written here without the solver) exceeds it
    value = solver._value_at(starts, coef, mu, time, 0)
    np.testing.assert_allclose(np.abs(value), peak, rtol=1e-12)
    omega = np.abs(mu.imag).max(axis=0)
    for k in range(coef.shape[1]):
        dense = 0.0
        for e in range(coef.shape[2]):
            n = int(durations[k, e] * omega[k] / (2.0 * np.pi) * 64) + 2
            tau = np.linspace(0.0, durations[k, e], n)
            y = (coef[:, k, e, None] * np.exp(mu[:, k, None] * tau[None, :])).real.sum(axis=0)
            dense = max(dense, float(np.abs(y).max()))
        assert dense <= peak[k] * (1.0 + 1e-12), k


def test_result_does_not_depend_on_the_thread_count():
    system = scenario.paper_scenario('paper_bridge_2', True, n_modes=3).modal_system()
    trains = hslm_a_trains()
    speeds = np.linspace(150.0, 420.0, 50) / KMH_PER_M_PER_S
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = solver.batch_peaks(system, trains, speeds, backend='numba')
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = solver.batch_peaks(system, trains, speeds, backend='numba')
    finally:
        numba.set_num_threads(threads)
    for name in solver.Peaks.__annotations__:
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name), err_msg=name)


def test_an_open_interval_sends_its_case_to_the_numpy_reference(monkeypatch):
    system = scenario.paper_scenario('paper_bridge_1', True).modal_system()
    trains = hslm_a_trains()[:2]
    speeds = np.array([200.0, 300.0]) / KMH_PER_M_PER_S
    compiled = kernels.batch_kernel_serial

    def left_open(*args):
        out = compiled(*args)
        out[1, :6] = -1.0                 # a case the proof could not close: nothing kept
        out[1, 6] = 1
        return out

    monkeypatch.setattr(kernels, 'batch_kernel_serial', left_open)
    before = kernels.fallbacks()
    peaks = solver.batch_peaks(system, trains, speeds, backend='numba')
    assert kernels.fallbacks() == before + 1             # counted
    reference = solver.batch_peaks(system, trains, speeds, backend='numpy')
    for name in solver.Peaks.__annotations__:
        np.testing.assert_allclose(getattr(peaks, name), getattr(reference, name), rtol=1e-9,
                                   atol=1e-12, err_msg=name)


@pytest.mark.processes
def test_unknown_backend_is_refused():
    system = scenario.paper_scenario('paper_bridge_1', False).modal_system()
    with pytest.raises(ValueError, match="^backend must be one of .*'fortran'"):
        solver.batch_peaks(system, hslm_a_trains()[:1], [80.0], backend='fortran')
    probe = ('from ved_bridge_sim.physics import scenario, solver\n'
             'from ved_bridge_sim.physics.trains import hslm_a\n'
             "system = scenario.paper_scenario('paper_bridge_1', False).modal_system()\n"
             "solver.passage_peaks(system, hslm_a('A1'), 80.0)\n")
    done = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                          env=dict(os.environ, VED_BRIDGE_BACKEND='gpu'), timeout=600)
    assert done.returncode != 0
    assert ("ValueError: VED_BRIDGE_BACKEND must be one of ('numba', 'numpy'), got 'gpu'"
            in done.stderr)


CACHE_PROBE = """
import json
import numpy as np
from ved_bridge_sim.physics import kernels, scenario, solver
from ved_bridge_sim.physics.trains import hslm_a
system = scenario.paper_scenario('paper_bridge_1', True).modal_system()
one = solver.passage_peaks(system, hslm_a('A1'), 80.0)                     # serial kernel
speeds = np.linspace(60.0, 90.0, kernels.PARALLEL_MIN_CASES)          # enough for the threads
kernels.BUSY_LOAD_PER_THREAD = float('inf')                  # on the threads, whatever the load
batch = solver.batch_peaks(system, [hslm_a('A1')], speeds)                # parallel
kernels_used = (kernels.batch_kernel, kernels.batch_kernel_serial)
print(json.dumps({'hits': sum(sum(k.stats.cache_hits.values()) for k in kernels_used),
                  'misses': sum(sum(k.stats.cache_misses.values()) for k in kernels_used),
                  'peak': one.peak_acceleration_m_per_s2,
                  'batch': float(batch.peak_acceleration_m_per_s2.max())}))
"""


@pytest.mark.processes
@pytest.mark.slow
def test_a_fresh_process_loads_the_compiled_kernels_from_the_cache():
    runs = []
    for _ in range(2):               # the first may compile (a fresh checkout), not the second
        done = subprocess.run([sys.executable, '-c', CACHE_PROBE], capture_output=True,
                              text=True, env=dict(os.environ), timeout=600, check=True)
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    assert runs[1]['misses'] == 0 and runs[1]['hits'] >= 2, runs
    assert runs[1]['peak'] == runs[0]['peak'] and runs[1]['batch'] == runs[0]['batch']


def test_live_engine_samples_equal_numpy_and_the_offline_solution():
    from ved_bridge_sim.physics.streaming import StreamingResponse
    system = scenario.paper_scenario('paper_bridge_2', True, n_modes=3).modal_system()
    train = hslm_a('A3')
    speed = 250.0 / KMH_PER_M_PER_S
    rng = np.random.default_rng(7)
    engines = {b: StreamingResponse(system, backend=b) for b in ('numba', 'numpy')}
    for engine in engines.values():
        for offset, load in zip(train.axle_offsets_m, train.axle_loads_n):
            engine.add_axle(offset / speed, load, speed)
        other = 180.0 / KMH_PER_M_PER_S                   # a second speed on the deck at once
        engine.add_axle(0.31, 170e3, other)
    times = np.sort(rng.uniform(0.0, 3.0, 300))
    samples = {b: np.array([e.evaluate(t) for t in times]) for b, e in engines.items()}
    scale = np.abs(samples['numpy']).max(axis=0)
    np.testing.assert_allclose(samples['numba'], samples['numpy'], rtol=0.0,
                               atol=1e-12 * scale.max())
    assert np.all(np.abs(samples['numba'] - samples['numpy']) <= 1e-12 * scale)
    # and both are the offline exact solution of the superposed trains
    one = solver.time_history(system, train, speed, times)
    lone = solver.time_history(system, type(train)('one', np.array([0.0]), np.array([170e3])),
                               180.0 / KMH_PER_M_PER_S, times - 0.31)
    lone_disp = np.where(times >= 0.31, lone.displacement_m, 0.0)
    np.testing.assert_allclose(samples['numba'][:, 0], one.displacement_m + lone_disp,
                               rtol=1e-9, atol=1e-12 * scale[0])


@pytest.mark.processes
@pytest.mark.slow
def test_physics_imports_and_runs_when_no_cache_can_be_written():
    # no cache locator applies (as with a read-only tree and no writable user cache): numba
    # refuses cache=True at decoration; the kernels are then compiled in the process
    probe = ('from ved_bridge_sim.physics import kernels, scenario, solver\n'
             'from ved_bridge_sim.physics.trains import hslm_a\n'
             "system = scenario.paper_scenario('paper_bridge_1', True).modal_system()\n"
             "peaks = solver.passage_peaks(system, hslm_a('A1'), 80.0)\n"
             'print(type(kernels.batch_kernel_serial._cache).__name__, '
             'repr(peaks.peak_acceleration_m_per_s2))\n')
    env = dict(os.environ, NUMBA_CACHE_LOCATOR_CLASSES='ZipCacheLocator')
    done = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                          env=env, timeout=900, check=True)
    cache, peak = done.stdout.split()
    assert cache == 'NullCache'
    system = scenario.paper_scenario('paper_bridge_1', True).modal_system()
    here = solver.passage_peaks(system, hslm_a('A1'), 80.0)
    assert float(peak) == here.peak_acceleration_m_per_s2


def test_warm_up_leaves_every_kernel_ready():
    kernels.warm_up()
    for name in ('batch_kernel', 'batch_kernel_serial', 'segment_extrema_kernel',
                 'segment_extrema_kernel_serial', 'decay_factors', 'decay_factors_serial',
                 'pairs_kernel_serial', 'propagate',
                 'response_sums'):
        assert getattr(kernels, name).signatures, name
    # the signatures the solver and the live engine use are the ones warmed up
    system = scenario.paper_scenario('paper_bridge_1', True).modal_system()
    before = {name: len(getattr(kernels, name).signatures)
              for name in ('batch_kernel', 'batch_kernel_serial', 'segment_extrema_kernel_serial',
                           'decay_factors', 'decay_factors_serial', 'pairs_kernel_serial')}
    solver.passage_peaks(system, hslm_a('A1'), 80.0)
    solver.batch_peaks(system, hslm_a_trains()[:2], np.linspace(60.0, 90.0, 20))
    solver.case_peaks(system, hslm_a_trains()[:2], [0, 1, 1], [60.0, 70.0, 60.0])
    from ved_bridge_sim.physics.streaming import StreamingResponse, window_peaks
    engine = StreamingResponse(system)
    engine.add_axle(0.0, 1e5, 80.0)
    window_peaks(system, engine.snapshot(), [], 1.0)
    after = {name: len(getattr(kernels, name).signatures) for name in before}
    assert after == before


def _fresh_load_reading(monkeypatch, load=None, busy_per_thread=None):
    monkeypatch.setitem(kernels._LOAD, 'read_at_s', -math.inf)
    if load is not None:
        monkeypatch.setattr(kernels.os, 'getloadavg', lambda: (load, load, load))
    if busy_per_thread is not None:
        monkeypatch.setattr(kernels, 'BUSY_LOAD_PER_THREAD', busy_per_thread)


def test_a_busy_machine_runs_big_batches_on_the_calling_thread_with_the_same_peaks(monkeypatch):
    threads = numba.get_num_threads()
    _fresh_load_reading(monkeypatch, load=threads - 0.5)
    assert not kernels.machine_busy() and kernels.parallel(kernels.PARALLEL_MIN_CASES)
    _fresh_load_reading(monkeypatch, load=float(threads))
    assert kernels.machine_busy() and not kernels.parallel(kernels.PARALLEL_MIN_CASES)
    monkeypatch.setattr(kernels.os, 'getloadavg', lambda: (0.0, 0.0, 0.0))
    assert kernels.machine_busy()            # read at most every LOAD_READ_PERIOD_S
    # the same cases on the threads and on the calling thread: the same bits
    system = scenario.paper_scenario('paper_bridge_1', True, n_modes=3).modal_system()
    speeds = np.linspace(150.0, 400.0, kernels.PARALLEL_MIN_CASES) / KMH_PER_M_PER_S
    trains = [hslm_a('A1'), hslm_a('A7')]
    results = {}
    for busy in (True, False):
        _fresh_load_reading(monkeypatch, load=0.0, busy_per_thread=0.0 if busy else math.inf)
        assert kernels.machine_busy() is busy
        batch = solver.batch_peaks(system, trains, speeds, backend='numba')
        results[busy] = (batch.peak_acceleration_m_per_s2, batch.peak_displacement_m)
    for on_threads, on_caller in zip(results[False], results[True]):
        assert np.array_equal(on_threads, on_caller)
