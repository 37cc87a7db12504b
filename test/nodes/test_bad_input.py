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
Bad input gives a clear log line or startup error, and nothing valid is lost.

The node stays alive where it should. In-process nodes with a private context.
"""

import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from ved_bridge_sim.contract import s_to_ns, split_axle_name
from ved_bridge_sim.contract.records import AxleEvent, PassageDescription
from ved_bridge_sim.nodes import conversions as conv
from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.bridge_simulator import BridgeSimulator
from ved_bridge_sim.nodes.compliance_monitor import ComplianceMonitor, STATUS_NAME
from ved_bridge_sim.nodes.probe import GraphProbe, spin_until
from ved_bridge_sim.nodes.train_publisher import TrainPublisher
from ved_bridge_sim.physics.compliance import Level
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import time_history
from ved_bridge_sim.physics.trains import Train

STARTUP = (ValueError, InvalidParameterValueException)


def overrides(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


class Graph:
    """Nodes in a private context on one executor."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def add(self, factory, **params):
        node = factory(context=self.context, parameter_overrides=overrides(**params))
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, condition, timeout_s=20.0):
        return spin_until(self.executor, condition, timeout_s)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self):
        for node in self.nodes:
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def graph():
    g = Graph()
    yield g
    g.close()


def _tester(graph):
    node = rclpy.create_node('tester', context=graph.context)
    graph.nodes.append(node)
    graph.executor.add_node(node)
    events = node.create_publisher(topics.AXLE_EVENTS.msg_type, topics.AXLE_EVENTS.name,
                                   topics.EVENTS_QOS)
    return node, events


def _send(publisher, name, stamp_ns, load_n, speed_m_per_s):
    train, index = split_axle_name(name) if '/axle_' in name else (name, 1)
    msg = conv.axle_event_msg(AxleEvent(train, index, stamp_ns, load_n, speed_m_per_s))
    msg.name = [name]
    publisher.publish(msg)


# ----------------------------------------------------------------------- startup errors

@pytest.mark.ros
def test_unknown_train_stops_the_publisher_at_start(graph):
    with pytest.raises(ValueError, match="unknown train 'HSLM-A99'"):
        graph.add(TrainPublisher, train='HSLM-A99')
    with pytest.raises(ValueError, match='unknown train'):
        graph.add(TrainPublisher, schedule_trains=['HSLM-A1', 'Eurostar'])


@pytest.mark.ros
@pytest.mark.parametrize('axle, message', [
    ('{offset_m: 2.5, load_n: -170000.0}', r'axle 2 has \S*-170000.0\S* N'),
    ('{offset_m: 2.5, load_n: .nan}', r'axle 2 has \S*nan\S* N'),
    ('{offset_m: 2.5}', "axle 2 has no 'load_n'"),
])
def test_bad_train_file_stops_the_publisher_at_start(graph, tmp_path, axle, message):
    path = tmp_path / 'bad.yaml'
    path.write_text(f'axles:\n  - {{offset_m: 0.0, load_n: 170000.0}}\n  - {axle}\n')
    with pytest.raises(ValueError, match=message):
        graph.add(TrainPublisher, train=str(path))


@pytest.mark.ros
@pytest.mark.parametrize('speed', [0.0, -10.0, math.nan, math.inf])
def test_bad_speed_stops_the_publisher_at_start(graph, speed):
    with pytest.raises(STARTUP):
        graph.add(TrainPublisher, speed_kmh=speed)
    with pytest.raises(STARTUP, match='schedule_speeds_kmh'):
        graph.add(TrainPublisher, schedule_speeds_kmh=[200.0, speed])


@pytest.mark.ros
@pytest.mark.parametrize('text, message', [
    ('bridge: {span_m: 10.0, mass_per_length_kg_per_m: 9754.0, damping_ratio: 0.02}',
     'bridge.bending_stiffness_n_m2 is missing'),
    ('bridge: {preset: paper_bridge_2, span_m: ten}', 'bridge.span_m must be a finite number'),
    ('bridge: paper_bridge_2\nsolver: {n_modes: 0}', 'solver.n_modes must be a positive'),
    ('bridge: paper_bridge_2\ndampers: {n_dampers: 4}', 'dampers.position_m is missing'),
    ('- just a list', 'expected a mapping'),
])
def test_bad_bridge_yaml_stops_the_simulator_at_start(graph, tmp_path, text, message):
    path = tmp_path / 'bridge.yaml'
    path.write_text(text + '\n')
    with pytest.raises(ValueError, match=message):
        graph.add(BridgeSimulator, scenario_file=str(path))
    with pytest.raises(ValueError, match='not found'):
        graph.add(BridgeSimulator, scenario_file=str(tmp_path / 'missing.yaml'))


