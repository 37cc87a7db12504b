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
The compliance monitor node on bad and partial input and on a scenario.

in-process nodes with a private context; the rules themselves are test_monitor.py.
"""

import math
import time

import pytest
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from ved_bridge_sim.contract.records import PassageDescription, PassagePeaksReport
from ved_bridge_sim.nodes import conversions as conv
from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.compliance_monitor import ComplianceMonitor, STATUS_NAME
from ved_bridge_sim.nodes.probe import GraphProbe, spin_until
from ved_bridge_sim.physics.bridge import bridge_preset
from ved_bridge_sim.physics.compliance import Level
from ved_bridge_sim.physics.solver import PassagePeaks
from ved_bridge_sim.physics.trains import hslm_a

pytestmark = pytest.mark.ros

FIRST_NS = 1_700_000_000 * 1_000_000_000


@pytest.fixture
def nodes(context):
    executor = SingleThreadedExecutor(context=context)
    made = []

    def add(factory, **params):
        node = factory(context=context,
                       parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        made.append(node)
        executor.add_node(node)
        return node

    add.executor = executor
    add.spin_until = lambda condition, timeout_s=10.0: spin_until(executor, condition,
                                                                  timeout_s)
    yield add
    for node in made:
        node.destroy_node()
    executor.shutdown()


def _tester(context):
    node = rclpy.create_node('monitor_tester', context=context)
    passage = node.create_publisher(topics.PASSAGE.msg_type, topics.PASSAGE.name,
                                    topics.PASSAGE.qos)
    peaks = node.create_publisher(topics.PASSAGE_PEAKS.msg_type, topics.PASSAGE_PEAKS.name,
                                  topics.PASSAGE_PEAKS.qos)
    return node, passage, peaks


def _passage_msg(speed_m_per_s, first_ns=FIRST_NS):
    description = PassageDescription(hslm_a('A8'), first_ns, 80.0)
    msg = conv.passage_msg(description)
    msg.velocity = [speed_m_per_s] * len(msg.velocity)
    return msg


@pytest.mark.slow
@pytest.mark.parametrize('speed', [0.0, math.nan])
def test_a_bad_latched_passage_is_rejected_and_the_monitor_lives(context, nodes, capfd, speed):
    # the description is latched: a monitor started after it gets it at once (a restarted
    # monitor crashed on it again and again)
    tester, passage_pub, _ = _tester(context)
    nodes(lambda **kw: tester)
    passage_pub.publish(_passage_msg(speed))
    monitor = nodes(ComplianceMonitor, diagnostic_period_s=0.1, peaks_wait_s=6.0)
    probe = nodes(GraphProbe, streams=False)

    def rejected():
        values = probe.status_values(STATUS_NAME)
        return values is not None and values['Rejected passages'] == '1'

    assert nodes.spin_until(rejected)
    err = capfd.readouterr().err
    assert (f'passage description rejected: speed_m_per_s must be finite and in '
            f'[0.277778, 277.778] m/s, got {speed!r}') in err
    # alive, and a valid passage after it is judged: long past, its exact peaks never come
    # (6 s of wall time), with no stream, incomplete
    passage_pub.publish(_passage_msg(80.0, FIRST_NS + 10**9))
    assert nodes.spin_until(lambda: probe.verdicts, 30.0)
    report, = probe.verdicts
    verdict, first_ns = report.verdict, report.first_entry_ns
    assert first_ns == FIRST_NS + 10**9 and verdict.outcome == 'incomplete'
    assert verdict.incomplete_reason == (
        'exact peaks not received within peaks_wait_s = 6 s (wall time) of the window end; '
        'acceleration stream missing; displacement stream missing')
    assert monitor.level == Level.STALE


def test_a_partial_peaks_report_gives_an_incomplete_verdict(context, nodes):
    # the train publisher killed after 13 of 38 axles: the simulator's peaks of 13 axles
    # (2.997 m/s^2, under the 3.5 limit) used to pass
    tester, passage_pub, peaks_pub = _tester(context)
    nodes(lambda **kw: tester)
    nodes(ComplianceMonitor, scenario_file='bridge_1.yaml')
    probe = nodes(GraphProbe, streams=False)
    assert nodes.spin_until(lambda: passage_pub.get_subscription_count() >= 2
                            and peaks_pub.get_subscription_count() >= 1)
    passage_pub.publish(_passage_msg(80.0))
    reason = 'saw 13 of 38 axles (no axle for passage_gap_s = 2 s)'
    report = PassagePeaksReport(
        'HSLM-A8', 286.5, FIRST_NS,
        PassagePeaks(2.997, FIRST_NS / 1e9 + 1.0, 0.001, 0.01, FIRST_NS / 1e9 + 1.1, 0.5),
        axles_seen=13, axles_expected=38, incomplete_reason=reason)
    assert nodes.spin_until(lambda: probe.passages)
    peaks_pub.publish(conv.passage_peaks_msg(report))
    assert nodes.spin_until(lambda: probe.verdicts)
    report, = probe.verdicts
    verdict, first_ns = report.verdict, report.first_entry_ns
    assert first_ns == FIRST_NS
    assert verdict.outcome == 'incomplete' and not verdict.passed
    assert verdict.incomplete_reason == reason and verdict.peak_source == 'exact'
    assert verdict.peak_acceleration_m_per_s2 == 2.997
    # and on /diagnostics, in the monitor's status published with the verdict
    assert nodes.spin_until(
        lambda: (probe.status_values(STATUS_NAME) or {}).get('Verdicts incomplete') == '1')
    assert probe.status_values(STATUS_NAME)['Last incomplete reason'] == reason


def test_the_scenario_deck_is_what_the_parameters_show_and_the_limits_use(nodes):
    # bridge 2 (9.7 m): the parameters (ros2 param get, the recorder) show the values in use,
    # even when a parameters file also gives the defaults of another deck
    bridge = bridge_preset('paper_bridge_2')
    monitor = nodes(ComplianceMonitor, scenario_file='bridge_2.yaml', span_m=30.0,
                    first_frequency_hz=3.183, diagnostic_period_s=0.1)
    probe = nodes(GraphProbe, streams=False)
    assert monitor.get_parameter('span_m').value == pytest.approx(9.70, rel=1e-12)
    assert monitor.get_parameter('first_frequency_hz').value == pytest.approx(
        bridge.natural_frequency_hz(1), rel=1e-12)
    assert monitor.get_parameter('third_frequency_hz').value == pytest.approx(
        bridge.natural_frequency_hz(3), rel=1e-12)
    result = monitor.set_parameters([Parameter('span_m', value=30.0)])[0]
    assert not result.successful and 'read-only' in result.reason
    assert nodes.spin_until(lambda: probe.status_values(STATUS_NAME))
    values = probe.status_values(STATUS_NAME)
    assert float(values['Span (m)']) == pytest.approx(9.70, rel=1e-12)
    assert float(values['Displacement limit (m)']) == pytest.approx(9.70 / 600.0, rel=1e-12)
    # without a scenario the parameters are what was given
    plain = nodes(ComplianceMonitor, span_m=12.0)
    assert plain.get_parameter('span_m').value == 12.0


def test_axle_events_are_counted_only_from_a_topic_given(nodes):
    # not subscribed by default: a subscriber would count towards the train publisher's
    # min_subscribers, which waits for the simulator
    monitor = nodes(ComplianceMonitor)
    assert monitor.count_subscribers(topics.AXLE_EVENTS.name) == 0
    # stream verdicts need axle evidence: without its topic, refused at start in one line
    with pytest.raises(InvalidParameterValueException,
                       match='use_exact_peaks false needs axle_events_topic'):
        nodes(ComplianceMonitor, use_exact_peaks=False)
    counting = nodes(ComplianceMonitor, axle_events_topic=topics.AXLE_EVENTS.name,
                     use_exact_peaks=False)
    assert nodes.spin_until(lambda: monitor.count_subscribers(topics.AXLE_EVENTS.name) == 1)
    assert counting.set_parameters([Parameter('use_exact_peaks', value=True)])[0].successful
    # and at run time: a monitor without the topic may not switch to stream verdicts
    result = monitor.set_parameters([Parameter('use_exact_peaks', value=False)])[0]
    assert not result.successful and 'needs axle_events_topic' in result.reason
    # nor may it wait for exact peaks less than the simulator may wait for an axle
    result = monitor.set_parameters([Parameter('peaks_wait_s', value=1.0)])[0]
    assert not result.successful


def test_nan_samples_are_counted_on_diagnostics_and_never_hide_an_exceedance(context, nodes):
    # NaN accelerations with a displacement at 120 % of L/600 (30 m: 50 mm): ERROR, not OK
    nodes(ComplianceMonitor, diagnostic_period_s=0.1)
    probe = nodes(GraphProbe, streams=False)
    tester = rclpy.create_node('stream_tester', context=context)
    nodes(lambda **kw: tester)
    acc = tester.create_publisher(topics.ACCELERATION.msg_type, topics.ACCELERATION.name,
                                  topics.STREAM_QOS)
    disp = tester.create_publisher(topics.DISPLACEMENT.msg_type, topics.DISPLACEMENT.name,
                                   topics.STREAM_QOS)
    assert nodes.spin_until(lambda: acc.get_subscription_count()
                            and disp.get_subscription_count())
    start = time.time_ns()
    for k in range(50):
        acc.publish(conv.acceleration_msg(start + k * 5_000_000, math.nan))
        disp.publish(conv.displacement_msg(start + k * 5_000_000, 1.2 * 0.05))
    stamp = start + 50 * 5_000_000
    acc.publish(conv.acceleration_msg(stamp, 1.0))
    acc.publish(conv.acceleration_msg(stamp, 1.0))                  # a duplicate

    def counted():
        values = probe.status_values(STATUS_NAME) or {}
        return values.get('Rejected acceleration samples') == '51'

    assert nodes.spin_until(counted)
    values = probe.status_values(STATUS_NAME)
    assert probe.statuses[STATUS_NAME][-1].level == Level.ERROR
    assert values['Non-finite samples'] == '50'
    assert values['Out-of-order samples (duplicate or backward)'] == '1'
    assert values['Samples accepted'] == '51'


def test_a_level_change_on_span_2_of_a_viaduct_is_published_at_once(context, nodes):
    # the diagnostic period is 60 s: only the immediate publication of a level change can
    # bring span 2's ERROR within the wait. Before: only span 1's changes were published at
    # once, the other spans' waited for the period.
    from ved_bridge_sim.contract import ACCELERATION, span_topic_name

    nodes(ComplianceMonitor, scenario_file='viaduct_three_spans.yaml', diagnostic_period_s=60.0)
    probe = nodes(GraphProbe, streams=False)
    tester = rclpy.create_node('span_stream_tester', context=context)
    nodes(lambda **kw: tester)
    acc = tester.create_publisher(topics.ACCELERATION.msg_type,
                                  span_topic_name(ACCELERATION.name, 2), topics.STREAM_QOS)
    assert nodes.spin_until(lambda: acc.get_subscription_count())
    start = time.time_ns()
    for k in range(50):
        acc.publish(conv.acceleration_msg(start + k * 5_000_000, 5.0))   # over 3.5 m/s^2

    def span_2_error():
        reports = probe.statuses.get(f'{STATUS_NAME} (span 2)', [])
        return any(r.level == Level.ERROR for r in reports)

    assert nodes.spin_until(span_2_error, timeout_s=20.0)
    span_1 = probe.statuses.get(STATUS_NAME, [])
    assert not any(r.level == Level.ERROR for r in span_1)
