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

"""``ved-bridge`` as a real process: each subcommand writes its files; bad input exits 2."""

import csv
import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

from ved_bridge_sim import cli


def _run(*args, cwd=None):
    env = dict(os.environ, MPLBACKEND='Agg')
    return subprocess.run([sys.executable, '-m', 'ved_bridge_sim.cli', *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.processes
def test_passage_writes_csv_json_png(tmp_path):
    done = _run('passage', '--bridge', 'paper_bridge_1', '--train', 'A8', '--speed-kmh', '286.5',
                '--convention', 'paper', '--with-without', '--out', str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert 'peak acceleration 3.19' in done.stdout        # Table 4: 3.18 (paper calibration)
    stem = 'passage_paper_bridge_1_HSLM-A8_286.5kmh'
    data = json.loads((tmp_path / f'{stem}.json').read_text())
    assert data['peaks']['peak_acceleration_m_per_s2'] == pytest.approx(3.192, abs=1e-3)
    assert data['convention'] == 'paper'
    # the truncation to 1 mode, shown beside the same passage with 3 (mode 2 is zero mid-span)
    convergence = data['mode_convergence']
    assert convergence['more_modes'] == 3
    assert convergence['more_modes_peaks']['peak_acceleration_m_per_s2'] == pytest.approx(
        3.192 * (1 + convergence['acceleration_change']), abs=2e-3)
    assert 'mode convergence: peak acceleration 3.1917 m/s^2 with 1 mode(s)' in done.stdout
    with (tmp_path / f'{stem}.csv').open() as stream:
        rows = list(csv.DictReader(stream))
    assert rows and set(rows[0]) == {'time_s', 'displacement_m', 'velocity_m_per_s',
                                     'acceleration_m_per_s2'}
    assert (tmp_path / f'{stem}.png').stat().st_size > 10_000


@pytest.mark.processes
def test_sweep_writes_envelope_and_verdicts(tmp_path):
    done = _run('sweep', '--bridge', 'paper_bridge_1', '--no-dampers', '--train', 'A8',
                '--train', 'A10', '--min-kmh', '270', '--max-kmh', '320', '--out', str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert 'HSLM-A10' in done.stdout and 'FAIL (acceleration)' in done.stdout
    assert 'envelope:' in done.stderr                     # progress on stderr
    data = json.loads((tmp_path / 'sweep_paper_bridge_1_bare.json').read_text())
    a8 = [m for m in data['maxima'] if m['train'] == 'HSLM-A8' and
          m['quantity'] == 'acceleration'][0]
    assert a8['speed_kmh'] == pytest.approx(286.0, abs=0.3)   # v = n0 D = 286.5 km/h
    assert a8['value'] == pytest.approx(7.544, abs=0.01)
    assert (tmp_path / 'sweep_paper_bridge_1_bare.csv').is_file()
    assert (tmp_path / 'sweep_paper_bridge_1_bare_acceleration.png').is_file()


@pytest.mark.processes
def test_optimise_writes_map(tmp_path):
    done = _run('optimise', '--bridge', 'paper_bridge_2', '--convention', 'paper', '--grid', '11',
                '--out', str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert 'x = 2.5000 m, theta = 1.4602 rad' in done.stdout
    data = json.loads((tmp_path / 'optimise_paper_bridge_2.json').read_text())
    assert data['optimum_position_m'] == pytest.approx(2.5)
    assert (tmp_path / 'optimise_paper_bridge_2_map.png').is_file()
    assert (tmp_path / 'optimise_paper_bridge_2_map.csv').is_file()


@pytest.mark.processes
@pytest.mark.slow
def test_reproduce_prints_tables_and_writes_files(tmp_path):
    done = _run('reproduce', '--out', str(tmp_path / 'r'), '--quiet', cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    for title in ('== Table 4', '== Table 5', '== Table 6', '== Tables 7 and 8', '== J1/J2'):
        assert title in done.stdout
    assert 'convention for the retrofitted decks: paper' in done.stdout
    cells = json.loads((tmp_path / 'r' / 'cells.json').read_text())['cells']
    table_7 = [c for c in cells if c['table'] == 'Table 7']
    assert len(table_7) == 12 and all(abs(c['relative_error']) < 0.025 for c in table_7)
    for name in ('fig3_paper_bridge_1.png', 'history_paper_bridge_2.png',
                 'area_paper_bridge_1.png', 'envelope_paper_bridge_2_all_veds.png'):
        assert (tmp_path / 'r' / name).is_file(), name


@pytest.mark.parametrize('argv, message', [
    (['passage', '--train', 'A11', '--speed-kmh', '200'], 'unknown train'),
    (['passage', '--speed-kmh', '-5'], 'speed must be finite and in [1, 1000] km/h'),
    (['passage', '--speed-kmh', 'fast'], 'speed must be a number'),
    (['passage', '--bridge', 'golden_gate', '--speed-kmh', '200'], 'unknown bridge'),
    (['sweep', '--modes', 'zero'], '--modes'),
    (['sweep', '--min-kmh', '300', '--max-kmh', '200'], 'below --min-kmh'),
    (['optimise', '--no-dampers'], 'optimise needs dampers'),
    (['reproduce', '--convention', 'fudged'], 'invalid choice'),
    (['frobnicate'], 'invalid choice'),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert 'Traceback' not in err[0]


def test_bad_yaml_and_train_files(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('bridge: [unclosed\n')
    assert cli.main(['passage', '--bridge', str(bad), '--speed-kmh', '200']) == 2
    assert 'not valid YAML' in capsys.readouterr().err
    missing = tmp_path / 'none.yaml'
    assert cli.main(['passage', '--bridge', str(missing), '--speed-kmh', '200']) == 2
    assert f"scenario file '{missing}' not found" in capsys.readouterr().err
    train = tmp_path / 'train.csv'
    train.write_text('offset_m,load_n\n0,1e5\n3,nan\n')
    assert cli.main(['passage', '--train', str(train), '--speed-kmh', '200']) == 2
    assert 'load' in capsys.readouterr().err


def test_scenario_files(tmp_path, capsys):
    config = Path(__file__).resolve().parents[1] / 'config' / 'bridge_1_veds.yaml'
    assert cli.main(['passage', '--bridge', str(config), '--speed-kmh', '286.5', '--no-plots',
                     '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'convention paper' in out and 'peak acceleration 3.19' in out
    modes = tmp_path / 'modes.yaml'
    modes.write_text('bridge: paper_bridge_1\nsolver: {n_modes: eurocode}\n')
    assert cli.main(['passage', '--bridge', str(modes), '--speed-kmh', '286.5', '--no-plots',
                     '--out', str(tmp_path)]) == 0
    assert '3 mode(s)' in capsys.readouterr().out          # n3 = 28.6 Hz < 30 Hz
    assert cli.main(['passage', '--bridge', str(config), '--convention', 'printed',
                     '--speed-kmh', '200']) == 2
    assert 'solver.convention' in capsys.readouterr().err
    fractional = tmp_path / 'fractional.yaml'
    fractional.write_text('bridge: paper_bridge_1\ndampers: paper\nsolver: {model: fractional}\n')
    # the fractional model (Eq 6 kept) runs the same commands; its dropped-storage stiffness
    # makes the deck stiffer than the linearised one (docs/FRACTIONAL.md)
    assert cli.main(['passage', '--bridge', str(fractional), '--speed-kmh', '286.5',
                     '--no-plots', '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'fractional model' in out
    assert cli.main(['passage', '--bridge', str(fractional), '--model', 'linearised',
                     '--speed-kmh', '286.5', '--no-plots', '--out', str(tmp_path)]) == 0
    linearised = capsys.readouterr().out
    assert 'linearised model' in linearised

    def peak(text):
        line = next(x for x in text.splitlines() if x.startswith('peak acceleration'))
        return float(line.split()[2])

    assert abs(peak(out) / peak(linearised) - 1.0) > 0.01


@pytest.mark.processes
def test_bad_input_as_a_process_has_no_traceback():
    done = _run('passage', '--train', 'A99', '--speed-kmh', '200')
    assert done.returncode == 2
    assert done.stderr.strip().count('\n') == 0 and 'Traceback' not in done.stderr


def test_subcommand_table_is_lazy_and_extensible(monkeypatch, capsys):
    names = [name for name, _, _ in cli.SUBCOMMANDS]
    assert len(names) == len(set(names))
    assert {'passage', 'sweep', 'optimise', 'reproduce'} <= set(names)
    imported = []
    monkeypatch.setattr(cli, '_load', lambda path: imported.append(path) or
                        __import__('importlib').import_module(path))
    cli.build_parser(['passage', '--speed-kmh', '200'])
    assert imported == ['ved_bridge_sim.analysis.commands.passage_command']


@pytest.mark.processes
def test_console_script_is_installed():
    # scripts/setup installs the console scripts next to the venv's interpreter
    script = Path(sys.executable).with_name('ved-bridge')
    assert script.exists(), f'{script} is missing: run ./scripts/setup'
    done = subprocess.run([str(script), '--help'], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and 'reproduce' in done.stdout


@pytest.mark.slow
def test_optimise_sizes_with_the_fractional_model_too(tmp_path, capsys):
    # the fractional damper is available to the sizing as well; its dropped-storage
    # stiffness moves the resonance, so the area needed up to 300 km/h differs
    areas = {}
    for model in ('linearised', 'fractional'):
        assert cli.main(['optimise', '--bridge', 'paper_bridge_1', '--convention', 'paper',
                         '--size', '--max-design-speed-kmh', '300', '--model', model, '--quiet',
                         '--no-plots', '--out', str(tmp_path)]) == 0
        out = capsys.readouterr().out
        assert f'{model} model' in out
        line = next(x for x in out.splitlines() if x.startswith('sizing result'))
        areas[model] = float(line.split('A = ')[1].split()[0])
    assert all(0.12 < a < 0.2 for a in areas.values())     # more than the paper's 0.12 m^2
    assert abs(areas['fractional'] / areas['linearised'] - 1.0) > 0.02
