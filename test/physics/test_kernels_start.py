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
The kernels' start without a stall (physics/kernels.py, warm_up_in_background), ROS-free.

While the compiled kernels are prepared in the background the default backend is the numpy
reference; the live engine and the passage peaks follow it and switch once they are ready,
with the same results to 1e-12. Which path a start takes is decided from numba's cache index
(kernels.cached), and a failed background compilation leaves the numpy path with a warning.
The real process on an empty cache is test/nodes/test_bridge_simulator_start.py.
"""

import os
import subprocess
import sys
import time

import numpy as np
import pytest

from ved_bridge_sim.physics import kernels, scenario, solver
from ved_bridge_sim.physics.streaming import StreamingResponse
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.physics.units import kmh_to_m_per_s


@pytest.fixture
def background(monkeypatch):
    """Reset the kernels' background state, restored after the test."""
    monkeypatch.setattr(kernels, '_BACKGROUND', {'state': 'idle', 'started_s': 0.0,
                                                 'child': None, 'sinks': []})
    return kernels._BACKGROUND


class Calls:
    """Counts the calls of a compiled kernel (the module attribute the callers look up)."""

    def __init__(self, monkeypatch, name):
        self.count = 0
        kernel = getattr(kernels, name)

        def counted(*args):
            self.count += 1
            return kernel(*args)
        monkeypatch.setattr(kernels, name, counted)


def test_the_live_engine_runs_on_numpy_while_compiling_then_switches_with_the_same_samples(
        background, monkeypatch):
    kernels.warm_up()
    system = scenario.paper_scenario('paper_bridge_2', True, n_modes=3).modal_system()
    train, speed = hslm_a('A3'), kmh_to_m_per_s(250.0)
    background['state'] = 'compiling'
    assert kernels.resolve_backend(None) == 'numpy'
    assert kernels.resolve_backend('numba') == 'numba'       # asked for explicitly: kept
    engines = {name: StreamingResponse(system, backend=backend)
               for name, backend in (('switching', None), ('numba', 'numba'),
                                     ('numpy', 'numpy'))}
    for engine in engines.values():
        for offset, load in zip(train.axle_offsets_m, train.axle_loads_n):
            engine.add_axle(offset / speed, load, speed)
    times = np.linspace(0.0, 3.0, 301)
    sums = Calls(monkeypatch, 'response_sums')
    samples = {name: [] for name in engines}
    compiled = []                  # compiled sums of the switching engine, sample by sample
    for k, t in enumerate(times):
        if k == 150:
            background['state'] = 'ready'              # the switch, mid-passage
            assert kernels.resolve_backend(None) == 'numba'
        for name, engine in engines.items():
            before = sums.count
            samples[name].append(engine.evaluate(t))
            if name == 'switching':
                compiled.append(sums.count - before)
    samples = {name: np.array(values) for name, values in samples.items()}
    # numpy alone before the switch, the compiled sums at every sample after it
    assert not any(compiled[:150]) and all(compiled[150:])
    scale = np.abs(samples['numpy']).max(axis=0)
    for name in ('numba', 'numpy'):
        assert np.all(np.abs(samples['switching'] - samples[name]) <= 1e-12 * scale), name
    assert np.array_equal(samples['switching'][:150], samples['numpy'][:150])


def test_passage_peaks_follow_the_default_while_compiling_and_equal_the_compiled_ones(
        background, monkeypatch):
    kernels.warm_up()
    system = scenario.paper_scenario('paper_bridge_1', True).modal_system()
    train, speed = hslm_a('A8'), kmh_to_m_per_s(286.5)
    compiled = solver.passage_peaks(system, train, speed)
    batch = Calls(monkeypatch, 'batch_kernel_serial')
    background['state'] = 'compiling'
    during = solver.passage_peaks(system, train, speed)
    assert batch.count == 0                                  # the numpy reference ran
    for name in ('peak_acceleration_m_per_s2', 'peak_displacement_m'):
        assert getattr(during, name) == pytest.approx(getattr(compiled, name), rel=1e-12)
    background['state'] = 'ready'
    assert solver.passage_peaks(system, train, speed) == compiled and batch.count == 1


