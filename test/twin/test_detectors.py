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

"""Train identification from wheel-detector pulses, including every bad-detection case."""

import numpy as np
import pytest

from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.twin.detectors import (DEGRADED, Detector, DetectorOptions, FAILED,
                                           identify_train, OK)
from ved_bridge_sim.twin.emulator import detector_pulses

DETECTORS = (Detector('D1', -150.0), Detector('D2', -50.0))
SPAN_M = 30.0


def _pulses(train, speed, entry=20.0, jitter=0.0, seed=0):
    rng = np.random.default_rng(seed)
    return [t + rng.normal(0.0, jitter, t.size) if jitter else t
            for t in detector_pulses(train, DETECTORS, speed, entry)]


@pytest.mark.parametrize('name', ['HSLM-A1', 'HSLM-A6', 'HSLM-A7', 'HSLM-A8', 'HSLM-A10'])
def test_every_library_train_found_with_its_speed(name):
    train = hslm_a(name)
    speed = 250.0 / 3.6
    result = identify_train(DETECTORS, _pulses(train, speed, jitter=1e-4, seed=3), SPAN_M)
    assert result.status == OK, result.summary()
    assert result.matched == name
    assert result.confidence > 1e-3
    # 0.1 ms pulse jitter over 100 m at 69 m/s: speed to about 1e-4 (refined by the match)
    assert result.speed_m_per_s == pytest.approx(speed, rel=3e-4)
    # closed form: first axle at chainage 0 at the entry time, last leaves at + (D + L) / v
    assert result.entry_time_s == pytest.approx(20.0, abs=1e-3)
    assert result.last_exit_time_s == pytest.approx(
        20.0 + (train.length_m + SPAN_M) / speed, abs=2e-3)
    assert [c.train for c in result.candidates][0] == name


def test_noise_free_speed_exact():
    train = hslm_a('A8')
    result = identify_train(DETECTORS, _pulses(train, 80.0), SPAN_M)
    assert result.status == OK
    assert result.speed_m_per_s == pytest.approx(80.0, rel=1e-12)
    assert result.speed_change_m_per_s2 == pytest.approx(0.0, abs=1e-9)


def test_braking_train_speed_change_measured():
    # x_first(t) = v0 t + a t^2 / 2 from chainage -200 m at t = 0, axle j at x_first - d_j
    train = hslm_a('A8')
    v0, a = 80.0, -0.5
    pulses = []
    for det in DETECTORS:
        s = det.chainage_m + 200.0 + train.axle_offsets_m           # distance to run
        pulses.append((-v0 + np.sqrt(v0 ** 2 + 2.0 * a * s)) / a)
    result = identify_train(DETECTORS, pulses, SPAN_M)
    assert result.train is not None
    # the speed of each axle is the mean over its 100 m between detectors: the slope of
    # those against time is the deceleration
    assert result.speed_change_m_per_s2 == pytest.approx(a, rel=0.02)


def test_missed_axle_with_two_detectors_read_by_the_library():
    train = hslm_a('A8')
    pulses = _pulses(train, 70.0, jitter=1e-4)
    pulses[1] = np.delete(pulses[1], 17)
    result = identify_train(DETECTORS, pulses, SPAN_M)
    assert result.status == DEGRADED
    assert result.matched == 'HSLM-A8'
    assert any('missed axle' in r for r in result.reasons), result.reasons


def test_extra_pulse_in_a_gap_read_by_the_library():
    train = hslm_a('A8')
    pulses = _pulses(train, 70.0, jitter=1e-4)
    pulses[0] = np.sort(np.append(pulses[0], pulses[0][5] + 0.05))
    result = identify_train(DETECTORS, pulses, SPAN_M)
    assert result.status == DEGRADED
    assert result.matched == 'HSLM-A8'
    assert any('extra pulse' in r for r in result.reasons), result.reasons


def test_contact_bounce_dropped_and_named():
    train = hslm_a('A4')
    pulses = _pulses(train, 70.0)
    pulses[1] = np.sort(np.append(pulses[1], pulses[1][3] + 0.001))
    result = identify_train(DETECTORS, pulses, SPAN_M)
    assert result.status == DEGRADED and result.matched == 'HSLM-A4'
    assert any('D2: 1 extra pulse' in r for r in result.reasons)


