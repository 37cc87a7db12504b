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
The study file and one case.

per-row reasons, the bridge built from a row, a case's envelope and verdicts against the physics
library's own presets and the closed forms.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.sweep import default_speeds_kmh, envelope
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.study import cases as cases_module
from ved_bridge_sim.study.cases import run_case, study_cases
from ved_bridge_sim.study.inventory import load_study, read_bridges, study_from_mapping

CONFIG = Path(__file__).resolve().parents[2] / 'config'
HEADER = ('bridge_id,span_m,mass_per_length_kg_per_m,first_frequency_hz,'
          'bending_stiffness_n_m2,damping_ratio,track_form,eccentricity_m')
# G_E(T) = A0 (1 + mu exp(-beta nu (T - T0))) at W = 0 (Eq 3); A0 (1 + mu) = 2.152 MPa at T0
EQ3 = {'a0_pa': 0.5e6, 'mu': 3.304, 'beta_m3_per_j': 3.0303e-8, 'nu_j_per_m3_k': 1.65e6,
       'reference_temperature_c': 20.0}


def study_mapping(bridges, **analysis):
    return {
        'description': 'test', 'bridges': bridges,
        'material': {'storage_modulus_pa': 2.152e6, 'loss_factor': 1.14,
                     'fractional_order': 0.6, 'shear_thickness_m': 0.025},
        'temperature': {'temperatures_c': [20.0, 40.0], 'eq3': EQ3},
        'dampers': {'n_dampers': [4], 'shear_area_m2': [0.12],
                    'layouts': [{'name': 'paper', 'position_m': 2.4, 'inclination_rad': 1.05}]},
        'analysis': dict({'trains': ['HSLM-A8', 'HSLM-A10'], 'min_speed_kmh': 250.0,
                          'max_speed_kmh': 320.0, 'step_kmh': 1.0,
                          'refine_step_kmh': 0.1}, **analysis)}


PAPER_1 = {'bridge_id': 'b1', 'span_m': 30.0, 'mass_per_length_kg_per_m': 25000.0,
           'first_frequency_hz': 20.0 / (2 * math.pi), 'damping_ratio': 0.01,
           'track_form': 'ballasted', 'eccentricity_m': 1.5}


def test_bad_rows_are_set_aside_with_the_field_and_the_rest_is_kept(tmp_path):
    table = tmp_path / 'bridges.csv'
    table.write_text('\n'.join([
        HEADER,
        'good,20.0,18000,5.0,,0.015,ballasted,1.0',
        'neg,-12.0,15000,6.0,,0.02,ballasted,0.8',
        'slab,18.0,15000,6.0,,0.02,slab,0.8',
        'nan,18.0,NaN,6.0,,0.02,ballasted,0.8',
        'nofreq,18.0,15000,,,0.02,ballasted,0.8',
        'good,18.0,15000,6.0,,0.02,ballasted,0.8',
        'cells,18.0,15000,6.0,,0.02,ballasted,0.8,extra',
        'stiff,25.0,20000,,3.0e10,0.01,direct_fastening,1.2',
    ]) + '\n')
    rows, rejected = read_bridges('bridges.csv', 'study', tmp_path)
    assert [r.bridge_id for r in rows] == ['good', 'stiff']
    reasons = {r.row: r.reason for r in rejected}
    assert set(reasons) == {2, 3, 4, 5, 6, 7}
    assert 'span_m' in reasons[2] and '-12.0' in reasons[2]
    assert 'track_form' in reasons[3] and "'slab'" in reasons[3]
    assert 'mass_per_length_kg_per_m' in reasons[4] and 'nan' in reasons[4]
    assert 'first_frequency_hz or bending_stiffness_n_m2' in reasons[5]
    assert 'earlier row' in reasons[6]
    assert 'more cells' in reasons[7]
    # n0 from EI: omega_1 = (pi / L)^2 sqrt(EI / m)
    expected = (math.pi / 25.0) ** 2 * math.sqrt(3.0e10 / 20000.0) / (2 * math.pi)
    assert rows[1].bridge().natural_frequency_hz(1) == pytest.approx(expected, rel=1e-12)
    # EI from n0 gives back n0 by the formula
    assert rows[0].bridge().beam_theory_circular_frequency_rad_per_s(1) == pytest.approx(
        2 * math.pi * 5.0, rel=1e-12)


def test_an_unknown_column_is_an_error_naming_the_nearest(tmp_path):
    (tmp_path / 'b.csv').write_text(HEADER.replace('span_m', 'spam_m') + '\n')
    with pytest.raises(ValueError, match="unknown key 'spam_m'.*did you mean 'span_m'"):
        read_bridges('b.csv', 'study', tmp_path)


def test_a_design_that_does_not_fit_a_short_deck_is_reported_with_its_bridge():
    short_deck = dict(PAPER_1, bridge_id='short', span_m=4.0, first_frequency_hz=30.0)
    study = study_from_mapping(study_mapping([PAPER_1, short_deck]))
    cases, bad = study_cases(study)
    assert [(row, bridge) for row, bridge, _ in bad] == [(2, 'short')]
    assert 'position_m must be in [0, L/2 = 2.0]' in bad[0][2]
    # b1: bare + 1 design x 2 temperatures; short: the bare deck only
    assert sorted(c.bridge.bridge_id for c in cases) == ['b1', 'b1', 'b1', 'short']


def test_the_example_study_reads_and_rejects_its_three_bad_rows():
    study = load_study(CONFIG / 'study_example.yaml')
    assert len(study.bridges) == 5
    assert [r.bridge_id for r in study.rejected] == ['bad_span', 'bad_track', 'bad_nan']


