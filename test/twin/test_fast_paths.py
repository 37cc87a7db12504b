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
The twin's fast paths against the direct formulas they replace, on random inputs.

The shift search's residual (prediction.ShiftedResidual) against the sum over the samples of
the exact time history read at every shifted stamp, and the search's optimum against the grid
and Brent search on those direct sums; the periodogram's phase recurrence against
one exponential per frequency and stamp; the detectors' vote against a loop over the lags and
their compiled tracking against the loop over numpy rows it replaced.
"""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_response, time_history
from ved_bridge_sim.physics.trains import hslm_a, HSLM_A_NAMES
from ved_bridge_sim.twin.detectors import (_line, _track, _vote_lag, LAG_SMOOTHING,
                                           TrainIdentification)
from ved_bridge_sim.twin.identification import _periodogram_peak
from ved_bridge_sim.twin.prediction import (OFFSET_GRID, OFFSET_SEARCH_S, predict_passage,
                                            ShiftedResidual)


def _direct_residual(system, train, speed, t, measured, shift):
    predicted = time_history(system, train, speed, t - shift).acceleration_m_per_s2
    return float(((measured - predicted) ** 2).sum())


@pytest.mark.parametrize('seed', range(4))
def test_the_shifted_residual_equals_the_sum_over_the_samples(seed):
    rng = np.random.default_rng(seed)
    bridge = ('paper_bridge_1', 'paper_bridge_2')[seed % 2]
    system = paper_scenario(bridge, n_modes=int(rng.integers(1, 4))).modal_system()
    train = hslm_a(HSLM_A_NAMES[int(rng.integers(0, 10))])
    speed = rng.uniform(150.0, 350.0) / 3.6
    end = (train.length_m + system.bridge.span_m) / speed + 3.0
    # jittered stamps from before the entry to the free vibration, noisy measurement
    t = np.sort(rng.uniform(-0.5, end, int(rng.integers(800, 3000))))
    measured = (time_history(system, train, speed, t - 0.013).acceleration_m_per_s2
                + rng.normal(0.0, 0.02, t.size))
    low, high = sorted(rng.uniform(-0.1, 0.1, 2))
    residual = ShiftedResidual(passage_response(system, train, speed), t, measured, low, high)
    shifts = np.concatenate([[low, high], rng.uniform(low, high, 6)])
    fast = residual(shifts)
    direct = np.array([_direct_residual(system, train, speed, t, measured, s) for s in shifts])
    assert np.allclose(fast, direct, rtol=1e-10, atol=0.0), np.max(np.abs(fast / direct - 1))


@pytest.mark.slow
@pytest.mark.parametrize('seed', range(4))
def test_the_offset_search_finds_the_direct_searchs_optimum(seed):
    # direct: the grid of OFFSET_GRID shifts and Brent between the best one's neighbours, each
    # shift one exact time history of every stamp (no residual split, nothing compiled)
    rng = np.random.default_rng(100 + seed)
    bridge = ('paper_bridge_1', 'paper_bridge_2')[seed % 2]
    system = paper_scenario(bridge, n_modes=int(rng.integers(1, 3))).modal_system()
    train = hslm_a(HSLM_A_NAMES[int(rng.integers(0, 10))])
    speed = rng.uniform(180.0, 330.0) / 3.6
    entry = rng.uniform(5.0, 20.0)
    end = (train.length_m + system.bridge.span_m) / speed + 4.0
    t = np.sort(entry + rng.uniform(-0.5, end, int(rng.integers(1500, 3000))))
    offset = rng.uniform(-0.09, 0.09)
    measured = (time_history(system, train, speed, t - offset - entry).acceleration_m_per_s2
                + rng.normal(0.0, 0.03, t.size))
    ident = TrainIdentification('ok', (), train, train.name, 1.0, speed, 0.0, entry)

    def cost(shift):
        return _direct_residual(system, train, speed, t - entry, measured, shift)

    grid = np.linspace(-OFFSET_SEARCH_S, OFFSET_SEARCH_S, OFFSET_GRID)
    k = int(np.argmin([cost(s) for s in grid]))
    step = grid[1] - grid[0]
    direct = minimize_scalar(cost, bounds=(grid[k] - step, grid[k] + step), method='bounded',
                             options={'xatol': 1e-6}).x
    found = predict_passage(system, ident, t, measured).timing_offset_s
    assert found == pytest.approx(direct, abs=2e-6)
    assert found == pytest.approx(offset, abs=2e-3)        # and it is the true offset


def test_the_shifted_residual_refuses_a_shift_outside_its_range():
    system = paper_scenario('paper_bridge_1').modal_system()
    train = hslm_a('A1')
    t = np.linspace(0.0, 10.0, 500)
    residual = ShiftedResidual(passage_response(system, train, 70.0), t, np.zeros(t.size),
                               -0.01, 0.01)
    with pytest.raises(ValueError, match='shifts must lie in'):
        residual([0.02])


def _direct_periodogram_peak(t, y, n0):
    freqs = np.linspace(0.8 * n0, 1.2 * n0, 401)
    power = np.abs(np.exp(-2j * math.pi * freqs[:, None] * t[None, :]) @ (y - y.mean())) ** 2
    return freqs, power


def test_the_periodogram_search_picks_the_direct_formulas_peak():
    # the coarse-then-fine search against every grid frequency formed directly: windows of 2
    # to 30 s (strides 1 to 125), a free vibration 3x above the noise, as large, 3x below it,
    # and noise alone (peaks of nearly equal power all over the band)
    rng = np.random.default_rng(11)
    for case in range(120):
        n0 = rng.uniform(1.0, 20.0)
        t = np.sort(rng.uniform(0.0, rng.uniform(2.0, 30.0), int(rng.integers(200, 2000))))
        t += rng.uniform(0.0, 100.0)                   # stamps far from zero, as a DAQ's
        amplitude, noise = ((1.0, 0.3), (1.0, 1.0), (1.0, 3.0), (0.0, 1.0))[case % 4]
        y = (amplitude * np.exp(-rng.uniform(0.01, 0.5) * (t - t[0]))
             * np.cos(2 * math.pi * n0 * rng.uniform(0.85, 1.15) * t + rng.uniform(0.0, 6.0))
             + noise * rng.normal(size=t.size))
        freqs, power = _direct_periodogram_peak(t, y, n0)
        found = _periodogram_peak(t, y, n0)
        # the same grid point, or one whose direct power ties the maximum to rounding
        k = int(np.argmin(np.abs(freqs - found)))
        assert freqs[k] == found
        assert power[k] >= power.max() * (1.0 - 1e-9), case


def _loop_vote(ref, other, tolerance):
    diffs = (other[None, :] - ref[:, None]).ravel()
    best, count = 0.0, -1
    for lag in diffs:
        n = int(np.count_nonzero(np.abs(diffs - lag) < tolerance))
        if n > count:
            best, count = float(lag), n
    return best, count


def test_the_vote_for_the_lag_equals_the_loop_over_every_lag():
    rng = np.random.default_rng(5)
    for _ in range(40):
        ref = np.sort(rng.uniform(0.0, 5.0, int(rng.integers(2, 60))))
        lag = rng.uniform(0.5, 2.0)
        keep = rng.random(ref.size) > 0.1               # missed pulses
        other = ref[keep] + lag + rng.normal(0.0, 1e-3, int(keep.sum()))
        other = np.concatenate([other, rng.uniform(0.0, 7.0, int(rng.integers(0, 3)))])
        tolerance = rng.uniform(0.005, 0.05)
        assert _vote_lag(ref, other, tolerance) == _loop_vote(ref, other, tolerance)
    assert _vote_lag(np.array([1.0]), np.array([]), 0.01) == (0.0, -1)


def _loop_track(ref_times, other, lag_s, tolerance_s):
    """Walk as the tracking did before it was compiled (numpy rows, a loop)."""
    order = np.argsort(ref_times)
    gaps = np.abs(other[None, :] - ref_times[order][:, None] - lag_s)
    anchor = int(np.unravel_index(np.argmin(gaps), gaps.shape)[0])
    pairs = {}
    used = np.zeros(other.size, bool)
    for walk in (order[anchor:], order[:anchor][::-1]):
        lag = lag_s
        for i in walk:
            for trial in (lag, lag_s):
                distance = np.where(used, np.inf, np.abs(other - ref_times[i] - trial))
                k = int(np.argmin(distance))
                if distance[k] < tolerance_s:
                    pairs[int(i)] = k
                    used[k] = True
                    lag += LAG_SMOOTHING * (other[k] - ref_times[i] - lag)
                    break
    return pairs


def test_the_compiled_tracking_equals_the_loop_it_replaced():
    rng = np.random.default_rng(23)
    for case in range(100):
        n = int(rng.integers(1, 80))
        ref = np.sort(rng.uniform(0.0, 8.0, n))
        if case % 3 == 0:
            rng.shuffle(ref)                            # the frame times in any order
        lag = rng.uniform(0.3, 2.0)
        # a braking train: the lag drifts along it; missed pulses, extra pulses, jitter
        drift = rng.uniform(0.0, 0.02) * (ref - ref.min())
        keep = rng.random(n) > rng.uniform(0.0, 0.2)
        other = ref[keep] + lag + drift[keep] + rng.normal(0.0, rng.uniform(0.0, 3e-3),
                                                           int(keep.sum()))
        other = np.concatenate([other, rng.uniform(0.0, 10.0, int(rng.integers(0, 4)))])
        if case % 5 == 0:
            other = np.round(other, 2)                  # ties between candidates
        tolerance = rng.uniform(0.005, 0.1)
        trial_lag = lag + rng.normal(0.0, 0.01)
        expected = _loop_track(ref, other, trial_lag, tolerance)
        got = _track(ref, other, trial_lag, tolerance)
        assert got == expected, case
        assert list(got.items()) == list(expected.items())      # the walk's order too
    assert _track(np.array([1.0]), np.array([]), 0.5, 0.01) == {}


def test_the_axle_line_is_numpys_least_squares_line():
    rng = np.random.default_rng(31)
    for _ in range(200):
        n = int(rng.integers(2, 6))
        t = list(rng.uniform(0.0, 30.0, n) + rng.uniform(0.0, 1e4))      # stamps far from 0
        x = list(-rng.uniform(10.0, 300.0, n))
        slope, intercept = _line(t, x)
        expected = np.polyfit(t, x, 1)
        assert slope == pytest.approx(expected[0], rel=1e-9)
        # the intercept far from the data cancels digits: compared where the line is used
        assert slope * t[0] + intercept == pytest.approx(np.polyval(expected, t[0]),
                                                         rel=1e-9, abs=1e-9)
    assert math.isnan(_line([1.0, 1.0], [2.0, 3.0])[0])                # one instant: no line
