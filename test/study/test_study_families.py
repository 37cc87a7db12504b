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
Fleet studies with TMD and fluid-damper designs beside the VEDs.

Each case's worst peak with more modes too: against physics/retrofit_comparison and the
solver run directly.
"""

import hashlib
import json
import math

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from ved_bridge_sim.physics.fluid_dampers import add_fluid_dampers, symmetric_fluid_dampers
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.retrofit_comparison import compare_retrofits
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.sweep import default_speeds_kmh
from ved_bridge_sim.physics.tmd import build_tmd_system, TunedMassDamper
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.physics.units import kmh_to_m_per_s
from ved_bridge_sim.study.case_provenance import case_key, KEY_COLUMNS
from ved_bridge_sim.study.cases import RESULT_FIELDS, run_case, study_cases
from ved_bridge_sim.study.inventory import study_from_mapping
from ved_bridge_sim.study.runner import read_dataset, SCHEMA, write_part
from ved_bridge_sim.study.study_report import summarise, write_report

# paper bridge 1 (Table 1): L = 30 m, m = 25 t/m, omega_1 = 20 rad/s, xi = 1 %, e = 1.5 m
PAPER_1 = {'bridge_id': 'b1', 'span_m': 30.0, 'mass_per_length_kg_per_m': 25000.0,
           'first_frequency_hz': 20.0 / (2 * math.pi), 'damping_ratio': 0.01,
           'track_form': 'ballasted', 'eccentricity_m': 1.5}
TRAINS = ['HSLM-A8', 'HSLM-A10']


def study_mapping(**sections):
    data = {
        'description': 'families', 'bridges': [PAPER_1],
        'material': {'storage_modulus_pa': 2.152e6, 'loss_factor': 1.14,
                     'fractional_order': 0.6, 'shear_thickness_m': 0.025},
        'temperature': {'temperatures_c': [20.0, 40.0],
                        'eq3': {'a0_pa': 0.5e6, 'mu': 3.304, 'beta_m3_per_j': 3.0303e-8,
                                'nu_j_per_m3_k': 1.65e6, 'reference_temperature_c': 20.0}},
        'dampers': {'n_dampers': [4], 'shear_area_m2': [0.12],
                    'layouts': [{'name': 'paper', 'position_m': 2.4, 'inclination_rad': 1.05}]},
        'tmd': {'mass_ratios': [0.01, 0.02]},
        'fluid_dampers': {'n_dampers': [4], 'damping_coefficients_n_s_per_m': [2.0e6]},
        'analysis': {'trains': TRAINS, 'min_speed_kmh': 250.0, 'max_speed_kmh': 330.0,
                     'step_kmh': 1.0, 'refine_step_kmh': 0.1}}
    data.update(sections)
    return data


def _cases():
    cases, bad = study_cases(study_from_mapping(study_mapping()))
    assert not bad
    return {(c.design.design_id, c.temperature_c): c for c in cases}


def test_a_study_holds_tmd_and_fluid_designs_beside_the_veds():
    cases = _cases()
    # the VEDs at each temperature; the bare deck, each TMD and the fluid dampers once
    assert sorted(cases) == sorted([
        ('none', None), ('4x0.12m2@paper', 20.0), ('4x0.12m2@paper', 40.0),
        ('tmd0.01@0.5L', None), ('tmd0.02@0.5L', None), ('4xfluid2e+06Nspm@paper', None)])
    families = {d: c.design.damper_family for (d, _), c in cases.items()}
    assert families == {'none': 'bare', '4x0.12m2@paper': 'ved', 'tmd0.01@0.5L': 'tmd',
                        'tmd0.02@0.5L': 'tmd', '4xfluid2e+06Nspm@paper': 'fluid'}
    # a study of one family only, and a tuning given
    tuned = study_from_mapping(study_mapping(dampers=None, fluid_dampers=None, tmd={
        'mass_ratios': [0.02], 'station_span_fraction': 0.4,
        'tuning': {'frequency_ratio': 0.97, 'damping_ratio': 0.1}}))
    assert [d.design_id for d in tuned.designs] == ['none', 'tmd0.02@0.4L_f0.97_z0.1']
    for bad, match in (({'tmd': {'mass_ratios': [0.9]}}, 'tmd.mass_ratios'),
                       ({'tmd': {'mass_ratios': [0.02], 'tuning': 'best'}}, 'tmd.tuning'),
                       ({'dampers': None, 'tmd': None}, 'fluid_dampers.layouts'),
                       ({'fluid_dampers': {'n_dampers': [3],
                                           'damping_coefficients_n_s_per_m': [1e6]}},
                        'multiples of 4'),
                       ({'dampers': None, 'tmd': None, 'fluid_dampers': None},
                        'dampers is missing')):
        with pytest.raises(ValueError, match=match):
            study_from_mapping(study_mapping(**bad))


@pytest.mark.slow
def test_tmd_and_fluid_rows_are_the_retrofit_comparisons_rows():
    cases = _cases()
    speeds = default_speeds_kmh(250.0, 330.0, 1.0)
    trains = [hslm_a('A8'), hslm_a('A10')]
    comparison = compare_retrofits('paper_bridge_1', tmd_mass_ratio=0.02, trains=trains,
                                   speeds_kmh=speeds)
    for design, family in (('tmd0.02@0.5L', 'TMD'), ('4xfluid2e+06Nspm@paper', 'fluid'),
                           ('none', 'none')):
        row = run_case(cases[(design, None)])
        expected = comparison.row(family)
        assert row['verdict'] in ('pass', 'fail') and row['reason'] == ''
        assert row['peak_acceleration_m_per_s2'] == pytest.approx(
            expected.peak_acceleration_m_per_s2, rel=1e-9)
        assert (row['critical_train'], row['critical_speed_kmh']) == (
            expected.critical_train, pytest.approx(expected.critical_speed_kmh, abs=1e-9))
        assert row['total_damping_ratio'] == pytest.approx(expected.total_damping_ratio,
                                                           rel=1e-9)
    tmd_row = run_case(cases[('tmd0.02@0.5L', None)])
    assert tmd_row['damper_family'] == 'tmd' and tmd_row['position_m'] == 15.0
    # Den Hartog: f = 1 / (1 + mu), zeta = sqrt(3 mu / (8 (1 + mu)^3)); m_t = mu m L / 2
    assert tmd_row['tmd_frequency_ratio'] == pytest.approx(1 / 1.02, rel=1e-12)
    assert tmd_row['tmd_damping_ratio'] == pytest.approx(math.sqrt(0.06 / (8 * 1.02 ** 3)),
                                                         rel=1e-12)
    assert tmd_row['tmd_mass_kg'] == pytest.approx(0.02 * 25000.0 * 30.0 / 2, rel=1e-12)


def test_each_row_holds_its_worst_passage_with_three_modes_as_the_solver_gives_it():
    cases = _cases()
    for design in ('tmd0.01@0.5L', '4xfluid2e+06Nspm@paper'):
        case = cases[(design, None)]
        row = run_case(case)
        bridge = case.bridge.bridge()
        # built here from the physics modules, with 3 modes
        bare = build_modal_system(bridge, None, None, 3)
        system = (build_tmd_system(bare, TunedMassDamper(15.0, mass_ratio=0.01))
                  if design.startswith('tmd') else
                  add_fluid_dampers(bare, symmetric_fluid_dampers(2.0e6, 4, 2.4, 1.05, 1.5,
                                                                  30.0)))
        train = hslm_a(row['critical_train'].replace('HSLM-', ''))
        more = passage_peaks(system, train, kmh_to_m_per_s(row['critical_speed_kmh']))
        assert row['more_modes'] == 3
        assert row['more_modes_peak_acceleration_m_per_s2'] == pytest.approx(
            more.peak_acceleration_m_per_s2, rel=1e-12)
        assert row['mode_convergence_acceleration_change'] == pytest.approx(
            more.peak_acceleration_m_per_s2 / row['peak_acceleration_m_per_s2'] - 1, rel=1e-9)


def _old_key(inputs):
    # the key as earlier versions wrote it (docs/STUDY.md): the KEY_COLUMNS only
    values = {k: (None if isinstance(inputs[k], float) and math.isnan(inputs[k])
                  else inputs[k]) for k in KEY_COLUMNS}
    text = json.dumps(values, sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()


def test_ved_keys_are_unchanged_and_tmd_keys_hold_the_design(tmp_path):
    cases = _cases()
    rows = [run_case(c) for c in cases.values()]
    for row in rows:
        inputs = dict(row, bridge_id='b1')
        if row['damper_family'] in ('bare', 'ved'):
            assert row['key'] == _old_key(inputs)
        else:
            assert row['key'] != _old_key(inputs)
    one = next(r for r in rows if r['design_id'] == 'tmd0.01@0.5L')
    two = next(r for r in rows if r['design_id'] == 'tmd0.02@0.5L')
    assert _old_key(dict(one, bridge_id='b1')) == _old_key(dict(two, bridge_id='b1'))
    assert one['key'] != two['key']
    # written and read back: the family column, and the key recomputed from the row
    write_part(tmp_path, 'b1', rows)
    table = read_dataset(tmp_path).to_pylist()
    assert sorted(r['damper_family'] for r in table) == sorted(
        ['bare', 'ved', 'ved', 'tmd', 'tmd', 'fluid'])
    assert {case_key(r) for r in table} == {r['key'] for r in rows}


def test_a_dataset_of_an_earlier_version_still_reads_and_reports_its_families(tmp_path):
    new = {'damper_family', 'tmd_mass_ratio', 'tmd_station_span_fraction', 'tmd_tuning',
           'tmd_given_frequency_ratio', 'tmd_given_damping_ratio',
           'fluid_damping_coefficient_n_s_per_m', 'tmd_frequency_ratio', 'tmd_damping_ratio',
           'tmd_mass_kg', 'more_modes', 'more_modes_peak_acceleration_m_per_s2',
           'mode_convergence_acceleration_change'}
    old_schema = pa.schema([f for f in SCHEMA if f.name not in new])
    rows = []
    for key, design, n, peak in (('k0', 'none', 0, 9.0), ('k1', '4x0.12m2@paper', 4, 3.0)):
        values = {name: None for name, _ in RESULT_FIELDS if name not in new}
        values.update(key=key, design_id=design, n_dampers=n, shear_area_m2=0.03 * n,
                      peak_acceleration_m_per_s2=peak, acceleration_limit_m_per_s2=3.5,
                      critical_train='HSLM-A8', critical_speed_kmh=280.0,
                      verdict='pass' if peak <= 3.5 else 'fail')
        rows.append(values)
    (tmp_path / 'bridge_id=b1').mkdir()
    pq.write_table(pa.Table.from_pylist(rows, schema=old_schema),
                   tmp_path / 'bridge_id=b1' / 'part-0.parquet')
    (tmp_path / '_study.json').write_text(json.dumps({
        'study_hash': 'x', 'description': 'old', 'source': 'test', 'n_cases': 2,
        'cases_per_bridge': {'b1': 2}, 'bridges': ['b1'],
        'designs': ['none', '4x0.12m2@paper'], 'temperatures_c': [None]}))
    table = read_dataset(tmp_path).to_pylist()
    assert [r['damper_family'] for r in table] == [None, None]
    summary = summarise(tmp_path)
    assert summary.design_families == {'none': 'bare', '4x0.12m2@paper': 'ved'}
    assert summary.bridges[0].smallest_design == '4x0.12m2@paper'
    assert summary.largest_mode_change is None
    write_report(summary, tmp_path / 'report', plots=False)
    text = (tmp_path / 'report' / 'summary.md').read_text()
    assert '| 4x0.12m2@paper | ved | 1 of 1 bridges |' in text


def test_the_report_names_each_family_and_the_smallest_tmd_and_fluid_designs(tmp_path):
    cases = _cases()
    rows = [run_case(c) for c in cases.values()]
    write_part(tmp_path, 'b1', rows)
    (tmp_path / '_study.json').write_text(json.dumps({
        'study_hash': 'x', 'description': 'families', 'source': 'test', 'n_cases': len(rows),
        'cases_per_bridge': {'b1': len(rows)}, 'bridges': ['b1'],
        'designs': sorted({r['design_id'] for r in rows}), 'temperatures_c': [20.0, 40.0]}))
    summary = summarise(tmp_path)
    verdicts = {r['design_id']: r['verdict'] for r in rows}
    tmd_passing = [d for d in ('tmd0.01@0.5L', 'tmd0.02@0.5L') if verdicts[d] == 'pass']
    expected_tmd = tmd_passing[0] if tmd_passing else 'none in the grid'
    assert summary.bridges[0].smallest_by_family['tmd'] == expected_tmd
    assert summary.design_families['tmd0.02@0.5L'] == 'tmd'
    largest = max(rows, key=lambda r: abs(r['mode_convergence_acceleration_change']))
    assert summary.largest_mode_change[0] == largest['mode_convergence_acceleration_change']
    write_report(summary, tmp_path / 'report', plots=False)
    text = (tmp_path / 'report' / 'summary.md').read_text()
    assert '| tmd0.02@0.5L | tmd |' in text and '| 4xfluid2e+06Nspm@paper | fluid |' in text
    assert f'| b1 | {expected_tmd} |' in text


def test_the_summary_lines_name_the_family_designs_and_the_mode_change(tmp_path):
    rows = [run_case(c) for c in _cases().values()]
    write_part(tmp_path, 'b1', rows)
    (tmp_path / '_study.json').write_text(json.dumps({
        'study_hash': 'x', 'description': 'families', 'source': 'test', 'n_cases': len(rows),
        'cases_per_bridge': {'b1': len(rows)}, 'bridges': ['b1'],
        'designs': sorted({r['design_id'] for r in rows}), 'temperatures_c': [20.0, 40.0]}))
    summary = summarise(tmp_path)
    text = '\n'.join(summary.lines())
    assert f'smallest passing tmd: {summary.bridges[0].smallest_by_family["tmd"]}' in text
    change, bridge, design, more = summary.largest_mode_change
    assert f'{100 * change:+.2f} % with 3 modes (b1 / {design})' in text


def test_a_second_report_reads_the_dataset_beside_the_first_ones_files(tmp_path):
    rows = [run_case(c) for c in _cases().values()]
    write_part(tmp_path, 'b1', rows)
    (tmp_path / '_study.json').write_text(json.dumps({
        'study_hash': 'x', 'description': 'twice', 'source': 'test', 'n_cases': len(rows),
        'cases_per_bridge': {'b1': len(rows)}, 'bridges': ['b1'],
        'designs': sorted({r['design_id'] for r in rows}), 'temperatures_c': [20.0, 40.0]}))
    write_report(summarise(tmp_path), tmp_path / 'report', plots=False)
    # OUT/report/summary.csv is not a Parquet file of the dataset
    again = summarise(tmp_path)
    assert again.n_found == len(rows)
    assert len(read_dataset(tmp_path)) == len(rows)


def test_the_report_lists_the_passing_cases_that_fail_with_more_modes(tmp_path):
    rows = [run_case(c) for c in _cases().values()]
    # written here: a pass whose 3-mode peak is above its limit
    flips = sorted((r['design_id'], r['peak_acceleration_m_per_s2']) for r in rows
                   if r['verdict'] == 'pass' and r['more_modes_peak_acceleration_m_per_s2']
                   > r['acceleration_limit_m_per_s2'])
    write_part(tmp_path, 'b1', rows)
    (tmp_path / '_study.json').write_text(json.dumps({
        'study_hash': 'x', 'description': 'flips', 'source': 'test', 'n_cases': len(rows),
        'cases_per_bridge': {'b1': len(rows)}, 'bridges': ['b1'],
        'designs': sorted({r['design_id'] for r in rows}), 'temperatures_c': [20.0, 40.0]}))
    summary = summarise(tmp_path)
    assert sorted((f[1], f[3]) for f in summary.mode_flips) == flips
    # the comparison's TMD (3.49 m/s^2 with one mode, 3.67 with three: docs/RETROFITS.md)
    assert ('tmd0.02@0.5L', pytest.approx(3.494, abs=1e-3)) in [(d, p) for d, p in flips]
    write_report(summary, tmp_path / 'report', plots=False)
    text = (tmp_path / 'report' / 'summary.md').read_text()
    assert '| b1 | tmd0.02@0.5L |  | 3.494 |' in text
