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
Tier 3: the node executables refuse what they cannot start with in one line and exit 1.

Every class of start-up failure (an unreadable file, an invalid topic name, a missing
or binary ``--params-file``, an unbounded scenario) is run as a real process; a Ctrl-C during a
slow start-up ends it cleanly.
"""

import errno
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
from test_yamlio import ALIAS_BOMB

pytestmark = pytest.mark.processes

BIN = Path(sys.executable).parent
HANG_GUARD_S = 60


def _start(script, *ros_args, **kwargs):
    return subprocess.Popen([str(BIN / script), '--ros-args', *ros_args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def _run(script, *ros_args):
    process = _start(script, *ros_args)
    out, err = process.communicate(timeout=HANG_GUARD_S)
    return process.returncode, err


def _scenario(tmp_path, text):
    path = tmp_path / 'scenario.yaml'
    path.write_text(text)
    return str(path)


CASES = {
    'missing params file': (
        'bridge_simulator', lambda tmp: ['--params-file', str(tmp / 'missing.yaml')],
        "cannot start: failed to initialize rcl: Couldn't parse params file"),
    'binary params file': (
        'compliance_monitor',
        lambda tmp: ['--params-file', str(_binary(tmp))],
        "cannot start: failed to initialize rcl: Couldn't parse params file"),
    'topic name (publisher)': (
        'train_publisher', lambda tmp: ['-p', 'axle_events_topic:=bad topic'],
        "cannot start: axle_events_topic must be a valid ROS topic name, got 'bad topic' "
        '(Invalid topic name: topic name must not contain characters other than '
        "alphanumerics, '_', or '/')"),
    'topic name (simulator)': (
        'bridge_simulator', lambda tmp: ['-p', 'acceleration_topic:=/bridge//acceleration'],
        'cannot start: acceleration_topic must be a valid ROS topic name, got '
        "'/bridge//acceleration' (Invalid topic name: topic name must not contain repeated "
        "'/')"),
    'unreadable scenario (EIO)': (
        'bridge_simulator', lambda tmp: ['-p', 'scenario_file:=/proc/self/mem'],
        "cannot start: scenario file '/proc/self/mem' cannot be read: Input/output error"),
    'unreadable scenario, monitor (EIO)': (
        'compliance_monitor', lambda tmp: ['-p', 'scenario_file:=/proc/self/mem'],
        "cannot start: scenario file '/proc/self/mem' cannot be read: Input/output error"),
    'n_modes 100000': (
        'bridge_simulator', lambda tmp: ['-p', 'scenario_file:=' + _scenario(
            tmp, 'bridge: paper_bridge_1\nsolver: {n_modes: 100000}\n')],
        'solver.n_modes must be a positive integer in [1, 30] modes'),
    'n_modes 3000': (
        'bridge_simulator', lambda tmp: ['-p', 'scenario_file:=' + _scenario(
            tmp, 'bridge: paper_bridge_1\nsolver: {n_modes: 3000}\n')],
        'solver.n_modes must be a positive integer in [1, 30] modes or "eurocode", got 3000'),
    'misspelt scenario key': (
        'bridge_simulator', lambda tmp: ['-p', 'scenario_file:=' + _scenario(
            tmp, 'bridge: paper_bridge_1\ndampres: paper\n')],
        "unknown key 'dampres' (did you mean 'dampers'?)"),
    'vehicle-bridge interaction (offline only)': (
        'bridge_simulator', lambda tmp: ['-p', 'scenario_file:=' + _scenario(
            tmp, 'bridge: paper_bridge_2\nvehicle: {model: ice3}\n')],
        'cannot start: scenario has a vehicle section: vehicle-bridge interaction is computed '
        'offline only'),
    'alias bomb': (
        'compliance_monitor', lambda tmp: ['-p', 'scenario_file:=' + _scenario(tmp, ALIAS_BOMB)],
        'aliases expand the document beyond'),
    'misspelt train file key': (
        'train_publisher', lambda tmp: ['-p', 'train:=' + str(_train(tmp))],
        "unknown key 'axles[1].laod_n' (did you mean 'load_n'?)"),
}


def _binary(tmp):
    path = tmp / 'binary.yaml'
    path.write_bytes(bytes(range(256)) * 8)
    return path


def _train(tmp):
    path = tmp / 'train.yaml'
    path.write_text('axles:\n  - {offset_m: 0.0, laod_n: 1.7e5}\n')
    return path


@pytest.mark.slow
@pytest.mark.parametrize('case', list(CASES))
def test_start_up_error_is_one_line_and_exit_1(tmp_path, case):
    script, ros_args, message = CASES[case]
    code, err = _run(script, *ros_args(tmp_path))
    lines = err.strip().splitlines()
    assert code == 1, err
    assert len(lines) == 1 and 'Traceback' not in err, err
    assert '[FATAL]' in lines[0] and message in lines[0], lines[0]
    assert len(lines[0]) < 600


def test_ctrl_c_during_a_slow_start_up_ends_the_node(tmp_path):
    # the params file is a FIFO: rcl blocks reading it inside rclpy.init, the slow start-up;
    # SIGINT arrives there, then the file is given. Before: the SIGINT was lost and the node
    # ran on until a second one.
    fifo = tmp_path / 'params.yaml'
    os.mkfifo(fifo)
    process = _start('bridge_simulator', '--params-file', str(fifo))
    try:
        writer = None
        deadline = time.monotonic() + HANG_GUARD_S
        while writer is None and process.poll() is None and time.monotonic() < deadline:
            try:        # succeeds once the node has the FIFO open for reading
                writer = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
            except OSError as error:
                assert error.errno == errno.ENXIO
                time.sleep(0.05)
        assert writer is not None, process.communicate()[1]
        process.send_signal(signal.SIGINT)
        try:
            os.write(writer, b'bridge_simulator:\n  ros__parameters:\n    output_rate_hz: 100.0\n')
        except BrokenPipeError:
            pass        # the node gave up reading on the signal: fine too
        finally:
            os.close(writer)
        out, err = process.communicate(timeout=HANG_GUARD_S)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, err
    assert 'Traceback' not in err and 'cannot start' not in err, err
