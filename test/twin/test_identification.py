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

"""Identification of n0 and xi_T, the prediction and the health state machine on emulated data."""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import time_history
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.detectors import identify_train, OK as TRAIN_OK
from ved_bridge_sim.twin.emulator import (changed_scenario, DEFAULT_DETECTORS, emulate_passage,
                                          SensorModel)
from ved_bridge_sim.twin.health import (DamperHealth, ERROR, hysteresis_level, OK,
                                        predicted_compliance, ScalarKalman, STALE, WARN)
from ved_bridge_sim.twin.identification import fit_free_decay, IDENTIFIED, NOT_IDENTIFIED
from ved_bridge_sim.twin.prediction import predict_passage

# The cases and the spreads measured by bench/bench_identification.py (docs/TWIN.md, 30 seeds,
# 20 us sampling jitter, 1 % dropouts, 20 % of the damper area lost): the bounds on the
# reported 1-sigma are 1.5 x the larger of the benchmark's spread and its mean reported sigma
# (relative, n0 and xi_T) in that cell.
CASES = [
    # bridge, train, speed km/h, noise m/s^2, rate Hz, n0 sigma bound, xi sigma bound
    ('paper_bridge_1', 'HSLM-A8', 250.0, 0.01, 1000.0, 1.5 * 0.84e-4, 1.5 * 2.25e-3),
    ('paper_bridge_1', 'HSLM-A8', 250.0, 0.05, 200.0, 1.5 * 8.53e-4, 1.5 * 2.63e-2),
    ('paper_bridge_2', 'HSLM-A8', 300.0, 0.01, 1000.0, 1.5 * 3.64e-4, 1.5 * 1.07e-2),
    ('paper_bridge_2', 'HSLM-A8', 300.0, 0.05, 500.0, 1.5 * 2.55e-3, 1.5 * 7.50e-2),
]
SEEDS = range(12)


def _truth(bridge):
    # the measured deck has lost 20 % of its damper area: not the twin's design
    return changed_scenario(paper_scenario(bridge), shear_area_factor=0.8).modal_system()


@pytest.mark.slow
@pytest.mark.parametrize('case', CASES, ids=lambda c: f'{c[0]}-{c[3]}-{c[4]:g}')
def test_identified_values_within_their_interval_of_the_truth(case):
    bridge, train, speed_kmh, noise, rate, n0_bound, xi_bound = case
    design = paper_scenario(bridge).modal_system()
    truth = _truth(bridge)
    assert truth.total_damping_ratio < design.total_damping_ratio - 0.003
    pulls_f, pulls_x = [], []
    for seed in SEEDS:
        data = emulate_passage(truth, hslm_a(train), speed_kmh / 3.6,
                               SensorModel(rate, noise, sample_jitter_s=2e-5,
                                           dropout_fraction=0.01),
                               np.random.default_rng(seed))
        ident = identify_train(DEFAULT_DETECTORS, data.pulses_s, truth.bridge.span_m)
        assert ident.status == TRAIN_OK and ident.matched == train
        fit = fit_free_decay(data.time_s, data.acceleration_m_per_s2, ident.last_exit_time_s,
                             design.first_frequency_hz, design.total_damping_ratio)
        assert fit.status == IDENTIFIED, fit.reason
        assert fit.first_frequency_sigma_hz < n0_bound * truth.first_frequency_hz
        assert fit.total_damping_sigma < xi_bound * truth.total_damping_ratio
        pulls_f.append((fit.first_frequency_hz - truth.first_frequency_hz)
                       / fit.first_frequency_sigma_hz)
        pulls_x.append((fit.total_damping_ratio - truth.total_damping_ratio)
                       / fit.total_damping_sigma)
        assert fit.residual_rms_m_per_s2 == pytest.approx(noise, rel=0.2)
    for pulls in (np.array(pulls_f), np.array(pulls_x)):
        # unbiased and the interval honest: pulls ~ N(0, 1); 12 seeds -> mean within
        # 3 / sqrt(12) = 0.87, spread between 0.4 and 1.8 (chi^2, 11 dof, p ~ 0.001)
        assert abs(pulls.mean()) < 0.87, pulls
        assert 0.4 < pulls.std(ddof=1) < 1.8, pulls


def test_free_vibration_too_short_is_not_identified():
    truth = _truth('paper_bridge_1')
    data = emulate_passage(truth, hslm_a('A8'), 250 / 3.6, SensorModel(500.0, 0.01),
                           np.random.default_rng(1), tail_s=0.3)
    ident = identify_train(DEFAULT_DETECTORS, data.pulses_s, truth.bridge.span_m)
    fit = fit_free_decay(data.time_s, data.acceleration_m_per_s2, ident.last_exit_time_s,
                         truth.first_frequency_hz, truth.total_damping_ratio)
    assert fit.status == NOT_IDENTIFIED
    assert 'free vibration too short' in fit.reason


def test_noise_only_is_not_identified():
    truth = _truth('paper_bridge_1')
    t = np.arange(0.0, 20.0, 0.002)
    y = np.random.default_rng(2).normal(0.0, 0.05, t.size)
    fit = fit_free_decay(t, y, 5.0, truth.first_frequency_hz, truth.total_damping_ratio)
    assert fit.status == NOT_IDENTIFIED, fit


