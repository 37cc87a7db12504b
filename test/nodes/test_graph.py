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
The graph as real processes over DDS.

run_graph (processes and composed), the ved_bridge_graph console script and its clean Ctrl-C
exit.
"""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from ved_bridge_sim.nodes.graph import GraphError, GraphOptions, run_graph
from ved_bridge_sim.physics.bridge import bridge_preset
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.physics.units import kmh_to_m_per_s

V4_KMH = bridge_preset('paper_bridge_2').natural_frequency_hz(1) * 19.0 / 4 * 3.6
# an extra process (the recorder's place): exits 0 on SIGINT and says it was stopped
EXTRA = [sys.executable, '-c',
         'import signal, sys, time\n'
         'signal.signal(signal.SIGINT, lambda *a: (print("extra stopped", flush=True), '
         'sys.exit(0)))\n'
         'time.sleep(120)']


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_run_graph_separate_processes_with_an_extra_process(tmp_path):
    seen = []
    verdicts = run_graph(GraphOptions(
        2, scenario_file='bridge_2.yaml', schedule_trains=['HSLM-A2', 'HSLM-A4'],
        schedule_speeds_kmh=[V4_KMH, 160.0], interval_s=1.0, real_time_factor=5.0,
        extra_processes=[EXTRA], log_dir=str(tmp_path)),
        on_verdict=lambda v, ns: seen.append((v, ns)))
    system = paper_scenario('paper_bridge_2', False).modal_system()
    assert [v.train for v in verdicts] == ['HSLM-A2', 'HSLM-A4']
    for verdict, train, speed in zip(verdicts, ('A2', 'A4'), (V4_KMH, 160.0)):
        exact = passage_peaks(system, hslm_a(train), kmh_to_m_per_s(speed))
        assert verdict.peak_acceleration_m_per_s2 == pytest.approx(
            exact.peak_acceleration_m_per_s2, rel=1e-6)
        assert verdict.passed == (exact.peak_acceleration_m_per_s2 <= 3.5)
    assert not verdicts[0].passed
    assert [v for v, _ in seen] == verdicts
    assert 'extra stopped' in (tmp_path / 'python.log').read_text()
    log = (tmp_path / 'bridge_simulator.log').read_text()
    assert 'late' not in log and 'rejected' not in log


@pytest.mark.ros
def test_run_graph_composed_in_one_process():
    (verdict,) = run_graph(GraphOptions(1, scenario_file='bridge_1_veds.yaml', train='HSLM-A8',
                                        speed_kmh=286.5, real_time_factor=10.0,
                                        output_rate_hz=100.0, composed=True))
    assert verdict.passed and verdict.peak_source == 'exact'


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_run_graph_reports_a_node_that_cannot_start():
    with pytest.raises(GraphError, match='train_publisher exited early with code 1'):
        run_graph(GraphOptions(1, train='HSLM-A99', timeout_s=60.0))


@pytest.mark.processes
@pytest.mark.slow
def test_ved_bridge_graph_runs_until_ctrl_c_and_exits_0():
    exe = os.path.join(os.path.dirname(sys.executable), 'ved_bridge_graph')
    process = subprocess.Popen([exe, '--passages', '0', '--scenario', 'bridge_2_veds.yaml',
                                '--train', 'HSLM-A2', '--speed-kmh', str(V4_KMH),
                                '--real-time-factor', '5.0'],
                               env=dict(os.environ), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    lines = []
    try:
        for line in process.stderr:
            lines.append(line)
            if 'verdict pass' in line or time.monotonic() > deadline:
                break
    finally:
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=30)
    assert any('verdict pass: HSLM-A2' in line for line in lines), ''.join(lines[-20:])
    assert process.returncode == 0, err[-2000:]


def _header_stamps(path):
    """Topic -> header stamps [ns] of a recording, read with mcap_ros2 (a reader not ours)."""
    from mcap_ros2.reader import read_ros2_messages

    stamps = {}
    for message in read_ros2_messages(str(path)):
        header = getattr(message.ros_msg, 'header', None)
        if header is not None:
            stamps.setdefault(message.channel.topic, []).append(
                header.stamp.sec * 10**9 + header.stamp.nanosec)
    return stamps


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_run_graph_with_the_recorder_records_the_first_passage_whole(tmp_path):
    # with the recorder started first, the publisher once took it for the subscriber it
    # waited for; the simulator missed axles and the recording lacked seconds of acceleration
    out = tmp_path / 'run.mcap'
    recorder = [os.path.join(os.path.dirname(sys.executable), 'mcap_recorder'), '--ros-args',
                '-p', f'output_path:={out}', '-p', 'use_sim_time:=true']
    (verdict,) = run_graph(GraphOptions(1, scenario_file='bridge_2_veds.yaml', train='HSLM-A2',
                                        speed_kmh=V4_KMH, real_time_factor=2.0,
                                        extra_processes=[recorder], log_dir=str(tmp_path)))
    assert verdict.complete
    stamps = _header_stamps(out)
    events = sorted(stamps['/train/axle_events'])
    assert len(events) == hslm_a('A2').n_axles
    first_ns = events[0]
    for stream in ('/bridge/midspan/acceleration', '/bridge/midspan/displacement'):
        # the recording holds the streams from before the first axle to past the last; a
        # stall of the shared machine may cost a few samples, never the passage's start
        grid = np.unique(stamps[stream])
        assert grid[0] < first_ns and grid[-1] > events[-1]
        inside = grid[(grid >= first_ns) & (grid <= events[-1])]
        assert inside.size >= 0.99 * ((events[-1] - first_ns) // 5_000_000)
    assert stamps['/bridge/passage_peaks'] == [first_ns]


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_a_recorder_started_before_the_graph_records_the_first_passage_whole(tmp_path):
    # the recorder started by hand 4 s before ved_bridge_graph, which does not know of it:
    # one recording of three held no stream, another lost its first 0.355 s. The train
    # publisher now waits for any recorder it sees in the graph to match the streams
    out = tmp_path / 'early.mcap'
    recorder = subprocess.Popen(
        [os.path.join(os.path.dirname(sys.executable), 'mcap_recorder'), '--ros-args',
         '-p', f'output_path:={out}', '-p', 'use_sim_time:=true'],
        stdout=open(tmp_path / 'recorder.log', 'w'), stderr=subprocess.STDOUT)
    try:
        time.sleep(4.0)
        (verdict,) = run_graph(GraphOptions(1, scenario_file='bridge_2_veds.yaml',
                                            train='HSLM-A2', speed_kmh=V4_KMH,
                                            real_time_factor=2.0, log_dir=str(tmp_path)))
        time.sleep(1.0)
    finally:
        recorder.send_signal(signal.SIGINT)
        recorder.wait(timeout=30)
    assert verdict.complete
    assert 'runs in the graph: the first passage waits' in (
        tmp_path / 'train_publisher.log').read_text()
    stamps = _header_stamps(out)
    events = sorted(stamps['/train/axle_events'])
    assert len(events) == hslm_a('A2').n_axles
    period = 5_000_000
    expected = events[-1] // period - -(-events[0] // period) + 1
    for stream in ('/bridge/midspan/acceleration', '/bridge/midspan/displacement'):
        grid = np.unique(stamps[stream])
        assert grid[0] < events[0]
        inside = grid[(grid >= events[0]) & (grid <= events[-1])]
        assert inside.size == expected, stream            # not one sample lost


# a node's stand-in whose clean-up, on SIGINT, is stuck where Fast DDS's deadlock leaves a
# node (a frame of rclpy's node.py, in destroy_node): the bounded teardown's real dump and exit
STUCK = ('import signal, sys, time\n'
         'from ved_bridge_sim.nodes import params\n'
         'params.TEARDOWN_LIMIT_S = 1.0\n'
         'where = {"time": time}\n'
         'exec(compile("def destroy_node():\\n    time.sleep(60)\\n",\n'
         '             "/site-packages/rclpy/node.py", "exec"), where)\n'
         'def stop(*_):\n'
         '    params.bound_teardown()\n'
         '    where["destroy_node"]()\n'
         'signal.signal(signal.SIGINT, stop)\n'
         'print("ready", file=sys.stderr, flush=True)\n'
         'time.sleep(120)\n')
# one whose clean-up fails anywhere else
BROKEN = STUCK.replace('/site-packages/rclpy/node.py', '/somewhere/else.py')


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
@pytest.mark.parametrize('stand_ins, error', [
    ({'simulator': STUCK}, None),
    ({'simulator': STUCK, 'monitor': BROKEN}, "{'monitor': 1}")])
def test_a_clean_up_stuck_in_fast_dds_is_named_and_any_other_exit_is_an_error(
        stand_ins, error, capfd):
    from ved_bridge_sim.nodes.graph import _Graph

    graph = _Graph(None, os.environ, nodes=tuple(stand_ins))
    for name, code in stand_ins.items():
        graph.spawn(name, [sys.executable, '-c', code])
    deadline = time.monotonic() + 60.0
    while not all('ready' in tail.text() for tail in graph.tails.values()):
        assert time.monotonic() < deadline, 'the stand-ins never started'
        time.sleep(0.05)
    time.sleep(0.5)                          # at their sleep, the handler installed
    if error is None:
        codes = graph.stop()
    else:
        with pytest.raises(GraphError) as raised:
            graph.stop()
        assert str(raised.value) == f'nodes exited with {error}'
    err = capfd.readouterr().err
    assert 'Timeout (0:00:01)!' in err and 'in destroy_node' in err     # the real dumps
    assert err.count('took the bounded exit 1 of a clean-up stuck in Fast DDS') == 1
    assert 'ved_bridge_graph: simulator took the bounded exit' in err
    if error is None:
        assert codes == {'simulator': 1}