def test_a_case_is_the_library_envelope_of_the_same_deck_with_its_verdicts():
    study = study_from_mapping(study_mapping([PAPER_1]))
    cases, _ = study_cases(study)
    bare, at_20, at_40 = cases
    speeds = default_speeds_kmh(250.0, 320.0, 1.0)
    trains = [hslm_a('HSLM-A8'), hslm_a('HSLM-A10')]
    # the bare deck: the paper's bridge 1 preset (Table 1) without VEDs
    reference = envelope(paper_scenario('paper_bridge_1', False).modal_system(), trains, speeds)
    row = run_case(bare)
    worst = reference.worst('acceleration')
    assert row['peak_acceleration_m_per_s2'] == pytest.approx(worst.value, rel=1e-9)
    assert row['critical_train'] == worst.train
    assert row['critical_speed_kmh'] == pytest.approx(worst.speed_kmh)
    assert row['acceleration_limit_m_per_s2'] == 3.5          # EN 1990 A2, ballasted
    assert row['displacement_limit_m'] == pytest.approx(30.0 / 600.0)
    assert row['acceleration_margin_m_per_s2'] == pytest.approx(3.5 - worst.value)
    assert row['verdict'] == ('pass' if worst.value <= 3.5 and row['peak_displacement_m']
                              <= 0.05 else 'fail')
    assert len(row['envelope_acceleration_m_per_s2']) == speeds.size
    assert max(row['envelope_acceleration_m_per_s2']) == pytest.approx(
        reference.peak_acceleration_m_per_s2.max(), rel=1e-12)
    # at T0 Eq 3 gives the paper's G_E: the paper's Table 3 dampers, consistent reading
    with_veds = paper_scenario('paper_bridge_1', True, 'consistent',
                               include_damper_stiffness=True).modal_system()
    row = run_case(at_20)
    assert row['storage_modulus_pa'] == pytest.approx(2.152e6, rel=1e-12)
    assert row['total_damping_ratio'] == pytest.approx(with_veds.total_damping_ratio, rel=1e-9)
    assert row['peak_acceleration_m_per_s2'] == pytest.approx(
        envelope(with_veds, trains, speeds).worst('acceleration').value, rel=1e-9)
    # at 40 C: G_E = A0 (1 + mu exp(-beta nu 20)) (Eq 3), softer, so less damping
    row_40 = run_case(at_40)
    expected = 0.5e6 * (1 + 3.304 * math.exp(-3.0303e-8 * 1.65e6 * 20.0))
    assert row_40['storage_modulus_pa'] == pytest.approx(expected, rel=1e-12)
    assert row_40['total_damping_ratio'] < row['total_damping_ratio']
    assert row_40['peak_acceleration_m_per_s2'] > row['peak_acceleration_m_per_s2']


def test_the_speed_range_follows_the_line_speed_and_the_key_the_inputs(monkeypatch):
    study = study_from_mapping(study_mapping([dict(PAPER_1, max_line_speed_kmh=250.0)]))
    cases, _ = study_cases(study)
    assert cases[0].speeds_kmh[-1] == pytest.approx(300.0)     # 1.2 x 250, EN 1991-2 6.4.6.2
    again, _ = study_cases(study_from_mapping(study_mapping([dict(PAPER_1,
                                                                  max_line_speed_kmh=250.0)])))
    assert [c.key for c in cases] == [c.key for c in again]
    assert len({c.key for c in cases}) == len(cases)
    before = cases[0].key
    monkeypatch.setattr(cases_module, '__version__', '9.9.9')
    assert cases[0].key != before


def test_a_refused_input_is_an_invalid_row_with_the_reason():
    study = study_from_mapping(study_mapping([PAPER_1], max_speed_kmh=320.0))
    case = study_cases(study)[0][0]
    # an empty speed range the library refuses: recorded once as invalid, not retried
    from dataclasses import replace
    broken = replace(case, analysis=replace(case.analysis, step_kmh=-1.0))
    row = run_case(broken)
    assert row['verdict'] == 'invalid' and 'step_kmh' in row['reason']
    assert np.isnan(row['temperature_c'])


def test_a_yaml_table_reads_like_the_csv_one(tmp_path):
    (tmp_path / 'decks.yaml').write_text(
        'bridges:\n'
        '  - {bridge_id: y1, span_m: 30.0, mass_per_length_kg_per_m: 25000.0,\n'
        '     first_frequency_hz: 3.1831, damping_ratio: 0.01, track_form: ballasted,\n'
        '     eccentricity_m: 1.5}\n'
        '  - {bridge_id: y2, span_m: 30.0, mass_per_length_kg_per_m: .nan,\n'
        '     first_frequency_hz: 3.1831, damping_ratio: 0.01, track_form: ballasted,\n'
        '     eccentricity_m: 1.5}\n'
        '  - {bridge_id: y3, span_m: 30.0, mass_per_length_kg_per_m: 25000.0,\n'
        '     first_frequency_hz: 3.1831, damping_ratio: true, track_form: ballasted,\n'
        '     eccentricity_m: 1.5}\n')
    rows, rejected = read_bridges('decks.yaml', 'study', tmp_path)
    assert [r.bridge_id for r in rows] == ['y1']
    assert rows[0].bridge().natural_frequency_hz(1) == pytest.approx(3.1831, rel=1e-12)
    assert [(r.row, r.bridge_id) for r in rejected] == [(2, 'y2'), (3, 'y3')]
    assert 'nan' in rejected[0].reason and 'damping_ratio' in rejected[1].reason
