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
The simulator never lets a passage pass as whole when it did not see it whole.

The train publisher starts no passage into an unready graph. In-process nodes, private context.
"""

import os
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.bridge_simulator import BridgeSimulator
from ved_bridge_sim.nodes.probe import GraphProbe, spin_until
from ved_bridge_sim.nodes.train_publisher import TrainPublisher
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.trains import Train


class Graph:
    """Nodes in the test's context on one executor; removed nodes are destroyed at once."""

    def __init__(self, context):
        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self.nodes = []

    def add(self, factory, **params):
        node = factory(context=self.context,
                       parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def remove(self, node):
        self.executor.remove_node(node)
        self.nodes.remove(node)
        node.destroy_node()

    def spin_until(self, condition, timeout_s=30.0):
        return spin_until(self.executor, condition, timeout_s)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self):
        for node in self.nodes:
            node.destroy_node()
        self.executor.shutdown()


@pytest.fixture
def graph(context):
    g = Graph(context)
    yield g
    g.close()


def reference_peaks(system, events):
    """passage_peaks of the received axles, placed at their stamps (as test_exactness)."""
    events = sorted(events, key=lambda e: e.stamp_ns)
    speed = events[0].speed_m_per_s
    offsets = [(e.stamp_ns - events[0].stamp_ns) / 1e9 * speed for e in events]
    return passage_peaks(system, Train('ref', offsets, [e.load_n for e in events]), speed)


@pytest.mark.ros
@pytest.mark.slow
def test_publisher_killed_after_13_of_38_axles_gives_partial_peaks(graph):
    # the simulator once published "exact" peaks of the 13 axles (2.997 m/s^2) as the
    # train's, and the monitor passed them; the whole train gives 7.538 (fail)
    graph.add(BridgeSimulator, scenario_file='bridge_1.yaml', passage_gap_s=0.5)
    probe = graph.add(GraphProbe, streams=False)
    publisher = graph.add(TrainPublisher, train='HSLM-A8', speed_kmh=286.5, passages=1,
                          start_delay_s=0.3)
    assert graph.spin_until(lambda: publisher.events_published >= 13)
    graph.remove(publisher)                                  # killed
    assert graph.spin_until(lambda: probe.peaks)
    (report,) = probe.peaks
    assert (report.axles_seen, report.axles_expected) == (13, 38)
    assert not report.complete
    assert report.incomplete_reason == (
        '13 of 38 axles seen; axle 14 of 38 not received within max_axle_wait_s = 2 s '
        '(wall time) of its samples: the train stopped or its events were lost')
    assert report.first_entry_ns == probe.passages[0].first_entry_ns
    # still the exact peaks of what was seen
    exact = reference_peaks(paper_scenario('paper_bridge_1', False).modal_system(),
                            probe.events)
    assert len(probe.events) == 13
    assert report.peaks.peak_acceleration_m_per_s2 == pytest.approx(
        exact.peak_acceleration_m_per_s2, rel=1e-9)


@pytest.mark.ros
@pytest.mark.slow
def test_simulator_started_after_the_passage_began_marks_it_partial(graph):
    probe = graph.add(GraphProbe, streams=False)
    publisher = graph.add(TrainPublisher, train='HSLM-A8', speed_kmh=286.5, passages=1,
                          start_delay_s=0.3, wait_for_nodes=[''])   # nobody awaited
    assert graph.spin_until(lambda: publisher.events_published >= 5)
    simulator = graph.add(BridgeSimulator, scenario_file='bridge_1.yaml', passage_gap_s=0.5)
    assert graph.spin_until(lambda: probe.peaks)
    (report,) = probe.peaks
    assert not report.complete and report.axles_expected == 38
    assert report.axles_seen < 38
    assert report.incomplete_reason.startswith('simulator started after the passage began: ')
    assert report.first_entry_ns == probe.passages[0].first_entry_ns
    assert simulator.sim.partial_passages == 1


@pytest.mark.ros
@pytest.mark.slow
def test_a_passage_seen_whole_is_complete(graph):
    graph.add(BridgeSimulator, scenario_file='bridge_1.yaml', passage_gap_s=0.5)
    probe = graph.add(GraphProbe, streams=False)
    graph.add(TrainPublisher, train='HSLM-A8', speed_kmh=286.5, passages=1, start_delay_s=0.3)
    assert graph.spin_until(lambda: probe.peaks)
    (report,) = probe.peaks
    assert report.complete and (report.axles_seen, report.axles_expected) == (38, 38)
    assert report.peaks.peak_acceleration_m_per_s2 == pytest.approx(7.538, abs=5e-4)