def test_missed_axle_on_an_unknown_train_fails_naming_the_pulse():
    # a train no library entry has: the two readings cannot be told apart
    offsets = np.array([0.0, 3.0, 14.0, 17.0, 30.0, 33.0, 44.0, 47.0, 61.0, 64.0])
    train = Train('unknown', offsets, np.full(offsets.size, 150e3))
    pulses = _pulses(train, 60.0)
    pulses[0] = np.delete(pulses[0], 4)
    result = identify_train(DETECTORS, pulses, SPAN_M)
    assert result.status == FAILED and result.train is None
    assert 'a missed axle or an extra pulse' in result.summary()


def test_missed_axle_with_three_detectors_by_majority():
    detectors = DETECTORS + (Detector('D3', -100.0),)
    offsets = np.array([0.0, 3.0, 14.0, 17.0, 30.0, 33.0, 44.0, 47.0])
    train = Train('unknown', offsets, np.full(offsets.size, 150e3))
    pulses = list(detector_pulses(train, detectors, 60.0, 20.0))
    pulses[2] = np.delete(pulses[2], 2)
    result = identify_train(detectors, pulses, SPAN_M)
    assert result.status == DEGRADED
    assert result.n_axles == 8
    np.testing.assert_allclose(result.axle_offsets_m, offsets, atol=1e-9)
    assert any('missed by D3' in r for r in result.reasons)
    assert any('measured pattern' in r for r in result.reasons)
    np.testing.assert_allclose(result.train.axle_loads_n, DetectorOptions().default_axle_load_n)


def test_dead_detector():
    pulses = _pulses(hslm_a('A8'), 70.0)
    pulses[1] = np.array([])
    result = identify_train(DETECTORS, pulses, SPAN_M)
    assert result.status == FAILED
    assert 'detector D2 dead' in result.summary()
    assert 'at least two' in result.summary()


def test_train_moving_away():
    pulses = _pulses(hslm_a('A8'), 70.0)
    result = identify_train(DETECTORS, pulses[::-1], SPAN_M)
    assert result.status == FAILED
    assert 'moves away' in result.summary()


def test_train_reversing_between_detectors():
    # first axle runs from -200 m at 20 m/s, decelerates at 1 m/s^2, stops at -0 ... and backs:
    # x_first(t) = -200 + 20 t - t^2 / 2 (stops at t = 20 s at chainage 0, then reverses)
    train = hslm_a('A8')
    pulses = []
    for det in DETECTORS:
        times = []
        for d in train.axle_offsets_m:
            # roots of -200 + 20 t - t^2/2 - d = c
            disc = 400.0 - 2.0 * (200.0 + d + det.chainage_m)
            if disc > 0:
                times += [20.0 - np.sqrt(disc), 20.0 + np.sqrt(disc)]
        pulses.append(np.array(sorted(times)))
    result = identify_train(DETECTORS, pulses, SPAN_M)
    assert result.status == FAILED
    assert 'revers' in result.summary()


def test_configuration_errors_are_one_line():
    with pytest.raises(ValueError, match='at least two wheel detectors'):
        identify_train(DETECTORS[:1], [np.array([1.0])], SPAN_M)
    with pytest.raises(ValueError, match='chainage_m must be negative'):
        Detector('D9', 10.0)


@pytest.mark.slow
def test_confidence_is_a_calibrated_p_value():
    # 1 ms pulse jitter (ten times a real detector's): every passage found, and the match
    # p-value uniform under the truth: P(p < 0.1) = 0.1 +- 3 x 0.021 (binomial, 200 seeds)
    train = hslm_a('A1')
    p_values = []
    for seed in range(200):
        result = identify_train(DETECTORS, _pulses(train, 250 / 3.6, jitter=1e-3, seed=seed),
                                SPAN_M)
        assert result.status == OK and result.matched == 'HSLM-A1', (seed, result.summary())
        p_values.append(result.confidence)
    fraction = np.mean(np.array(p_values) < 0.1)
    assert 0.037 < fraction < 0.163, fraction
