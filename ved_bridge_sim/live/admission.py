"""
Admission of incoming axle events and passage descriptions: plausibility and bounded work.

Every check reads :mod:`ved_bridge_sim.physics.plausibility` (the one table of bounds) and
raises :class:`Rejection`, a ``ValueError`` with one line naming the field, the value and the
rule, and the field as ``rule`` so that the simulator counts rejections by reason. Sizes are
checked before anything is parsed, so a message of any size costs constant work to refuse.
"""

from __future__ import annotations

import math
from typing import Sequence

from ..contract import NS_PER_S
from ..physics.plausibility import (AXLE_COUNT, AXLE_LOAD_N, AXLE_OFFSET_M, FUTURE_STAMP_S,
                                    PAST_STAMP_S, SPEED_M_PER_S)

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
    """The number of axles of one message, in [1, AXLE_COUNT.high]; checked before parsing."""
    return int(_bounded(AXLE_COUNT, count, what, 'axle count'))


def check_axle(axle_index: int, stamp_ns: int, load_n: float, speed_m_per_s: float,
               now_ns: int, future_bound_ns: int) -> None:
    """
    One axle event against the plausibility bounds.

    Parameters
    ----------
    axle_index : int
        k of ``<train>/axle_<k>`` (from 1, at most AXLE_COUNT.high).
    stamp_ns, now_ns : int
        Its entry instant and the receiver's clock [ns of ROS time].
    load_n, speed_m_per_s : float
        Axle load [N] and speed [m/s].
    future_bound_ns : int
        How far ahead of the clock a stamp may be [ns] (the node's ``future_bound_s``, itself
        within FUTURE_STAMP_S); PAST_STAMP_S bounds how far behind.

    Raises
    ------
    Rejection
        With the field, the value and the rule.

    """
    if not (math.isfinite(load_n) and load_n > 0.0):
        raise Rejection('load_n', f'load must be positive and finite, got {load_n!r} N')
    _bounded(AXLE_LOAD_N, load_n, 'load_n', 'load_n')
    if not (math.isfinite(speed_m_per_s) and speed_m_per_s > 0.0):
        raise Rejection('speed_m_per_s', f'speed must be positive and finite, got '
                                         f'{speed_m_per_s!r} m/s')
    _bounded(SPEED_M_PER_S, speed_m_per_s, 'speed_m_per_s', 'speed_m_per_s')
    _bounded(AXLE_COUNT, axle_index, 'axle index', 'axle index')
    ahead_ns = stamp_ns - now_ns
    if ahead_ns > future_bound_ns:
        raise Rejection('stamp', f'stamped {ahead_ns / NS_PER_S:.3f} s in the future (bound '
                                 f'future_bound_s = {future_bound_ns / NS_PER_S:g} s)')
    if -ahead_ns > PAST_STAMP_S.high * NS_PER_S:
        raise Rejection('stamp', f'stamped {-ahead_ns / NS_PER_S:.3f} s in the past (bound '
                                 f'{PAST_STAMP_S.high:g} s)')


def check_future_bound_s(value_s: float) -> float:
    """The simulator's ``future_bound_s`` within FUTURE_STAMP_S."""
    return _bounded(FUTURE_STAMP_S, value_s, 'future_bound_s', 'future_bound_s')


def check_description(offsets_m: Sequence[float], loads_n: Sequence[float],
                      speed_m_per_s: float) -> None:
    """A passage description (axle offsets behind the first [m], loads [N], speed [m/s])."""
    check_axle_count(len(offsets_m), 'axles in a passage description')
    _bounded(SPEED_M_PER_S, float(speed_m_per_s), 'speed_m_per_s', 'speed_m_per_s')
    for k, (offset, load) in enumerate(zip(offsets_m, loads_n), start=1):
        _bounded(AXLE_OFFSET_M, float(offset), f'offset_m of axle {k}', 'offset_m')
        _bounded(AXLE_LOAD_N, float(load), f'load_n of axle {k}', 'load_n')


class Throttle:
    """
    At most one report per ``period_ns`` (a log line under a flood), decided in O(1).

    rclpy's ``throttle_duration_sec`` inspects the caller's frame on every call, logged or
    not (about 0.7 ms here): under a flood of thousands of messages per second the throttled
    warning itself would be the overload. ``ready(now_ns)`` is True when a report is due, and
    ``skipped`` counts the reports left out since the last one.

    """

    def __init__(self, period_ns: int) -> None:
        self.period_ns = int(period_ns)
        self._last_ns: int | None = None
        self.skipped = 0

    def ready(self, now_ns: int) -> bool:
        """Whether to report now (then the skipped count is reset by the caller's read)."""
        if self._last_ns is not None and now_ns - self._last_ns < self.period_ns:
            self.skipped += 1
            return False
        self._last_ns = now_ns
        return True

    def take_skipped(self) -> int:
        """The reports skipped since the last one, and reset."""
        skipped, self.skipped = self.skipped, 0
        return skipped


__all__ = ['MAX_AXLES_PER_MESSAGE', 'Rejection', 'Throttle', 'check_axle', 'check_axle_count',
           'check_description', 'check_future_bound_s']
