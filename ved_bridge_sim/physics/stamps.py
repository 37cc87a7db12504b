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
Do the sample stamps of a record increase at the expected rate? One pure check, every reader.

A DAQ stamps its samples on a fixed grid (jitter well below a period). :func:`check_stamps`
takes the stamps in the order they were acquired (a file's row order, a recording's receive
order) and names every place where they do not follow that grid:

- ``step back``: a stamp earlier than the one before it (the clock was set back);
- ``duplicate``: a run of equal stamps (a stuck clock, or samples stamped twice);
- ``step forward``: an interval that is not a whole number of periods (the clock jumped by
  a fraction of a period: no lost sample explains it);
- ``gap``: an interval longer than ``max_gap_s`` (lost samples, or the clock stepped
  forward by whole periods: the stamps cannot tell the two apart);
- ``rate change``: a stretch whose period differs from the expected one by more than
  ``rate_tolerance``.

A fault is a :class:`StampFault` (``kind``, ``at_s`` the last good stamp before it,
``after_s`` the first stamp after it, ``size_s`` how far the stamps moved against the grid).
Short dropouts (up to the gap limit, on the grid) are not faults: the fits take irregular
stamps as they are. The twin refuses a passage with a fault instead of fitting across it
(:meth:`ved_bridge_sim.twin.twin.Twin.process`; the CSV and MCAP readers check
the whole record in its acquisition order, before it is sorted; the live stream cutter,
``twin/stream.py``, checks each passage's stamps in the order they came, with its gap limit in
periods: :class:`StampOptions` ``max_gap_s=0``). :func:`robust_period_s` is the compliance
monitor's period rule (the lower quartile of the intervals: lost samples only lengthen
intervals), which the stream counts a passage's expected samples with.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

STEP_BACK = 'step back'
DUPLICATE = 'duplicate'
STEP_FORWARD = 'step forward'
GAP = 'gap'
RATE_CHANGE = 'rate change'
KINDS = (STEP_BACK, DUPLICATE, STEP_FORWARD, GAP, RATE_CHANGE)
DUPLICATE_PERIODS = 0.01   # intervals below this many periods are equal stamps
SEGMENT_PAUSE_S = 1.0      # a record's stretches are checked apart across longer pauses


@dataclass(frozen=True)
class StampOptions:
    """
    Tolerances of :func:`check_stamps`.

    Parameters
    ----------
    max_gap_s : float
        Longest interval accepted as a dropout (samples lost, stamps on the grid) [s]; at
        least ``min_gap_periods`` periods. 0: the limit is ``min_gap_periods`` periods alone
        (the live stream's, set in periods).
    min_gap_periods : float
        The gap limit in periods when ``max_gap_s`` is shorter [-].
    phase_tolerance : float
        Largest distance of an interval from a whole number of periods [periods].
    rate_tolerance : float
        Largest relative difference of a stretch's median period from the expected one [-].
    block_intervals : int
        Intervals per stretch of the rate check.

    """

    max_gap_s: float = 0.1
    min_gap_periods: float = 25.0
    phase_tolerance: float = 0.25
    rate_tolerance: float = 0.005
    block_intervals: int = 50

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_gap_s) and self.max_gap_s >= 0.0):
            raise ValueError(f'max_gap_s must be finite and >= 0, got {self.max_gap_s!r}')
        for name in ('min_gap_periods', 'rate_tolerance'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and positive, got {value!r}')
        if not 0.0 < self.phase_tolerance < 0.5:
            raise ValueError(f'phase_tolerance must be in (0, 0.5) periods, got '
                             f'{self.phase_tolerance!r}')
        if not (isinstance(self.block_intervals, int) and self.block_intervals >= 5):
            raise ValueError(f'block_intervals must be an integer >= 5, got '
                             f'{self.block_intervals!r}')

    def gap_limit_s(self, period_s: float) -> float:
        """
        Return the longest interval that is a dropout, not a gap, at a sample period.

        Parameters
        ----------
        period_s : float
            The expected sample period [s].

        Returns
        -------
        float
            ``max(max_gap_s, min_gap_periods * period_s)`` [s].

        """
        return max(self.max_gap_s, self.min_gap_periods * period_s)


@dataclass(frozen=True)
class StampFault:
    """
    One place where the stamps leave their grid.

    ``at_s``: the last stamp before the fault [s]; ``after_s``: the first stamp after it [s]
    (for a rate change, the end of the stretch); ``size_s``: the interval minus the expected
    period (negative for a step back) [s], for a duplicate run its length in samples times the
    period, for a rate change the period's change [s]; ``samples``: samples concerned.
    """

    kind: str
    at_s: float
    after_s: float
    size_s: float
    samples: int = 1

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f'kind must be one of {KINDS}, got {self.kind!r}')

    def within(self, start_s: float, stop_s: float) -> bool:
        """
        Tell whether the fault concerns the stretch [start_s, stop_s).

        A gap or step forward when it lies inside it (a record may pause between trains), a rate
        change when it overlaps it, any other when its first stamp is in it (a step back may
        reach before it).
        """
        if self.kind in (GAP, STEP_FORWARD):
            return start_s <= self.at_s and self.after_s < stop_s
        if self.kind == RATE_CHANGE:
            return self.at_s < stop_s and self.after_s >= start_s
        return start_s <= self.at_s < stop_s

    def text(self) -> str:
        """One phrase: what, where, how large."""
        if self.kind == DUPLICATE:
            return (f'sample stamps duplicate: {self.samples + 1} samples stamped '
                    f'{self.at_s:.6f} s')
        if self.kind == RATE_CHANGE:
            return (f'sample rate change from {self.at_s:.6f} s to {self.after_s:.6f} s: the '
                    f'period moved by {1e3 * self.size_s:+.4g} ms')
        if self.kind == GAP:
            return (f'sample stamps gap of {self.after_s - self.at_s:.4g} s after '
                    f'{self.at_s:.6f} s (samples lost, or the clock stepped forward)')
        whole = '' if self.after_s < self.at_s else ' (plus any whole number of periods)'
        return (f'sample clock {self.kind} of {abs(self.size_s):.4g} s{whole} after '
                f'{self.at_s:.6f} s (next stamp {self.after_s:.6f} s)')


