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
A three-span continuous deck through the real graph: the nodes on rclpy, the recorder a process.

What crossed the graph (read back from the recording with mcap_ros2, a reader not ours): each
sensor's stream and exact peaks on its span's topics against the offline exact solver of any
deck (physics/deck_solver.py), a verdict per span with that span's L/600 and the passage's
verdict governed by a failing span.
"""

import os
from pathlib import Path
import sys

import numpy as np
import pytest

from ved_bridge_sim.contract import span_topic_name
from ved_bridge_sim.contract.layouts import read_peaks, read_verdict
from ved_bridge_sim.nodes.graph import GraphOptions, run_graph
from ved_bridge_sim.physics.deck_solver import deck_batch_peaks, deck_time_history
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.physics.units import kmh_to_m_per_s
from ved_bridge_sim.recording.decoding import load_run
from ved_bridge_sim.recording.reading import open_recording
from ved_bridge_sim.recording.report import make_report
from ved_bridge_sim.recording.span_summary import span_rows

SPEED_KMH = 340.0                  # HSLM-A3: the side spans fail, the main span passes
ACCELERATION = '/bridge/midspan/acceleration'
PEAKS = '/bridge/passage_peaks'


def _messages(path):
    """Topic -> decoded messages of a recording, read with mcap_ros2."""
    from mcap_ros2.reader import read_ros2_messages

    out = {}
    for message in read_ros2_messages(str(path)):
        out.setdefault(message.channel.topic, []).append(message.ros_msg)
    return out


def _stamp_ns(msg):
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_three_span_continuous_deck_through_the_graph(tmp_path):
    out = tmp_path / 'run.mcap'
    recorder = [os.path.join(os.path.dirname(sys.executable), 'mcap_recorder'), '--ros-args',
                '-p', f'output_path:={out}', '-p', 'use_sim_time:=true']
    (verdict,) = run_graph(GraphOptions(
        1, scenario_file='deck_three_span_live.yaml', train='HSLM-A3', speed_kmh=SPEED_KMH,
        real_time_factor=5.0, output_rate_hz=100.0, composed=True,
        extra_processes=[recorder], log_dir=str(tmp_path)))
    scenario = load_scenario('config/deck_three_span_live.yaml')
    deck = scenario.deck
    messages = _messages(out)
    events = sorted(_stamp_ns(m) for m in messages['/train/axle_events'])
    first_ns = events[0]
    speed = kmh_to_m_per_s(SPEED_KMH)
    train = hslm_a('A3')
    assert len(events) == train.n_axles
    stamped = Train(train.name, np.array([(e - first_ns) / 1e9 for e in events]) * speed,
                    train.axle_loads_n)
    offline = deck_batch_peaks(deck, [stamped], [speed])
    span_verdicts = {}
    for k in (1, 2, 3):
        (peaks_msg,) = messages[span_topic_name(PEAKS, k)]
        report = read_peaks(peaks_msg)
        assert report.complete and report.first_entry_ns == first_ns
        assert report.peaks.peak_acceleration_m_per_s2 == pytest.approx(
            offline.peak_acceleration_m_per_s2[0, 0, k - 1], rel=1e-9)
        assert report.peaks.peak_displacement_m == pytest.approx(
            offline.peak_displacement_m[0, 0, k - 1], rel=1e-9)
        stream = messages[span_topic_name(ACCELERATION, k)]
        stamps = np.array([_stamp_ns(m) for m in stream])
        got = -np.array([m.linear_acceleration.z for m in stream])     # z up in ROS
        history = deck_time_history(deck, stamped, speed, (stamps - first_ns) / 1e9)
        want = history.acceleration_m_per_s2[:, k - 1]
        assert stamps.size > 300
        assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want))
        (verdict_msg,) = messages[span_topic_name('/compliance/verdict', k, keep_first=False)]
        span_verdicts[k] = read_verdict(verdict_msg).verdict
        assert span_verdicts[k].displacement_limit_m == pytest.approx(
            scenario.span_lengths_m[k - 1] / 600.0, rel=1e-12)
        assert span_verdicts[k].acceleration_limit_m_per_s2 == 3.5
    assert [span_verdicts[k].outcome for k in (1, 2, 3)] == ['fail', 'pass', 'fail']
    (passage_msg,) = messages['/compliance/verdict']
    # the failing span of the highest utilisation max(a / 3.5, w / (L_k / 600))
    utilisation = np.maximum(offline.peak_acceleration_m_per_s2[0, 0] / 3.5,
                             offline.peak_displacement_m[0, 0] * 600.0
                             / np.array(scenario.span_lengths_m))
    governing = 1 + int(np.argmax(np.where([v.outcome == 'fail' for v in span_verdicts.values()],
                                           utilisation, -np.inf)))
    assert passage_msg.status[0].hardware_id == f'span_{governing}/deck_midspan'
    assert verdict.outcome == 'fail' and verdict == read_verdict(passage_msg).verdict
    assert verdict.peak_acceleration_m_per_s2 == \
        span_verdicts[governing].peak_acceleration_m_per_s2
    # the report: one row per span of the passage, the spans' own limits and verdicts
    make_report(out, tmp_path / 'report', plots=False)
    with open_recording(out) as recording:
        rows = span_rows(load_run(recording))
    assert [(r.passage, r.span, r.verdict) for r in rows] == [
        (1, k, span_verdicts[k].outcome) for k in (1, 2, 3)]
    for r in rows:
        assert r.exact_peak_acceleration_m_per_s2 == pytest.approx(
            offline.peak_acceleration_m_per_s2[0, 0, r.span - 1], rel=1e-9)
        assert r.displacement_limit_m == pytest.approx(
            scenario.span_lengths_m[r.span - 1] / 600.0, rel=1e-12)


def _spin(executor, condition, timeout_s=10.0):
    from ved_bridge_sim.nodes.probe import spin_until

    return spin_until(executor, condition, timeout_s)


@pytest.mark.ros
def test_monitor_node_takes_each_span_of_the_deck(context):
    # in one process: the monitor of a deck scenario shows span 1's length and the deck's
    # n0 and n3 as its parameters, judges span k with L_k / 600 over the whole deck's window
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from ved_bridge_sim.contract.records import PassageDescription, PassagePeaksReport
    from ved_bridge_sim.nodes import conversions as conv, topics
    from ved_bridge_sim.nodes.compliance_monitor import ComplianceMonitor
    from ved_bridge_sim.physics.solver import PassagePeaks

    deck = load_scenario('config/deck_three_span_live.yaml').deck
    first_ns = 1_700_000_000 * 10**9
    executor = SingleThreadedExecutor(context=context)
    monitor = ComplianceMonitor(context=context, parameter_overrides=[
        Parameter('scenario_file', value='deck_three_span_live.yaml')])
    tester = rclpy.create_node('deck_tester', context=context)
    executor.add_node(monitor)
    executor.add_node(tester)
    got = {}

    def listen(topic, key):
        tester.create_subscription(topics.VERDICT.msg_type, topic,
                                   lambda m: got.setdefault(key, read_verdict(m)),
                                   topics.LATCHED_QOS)

    listen('/compliance/verdict', 'passage')
    for k in (1, 2, 3):
        listen(span_topic_name('/compliance/verdict', k, keep_first=False), k)
    passage_pub = tester.create_publisher(topics.PASSAGE.msg_type, topics.PASSAGE.name,
                                          topics.PASSAGE.qos)
    peaks_pubs = {k: tester.create_publisher(topics.PASSAGE_PEAKS.msg_type,
                                             span_topic_name(PEAKS, k), topics.LATCHED_QOS)
                  for k in (1, 2, 3)}
    train = hslm_a('A1')
    passage_pub.publish(conv.passage_msg(PassageDescription(train, first_ns, 80.0)))
    # 36 mm on the 20 m span 1 is over L/600 = 33.3 mm; on the 25 m span 2 (41.7 mm) not
    for k, disp_m in ((1, 0.036), (2, 0.036), (3, 0.010)):
        t = first_ns / 1e9 + k
        report = PassagePeaksReport(train.name, 288.0, first_ns,
                                    PassagePeaks(1.0, t, disp_m, disp_m, t, 1.0),
                                    train.n_axles, train.n_axles)
        peaks_pubs[k].publish(conv.passage_peaks_msg(report))
    try:
        assert monitor.get_parameter('span_m').value == 20.0
        assert monitor.get_parameter('first_frequency_hz').value == pytest.approx(
            deck.frequencies_hz[0], rel=1e-12)
        assert monitor.get_parameter('third_frequency_hz').value == pytest.approx(
            deck.frequencies_hz[2], rel=1e-12)
        assert _spin(executor, lambda: len(got) == 4)
        assert [got[k].verdict.outcome for k in (1, 2, 3)] == ['fail', 'pass', 'pass']
        assert got[2].verdict.displacement_limit_m == pytest.approx(25.0 / 600.0, rel=1e-12)
        passage = got['passage'].verdict
        assert passage.outcome == 'fail' and passage.displacement_limit_m == pytest.approx(
            20.0 / 600.0, rel=1e-12)
    finally:
        tester.destroy_node()
        monitor.destroy_node()
        executor.shutdown()


@pytest.mark.ros
def test_the_simulators_start_line_counts_every_mode_of_the_deck(context, tmp_path, capfd):
    # a deck of 40 modes: the engine runs all 40, and the start line says so (it said 30,
    # the scenario's n_modes bound, before)
    from rclpy.parameter import Parameter

    from ved_bridge_sim.nodes.bridge_simulator import BridgeSimulator

    deck_text = (Path(__file__).resolve().parents[2] / 'config'
                 / 'deck_three_span.yaml').read_text().replace('modes: eurocode', 'modes: 40')
    assert 'modes: 40' in deck_text
    (tmp_path / 'deck40.yaml').write_text(deck_text)
    (tmp_path / 'scenario.yaml').write_text('deck: deck40.yaml\n')
    capfd.readouterr()
    node = BridgeSimulator(context=context, parameter_overrides=[
        Parameter('scenario_file', value=str(tmp_path / 'scenario.yaml'))])
    try:
        assert node.scenario.deck.n_modes == 40
        err = capfd.readouterr().err
        assert ' 40 mode(s), model linearised' in err, err
    finally:
        node.destroy_node()
