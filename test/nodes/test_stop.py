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
A Ctrl-C ends a node even when rclpy's wake-up for it never reaches the executor.

In CI the bridge simulator, on simulated time, was still in ``rcl_wait`` 20 s after its SIGINT
(about 1 stop in 40 under load here): nothing else wakes a node whose /clock stopped with the
same Ctrl-C. The nodes make that loss certain (rclpy's own handlers are not installed: the
signal reaches only the node's Python handler, ``params.run_node``); the test checks that the
node still ends, with 0.
"""

import signal
import subprocess
import sys
import time
import warnings

import pytest

from ved_bridge_sim.nodes.params import stuck_in_rcl_teardown

pytestmark = pytest.mark.processes

START_GUARD_S = 60
STOP_GUARD_S = 10


def stopped_cleanly(returncode: int, stderr: str) -> bool:
    """
    Exit 0, or the bounded clean-up's exit 1 with a thread stuck in rcl's teardown.

    The second is Fast DDS's deadlock (``params.stuck_in_rcl_teardown``), outside this
    package; any other exit, or a dump stuck elsewhere, is not clean.
    """
    if returncode == 0:
        return True
    if stuck_in_rcl_teardown(returncode, stderr):
        warnings.warn('a node took the bounded exit of a clean-up stuck in rcl (Fast DDS)')
        return True
    return False


# the node's main, as its console script runs it (rclpy installs no signal handler)
CHILD = """
import sys
from ved_bridge_sim.nodes import {module}
{module}.main(sys.argv)
"""


@pytest.mark.parametrize('module, started', [
    ('bridge_simulator', 'Hz output'), ('compliance_monitor', 'compliance_monitor')])
def test_a_stop_whose_wake_up_is_lost_still_ends_the_node(module, started):
    process = subprocess.Popen(
        [sys.executable, '-c', CHILD.format(module=module), '--ros-args', '-p',
         'use_sim_time:=true'], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + START_GUARD_S
        lines = []
        while time.monotonic() < deadline:
            line = process.stderr.readline()
            lines.append(line)
            if not line or started in line:
                break
        assert lines and started in lines[-1], ''.join(lines)
        time.sleep(0.5)     # well inside the spin: no timer can fire, the clock is not there
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=STOP_GUARD_S)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, ''.join(lines) + err
    assert 'Traceback' not in err, err


# a node whose clean-up hangs in a C call that holds the GIL, as Fast DDS's participant
# deletion did (DomainParticipant::set_listener waiting on a discovery callback for good)
STUCK_CHILD = """
import ctypes
import sys
from rclpy.node import Node
from ved_bridge_sim.nodes import params

class Stuck(Node):
    def __init__(self):
        super().__init__('stuck')
        print('built', file=sys.stderr, flush=True)

    def destroy_node(self):
        print('destroying', file=sys.stderr, flush=True)
        ctypes.PyDLL(None).sleep(3600)

params.TEARDOWN_LIMIT_S = 1.0
sys.exit(params.run_node(Stuck, 'stuck'))
"""


def test_a_clean_up_stuck_with_the_gil_held_ends_with_1_and_the_tracebacks():
    process = subprocess.Popen([sys.executable, '-c', STUCK_CHILD], stderr=subprocess.PIPE,
                               text=True)
    try:
        deadline = time.monotonic() + START_GUARD_S
        line = 'none'
        while line and 'built' not in line and time.monotonic() < deadline:
            line = process.stderr.readline()
        assert 'built' in line, line
        time.sleep(0.5)     # in the spin by now
        process.send_signal(signal.SIGINT)
        started = time.monotonic()
        _, err = process.communicate(timeout=STOP_GUARD_S)
        took_s = time.monotonic() - started
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 1, err
    assert took_s < 5.0
    assert 'destroying' in err and 'Timeout (0:00:01)!' in err, err
    assert 'in destroy_node' in err and 'in run_node' in err, err


# a node run as every node's main runs it, saying which signal handlers rclpy installed
HANDLERS_CHILD = """
import sys
from rclpy.node import Node
from rclpy.signals import get_current_signal_handlers_options
from ved_bridge_sim.nodes.params import run_node

def factory():
    print(get_current_signal_handlers_options().name, flush=True)
    return Node('handlers_probe')

sys.exit(run_node(factory, 'handlers_probe', [], stop_requested=lambda node: True))
"""


@pytest.mark.ros
def test_no_node_installs_rclpys_signal_handlers():
    # their C++ thread, woken by a SIGINT, walks rclpy's list of signal guard conditions while
    # the teardown frees it: the simulator died of SIGSEGV in executor.shutdown under load
    done = subprocess.run([sys.executable, '-c', HANDLERS_CHILD], capture_output=True,
                          text=True, timeout=60)
    assert (done.returncode, done.stdout) == (0, 'NO\n'), done.stderr
