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
A train that stops on the bridge is never judged pass.

The train publisher stopped at ten points along HSLM-A8 (first axle to last), three runs each,
with the simulator and the monitor as real processes on wall time (the launch file's default),
as a user meets it.

Bridge 1 without VEDs: the whole train fails (7.538 m/s^2), but the first axles alone stay
well under 3.5 m/s^2, so a verdict judged on what was seen would pass. The old monitor did:
its wait for the exact peaks (1 s) was shorter than the simulator's for the missing axles
(2 s), so it judged the streams, which covered the time window, pass.
"""

import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.physics.units import kmh_to_m_per_s

pytestmark = [pytest.mark.processes, pytest.mark.slow]

SPEED_KMH = 286.5
POINTS, RUNS = 10, 3
FIRST_ENTRY = re.compile(r'first entry at ([0-9.]+) s')
VERDICT = re.compile(r'verdict (pass|fail|incomplete): HSLM-A8')
# how each run stops the publisher: Ctrl-C, a kill, Ctrl-C
STOPS = (signal.SIGINT, signal.SIGKILL, signal.SIGINT)
WAIT_FOR = ("wait_for_nodes:=[bridge_simulator, 'compliance_monitor:/train/passage', "
            "'compliance_monitor:/bridge/passage_peaks']")


def _start(module, log_path, env, *params):
    args = [sys.executable, '-m', f'ved_bridge_sim.nodes.{module}', '--ros-args']
    for param in params:
        args += ['-p', param]
    log = open(log_path, 'w')
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=env), log


def _wait_for(path, pattern, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        found = pattern.findall(Path(path).read_text())
        if found:
            return found
        time.sleep(0.02)
    raise AssertionError(f'{pattern.pattern!r} not in {path} within {timeout_s} s:\n'
                         f'{Path(path).read_text()[-2000:]}')


def _stop(process, sig=signal.SIGINT, timeout_s=20.0):
    if process.poll() is None:
        process.send_signal(sig)
    try:
        process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def _one_run(folder, env, stop_signal, stop_offsets_s):
    """Run a simulator and a monitor, and one train publisher per stop point, stopped there."""
    folder.mkdir()
    monitor_log = folder / 'monitor.log'
    simulator, simulator_out = _start('bridge_simulator', folder / 'simulator.log', env,
                                      'scenario_file:=bridge_1.yaml')
    monitor, monitor_out = _start('compliance_monitor', monitor_log, env,
                                  'scenario_file:=bridge_1.yaml')
    stops = 0
    try:
        for point, offset_s in enumerate(stop_offsets_s):
            log_path = folder / f'publisher_{point}.log'
            # as config/nodes.yaml: the simulator and the monitor are there before it starts
            publisher, out = _start('train_publisher', log_path, env, 'train:=HSLM-A8',
                                    f'speed_kmh:={SPEED_KMH}', 'passages:=1',
                                    'start_delay_s:=1.2', WAIT_FOR)
            try:
                (first_s,) = _wait_for(log_path, FIRST_ENTRY, 60.0)
                time.sleep(max(0.0, float(first_s) + offset_s - time.time()))
                _stop(publisher, stop_signal)
                stops += 1
            finally:
                _stop(publisher, signal.SIGKILL)
                out.close()
        verdicts = []
        deadline = time.monotonic() + 60.0
        while len(verdicts) < stops and time.monotonic() < deadline:
            verdicts = VERDICT.findall(monitor_log.read_text())
            time.sleep(0.1)
    finally:
        for process in (simulator, monitor):
            _stop(process)
        simulator_out.close()
        monitor_out.close()
    return stops, monitor_log.read_text()


def test_a_train_stopped_anywhere_along_the_deck_is_never_judged_pass(
        tmp_path, spare_ros_domains):
    train = hslm_a('A8')
    last_entry_s = float(train.axle_offsets_m[-1]) / kmh_to_m_per_s(SPEED_KMH)
    # ten stop points from just after the first axle's entry to just after the last one's
    stop_offsets_s = np.linspace(0.02, last_entry_s + 0.02, POINTS)
    # the three runs side by side, each a graph of its own on a ROS domain of its own
    results = [None] * RUNS
    domains = [spare_ros_domains() for _ in range(RUNS)]

    def run(k):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domains[k]))
        results[k] = _one_run(tmp_path / f'run_{k}', env, STOPS[k], stop_offsets_s)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(RUNS)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for stops, text in results:
        verdicts = VERDICT.findall(text)
        # one verdict per stopped passage, and none of them a pass
        assert stops == POINTS and len(verdicts) == POINTS, text[-3000:]
        assert 'pass' not in verdicts, text[-3000:]
        # those stopped before the last axle are incomplete, with the simulator's reason
        incomplete = [line for line in text.splitlines() if 'verdict incomplete' in line]
        assert len(incomplete) >= POINTS - 1, text[-3000:]
        assert all('axles seen' in line for line in incomplete), incomplete
