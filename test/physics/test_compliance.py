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

"""The ROS-free compliance checks: limits, hysteresis, low-pass, verdicts."""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics import compliance
from ved_bridge_sim.physics.compliance import Level


def test_limits_follow_en1990_and_l_over_600():
    # EN 1990 A2.4.4.2.1(4)P: 3.5 m/s^2 ballasted, 5 m/s^2 direct fastening; L/600
    assert compliance.deck_limits('ballasted', 30.0) == compliance.ComplianceLimits(3.5, 0.05)
    limits = compliance.deck_limits('direct_fastening', 9.7)
    assert limits.acceleration_limit_m_per_s2 == 5.0
    assert limits.displacement_limit_m == pytest.approx(9.7 / 600.0, rel=1e-15)
    assert compliance.deck_limits('ballasted', 30.0, 4.0, 0.03) == compliance.ComplianceLimits(
        4.0, 0.03)
    with pytest.raises(ValueError, match='track_form'):
        compliance.deck_limits('gravel', 30.0)
    with pytest.raises(ValueError, match='acceleration_limit_m_per_s2'):
        compliance.ComplianceLimits(-1.0, 0.05)


def test_hysteresis_does_not_flap_at_the_limit():
    machine = compliance.HysteresisLevel(warn_fraction=0.8, clear_fraction=0.9, hold_time_s=1.0)
    times = np.arange(0.0, 5.0, 0.001)
    # hovering at the limit: 1 +- 2 %, 7 Hz
    levels = [machine.update(1.0 + 0.02 * math.sin(2 * math.pi * 7 * t), t) for t in times]
    changes = sum(1 for a, b in zip(levels, levels[1:]) if a != b)
    assert levels[0] == Level.OK or levels[0] == Level.ERROR
    assert changes <= 1 and levels[-1] == Level.ERROR
    # below the clear level (0.9) but not for the hold time: still ERROR
    assert machine.update(0.5, 5.0) == Level.ERROR
    assert machine.update(0.5, 5.9) == Level.ERROR
    # 1 s below 0.9 and 0.5 >= 0.9 * 0.8? no: 0.5 < 0.72, so straight to OK
    assert machine.update(0.5, 6.0) == Level.OK
    # WARN at 0.8, stays WARN at 0.75 (above 0.72), clears after 1 s below 0.72
    assert machine.update(0.8, 7.0) == Level.WARN
    assert machine.update(0.75, 9.0) == Level.WARN
    assert machine.update(0.7, 9.5) == Level.WARN
    assert machine.update(0.7, 10.5) == Level.OK


def test_hysteresis_error_drops_to_warn_when_still_high():
    machine = compliance.HysteresisLevel(0.8, 0.9, 0.5)
    assert machine.update(1.2, 0.0) == Level.ERROR
    assert machine.update(0.85, 0.1) == Level.ERROR
    assert machine.update(0.85, 0.6) == Level.WARN
    with pytest.raises(ValueError, match='warn_fraction'):
        machine.configure(1.5, 0.9, 1.0)


def test_lowpass_is_causal_and_keeps_state_between_calls():
    fs = 400.0
    t = np.arange(0, 2.0, 1 / fs)
    x = np.sin(2 * math.pi * 3.2 * t) + np.sin(2 * math.pi * 150.0 * t)
    whole = compliance.LowPassFilter(30.0, fs)(x)
    split = compliance.LowPassFilter(30.0, fs)
    pieces = np.concatenate([split(x[:300]), split(x[300:301]), split(x[301:])])
    np.testing.assert_allclose(pieces, whole, rtol=0, atol=1e-12)
    # 150 Hz is 5 times 30 Hz: a 4th-order Butterworth leaves 2.6e-3 of it
    # (|H(150 Hz)| = 1 / sqrt(1 + 5^8) = 2.6e-3 for order 4), and passes 3.2 Hz unchanged
    pure = compliance.LowPassFilter(30.0, fs)(np.sin(2 * math.pi * 3.2 * t))
    assert np.max(np.abs(whole[400:] - pure[400:])) < 3e-3
    assert np.max(np.abs(pure[400:])) == pytest.approx(1.0, abs=1e-3)
    assert compliance.lowpass_cutoff_hz(12.8, 115.2) == 115.2
    assert compliance.lowpass_cutoff_hz(3.18, 28.6) == 30.0
    with pytest.raises(ValueError, match='Nyquist'):
        compliance.LowPassFilter(250.0, fs)


def test_verdict_margins_and_pass():
    limits = compliance.ComplianceLimits(3.5, 0.05)
    fail = compliance.passage_verdict('HSLM-A8', 286.5, -7.54, 4.9, 0.0237, limits)
    assert not fail.passed and fail.acceleration_margin_m_per_s2 == pytest.approx(3.5 - 7.54)
    ok = compliance.passage_verdict('HSLM-A8', 286.5, 3.19, 4.7, 0.0126, limits)
    assert ok.passed and ok.displacement_margin_m == pytest.approx(0.05 - 0.0126)


def test_nan_never_lowers_a_level_or_makes_a_peak():
    machine = compliance.HysteresisLevel(0.8, 0.9, hold_time_s=1.0)
    assert machine.update(1.5, 0.0) == Level.ERROR
    assert machine.update(0.1, 0.5) == Level.ERROR          # below the clear level from 0.5 s
    # NaN is no evidence: the level stays and the hold restarts (it would have cleared at 1.5)
    assert machine.update(math.nan, 1.0) == Level.ERROR
    assert machine.update(0.1, 1.5) == Level.ERROR
    assert machine.update(0.1, 2.4) == Level.ERROR
    assert machine.update(0.1, 2.5) == Level.OK             # 1 s below from 1.5 s
    assert machine.update(0.1, math.nan) == Level.OK
    machine.update(1.5, 3.0)
    machine.update(0.1, 3.1)
    machine.interrupt()                                      # a gap in the data
    assert machine.update(0.1, 4.2) == Level.ERROR and machine.update(0.1, 5.2) == Level.OK
    tracker = compliance.PeakTracker()
    for value in (math.nan, 1.0, -2.0, math.inf, 0.5):
        tracker.update(value, 0.0)
    assert tracker.peak == 2.0 and tracker.signed_value == -2.0
    assert tracker.count == 3 and tracker.rejected == 2


def test_lowpass_one_sample_at_a_time_is_sosfilt():
    # the live path filters sample by sample: the same recursion as scipy.signal.sosfilt
    fs = 400.0
    t = np.arange(0, 3.0, 1 / fs)
    x = np.sin(2 * math.pi * 3.2 * t) + np.sin(2 * math.pi * 150.0 * t)
    whole = compliance.LowPassFilter(30.0, fs, order=6)(x)
    live = compliance.LowPassFilter(30.0, fs, order=6)
    np.testing.assert_allclose([live.step(v) for v in x], whole, rtol=0, atol=1e-13)
