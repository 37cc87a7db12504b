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
Stopping the twin node while its worker process is busy: the clean-up is bounded and quiet.

Before: ``destroy_node`` waited for the worker's running job (``shutdown(wait=True)``); a
passage, or numba compiling, kept the clean-up past the 8 s bound, which then exited 1 with
``faulthandler`` and left the resource tracker's "leaked semaphore objects" warning.
"""

import os
import signal
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.processes, pytest.mark.slow]

# the node as its console script runs it, with a job that keeps the worker busy for 10 min
CHILD = r"""
import time
from ved_bridge_sim.nodes.params import exit_with, run_node
from ved_bridge_sim.nodes.twin_node import NODE_NAME, TwinNode
from ved_bridge_sim.twin import worker

def factory():
    node = TwinNode()
    node._worker.submit(worker.warm_up).result()
    busy = node._worker.submit(time.sleep, 600.0)
    while not busy.running():
        time.sleep(0.01)
    print('worker busy', flush=True)
    return node

exit_with(run_node(factory, NODE_NAME))
"""


def test_stopping_the_twin_node_while_its_worker_is_busy_is_prompt_and_quiet():
    child = subprocess.Popen([sys.executable, '-c', CHILD], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, start_new_session=True,
                             env=dict(os.environ, PYTHONUNBUFFERED='1'))
    try:
        assert child.stdout.readline().strip() == 'worker busy'
        child.send_signal(signal.SIGINT)
        # far below the 600 s job: a clean-up waiting for it never gets here
        try:
            stdout, stderr = child.communicate(timeout=120)
        except subprocess.TimeoutExpired as expired:
            raise AssertionError(f'no exit 120 s after SIGINT; stderr:\n{expired.stderr}')
    finally:
        # the node and its worker (same session): none is left behind, whatever happened
        try:
            os.killpg(child.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        if child.poll() is None:
            child.communicate()
    assert child.returncode == 0, stderr
    assert 'leaked semaphore' not in stderr, stderr
    assert 'Traceback' not in stderr and 'Fatal Python error' not in stderr, stderr
    assert 'the worker process did not stop within 2 s (a job running): terminated' in stderr, \
        stderr


# the same, with the stop arriving after the factory's last check of a stop request and before
# the executor exists: rclpy's signal handler has shut the context down, ours has not run yet
# (the context's shutdown here stands for that handler). Before: SingleThreadedExecutor()
# raised "the given context is not valid" and the exit then waited on the busy worker for good.
CHILD_STOPPED_BEFORE_SPIN = CHILD.replace(
    "    print('worker busy', flush=True)\n    return node\n",
    "    print('worker busy', flush=True)\n    node.context.try_shutdown()\n    return node\n")


# the same race one step later, as CI met it: the context shut down while the executor was
# being built, after its first guard condition and before its signal guard condition (whose
# half-built __del__ then printed "Exception ignored ... AttributeError" with a traceback)
CHILD_STOPPED_IN_THE_EXECUTOR = """
import rclpy.signals
_init = rclpy.signals.SignalHandlerGuardCondition.__init__

def _shut_down_first(self, context=None):
    (context or rclpy.get_default_context()).try_shutdown()
    _init(self, context)

rclpy.signals.SignalHandlerGuardCondition.__init__ = _shut_down_first
""" + CHILD


@pytest.mark.parametrize('child', [CHILD_STOPPED_BEFORE_SPIN, CHILD_STOPPED_IN_THE_EXECUTOR],
                         ids=['before the executor', 'inside the executor'])
def test_a_stop_while_the_executor_is_built_ends_the_twin_node_cleanly(child):
    process = subprocess.Popen([sys.executable, '-c', child], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True,
                               env=dict(os.environ, PYTHONUNBUFFERED='1'))
    try:
        try:
            stdout, stderr = process.communicate(timeout=120)
        except subprocess.TimeoutExpired as expired:
            raise AssertionError(f'no exit 120 s after the stop; stderr:\n{expired.stderr}')
    finally:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        if process.poll() is None:
            process.communicate()
    assert process.returncode == 0, stderr
    assert 'stopped during start-up' in stderr, stderr
    assert 'Traceback' not in stderr and 'Exception ignored' not in stderr, stderr
