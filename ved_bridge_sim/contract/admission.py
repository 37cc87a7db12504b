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
Admission of the contract's records: axle events and passage descriptions against the bounds.

Every check reads :mod:`ved_bridge_sim.physics.plausibility` (the one table of bounds) and
raises :class:`Rejection`, a ``ValueError`` with one line naming the field, the value and the
rule, and the field as ``rule`` so that a node counts rejections by reason. A record is
admitted once, where it enters a node's logic (the live layer's ``take_*``/``on_*``), and the
train publisher admits what it is about to publish. Sizes are checked before anything is
parsed (:func:`check_axle_count`), so a message of any size costs constant work to refuse.
"""

from __future__ import annotations

import math
from typing import Optional

from . import NS_PER_S
from .records import AxleEvent, PassageDescription

from ..physics.plausibility import (AXLE_COUNT, AXLE_LOAD_N, AXLE_OFFSET_M, FUTURE_STAMP_S,
                                    PAST_STAMP_S, SPEED_M_PER_S)
from ..physics.trains import Train

MAX_AXLES_PER_MESSAGE = int(AXLE_COUNT.high)


class Rejection(ValueError):
    """An incoming value refused; ``rule`` names what was checked (a counter key)."""

    def __init__(self, rule: str, text: str) -> None:
        super().__init__(text)
        self.rule = rule


def _bounded(bound, value: float, what: str, rule: str) -> float:
    try:
        return bound.check(value, what)
    except ValueError as error:
        raise Rejection(rule, str(error)) from None


def check_axle_count(count: int, what: str = 'axles in one message') -> int:
    """Check one message's number of axles is in [1, AXLE_COUNT.high] (before parsing)."""
    return int(_bounded(AXLE_COUNT, count, what, 'axle count'))


def admit_axle_event(event: AxleEvent, now_ns: Optional[int] = None,
                     future_bound_ns: Optional[int] = None) -> AxleEvent:
    """
    One axle event against the plausibility bounds; returns it.

    Parameters
    ----------
    event : AxleEvent
        k of ``<train>/axle_<k>`` (from 1, at most AXLE_COUNT.high), its entry instant [ns of
        ROS time], load [N] and speed [m/s].
    now_ns : int, optional
        The receiver's clock [ns of ROS time]; without it the stamp is not judged (a
        receiver that has no clock of the sender's, e.g. the monitor's axle count).
    future_bound_ns : int, optional
        How far ahead of the clock a stamp may be [ns] (the node's ``future_bound_s``, itself
        within FUTURE_STAMP_S); PAST_STAMP_S bounds how far behind.

    Raises
    ------
    Rejection
        With the field, the value and the rule.

    """
    load_n, speed_m_per_s = event.load_n, event.speed_m_per_s
    if not (math.isfinite(load_n) and load_n > 0.0):
        raise Rejection('load_n', f'load must be positive and finite, got {load_n!r} N')
    _bounded(AXLE_LOAD_N, load_n, 'load_n', 'load_n')
    if not (math.isfinite(speed_m_per_s) and speed_m_per_s > 0.0):
        raise Rejection('speed_m_per_s', f'speed must be positive and finite, got '
                                         f'{speed_m_per_s!r} m/s')
    _bounded(SPEED_M_PER_S, speed_m_per_s, 'speed_m_per_s', 'speed_m_per_s')
    _bounded(AXLE_COUNT, event.axle_index, 'axle index', 'axle index')
    if now_ns is None:
        return event
    ahead_ns = event.stamp_ns - now_ns
    if ahead_ns > future_bound_ns:
        raise Rejection('stamp', f'stamped {ahead_ns / NS_PER_S:.3f} s in the future (bound '
                                 f'future_bound_s = {future_bound_ns / NS_PER_S:g} s)')
    if -ahead_ns > PAST_STAMP_S.high * NS_PER_S:
        raise Rejection('stamp', f'stamped {-ahead_ns / NS_PER_S:.3f} s in the past (bound '
                                 f'{PAST_STAMP_S.high:g} s)')
    return event


def admit_train(train: Train) -> Train:
    """Check a train's axle offsets [m] and loads [N] against the bounds; return it."""
    for k, (offset, load) in enumerate(zip(train.axle_offsets_m, train.axle_loads_n),
                                       start=1):
        _bounded(AXLE_OFFSET_M, float(offset), f'offset_m of axle {k}', 'offset_m')
        _bounded(AXLE_LOAD_N, float(load), f'load_n of axle {k}', 'load_n')
    return train


def check_future_bound_s(value_s: float) -> float:
    """Check the simulator's ``future_bound_s`` within FUTURE_STAMP_S."""
    return _bounded(FUTURE_STAMP_S, value_s, 'future_bound_s', 'future_bound_s')


def admit_description(passage: PassageDescription) -> PassageDescription:
    """
    Check a passage description against the bounds; return it.

    The bounds: speed, every offset and load, the first entry a positive stamp.

    Its axle count is a size: checked by :func:`check_axle_count` before the message is
    parsed (the live layer's ``admit_description_size``), not again here.

    """
    stamp = passage.first_entry_ns
    if isinstance(stamp, bool) or not isinstance(stamp, int) or stamp <= 0:
        raise Rejection('stamp', f'first entry stamp must be a positive number of ns, '
                                 f'got {stamp!r}')
    _bounded(SPEED_M_PER_S, float(passage.speed_m_per_s), 'speed_m_per_s', 'speed_m_per_s')
    admit_train(passage.train)
    return passage


__all__ = ['MAX_AXLES_PER_MESSAGE', 'Rejection', 'admit_axle_event', 'admit_description',
           'admit_train',
           'check_axle_count', 'check_future_bound_s']