def test_a_start_with_the_kernels_loaded_runs_compiled_and_one_with_numpy_chosen_does_not(
        background, monkeypatch):
    kernels.warm_up()
    logs = []
    assert kernels.warm_up_in_background(lambda *line: logs.append(line)) == 'numba'
    assert logs == [('info', 'kernels: numba path (compiled kernels already loaded)')]
    assert not kernels.deferred() and background['child'] is None
    monkeypatch.setattr(kernels, 'DEFAULT_BACKEND', 'numpy')
    background['state'] = 'idle'
    assert kernels.warm_up_in_background(lambda *line: logs.append(line)) == 'numpy'
    assert logs[-1] == ('info', 'kernels: numpy path (VED_BRIDGE_BACKEND=numpy)')
    assert background['child'] is None


def test_a_failed_background_compilation_stays_on_numpy_and_says_why(
        background, monkeypatch, tmp_path):
    # nothing loaded, nothing cached, and a child that fails at once
    monkeypatch.setattr(kernels, 'loaded', lambda: False)
    monkeypatch.setattr(kernels, 'cached', lambda: False)
    failing = tmp_path / 'python'
    failing.write_text('#!/bin/sh\necho "MemoryError: out of memory" >&2\nexit 1\n')
    failing.chmod(0o755)
    logs = []
    with monkeypatch.context() as patch:
        patch.setattr(sys, 'executable', str(failing))
        assert kernels.warm_up_in_background(lambda *line: logs.append(line)) == 'numpy'
    assert kernels.deferred() and kernels.resolve_backend(None) == 'numpy'
    assert logs[0][1].startswith('kernels: numpy path (the reference, same results to 1e-12) '
                                 'while a background process (pid ')
    deadline = time.monotonic() + 60.0           # a hang guard: the child fails at its import
    while len(logs) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    severity, text = logs[1]
    assert severity == 'warning'
    assert text.startswith('compiling the kernels in the background failed after ')
    assert '(exit 1: MemoryError: out of memory)' in text
    assert text.endswith(': staying on the numpy path')
    assert not kernels.deferred() and kernels.resolve_backend(None) == 'numba'


CACHED_PROBE = """
from ved_bridge_sim.physics import kernels
before = kernels.cached()
kernels.warm_up()
print(before, kernels.cached(), kernels.cache_path())
"""


@pytest.mark.processes
@pytest.mark.slow
def test_cached_tells_an_empty_cache_from_a_filled_one_without_compiling(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    runs = [subprocess.run([sys.executable, '-c', CACHED_PROBE], capture_output=True, text=True,
                           env=env, timeout=900, check=True).stdout.split() for _ in range(2)]
    # empty: not cached; once warm_up has compiled into it, cached; a fresh process sees it
    assert runs[0][:2] == ['False', 'True'] and runs[1][:2] == ['True', 'True'], runs
    assert runs[0][2].startswith(str(tmp_path))


def test_a_child_that_left_the_cache_incomplete_is_started_once_more_then_said(
        background, monkeypatch, tmp_path):
    # it ends well, but the cache still lacks kernels (another process rewrote numba's index)
    monkeypatch.setattr(kernels, 'loaded', lambda: False)
    monkeypatch.setattr(kernels, 'cached', lambda: False)
    runs = tmp_path / 'runs'
    fine = tmp_path / 'python'
    fine.write_text(f'#!/bin/sh\necho run >> {runs}\nexit 0\n')
    fine.chmod(0o755)
    logs = []
    monkeypatch.setattr(sys, 'executable', str(fine))
    assert kernels.warm_up_in_background(lambda *line: logs.append(line)) == 'numpy'
    deadline = time.monotonic() + 60.0           # a hang guard: both children end at once
    while len(logs) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert runs.read_text().split() == ['run'] * (kernels.CHILD_RETRIES + 1)
    severity, text = logs[1]
    assert severity == 'warning' and 'still lacks some of them): staying on the numpy path' in text
    assert not kernels.deferred()
