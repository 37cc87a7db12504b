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
The model check (does the model explain the passage?) and the informativeness of a passage.

The passages come from an independent emulator (bench/independent_beam.py: closed-form modal
superposition of a simply supported beam under the moving axles), not the twin's own.
"""

import csv
import math
import subprocess
import sys

from bench.independent_beam import beam, measured_passage
import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS
from ved_bridge_sim.twin.health import STALE
from ved_bridge_sim.twin.identification import IDENTIFIED
from ved_bridge_sim.twin.twin import split_passages, Twin, TwinSettings

# the CLI's default bridge 1 (consistent reading, damper stiffness): 3.22 Hz, 7.51 %
SCENARIO = paper_scenario('paper_bridge_1', True, 'consistent', 1, True)
THREE_MODES = ((2, 4.0, 0.02), (3, 9.0, 0.02))     # modes 2 and 3 at 4 and 9 n0, 2 %


def _deck(higher=()):
    design = SCENARIO.modal_system()
    return beam(SCENARIO.bridge.span_m, SCENARIO.bridge.mass_per_length_kg_per_m,
                design.first_frequency_hz, design.total_damping_ratio, higher)


def _run(deck, estimator, noise, seed, scenario=SCENARIO, twin=None):
    passage = measured_passage(deck, hslm_a('A8'), 250 / 3.6, 200.0, noise,
                               np.random.default_rng(seed))
    data = split_passages(passage.pulses_s, passage.time_s, passage.acceleration_m_per_s2)[0]
    twin = twin or Twin(scenario, TwinSettings(DEFAULT_DETECTORS, estimator=estimator))
    result = twin.process(data)
    assert result.fit.status == IDENTIFIED, result.fit.reason
    return result


@pytest.mark.slow
@pytest.mark.parametrize('estimator, noise', [('free decay', 0.003), ('joint', 0.02)])
def test_a_one_mode_deck_passes_the_check(estimator, noise):
    # white noise alone fails with probability 0.001 a passage: at most 1 false alarm in 12
    results = [_run(_deck(), estimator, noise, seed) for seed in range(12)]
    failed = [r.assessment.model for r in results if not r.assessment.model.passed]
    assert len(failed) <= 1, [c.reason for c in failed]
    for r in results:
        assert r.assessment.model.tested
        assert r.health.accepted or r.index > 1


@pytest.mark.parametrize('estimator, noise, seeds, need', [
    ('free decay', 0.003, range(6), 6), ('joint', 0.02, range(4), 4)])
@pytest.mark.slow
def test_a_three_mode_deck_fails_the_check_and_does_not_move_the_health(estimator, noise,
                                                                        seeds, need):
    fired = 0
    for seed in seeds:
        result = _run(_deck(THREE_MODES), estimator, noise, seed)
        check = result.assessment.model
        if check.passed:
            continue
        fired += 1
        # the energy at mode 3 (9 n0 = 29 Hz), the statistic above its threshold, the remedy
        assert 26.0 < check.peak_frequency_hz < 31.0, check.reason
        assert check.peak_statistic > check.threshold
        assert check.false_alarm_probability < 0.001
        assert 'mode 3' in check.reason and '--modes 3' in check.reason
        assert f'{check.threshold:.1f}' in check.reason
        assert not result.assessment.moves_health
        assert result.health.level == STALE and math.isnan(result.health.total_damping_ratio)
    assert fired >= need


def test_the_joint_estimator_is_refused_for_a_mode_the_beam_cannot_have():
    # a mode at 5.5 n0 (e.g. torsion): no bending mode k^2 n0 of the scenario's beam is there
    deck = _deck(((3, 5.5, 0.02),))
    result = _run(deck, 'joint', 0.02, 0)
    check = result.assessment.model
    assert not check.passed
    assert 16.0 < check.peak_frequency_hz < 19.5, check.reason
    assert 'the joint estimator is refused for this deck' in check.reason
    assert result.health.level == STALE


@pytest.mark.slow
def test_with_the_modes_in_the_scenario_the_free_decay_check_passes():
    # --modes 3: mode 3's ringing is the model-form bias the twin corrects; its band is left out
    from dataclasses import replace

    scenario = replace(SCENARIO, n_modes=3)
    results = [_run(_deck(THREE_MODES), 'free decay', 0.003, seed, scenario)
               for seed in range(6)]
    assert sum(not r.assessment.model.passed for r in results) <= 1


def test_informative_passage_and_the_weight_the_health_gives_it():
    twin = Twin(SCENARIO, TwinSettings(DEFAULT_DETECTORS))
    gains, moves = [], []
    for seed, noise in enumerate((0.005, 0.05, 0.005)):
        before = twin.health.damping.estimate
        result = _run(_deck(), 'free decay', noise, seed, twin=twin)
        info = result.assessment.information
        fit = result.fit
        assert info.damping_sigma_fraction == pytest.approx(
            fit.total_damping_sigma / fit.total_damping_ratio)
        assert info.informative == (info.damping_sigma_fraction <= 0.02
                                    and info.frequency_sigma_fraction <= 5e-4)
        assert info.reason.startswith('informative' if info.informative else 'not informative')
        if seed:
            # the reported gain is how far the health filter moved towards this value
            moved = (result.health.total_damping_ratio - before) / (fit.total_damping_ratio
                                                                    - before)
            gains.append(info.health_gain)
            moves.append(moved)
        else:
            assert info.health_gain == 1.0
    np.testing.assert_allclose(moves, gains, rtol=1e-9)
    # 0.05 m/s^2 after HSLM-A8 at 250 km/h: the free decay is small, the passage not informative
    assert gains[0] < 0.2
    noisy = _run(_deck(), 'free decay', 0.05, 7).assessment.information
    assert not noisy.informative and 'sigma of xi_T' in noisy.reason and '2 %' in noisy.reason


@pytest.mark.processes
def test_identify_reports_the_check_and_the_informativeness(tmp_path):
    from ved_bridge_sim.twin.measured_csv import write_measured_csv

    passages = [measured_passage(_deck(THREE_MODES), hslm_a('A8'), 250 / 3.6, 200.0, 0.02,
                                 np.random.default_rng(3))]
    path = write_measured_csv(tmp_path / 'three_modes.csv', DEFAULT_DETECTORS, passages)
    result = subprocess.run(
        [sys.executable, '-m', 'ved_bridge_sim.cli', 'identify', str(path), '--estimator',
         'joint', '--no-plots', '--no-compliance', '--out', str(tmp_path / 'out')],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert 'passage 1: model check failed (joint)' in result.stdout
    assert '--modes 3' in result.stdout
    assert 'health STALE' in result.stdout
    with (tmp_path / 'out' / 'identify_three_modes.csv').open(newline='') as stream:
        row, = list(csv.DictReader(stream))
    assert row['model_check'] == 'FAILED' and 'model check failed' in row['reasons']


def test_the_joint_fit_with_the_design_s_mode_3_is_still_checked():
    # --modes 3 --estimator joint: the model's mode 3 has the design's frequency and damping,
    # not the deck's (29.0 Hz, 2 %), and its residual there fails the check again
    from dataclasses import replace

    result = _run(_deck(THREE_MODES), 'joint', 0.02, 0, replace(SCENARIO, n_modes=3))
    check = result.assessment.model
    assert not check.passed and 26.0 < check.peak_frequency_hz < 31.0
    assert "the model's mode 3" in check.reason and 'does not explain' in check.reason
    assert result.health.level == STALE


@pytest.mark.slow
def test_the_fft_periodogram_is_the_lomb_scargle_one_on_a_grid_with_holes():
    # differential: the FFT path against scipy's Lomb-Scargle at the same frequencies, on
    # random residuals at 200 Hz with 20 us jitter and 1 % of the samples lost in bursts
    from scipy.signal import lombscargle

    from ved_bridge_sim.twin.model_check import residual_power

    rng = np.random.default_rng(7)
    for _ in range(5):
        n = int(rng.integers(1500, 5000))
        t = np.arange(n) / 200.0 + rng.normal(0.0, 2e-5, n)
        keep = np.ones(n, bool)
        for start in rng.integers(0, n - 5, n // 500):
            keep[start:start + 5] = False
        t = t[keep]
        r = rng.normal(0.0, 0.02, t.size) + 0.01 * np.sin(2 * np.pi * 37.0 * t)
        centred = r - r.mean()
        variance = float(centred @ centred) / (centred.size - 1)
        freqs, power = residual_power(t, centred, variance, 0.005, t[-1] - t[0], 5.0, 95.0, 5)
        reference = lombscargle(t - t[0], centred, 2 * np.pi * freqs) / variance
        assert freqs.size > 1000
        # equal to O(1/n) of the mean level and of the 37 Hz peak
        assert np.max(np.abs(power - reference)) <= 0.05 * max(1.0, reference.max() / 20)
        assert abs(freqs[np.argmax(power)] - 37.0) < 0.05
