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

"""Admission of the contract's records against the plausibility bounds (contract/admission.py)."""

import math

import pytest

from ved_bridge_sim.contract import admission
from ved_bridge_sim.contract.records import AxleEvent, PassageDescription
from ved_bridge_sim.live.throttle import Throttle
from ved_bridge_sim.physics.plausibility import AXLE_COUNT
from ved_bridge_sim.physics.trains import Train

S = 1_000_000_000
NOW = 1000 * S


def check(load_n=170e3, speed=80.0, index=1, stamp_ns=NOW):
    event = AxleEvent('T', index, stamp_ns, load_n, speed)
    assert admission.admit_axle_event(event, NOW, 10 * S) is event


def test_a_plausible_axle_passes():
    check()
    check(load_n=1e6, speed=1000 / 3.6, index=1000, stamp_ns=NOW + 10 * S)


@pytest.mark.parametrize('kwargs, rule, text', [
    # without these bounds 1e8 m/s froze the simulator for 79 s, 1e9 m/s killed it (MemoryError)
    ({'speed': 1e8}, 'speed_m_per_s',
     'speed_m_per_s must be finite and in [0.277778, 277.778] m/s, got 100000000.0'),
    ({'speed': 1e9}, 'speed_m_per_s', 'got 1000000000.0'),
    # a 1e12 N axle made the next real passage read 346,663 m/s^2
    ({'load_n': 1e12}, 'load_n', 'load_n must be finite and in [1, 1e+06] N, got 1000000000000.0'),
    ({'load_n': math.nan}, 'load_n', 'load must be positive and finite, got nan N'),
    ({'speed': 0.0}, 'speed_m_per_s', 'speed must be positive and finite, got 0.0 m/s'),
    ({'index': 20_000}, 'axle index', 'axle index must be finite and in [1, 1000] axles'),
    ({'stamp_ns': NOW + 11 * S}, 'stamp', 'stamped 11.000 s in the future'),
    ({'stamp_ns': NOW - 3601 * S}, 'stamp', 'stamped 3601.000 s in the past (bound 3600 s)'),
])
def test_implausible_axles_are_rejected_naming_field_value_and_rule(kwargs, rule, text):
    with pytest.raises(admission.Rejection) as error:
        check(**kwargs)
    assert error.value.rule == rule
    assert text in str(error.value)
    assert '\n' not in str(error.value)


def test_message_size_is_checked_before_parsing():
    assert admission.MAX_AXLES_PER_MESSAGE == AXLE_COUNT.high == 1000
    assert admission.check_axle_count(1000) == 1000
    with pytest.raises(admission.Rejection, match=r'axles in one message must be finite and '
                                                  r'in \[1, 1000\] axles, got 20000'):
        admission.check_axle_count(20_000)
    with pytest.raises(admission.Rejection):
        admission.check_axle_count(0)


@pytest.mark.parametrize('offsets, loads, speed, text', [
    ([0.0, 2.5], [1e5, 1e12], 80.0, 'load_n of axle 2 must be finite and in [1, 1e+06] N'),
    ([0.0, 6000.0], [1e5, 1e5], 80.0, 'offset_m of axle 2 must be finite and in [0, 5000] m'),
    ([0.0], [1e5], 1e8, 'speed_m_per_s must be finite'),
])
def test_implausible_descriptions_are_rejected(offsets, loads, speed, text):
    description = PassageDescription(Train('T', offsets, loads), NOW, speed)
    with pytest.raises(admission.Rejection) as error:
        admission.admit_description(description)
    assert text in str(error.value)


def test_a_plausible_description_is_admitted_as_it_is():
    description = PassageDescription(Train('T', [0.0, 2.5], [1e5, 1e5]), NOW, 80.0)
    assert admission.admit_description(description) is description
    with pytest.raises(admission.Rejection, match='first entry stamp must be a positive'):
        admission.admit_description(PassageDescription(description.train, 0, 80.0))


def test_the_throttle_lets_one_report_a_period_through_and_counts_the_rest():
    throttle = Throttle(S)
    decisions = [throttle.ready(t) for t in (0, S // 2, S - 1, S, S + 1, 3 * S)]
    assert decisions == [True, False, False, True, False, True]
    assert throttle.take_skipped() == 3 and throttle.take_skipped() == 0