@pytest.mark.ros
def test_parameters_out_of_range_at_start_and_at_run_time(graph):
    with pytest.raises(InvalidParameterValueException):
        graph.add(BridgeSimulator, output_rate_hz=0.0)
    with pytest.raises(InvalidParameterValueException):
        graph.add(ComplianceMonitor, warn_fraction=1.5)
    with pytest.raises(InvalidParameterValueException, match='track_form'):
        graph.add(ComplianceMonitor, track_form='gravel')
    simulator = graph.add(BridgeSimulator)
    result = simulator.set_parameters([Parameter('future_bound_s', value=-1.0)])[0]
    assert not result.successful and 'future_bound_s' in result.reason
    result = simulator.set_parameters([Parameter('output_rate_hz', value=100.0)])[0]
    assert not result.successful and 'read-only' in result.reason
    monitor = graph.add(ComplianceMonitor)
    for name, value, reason in (('track_form', 'gravel', 'track_form must be one of'),
                                ('acceleration_limit_m_per_s2', -1.0, 'range'),
                                ('acceleration_limit_m_per_s2', math.nan, 'nan'),
                                ('span_m', 10.0, 'read-only')):
        result = monitor.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and reason in result.reason, (name, result.reason)
    assert monitor.set_parameters([Parameter('track_form', value='direct_fastening')])[0] \
        .successful
    assert monitor.get_parameter('track_form').value == 'direct_fastening'


