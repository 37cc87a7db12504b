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

"""The fractional damper's model-form bias of xi_T: measured on the twin's model, corrected."""

from dataclasses import replace
import math

import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import (changed_scenario, DEFAULT_DETECTORS, emulate_passage,
                                          SensorModel)
from ved_bridge_sim.twin.identification import (CORRECTED, DecayFit, eq8_total_damping_ratio,
                                                IDENTIFIED, WIDENED, with_model_form_bias)
from ved_bridge_sim.twin.twin import split_passages, Twin, TwinSettings

SEEDS = range(16)


@pytest.fixture(scope='module')
def passages():
    """Bridge 1, fractional twin; the truth: the fractional deck with 15 % of the area lost."""
    design = replace(paper_scenario('paper_bridge_1'), model='fractional')
    truth_scenario = changed_scenario(design, 0.85)
    truth = truth_scenario.solver_system()
    lin = design.modal_system()
    tail = 8.0 / (lin.total_damping_ratio * lin.first_circular_frequency_rad_per_s)
    sensor = SensorModel(500.0, 0.02, sample_jitter_s=2e-5, dropout_fraction=0.01)
    data = [emulate_passage(truth, hslm_a('A8'), 250 / 3.6, sensor, np.random.default_rng(s),
                            tail_s=tail) for s in SEEDS]
    return design, truth_scenario, data


def _run(design, data, treatment):
    twin = Twin(design, TwinSettings(DEFAULT_DETECTORS, measure_clock_offset=False,
                                     bias_treatment=treatment))
    fits = []
    for p in data:
        passage = split_passages(p.pulses_s, p.time_s, p.acceleration_m_per_s2)[0]
        fit = twin.process(passage).fit
        assert fit.status == IDENTIFIED, fit.reason
        fits.append(fit)
    return fits


@pytest.mark.slow
def test_corrected_interval_covers_eq8_at_the_stated_rate(passages):
    design, truth_scenario, data = passages
    fits = _run(design, data, 'correct')
    # the reference: Eq 8 of the truth (its dampers) at each passage's identified frequency
    refs = np.array([eq8_total_damping_ratio(truth_scenario, f.first_frequency_hz)
                     for f in fits])
    raw = np.array([(f.fitted_damping_ratio - r) / f.fitted_damping_sigma
                    for f, r in zip(fits, refs)])
    pulls = np.array([(f.total_damping_ratio - r) / f.total_damping_sigma
                      for f, r in zip(fits, refs)])
    assert all(f.bias_treatment == CORRECTED for f in fits)
    # the model-form bias is the model's, the same for every seed (the same train and speed),
    # negative and about 0.9 % (benchmark table 4: -0.9 %, bridge 1)
    biases = np.array([f.model_form_bias for f in fits])
    assert np.ptp(biases) < 1e-3 and -0.015 < biases.mean() < -0.004
    # uncorrected: the bias is about one sigma, pulls centred well below 0
    assert raw.mean() < -0.5, raw
    # corrected: pulls ~ N(0, 1): mean within 3 / sqrt(16) = 0.75, spread in chi^2 bounds
    assert abs(pulls.mean()) < 0.75, pulls
    assert 0.45 < pulls.std(ddof=1) < 1.6, pulls
    # coverage of the 1-sigma interval: 68.3 %, 16 seeds -> binomial 99 % range 6..15
    inside = int(np.sum(np.abs(pulls) <= 1.0))
    assert 6 <= inside <= 15, pulls
    assert inside > int(np.sum(np.abs(raw) <= 1.0))


@pytest.mark.slow
def test_widened_interval_carries_the_bias(passages):
    design, truth_scenario, data = passages
    fits = _run(design, data[:8], 'widen')
    for fit in fits:
        assert fit.bias_treatment == WIDENED
        assert fit.total_damping_ratio == fit.fitted_damping_ratio
        # sigma^2 = sigma_fit^2 + (bias xi)^2
        assert fit.total_damping_sigma == pytest.approx(math.sqrt(
            fit.fitted_damping_sigma ** 2
            + (fit.model_form_bias * fit.fitted_damping_ratio) ** 2), rel=1e-12)
        ref = eq8_total_damping_ratio(truth_scenario, fit.first_frequency_hz)
        assert abs(fit.total_damping_ratio - ref) < 3.0 * fit.total_damping_sigma


def test_linearised_one_mode_twin_is_not_touched():
    design = paper_scenario('paper_bridge_1')
    truth = changed_scenario(design, 0.8).modal_system()
    p = emulate_passage(truth, hslm_a('A8'), 250 / 3.6, SensorModel(500.0, 0.02),
                        np.random.default_rng(3))
    twin = Twin(design, TwinSettings(DEFAULT_DETECTORS, measure_clock_offset=False))
    fit = twin.process(split_passages(p.pulses_s, p.time_s, p.acceleration_m_per_s2)[0]).fit
    assert fit.bias_treatment == 'none (exact form)' and fit.model_form_bias == 0.0
    assert fit.total_damping_ratio == fit.fitted_damping_ratio


