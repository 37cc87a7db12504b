"""
Faults of a sampled stream's stamps: steps back, duplicates, gaps (or steps forward), rate changes.

One pure function, :func:`check_stamps`, for the live stream cutter (``twin/stream.py``) and the
offline readers alike: the stamps in the order they came (file or arrival order), the nominal
rate, and the named faults back, each saying where (the stamp it happens at) and how large. A
passage with a fault is not fitted across it. :func:`robust_period_s` is the monitor's period
rule (``live/monitor.py``: the lower quartile of the intervals, so that lost samples, which only
lengthen intervals, do not move it).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

GAP_PERIODS = 20.0          # an interval longer than this many sample periods is a gap [-]
RATE_TOLERANCE = 0.05       # relative change of the period that is a rate change [-]
RATE_BLOCK = 16             # intervals per block of the rate check (the monitor's history)
STEP_BACK = 'step back'
DUPLICATES = 'duplicate stamps'
GAP = 'gap'
RATE_CHANGE = 'rate change'


@dataclass(frozen=True)
class StampFault:
    """
    One fault of a stream's stamps.

    Attributes
    ----------
    kind : str
        ``'step back'``, ``'duplicate stamps'``, ``'gap'`` (a gap or a step forward: the
        stamps alone cannot tell them apart) or ``'rate change'``.
    at_s : float
        The last good stamp before the fault [s].
    size_s : float
        How large: the step back (against the stamp one period after ``at_s``), the gap, the
        span of the duplicates (0) [s]; for a rate change the new sample period [s].
    count : int
        Samples concerned (stamps behind, duplicates, intervals at the other rate).
    nominal_period_s : float
        The period the stamps were checked against [s].

    """

    kind: str
    at_s: float
    size_s: float
    count: int = 1
    nominal_period_s: float = math.nan

    def describe(self) -> str:
        """One line: what, where and how large."""
        if self.kind == STEP_BACK:
            return (f'stamps step back {self.size_s:.3f} s at {self.at_s:.3f} s '
                    f'({self.count} samples behind)')
        if self.kind == DUPLICATES:
            return f'{self.count} duplicate stamp(s) at {self.at_s:.3f} s'
        if self.kind == GAP:
            return f'gap (or stamps stepping forward) of {self.size_s:.3f} s at {self.at_s:.3f} s'
        return (f'sample rate {1.0 / self.size_s:.1f} Hz instead of '
                f'{1.0 / self.nominal_period_s:.1f} Hz from {self.at_s:.3f} s '
                f'({self.count} intervals)')


def robust_period_s(stamps_s: Sequence[float]) -> float:
    """The sample period [s]: lower quartile of the positive intervals, nan with fewer than 2."""
    t = np.asarray(stamps_s, float)
    d = np.diff(t)
    d = d[d > 0.0]
    if d.size == 0:
        return math.nan
    return float(np.sort(d)[(d.size - 1) // 4])


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first index, length) of each run of True."""
    if not mask.any():
        return []
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(m))
    return [(int(a), int(b - a)) for a, b in zip(edges[::2], edges[1::2])]


def check_stamps(stamps_s: Sequence[float], nominal_rate_hz: float,
                 max_gap_periods: float = GAP_PERIODS) -> list[StampFault]:
    """
    The faults of a stream's stamps, in the order they came, at ``nominal_rate_hz``.

    - a stamp behind the latest one before it: a step back (its size, and how many samples
      came behind before the stamps passed the latest again);
    - a stamp equal to the one before it: duplicates (a run is one fault with its count);
    - an interval above ``max_gap_periods`` periods: a gap, or the stamps stepping forward;
    - blocks of 16 intervals whose lower quartile differs from the nominal period by more than
      5 %: a rate change (one fault per run of such blocks, with the new period).

    Non-finite stamps are ignored (the caller refuses them). Returns [] for good stamps.

    """
    if not (math.isfinite(nominal_rate_hz) and nominal_rate_hz > 0.0):
        raise ValueError(f'nominal_rate_hz must be positive and finite, got {nominal_rate_hz!r}')
    t = np.asarray(stamps_s, float)
    t = t[np.isfinite(t)]
    if t.size < 2:
        return []
    period = 1.0 / nominal_rate_hz
    faults: list[StampFault] = []
    latest = np.maximum.accumulate(t)
    behind = t[1:] < latest[:-1]
    for start, length in _runs(behind):
        # against the stamp the next sample should have had
        at = float(latest[start])
        faults.append(StampFault(STEP_BACK, at, at + period - float(t[start + 1]), length,
                                 period))
    d = np.diff(t)
    for start, length in _runs(d == 0.0):
        faults.append(StampFault(DUPLICATES, float(t[start]), 0.0, length, period))
    forward = ~behind & (d > 0.0)
    for k in np.flatnonzero(forward & (t[1:] - latest[:-1] > max_gap_periods * period)):
        faults.append(StampFault(GAP, float(latest[k]), float(t[k + 1] - latest[k]), 1, period))
    good = d[forward & (d <= max_gap_periods * period)]
    n_blocks = good.size // RATE_BLOCK
    if n_blocks:
        # where each block starts, to say where a rate change is
        where = t[1:][forward & (d <= max_gap_periods * period)]
        blocks = np.sort(good[:n_blocks * RATE_BLOCK].reshape(n_blocks, RATE_BLOCK), axis=1)
        block_period = blocks[:, (RATE_BLOCK - 1) // 4]
        off = np.abs(block_period / period - 1.0) > RATE_TOLERANCE
        for start, length in _runs(off):
            new_period = float(np.median(block_period[start:start + length]))
            # where: the first interval nearer the new period, from the block before on
            lo, hi = max(0, (start - 1) * RATE_BLOCK), (start + 1) * RATE_BLOCK
            near = np.abs(good[lo:hi] - new_period) < np.abs(good[lo:hi] - period)
            k = lo + (int(np.argmax(near)) if near.any() else RATE_BLOCK)
            faults.append(StampFault(RATE_CHANGE, float(where[k] - good[k]), new_period,
                                     length * RATE_BLOCK, period))
    faults.sort(key=lambda f: f.at_s)
    return faults


__all__ = ['check_stamps', 'robust_period_s', 'StampFault', 'DUPLICATES', 'GAP', 'RATE_CHANGE',
           'STEP_BACK']
