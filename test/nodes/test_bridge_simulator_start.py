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
Tier 3: bridge_simulator answers at once on a fresh install, whatever numba's cache holds.

The node runs as a real process with NUMBA_CACHE_DIR an empty directory (a fresh colcon
install, a Debian package: no compiled kernels anywhere). It must log the path it runs and
publish its first status before the compiled kernels are ready (the order of events, no
timing), switch to them once a background process has compiled them (and still publish), and
leave no process behind; started again on the cache that process filled, it runs compiled
from the start.
"""

import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import threading
import time

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.processes]

BIN = Path(sys.executable).parent
# a hang guard only (compiling takes 25-100 s here): never a bound on how fast anything is
HANG_GUARD_S = 900.0
READY = 'compiled kernels ready after'


class Events:
    """Log lines and /diagnostics statuses of one node process, in the order they came."""

    def __init__(self):
        self.lock = threading.Lock()
        self.items = []

    def add(self, kind, text):
        with self.lock:
            self.items.append((kind, text))

    def first(self, kind, pattern=''):
        with self.lock:
            for index, (k, text) in enumerate(self.items):
                if k == kind and pattern in text:
                    return index
        return None


def _watch(cache_dir, until):
    """Start bridge_simulator on ``cache_dir``, collect events until ``until(events)``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from ved_bridge_sim.nodes import topics

    events = Events()
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('kernels_start_probe', context=context)

    def on_status(msg):
        for status in msg.status:
            if status.name.startswith('bridge_simulator'):
                events.add('status', status.message)

    node.create_subscription(topics.DIAGNOSTICS.msg_type, topics.DIAGNOSTICS.name, on_status,
                             topics.DIAGNOSTICS_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    process = subprocess.Popen([str(BIN / 'bridge_simulator')], stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True,
                               env=dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir)))

    def read():
        for line in process.stderr:
            events.add('log', line.rstrip())

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + HANG_GUARD_S
        while not until(events) and process.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(60)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
            reader.join(10)
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=context)
    return events, process.returncode


def _alive(pid):
    """Tell whether the process runs (a zombie, ended but not yet reaped, does not count)."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(')', 1)[1].split()[0] != 'Z'


def _statuses_after(events, index):
    with events.lock:
        return [i for i, (kind, _) in enumerate(events.items) if kind == 'status' and i > index]


@pytest.mark.slow
def test_a_fresh_install_answers_on_the_numpy_path_then_switches_to_the_compiled_kernels(
        tmp_path):
    cache = tmp_path / 'numba_cache'
    cache.mkdir()

    def switched_and_reported(events):
        status = events.first('status')
        if status is not None and events.first('log', 'kernels: numpy path') is None:
            return True                 # answered without the path line: decided (it fails)
        ready = events.first('log', READY)
        return ready is not None and bool(_statuses_after(events, ready))

    events, code = _watch(cache, switched_and_reported)
    lines = [text for kind, text in events.items if kind == 'log']
    path = events.first('log', 'kernels: numpy path')
    status = events.first('status')
    ready = events.first('log', READY)
    assert path is not None, '\n'.join(lines)
    assert status is not None, '\n'.join(lines)
    assert ready is not None, '\n'.join(lines)
    # the path line first, then the node answers, and only then are the compiled kernels ready
    assert path < status < ready, events.items[:ready + 1]
    assert _statuses_after(events, ready), 'no status after the switch'
    assert len([t for t in lines if 'kernels: ' in t]) == 1, lines
    assert code == 0, '\n'.join(lines[-20:])

    # started again on the cache that child filled: compiled from the start, nothing compiled
    events, code = _watch(cache, lambda e: e.first('status') is not None)
    lines = [text for kind, text in events.items if kind == 'log']
    path = events.first('log', 'kernels: numba path (compiled kernels loaded from the cache')
    assert path is not None and path < events.first('status'), lines
    assert events.first('log', 'kernels: numpy path') is None, lines
    assert code == 0, '\n'.join(lines[-20:])


@pytest.mark.slow
def test_a_node_stopped_while_compiling_leaves_no_process_behind(tmp_path):
    events, code = _watch(tmp_path, lambda e: e.first('status') is not None)
    lines = [text for kind, text in events.items if kind == 'log']
    assert events.first('log', READY) is None, lines
    assert code == 0, '\n'.join(lines[-20:])
    (pid,) = re.findall(r'background process \(pid (\d+)\)', '\n'.join(lines))
    deadline = time.monotonic() + 30.0         # a hang guard: it is ended at the node's exit
    while _alive(int(pid)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(int(pid)), f'compiling child {pid} still running'