@pytest.mark.processes
def test_console_script_with_a_bad_parameter_exits_1_with_a_clear_line():
    exe = os.path.join(os.path.dirname(sys.executable), 'train_publisher')
    done = subprocess.run([exe, '--ros-args', '-p', 'train:=HSLM-A99'], env=dict(os.environ),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert "cannot start: unknown train 'HSLM-A99'" in done.stderr


# ---------------------------------------------------------------------------- bad events

@pytest.mark.ros
def test_bad_events_are_rejected_with_a_log_line_and_the_node_lives(graph, capfd):
    simulator = graph.add(BridgeSimulator, scenario_file='bridge_2.yaml', passage_gap_s=0.5)
    _, events = _tester(graph)
    probe = graph.add(GraphProbe)
    assert graph.spin_until(lambda: events.get_subscription_count() and probe.acceleration)
    now = simulator.get_clock().now().nanoseconds
    v = 60.0
    _send(events, 'T/axle_1', now, math.nan, v)
    _send(events, 'T/axle_2', now, -1000.0, v)
    _send(events, 'T/axle_3', now, 170e3, 0.0)
    _send(events, 'T/axle_4', now, 170e3, math.nan)
    _send(events, 'T/axle_5', now + 50_000_000_000, 170e3, v)
    _send(events, 'no_axle_index', now, 170e3, v)
    _send(events, 'T/axle_6', now + 20_000_000, 170e3, v)
    sim = simulator.sim
    assert graph.spin_until(lambda: sim.rejected_events + sim.events_accepted >= 7)
    assert simulator.sim.rejected_events == 6 and simulator.sim.events_accepted == 1
    count = len(probe.acceleration)
    graph.spin_for(0.2)
    assert len(probe.acceleration) > count          # still publishing
    err = capfd.readouterr().err
    assert 'T/axle_1 rejected: load must be positive and finite, got nan N' in err
    assert 'T/axle_2 rejected: load must be positive' in err
    assert 'T/axle_3 rejected: speed must be positive and finite, got 0.0 m/s' in err
    assert 'T/axle_5 rejected: stamped 49.9' in err
    assert 's in the future (bound future_bound_s = 10 s)' in err
    assert "malformed axle event rejected: axle name 'no_axle_index'" in err


def _reference(system, axles, times_ns, first_ns):
    """Offline response to the axles [(stamp ns, load N)] at one speed."""
    speed = axles[0][2]
    axles = sorted(axles)
    train = Train('T', [(s - axles[0][0]) / 1e9 * speed for s, _, _ in axles],
                  [p for _, p, _ in axles])
    return time_history(system, train, speed, times_s=(times_ns - axles[0][0]) / 1e9)


@pytest.mark.ros
def test_duplicate_and_out_of_order_events_give_the_exact_response(graph, capfd):
    simulator = graph.add(BridgeSimulator, scenario_file='bridge_2.yaml', passage_gap_s=0.5)
    _, events = _tester(graph)
    probe = graph.add(GraphProbe)
    assert graph.spin_until(lambda: events.get_subscription_count() and probe.acceleration)
    now = simulator.get_clock().now().nanoseconds
    v = 55.0
    t1, t2 = now + 200_000_000, now + 250_000_000
    _send(events, 'T/axle_2', t2, 190e3, v)          # second axle first
    _send(events, 'T/axle_1', t1, 170e3, v)
    _send(events, 'T/axle_1', t1, 170e3, v)          # duplicate
    assert graph.spin_until(lambda: probe.peaks and probe.acceleration[-1][0] > t2 + 4e8)
    assert simulator.sim.duplicate_events == 1 and simulator.sim.events_accepted == 2
    assert simulator.sim.late_axles == 0
    assert 'duplicate axle event T/axle_1' in capfd.readouterr().err
    system = paper_scenario('paper_bridge_2', False).modal_system()
    stamps, acc = probe.stream('acceleration')
    ref = _reference(system, [(t1, 170e3, v), (t2, 190e3, v)], stamps, t1)
    peak = np.max(np.abs(ref.acceleration_m_per_s2))
    assert peak > 0.1
    assert np.max(np.abs(acc - ref.acceleration_m_per_s2)) <= 1e-9 * peak


@pytest.mark.ros
def test_late_axle_is_counted_and_superposed_exactly(graph, capfd):
    simulator = graph.add(BridgeSimulator, scenario_file='bridge_1.yaml', passage_gap_s=0.5)
    _, events = _tester(graph)
    probe = graph.add(GraphProbe)
    assert graph.spin_until(lambda: events.get_subscription_count() and probe.acceleration)
    v = 79.0
    t1 = simulator.get_clock().now().nanoseconds + 100_000_000
    t2 = t1 + 50_000_000
    _send(events, 'T/axle_1', t1, 190e3, v)
    assert graph.spin_until(lambda: probe.acceleration[-1][0] > t1 + 200_000_000)
    sent_ns = time.time_ns()
    _send(events, 'T/axle_2', t2, 190e3, v)         # 0.15 s or more behind the samples
    assert graph.spin_until(lambda: probe.peaks and probe.acceleration[-1][0] > t1 + 1.5e9)
    assert simulator.sim.late_axles == 1
    assert 'T/axle_2 arrived' in capfd.readouterr().err
    system = paper_scenario('paper_bridge_1', False).modal_system()
    stamps, acc = probe.stream('acceleration')
    before = (stamps <= t1 + 200_000_000)
    after = stamps > sent_ns + 20_000_000
    only_first = _reference(system, [(t1, 190e3, v)], stamps[before], t1)
    both = _reference(system, [(t1, 190e3, v), (t2, 190e3, v)], stamps[after], t1)
    peak = np.max(np.abs(both.acceleration_m_per_s2))
    assert np.max(np.abs(acc[before] - only_first.acceleration_m_per_s2)) <= 1e-9 * peak
    assert np.max(np.abs(acc[after] - both.acceleration_m_per_s2)) <= 1e-9 * peak
    # the exact peaks of the passage include the late axle
    assert len(probe.peaks) == 1 and probe.peaks[0].first_entry_ns == t1


@pytest.mark.ros
def test_clock_jumping_back_resets_the_deck_with_a_log_line(graph, capfd):
    simulator = graph.add(BridgeSimulator, scenario_file='bridge_2.yaml', use_sim_time=True)
    probe = graph.add(GraphProbe)
    tester = rclpy.create_node('clock_tester', context=graph.context)
    graph.nodes.append(tester)
    clock = tester.create_publisher(Clock, '/clock', topics.CLOCK_QOS)

    def run_clock(start_s, end_s):
        for t in np.arange(start_s, end_s, 0.01):
            clock.publish(Clock(clock=conv.time_msg(s_to_ns(t))))
            graph.spin_for(0.002)

    graph.spin_for(0.3)
    run_clock(100.0, 100.5)
    assert probe.acceleration and probe.acceleration[-1][0] > 100.3e9
    run_clock(50.0, 50.5)
    graph.spin_for(0.1)
    assert simulator.sim.clock_resets == 1
    assert probe.acceleration[-1][0] < 51e9 and probe.acceleration[-1][0] > 50.3e9
    assert 'clock went back from 100.' in capfd.readouterr().err


# ------------------------------------------------------------------------------ monitor

@pytest.mark.ros
def test_monitor_is_stale_without_data_and_follows_live_limits(graph):
    monitor = graph.add(ComplianceMonitor, stale_timeout_s=0.3, diagnostic_period_s=0.2,
                        hold_time_s=0.2)
    probe = graph.add(GraphProbe, streams=False)
    tester = rclpy.create_node('stream_tester', context=graph.context)
    graph.nodes.append(tester)
    acc_pub = tester.create_publisher(topics.ACCELERATION.msg_type, topics.ACCELERATION.name,
                                      topics.STREAM_QOS)
    disp_pub = tester.create_publisher(topics.DISPLACEMENT.msg_type, topics.DISPLACEMENT.name,
                                       topics.STREAM_QOS)

    def levels():
        return [r.level for r in probe.statuses.get(STATUS_NAME, [])]

    assert graph.spin_until(lambda: levels() and levels()[-1] == Level.STALE)
    assert probe.statuses[STATUS_NAME][-1].message == 'no data yet'

    def feed(amplitude, seconds):
        start = time.time_ns()
        for k in range(int(seconds * 100)):
            t = start + k * 10_000_000
            a = amplitude * math.cos(2 * math.pi * 3.0 * k / 100)
            acc_pub.publish(conv.acceleration_msg(t, a))
            disp_pub.publish(conv.displacement_msg(t, 0.001))
            graph.spin_for(0.01)

    feed(0.0, 0.3)
    assert levels()[-1] == Level.OK
    graph.spin_for(0.6)
    assert levels()[-1] == Level.STALE                # data stopped
    feed(3.0, 0.5)                                    # 3.0 / 3.5 = 86 % >= 80 %
    assert levels()[-1] == Level.WARN
    values = probe.status_values(STATUS_NAME)
    assert values['Acceleration limit (m/s^2)'] == '3.5'
    assert float(values['Displacement limit (m)']) == pytest.approx(0.05)
    assert monitor.set_parameters(
        [Parameter('acceleration_limit_m_per_s2', value=2.5)])[0].successful
    feed(3.0, 0.2)
    assert levels()[-1] == Level.ERROR
    assert probe.status_values(STATUS_NAME)['Acceleration limit (m/s^2)'] == '2.5'
    # no flapping: one change per transition, each published at once
    changes = [b for a, b in zip(levels(), levels()[1:]) if a != b]
    assert changes == [Level.OK, Level.STALE, Level.WARN, Level.ERROR]


@pytest.mark.ros
def test_lone_late_axle_keeps_the_simulator_alive_and_its_peaks_exact(graph):
    # a late axle with no other axle on the deck (the first axle of a passage held up)
    from ved_bridge_sim.physics.solver import passage_peaks
    simulator = graph.add(BridgeSimulator, scenario_file='bridge_1.yaml', passage_gap_s=0.3)
    _, events = _tester(graph)
    probe = graph.add(GraphProbe)
    assert graph.spin_until(lambda: events.get_subscription_count() and probe.acceleration)
    # 0.3 s before the last sample published: late whatever the simulator's lag behind the
    # clock (under load, or on the numpy path while the kernels compile, it can lag more than
    # 0.3 s: the clock's now - 0.3 s was then not late, 1 run in the suite at load 4-8)
    t1 = probe.acceleration[-1][0] - 300_000_000
    _send(events, 'T/axle_1', t1, 190e3, 79.0)
    assert graph.spin_until(lambda: probe.peaks, 10.0)
    assert simulator.sim.late_axles == 1
    assert simulator.sim.engine_failures == 0          # superposed, not a reset of the deck
    count = len(probe.acceleration)
    graph.spin_for(0.2)
    assert len(probe.acceleration) > count
    system = paper_scenario('paper_bridge_1', False).modal_system()
    exact = passage_peaks(system, Train('T', [0.0], [190e3]), 79.0)
    assert probe.peaks[0].peaks.peak_acceleration_m_per_s2 == pytest.approx(
        exact.peak_acceleration_m_per_s2, rel=1e-12)


@pytest.mark.ros
def test_stream_verdict_waits_for_samples_that_lag_the_clock(graph):
    # without exact peaks, a passage is judged from the streams; samples lag the clock (the
    # simulator runs behind it, transport adds more), so the window must not close on the
    # clock alone: here its samples arrive 1 s after the window has ended
    graph.add(ComplianceMonitor, use_exact_peaks=False, axle_events_topic='/train/axle_events',
              stale_timeout_s=10.0, span_m=30.0, first_frequency_hz=3.183)
    probe = graph.add(GraphProbe, streams=False)
    tester = rclpy.create_node('lagging_streams', context=graph.context)
    graph.nodes.append(tester)
    graph.executor.add_node(tester)
    acc = tester.create_publisher(topics.ACCELERATION.msg_type, topics.ACCELERATION.name,
                                  topics.STREAM_QOS)
    disp = tester.create_publisher(topics.DISPLACEMENT.msg_type, topics.DISPLACEMENT.name,
                                   topics.STREAM_QOS)
    passage_pub = tester.create_publisher(topics.PASSAGE.msg_type, topics.PASSAGE.name,
                                          topics.PASSAGE.qos)
    events_pub = tester.create_publisher(topics.AXLE_EVENTS.msg_type, topics.AXLE_EVENTS.name,
                                         topics.EVENTS_QOS)
    assert graph.spin_until(lambda: acc.get_subscription_count() and
                            passage_pub.get_subscription_count() and
                            events_pub.get_subscription_count())
    start = time.time_ns()

    def feed(from_ns, to_ns, peak_at_ns=None):
        for t in range(from_ns, to_ns, 10_000_000):
            a = 6.0 if peak_at_ns is not None and abs(t - peak_at_ns) < 5_000_000 else 0.5
            acc.publish(conv.acceleration_msg(t, a))
            disp.publish(conv.displacement_msg(t, -0.002))
        graph.spin_for(0.05)

    feed(start - 200_000_000, start)                   # streams alive before the passage
    one_axle = Train('T', [0.0], [1e5])
    description = PassageDescription(one_axle, start, 100.0)
    passage_pub.publish(conv.passage_msg(description))
    for event in description.axle_events():       # the evidence that the train crossed
        events_pub.publish(conv.axle_event_msg(event))
    # window: 0.3 s on the deck + 2 periods of 3.183 Hz = 0.93 s; wait past it with no sample
    graph.spin_for(1.5)
    assert not probe.verdicts                          # still waiting for its samples
    end = start + 1_000_000_000
    feed(start, end + 100_000_000, peak_at_ns=start + 500_000_000)
    assert graph.spin_until(lambda: probe.verdicts, 5.0)
    verdict, stamp_ns = probe.verdicts[-1].verdict, probe.verdicts[-1].first_entry_ns
    assert stamp_ns == start
    assert verdict.peak_acceleration_m_per_s2 == pytest.approx(6.0)
    assert not verdict.passed and verdict.peak_source == 'stream'


@pytest.mark.ros
def test_exact_peaks_of_a_passage_include_the_previous_one_still_ringing(graph):
    # two short trains 0.2 s apart on bridge 1 (damping 1 %): the second passage's published
    # exact peak is that of the whole response in its window, checked against a dense
    # sampling of both passages as one train (an independent path through the library)
    from ved_bridge_sim.physics.solver import free_vibration_duration_s, passage_peaks
    simulator = graph.add(BridgeSimulator, scenario_file='bridge_1.yaml', passage_gap_s=0.3,
                          future_bound_s=5.0)
    _, events = _tester(graph)
    probe = graph.add(GraphProbe)
    assert graph.spin_until(lambda: events.get_subscription_count() and probe.acceleration)
    speed = 79.0
    offsets = np.array([0.0, 2.5, 20.0, 22.5])
    gap_s = (offsets[-1] + 30.0) / speed + 0.2
    start = simulator.get_clock().now().nanoseconds + 300_000_000
    for passage in range(2):
        for k, x in enumerate(offsets, start=1):
            stamp = start + int(round((passage * gap_s + x / speed) * 1e9))
            _send(events, f'T/axle_{k}', stamp, 190e3, speed)
    assert graph.spin_until(lambda: len(probe.peaks) >= 2, 15.0)
    second = probe.peaks[1].peaks
    system = paper_scenario('paper_bridge_1', False).modal_system()
    # the stamps are whole ns: use them as the independent reference does
    stamps = [(int(round((p * gap_s + x / speed) * 1e9))) / 1e9 for p in range(2) for x in offsets]
    both = Train('both', np.array(stamps) * speed, [190e3] * 8)
    t0 = stamps[4]
    end = stamps[-1] + 30.0 / speed + free_vibration_duration_s(system)
    dense = time_history(system, both, speed, times_s=np.linspace(t0, end, 200001))
    reference = np.abs(dense.acceleration_m_per_s2).max()
    assert reference <= second.peak_acceleration_m_per_s2 <= reference * (1 + 1e-5)
    alone = passage_peaks(system, Train('T', offsets, [190e3] * 4), speed)
    assert abs(second.peak_acceleration_m_per_s2 / alone.peak_acceleration_m_per_s2 - 1) > 0.05
