"""check_stamps (twin/stamps.py) on hand-made stamps: each fault named where and how large."""

import math

import numpy as np
import pytest

from ved_bridge_sim.twin.stamps import check_stamps, robust_period_s

RATE_HZ = 100.0


def _grid(n, t0=0.0, rate_hz=RATE_HZ):
    return list(t0 + np.arange(n) / rate_hz)


def test_good_stamps_with_jitter_and_lost_samples_have_no_fault():
    rng = np.random.default_rng(1)
    t = np.array(_grid(2000)) + rng.normal(0.0, 2e-5, 2000)
    keep = np.ones(t.size, bool)
    keep[100:105] = keep[700:705] = False            # bursts of 5 lost: gaps of 6 periods
    assert check_stamps(t[keep], RATE_HZ) == []
    assert robust_period_s(t[keep]) == pytest.approx(0.01, rel=0.01)


def test_each_fault_where_and_how_large():
    t = _grid(100)                                   # 0.00 .. 0.99
    t += [0.99] * 3                                  # three duplicates of 0.99
    t += [0.50 + k / RATE_HZ for k in range(60)]     # the clock back: 0.50 after 0.99
    t += [1.10 + 0.5 + k / RATE_HZ for k in range(100)]   # 0.5 s lost after 1.09
    t += [2.59 + k / 50.0 for k in range(1, 65)]     # then 50 Hz
    faults = check_stamps(t, RATE_HZ)
    kinds = [(f.kind, round(f.at_s, 6), round(f.size_s, 6), f.count) for f in faults]
    assert kinds == [
        ('step back', 0.99, 0.5, 49),                 # 0.50 .. 0.98 are behind 0.99
        ('duplicate stamps', 0.99, 0.0, 3),
        ('gap', 1.09, 0.51, 1),
        ('rate change', 2.59, 0.02, 64),     # the last 100 Hz stamp
    ], kinds
    text = [f.describe() for f in faults]
    assert text == ['stamps step back 0.500 s at 0.990 s (49 samples behind)',
                    '3 duplicate stamp(s) at 0.990 s',
                    'gap (or stamps stepping forward) of 0.510 s at 1.090 s',
                    'sample rate 50.0 Hz instead of 100.0 Hz from 2.590 s (64 intervals)']


def test_bad_arguments():
    with pytest.raises(ValueError, match='nominal_rate_hz'):
        check_stamps([0.0, 1.0], 0.0)
    assert check_stamps([math.nan, 1.0], RATE_HZ) == []
    assert math.isnan(robust_period_s([1.0]))
