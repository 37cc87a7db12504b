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
Passages as the simulator sees them.

Which axles came, when a passage closes, and whether it was seen whole.

A passage is described on ``/train/passage`` (latched) with the entry instant of every axle;
axle events arrive one by one. :class:`PassageTracker` groups the events into passages (an
event belongs to a described passage when its index and stamp are those of the description),
closes each once the deck has been clear for the free-vibration duration, and says why a
passage is *partial*: fewer axles than described, the first axles missed because the
simulator started after the passage began, an awaited axle that never came, no description
at all, axles shed under overload, an engine reset. The number of open passages is bounded:
an axle that would open one more is shed (counted), which bounds the work of any flood.

The tracker also gives the simulator its *watermark* (:meth:`PassageTracker.hold`): the
earliest instant a described axle that has not arrived yet starts to load the deck. A sample
at or after it would change when that axle arrives, so the simulator waits for it (a bounded
wait, :meth:`PassageTracker.give_up` when it ends) instead of publishing a sample that is not
the exact solution. Times are integer ns of ROS time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Optional

from ..contract import NS_PER_S
from ..contract.records import AxleEvent, entry_instant_ns, PassageDescription

MAX_OPEN_PASSAGES = 16
DESCRIPTION_MEMORY = 64
MATCH_TOLERANCE_NS = 1_000_000          # an axle's stamp against its described entry instant
NO_DESCRIPTION = 'no passage description'


@dataclass(frozen=True)
class Hold:
    """
    The watermark: axle ``axle_index`` of ``passage`` has not arrived yet.

    ``until_ns`` is the first instant its load reaches the deck (its entry, less the track's
    reach ahead of the axle): every sample at or after it waits for the axle.

    """

    passage: 'TrackedPassage'
    axle_index: int
    until_ns: int


def matches(description: PassageDescription, axle: AxleEvent,
            tolerance_ns: int = MATCH_TOLERANCE_NS) -> bool:
    """
    Tell whether the axle is the described passage's axle k.

    Same train, k described, stamp at its entry.
    """
    k = axle.axle_index
    return (axle.train == description.train_name and 1 <= k <= description.n_axles
            and abs(axle.stamp_ns - description.entry_instants_ns[k - 1]) <= tolerance_ns)


@dataclass(eq=False)
class TrackedPassage:
    """The axles of one passage received so far, in arrival order, and what it lacks."""

    train: str
    description: Optional[PassageDescription] = None
    axles: list[AxleEvent] = field(default_factory=list)
    indices: set[int] = field(default_factory=set)
    last_entry_ns: int = 0
    last_exit_ns: int = 0
    close_ns: int = 0
    shed_axles: int = 0
    engine_reset: bool = False
    # from this axle index on, axles are no longer awaited (one of them never came)
    given_up_from: Optional[int] = None
    given_up_reason: str = ''
    # the node's engine state just after its first received axle (what else rings on the deck)
    context: Any = None

    @property
    def first_entry_ns(self) -> int:
        """Axle 1's entry instant: the description's, else the earliest received [ns]."""
        if self.description is not None:
            return self.description.first_entry_ns
        return min(a.stamp_ns for a in self.axles)

    @property
    def axles_seen(self) -> int:
        """Axles received."""
        return len(self.axles)

    @property
    def axles_expected(self) -> Optional[int]:
        """Axles described (None without a description)."""
        return None if self.description is None else self.description.n_axles

    def incomplete_reason(self, listening_since_ns: Optional[int]) -> str:
        """
        Why these are not the peaks of the whole passage ('' when they are).

        ``listening_since_ns`` is when the simulator started listening: a described passage
        whose first axle entered before that was missed from its start.

        """
        reasons = []
        if self.description is None:
            reasons.append(NO_DESCRIPTION)
            first = min(self.indices) if self.indices else 1
            if first != 1:
                reasons.append(f'first axle(s) missed: axle indices start at {first}')
        elif self.axles_seen < self.description.n_axles:
            seen = f'{self.axles_seen} of {self.description.n_axles} axles seen'
            if listening_since_ns is not None and \
                    self.description.first_entry_ns < listening_since_ns:
                seen = f'simulator started after the passage began: {seen}'
            reasons.append(seen)
        if self.given_up_reason:
            reasons.append(self.given_up_reason)
        if self.shed_axles:
            reasons.append(f'{self.shed_axles} axle event(s) shed under overload while it '
                           f'was open')
        if self.engine_reset:
            reasons.append('engine reset during the passage')
        return '; '.join(reasons)