def period_of_intervals_s(intervals_s: Sequence[float]) -> float:
    """
    Apply the compliance monitor's period rule: the lower quartile of positive intervals.

    Lost samples only lengthen intervals, so the lower quartile keeps the period of a grid
    with up to three quarters of its samples lost. The rule ``live/monitor.py`` applies (in
    integer ns) to the last 16 intervals of a stream; the live stream cutter's sample gate
    applies it here, to its last 16.

    Parameters
    ----------
    intervals_s : sequence of float
        Positive intervals between consecutive stamps [s].

    Returns
    -------
    float
        The sample period [s]; nan without an interval.

    """
    if not len(intervals_s):
        return math.nan
    ordered = sorted(intervals_s)
    return float(ordered[(len(ordered) - 1) // 4])


def robust_period_s(stamps_s: ArrayLike) -> float:
    """
    Estimate the sample period of stamps by :func:`period_of_intervals_s` (positive intervals).

    Parameters
    ----------
    stamps_s : array_like
        Stamps in acquisition order [s].

    Returns
    -------
    float
        The lower quartile of the positive intervals [s]; nan under two distinct stamps.

    """
    d = np.diff(np.asarray(stamps_s, dtype=float))
    return period_of_intervals_s(d[d > 0.0].tolist())


def nominal_period_s(stamps_s: ArrayLike) -> float:
    """Return the median positive interval of the stamps [s] (nan under two distinct stamps)."""
    t = np.asarray(stamps_s, dtype=float)
    d = np.diff(t)
    d = d[d > 0.0]
    return float(np.median(d)) if d.size else math.nan


def check_stamps(stamps_s: ArrayLike, period_s: Optional[float] = None,
                 options: StampOptions = StampOptions()) -> tuple[StampFault, ...]:
    """
    Every place where the stamps, in acquisition order, leave a grid of ``period_s``.

    Parameters
    ----------
    stamps_s : array_like
        The stamps in acquisition order [s], finite.
    period_s : float, optional
        The expected sample period [s], finite and positive (default: the median positive
        interval).
    options : StampOptions
        The tolerances; the gap limit is ``options.gap_limit_s(period_s)``.

    Returns
    -------
    tuple of StampFault
        The faults in the order of the stamps; () for stamps that follow the grid, allowing
        dropouts up to the gap limit. A duplicate run is one fault (``samples``: its length).

    Raises
    ------
    ValueError
        A stamp not finite, or ``period_s`` given but not finite and positive.

    """
    t = np.asarray(stamps_s, dtype=float)
    if period_s is not None and not (math.isfinite(period_s) and period_s > 0.0):
        raise ValueError(f'period_s must be finite and positive, got {period_s!r}')
    if t.size < 2:
        return ()
    if not np.all(np.isfinite(t)):
        raise ValueError('stamps must be finite')
    period = nominal_period_s(t) if period_s is None else float(period_s)
    if not (math.isfinite(period) and period > 0.0):
        # every stamp equal: one duplicate run
        return (StampFault(DUPLICATE, float(t[0]), float(t[-1]), 0.0, int(t.size - 1)),)
    gap_limit = options.gap_limit_s(period)
    d = np.diff(t)
    faults: list[tuple[int, StampFault]] = []
    equal = np.abs(d) <= DUPLICATE_PERIODS * period
    whole = np.maximum(np.round(d / period), 1.0)
    off = d - whole * period
    odd = equal | (d < 0.0) | (d > gap_limit) | (np.abs(off) > options.phase_tolerance * period)
    candidates = np.flatnonzero(odd)   # only these are looked at one by one
    n = d.size
    skip_to = -1
    for k in candidates:
        if k < skip_to:
            continue
        step = d[k]
        if equal[k]:
            # a run of equal stamps
            run = k
            while run < n and equal[run]:
                run += 1
            faults.append((k, StampFault(DUPLICATE, float(t[k]), float(t[run]),
                                         float((run - k) * period), int(run - k))))
            skip_to = run
        elif step < 0.0:
            faults.append((k, StampFault(STEP_BACK, float(t[k]), float(t[k + 1]),
                                         float(step - period))))
        elif step > gap_limit:
            faults.append((k, StampFault(GAP, float(t[k]), float(t[k + 1]),
                                         float(step - period))))
        else:
            faults.append((k, StampFault(STEP_FORWARD if off[k] > 0.0 else STEP_BACK,
                                         float(t[k]), float(t[k + 1]), float(off[k]))))
    faults += _rate_changes(t, d, period, options)
    faults.sort(key=lambda item: item[0])
    return tuple(f for _, f in faults)


def _rate_changes(t: np.ndarray, d: np.ndarray, period: float,
                  options: StampOptions) -> list[tuple[int, StampFault]]:
    """Stretches of ``block_intervals`` intervals whose median period is off (merged)."""
    block = options.block_intervals
    if d.size < block:
        return []
    # a dropout spans whole periods: an interval divided by its periods is the period
    u = np.where(d > 0.25 * period, d / np.maximum(np.round(d / period), 1.0), np.nan)
    starts = np.arange(0, d.size - block + 1, block)
    if starts[-1] + block < d.size:
        starts = np.append(starts, d.size - block)   # the last stretch too
    pieces = u[starts[:, None] + np.arange(block)[None, :]]
    enough = np.sum(np.isfinite(pieces), axis=1) >= block // 2
    local = np.full(starts.size, period)
    if np.any(enough):
        local[enough] = np.nanmedian(pieces[enough], axis=1)
    off = local / period - 1.0
    bad = np.abs(off) > options.rate_tolerance
    out: list[tuple[int, StampFault]] = []
    k = 0
    while k < starts.size:
        if not bad[k]:
            k += 1
            continue
        end = k
        while end < starts.size and bad[end]:
            end += 1
        worst = off[k + int(np.argmax(np.abs(off[k:end])))]
        stop = int(starts[end]) if end < starts.size else d.size
        out.append((int(starts[k]), StampFault(RATE_CHANGE, float(t[starts[k]]), float(t[stop]),
                                               float(worst * period), stop - int(starts[k]))))
        k = end
    return out


def exact_duplicates(time_s: ArrayLike, values: ArrayLike) -> np.ndarray:
    """Flag every sample that repeats an earlier one exactly (same stamp, same value)."""
    t, v = np.asarray(time_s, float), np.asarray(values, float)
    repeat = np.zeros(t.size, bool)
    if t.size < 2:
        return repeat
    order = np.lexsort((np.arange(t.size), v, t))   # by stamp, value, then file order
    same = (np.diff(t[order]) == 0.0) & (np.diff(v[order]) == 0.0)
    repeat[order[1:][same]] = True
    return repeat


def checked_samples(time_s: ArrayLike, values: ArrayLike
                    ) -> tuple[np.ndarray, np.ndarray, tuple[StampFault, ...], int]:
    """
    Check samples in acquisition order and sort them.

    Samples in acquisition order -> (sorted stamps, values, stamp faults, exact repeats dropped).

    The one path of the offline readers: exact repeats are dropped and counted, the stamps
    checked in their acquisition order (:func:`check_stamps`), then sorted. The record is
    checked in stretches separated by pauses of more than ``SEGMENT_PAUSE_S`` (a DAQ that
    records train by train, maybe at another rate each time), each against its own period;
    the pauses themselves are left to the twin, which checks each passage's own samples.

    """
    t, v = np.asarray(time_s, float), np.asarray(values, float)
    repeat = exact_duplicates(t, v)
    t, v = t[~repeat], v[~repeat]
    cuts = np.flatnonzero(np.diff(t) > SEGMENT_PAUSE_S) + 1
    faults = tuple(f for piece in np.split(t, cuts) for f in check_stamps(piece))
    order = np.argsort(t, kind='stable')
    return t[order], v[order], faults, int(np.count_nonzero(repeat))


def faults_text(faults: Sequence[StampFault], limit: int = 3) -> str:
    """Write the faults as one phrase (the first ``limit``, then how many more)."""
    more = len(faults) - limit
    return '; '.join(f.text() for f in faults[:limit]) + (
        f'; and {more} more' if more > 0 else '')
