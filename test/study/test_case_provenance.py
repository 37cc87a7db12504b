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
A study's results carry their provenance.

A dataset written by a real run (a study file, a LocalCluster of one worker) read back with
pyarrow only, and checked against values computed here: every file's metadata (git commit, dirty
flag, source hash, study hash, the study file's hash and text, library versions), every row's
inputs, the speed axis of its envelope, and the key recomputed from the recipe of docs/STUDY.md.
"""

import hashlib
from importlib import metadata
import json
import math
from pathlib import Path
import signal
import subprocess

import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

import ved_bridge_sim
from ved_bridge_sim.study.inventory import load_study
from ved_bridge_sim.study.runner import run_study

TIMEOUT_S = 300
PACKAGE = Path(ved_bridge_sim.__file__).resolve().parent
# the bridge table and the study file the user writes: the values the rows must hold
TABLE = ('bridge_id,span_m,mass_per_length_kg_per_m,first_frequency_hz,bending_stiffness_n_m2,'
         'damping_ratio,track_form,eccentricity_m,deck_type,max_line_speed_kmh\n'
         'f1,30.0,25000,3.1831,,0.015,ballasted,1.5,,\n'
         's1,20.0,18000,,3.0e10,0.02,direct_fastening,1.0,steel_composite,200\n')
BRIDGES = {
    'f1': {'span_m': 30.0, 'mass_per_length_kg_per_m': 25000.0, 'given_first_frequency_hz': 3.1831,
           'given_bending_stiffness_n_m2': None, 'damping_ratio': 0.015,
           'track_form': 'ballasted', 'eccentricity_m': 1.5, 'deck_type': 'prestressed_concrete',
           'max_line_speed_kmh': None},
    's1': {'span_m': 20.0, 'mass_per_length_kg_per_m': 18000.0, 'given_first_frequency_hz': None,
           'given_bending_stiffness_n_m2': 3.0e10, 'damping_ratio': 0.02,
           'track_form': 'direct_fastening', 'eccentricity_m': 1.0,
           'deck_type': 'steel_composite', 'max_line_speed_kmh': 200.0},
}
STUDY_TEXT = """\
description: provenance test (é)
bridges: decks.csv
material: {storage_modulus_pa: 2.152e6, loss_factor: 1.14, fractional_order: 0.6,
           shear_thickness_m: 0.025}
temperature:
  temperatures_c: [10, 40.0]
  eq3: {a0_pa: 0.5e6, mu: 3.304, beta_m3_per_j: 3.0303e-8, nu_j_per_m3_k: 1.65e6,
        reference_temperature_c: 20.0}
dampers: {n_dampers: [4], shear_area_m2: [0.12],
          layouts: [{name: paper, position_m: 2.4, inclination_rad: 1.05}]}
analysis: {trains: [HSLM-A1, HSLM-A8], min_speed_kmh: 150, max_speed_kmh: 300, step_kmh: 5,
           refine_step_kmh: null}