class PassageTracker:
    """
    The open passages of the live deck, bounded.

    Parameters
    ----------
    span_m : float
        Deck span [m]: an axle leaves it span / speed after its entry.
    free_ns : int
        Free-vibration duration after the last exit before a passage closes [ns].
    gap_ns : int
        Without a description, a passage closes only when no axle came for this long [ns].
    max_open : int
        Open passages at most; an axle that would open one more is shed.
    lead_m : float
        How far ahead of an axle its load reaches the deck (the track's spread) [m].

    """

    def __init__(self, span_m: float, free_ns: int, gap_ns: int,
                 max_open: int = MAX_OPEN_PASSAGES, lead_m: float = 0.0) -> None:
        if max_open < 1:
            raise ValueError(f'max_open must be at least 1, got {max_open!r}')
        self.span_m = float(span_m)
        self.lead_m = float(lead_m)
        self.free_ns = int(free_ns)
        self.gap_ns = int(gap_ns)
        self.max_open = int(max_open)
        self.open: list[TrackedPassage] = []
        self.descriptions: dict[tuple[str, int], PassageDescription] = {}
        self.listening_since_ns: Optional[int] = None
        self.shed_axles = 0
        self.shed_descriptions = 0
        self.ignored_descriptions = 0

    # ------------------------------------------------------------------------------- time

    def listen_from(self, now_ns: int) -> None:
        """Let the simulator listen from ``now_ns`` (the first clock reading counts)."""
        if self.listening_since_ns is not None or now_ns <= 0:
            return
        self.listening_since_ns = int(now_ns)
        for passage in [p for p in self.open if not p.axles and p.description is not None]:
            if self._ended_before_listening(passage.description):
                self.open.remove(passage)
                self.ignored_descriptions += 1

    def exit_ns(self, stamp_ns: int, speed_m_per_s: float) -> int:
        """When an axle entering at ``stamp_ns`` leaves the span [ns]."""
        return entry_instant_ns(stamp_ns, self.span_m, speed_m_per_s)

    def _described_end_ns(self, description: PassageDescription) -> int:
        return self.exit_ns(description.last_entry_ns, description.speed_m_per_s)

    def _ended_before_listening(self, description: PassageDescription) -> bool:
        since = self.listening_since_ns
        return since is not None and self._described_end_ns(description) + self.free_ns < since

    def _update_close(self, passage: TrackedPassage) -> None:
        d = passage.description
        if d is None:
            passage.close_ns = max(passage.last_exit_ns + self.free_ns,
                                   passage.last_entry_ns + self.gap_ns)
            return
        # the watermark holds every sample until each described axle came or was given up,
        # so at the described end every axle the passage will have is in
        passage.close_ns = max(passage.last_exit_ns, self._described_end_ns(d)) + self.free_ns

    # ------------------------------------------------------------------------ descriptions

    def describe(self, description: PassageDescription) -> str:
        """
        Take a passage description; returns what became of it (for the log).

        The passage it describes opens at once (so that a passage of which no axle arrives
        is still reported), unless it ended before the simulator started listening, it is
        already known, or the open passages are at their bound (then it is shed, counted).

        """
        key = (description.train_name, description.first_entry_ns)
        if key in self.descriptions:
            return 'known'
        self.descriptions[key] = description
        while len(self.descriptions) > DESCRIPTION_MEMORY:
            self.descriptions.pop(next(iter(self.descriptions)))
        for passage in self.open:
            if passage.description is None and passage.train == description.train_name and all(
                    matches(description, a) for a in passage.axles):
                passage.description = description
                self._update_close(passage)
                return 'matched'
        if self._ended_before_listening(description):
            self.ignored_descriptions += 1
            return 'ended before this simulator started'
        if len(self.open) >= self.max_open:
            self.shed_descriptions += 1
            return f'shed: {len(self.open)} passages open (bound {self.max_open})'
        passage = TrackedPassage(description.train_name, description)
        self.open.append(passage)
        self._update_close(passage)
        return 'opened'

    # ------------------------------------------------------------------------------ axles

    def place(self, axle: AxleEvent) -> tuple[Optional[TrackedPassage], bool]:
        """
        Return the passage this axle belongs to, and whether it is new (its first axle).

        ``(None, False)`` when the axle would open a passage beyond ``max_open``: it is shed,
        counted here and on every open passage (their peaks then lack its response).

        """
        for passage in self.open:
            d = passage.description
            if d is not None and axle.axle_index not in passage.indices and matches(d, axle):
                return passage, not passage.axles
        for passage in reversed(self.open):
            if passage.description is None and passage.train == axle.train and \
                    axle.axle_index not in passage.indices:
                return passage, False
        if len(self.open) >= self.max_open:
            self.shed(1)
            return None, False
        description = next((d for d in self.descriptions.values() if matches(d, axle)), None)
        passage = TrackedPassage(axle.train, description)
        self.open.append(passage)
        return passage, True

    def shed(self, count: int) -> None:
        """``count`` axle events were dropped unread: every open passage lacks their response."""
        self.shed_axles += count
        for passage in self.open:
            passage.shed_axles += count

    def add(self, passage: TrackedPassage, axle: AxleEvent) -> None:
        """Record an axle placed in ``passage`` (after the engine took it)."""
        passage.axles.append(axle)
        passage.indices.add(axle.axle_index)
        passage.last_entry_ns = max(passage.last_entry_ns, axle.stamp_ns)
        passage.last_exit_ns = max(passage.last_exit_ns,
                                   self.exit_ns(axle.stamp_ns, axle.speed_m_per_s))
        self._update_close(passage)

    # --------------------------------------------------------------------------- watermark

    def first_load_ns(self, entry_ns: int, speed_m_per_s: float) -> int:
        """When the load of an axle entering at ``entry_ns`` first reaches the deck [ns]."""
        return entry_ns - math.ceil(self.lead_m / speed_m_per_s * NS_PER_S)

    def hold(self) -> Optional[Hold]:
        """Return the earliest described axle still awaited, or None (no sample has to wait)."""
        best: Optional[Hold] = None
        since = self.listening_since_ns
        for passage in self.open:
            d = passage.description
            if d is None or passage.shed_axles:
                continue                 # nothing to await, or partial already (shed axles)
            last = d.n_axles if passage.given_up_from is None else passage.given_up_from - 1
            # axles that entered before this simulator listened were missed, not late
            k = next((k for k in range(1, last + 1) if k not in passage.indices
                      and (since is None or d.entry_instants_ns[k - 1] >= since)), None)
            if k is None:
                continue
            until = self.first_load_ns(d.entry_instants_ns[k - 1], d.speed_m_per_s)
            if best is None or until < best.until_ns:
                best = Hold(passage, k, until)
        return best

    def give_up(self, hold: Hold, reason: str) -> None:
        """Stop awaiting axle ``hold.axle_index`` and every later axle of its passage."""
        passage = hold.passage
        if passage.given_up_from is None or hold.axle_index < passage.given_up_from:
            passage.given_up_from = hold.axle_index
            passage.given_up_reason = reason

    # ----------------------------------------------------------------------------- closing

    def next_close_ns(self) -> Optional[int]:
        """Return the earliest close instant of the open passages [ns]."""
        return min((p.close_ns for p in self.open), default=None)

    def due(self, before_ns: int) -> list[TrackedPassage]:
        """Remove and return the passages that close before ``before_ns``, oldest first."""
        done = [p for p in self.open if p.close_ns < before_ns]
        for passage in done:
            self.open.remove(passage)
        return sorted(done, key=lambda p: p.close_ns)

    def engine_reset(self) -> None:
        """Note that the engine was restarted at rest: open passages lose their engine state."""
        for passage in self.open:
            passage.context = None
            passage.engine_reset = bool(passage.axles)

    def clear(self) -> int:
        """
        Forget everything (the clock went back); returns the open passages dropped.

        Listening starts again at the next clock reading: passages of the new time line are
        judged against it, not against the old one.

        """
        dropped = len(self.open)
        self.open.clear()
        self.descriptions.clear()
        self.listening_since_ns = None
        return dropped


__all__ = ['Hold', 'MAX_OPEN_PASSAGES', 'NO_DESCRIPTION', 'PassageTracker', 'TrackedPassage',
           'matches']
