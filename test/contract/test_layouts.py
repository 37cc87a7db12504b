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
The contract's records and message layouts (contract/records.py, contract/layouts.py).

Every record is written into an rclpy message, serialised to CDR, decoded by ``mcap_ros2``
(a decoder we did not write, the one the report uses) and read back by the same layout:
the rclpy message and the decoded one must give the record that went in.
"""

from fractions import Fraction
from types import SimpleNamespace

from mcap_ros2._dynamic import generate_dynamic
import numpy as np
import pytest
from rclpy.serialization import serialize_message

from ved_bridge_sim.contract import layouts, NS_PER_S, ns_to_s, s_to_ns
from ved_bridge_sim.contract.records import (AxleEvent, entry_instant_ns, PassageDescription,
                                             PassagePeaksReport, StatusReport, VerdictReport)
from ved_bridge_sim.live.passages import matches
from ved_bridge_sim.nodes import conversions as conv
from ved_bridge_sim.physics.compliance import Level, PassageVerdict
from ved_bridge_sim.physics.solver import PassagePeaks
from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.recording.schemas import message_definition

T0_NS = 1_766_000_000 * NS_PER_S + 123_456_789


def decoded(msg, type_name):
    """Decode the message's CDR bytes with mcap_ros2 (dynamic classes, not rclpy's)."""
    decoder = generate_dynamic(type_name, message_definition(type_name))[type_name]
    return decoder(serialize_message(msg))


def both(msg, type_name):
    return msg, decoded(msg, type_name)


def test_an_axle_event_round_trips():
    event = AxleEvent('HSLM-A8', 17, T0_NS, 170e3, 79.58)
    for msg in both(conv.axle_event_msg(event), 'sensor_msgs/msg/JointState'):
        assert layouts.read_axle_events(msg) == [event]
        assert list(msg.position) == [0.0] and msg.header.frame_id == 'bridge_entrance'


def test_a_passage_description_round_trips_with_every_axle_instant():
    description = PassageDescription(hslm_a('A8'), T0_NS, 79.58)
    for msg in both(conv.passage_msg(description), 'sensor_msgs/msg/JointState'):
        back = layouts.read_passage(msg)
        assert back.first_entry_ns == T0_NS and back.speed_m_per_s == 79.58
        assert back.train_name == 'HSLM-A8' and back.n_axles == 38
        np.testing.assert_array_equal(back.train.axle_offsets_m,
                                      description.train.axle_offsets_m)
        np.testing.assert_array_equal(back.train.axle_loads_n, description.train.axle_loads_n)
        assert back.entry_instants_ns == description.entry_instants_ns
        # position[k] is the axle's position relative to the entrance at the stamp: -offset
        assert list(msg.position) == [-x for x in description.train.axle_offsets_m]


def test_malformed_passages_and_axle_events_are_refused_by_structure():
    def joint_state(names, n=None):
        n = len(names) if n is None else n
        return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=5, nanosec=0)),
                               name=names, position=[0.0] * n, velocity=[80.0] * n,
                               effort=[1e5] * n)
    with pytest.raises(ValueError, match='mixes trains'):
        layouts.read_passage(joint_state(['A/axle_1', 'B/axle_2']))
    with pytest.raises(ValueError, match='equal length'):
        layouts.read_passage(joint_state(['A/axle_1', 'A/axle_2'], n=1))
    with pytest.raises(ValueError, match='not of the form'):
        layouts.read_passage(joint_state(['/axle_1']))
    with pytest.raises(ValueError, match='equal non-zero length'):
        layouts.read_axle_events(joint_state([]))
    with pytest.raises(ValueError, match='not of the form'):
        layouts.read_axle_events(joint_state(['A/axle_0']))


def test_streams_are_z_up_in_messages_and_down_in_records():
    imu = conv.acceleration_msg(T0_NS, 2.5)
    assert imu.linear_acceleration.z == -2.5 and imu.orientation_covariance[0] == -1.0
    point = conv.displacement_msg(T0_NS, 0.012)
    assert point.point.z == -0.012
    for msg in both(imu, 'sensor_msgs/msg/Imu'):
        assert layouts.read_acceleration(msg) == (T0_NS, 2.5)
    for msg in both(point, 'geometry_msgs/msg/PointStamped'):
        assert layouts.read_displacement(msg) == (T0_NS, 0.012)
    measured = conv.acceleration_msg(T0_NS, -0.3, 'accelerometer_midspan', axis='y')
    assert measured.linear_acceleration.y == 0.3 and measured.linear_acceleration.z == 0.0
    assert layouts.read_acceleration(decoded(measured, 'sensor_msgs/msg/Imu'), 'y') == (
        T0_NS, -0.3)


def test_a_wheel_detector_pulse_round_trips():
    for msg in both(conv.pulse_msg('D2', T0_NS, T0_NS + 7), 'sensor_msgs/msg/TimeReference'):
        assert layouts.read_pulse(msg) == ('D2', T0_NS)
        assert layouts.read_stamp(msg.header.stamp) == T0_NS + 7


@pytest.mark.parametrize('reason, seen', [('', 38), ('13 of 38 axles seen', 13)])
def test_passage_peaks_round_trip(reason, seen):
    peaks = PassagePeaks(7.538, ns_to_s(T0_NS) + 4.2, -0.0211, 0.02366,
                         ns_to_s(T0_NS) + 4.3, 1.25)
    report = PassagePeaksReport('HSLM-A8', 286.5, T0_NS, peaks, seen, 38, reason)
    for msg in both(conv.passage_peaks_msg(report), 'diagnostic_msgs/msg/DiagnosticArray'):
        assert layouts.read_peaks(msg) == report
        assert layouts.level_of(msg.status[0].level) == (Level.WARN if reason else Level.OK)


@pytest.mark.parametrize('peak, reason, outcome, level', [
    (3.0, '', 'pass', Level.OK), (4.0, '', 'fail', Level.ERROR),
    (3.0, 'exact peaks not received', 'incomplete', Level.WARN)])
def test_verdicts_round_trip_with_their_level(peak, reason, outcome, level):
    verdict = PassageVerdict('HSLM-A2', 220.0, peak, 12.5, 0.0017, 3.5, 0.0333, 'exact', reason,
                             2)
    report = VerdictReport(verdict, T0_NS)
    for msg in both(conv.verdict_msg(report), 'diagnostic_msgs/msg/DiagnosticArray'):
        back = layouts.read_verdict(msg)
        assert back == report and back.verdict.outcome == outcome
        assert layouts.level_of(msg.status[0].level) == level


def test_a_verdict_whose_word_contradicts_its_numbers_is_refused():
    verdict = PassageVerdict('T', 100.0, 4.0, 1.0, 0.001, 3.5, 0.05)
    msg = conv.verdict_msg(VerdictReport(verdict, T0_NS))
    for kv in msg.status[0].values:
        if kv.key == 'Verdict':
            kv.value = 'pass'
    with pytest.raises(ValueError, match="verdict 'pass' contradicts"):
        layouts.read_verdict(msg)


def test_statuses_round_trip_and_the_twin_layout_keeps_ten_digits():
    reports = [StatusReport('a: b', Level.STALE, 'no data', (('Samples (-)', '0'),), 'deck'),
               layouts.status_report('twin: passage', 'WARN', 'm', {'n0 (Hz)': 1 / 3, 'x': 'y'},
                                     'accelerometer_midspan')]
    assert reports[1].values == (('n0 (Hz)', '0.3333333333'), ('x', 'y'))
    for msg in both(conv.status_msg(reports, T0_NS), 'diagnostic_msgs/msg/DiagnosticArray'):
        assert layouts.read_statuses(msg) == reports
        assert layouts.read_statuses(msg, 'a: b') == reports[:1]
        assert layouts.read_stamp(msg.header.stamp) == T0_NS


def test_the_entry_instant_rule_is_the_nearest_ns_on_random_trains():
    # the exact instant first + offset / speed, rounded to the nearest ns in rational
    # arithmetic; the rule rounds the float quotient, so they may differ by 1 ns at a tie
    rng = np.random.default_rng(7)
    for _ in range(2000):
        offset = float(rng.uniform(0.0, 5000.0))
        speed = float(rng.uniform(0.28, 277.0))
        exact = T0_NS + round(Fraction(offset) / Fraction(speed) * NS_PER_S)
        assert abs(entry_instant_ns(T0_NS, offset, speed) - exact) <= 1


def test_a_description_and_its_axle_events_agree_on_every_instant():
    rng = np.random.default_rng(3)
    for _ in range(200):
        offsets = np.concatenate([[0.0], np.cumsum(rng.uniform(0.0, 30.0, rng.integers(0, 40)))])
        train = Train('T', offsets, rng.uniform(5e4, 2.5e5, offsets.size))
        description = PassageDescription(train, T0_NS, float(rng.uniform(1.0, 120.0)))
        events = description.axle_events()
        assert [e.stamp_ns for e in events] == list(description.entry_instants_ns)
        assert [description.entry_ns(k) for k in range(1, train.n_axles + 1)] == [
            e.stamp_ns for e in events]
        # what the publisher sends is what the simulator matches to its description
        sent = [layouts.read_axle_events(conv.axle_event_msg(e))[0] for e in events]
        assert all(matches(description, e) for e in sent)
        exit_s = Fraction(float(offsets[-1] + 30.0)) / Fraction(description.speed_m_per_s)
        assert abs(description.exit_ns(30.0) - T0_NS - round(exit_s * NS_PER_S)) <= 1
        assert description.last_entry_ns == events[-1].stamp_ns


def test_seconds_and_nanoseconds_convert_once_to_the_nearest_ns():
    assert s_to_ns(1.5) == 1_500_000_000 and s_to_ns(-0.25) == -250_000_000
    assert s_to_ns(1e-10) == 0 and s_to_ns(6e-10) == 1
    assert ns_to_s(2_500_000_000) == 2.5