"""
STUDY_VALUES = {
    'material_storage_modulus_pa': 2.152e6, 'loss_factor': 1.14, 'fractional_order': 0.6,
    'shear_thickness_m': 0.025, 'eq3_a0_pa': 0.5e6, 'eq3_mu': 3.304,
    'eq3_beta_m3_per_j': 3.0303e-8, 'eq3_nu_j_per_m3_k': 1.65e6,
    'eq3_reference_temperature_c': 20.0, 'trains': ['HSLM-A1', 'HSLM-A8'],
    'analysis_min_speed_kmh': 150.0, 'analysis_max_speed_kmh': 300.0, 'step_kmh': 5.0,
    'refine_step_kmh': None, 'n_modes': 1, 'include_damper_stiffness': True,
    'damper_convention': 'consistent', 'package_version': ved_bridge_sim.__version__,
}
DESIGN = {'n_dampers': 4, 'shear_area_m2': 0.12, 'layout': 'paper', 'position_m': 2.4,
          'given_inclination_rad': 1.05}
BARE = {'n_dampers': 0, 'shear_area_m2': 0.0, 'layout': 'none', 'position_m': None,
        'given_inclination_rad': None}
# docs/STUDY.md, "The case key": the columns, in this order, whose canonical JSON is hashed
KEY_RECIPE_COLUMNS = (
    'bridge_id', 'span_m', 'mass_per_length_kg_per_m', 'given_first_frequency_hz',
    'given_bending_stiffness_n_m2', 'damping_ratio', 'track_form', 'eccentricity_m',
    'deck_type', 'max_line_speed_kmh', 'n_dampers', 'shear_area_m2', 'layout', 'position_m',
    'given_inclination_rad', 'temperature_c', 'material_storage_modulus_pa', 'loss_factor',
    'fractional_order', 'shear_thickness_m', 'eq3_a0_pa', 'eq3_mu', 'eq3_beta_m3_per_j',
    'eq3_nu_j_per_m3_k', 'eq3_reference_temperature_c', 'trains', 'analysis_min_speed_kmh',
    'analysis_max_speed_kmh', 'step_kmh', 'refine_step_kmh', 'n_modes',
    'include_damper_stiffness', 'damper_convention', 'package_version')


@pytest.fixture(autouse=True)
def no_hang():
    """Make a hang fail the test instead of blocking the suite."""
    def fail(signum, frame):
        raise TimeoutError(f'study test still running after {TIMEOUT_S} s')

    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(TIMEOUT_S)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


@pytest.fixture(scope='module')
def written(tmp_path_factory):
    """(study file, dataset directory) of a study run on a LocalCluster of one worker."""
    from dask.distributed import LocalCluster

    folder = tmp_path_factory.mktemp('provenance')
    (folder / 'decks.csv').write_text(TABLE)
    study_file = folder / 'study.yaml'
    study_file.write_text(STUDY_TEXT, encoding='utf-8')
    out = folder / 'dataset'
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=':0', silence_logs=40) as cluster:
        result = run_study(load_study(study_file), out, scheduler=cluster.scheduler_address,
                           progress=False, flush_interval_s=0.0, log=lambda line: None)
    assert result.complete and result.n_computed == 6 and not result.failures
    return study_file, out


def _rows(out):
    # pyarrow's dataset reader, hive partitioning, none of our code
    return ds.dataset(out, format='parquet', partitioning='hive').to_table().to_pylist()


def _git(*args):
    return subprocess.run(['git', '-C', str(PACKAGE), *args], capture_output=True, text=True)


@pytest.mark.processes
@pytest.mark.slow
def test_every_file_carries_the_code_the_study_and_the_libraries_in_its_metadata(written):
    study_file, out = written
    files = sorted(out.glob('bridge_id=*/part-*.parquet'))
    assert len(files) >= 2                        # one bridge a file at least
    keys = sorted(r['key'] for r in _rows(out))
    study_hash = hashlib.sha256('\n'.join(keys).encode()).hexdigest()
    sources = hashlib.sha256()
    for path in sorted(PACKAGE.rglob('*.py')):
        sources.update(path.relative_to(PACKAGE).as_posix().encode() + b'\0'
                       + path.read_bytes() + b'\0')
    head = _git('rev-parse', 'HEAD')
    commit = head.stdout.strip() if head.returncode == 0 else ''
    dirty = ('' if not commit else
             'true' if _git('status', '--porcelain', '--', '.').stdout.strip() else 'false')
    for path in files:
        raw = pq.read_metadata(path).metadata
        meta = {k.decode(): v.decode() for k, v in raw.items()
                if k.startswith(b'ved_bridge_sim.')}
        get = {k[len('ved_bridge_sim.'):]: v for k, v in meta.items()}
        assert get['git_commit'] == commit
        if commit:
            assert len(commit) == 40 and get['git_dirty'] == dirty
        assert get['package_sources_sha256'] == sources.hexdigest()
        assert get['package_version'] == ved_bridge_sim.__version__
        assert get['study_hash'] == study_hash
        assert get['study_hash'] == json.loads((out / '_study.json').read_text())['study_hash']
        assert get['study_file'] == str(study_file)
        assert get['study_file_sha256'] == hashlib.sha256(study_file.read_bytes()).hexdigest()
        assert get['study_file_text'] == STUDY_TEXT
        assert get['study_description'] == 'provenance test (é)'
        for name in ('numpy', 'scipy', 'numba', 'pyarrow', 'dask', 'distributed'):
            assert get[f'{name}_version'] == metadata.version(name) != '', name
        assert get['pyarrow_version'] == pa.__version__


@pytest.mark.processes
@pytest.mark.slow
def test_every_row_holds_the_inputs_of_its_case(written):
    _, out = written
    rows = _rows(out)
    assert sorted((r['bridge_id'], r['n_dampers'], r['temperature_c'] if r['n_dampers'] else 0)
                  for r in rows) == [(b, n, t) for b in ('f1', 's1')
                                     for n, t in ((0, 0), (4, 10.0), (4, 40.0))]
    for row in rows:
        bridge = BRIDGES[row['bridge_id']]
        design = DESIGN if row['n_dampers'] else BARE
        for name, value in {**bridge, **design, **STUDY_VALUES}.items():
            if value is None:
                assert row[name] is None or math.isnan(row[name]), (name, row[name])
            else:
                assert row[name] == value, (name, row[name], value)
        # the EI of the deck model: given, or from n0 by omega_1 = (pi / L)^2 sqrt(EI / m)
        n0 = bridge['given_first_frequency_hz']
        expected_ei = bridge['given_bending_stiffness_n_m2'] or (
            bridge['mass_per_length_kg_per_m']
            * (2 * math.pi * n0 * bridge['span_m'] ** 2 / math.pi ** 2) ** 2)
        assert row['bending_stiffness_n_m2'] == pytest.approx(expected_ei, rel=1e-12)
        if not row['n_dampers']:
            assert row['temperature_c'] is None or math.isnan(row['temperature_c'])


@pytest.mark.processes
@pytest.mark.slow
def test_the_speed_axis_column_is_the_axis_of_the_envelope(written):
    _, out = written
    for row in _rows(out):
        assert row['verdict'] in ('pass', 'fail')
        speeds = row['speeds_kmh']
        # 150 km/h to 300 (f1) or 1.2 x 200 = 240 km/h (s1, its line speed), at 5 km/h
        top = 300.0 if row['bridge_id'] == 'f1' else 240.0
        count = int(round((top - 150.0) / 5.0)) + 1
        assert len(speeds) == count == len(row['envelope_acceleration_m_per_s2']) == len(
            row['envelope_displacement_m'])
        assert speeds == pytest.approx([150.0 + 5.0 * k for k in range(count)], abs=1e-9)
        assert (speeds[0], speeds[-1]) == (row['min_speed_kmh'], row['max_speed_kmh'])
        # no refinement: the worst peak is the envelope's maximum, at its speed on the axis
        envelope = row['envelope_acceleration_m_per_s2']
        worst = max(range(count), key=lambda k: envelope[k])
        assert envelope[worst] == row['peak_acceleration_m_per_s2']
        assert speeds[worst] == row['critical_speed_kmh']


@pytest.mark.processes
@pytest.mark.slow
def test_the_key_is_the_sha256_of_the_documented_inputs(written):
    _, out = written
    rows = _rows(out)
    assert len({r['key'] for r in rows}) == len(rows)
    for row in rows:
        assert len(row['key']) == 64 and set(row['key']) <= set('0123456789abcdef')
        inputs = {}
        for name in KEY_RECIPE_COLUMNS:
            value = row[name]
            inputs[name] = None if isinstance(value, float) and math.isnan(value) else value
        text = json.dumps(inputs, sort_keys=True, separators=(',', ':'))
        assert row['key'] == hashlib.sha256(text.encode('utf-8')).hexdigest()


def test_a_dataset_of_an_earlier_version_is_refused_in_one_line(tmp_path):
    (tmp_path / 'decks.csv').write_text(TABLE)
    (tmp_path / 'study.yaml').write_text(STUDY_TEXT, encoding='utf-8')
    out = tmp_path / 'dataset'
    out.mkdir()
    # what an earlier version left: 32-character keys and study hash
    (out / '_study.json').write_text(json.dumps({
        'study_hash': '0123456789abcdef0123456789abcdef', 'description': 'provenance test',
        'source': str(tmp_path / 'study.yaml'), 'n_cases': 6,
        'cases_per_bridge': {'f1': 3, 's1': 3}}))
    with pytest.raises(ValueError) as raised:
        run_study(load_study(tmp_path / 'study.yaml'), out, resume=True, progress=False,
                  log=lambda line: None)
    message = str(raised.value)
    assert '\n' not in message and 'earlier version' in message and '--out' in message
