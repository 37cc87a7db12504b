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
``ved-bridge``.

Unbounded work refused up front, names that stay inside ``--out``, outputs all or nothing, and
files found as the nodes find them.
"""

import csv
import errno
from pathlib import Path

import pytest

from ved_bridge_sim import cli
from ved_bridge_sim.analysis.commands import common

FAST = ['--no-plots', '--quiet']


@pytest.mark.parametrize('argv, message', [
    (['sweep', '--modes', '2000'],
     'argument --modes: --modes must be finite and in [1, 30] modes, got 2000'),
    (['passage', '--speed-kmh', '200', '--sample-rate-hz', '1e7'],
     'argument --sample-rate-hz: sample_rate_hz must be finite and in [1, 100000] Hz, got 1e7'),
    (['sweep', '--step-kmh', '1e-6'],
     'argument --step-kmh: step_kmh must be finite and in [0.01, 100] km/h, got 1e-6'),
    (['sweep', '--refine-step-kmh', '0'],
     'argument --refine-step-kmh: refine_step_kmh must be finite and in [0.01, 100] km/h'),
    (['sweep', '--max-kmh', '1e7'],
     'argument --max-kmh: speed must be finite and in [1, 1000] km/h, got 1e7'),
    (['sweep', '--min-kmh', 'nan'], 'argument --min-kmh: speed must be finite and in [1, 1000]'),
    (['optimise', '--grid', '5000'],
     'argument --grid: grid must be finite and in [2, 1001] nodes, got 5000'),
    (['optimise', '--grid', '1.5'], 'argument --grid: grid must be an integer in [2, 1001] nodes'),
    (['optimise', '--size', '--max-design-speed-kmh', '1e9'],
     'argument --max-design-speed-kmh: speed must be finite and in [1, 1000] km/h, got 1e9'),
    (['optimise', '--size', '--max-dampers', '100000'],
     'argument --max-dampers: max_dampers must be finite and in [1, 64] dampers'),
    (['optimise', '--size', '--max-shear-area-m2', '1e300'],
     'argument --max-shear-area-m2: max_shear_area_m2 must be finite and in [0.0001, 10] m^2'),
    (['optimise', '--position-max-m', '1e300'],
     'argument --position-max-m: position_max_m must be finite and in [0, 250] m'),
    (['demo', '--resonance-order', '0'],
     'argument --resonance-order: resonance order must be finite and in [1, 20], got 0'),
    (['demo', '--speed-kmh', '1e9'], 'argument --speed-kmh: speed_kmh must be finite and in'),
    (['demo', '--real-time-factor', '1e9'],
     'argument --real-time-factor: real_time_factor must be finite and in [0.01, 1000]'),
    (['sweep', '--modes', '30'],
     'sweep: 321 speeds x 30 modes^3 x 50 axles = 4.33e+08 must be at most 3e+07 (about 2 GB)'),
    (['sweep', '--train', 'A8', '--modes', '3', '--step-kmh', '0.01'],
     'sweep: 32001 speeds x 3 modes^3 x 38 axles = 3.28e+07 must be at most 3e+07'),
    (['optimise', '--size', '--modes', '20'],
     'sizing sweep: 321 speeds x 20 modes^3 x 50 axles = 1.28e+08 must be at most 3e+07'),
    (['passage', '--speed-kmh', '1', '--sample-rate-hz', '100000'],
     'samples; the limit is 2e+06: lower --sample-rate-hz or raise --speed-kmh'),
])
def test_unbounded_work_is_refused_with_the_limit(argv, message, capsys):
    # before: --modes 2000 and --grid 5000 ran out of memory, --step-kmh 1e-6 and
    # --max-kmh 1e7 ran for hours, demo --resonance-order 0 raised ZeroDivisionError
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_the_bounds_leave_the_documented_commands_alone(tmp_path, capsys):
    assert cli.main(['sweep', '--train', 'A8', '--min-kmh', '280', '--max-kmh', '290',
                     '--step-kmh', '0.5', '--modes', 'eurocode', '--out', str(tmp_path),
                     *FAST]) == 0
    assert '3 mode(s)' in capsys.readouterr().out


def test_a_train_name_never_leaves_out(tmp_path, capsys):
    # before: name x/../../../ESCAPED wrote three levels above --out
    deep = tmp_path / 'a' / 'b' / 'c'
    deep.mkdir(parents=True)
    train = deep / 'train.yaml'
    train.write_text('name: x/../../../ESCAPED\naxles:\n  - {offset_m: 0.0, load_n: 1.7e5}\n'
                     '  - {offset_m: 3.0, load_n: 1.7e5}\n')
    out = deep / 'out'
    assert cli.main(['passage', '--train', str(train), '--speed-kmh', '200', '--out', str(out),
                     '--no-plots']) == 0
    written = sorted(p.name for p in out.iterdir())
    assert written == ['passage_paper_bridge_1_x_ESCAPED_200kmh.csv',
                       'passage_paper_bridge_1_x_ESCAPED_200kmh.json']
    assert [p for p in tmp_path.rglob('*ESCAPED*') if p.parent != out] == []


@pytest.mark.parametrize('name, part', [
    ('x/../../../ESCAPED', 'x_ESCAPED'), ('..', 'unnamed'), ('/etc/passwd', '_etc_passwd'),
    ('HSLM-A8', 'HSLM-A8'), ('a b\\c', 'a_b_c'), ('.hidden', 'hidden'), ('x' * 200, 'x' * 80),
])
def test_file_part(name, part):
    assert common.file_part(name) == part


def _full_disk_after(rows):
    """csv.writer whose writerow raises ENOSPC once ``rows`` rows are written."""
    real = csv.writer

    def writer(stream, *args, **kwargs):
        inner = real(stream, *args, **kwargs)
        count = {'rows': 0}

        class Writer:
            def writerow(self, row):
                count['rows'] += 1
                if count['rows'] > rows:
                    stream.flush()
                    raise OSError(errno.ENOSPC, 'No space left on device')
                return inner.writerow(row)
        return Writer()
    return writer


def test_a_full_disk_names_the_file_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    # before: "[Errno 28] No space left on device" without the file, a partial CSV left
    monkeypatch.setattr(common.csv, 'writer', _full_disk_after(100))
    out = tmp_path / 'new' / 'out'
    assert cli.main(['passage', '--speed-kmh', '286.5', '--out', str(out), '--no-plots']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    target = out / 'passage_paper_bridge_1_HSLM-A8_286.5kmh.csv'
    assert err == [f'ved-bridge: error: cannot write {target}: No space left on device']
    assert not (tmp_path / 'new').exists()            # the directories it made are gone too


def test_a_failed_output_discards_the_files_already_written(tmp_path, monkeypatch, capsys):
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'earlier.txt').write_text('kept')
    real = Path.write_text

    def half_then_full(self, text, *args, **kwargs):
        real(self, text[:len(text) // 2], *args, **kwargs)
        raise OSError(errno.ENOSPC, 'No space left on device')

    monkeypatch.setattr(Path, 'write_text', half_then_full)
    assert cli.main(['sweep', '--train', 'A8', '--min-kmh', '280', '--max-kmh', '290',
                     '--out', str(out), *FAST]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f'ved-bridge: error: cannot write {out / "sweep_paper_bridge_1_veds.json"}: '
                   'No space left on device']
    assert sorted(p.name for p in out.iterdir()) == ['earlier.txt']   # no CSV, no partial JSON


def test_outputs_appear_only_when_complete(tmp_path):
    with common.Outputs(tmp_path / 'o') as outputs:
        final = outputs.write('a.csv', lambda path: path.write_text('x\n'))
        assert not final.exists() and len(list((tmp_path / 'o').iterdir())) == 1
        assert outputs.commit() == [final]
    assert final.read_text() == 'x\n' and [p.name for p in (tmp_path / 'o').iterdir()] == ['a.csv']
    with pytest.raises(ValueError, match='leaves'):
        common.Outputs(tmp_path / 'o').write('../b.csv', lambda path: None)


def test_config_files_resolve_as_in_the_nodes(tmp_path, monkeypatch, capsys):
    # before: --bridge bridge_1_veds.yaml was looked up in the working directory only
    monkeypatch.chdir(tmp_path)
    assert cli.main(['passage', '--bridge', 'bridge_1_veds.yaml', '--train', 'train_example.yaml',
                     '--speed-kmh', '286.5', '--no-plots', '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'bridge_1_veds.yaml: 4 VEDs' in out and 'example_emu at 286.5 km/h' in out


def test_an_error_of_many_lines_or_characters_is_one_short_line(monkeypatch, capsys):
    from ved_bridge_sim.analysis.commands import passage_command

    def fail(args):
        raise ValueError('first line\n  second line ' + 'x' * 10_000)

    monkeypatch.setattr(passage_command, 'run', fail)
    assert cli.main(['passage', '--speed-kmh', '200']) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith('ved-bridge: error: first line second line xxx')
    assert len(err[0]) < 600


@pytest.mark.parametrize('argv, message', [
    (['--speed-kmh', '1e9'], 'argument --speed-kmh: speed_kmh must be finite and in [1, 1000]'),
    (['--real-time-factor', 'nan'], 'argument --real-time-factor: real_time_factor must be'),
    (['--output-rate-hz', '1e7'], 'argument --output-rate-hz: output_rate_hz must be finite'),
])
def test_graph_options_beyond_the_bounds_are_refused(argv, message, capsys):
    # before: ved_bridge_graph took any float and started the graph with it
    from ved_bridge_sim.nodes import graph
    with pytest.raises(SystemExit) as stop:
        graph.main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1], err
