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

"""Readiness rules without ROS (live/readiness.py): nodes by name, not subscriber counts."""

import pytest

from ved_bridge_sim.live.readiness import missing, parse_wait_for, Requirement

EVENTS = '/train/axle_events'
ACC = '/bridge/midspan/acceleration'


def test_entries_name_a_node_and_optionally_a_topic():
    assert parse_wait_for(['bridge_simulator', f'mcap_recorder:{ACC}', 'bridge_simulator'],
                          EVENTS) == (Requirement('bridge_simulator', EVENTS),
                                      Requirement('mcap_recorder', ACC))


@pytest.mark.parametrize('entry, text', [
    ('mcap_recorder:', 'has an empty topic'),
    ('bad name', "'bad name' is not a node name"),
    (':/x', "'' is not a node name"),
])
def test_bad_entries_are_refused_with_the_rule(entry, text):
    with pytest.raises(ValueError, match='wait_for_nodes entry') as error:
        parse_wait_for([entry], EVENTS)
    assert text in str(error.value) and 'node or node:/topic' in str(error.value)


def test_a_recorder_started_first_is_not_taken_for_the_simulator():
    # the publisher once counted the recorder as the subscriber it waited for
    wanted = parse_wait_for(['bridge_simulator'], EVENTS)
    subscribers = {EVENTS: [('mcap_recorder', '/')]}
    assert missing(wanted, subscribers) == [Requirement('bridge_simulator', EVENTS)]
    subscribers[EVENTS].append(('bridge_simulator', '/'))
    assert missing(wanted, subscribers) == []


def test_nodes_match_by_name_or_fully_qualified_name():
    subscribers = {ACC: [('mcap_recorder', '/site')]}
    assert missing(parse_wait_for([f'/site/mcap_recorder:{ACC}'], EVENTS), subscribers) == []
    assert missing(parse_wait_for([f'mcap_recorder:{ACC}'], EVENTS), subscribers) == []
    assert missing(parse_wait_for([f'/other/mcap_recorder:{ACC}'], EVENTS), subscribers)
    # subscribed to the axle events only: a stream topic is still missing
    assert missing(parse_wait_for([f'mcap_recorder:{ACC}'], EVENTS),
                   {EVENTS: [('mcap_recorder', '/')]})