def test_correction_closed_form():
    fit = DecayFit(IDENTIFIED, 3.2, 0.001, 0.0396, 0.0004)
    corrected = with_model_form_bias(fit, -0.01, 'correct')
    assert corrected.total_damping_ratio == pytest.approx(0.0396 / 0.99)
    assert corrected.total_damping_sigma == pytest.approx(0.0004 / 0.99)
    assert corrected.fitted_damping_ratio == 0.0396
    off = with_model_form_bias(fit, -0.01, 'off')
    assert off.total_damping_ratio == 0.0396 and off.model_form_bias == -0.01
    assert 'not corrected' in off.bias_treatment
    with pytest.raises(ValueError, match='bias treatment must be one of'):
        with_model_form_bias(fit, -0.01, 'fix')
    with pytest.raises(ValueError, match='bias_treatment must be one of'):
        TwinSettings(DEFAULT_DETECTORS, bias_treatment='fix')


def test_eq8_reference_at_the_design_frequency_is_the_design():
    # Omega = omega_b (the default of Eq 8) gives the scenario's own xi_T
    scenario = paper_scenario('paper_bridge_1')
    omega_b = scenario.bridge.circular_frequency_rad_per_s(1)
    assert eq8_total_damping_ratio(scenario, omega_b / (2 * math.pi)) == pytest.approx(
        scenario.modal_system().total_damping_ratio, rel=1e-12)
    # Eq 8: C_eq ~ Omega^(alpha - 1): the added part at 2 Omega is 2^(alpha - 1) times
    xi_b = scenario.bridge.damping_ratio
    added = scenario.modal_system().total_damping_ratio - xi_b
    assert eq8_total_damping_ratio(scenario, omega_b / math.pi) - xi_b == pytest.approx(
        added * 2.0 ** (0.6 - 1.0), rel=1e-12)


def test_fractional_twin_on_its_own_design_reports_ok():
    # the design of a fractional twin: its resonance with the damper storage and Eq 8 there
    design = replace(paper_scenario('paper_bridge_1', True, 'consistent', 1, True),
                     model='fractional')
    twin = Twin(design, TwinSettings(DEFAULT_DETECTORS, measure_clock_offset=False))
    system = design.solver_system()
    assert twin.design_frequency_hz == pytest.approx(system.first_frequency_hz, rel=1e-12)
    assert twin.design_frequency_hz > 1.03 * design.modal_system().first_frequency_hz
    assert twin.design_damping_ratio == pytest.approx(
        eq8_total_damping_ratio(design, system.first_frequency_hz), rel=1e-12)
    sensor = SensorModel(500.0, 0.02, dropout_fraction=0.01)
    for seed, (train, speed_kmh) in enumerate((('A8', 250.0), ('A3', 300.0), ('A10', 280.0))):
        p = emulate_passage(system, hslm_a(train), speed_kmh / 3.6, sensor,
                            np.random.default_rng(seed))
        result = twin.process(split_passages(p.pulses_s, p.time_s, p.acceleration_m_per_s2)[0])
        assert result.fit.status == IDENTIFIED and result.health.level == 'OK', (
            result.health.message)
        assert abs(result.fit.total_damping_ratio - twin.design_damping_ratio) < (
            3.0 * result.fit.total_damping_sigma)
    assert abs(twin.health.state().added_damping_loss) < 0.05


def test_several_modes_bias_measured_on_the_linearised_model():
    # three modes: the higher ones still ring in the window; the reference is the first
    # mode's xi_T the linearised model integrates (no Eq 8 at another frequency)
    design = replace(paper_scenario('paper_bridge_1', True, 'consistent', 1, True), n_modes=3)
    truth = changed_scenario(design, 0.8).solver_system()
    raw, corrected, biases = [], [], []
    twin = Twin(design, TwinSettings(DEFAULT_DETECTORS, measure_clock_offset=False))
    for seed in range(8):
        p = emulate_passage(truth, hslm_a('A8'), 250 / 3.6,
                            SensorModel(500.0, 0.02, dropout_fraction=0.01),
                            np.random.default_rng(seed))
        fit = twin.process(split_passages(p.pulses_s, p.time_s, p.acceleration_m_per_s2)[0]).fit
        assert fit.bias_treatment == CORRECTED
        biases.append(fit.model_form_bias)
        raw.append((fit.fitted_damping_ratio - truth.total_damping_ratio)
                   / fit.fitted_damping_sigma)
        corrected.append((fit.total_damping_ratio - truth.total_damping_ratio)
                         / fit.total_damping_sigma)
    assert -0.03 < np.mean(biases) < -0.005
    assert abs(np.mean(corrected)) < 3.0 / math.sqrt(8)
    assert abs(np.mean(corrected)) < abs(np.mean(raw))
