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
Passage completeness without ROS (live/passages.py).

Which axles belong to which passage, when it closes, and why it is partial. Times are integer
ns.
"""

import pytest

from ved_bridge_sim.contract.records import AxleEvent as Axle, PassageDescription
from ved_bridge_sim.live.passages import NO_DESCRIPTION, PassageTracker
from ved_bridge_sim.physics.trains import hslm_a, Train

S = 1_000_000_000
SPAN_M = 30.0
FREE_NS = 600_000_000
GAP_NS = 2 * S
SPEED = 79.58                         # 286.5 km/h


def a8(first_ns):
    """HSLM-A8 (38 axles) described with its first axle entering at first_ns."""
    train = hslm_a('A8')
    return train, description_from_offsets('HSLM-A8', first_ns, train.axle_offsets_m, SPEED)


def description_from_offsets(name, first_ns, offsets_m, speed_m_per_s):
    """Describe axles at ``offsets_m`` behind the first, loads 1e5 N."""
    return PassageDescription(Train(name, offsets_m, [1e5] * len(offsets_m)), first_ns,
                              speed_m_per_s)


def axles_of(description, indices):
    loads = hslm_a('A8').axle_loads_n
    return [Axle(description.train_name, k, description.entry_instants_ns[k - 1],
                 float(loads[k - 1]), SPEED)
            for k in indices]


def feed(tracker, axles):
    for axle in axles:
        passage, _ = tracker.place(axle)
        assert passage is not None
        tracker.add(passage, axle)


def close_all(tracker):
    (passage,) = tracker.due(10**15)
    return passage


def test_a_whole_described_passage_is_complete():
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS)
    tracker.listen_from(1 * S)
    _, d = a8(10 * S)
    assert tracker.describe(d) == 'opened'
    feed(tracker, axles_of(d, range(1, 39)))
    # closes at the last exit plus the free-vibration duration, not before
    last_exit = d.entry_instants_ns[-1] + round(SPAN_M / SPEED * 1e9)
    assert tracker.next_close_ns() == last_exit + FREE_NS
    assert tracker.due(last_exit + FREE_NS) == []
    passage = close_all(tracker)
    assert (passage.axles_seen, passage.axles_expected) == (38, 38)
    assert passage.incomplete_reason(tracker.listening_since_ns) == ''


def test_publisher_killed_after_13_of_38_axles_is_partial():
    # the simulator once published "exact" peaks of 13 axles as if they were the train's
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS)
    tracker.listen_from(1 * S)
    _, d = a8(10 * S)
    tracker.describe(d)
    feed(tracker, axles_of(d, range(1, 14)))
    # the simulator's samples wait at axle 14 (the watermark) until it comes or is given up
    hold = tracker.hold()
    assert (hold.axle_index, hold.until_ns) == (14, d.entry_instants_ns[13])
    tracker.give_up(hold, 'axle 14 never came')
    assert tracker.hold() is None                 # nor any later axle of that passage
    # it closes at the described end: by then every axle it will have is in
    described_end = d.entry_instants_ns[-1] + round(SPAN_M / SPEED * 1e9) + FREE_NS
    assert tracker.next_close_ns() == described_end
    passage = close_all(tracker)
    assert (passage.axles_seen, passage.axles_expected) == (13, 38)
    assert passage.incomplete_reason(tracker.listening_since_ns) == (
        '13 of 38 axles seen; axle 14 never came')
    assert passage.first_entry_ns == d.first_entry_ns


def test_simulator_started_after_the_passage_began_is_partial():
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS)
    _, d = a8(10 * S)
    tracker.listen_from(d.entry_instants_ns[20] + 1)          # the latched description comes late
    tracker.describe(d)
    # the axles that entered before it listened were missed, not late: nobody waits for them
    assert tracker.hold().axle_index == 22
    feed(tracker, axles_of(d, range(22, 39)))
    passage = close_all(tracker)
    assert passage.incomplete_reason(tracker.listening_since_ns) == (
        'simulator started after the passage began: 17 of 38 axles seen')
    # stamped with the description's first entry (the monitor matches by it)
    assert passage.first_entry_ns == d.first_entry_ns


def test_a_described_passage_with_no_axle_is_reported_with_zero_seen():
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS)
    _, d = a8(10 * S)
    tracker.listen_from(d.entry_instants_ns[-1])
    tracker.describe(d)
    passage = close_all(tracker)
    assert passage.axles_seen == 0
    assert '0 of 38 axles seen' in passage.incomplete_reason(tracker.listening_since_ns)


def test_a_description_of_a_passage_that_ended_before_the_start_is_ignored():
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS)
    _, d = a8(10 * S)
    tracker.listen_from(100 * S)
    assert tracker.describe(d).startswith('ended')
    assert tracker.open == [] and tracker.ignored_descriptions == 1


def test_the_description_may_arrive_after_the_first_axles():
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS)
    tracker.listen_from(1 * S)
    _, d = a8(10 * S)
    feed(tracker, axles_of(d, range(1, 3)))
    assert tracker.describe(d) == 'matched'
    feed(tracker, axles_of(d, range(3, 39)))
    passage = close_all(tracker)
    assert passage.incomplete_reason(tracker.listening_since_ns) == ''


@pytest.mark.parametrize('indices, reason', [
    (range(1, 6), NO_DESCRIPTION),
    (range(3, 6), f'{NO_DESCRIPTION}; first axle(s) missed: axle indices start at 3')])
def test_without_a_description_the_gap_rule_closes_a_passage_marked_incomplete(indices,
                                                                               reason):
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS)
    tracker.listen_from(1 * S)
    _, d = a8(10 * S)
    feed(tracker, axles_of(d, indices))
    last = d.entry_instants_ns[indices[-1] - 1]
    assert tracker.next_close_ns() == max(last + GAP_NS,
                                          last + round(SPAN_M / SPEED * 1e9) + FREE_NS)
    passage = close_all(tracker)
    assert passage.axles_expected is None
    assert passage.incomplete_reason(tracker.listening_since_ns) == reason


def test_an_axle_not_at_its_described_instant_is_not_taken_for_it():
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS)
    tracker.listen_from(1 * S)
    _, d = a8(10 * S)
    tracker.describe(d)
    (stray,) = axles_of(d, [2])
    stray = Axle(stray.train, 2, stray.stamp_ns + 5_000_000, stray.load_n, SPEED)
    passage, _ = tracker.place(stray)
    assert passage.description is None


def test_a_flood_of_passages_is_shed_beyond_the_bound_and_counted():
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS, max_open=4)
    tracker.listen_from(1 * S)
    for k in range(100):                 # single-axle passages 0.5 ms apart
        axle = Axle('T', 1, 10 * S + k * 500_000, 1e5, SPEED)
        passage, new = tracker.place(axle)
        if passage is not None:
            assert new
            tracker.add(passage, axle)
    assert len(tracker.open) == 4 and tracker.shed_axles == 96
    assert all('96 axle event(s) shed under overload' in p.incomplete_reason(1)
               for p in tracker.open)
    # once the flood is over its passages close, and a new passage is complete again
    flood = tracker.due(10**15)
    assert len(flood) == 4 and tracker.open == []
    _, d = a8(100 * S)
    tracker.describe(d)
    feed(tracker, axles_of(d, range(1, 39)))
    assert close_all(tracker).incomplete_reason(1) == ''


def test_descriptions_beyond_the_bound_are_shed():
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS, max_open=2)
    tracker.listen_from(1 * S)
    outcomes = [tracker.describe(a8((10 + k) * S)[1]) for k in range(3)]
    assert outcomes[:2] == ['opened', 'opened'] and outcomes[2].startswith('shed')
    assert tracker.shed_descriptions == 1


def test_an_engine_reset_marks_the_open_passages():
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS)
    tracker.listen_from(1 * S)
    _, d = a8(10 * S)
    tracker.describe(d)
    feed(tracker, axles_of(d, range(1, 39)))
    tracker.open[0].context = object()
    tracker.engine_reset()
    passage = close_all(tracker)
    assert passage.context is None
    assert passage.incomplete_reason(1) == 'engine reset during the passage'


def test_after_a_clock_reset_listening_starts_again():
    # the clock went back (a simulated time line restarted): new passages are not "missed"
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS)
    tracker.listen_from(1000 * S)
    assert tracker.clear() == 0
    tracker.listen_from(5 * S)
    _, d = a8(10 * S)
    tracker.describe(d)
    feed(tracker, axles_of(d, range(1, 39)))
    assert close_all(tracker).incomplete_reason(tracker.listening_since_ns) == ''


def test_the_watermark_is_the_earliest_awaited_axle_less_the_track_reach():
    # two passages described; the hold is the earliest first load of an axle not yet in
    lead_m = 1.5
    tracker = PassageTracker(SPAN_M, FREE_NS, GAP_NS, lead_m=lead_m)
    tracker.listen_from(1 * S)
    assert tracker.hold() is None
    _, first = a8(10 * S)
    _, second = a8(30 * S)
    tracker.describe(second)
    tracker.describe(first)
    lead_ns = -(-round(lead_m / SPEED * 1e18) // 10**9)     # ceil(lead / v) in ns
    hold = tracker.hold()
    assert (hold.passage.description, hold.axle_index) == (first, 1)
    assert abs(hold.until_ns - (first.entry_instants_ns[0] - lead_ns)) <= 1
    feed(tracker, axles_of(first, [1, 2, 4]))        # axle 3 is late: still awaited
    assert tracker.hold().axle_index == 3
    feed(tracker, axles_of(first, [3] + list(range(5, 39))))
    hold = tracker.hold()
    assert (hold.passage.description, hold.axle_index) == (second, 1)
