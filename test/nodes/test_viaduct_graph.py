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
A three-span viaduct through the real graph: the nodes on rclpy, the recorder as a process.

What crossed the graph (read back from the recording with mcap_ros2, a reader not ours): each
span's streams and exact peaks on its own topics against the offline viaduct
(physics/viaduct.py), a verdict per span and the passage's verdict governed by the failing
span.
"""

import os
import sys

import numpy as np
import pytest

from ved_bridge_sim.contract import span_topic_name
from ved_bridge_sim.contract.layouts import read_peaks, read_verdict
from ved_bridge_sim.nodes.graph import GraphOptions, run_graph
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.physics.units import kmh_to_m_per_s
from ved_bridge_sim.physics.viaduct import viaduct_peaks, viaduct_time_histories
from ved_bridge_sim.recording.decoding import load_run
from ved_bridge_sim.recording.reading import open_recording
from ved_bridge_sim.recording.report import make_report
from ved_bridge_sim.recording.span_summary import span_rows

SPEED_KMH = 286.5
ACCELERATION = '/bridge/midspan/acceleration'
PEAKS = '/bridge/passage_peaks'


def _messages(path):
    """Topic -> decoded messages of a recording, read with mcap_ros2."""
    from mcap_ros2.reader import read_ros2_messages

    out = {}
    for message in read_ros2_messages(str(path)):
        out.setdefault(message.channel.topic, []).append(message.ros_msg)
    return out


def load_run_of(path):
    """Decode a recording for the report."""
    with open_recording(path) as recording:
        return load_run(recording)


def _stamp_ns(msg):
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_three_span_viaduct_through_the_graph(tmp_path):
    out = tmp_path / 'run.mcap'
    recorder = [os.path.join(os.path.dirname(sys.executable), 'mcap_recorder'), '--ros-args',
                '-p', f'output_path:={out}', '-p', 'use_sim_time:=true']
    (verdict,) = run_graph(GraphOptions(
        1, scenario_file='viaduct_three_spans.yaml', train='HSLM-A8', speed_kmh=SPEED_KMH,
        real_time_factor=5.0, output_rate_hz=100.0, composed=True,
        extra_processes=[recorder], log_dir=str(tmp_path)))
    scenario = load_scenario('config/viaduct_three_spans.yaml')
    messages = _messages(out)
    events = sorted(_stamp_ns(m) for m in messages['/train/axle_events'])
    first_ns = events[0]
    speed = kmh_to_m_per_s(SPEED_KMH)
    train = hslm_a('A8')
    assert len(events) == train.n_axles
    # the axles where their stamps put them, as the simulator had them
    stamped = Train(train.name, np.array([(e - first_ns) / 1e9 for e in events]) * speed,
                    train.axle_loads_n)
    offline = viaduct_peaks(scenario.viaduct, stamped, speed)
    span_verdicts = {}
    for k in (1, 2, 3):
        (peaks_msg,) = messages[span_topic_name(PEAKS, k)]
        report = read_peaks(peaks_msg)
        assert report.complete and report.first_entry_ns == first_ns
        assert report.peaks.peak_acceleration_m_per_s2 == pytest.approx(
            offline[k - 1].peak_acceleration_m_per_s2, rel=1e-12)
        assert report.peaks.peak_displacement_m == pytest.approx(
            offline[k - 1].peak_displacement_m, rel=1e-12)
        assert peaks_msg.status[0].hardware_id == ('deck_midspan' if k == 1
                                                   else f'span_{k}/deck_midspan')
        # the stream of span k: the exact solution at every recorded stamp
        stream = messages[span_topic_name(ACCELERATION, k)]
        stamps = np.array([_stamp_ns(m) for m in stream])
        got = -np.array([m.linear_acceleration.z for m in stream])     # z up in ROS
        (history,) = viaduct_time_histories(scenario.viaduct, stamped, speed,
                                            (stamps - first_ns) / 1e9)[k - 1:k]
        assert stamps.size > 500
        assert np.max(np.abs(got - history.acceleration_m_per_s2)) <= 1e-12 * np.max(
            np.abs(history.acceleration_m_per_s2))
        (verdict_msg,) = messages[span_topic_name('/compliance/verdict', k, keep_first=False)]
        span_verdicts[k] = read_verdict(verdict_msg).verdict
    assert span_verdicts[1].outcome == 'pass' and span_verdicts[3].outcome == 'fail'
    (passage_msg,) = messages['/compliance/verdict']
    assert passage_msg.status[0].hardware_id == 'span_3/deck_midspan'
    assert verdict.outcome == 'fail' and verdict == read_verdict(passage_msg).verdict
    assert verdict.peak_acceleration_m_per_s2 == span_verdicts[3].peak_acceleration_m_per_s2
    # the report: one row per span of the passage, the spans' own limits and verdicts
    result = make_report(out, tmp_path / 'report', plots=False)
    rows = span_rows(load_run_of(out))
    assert [(r.passage, r.span, r.verdict) for r in rows] == [
        (1, k, span_verdicts[k].outcome) for k in (1, 2, 3)]
    for r in rows:
        assert r.exact_peak_acceleration_m_per_s2 == pytest.approx(
            offline[r.span - 1].peak_acceleration_m_per_s2, rel=1e-12)
        assert r.displacement_limit_m == pytest.approx(
            scenario.spans[r.span - 1].bridge.span_m / 600.0, rel=1e-12)
    assert '## Spans' in (result.folder / 'summary.md').read_text()


def _spin(executor, condition, timeout_s=10.0):
    from ved_bridge_sim.nodes.probe import spin_until

    return spin_until(executor, condition, timeout_s)


@pytest.mark.ros
def test_monitor_node_judges_each_span_and_the_passage(context):
    # in one process: span peaks in on /bridge/passage_peaks and /bridge/span_<k>/...,
    # a verdict per span out on /compliance/span_<k>/verdict and the passage's on
    # /compliance/verdict, governed by the span over its limit
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from ved_bridge_sim.contract.records import PassageDescription, PassagePeaksReport
    from ved_bridge_sim.nodes import conversions as conv, topics
    from ved_bridge_sim.nodes.compliance_monitor import ComplianceMonitor
    from ved_bridge_sim.physics.solver import PassagePeaks

    first_ns = 1_700_000_000 * 10**9
    executor = SingleThreadedExecutor(context=context)
    monitor = ComplianceMonitor(context=context, parameter_overrides=[
        Parameter('scenario_file', value='viaduct_three_spans.yaml')])
    tester = rclpy.create_node('viaduct_tester', context=context)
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
    # span 2 (9.7 m, L/600 = 16.2 mm) at 4.2 m/s^2 fails; spans 1 and 3 pass
    for k, acc in ((1, 2.0), (2, 4.2), (3, 3.0)):
        t = first_ns / 1e9 + k
        report = PassagePeaksReport(train.name, 288.0, first_ns,
                                    PassagePeaks(acc, t, 0.001, 0.002, t, 1.0),
                                    train.n_axles, train.n_axles)
        peaks_pubs[k].publish(conv.passage_peaks_msg(report))
    try:
        assert _spin(executor, lambda: len(got) == 4)
        assert [got[k].verdict.outcome for k in (1, 2, 3)] == ['pass', 'fail', 'pass']
        assert got[2].verdict.displacement_limit_m == pytest.approx(9.7 / 600.0, rel=1e-12)
        passage = got['passage'].verdict
        assert passage.outcome == 'fail' and passage.peak_acceleration_m_per_s2 == 4.2
        assert got['passage'].first_entry_ns == first_ns
    finally:
        tester.destroy_node()
        monitor.destroy_node()
        executor.shutdown()
