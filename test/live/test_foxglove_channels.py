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

"""live/foxglove_channels.py without ROS: parameter names, values by their ROS type, watchers."""

import pytest

from ved_bridge_sim.live.foxglove_channels import (coerce_value, OverflowNotices,
                                                   parameter_name, ServerCounters,
                                                   split_parameter_name, status_values, Watchers)

NODES = ('compliance_monitor', 'bridge_simulator')


def test_names_follow_foxglove_bridge_and_round_trip():
    assert parameter_name('compliance_monitor', 'lowpass') == '/compliance_monitor.lowpass'
    assert split_parameter_name('/compliance_monitor.lowpass', NODES) == (
        'compliance_monitor', 'lowpass')
    # a dotted ROS parameter name keeps its dots after the node's
    assert split_parameter_name('/bridge_simulator.qos.depth', NODES) == (
        'bridge_simulator', 'qos.depth')


@pytest.mark.parametrize('name', ['/compliance_monitor', '/train_publisher.speed_kmh',
                                  'lowpass', '/compliance_monitor.'])
def test_a_name_outside_the_served_nodes_is_refused_with_the_rule(name):
    with pytest.raises(ValueError, match=r'/<node>\.<parameter> with <node> one of '
                       r"\['bridge_simulator', 'compliance_monitor'\]"):
        split_parameter_name(name, NODES)


@pytest.mark.parametrize('ros_type, value, expected', [
    ('double', 3, 3.0), ('double', 2.5, 2.5), ('integer', 4.0, 4), ('integer', 7, 7),
    ('bool', True, True), ('string', 'A8', 'A8'),
    ('double_array', [1, 2.5], [1.0, 2.5]), ('string_array', [], []),
])
def test_values_take_the_parameters_type(ros_type, value, expected):
    got = coerce_value('/n.p', ros_type, value)
    assert got == expected and type(got) is type(expected)
    if isinstance(got, list) and got:
        assert all(type(g) is float for g in got)


@pytest.mark.parametrize('ros_type, value, rule', [
    ('double', 'long', 'expected a number (double)'),
    ('double', True, 'expected a number (double)'),      # a bool is not a number
    ('double', float('nan'), 'expected a finite number'),
    ('integer', 2.5, 'expected an integer'),
    ('bool', 1, 'expected true or false'),
    ('string', 3, 'expected a string'),
    ('double_array', 3.0, 'expected a list (double_array)'),
    ('integer_array', [1, 'x'], 'expected a number (integer)'),
    ('byte_array', [1], "parameters of type 'byte_array' cannot be set from Foxglove"),
])
def test_a_wrong_value_names_the_parameter_the_value_and_the_rule(ros_type, value, rule):
    with pytest.raises(ValueError) as error:
        coerce_value('/compliance_monitor.hold_time_s', ros_type, value)
    assert str(error.value) == (f'parameter /compliance_monitor.hold_time_s: {value!r} '
                                f'refused: {rule}')


def test_watchers_say_when_a_topic_starts_and_stops_being_watched():
    w = Watchers()
    assert w.add(1, '/a') is True           # first watcher: subscribe
    assert w.add(2, '/a') is False
    assert w.add(1, '/b') is True
    assert w.topics() == {'/a', '/b'} and w.clients() == {1, 2}
    assert w.remove(1, '/a') is False       # client 2 still watches
    assert w.remove(3, '/a') is False       # never watched it
    assert w.remove(2, '/a') is True        # last one gone: unsubscribe
    assert w.remove(2, '/a') is False
    assert w.topics() == {'/b'} and w.clients() == {1}


def test_status_values_carry_counts_per_topic():
    counters = ServerCounters()
    counters.forwarded('/a', 100)
    counters.forwarded('/a', 50)
    counters.refused('parameter /n.p: 1 refused: expected a string')
    values = dict(status_values('127.0.0.1:8765', {'/a'}, 1, 1024, counters, ['/a', '/b']))
    assert values['Forwarded /a (messages)'] == '2'
    assert values['Forwarded /b (messages)'] == '0'
    assert values['Bytes forwarded (B)'] == '150'
    assert values['Parameter refusals'] == '1'
    assert values['Last refusal'] == 'parameter /n.p: 1 refused: expected a string'
    assert values['Dropped messages'].startswith('not counted')


def test_overflow_notices_say_only_what_the_sdks_one_notice_proves():
    notices = OverflowNotices()
    assert notices.drops(0) == (False, 'none: no client send queue has overflowed (foxglove-sdk '
                                       'reports the first overflow of the process)')
    assert not notices.record('Registered client 127.0.0.1:1', 5.0)
    assert notices.record('outbox for client 127.0.0.1:48798 full', 12.5)
    dropped, text = notices.drops(0)
    assert dropped and text.startswith('yes: the send queue of client 127.0.0.1:48798 '
                                       'overflowed at wall time 12.500 s')
    # a server started after the process's one notice cannot say "none"
    assert notices.drops(1) == (False, 'not observable: foxglove-sdk reports one send-queue '
                                       'overflow per process, and this process reported it '
                                       'before this server started')
    hidden = OverflowNotices()
    hidden.observing = "FOXGLOVE_LOG_LEVEL=error hides the SDK's notice"
    assert hidden.drops(0)[1].startswith('not observed: FOXGLOVE_LOG_LEVEL=error')
