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

"""At most one report a period, decided in O(1): the live layer's log throttle."""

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
        """Return the reports skipped since the last one, and reset the count."""
        skipped, self.skipped = self.skipped, 0
        return skipped


__all__ = ['Throttle']
