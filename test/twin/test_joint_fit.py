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

"""The joint fit of the whole passage (forced and free response) against the emulator's truth."""

from dataclasses import replace

import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import time_history
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.detectors import identify_train
from ved_bridge_sim.twin.emulator import (changed_scenario, DEFAULT_DETECTORS, emulate_passage,
                                          SensorModel)
from ved_bridge_sim.twin.identification import (first_mode_changed, fit_free_decay,
                                                fit_passage_joint, IDENTIFIED)

SEEDS = range(8)


def _fits(truth, model, noise, seeds):
    out = []
    for seed in seeds:
        data = emulate_passage(truth, hslm_a('A8'), 300 / 3.6,
                               SensorModel(500.0, noise, sample_jitter_s=2e-5,
                                           dropout_fraction=0.01),
                               np.random.default_rng(seed))
        ident = identify_train(DEFAULT_DETECTORS, data.pulses_s, truth.bridge.span_m)
        free = fit_free_decay(data.time_s, data.acceleration_m_per_s2, ident.last_exit_time_s,
                              model.first_frequency_hz, model.total_damping_ratio)
        joint = fit_passage_joint(model, ident, data.time_s, data.acceleration_m_per_s2,
                                  model.first_frequency_hz, model.total_damping_ratio,
                                  start=free)
        assert free.status == IDENTIFIED and joint.status == IDENTIFIED, joint.reason
        out.append((free, joint))
    return out


def test_first_mode_changed_is_the_modal_model_at_those_values():
    system = paper_scenario('paper_bridge_1').modal_system()
    same = first_mode_changed(system, system.first_frequency_hz, system.total_damping_ratio)
    np.testing.assert_allclose(same.stiffness_n_per_m, system.stiffness_n_per_m, rtol=1e-12)
    np.testing.assert_allclose(same.damping_n_s_per_m, system.damping_n_s_per_m, rtol=1e-12)
    t = np.linspace(0.0, 3.0, 400)
    one = time_history(same, hslm_a('A3'), 80.0, t).acceleration_m_per_s2
    two = time_history(system, hslm_a('A3'), 80.0, t).acceleration_m_per_s2
    assert np.abs(one - two).max() < 1e-9 * np.abs(two).max()


@pytest.mark.slow
def test_joint_fit_on_bridge_2_at_high_noise_within_its_interval():
    # bridge 2 at 0.05 m/s^2: the free decay misses the targets (xi_T spread about 7 %)
    design = paper_scenario('paper_bridge_2').modal_system()
    truth = changed_scenario(paper_scenario('paper_bridge_2'), 0.8).modal_system()
    fits = _fits(truth, design, 0.05, SEEDS)
    pulls_f = np.array([(j.first_frequency_hz - truth.first_frequency_hz)
                        / j.first_frequency_sigma_hz for _, j in fits])
    pulls_x = np.array([(j.total_damping_ratio - truth.total_damping_ratio)
                        / j.total_damping_sigma for _, j in fits])
    for pulls in (pulls_f, pulls_x):
        # N(0, 1) over 8 seeds: mean within 3 / sqrt(8), spread within chi^2 (7 dof) bounds
        assert abs(pulls.mean()) < 1.06, pulls
        assert 0.3 < pulls.std(ddof=1) < 2.0, pulls
    for free, joint in fits:
        # the forced response adds information: a much narrower interval than the free decay
        assert joint.total_damping_sigma < 0.3 * free.total_damping_sigma
        assert joint.total_damping_sigma < 0.02 * truth.total_damping_ratio
        assert joint.load_scale == pytest.approx(1.0, abs=0.02)
        assert joint.speed_factor == pytest.approx(1.0, abs=1e-3)


def test_joint_fit_is_biased_when_the_deck_has_modes_the_model_lacks():
    # documented limitation (docs/TWIN.md, benchmark table 5): a 3-mode truth, a 1-mode model
    base = paper_scenario('paper_bridge_2')
    truth = changed_scenario(replace(base, n_modes=3), 0.8).modal_system()
    (_, joint), = _fits(truth, base.modal_system(), 0.02, [0])
    error = joint.total_damping_ratio - truth.total_damping_ratio
    assert abs(error) > 4.0 * joint.total_damping_sigma
    assert abs(error) > 0.05 * truth.total_damping_ratio


@pytest.mark.processes
@pytest.mark.slow
def test_identify_with_the_joint_estimator(tmp_path):
    import csv
    import subprocess
    import sys

    from ved_bridge_sim.twin.emulator import emulate_campaign
    from ved_bridge_sim.twin.measured_csv import write_measured_csv

    scenario = paper_scenario('paper_bridge_2', True, 'consistent', 1, True)
    passages = emulate_campaign(scenario, [hslm_a('A8'), hslm_a('A5')], [300 / 3.6, 250 / 3.6],
                                [1.0, 0.7], SensorModel(500.0, 0.05, clock_offset_s=0.01,
                                                        dropout_fraction=0.01), seed=11)
    path = write_measured_csv(tmp_path / 'measured.csv', DEFAULT_DETECTORS, passages)
    rows = {}
    for estimator in ('free-decay', 'joint'):
        out = tmp_path / estimator
        result = subprocess.run(
            [sys.executable, '-m', 'ved_bridge_sim.cli', 'identify', str(path), '--bridge',
             'paper_bridge_2', '--estimator', estimator, '--no-plots', '--no-compliance',
             '--out', str(out)], capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr
        assert f'estimator: {estimator.replace("-", " ")}' in result.stdout
        with (out / 'identify_measured.csv').open(newline='') as stream:
            rows[estimator] = list(csv.DictReader(stream))
    for free, joint, truth in zip(rows['free-decay'], rows['joint'], passages):
        assert joint['fit_status'] == 'identified'
        xi, sigma = float(joint['xi_total']), float(joint['xi_total_sigma'])
        assert abs(xi - truth.total_damping_ratio) < 3.0 * sigma
        assert sigma < 0.5 * float(free['xi_total_sigma'])


def test_unknown_estimator_is_refused():
    from ved_bridge_sim.twin.twin import TwinSettings

    with pytest.raises(ValueError, match=r"estimator must be one of \('free decay', 'joint'\)"):
        TwinSettings(DEFAULT_DETECTORS, estimator='ssi')
