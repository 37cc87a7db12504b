"""
At most one report a period, decided in O(1): the live layer's log throttle.
"""

from __future__ import annotations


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


__all__ = ['Throttle']
