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
The compliance monitor without ROS: sample admission, staleness, the level, passage windows.

``LiveMonitor`` takes what the ``compliance_monitor`` node receives (samples, passage
descriptions, axle events, exact peaks) with the node's clock, all as integer nanoseconds of
ROS time, and answers with the level for ``/diagnostics``, its key/values, and the verdicts
to publish. The rules:

- A sample is admitted only with a positive stamp, not more than ``future_bound_s`` ahead of
  the clock, after the last admitted stamp of its stream (duplicates and backward stamps are
  refused) and a finite value. Refused samples are counted by stream and by rule; they do not
  count as received, so a stream of them goes STALE (a data fault), never OK.
- The level is the hysteresis machine of ``physics.compliance`` on the latest admitted values
  of both streams, on the sample stamps but never ahead of the clock (a future stamp cannot
  shorten ``hold_time_s``), and the hold accrues only while both streams deliver (a NaN or
  silent stream cannot let a level clear). STALE when a stream has had no admitted sample for
  ``stale_timeout_s``, except that an ERROR seen on the other stream stays ERROR.
- A passage is judged once, and pass only on positive evidence that the whole train crossed.
  With ``use_exact_peaks`` (a simulated deck, the default) that evidence is the simulator's
  exact peaks reporting the passage complete: a partial report is an incomplete verdict with
  the simulator's reason, and peaks that do not come within ``peaks_wait_s`` of wall time
  after the window end make it incomplete ("exact peaks not received"), never a stream
  verdict. Without them (a real deck sensor) the streams are judged over the window, which
  they must cover (first sample within one sample period of the first entry, a sample at or
  after the window end, no gap over ``max_gap_periods`` sample periods, no refused sample in
  the window) and the axles need evidence of their own: an axle event of every axle of the
  passage (``axle_events_topic``). Otherwise the verdict is incomplete, with the reasons. A
  window described after its first samples gets them from a bounded history.
- Waits that the load of the machine lengthens are wall time (``monotonic_ns``): on simulated
  time a busy machine delivers the same data later, and the verdict must not change. When
  the clock itself stops (the simulated time source died) with passages open, they are judged
  incomplete ``peaks_wait_s`` of wall time later, rather than never.
- At most ``max_open_windows`` passages are watched at once; a new one sheds the oldest with
  an incomplete verdict, counted. Work per call is bounded by that number.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
import math
import time
from typing import Callable, Optional

from ..contract import admission, MONITOR_RULE_KEYS as RULE_KEYS, NS_PER_S, s_to_ns
from ..contract.layouts import number
from ..contract.records import (AxleEvent, entry_instant_ns, PassageDescription,
                                PassagePeaksReport, span_shift_ns, VerdictReport)
from ..physics import compliance, plausibility
from ..physics.compliance import Level
from ..physics.eurocode import TRACK_FORMS

STREAMS = ('acceleration', 'displacement')
FIELDS = {'acceleration': 'linear_acceleration.z', 'displacement': 'point.z'}
RULES = ('non-finite', 'stamp not positive', 'out of order', 'future')
PERIOD_HISTORY = 16
EXACT_PEAKS_MEMORY = 64
JUDGED_MEMORY = 256
# recent samples per stream and axle events, given to a window described after them
HISTORY_SAMPLES = 8192
HISTORY_AXLE_EVENTS = 2048
CLOCK_BACK_TOLERANCE_NS = 1_000_000
START_JITTER = 1.1


def _seconds(value_ns: float) -> str:
    value_s = value_ns / NS_PER_S
    return f'{value_s:.2f} s' if abs(value_s) >= 0.1 else f'{value_s:.3f} s'


