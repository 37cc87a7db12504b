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
Verdicts are logged at the level they deserve.

A failed limit at ERROR, an incomplete verdict at WARN, a pass at INFO, so that a console
filtered to warnings shows every passage that needs a look. Checked on /rosout, the log records
that crossed the rclpy graph, with the levels of rcl_interfaces/msg/Log (INFO 20, WARN 30, ERROR
40).
"""

import pytest
from rcl_interfaces.msg import Log
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from ved_bridge_sim.contract.records import PassageDescription, PassagePeaksReport
from ved_bridge_sim.nodes import conversions as conv
from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.compliance_monitor import ComplianceMonitor
from ved_bridge_sim.nodes.probe import GraphProbe, spin_until
from ved_bridge_sim.physics.solver import PassagePeaks
from ved_bridge_sim.physics.trains import hslm_a

pytestmark = pytest.mark.ros

FIRST_NS = 1_700_000_000 * 1_000_000_000
ACCELERATION_LIMIT_M_PER_S2 = 3.5          # EN 1990 A2.4.4.2.1(4)P, ballasted (bridge_1.yaml)
# (acceleration [m/s^2], incomplete reason, expected /rosout level, expected outcome)
CASES = [
    (2.0, '', Log.INFO, 'pass'),
    (4.2, '', Log.ERROR, 'fail'),
    (2.997, 'saw 13 of 38 axles (no axle for passage_gap_s = 2 s)', Log.WARN, 'incomplete'),
    # 13 axles already beyond the limit: the missing ones cannot bring it back
    (4.2, 'saw 13 of 38 axles (no axle for passage_gap_s = 2 s)', Log.ERROR, 'incomplete'),
]


def test_fail_is_error_incomplete_is_warn_pass_is_info(context):
    executor = SingleThreadedExecutor(context=context)
    tester = rclpy.create_node('verdict_log_tester', context=context)
    monitor = ComplianceMonitor(context=context, parameter_overrides=[
        Parameter('scenario_file', value='bridge_1.yaml')])
    probe = GraphProbe(context=context, parameter_overrides=[
        Parameter('streams', value=False)])
    for node in (tester, monitor, probe):
        executor.add_node(node)
    records = []
    tester.create_subscription(Log, '/rosout', records.append, QoSProfile(depth=1000))
    passage_pub = tester.create_publisher(topics.PASSAGE.msg_type, topics.PASSAGE.name,
                                          topics.PASSAGE.qos)
    peaks_pub = tester.create_publisher(topics.PASSAGE_PEAKS.msg_type,
                                        topics.PASSAGE_PEAKS.name, topics.PASSAGE_PEAKS.qos)
    try:
        assert spin_until(executor, lambda: passage_pub.get_subscription_count() >= 2
                          and peaks_pub.get_subscription_count() >= 1, 10.0)
        for i, (acceleration, reason, _, _) in enumerate(CASES):
            first_ns = FIRST_NS + i * 100 * 10**9
            passage = conv.passage_msg(PassageDescription(hslm_a('A8'), first_ns, 80.0))
            passage_pub.publish(passage)
            assert spin_until(executor, lambda: len(probe.passages) > i, 10.0)
            t0_s = first_ns / 1e9
            peaks_pub.publish(conv.passage_peaks_msg(PassagePeaksReport(
                'HSLM-A8', 288.0, first_ns,
                PassagePeaks(acceleration, t0_s + 1.0, 0.001, 0.01, t0_s + 1.1, 0.5),
                axles_seen=13 if reason else 38, axles_expected=38, incomplete_reason=reason)))
            assert spin_until(executor, lambda: len(probe.verdicts) > i, 10.0)

        def verdict_records():
            return [r for r in records
                    if r.name == 'compliance_monitor' and r.msg.startswith('verdict ')]

        assert spin_until(executor, lambda: len(verdict_records()) == len(CASES), 10.0)
    finally:
        for node in (tester, monitor, probe):
            node.destroy_node()
        executor.shutdown()
    assert [r.verdict.outcome for r in probe.verdicts] == [c[3] for c in CASES]
    logged = verdict_records()
    assert [(r.level, r.msg.split(':')[0]) for r in logged] == [
        (level, f'verdict {outcome}') for _, _, level, outcome in CASES]
    assert f'(limit {ACCELERATION_LIMIT_M_PER_S2:g})' in logged[1].msg
    assert logged[2].msg.endswith('; saw 13 of 38 axles (no axle for passage_gap_s = 2 s)')
    assert logged[3].msg.endswith('(a limit is exceeded on the data seen)')
    # a console filtered to warnings (--log-level WARN) shows the last three, not the pass
    assert [r.level >= Log.WARN for r in logged] == [False, True, True, True]
