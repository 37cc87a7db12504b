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
Passages out of live streams: accelerometer samples and detector pulses, cut by their stamps.

:class:`PassageAssembler` keeps the samples and pulses (bounded) and says when a passage can
be identified. Which passage a pulse belongs to depends on its stamp only, never on when it
came: pulses within ``quiet_s`` of each other are one passage (one train), a pulse more than
``quiet_s`` after a passage's last pulse starts the next one. A passage is *closed* (its pulses
final, :meth:`closed_pulses`) once a later passage's pulse has come or the samples show
``quiet_s`` without a pulse; the caller identifies the train off the callback thread and gives
back the last exit time with :meth:`set_exit`; once the samples reach exit + ``tail_s`` the
passage is *ready* (:meth:`take_ready`: an :class:`AssembledPassage`, buffers dropped up to
there). The samples' quiet time counts from the last pulse plus the skew of the two streams
measured so far (how far the samples were ahead of a pulse when it came, :attr:`skew_s`), so a
sample stream running ahead of the pulses does not close a passage early. A pulse of a closed
passage that comes after all (the pulse stream fell behind further still: the machine did not
keep up) is not added to it and never opens a passage of its own: the passage says so, and is
incomplete.

Samples are admitted by the compliance monitor's rules (``live/monitor.py``): non-finite,
duplicate and backward stamps are refused and counted. A stamp far ahead of the stream (more
than ``max_gap_periods`` sample periods after the latest) is held until ``CONFIRM_SAMPLES``
samples in step with it confirm it (a gap, or the clock stepping forward), so one absurd stamp
is refused without moving the stream's latest stamp; ``REBASE_SAMPLES`` consecutive samples
behind the stream and in step among themselves are a clock stepping back, taken as the new
time base. When a passage is taken its stamps are checked by the one stamp check of every
reader (:func:`ved_bridge_sim.physics.stamps.check_stamps`: steps back or forward, duplicates,
rate changes on the stamps as they came; gaps over ``max_gap_periods`` between the valid
samples) and its valid samples counted against its duration; every fault is named (where, how
large) in :attr:`AssembledPassage.faults`, and a passage with one is not fitted. Every call
is O(1) amortised or a pass over one passage's arrays, so a node may call them from its
callbacks.
"""

from __future__ import annotations

from bisect import insort
from collections import Counter, deque
from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np

from .detectors import Detector
from .twin import PassageData

from ..physics.stamps import (check_stamps, faults_text, GAP, nominal_period_s,
                              period_of_intervals_s, robust_period_s, StampOptions)

PRE_ROLL_S = 1.0
# a longer gap between valid samples makes a passage incomplete [periods]: 0.1 s at 200 Hz,
# above the demo's dropouts (bursts of 5, gaps of 6 periods, up to 11 where two bursts meet)
MAX_GAP_PERIODS = 20.0
MIN_VALID_FRACTION = 0.9      # valid samples of a passage against its duration, at least [-]
CONFIRM_SAMPLES = 3           # samples in step that confirm a stamp far ahead of the stream
REBASE_SAMPLES = 20           # samples behind the stream, in step: the clock stepped back
PERIOD_HISTORY = 16           # intervals of the robust period (the monitor's)
LATE_NAMED = 5                # late pulses named in a passage's reason, at most
GAPS_NAMED = 3                # gaps named (the longest), the others counted
IDLE_HISTORY_S = 30.0         # samples kept while no passage is open, beyond the pre-roll [s]
SKEW_PULSES = 256             # pulses over which the streams' skew is measured (a few trains)

NOT_FINITE = 'sample not finite'
DUPLICATE = 'sample duplicate stamp'
OUT_OF_ORDER = 'sample out of order'
ABSURD = 'sample stamp far ahead of the stream'
SAMPLE_RULES = (NOT_FINITE, DUPLICATE, OUT_OF_ORDER, ABSURD)
LATE_PULSE = "pulse after its passage's pulses were final"
PROCESSED_PULSE = 'pulse of a passage already processed'


@dataclass(frozen=True, eq=False)
class AssembledPassage:
    """
    One passage cut from the streams, with what is wrong with it.

    Attributes
    ----------
    data : PassageData
        Its pulses and valid samples.
    faults : tuple of str
        Why it is incomplete, each naming where and how large (empty: complete). A passage
        with a fault is not fitted and does not update the health.
    rejected_samples : int
        Samples refused inside its window (non-finite, duplicate, out of order, far ahead).
    rejected_by_rule : tuple of (rule, count)
    late_pulses : int
        Pulses of it that came after its pulses were final (not used).

    """

    data: PassageData
    faults: tuple[str, ...] = ()
    rejected_samples: int = 0
    rejected_by_rule: tuple[tuple[str, int], ...] = ()
    late_pulses: int = 0

    @property
    def complete(self) -> bool:
        """No fault."""
        return not self.faults

    def rejected_summary(self) -> str:
        """'N rejected samples (rule n, ...)' or ''."""
        if not self.rejected_samples:
            return ''
        return (f'{self.rejected_samples} rejected samples in the passage ('
                + ', '.join(f'{rule} {n}' for rule, n in self.rejected_by_rule) + ')')


class _Group:
    """The pulses of one passage (one train), by stamp."""

    __slots__ = ('pulses', 'first_s', 'last_s', 'handed', 'exit_s', 'late')

    def __init__(self, names: Sequence[str]) -> None:
        self.pulses: dict[str, list[float]] = {n: [] for n in names}
        self.first_s = math.inf
        self.last_s = -math.inf
        self.handed = False
        self.exit_s: Optional[float] = None
        self.late: list[tuple[str, float]] = []

    def add(self, detector: str, time_s: float) -> None:
        insort(self.pulses[detector], time_s)
        self.first_s = min(self.first_s, time_s)
        self.last_s = max(self.last_s, time_s)

    def take(self, other: '_Group') -> None:
        for name, times in other.pulses.items():
            for t in times:
                self.add(name, t)

    def __lt__(self, other: '_Group') -> bool:
        return self.first_s < other.first_s


class _SampleGate:
    """
    Admission of one stream's samples by their stamps (the monitor's rules, and clock steps).

    :meth:`admit` returns the samples accepted now (none, this one, or held ones confirmed)
    and, after a step back of the clock, the first stamp of the new time base.

    """

    def __init__(self, max_gap_periods: float) -> None:
        self.max_gap_periods = max_gap_periods
        self.last_s: Optional[float] = None
        self._intervals: deque[float] = deque(maxlen=PERIOD_HISTORY)
        self._pending: list[tuple[float, float]] = []     # off the stream, in step
        self._pending_ahead = False
        self.refused: list[tuple[float, str]] = []         # (stamp, rule) since last drained

    def period_s(self) -> float:
        """Lower quartile of the last 16 intervals [s], nan before two samples."""
        return period_of_intervals_s(self._intervals)

    def _jump_s(self) -> float:
        period = self.period_s()
        return self.max_gap_periods * period if math.isfinite(period) else math.inf

    def _accept(self, time_s: float) -> None:
        if self.last_s is not None:
            self._intervals.append(time_s - self.last_s)
        self.last_s = time_s

    def _refuse_pending(self) -> None:
        rule = ABSURD if self._pending_ahead else OUT_OF_ORDER
        self.refused += [(t, rule) for t, _ in self._pending]
        self._pending = []

    def admit(self, time_s: float, value: float
              ) -> tuple[list[tuple[float, float]], Optional[float]]:
        if not (math.isfinite(time_s) and math.isfinite(value)):
            self.refused.append((time_s, NOT_FINITE))
            return [], None
        jump = self._jump_s()
        if self.last_s is None or self.last_s < time_s <= self.last_s + jump:
            # on the stream: what was held off it was wrong
            self._refuse_pending()
            self._accept(time_s)
            return [(time_s, value)], None
        if time_s == self.last_s or (self._pending and time_s == self._pending[-1][0]):
            self.refused.append((time_s, DUPLICATE))
            return [], None
        if self._pending:
            last = self._pending[-1][0]
            if last < time_s <= last + jump:
                self._pending.append((time_s, value))
                needed = CONFIRM_SAMPLES if self._pending_ahead else REBASE_SAMPLES
                if len(self._pending) < needed:
                    return [], None
                taken, self._pending = self._pending, []
                rebase = None if self._pending_ahead else taken[0][0]
                if rebase is not None:
                    self.last_s = None
                    self._intervals.clear()
                for t, _ in taken:
                    self._accept(t)
                return taken, rebase
            self._refuse_pending()
        # off the stream: far ahead, or behind; held until confirmed or contradicted
        self._pending = [(time_s, value)]
        self._pending_ahead = time_s > self.last_s
        return [], None


class PassageAssembler:
    """
    Live samples and pulses cut into passages, by their stamps.

    Parameters
    ----------
    detectors : sequence of Detector
    quiet_s : float
        Time without a pulse that separates two passages' pulses [s].
    tail_s : float
        Samples kept after the last axle leaves the span [s].
    clock_offset_s : float
        Accelerometer minus detector clock [s].
    max_samples : int
        Bound of the sample buffer; the oldest samples are dropped beyond it (counted).
    max_gap_periods : float
        Longest gap between a passage's valid samples, in sample periods [-].
    min_valid_fraction : float
        Valid samples of a passage against its duration times the rate, at least [-].

    """

    def __init__(self, detectors: Sequence[Detector], quiet_s: float, tail_s: float,
                 clock_offset_s: float = 0.0, max_samples: int = 2_000_000,
                 max_gap_periods: float = MAX_GAP_PERIODS,
                 min_valid_fraction: float = MIN_VALID_FRACTION) -> None:
        if not (math.isfinite(max_gap_periods) and max_gap_periods >= 1.0):
            raise ValueError(f'max_gap_periods must be >= 1 and finite, got {max_gap_periods!r}')
        if not 0.0 <= min_valid_fraction <= 1.0:
            raise ValueError(f'min_valid_fraction must be in [0, 1], got {min_valid_fraction!r}')
        self.names = [d.name for d in detectors]
        self.quiet_s = quiet_s
        self.tail_s = tail_s
        self.clock_offset_s = clock_offset_s
        self.max_samples = max_samples
        self.max_gap_periods = max_gap_periods
        self.min_valid_fraction = min_valid_fraction
        # the stamp check's tolerances, its gap limit in periods alone
        self.stamp_options = StampOptions(max_gap_s=0.0, min_gap_periods=max_gap_periods)
        self._t: list[float] = []
        self._a: list[float] = []
        self._dt: list[float] = []          # optional displacement samples, same clock
        self._d: list[float] = []
        # every finite stamp in the order it came (for the stamp checks), and the refused ones
        self._raw: deque[float] = deque()
        self._refused: deque[tuple[float, str]] = deque()
        self._gate = _SampleGate(max_gap_periods)
        # the passages whose pulses have come, in stamp order; the first is the one worked on
        self._groups: list[_Group] = []
        self._done_last_s: Optional[float] = None    # last pulse of the latest taken passage
        self._leads: deque[float] = deque(maxlen=SKEW_PULSES)
        self.rejected: Counter = Counter()
        self.samples_rejected = 0
        self.late_pulses = 0
        self.clock_steps_back = 0
        self.dropped_samples = 0

    @property
    def skew_s(self) -> float:
        """
        How far the sample stream ran ahead of the pulses [s]: the most, over the latest pulses.

        A passage closed on the samples' quiet time waits this much longer, so that a pulse
        still on its way is not left out (0 when the streams come in step).

        """
        return max(0.0, max(self._leads, default=0.0))

    @property
    def passages_open(self) -> int:
        """Passages whose pulses came and that are not taken yet."""
        return len(self._groups)

    @property
    def latest_sample_s(self) -> float:
        """Stamp of the latest accepted sample (accelerometer clock) [s], nan before any."""
        return self._t[-1] if self._t else math.nan

    # ------------------------------------------------------------------------------ samples

    def add_sample(self, time_s: float, acceleration_m_per_s2: float) -> bool:
        """
        One accelerometer sample; False when it is not accepted now.

        Refused samples are counted in ``rejected`` (by rule) and ``samples_rejected``; a
        sample held for confirmation (far ahead of the stream, or behind it) returns False and
        is counted only if it is refused in the end.

        """
        if math.isfinite(time_s):
            self._raw.append(time_s)
        accepted, rebase = self._gate.admit(time_s, acceleration_m_per_s2)
        self._drain_refused()
        if rebase is not None:
            # the clock stepped back: the samples stamped after the new base are of the old one
            self.clock_steps_back += 1
            cut = int(np.searchsorted(self._t, rebase))
            del self._t[cut:], self._a[cut:]
        for t, a in accepted:
            self._t.append(t)
            self._a.append(a)
        if not accepted:
            return False
        if not self._groups:
            # nothing open: keep the pre-roll of a pulse that may still come, the samples
            # running ahead of the pulses by up to IDLE_HISTORY_S (or the skew seen)
            horizon = self._t[-1] - PRE_ROLL_S - max(IDLE_HISTORY_S, 2.0 * self.skew_s)
            if len(self._t) > 1 and self._t[0] < horizon - 1.0:
                cut = int(np.searchsorted(self._t, horizon))
                del self._t[:cut], self._a[:cut]
                self._trim_raw(horizon)
                while self._refused and self._refused[0][0] < horizon:
                    self._refused.popleft()
        elif len(self._t) > self.max_samples:
            del self._t[:1], self._a[:1]
            self.dropped_samples += 1
        while len(self._raw) > 2 * self.max_samples:
            self._raw.popleft()
        return any(t == time_s for t, _ in accepted)

    def _trim_raw(self, before_s: float) -> None:
        """Drop the stamps before ``before_s`` from the front (and absurd ones reaching it)."""
        latest = self._t[-1] if self._t else math.inf
        while self._raw and (self._raw[0] < before_s or self._raw[0] > latest + 1.0):
            self._raw.popleft()

    def _drain_refused(self) -> None:
        for stamp, rule in self._gate.refused:
            self.rejected[rule] += 1
            self.samples_rejected += 1
            if math.isfinite(stamp):
                self._refused.append((stamp, rule))
        self._gate.refused.clear()
        while len(self._refused) > self.max_samples:
            self._refused.popleft()

    def add_displacement(self, time_s: float, displacement_m: float) -> bool:
        """One displacement sample (accelerometer clock); False (counted) if not finite/late."""
        if not (math.isfinite(time_s) and math.isfinite(displacement_m)):
            self.rejected['displacement not finite'] += 1
            return False
        if self._dt and time_s <= self._dt[-1]:
            self.rejected['displacement out of order'] += 1
            return False
        self._dt.append(time_s)
        self._d.append(displacement_m)
        if not self._groups:
            horizon = time_s - PRE_ROLL_S - max(IDLE_HISTORY_S, 2.0 * self.skew_s)
            if len(self._dt) > 1 and self._dt[0] < horizon - 1.0:
                cut = int(np.searchsorted(self._dt, horizon))
                del self._dt[:cut], self._d[:cut]
        elif len(self._dt) > self.max_samples:
            del self._dt[:1], self._d[:1]
            self.dropped_samples += 1
        return True

    # ------------------------------------------------------------------------------- pulses

    def add_pulse(self, detector: str, time_s: float) -> bool:
        """
        One detector pulse (detector clock), put in its passage by its stamp.

        False (counted) if the detector is unknown, the stamp not finite, or the pulse's
        passage is already closed (its pulses final: the pulse is named in that passage's
        faults) or processed.

        """
        if detector not in self.names:
            self.rejected['unknown detector'] += 1
            return False
        if not math.isfinite(time_s):
            self.rejected['pulse not finite'] += 1
            return False
        if self._t:
            # how far the samples were ahead of this pulse when it came: a passage is closed on
            # the samples' quiet time only that much later (the two streams' skew, measured)
            self._leads.append(self._t[-1] - self.clock_offset_s - time_s)
        if self._done_last_s is not None and time_s <= self._done_last_s + self.quiet_s:
            # (it extends that passage in time: its next late pulses are its own too)
            self._done_last_s = max(self._done_last_s, time_s)
            self.rejected[PROCESSED_PULSE] += 1
            self.late_pulses += 1
            return False
        q = self.quiet_s
        for k, group in enumerate(self._groups):
            if group.first_s - q <= time_s <= group.last_s + q:
                if group.handed:
                    # not used (the train is being identified from the final pulses), but
                    # the passage extends in time: its next late pulses are its own too
                    group.late.append((detector, time_s))
                    group.last_s = max(group.last_s, time_s)
                    self.rejected[LATE_PULSE] += 1
                    self.late_pulses += 1
                    return False
                group.add(detector, time_s)
                # it may bridge the quiet time to the next passage: one train after all
                while (k + 1 < len(self._groups)
                       and self._groups[k + 1].first_s - q <= group.last_s):
                    group.take(self._groups.pop(k + 1))
                return True
        if self._groups and self._groups[0].handed and time_s < self._groups[0].first_s:
            # a train before the one being processed, come this late
            self.rejected[PROCESSED_PULSE] += 1
            self.late_pulses += 1
            return False
        group = _Group(self.names)
        group.add(detector, time_s)
        insort(self._groups, group)
        return True

    def closed_pulses(self) -> Optional[tuple[np.ndarray, ...]]:
        """Return the first open passage's pulses once final (once per passage), else None."""
        if not self._groups or self._groups[0].handed or not self._t:
            return None
        group = self._groups[0]
        if len(self._groups) == 1 and (self._t[-1] - self.clock_offset_s
                                       < group.last_s + self.quiet_s + self.skew_s):
            return None
        group.handed = True
        return tuple(np.array(group.pulses[n]) for n in self.names)

    def set_exit(self, last_exit_time_s: float) -> None:
        """Set the last axle's exit (detector clock) of the closed passage; nan: no train."""
        group = self._groups[0]
        group.exit_s = last_exit_time_s if math.isfinite(last_exit_time_s) else group.last_s

    # ---------------------------------------------------------------------------- passages

    def take_ready(self) -> Optional[AssembledPassage]:
        """Take the passage, with its faults, once the samples reach exit + tail, else None."""
        if not self._groups or self._groups[0].exit_s is None or not self._t:
            return None
        group = self._groups[0]
        end = group.exit_s + self.tail_s + self.clock_offset_s
        if self._t[-1] < end:
            return None
        t = np.array(self._t)
        a = np.array(self._a)
        start = group.first_s + self.clock_offset_s - PRE_ROLL_S
        inside = (t >= start) & (t <= end)
        td, xd = np.array(self._dt), np.array(self._d)
        inside_d = (td >= start) & (td <= end)
        data = PassageData(tuple(np.array(group.pulses[n]) for n in self.names), t[inside],
                           a[inside], float(end), td[inside_d], xd[inside_d])
        faults = self._faults(t, inside, start, end, group)
        rules = Counter(rule for stamp, rule in self._refused if start <= stamp <= end)
        passage = AssembledPassage(
            data, tuple(faults), sum(rules.values()),
            tuple((rule, rules[rule]) for rule in SAMPLE_RULES if rules[rule]),
            len(group.late))
        cut = int(np.searchsorted(t, end, side='right'))
        del self._t[:cut], self._a[:cut]
        cut = int(np.searchsorted(td, end, side='right'))
        del self._dt[:cut], self._d[:cut]
        self._trim_raw(np.nextafter(end, math.inf))
        while self._refused and self._refused[0][0] <= end:
            self._refused.popleft()
        self._groups.pop(0)
        self._done_last_s = group.last_s
        return passage

    def _faults(self, t: np.ndarray, inside: np.ndarray, start: float, end: float,
                group: _Group) -> list[str]:
        """Why the passage is incomplete, each with where and how large ([] if complete)."""
        faults = []
        valid = t[inside]
        period = robust_period_s(valid)
        if not math.isfinite(period):
            return [f'fewer than two valid samples between {start:.3f} s and {end:.3f} s']
        raw = np.array(self._raw)
        raw = raw[(raw >= start) & (raw <= end)]
        # the grid both checks judge against: the median interval of the stamps as they came,
        # as offline. The lower quartile (robust to lost samples) counts the samples below; it
        # lies below the median by about the stamps' jitter (0.67 sigma of an interval), which
        # at 20 us and 200 Hz is 0.4 % of a period: too close to the rate check's 0.5 %
        grid_s = nominal_period_s(raw)
        if not math.isfinite(grid_s):
            grid_s = period
        # steps, duplicates, rate changes: in the order the stamps came (refused ones too),
        # the first three named; the gaps are judged between the valid samples only, below
        # (not twice)
        stamp_faults = [f for f in check_stamps(raw, grid_s, self.stamp_options)
                        if f.kind != GAP]
        if stamp_faults:
            faults.append(faults_text(stamp_faults))
        # gaps between valid samples, from the window's start to the first sample after it
        after = t[np.searchsorted(t, end, side='right'):][:1]
        covered = np.concatenate([[start], valid, after])
        gaps = [f for f in check_stamps(covered, grid_s, self.stamp_options) if f.kind == GAP]
        longest = sorted(gaps, key=lambda f: -f.size_s)[:GAPS_NAMED]
        faults += [f.text() for f in gaps if f in longest]
        if len(gaps) > GAPS_NAMED:
            faults.append(f'{len(gaps) - GAPS_NAMED} more gap(s) over {self.max_gap_periods:g} '
                          f'sample periods')
        expected = (end - start) / period + 1.0
        if valid.size < self.min_valid_fraction * expected:
            faults.append(f'too few valid samples: {valid.size} of about {expected:.0f} '
                          f'({100 * valid.size / expected:.0f} %, at least '
                          f'{100 * self.min_valid_fraction:.0f} %) between {start:.3f} s and '
                          f'{end:.3f} s')
        if group.late:
            named = ', '.join(f'{d} at {x:.3f} s' for d, x in group.late[:LATE_NAMED])
            more = f' and {len(group.late) - LATE_NAMED} more' if len(
                group.late) > LATE_NAMED else ''
            faults.append(f"{len(group.late)} pulse(s) came after the passage's pulses were "
                          f'final (the stream lagged behind: the machine did not keep up): '
                          f'{named}{more}')
        return faults


__all__ = ['AssembledPassage', 'PassageAssembler', 'CONFIRM_SAMPLES', 'LATE_PULSE',
           'MAX_GAP_PERIODS', 'MIN_VALID_FRACTION', 'REBASE_SAMPLES']
