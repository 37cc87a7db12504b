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
The demo end to end, then its recording replayed into fresh compliance monitors.

One ``ved-bridge demo`` run (bridge 1, HSLM-A8 at 286.5 km/h, without and with VEDs, sim time)
is shared by the tests: its verdicts and reports, the recordings read by rosbags and mcap_ros2,
and a replay of the no-VED simulator output into two fresh monitors (one as configured in the
run, one with a raised acceleration limit judging the replayed streams).
"""

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from mcap.reader import make_reader
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores

from ved_bridge_sim.contract import TWIN_TOPICS
from ved_bridge_sim.nodes.mcap_player import McapPlayer
from ved_bridge_sim.nodes.rclpy_qos import rclpy_qos
from ved_bridge_sim.recording import suite
from ved_bridge_sim.recording.reading import check_file, open_recording
from ved_bridge_sim.recording.report import load_run, summarise

pytestmark = [pytest.mark.processes, pytest.mark.slow]

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope='module')
def demo(tmp_path_factory):
    folder = tmp_path_factory.mktemp('demo')
    start = time.monotonic()
    done = subprocess.run(
        [sys.executable, '-m', 'ved_bridge_sim.cli', 'demo', '--output-dir', str(folder)],
        env=dict(os.environ), capture_output=True, text=True, timeout=150)
    return folder, done, time.monotonic() - start


def _verdict(values):
    return {kv.key: kv.value for kv in values}


def test_demo_fails_without_and_passes_with_veds(demo):
    folder, done, wall_s = demo
    assert done.returncode == 0, done.stdout + done.stderr
    assert 'Traceback' not in done.stdout + done.stderr
    lines = [line for line in done.stdout.splitlines() if 'FAIL' in line or 'PASS' in line]
    assert len(lines) == 2
    assert 'no VEDs' in lines[0] and 'FAIL' in lines[0]
    assert 'with VEDs' in lines[1] and 'PASS' in lines[1]
    assert wall_s < 90.0
    for label in ('bridge_1_no_veds', 'bridge_1_veds'):
        assert check_file(folder / f'{label}.mcap').ok
        report = folder / f'{label}_report'
        assert (report / 'passage_1.png').is_file() and (report / 'summary.md').is_file()
        assert str(report / 'passage_1.png') in done.stdout
    assert (folder / 'comparison.png').is_file()


def test_demo_recording_reads_with_rosbags_and_mcap_ros2(demo):
    folder, done, _ = demo
    path = folder / 'bridge_1_no_veds.mcap'
    with open(path, 'rb') as stream:
        stats = make_reader(stream).get_summary().statistics
    with RosbagsReader(path) as bag:
        assert bag.message_count == stats.message_count
        by_topic = {c.topic: c for c in bag.connections}
        twin_topics = {t.name for t in TWIN_TOPICS}   # not published by the simulated graph
        for topic, type_name in suite.TOPIC_TYPES.items():
            if topic not in twin_topics:
                assert by_topic[topic].msgtype == type_name
        verdicts = [TYPESTORE.deserialize_cdr(raw, c.msgtype) for c, _, raw in
                    bag.messages(connections=[by_topic[suite.VERDICT]])]
        latched = by_topic[suite.VERDICT].ext.offered_qos_profiles[0]
        assert latched.durability.name == 'TRANSIENT_LOCAL'
    values = _verdict(verdicts[0].status[0].values)
    assert values['Verdict'] == 'fail'
    with open_recording(path) as recording:
        run = load_run(recording)
        provenance = recording.metadata()[suite.PROVENANCE_RECORD]
        nodes = recording.node_parameters()
    config = json.loads(provenance['run_config'])
    assert config['speed_kmh'] == pytest.approx(286.5, abs=0.05)
    assert 'bridge: paper_bridge_1' in provenance['run_config_file_text']
    assert {'/bridge_simulator', '/compliance_monitor'} <= set(nodes)
    row = summarise(run)[0]
    # a complete stream (no lost sample, every axle) whose sampled peak is the exact one
    assert row.missing_samples == 0 and row.axles_received == row.axles_announced == 38
    assert row.peak_acceleration_m_per_s2 == pytest.approx(
        row.exact_peak_acceleration_m_per_s2, rel=5e-3)
    assert float(values['Peak acceleration (m/s^2)']) == pytest.approx(
        row.exact_peak_acceleration_m_per_s2, rel=1e-12)


def _monitor(name, verdict_topic, *params):
    argv = [sys.executable, '-m', 'ved_bridge_sim.nodes.compliance_monitor', '--ros-args',
            '-r', f'__node:={name}', '-p', 'use_sim_time:=true',
            '-p', 'scenario_file:=bridge_1.yaml', '-p', f'verdict_topic:={verdict_topic}']
    for param in params:
        argv += ['-p', param]
    return subprocess.Popen(argv, env=dict(os.environ), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


@pytest.mark.ros
def test_replay_gives_the_same_verdict_and_rejudges_with_new_limits(demo):
    folder, done, _ = demo
    path = folder / 'bridge_1_no_veds.mcap'
    with open_recording(path) as recording:
        original = [_verdict(d.message.status[0].values) for d in
                    _iter(recording, suite.VERDICT)]
        recorded_row = summarise(load_run(recording))[0]
    same = _monitor('monitor_same', '/replay/verdict_same')
    # from the streams: with the recorded axle events as the evidence that the train crossed
    rejudge = _monitor('monitor_rejudge', '/replay/verdict_rejudged', 'use_exact_peaks:=false',
                       f'axle_events_topic:={suite.AXLE_EVENTS}',
                       'acceleration_limit_m_per_s2:=8.0')
    context = Context()
    rclpy.init(context=context)
    received = {'same': [], 'rejudged': []}
    stop = threading.Event()
    try:
        listener = Node('verdict_listener', context=context)
        for key, topic in (('same', '/replay/verdict_same'),
                           ('rejudged', '/replay/verdict_rejudged')):
            listener.create_subscription(
                DiagnosticArray, topic,
                lambda msg, key=key: received[key].append(_verdict(msg.status[0].values)),
                rclpy_qos(suite.LATCHED_QOS))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(listener)

        def spin():
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.02)

        spinner = threading.Thread(target=spin)
        spinner.start()
        # the simulator's output only: not the recorded verdicts or diagnostics
        player = McapPlayer(context=context, parameter_overrides=[
            Parameter('file', value=str(path)), Parameter('rate', value=3.0),
            Parameter('clock', value=True), Parameter('wait_for_subscribers_s', value=20.0),
            Parameter('clock_tail_s', value=10.0),
            Parameter('topics', value=[suite.PASSAGE, suite.AXLE_EVENTS, suite.ACCELERATION,
                                       suite.DISPLACEMENT, suite.PASSAGE_PEAKS])])
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and (
                listener.count_publishers('/replay/verdict_same') < 1
                or listener.count_publishers('/replay/verdict_rejudged') < 1):
            time.sleep(0.05)
        player.play()
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and not (received['same'] and received['rejudged']):
            time.sleep(0.05)
        player.destroy_node()
    finally:
        stop.set()
        outputs = [_stop(p) for p in (same, rejudge)]
        rclpy.shutdown(context=context)
    assert received['same'] and received['rejudged'], outputs
    # the same monitor on the replayed simulator output: the original verdict, same numbers
    same_verdict = received['same'][0]
    for key in ('Verdict', 'Peak acceleration (m/s^2)', 'Peak displacement (m)',
                'Acceleration limit (m/s^2)', 'Train'):
        assert same_verdict[key] == original[0][key]
    # a monitor with a raised limit re-judges the old run from its replayed streams
    rejudged = received['rejudged'][0]
    assert rejudged['Verdict'] == 'pass' and float(rejudged['Acceleration limit (m/s^2)']) == 8.0
    assert float(rejudged['Peak acceleration (m/s^2)']) == pytest.approx(
        recorded_row.peak_acceleration_m_per_s2, rel=1e-9)
    assert re.search('stream', rejudged.get('Peak source', 'stream'))


def _stop(process):
    """SIGINT, then SIGKILL if the node has not exited after 15 s; returns its output."""
    process.send_signal(signal.SIGINT)
    try:
        return process.communicate(timeout=15)[0]
    except subprocess.TimeoutExpired:
        process.kill()
        return process.communicate()[0] + '\n(killed: no exit 15 s after SIGINT)'


def _iter(recording, topic):
    from ved_bridge_sim.recording.reading import iter_decoded
    return iter_decoded(recording, [topic])