@pytest.mark.parametrize('bridge', ['paper_bridge_1', 'paper_bridge_2'])
def test_prediction_equals_the_offline_solver_noise_free(bridge):
    truth = _truth(bridge)
    train, speed = hslm_a('A7'), 280 / 3.6
    data = emulate_passage(truth, train, speed, SensorModel(500.0, 0.0, detector_jitter_s=0.0),
                           np.random.default_rng(0), entry_time_s=12.5)
    ident = identify_train(DEFAULT_DETECTORS, data.pulses_s, truth.bridge.span_m)
    assert ident.status == TRAIN_OK
    result = predict_passage(truth, ident, data.time_s, data.acceleration_m_per_s2)
    offline = time_history(truth, train, speed, data.time_s - 12.5).acceleration_m_per_s2
    peak = np.abs(offline).max()
    assert np.abs(result.predicted_m_per_s2 - offline).max() < 1e-9 * peak
    assert result.residual_rms_m_per_s2 < 1e-9 * peak
    assert result.peak_ratio == pytest.approx(1.0, abs=1e-9)
    assert abs(result.timing_offset_s) < 1e-5


def test_clock_offset_measured():
    truth = _truth('paper_bridge_1')
    data = emulate_passage(truth, hslm_a('A8'), 250 / 3.6,
                           SensorModel(1000.0, 0.02, clock_offset_s=0.0234),
                           np.random.default_rng(4))
    ident = identify_train(DEFAULT_DETECTORS, data.pulses_s, truth.bridge.span_m)
    result = predict_passage(truth, ident, data.time_s, data.acceleration_m_per_s2)
    assert result.timing_offset_s == pytest.approx(0.0234, abs=5e-4)
    aligned = predict_passage(truth, ident, data.time_s, data.acceleration_m_per_s2,
                              clock_offset_s=result.timing_offset_s, measure_offset=False)
    assert aligned.residual_rms_m_per_s2 == pytest.approx(0.02, rel=0.1)


def test_emulator_reproducible():
    truth = _truth('paper_bridge_2')
    sensor = SensorModel(400.0, 0.03, sample_jitter_s=1e-5, dropout_fraction=0.05,
                         missed_pulse_probability=0.5)
    one = emulate_passage(truth, hslm_a('A3'), 70.0, sensor, np.random.default_rng(9))
    two = emulate_passage(truth, hslm_a('A3'), 70.0, sensor, np.random.default_rng(9))
    np.testing.assert_array_equal(one.acceleration_m_per_s2, two.acceleration_m_per_s2)
    for a, b in zip(one.pulses_s, two.pulses_s):
        np.testing.assert_array_equal(a, b)
    assert one.time_s.size < 0.97 * (one.time_s[-1] - one.time_s[0]) * 400.0


def test_hysteresis_level():
    # thresholds 0.15 / 0.30, band 0.05
    level = OK
    trace = []
    for value in (0.10, 0.16, 0.12, 0.09, 0.31, 0.27, 0.24, 0.14, 0.09):
        level = hysteresis_level(level, value, 0.15, 0.30, 0.05)
        trace.append(level)
    assert trace == [OK, WARN, WARN, OK, ERROR, ERROR, WARN, WARN, OK]


def test_kalman_rejects_an_outlier_then_follows_a_step():
    f = ScalarKalman(0.0, 4.0, 3)
    assert f.update(1.0, 0.01)
    assert f.update(1.01, 0.01)
    assert f.estimate == pytest.approx(1.005)        # equal weights: the mean
    assert f.sigma == pytest.approx(0.01 / math.sqrt(2))
    assert not f.update(2.0, 0.01)                   # 70 sigma away: rejected
    assert f.estimate == pytest.approx(1.005)
    assert not f.update(0.5, 0.01)
    assert f.update(0.5, 0.01)                       # third in a row: a real step
    assert f.estimate == 0.5 and f.rejected == 3


def test_damper_health_goes_warn_then_error():
    health = DamperHealth(3.183, 0.0386, 0.01)
    assert health.state().level == STALE
    levels = []
    # added damping 0.0286 lost by 0, 20, 35 %: xi_T 0.0386, 0.03288, 0.02859
    for xi in (0.0386,) * 3 + (0.03288,) * 6 + (0.02859,) * 8:
        levels.append(health.update(3.183, 0.0005, xi, 0.0004).level)
    assert levels[0] == OK
    assert WARN in levels and levels[-1] == ERROR
    assert levels.index(WARN) < levels.index(ERROR)
    state = health.state()
    assert state.added_damping_loss == pytest.approx(0.35, abs=0.02)


def test_predicted_compliance_at_lost_damping():
    scenario = paper_scenario('paper_bridge_1')
    design = predicted_compliance(scenario, 0.0386)
    worse = predicted_compliance(scenario, 0.02)
    # independent: the same envelope run directly at imposed xi_T
    assert design.total_damping_ratio == pytest.approx(0.0386)
    assert worse.worst_peak_m_per_s2 > design.worst_peak_m_per_s2
    assert 'exceeds 3.5 m/s^2 above' in worse.sentence()
    lowest = min(s for _, s in worse.exceeding)
    lowest_design = min((s for _, s in design.exceeding), default=math.inf)
    assert lowest <= lowest_design
