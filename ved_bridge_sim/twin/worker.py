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
The twin's computing in a worker process, so that a node's executor never waits for it.

The numba kernels of the envelope and the solver hold the Python GIL while they run (up to
about 0.3 s per passage here), so a worker *thread* would stall the node's callbacks that
long; a worker process does not. :func:`start` makes the process (``spawn``: a node's DDS
threads are never forked) with one :class:`~ved_bridge_sim.twin.twin.Twin` that keeps its
health filter between passages; :func:`identify` and :func:`process` run there.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
import contextlib
import multiprocessing
import os
import signal
from typing import Iterator, Optional

import numpy as np

from .detectors import identify_train, TrainIdentification
from .emulator import detector_pulses
from .health import predicted_compliance
from .identification import DecayFit, NOT_IDENTIFIED
from .prediction import predict_acceleration, predict_passage
from .stream import AssembledPassage
from .twin import PassageResult, Twin, TwinSettings

from ..physics.scenario import Scenario
from ..physics.solver import time_history

_TWIN: Optional[Twin] = None


def _initialise(scenario: Scenario, settings: TwinSettings) -> None:
    global _TWIN
    # the node's process handles Ctrl-C and stops this one (the pool's shutdown)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _TWIN = Twin(scenario, settings)


# The worker's BLAS runs on one thread. numpy's OpenBLAS threads wait for each other by
# spinning: on a loaded machine (two cores shared, load 5) the free-decay fit's periodogram (a
# complex product of 21 x a few thousand) took 160 ms on the default threads against 1.6 ms on
# one (bench/bench_identification.py --only 3 prints both). Read by OpenBLAS when the process
# loads it, so it is set in the environment the spawned process starts with.
WORKER_ENVIRONMENT = {'OPENBLAS_NUM_THREADS': '1', 'MKL_NUM_THREADS': '1'}


@contextlib.contextmanager
def worker_environment(values: Optional[dict[str, str]] = None) -> Iterator[None]:
    """Set ``values`` (default WORKER_ENVIRONMENT) in os.environ inside the block, then restore."""
    values = WORKER_ENVIRONMENT if values is None else values
    before = {name: os.environ.get(name) for name in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _started() -> bool:
    return True


def start(scenario: Scenario, settings: TwinSettings) -> ProcessPoolExecutor:
    """
    Start the worker process with its twin (one process, so one health filter).

    The process is spawned here, inside :func:`worker_environment` (a spawning pool starts its
    process in the first ``submit``), so that it starts with WORKER_ENVIRONMENT; the node's
    own environment is left as it was.

    """
    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context('spawn'),
                               initializer=_initialise, initargs=(scenario, settings))
    with worker_environment():
        pool.submit(_started)
    return pool


JOIN_TIMEOUT_S = 2.0        # a stopping worker (its running job) may end within this [s]
KILL_TIMEOUT_S = 1.0        # then terminate (SIGTERM), then kill, each waited this long [s]


def stop(pool: ProcessPoolExecutor, join_timeout_s: float = JOIN_TIMEOUT_S) -> bool:
    """
    Stop the worker, bounded: queued jobs cancelled, a running one given ``join_timeout_s``.

    Then the process is terminated (and killed if it must be), and the pool's own thread
    joined, so that the caller's clean-up never waits for a passage in the worker (a numba
    compilation can take a minute) and the process exits normally (an exit forced while
    the pool's queues are alive leaves the resource tracker warning of leaked semaphores).
    Returns True when the worker had to be terminated.

    """
    processes = list((getattr(pool, '_processes', None) or {}).values())
    manager = getattr(pool, '_executor_manager_thread', None)
    pool.shutdown(wait=False, cancel_futures=True)
    terminated = False
    for process in processes:
        process.join(join_timeout_s)
        if process.is_alive():
            terminated = True
            process.terminate()
            process.join(KILL_TIMEOUT_S)
        if process.is_alive():
            process.kill()
            process.join(KILL_TIMEOUT_S)
    if manager is not None:
        manager.join(KILL_TIMEOUT_S)
    return terminated


def warm_up() -> bool:
    """
    Run the kernels once before the first passage (numba compiles or loads its cache).

    Otherwise the first passage pays it, and the next trains' data waits behind it: the
    solver's, the detectors' tracking walk and the offset search's (one passage of the first
    library train at 80 m/s, its exact pulses and response), and the predicted compliance's
    nodes around the design (the envelopes a first passage near the design then reuses).

    """
    s = _TWIN.settings
    train = s.library[0]
    pulses = detector_pulses(train, s.detectors, 80.0, 1.0)
    ident = identify_train(s.detectors, pulses, _TWIN.scenario.bridge.span_m, s.library,
                           s.detector_options)
    if ident.train is not None:
        t = np.linspace(0.5, ident.last_exit_time_s + 1.0, 400)
        measured = predict_acceleration(_TWIN.system, ident, t)
        predict_passage(_TWIN.system, ident, t, measured)
    else:
        time_history(_TWIN.system, train, 80.0, np.linspace(0.0, 1.0, 8))
    if _TWIN.tmd_health is None:       # the design's nodes first: then an interpolation
        grid = _TWIN.compliance_grid
        grid.interpolated_peaks(_TWIN.design_damping_ratio, _TWIN.design_frequency_hz)
        grid.compliance(_TWIN.design_damping_ratio, _TWIN.design_frequency_hz)
    else:
        predicted_compliance(_TWIN.scenario, _TWIN.design_damping_ratio,
                             _TWIN.design_frequency_hz, [200.0, 300.0])
    return True


def identify(pulses_s: tuple) -> TrainIdentification:
    """Identify the train of one passage's pulses (in the worker)."""
    s = _TWIN.settings
    return identify_train(s.detectors, pulses_s, _TWIN.scenario.bridge.span_m, s.library,
                          s.detector_options)


def process(passage: AssembledPassage) -> tuple[PassageResult, str]:
    """
    One passage through the twin, then the envelope at the tracked damping (in the worker).

    An incomplete passage (faults: gaps, too few valid samples, clock steps, late pulses) is
    not fitted and leaves the health filter as it was: its train is identified (to report
    it) and its fit says why not.

    """
    if passage.complete:
        result = _TWIN.process(passage.data)
    else:
        result = refused(passage)
    compliance = _TWIN.compliance()
    return result, (compliance.sentence() if compliance else 'no identified passage yet')


def prefetch() -> int:
    """Compute one grid node the next passage may need (in the worker, between passages)."""
    return _TWIN.prefetch_compliance()


def refused(passage: AssembledPassage) -> PassageResult:
    """Return the result of an incomplete passage: its train, no fit, the health unchanged."""
    _TWIN.count += 1
    train = identify(passage.data.pulses_s)
    fit = DecayFit(NOT_IDENTIFIED, reason='incomplete: ' + '; '.join(passage.faults))
    tmd = _TWIN.tmd_health.state() if _TWIN.tmd_health is not None else None
    return PassageResult(_TWIN.count, train, fit, None, _TWIN.health_state(), tmd_health=tmd)