@dataclass(frozen=True)
class MonitorSettings:
    """
    Everything the monitor is set to (the node's parameters).

    Parameters
    ----------
    span_m, first_frequency_hz, third_frequency_hz : float
        The deck: span [m] (for L/600 and the window), n0 and n3 [Hz] (low-pass cutoff,
        two first-mode periods of free vibration closing each window).
    track_form : str
        ``ballasted`` or ``direct_fastening`` (EN 1990 A2.4.4.2.1(4)P).
    acceleration_limit_m_per_s2, displacement_limit_m : float
        0 for the EN 1990 values (3.5 / 5 m/s^2, L/600).
    warn_fraction, clear_fraction, hold_time_s : float
        Hysteresis (``physics.compliance.HysteresisLevel``); hold in s.
    stale_timeout_s : float
        STALE after this long without an admitted sample on a stream [s].
    future_bound_s : float
        Samples stamped more than this ahead of the clock are refused [s].
    lowpass, lowpass_order
        Low-pass the acceleration at max(30 Hz, 1.5 n0, n3) (Butterworth of that order).
    use_exact_peaks : bool, peaks_wait_s : float
        Judge from the exact peaks; how long after a window to wait for them, in wall time
        (at least ``plausibility.MIN_PEAKS_WAIT_S``: longer than the simulator may wait for
        an axle) [s].
    max_gap_periods : float
        Longest gap between samples in a window, in sample periods [-].
    max_open_windows : int
        Passages watched at once; more shed the oldest.
    span_start_m : float
        Where this deck starts behind the entrance the descriptions and axle events are
        stamped at (span k of a viaduct) [m]: its window opens when the first axle reaches
        it, ``records.span_shift_ns`` after the passage's stamp; verdicts keep that stamp.
    window_length_m : float
        The length every axle crosses before this stream's window closes [m]: 0 for the
        span; a span of a deck given by its modes rings while any axle is on the deck, so its
        window is the whole deck's (``live.spans.span_decks``).

    """

    span_m: float = 30.0
    first_frequency_hz: float = 3.183
    third_frequency_hz: float = 28.65
    track_form: str = 'ballasted'
    acceleration_limit_m_per_s2: float = 0.0
    displacement_limit_m: float = 0.0
    warn_fraction: float = 0.8
    clear_fraction: float = 0.9
    hold_time_s: float = 1.0
    stale_timeout_s: float = 2.0
    future_bound_s: float = 2.0
    lowpass: bool = False
    lowpass_order: int = 4
    use_exact_peaks: bool = True
    peaks_wait_s: float = 10.0
    max_gap_periods: float = 3.0
    max_open_windows: int = 32
    span_start_m: float = 0.0
    window_length_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ('span_m', 'first_frequency_hz', 'third_frequency_hz', 'stale_timeout_s'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be positive and finite, got {value!r}')
        for name in ('acceleration_limit_m_per_s2', 'displacement_limit_m', 'peaks_wait_s',
                     'window_length_m'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} must be >= 0 and finite, got {value!r}')
        if self.peaks_wait_s < plausibility.MIN_PEAKS_WAIT_S:
            raise ValueError(
                f'peaks_wait_s must be at least {plausibility.MIN_PEAKS_WAIT_S:g} s (the '
                f'simulator waits up to max_axle_wait_s <= {plausibility.MAX_AXLE_WAIT_S:g} s '
                f'of wall time for an axle before it reports a passage), got '
                f'{self.peaks_wait_s!r}')
        if self.track_form not in TRACK_FORMS:
            raise ValueError(f'track_form must be one of {TRACK_FORMS}, got {self.track_form!r}')
        compliance.check_hysteresis(self.warn_fraction, self.clear_fraction, self.hold_time_s)
        plausibility.FUTURE_STAMP_S.check(self.future_bound_s, 'future_bound_s')
        if not (math.isfinite(self.max_gap_periods) and self.max_gap_periods >= 1.0):
            raise ValueError(f'max_gap_periods must be >= 1 and finite, '
                             f'got {self.max_gap_periods!r}')
        if isinstance(self.max_open_windows, bool) or not (
                isinstance(self.max_open_windows, int) and self.max_open_windows >= 1):
            raise ValueError(f'max_open_windows must be an integer >= 1, '
                             f'got {self.max_open_windows!r}')
        if not (isinstance(self.span_start_m, (int, float)) and math.isfinite(self.span_start_m)
                and self.span_start_m >= 0.0):
            raise ValueError(f'span_start_m must be >= 0 and finite, got {self.span_start_m!r}')

    @property
    def limits(self) -> compliance.ComplianceLimits:
        """Return the deck limits in use."""
        return compliance.deck_limits(self.track_form, self.span_m,
                                      self.acceleration_limit_m_per_s2,
                                      self.displacement_limit_m)

    @property
    def cutoff_hz(self) -> float:
        """Low-pass cutoff max(30 Hz, 1.5 n0, n3) [Hz]."""
        return compliance.lowpass_cutoff_hz(self.first_frequency_hz, self.third_frequency_hz)

    @property
    def tail_ns(self) -> int:
        """Free vibration closing a window: two first-mode periods [ns]."""
        return s_to_ns(2.0 / self.first_frequency_hz)


class StreamGate:
    """
    Admission of one stream's samples, with its counters, period and freshness.

    Parameters
    ----------
    name : str
        ``acceleration`` or ``displacement`` (used in reasons and keys).

    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.field = FIELDS.get(name, name)
        self.rejected = dict.fromkeys(RULES, 0)
        self.received = 0
        self.accepted = 0
        self.reset()

    def reset(self) -> None:
        """Forget the stamps (after the clock went back); counters are kept."""
        self.last_stamp_ns: Optional[int] = None
        self.last_accepted_rx_ns: Optional[int] = None
        self.last_rx_ns: Optional[int] = None
        self.rejected_since_accepted = 0
        self._intervals: deque[int] = deque(maxlen=PERIOD_HISTORY)
        self._period_ns: Optional[float] = None

    @property
    def rejected_total(self) -> int:
        """Count the samples refused so far."""
        return sum(self.rejected.values())

    def admit(self, stamp_ns: int, value: float, now_ns: int, future_bound_ns: int
              ) -> Optional[str]:
        """None when the sample is admitted, else the one-line reason it is refused."""
        self.received += 1
        self.last_rx_ns = now_ns
        rule, reason = self._check(stamp_ns, value, now_ns, future_bound_ns)
        if rule is not None:
            self.rejected[rule] += 1
            self.rejected_since_accepted += 1
            return f'{self.name} sample stamped {stamp_ns / NS_PER_S:.9f} s rejected: {reason}'
        if self.last_stamp_ns is not None:
            self._intervals.append(stamp_ns - self.last_stamp_ns)
            ordered = sorted(self._intervals)
            self._period_ns = float(ordered[(len(ordered) - 1) // 4])
        self.last_stamp_ns = stamp_ns
        self.last_accepted_rx_ns = now_ns
        self.rejected_since_accepted = 0
        self.accepted += 1
        return None

    def _check(self, stamp_ns: int, value: float, now_ns: int, future_bound_ns: int
               ) -> tuple[Optional[str], str]:
        if stamp_ns <= 0:
            return 'stamp not positive', f'header.stamp must be positive, got {stamp_ns} ns'
        if now_ns > 0 and stamp_ns > now_ns + future_bound_ns:
            return 'future', (f'header.stamp must be at most future_bound_s = '
                              f'{future_bound_ns / NS_PER_S:g} s ahead of the clock, got '
                              f'{(stamp_ns - now_ns) / NS_PER_S:.3f} s ahead')
        if not math.isfinite(value):
            return 'non-finite', f'{self.field} must be finite, got {value!r}'
        if self.last_stamp_ns is not None and stamp_ns <= self.last_stamp_ns:
            word = 'duplicate' if stamp_ns == self.last_stamp_ns else 'backward'
            return 'out of order', (f'header.stamp must be after the last accepted one '
                                    f'({self.last_stamp_ns / NS_PER_S:.9f} s), got a {word} '
                                    f'stamp')
        return None, ''

    def period_ns(self) -> Optional[float]:
        """
        Estimate the sample period [ns]: lower quartile of the last 16 intervals, None before two.

        Lost samples only lengthen intervals, so the lower quartile keeps the rate of a grid
        that lost up to three samples in four (a median would flip between two rates).

        """
        return self._period_ns

    def stale(self, now_ns: int, stale_timeout_ns: int) -> bool:
        """No admitted sample for longer than the timeout."""
        if self.last_accepted_rx_ns is None:
            return True
        return now_ns - self.last_accepted_rx_ns > stale_timeout_ns

    def stale_reason(self, stale_timeout_s: float) -> str:
        """Why the stream is stale."""
        if self.rejected_since_accepted:
            kinds = ', '.join(rule for rule in RULES if self.rejected[rule])
            return (f'data fault: no valid {self.name} sample for {stale_timeout_s:g} s '
                    f'({self.rejected_since_accepted} rejected: {kinds})')
        return f'no {self.name} sample for {stale_timeout_s:g} s'


class _Coverage:
    """What one stream delivered inside one passage window."""

    __slots__ = ('first_ns', 'last_ns', 'max_gap_ns', 'past_end', 'rejected', 'peak')

    def __init__(self) -> None:
        self.first_ns: Optional[int] = None
        self.last_ns: Optional[int] = None
        self.max_gap_ns = 0
        self.past_end = False
        self.rejected = 0
        self.peak = compliance.PeakTracker()

    def take(self, stamp_ns: int, value: float, start_ns: int, end_ns: int) -> None:
        if stamp_ns < start_ns or self.past_end:
            return
        if self.last_ns is not None:
            self.max_gap_ns = max(self.max_gap_ns, stamp_ns - self.last_ns)
        else:
            self.first_ns = stamp_ns
        self.last_ns = stamp_ns
        if stamp_ns <= end_ns:
            self.peak.update(value, stamp_ns / NS_PER_S)
        if stamp_ns >= end_ns:
            self.past_end = True

    def reasons(self, name: str, start_ns: int, end_ns: int, period_ns: Optional[float],
                max_gap_periods: float) -> list[str]:
        """Why this stream does not cover the window ([] when it does)."""
        if self.first_ns is None:
            return [f'{name} stream missing']
        out = []
        if period_ns is None:
            out.append(f'{name} stream rate unknown (fewer than two samples)')
        elif self.first_ns - start_ns > START_JITTER * period_ns:
            out.append(f'{name} stream starts {_seconds(self.first_ns - start_ns)} after the '
                       f'first entry')
        if not self.past_end:
            out.append(f'{name} stream ends {_seconds(end_ns - self.last_ns)} before the '
                       f'window end')
        if period_ns is not None and self.max_gap_ns > max_gap_periods * period_ns:
            out.append(f'gap of {_seconds(self.max_gap_ns)} in {name}')
        if self.rejected:
            out.append(f'{self.rejected} rejected {name} samples in the window')
        return out


@dataclass
class _Window:
    """One passage being watched."""

    passage: PassageDescription
    end_ns: int
    seen_ns: int
    coverage: dict[str, _Coverage] = field(
        default_factory=lambda: {name: _Coverage() for name in STREAMS})
    axles_seen: set[int] = field(default_factory=set)
    # wall time [ns] when the clock first reached the window's end (the wait for its peaks)
    due_wall_ns: Optional[int] = None
    # when the first axle reaches this deck (the passage's stamp but on a viaduct's span k)
    start_ns: Optional[int] = None

    def __post_init__(self) -> None:
        if self.start_ns is None:
            self.start_ns = self.passage.first_entry_ns

    def contains(self, stamp_ns: int) -> bool:
        return self.start_ns <= stamp_ns <= self.end_ns

    def count_axle(self, train: str, axle_index: int, stamp_ns: int) -> None:
        p = self.passage
        if (train == p.train_name and 1 <= axle_index <= p.n_axles
                and self.start_ns - CLOCK_BACK_TOLERANCE_NS <= stamp_ns <= self.end_ns):
            self.axles_seen.add(axle_index)


class LiveMonitor:
    """
    The compliance monitor's state and rules; every call takes the clock ``now_ns``.

    Methods return what the node must act on: verdicts (``VerdictReport``) to publish and, for
    samples, the reason of a refusal to log. ``level``, ``message`` and ``status_values``
    give the ``/diagnostics`` status; ``notices`` collects one-off lines to log.

    """

    def __init__(self, settings: MonitorSettings,
                 monotonic_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self.settings = settings
        self._monotonic_ns = monotonic_ns
        self._clock_moved_wall_ns = monotonic_ns()
        self._limits = settings.limits
        s = settings
        self._hysteresis = compliance.HysteresisLevel(s.warn_fraction, s.clear_fraction,
                                                      s.hold_time_s)
        self.gates = {name: StreamGate(name) for name in STREAMS}
        self.level = Level.STALE
        self.message = 'no data yet'
        self.status_changes = 0
        self._stale_names: tuple[str, ...] = STREAMS
        self._ratio = dict.fromkeys(STREAMS, 0.0)
        self._report = {name: compliance.PeakTracker() for name in STREAMS}
        self._filter: Optional[compliance.LowPassFilter] = None
        self._filter_rate_hz: Optional[float] = None
        self._now_ns: Optional[int] = None
        self._windows: list[_Window] = []
        self._history = {name: deque(maxlen=HISTORY_SAMPLES) for name in STREAMS}
        self._axle_history: deque[tuple[str, int, int]] = deque(maxlen=HISTORY_AXLE_EVENTS)
        self._exact: dict[int, PassagePeaksReport] = {}
        self._judged: deque[int] = deque(maxlen=JUDGED_MEMORY)
        self.notices: list[str] = []
        self._pending: list[VerdictReport] = []
        self.verdicts = 0
        self.outcomes = {'pass': 0, 'fail': 0, 'incomplete': 0}
        self.last_verdict = 'none'
        self.last_incomplete_reason = ''
        self.passages_shed = 0
        self.rejected_passages = 0
        self.rejected_peaks = 0
        self.rejected_axle_events = 0
        self.clock_resets = 0

    # --------------------------------------------------------------------------- settings

    def configure(self, settings: MonitorSettings) -> None:
        """Take new settings (live parameters); the level and the windows are kept."""
        lowpass_changed = settings.lowpass != self.settings.lowpass
        self._limits = settings.limits
        self._hysteresis.configure(settings.warn_fraction, settings.clear_fraction,
                                   settings.hold_time_s)
        self.settings = settings
        if lowpass_changed:
            self._filter = None
            self._filter_rate_hz = None

    @property
    def limits(self) -> compliance.ComplianceLimits:
        """Return the limits in use."""
        return self._limits

    @property
    def open_windows(self) -> int:
        """Passages being watched."""
        return len(self._windows)

    # ------------------------------------------------------------------------------ clock

    def _clock(self, now_ns: int) -> list[VerdictReport]:
        previous, self._now_ns = self._now_ns, now_ns
        if previous is None or now_ns > previous:
            self._clock_moved_wall_ns = self._monotonic_ns()
        if previous is None or now_ns >= previous - CLOCK_BACK_TOLERANCE_NS:
            return []
        self.clock_resets += 1
        reason = (f'clock went back from {previous / NS_PER_S:.3f} s to '
                  f'{now_ns / NS_PER_S:.3f} s')
        self.notices.append(f'{reason}: stream stamps forgotten, open passages judged '
                            f'incomplete')
        for gate in self.gates.values():
            gate.reset()
        for history in self._history.values():
            history.clear()
        self._axle_history.clear()
        self._hysteresis.interrupt()
        if self._filter is not None:
            self._filter.reset()
        out = [self._close(w, None, reason) for w in list(self._windows)]
        return out

    # ---------------------------------------------------------------------------- samples

    def on_acceleration(self, stamp_ns: int, acceleration_m_per_s2: float, now_ns: int
                        ) -> Optional[str]:
        """One acceleration sample [m/s^2, positive downwards]; the refusal reason or None."""
        return self._on_sample('acceleration', stamp_ns, acceleration_m_per_s2, now_ns)

    def on_displacement(self, stamp_ns: int, displacement_m: float, now_ns: int
                        ) -> Optional[str]:
        """One displacement sample [m, positive downwards]; the refusal reason or None."""
        return self._on_sample('displacement', stamp_ns, displacement_m, now_ns)

    def _on_sample(self, name: str, stamp_ns: int, value: float, now_ns: int) -> Optional[str]:
        self._pending.extend(self._clock(now_ns))
        gate = self.gates[name]
        reason = gate.admit(int(stamp_ns), float(value), now_ns,
                            s_to_ns(self.settings.future_bound_s))
        if reason is not None:
            self._history[name].append((stamp_ns, None))
            for window in self._windows:
                if window.contains(stamp_ns):
                    window.coverage[name].rejected += 1
            self._update_level(now_ns)
            return reason
        if name == 'acceleration':
            value = self._filtered(stamp_ns, value)
        limit = (self._limits.acceleration_limit_m_per_s2 if name == 'acceleration'
                 else self._limits.displacement_limit_m)
        self._ratio[name] = abs(value) / limit
        self._report[name].update(value, stamp_ns / NS_PER_S)
        self._history[name].append((stamp_ns, value))
        for window in self._windows:
            window.coverage[name].take(stamp_ns, value, window.start_ns, window.end_ns)
        machine_ns = min(stamp_ns, now_ns) if now_ns > 0 else stamp_ns
        if not all(self._current(g, stamp_ns) for g in self.gates.values()):
            # no hold time accrues while a stream is unknown: a level may rise, not clear
            self._hysteresis.interrupt()
        self._hysteresis.update(max(self._ratio.values()), machine_ns / NS_PER_S)
        self._update_level(now_ns)
        return None

    def _current(self, gate: StreamGate, stamp_ns: int) -> bool:
        """
        Check that the stream has a valid sample near this stamp.

        Near: within max_gap_periods of its period.
        """
        period = gate.period_ns()
        if gate.last_stamp_ns is None or period is None:
            return False
        return stamp_ns - gate.last_stamp_ns <= self.settings.max_gap_periods * period

    def take_pending(self) -> list[VerdictReport]:
        """Take the verdicts produced inside sample calls (a clock reset) since the last call."""
        out, self._pending = self._pending, []
        return out

    def _filtered(self, stamp_ns: int, value: float) -> float:
        s = self.settings
        if not s.lowpass:
            return value
        period = self.gates['acceleration'].period_ns()
        if period is None or period <= 0:
            return value if self._filter is None else self._filter.step(value)
        rate_hz = NS_PER_S / period
        designed_hz = self._filter_rate_hz
        if designed_hz is None or abs(rate_hz / designed_hz - 1.0) > 0.05:
            self._filter_rate_hz = rate_hz
            try:
                self._filter = compliance.LowPassFilter(s.cutoff_hz, rate_hz, s.lowpass_order)
                self.notices.append(f'low-pass at {s.cutoff_hz:.1f} Hz for samples at '
                                    f'{rate_hz:.1f} Hz')
            except ValueError as error:
                self._filter = None
                self.notices.append(f'low-pass not applied: {error}')
        return value if self._filter is None else self._filter.step(value)

    # ------------------------------------------------------------------------------ level

    def _update_level(self, now_ns: int) -> bool:
        s = self.settings
        stale_ns = s_to_ns(s.stale_timeout_s)
        stale = [g for g in self.gates.values() if g.stale(now_ns, stale_ns)]
        machine = self._hysteresis.level
        if not stale:
            level = machine
        elif machine == Level.ERROR and len(stale) < len(self.gates):
            level = Level.ERROR
        else:
            level = Level.STALE
        if level == Level.STALE and self.level != Level.STALE:
            self._hysteresis.interrupt()
        stale_names = tuple(g.name for g in stale)
        if level == self.level and stale_names == self._stale_names:
            return False
        utilisation = (f'utilisation {100 * max(self._ratio.values()):.1f} % of the governing '
                       f'limit')
        reasons = '; '.join(g.stale_reason(s.stale_timeout_s) for g in stale)
        if not stale:
            message = utilisation
        elif not any(g.received for g in self.gates.values()):
            message = 'no data yet'
        elif level == Level.ERROR:
            message = f'{utilisation}; {reasons}'
        else:
            message = reasons
        self.level, self.message, self._stale_names = level, message, stale_names
        self.status_changes += 1
        return True

    def status_values(self, now_ns: int) -> tuple[tuple[str, str], ...]:
        """Build the key/values of the ``/diagnostics`` status (units in the keys)."""
        s = self.settings
        last = [g.last_accepted_rx_ns for g in self.gates.values()
                if g.last_accepted_rx_ns is not None]
        age = 'nan' if not last else number((now_ns - max(last)) / NS_PER_S)
        gates = self.gates.values()
        values = [
            ('Peak acceleration since last report (m/s^2)',
             number(self._report['acceleration'].peak)),
            ('Peak displacement since last report (m)',
             number(self._report['displacement'].peak)),
            ('Acceleration limit (m/s^2)', number(self._limits.acceleration_limit_m_per_s2)),
            ('Displacement limit (m)', number(self._limits.displacement_limit_m)),
            ('Utilisation (% of limit)', number(100.0 * max(self._ratio.values()))),
            ('Warn fraction (-)', number(s.warn_fraction)),
            ('Track form', s.track_form),
            ('Span (m)', number(s.span_m)),
            ('Low-pass cutoff (Hz)', number(s.cutoff_hz) if s.lowpass else 'off'),
            ('Time since last sample (s)', age),
            ('Samples received', str(sum(g.received for g in gates))),
            ('Samples accepted', str(sum(g.accepted for g in gates))),
        ]
        values += [(f'Rejected {g.name} samples', str(g.rejected_total)) for g in gates]
        values += [(RULE_KEYS[rule], str(sum(g.rejected[rule] for g in gates)))
                   for rule in RULES]
        values += [
            ('Future bound (s)', number(s.future_bound_s)),
            ('Open passage windows', str(len(self._windows))),
            ('Passages shed', str(self.passages_shed)),
            ('Rejected passages', str(self.rejected_passages)),
            ('Rejected passage peaks', str(self.rejected_peaks)),
            ('Rejected axle events', str(self.rejected_axle_events)),
            ('Clock resets', str(self.clock_resets)),
            ('Verdicts', str(self.verdicts)),
        ]
        values += [(f'Verdicts {outcome}', str(count))
                   for outcome, count in self.outcomes.items()]
        values += [('Last verdict', self.last_verdict),
                   ('Last incomplete reason', self.last_incomplete_reason)]
        return tuple(values)

    def reset_report(self) -> None:
        """Start the 'since last report' peaks again."""
        self._report = {name: compliance.PeakTracker() for name in STREAMS}

    # ----------------------------------------------------------------------------- passages

    def admit_description_size(self, count: int) -> Optional[str]:
        """
        Whether a description of ``count`` axles may be parsed.

        None, else the reason (the description is counted as rejected).
        """
        try:
            admission.check_axle_count(count, 'axles in a passage description')
        except admission.Rejection as error:
            self.rejected_passages += 1
            return f'passage description rejected: {error}'
        return None

    def on_passage(self, passage: PassageDescription, now_ns: int) -> list[VerdictReport]:
        """
        Take a passage description, admitted here; verdicts of shed windows or from known peaks.

        Raises
        ------
        admission.Rejection
            For a description beyond the plausibility bounds (counted as rejected).

        """
        try:
            admission.admit_description(passage)
        except admission.Rejection:
            self.rejected_passages += 1
            raise
        out = self._clock(now_ns)
        stamp = passage.first_entry_ns
        if stamp in self._judged or any(w.passage.first_entry_ns == stamp
                                        for w in self._windows):
            return out
        s = self.settings
        while len(self._windows) >= s.max_open_windows:
            self.passages_shed += 1
            out.append(self._close(self._windows[0], None,
                                   f'shed: more than max_open_windows = {s.max_open_windows} '
                                   f'passages open'))
        crossed_m = s.window_length_m or s.span_m
        if s.span_start_m:
            start_ns = stamp + span_shift_ns(s.span_start_m, passage.speed_m_per_s)
            end_ns = entry_instant_ns(start_ns, float(passage.train.axle_offsets_m[-1])
                                      + crossed_m, passage.speed_m_per_s)
        else:
            start_ns, end_ns = stamp, passage.exit_ns(crossed_m)
        window = _Window(passage, end_ns + s.tail_ns, now_ns, start_ns=start_ns)
        # a description that comes after its first samples and axle events (it is latched,
        # the streams are not) still gets them, from the recent history
        for name in STREAMS:
            coverage = window.coverage[name]
            for stamp_ns, value in self._history[name]:
                if value is None:
                    coverage.rejected += window.contains(stamp_ns)
                else:
                    coverage.take(stamp_ns, value, window.start_ns, window.end_ns)
        for event in self._axle_history:
            window.count_axle(*event)
        self._windows.append(window)
        exact = self._exact.get(stamp)
        if exact is not None and s.use_exact_peaks:
            out.append(self._close(window, exact))
        return out

    def reject_passage(self) -> None:
        """Count a passage description refused by the caller (malformed message)."""
        self.rejected_passages += 1

    def on_axle_event(self, event: AxleEvent) -> Optional[str]:
        """
        Take an axle reaching the entrance: counted for the open window of its passage.

        Returns the reason when it is refused (a load, speed or index the simulator refuses
        too: that axle is not in the streams), counted in ``rejected_axle_events``.

        """
        try:
            admission.admit_axle_event(event)
        except admission.Rejection as error:
            self.rejected_axle_events += 1
            return f'axle event {event.name} not counted: {error}'
        entry = (event.train, int(event.axle_index), int(event.stamp_ns) + span_shift_ns(
            self.settings.span_start_m, event.speed_m_per_s))
        self._axle_history.append(entry)
        for window in self._windows:
            window.count_axle(*entry)
        return None

    def reject_axle_event(self) -> None:
        """Count an axle event refused by the caller (malformed message)."""
        self.rejected_axle_events += 1

    def on_exact_peaks(self, peaks: PassagePeaksReport, now_ns: int) -> list[VerdictReport]:
        """Take the exact peaks of a passage: judged now if its window is open."""
        out = self._clock(now_ns)
        self._exact[peaks.first_entry_ns] = peaks
        while len(self._exact) > EXACT_PEAKS_MEMORY:
            self._exact.pop(next(iter(self._exact)))
        if not self.settings.use_exact_peaks:
            return out
        for window in list(self._windows):
            if window.passage.first_entry_ns == peaks.first_entry_ns:
                out.append(self._close(window, peaks))
        return out

    def check(self, now_ns: int) -> list[VerdictReport]:
        """
        Periodic (on wall time, so that it runs when a simulated clock stops).

        staleness, windows whose exact peaks did not come, windows whose streams are done or
        stale.
        """
        out = self._clock(now_ns) + self.take_pending()
        self._update_level(now_ns)
        s = self.settings
        wall_ns = self._monotonic_ns()
        wait_ns = s_to_ns(s.peaks_wait_s)
        stale_ns = s_to_ns(s.stale_timeout_s)
        if self._windows and wall_ns - self._clock_moved_wall_ns > wait_ns:
            reason = (f'clock stopped at {now_ns / NS_PER_S:.3f} s: no time advance for '
                      f'{s.peaks_wait_s:g} s of wall time before the passage was judged')
            self.notices.append(f'{reason}: {len(self._windows)} open passage(s) judged '
                                f'incomplete')
            return out + [self._close(w, None, reason) for w in list(self._windows)]
        for window in list(self._windows):
            # due at the window's end, or when it was described if that was later (a
            # restarted monitor gets the description and the peaks latched, in either order)
            if now_ns < max(window.end_ns, window.seen_ns):
                continue
            if s.use_exact_peaks:
                if window.due_wall_ns is None:
                    window.due_wall_ns = wall_ns
                elif wall_ns - window.due_wall_ns > wait_ns:
                    out.append(self._close(
                        window, None, f'exact peaks not received within peaks_wait_s = '
                                      f'{s.peaks_wait_s:g} s (wall time) of the window end'))
                continue
            done = all((g.last_stamp_ns is not None and g.last_stamp_ns >= window.end_ns)
                       or g.stale(now_ns, stale_ns) for g in self.gates.values())
            if done:
                out.append(self._close(window, None))
        return out

    def _close(self, window: _Window, exact: Optional[PassagePeaksReport],
               forced_reason: str = '') -> VerdictReport:
        self._windows.remove(window)
        passage = window.passage
        self._judged.append(passage.first_entry_ns)
        s = self.settings
        if exact is None and s.use_exact_peaks and not forced_reason:
            exact = self._exact.get(passage.first_entry_ns)
        rejected = sum(c.rejected for c in window.coverage.values())
        if exact is not None:
            reasons = exact_reasons(exact, passage)
            verdict = compliance.passage_verdict(
                passage.train_name, passage.speed_kmh, exact.peaks.peak_acceleration_m_per_s2,
                exact.peaks.time_of_peak_acceleration_s, exact.peaks.peak_displacement_m,
                self._limits,
                'exact', '; '.join(reasons), rejected)
        else:
            reasons = [forced_reason] if forced_reason else []
            for name in STREAMS:
                reasons += window.coverage[name].reasons(
                    name, window.start_ns, window.end_ns, self.gates[name].period_ns(),
                    s.max_gap_periods)
            seen = len(window.axles_seen)
            if s.use_exact_peaks:
                pass                  # the evidence was to be the exact peaks (the reason)
            elif not seen:
                reasons.append('no axle event of this passage: the streams alone cannot show '
                               'that the whole train crossed (axle_events_topic)')
            elif seen < passage.n_axles:
                reasons.append(f'axle events of {seen} of {passage.n_axles} axles')
            acc = window.coverage['acceleration'].peak
            disp = window.coverage['displacement'].peak
            verdict = compliance.passage_verdict(
                passage.train_name, passage.speed_kmh, acc.peak if acc.count else math.nan,
                acc.time_s, disp.peak if disp.count else math.nan, self._limits,
                'stream (low-passed)' if s.lowpass else 'stream', '; '.join(reasons), rejected)
        self.verdicts += 1
        self.outcomes[verdict.outcome] += 1
        self.last_verdict = (f'{verdict.outcome}: {passage.train_name} at {passage.speed_kmh:.1f} '
                             f'km/h, first entry {passage.first_entry_ns / NS_PER_S:.3f} s')
        if not verdict.complete:
            self.last_incomplete_reason = verdict.incomplete_reason
        return VerdictReport(verdict, passage.first_entry_ns)


def exact_reasons(exact: PassagePeaksReport, passage: PassageDescription) -> list[str]:
    """Why exact peaks do not cover a passage whole ([] when they do)."""
    reasons = [exact.incomplete_reason] if exact.incomplete_reason else []
    if exact.train != passage.train_name:
        reasons.append(f'exact peaks are of train {exact.train!r}, the passage of '
                       f'{passage.train_name!r}')
    if exact.axles_expected is not None and exact.axles_expected != passage.n_axles:
        reasons.append(f'exact peaks expect {exact.axles_expected} axles, the passage has '
                       f'{passage.n_axles}')
    seen = exact.axles_seen
    if seen is not None and seen != passage.n_axles and not exact.incomplete_reason:
        n = passage.n_axles
        reasons.append(f'exact peaks of {seen} of {n} axles' if seen < n
                       else f'exact peaks of {seen} axles, the passage has {n}')
    numbers = (exact.peaks.peak_acceleration_m_per_s2, exact.peaks.peak_displacement_m)
    if not all(math.isfinite(x) for x in numbers):
        reasons.append(f'exact peaks not finite: {numbers[0]!r} m/s^2, {numbers[1]!r} m')
    return reasons


__all__ = ['LiveMonitor', 'MonitorSettings', 'StreamGate', 'exact_reasons']
