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
Deck compliance checks for measured or simulated mid-span signals, without ROS.

The limits are EN 1990 A2.4.4.2.1(4)P (peak deck acceleration, 3.5 m/s^2 ballasted, 5 m/s^2
direct fastening) and L/600 for the displacement as the paper applies it (A2.4.4.2.3(1)).
A causal low-pass at max(30 Hz, 1.5 n0, n3) (the frequency range of A2.4.4.2.1(4)P) prepares
measured accelerations; a hysteresis state machine turns a signal into OK / WARN / ERROR
without flapping; a passage verdict compares its peaks with the limits. The compliance monitor
node wires these to ROS; offline analysis can use them directly.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import eurocode


class Level(enum.IntEnum):
    """Status levels, numbered as diagnostic_msgs/DiagnosticStatus."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


def _positive(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value > 0.0):
        raise ValueError(f'{name} must be positive and finite, got {value!r}')
    return float(value)


@dataclass(frozen=True)
class ComplianceLimits:
    """
    Limits of one deck.

    Parameters
    ----------
    acceleration_limit_m_per_s2 : float
        Peak deck acceleration limit [m/s^2] (EN 1990 A2.4.4.2.1(4)P).
    displacement_limit_m : float
        Peak mid-span displacement limit [m] (L/600, A2.4.4.2.3(1)).

    """

    acceleration_limit_m_per_s2: float
    displacement_limit_m: float

    def __post_init__(self) -> None:
        _positive(self.acceleration_limit_m_per_s2, 'acceleration_limit_m_per_s2')
        _positive(self.displacement_limit_m, 'displacement_limit_m')


def deck_limits(track_form: str, span_m: float,
                acceleration_limit_m_per_s2: Optional[float] = None,
                displacement_limit_m: Optional[float] = None) -> ComplianceLimits:
    """
    Return the recommended limits for a track form and span, or the given ones (a National Annex).

    ``None`` (or 0) takes the EN 1990 value: 3.5 / 5 m/s^2 by track form, and L / 600.

    """
    if track_form not in eurocode.TRACK_FORMS:
        raise ValueError(f'track_form must be one of {eurocode.TRACK_FORMS}, got {track_form!r}')
    acc = acceleration_limit_m_per_s2 or eurocode.acceleration_limit_m_per_s2(track_form)
    disp = displacement_limit_m or eurocode.displacement_limit_m(span_m)
    return ComplianceLimits(acc, disp)


class HysteresisLevel:
    """
    OK / WARN / ERROR of a utilisation ratio (|signal| / limit) that does not flap.

    A level is raised at once when the ratio reaches its trigger (``warn_fraction`` for WARN,
    1 for ERROR); it is lowered only after the ratio has stayed below ``clear_fraction`` times
    that trigger for ``hold_time_s`` without interruption.

    Parameters
    ----------
    warn_fraction : float
        WARN trigger as a fraction of the limit, in (0, 1).
    clear_fraction : float
        Clear level as a fraction of the trigger, in (0, 1].
    hold_time_s : float
        Minimum time below the clear level before a level is lowered [s], >= 0.

    """

    def __init__(self, warn_fraction: float = 0.8, clear_fraction: float = 0.9,
                 hold_time_s: float = 1.0) -> None:
        self.configure(warn_fraction, clear_fraction, hold_time_s)
        self.level = Level.OK
        self._below_since_s: Optional[float] = None

    def configure(self, warn_fraction: float, clear_fraction: float, hold_time_s: float) -> None:
        """Change the thresholds (the current level is kept)."""
        check_hysteresis(warn_fraction, clear_fraction, hold_time_s)
        self.warn_fraction = float(warn_fraction)
        self.clear_fraction = float(clear_fraction)
        self.hold_time_s = float(hold_time_s)

    def _trigger(self, level: Level) -> float:
        return {Level.OK: 0.0, Level.WARN: self.warn_fraction, Level.ERROR: 1.0}[level]

    def raw_level(self, ratio: float) -> Level:
        """Return the level of a ratio without hysteresis."""
        if ratio >= 1.0:
            return Level.ERROR
        if ratio >= self.warn_fraction:
            return Level.WARN
        return Level.OK

    def update(self, ratio: float, time_s: float) -> Level:
        """
        Feed one utilisation ratio at ``time_s`` [s]; returns the (possibly new) level.

        A non-finite ratio or time is no evidence either way: the level stays and its hold
        restarts (a NaN never lowers a level).

        """
        if not (math.isfinite(ratio) and math.isfinite(time_s)):
            self._below_since_s = None
            return self.level
        raw = self.raw_level(ratio)
        if raw >= self.level:
            self.level = raw
            self._below_since_s = None
            return self.level
        if ratio >= self.clear_fraction * self._trigger(self.level):
            self._below_since_s = None
            return self.level
        if self._below_since_s is None or time_s < self._below_since_s:
            self._below_since_s = time_s
        if time_s - self._below_since_s >= self.hold_time_s:
            lowered = Level.WARN if (self.level == Level.ERROR
                                     and ratio >= self.clear_fraction * self.warn_fraction
                                     ) else Level.OK
            self.level = lowered
            self._below_since_s = None
        return self.level

    def interrupt(self) -> None:
        """
        Restart the hold, keeping the level (after a gap in the data or a clock reset).

        A level lowers only after ``hold_time_s`` of samples below its clear level; a time
        without samples is not such a time.

        """
        self._below_since_s = None

    def reset(self) -> None:
        """Back to OK (forget the past: only for a deck known to be at rest)."""
        self.level = Level.OK
        self._below_since_s = None


def check_hysteresis(warn_fraction: float, clear_fraction: float, hold_time_s: float) -> None:
    """Raise ValueError naming the bad hysteresis setting."""
    if not 0.0 < warn_fraction < 1.0:
        raise ValueError(f'warn_fraction must be in (0, 1), got {warn_fraction!r}')
    if not 0.0 < clear_fraction <= 1.0:
        raise ValueError(f'clear_fraction must be in (0, 1], got {clear_fraction!r}')
    if not (math.isfinite(hold_time_s) and hold_time_s >= 0.0):
        raise ValueError(f'hold_time_s must be >= 0, got {hold_time_s!r}')


class LowPassFilter:
    """
    Causal Butterworth low-pass with its state kept between calls (scipy.signal sosfilt).

    Parameters
    ----------
    cutoff_hz : float
        -3 dB frequency [Hz], below the Nyquist frequency.
    sample_rate_hz : float
        Sampling rate of the signal [Hz].
    order : int
        Filter order (default 4).

    """

    def __init__(self, cutoff_hz: float, sample_rate_hz: float, order: int = 4) -> None:
        from scipy import signal

        _positive(cutoff_hz, 'cutoff_hz')
        _positive(sample_rate_hz, 'sample_rate_hz')
        if cutoff_hz >= 0.5 * sample_rate_hz:
            raise ValueError(f'cutoff_hz {cutoff_hz!r} must be below the Nyquist frequency '
                             f'{0.5 * sample_rate_hz!r} Hz of sample_rate_hz')
        self.cutoff_hz = float(cutoff_hz)
        self.sample_rate_hz = float(sample_rate_hz)
        self._sos = signal.butter(order, cutoff_hz, btype='low', output='sos', fs=sample_rate_hz)
        self._state = np.zeros((self._sos.shape[0], 2))
        self._sections = [tuple(float(c) for c in row) for row in self._sos]

    def __call__(self, samples: ArrayLike) -> NDArray[np.float64]:
        """Filter the next samples, continuing from the previous call."""
        from scipy import signal

        x = np.atleast_1d(np.asarray(samples, dtype=float))
        if x.size == 1:
            return np.array([self.step(float(x[0]))])
        y, self._state = signal.sosfilt(self._sos, x, zi=self._state)
        return y

    def step(self, sample: float) -> float:
        """
        Filter one sample (a live stream): the recursion of sosfilt, without its overhead.

        Notes
        -----
        Each second-order section in transposed direct form II, as scipy.signal.sosfilt:
        y = b0 x + z0, z0' = b1 x - a1 y + z1, z1' = b2 x - a2 y (a0 = 1), y feeding the next.

        """
        state = self._state
        value = sample
        for k, (b0, b1, b2, _, a1, a2) in enumerate(self._sections):
            z0, z1 = state[k, 0], state[k, 1]
            y = b0 * value + z0
            state[k, 0] = b1 * value - a1 * y + z1
            state[k, 1] = b2 * value - a2 * y
            value = y
        return float(value)

    def reset(self) -> None:
        """Forget the past (the signal restarts at rest)."""
        self._state[:] = 0.0


def lowpass_cutoff_hz(first_frequency_hz: float, third_frequency_hz: float) -> float:
    """max(30 Hz, 1.5 n0, n3), EN 1990 A2.4.4.2.1(4)P [Hz]."""
    return eurocode.cutoff_frequency_hz(first_frequency_hz, third_frequency_hz)


class PeakTracker:
    """
    Largest |value| seen and its time (the value's sign is kept in ``signed_value``).

    Non-finite values are not taken: they are counted in ``rejected``.

    """

    def __init__(self) -> None:
        self.peak = 0.0
        self.time_s = math.nan
        self.signed_value = 0.0
        self.count = 0
        self.rejected = 0

    def update(self, value: float, time_s: float) -> None:
        """Take one sample (a non-finite one is counted in ``rejected`` and left out)."""
        if not math.isfinite(value):
            self.rejected += 1
            return
        self.count += 1
        if abs(value) > self.peak or self.count == 1:
            self.peak = abs(value)
            self.time_s = time_s
            self.signed_value = value


@dataclass(frozen=True)
class PassageVerdict:
    """
    Compliance of one passage: its peaks against the limits.

    Peaks are absolute values [m/s^2, m]; margins are limit minus peak (negative: exceeded);
    times are on the caller's time base [s]. A passage judged on data that did not cover it
    whole (axles missing, a stream that started late, ended early or has gaps, rejected
    samples in its window) carries an ``incomplete_reason``: its outcome is ``incomplete``,
    never ``pass``, whatever its peaks.

    """

    train: str
    speed_kmh: float
    peak_acceleration_m_per_s2: float
    time_of_peak_acceleration_s: float
    peak_displacement_m: float
    acceleration_limit_m_per_s2: float
    displacement_limit_m: float
    peak_source: str = 'exact'
    incomplete_reason: str = ''
    rejected_samples: int = 0

    @property
    def acceleration_margin_m_per_s2(self) -> float:
        """Acceleration limit minus peak [m/s^2]."""
        return self.acceleration_limit_m_per_s2 - self.peak_acceleration_m_per_s2

    @property
    def displacement_margin_m(self) -> float:
        """Displacement limit minus peak [m]."""
        return self.displacement_limit_m - self.peak_displacement_m

    @property
    def complete(self) -> bool:
        """Tell whether the passage was judged on data that covered it whole."""
        return not self.incomplete_reason

    @property
    def within_limits(self) -> bool:
        """Both peaks (as seen) within their limits."""
        return self.acceleration_margin_m_per_s2 >= 0.0 and self.displacement_margin_m >= 0.0

    @property
    def passed(self) -> bool:
        """Complete, and both peaks within their limits."""
        return self.complete and self.within_limits

    @property
    def outcome(self) -> str:
        """``'pass'``, ``'fail'`` or ``'incomplete'``."""
        if not self.complete:
            return 'incomplete'
        return 'pass' if self.within_limits else 'fail'

    @property
    def level(self) -> Level:
        """OK for pass, ERROR for fail, WARN for incomplete."""
        return {'pass': Level.OK, 'fail': Level.ERROR, 'incomplete': Level.WARN}[self.outcome]


def passage_verdict(train: str, speed_kmh: float, peak_acceleration_m_per_s2: float,
                    time_of_peak_acceleration_s: float, peak_displacement_m: float,
                    limits: ComplianceLimits, peak_source: str = 'exact',
                    incomplete_reason: str = '', rejected_samples: int = 0) -> PassageVerdict:
    """Compare a passage's peaks with the deck limits (incomplete when a reason is given)."""
    return PassageVerdict(train, float(speed_kmh), abs(float(peak_acceleration_m_per_s2)),
                          float(time_of_peak_acceleration_s), abs(float(peak_displacement_m)),
                          limits.acceleration_limit_m_per_s2, limits.displacement_limit_m,
                          peak_source, incomplete_reason, int(rejected_samples))


__all__ = ['ComplianceLimits', 'HysteresisLevel', 'Level', 'LowPassFilter', 'PassageVerdict',
           'PeakTracker', 'check_hysteresis', 'deck_limits', 'lowpass_cutoff_hz',
           'passage_verdict']