def _stand_in_recorder(graph, topic_names):
    """Make a node called mcap_recorder subscribed to ``topic_names`` (the recorder's place)."""
    node = rclpy.create_node('mcap_recorder', context=graph.context)
    graph.nodes.append(node)
    graph.executor.add_node(node)
    by_name = {t.name: t for t in topics.ALL_TOPICS}
    for name in topic_names:
        node.create_subscription(by_name[name].msg_type, name, lambda m: None,
                                 by_name[name].qos)
    return node


@pytest.mark.ros
@pytest.mark.slow
def test_a_recorder_started_first_is_not_taken_for_the_simulator(graph):
    # the publisher once counted the recorder as the subscriber it waited for, so the
    # first passage started before the simulator was there (it took 6 of 48 axles)
    _stand_in_recorder(graph, [topics.AXLE_EVENTS.name])
    probe = graph.add(GraphProbe, streams=False)
    publisher = graph.add(TrainPublisher, train='HSLM-A8', speed_kmh=286.5, passages=1,
                          start_delay_s=0.2)
    graph.spin_for(1.5)                        # far longer than start_delay_s
    assert publisher.passages_started == 0 and publisher.events_published == 0
    graph.add(BridgeSimulator, scenario_file='bridge_1.yaml', passage_gap_s=0.5)
    assert graph.spin_until(lambda: probe.peaks)
    assert probe.peaks[0].complete and probe.peaks[0].axles_seen == 38


@pytest.mark.ros
@pytest.mark.slow
def test_with_wait_for_recorder_the_first_passage_waits_for_every_recorded_topic(graph):
    graph.add(BridgeSimulator, scenario_file='bridge_1.yaml', passage_gap_s=0.5)
    recorder = _stand_in_recorder(graph, [topics.AXLE_EVENTS.name, topics.PASSAGE.name])
    publisher = graph.add(TrainPublisher, train='HSLM-A8', speed_kmh=286.5, passages=1,
                          start_delay_s=0.2, wait_for_recorder=True)
    graph.spin_for(1.5)
    assert publisher.passages_started == 0             # the streams are not subscribed yet
    by_name = {t.name: t for t in topics.ALL_TOPICS}
    for name in (topics.ACCELERATION.name, topics.DISPLACEMENT.name,
                 topics.PASSAGE_PEAKS.name):
        recorder.create_subscription(by_name[name].msg_type, name, lambda m: None,
                                     by_name[name].qos)
    # subscribed is not matched: the first samples would still be lost while the two
    # discover each other; the recorder says "matched" with its marker subscription
    graph.spin_for(1.5)
    assert publisher.passages_started == 0
    from std_msgs.msg import Empty
    from ved_bridge_sim.contract import RECORDER_MATCHED_TOPIC
    recorder.create_subscription(Empty, RECORDER_MATCHED_TOPIC, lambda m: None, 1)
    assert graph.spin_until(lambda: publisher.passages_started == 1)


@pytest.mark.ros
@pytest.mark.parametrize('entry', ['bad name', 'mcap_recorder:'])
def test_a_bad_wait_for_nodes_entry_stops_the_publisher_at_start(graph, entry):
    with pytest.raises(ValueError, match='wait_for_nodes entry'):
        graph.add(TrainPublisher, wait_for_nodes=['bridge_simulator', entry])


@pytest.mark.processes
@pytest.mark.parametrize('script, parameter', [
    ('train_publisher', 'axle_events_topic'), ('train_publisher', 'passage_topic'),
    ('bridge_simulator', 'axle_events_topic'), ('bridge_simulator', 'acceleration_topic')])
def test_an_invalid_topic_name_exits_1_with_one_clear_line(script, parameter):
    # this used to end in a traceback at start
    exe = os.path.join(os.path.dirname(sys.executable), script)
    done = subprocess.run([exe, '--ros-args', '-p', f'{parameter}:=bad name'],
                          env=dict(os.environ), capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert (f"cannot start: {parameter} must be a valid ROS topic name, got 'bad name'"
            in done.stderr), done.stderr
    assert 'Traceback' not in done.stderr


@pytest.mark.ros
def test_the_publisher_takes_the_bounds_the_simulator_applies(graph, tmp_path):
    # schedule_speeds_kmh once accepted 1e9 although speed_kmh was bounded to 1-1000
    with pytest.raises(InvalidParameterValueException,
                       match=r'schedule_speeds_kmh must be finite and in \[1, 1000\] km/h, '
                             r'got 1000000000.0'):
        graph.add(TrainPublisher, schedule_speeds_kmh=[200.0, 1e9])
    heavy = tmp_path / 'heavy.yaml'
    heavy.write_text('axles:\n  - {offset_m: 0.0, load_n: 170000.0}\n'
                     '  - {offset_m: 2.5, load_n: 1.0e+12}\n')
    with pytest.raises(ValueError, match=r'axle 2 load_n must be finite and in '
                                         r'\[1, 1e\+06\] N, got 1000000000000.0'):
        graph.add(TrainPublisher, train=str(heavy))
