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

"""The twin's worker process starts with its BLAS on one thread; the caller's environment kept."""

import os

import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.twin import worker
from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS
from ved_bridge_sim.twin.twin import TwinSettings


@pytest.mark.processes
@pytest.mark.slow
def test_the_worker_starts_with_one_blas_thread_and_leaves_the_callers_environment(
        monkeypatch):
    monkeypatch.setenv('OPENBLAS_NUM_THREADS', '7')        # the caller's own value
    monkeypatch.delenv('MKL_NUM_THREADS', raising=False)
    pool = worker.start(paper_scenario('paper_bridge_1'), TwinSettings(DEFAULT_DETECTORS))
    try:
        seen = {name: pool.submit(os.getenv, name).result(timeout=120)
                for name in worker.WORKER_ENVIRONMENT}
    finally:
        worker.stop(pool)
    assert seen == {'OPENBLAS_NUM_THREADS': '1', 'MKL_NUM_THREADS': '1'}
    assert os.environ['OPENBLAS_NUM_THREADS'] == '7' and 'MKL_NUM_THREADS' not in os.environ


def test_the_environment_block_restores_what_it_set_even_on_an_error(monkeypatch):
    monkeypatch.setenv('OPENBLAS_NUM_THREADS', '3')
    monkeypatch.delenv('MKL_NUM_THREADS', raising=False)
    with pytest.raises(RuntimeError):
        with worker.worker_environment():
            assert os.environ['OPENBLAS_NUM_THREADS'] == '1'
            raise RuntimeError('inside')
    assert os.environ['OPENBLAS_NUM_THREADS'] == '3' and 'MKL_NUM_THREADS' not in os.environ
