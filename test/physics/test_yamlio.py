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
Every YAML the project reads goes through physics/yamlio: a typo never runs as something else.

Unknown keys name the nearest valid one, YAML 1.2 numbers are numbers, aliases are bounded,
duplicate keys and unreadable files are one-line errors, and no message carries a document.
"""

import errno
from pathlib import Path

import pytest

from ved_bridge_sim.physics import yamlio
from ved_bridge_sim.physics.plausibility import Bound, N_MODES
from ved_bridge_sim.physics.scenario import load_scenario, paper_scenario, Scenario
from ved_bridge_sim.physics.trains import load_train_file

ROOT = Path(__file__).resolve().parents[2]
PAPER_DAMPERS_1 = ('{n_dampers: 4, position_m: 2.4, inclination_rad: 1.05, shear_area_m2: 0.12, '
                   'shear_thickness_m: 0.025, eccentricity_m: 1.5, storage_modulus_pa: %s, '
                   'loss_factor: 1.14, fractional_order: 0.6}')
# 9 levels of 9 aliases: 9^9 = 387 million strings from 350 bytes
ALIAS_BOMB = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n' + ''.join(
    f'{b}: &{b} [{",".join([f"*{a}"] * 9)}]\n' for a, b in zip('abcdefgh', 'bcdefghi'))


def _write(tmp_path, text, name='scenario.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return path


def _one_line(error):
    text = str(error.value)
    assert '\n' not in text and len(text) < 400, text
    return text


@pytest.mark.parametrize('text, key, nearest', [
    ('bridge: paper_bridge_1\nsolver: {n_mode: 3}\n', 'solver.n_mode', 'n_modes'),
    ('bridge: paper_bridge_1\ndampers: paper\nsolver: {modle: fractional}\n', 'solver.modle',
     'model'),
    ('bridge: paper_bridge_1\ndampres: paper\n', 'dampres', 'dampers'),
    ('bridge: paper_bridge_1\ndamping: {sorce: en1991}\n', 'damping.sorce', 'source'),
    ('bridge: {preset: paper_bridge_1, span: 40.0}\n', 'bridge.span', 'span_m'),
    ('bridge: paper_bridge_1\ndampers: ' + PAPER_DAMPERS_1.replace('loss_factor', 'los_factor')
     % '2.152e6' + '\n', 'dampers.los_factor', 'loss_factor'),
])
def test_unknown_scenario_key_names_the_nearest_valid_one(tmp_path, text, key, nearest):
    # before: n_mode / modle / dampres were ignored and bridge 1 ran without VEDs, 1 mode
    with pytest.raises(ValueError) as error:
        load_scenario(_write(tmp_path, text))
    message = _one_line(error)
    assert f"unknown key '{key}'" in message and f"did you mean '{nearest}'" in message


@pytest.mark.parametrize('text, key, nearest', [
    ('name: t\naxle:\n  - {offset_m: 0.0, load_n: 1.0e5}\naxles:\n  - {offset_m: 0.0, '
     'load_n: 1.0e5}\n', 'axle', 'axles'),
    ('axles:\n  - {offset_m: 0.0, load: 1.0e5, load_n: 1.0e5}\n', 'axles[1].load', 'load_n'),
    ('coach_lenght_m: 24.0\naxles:\n  - {offset_m: 0.0, load_n: 1.0e5}\n', 'coach_lenght_m',
     'coach_length_m'),
])
def test_unknown_train_file_key_names_the_nearest_valid_one(tmp_path, text, key, nearest):
    with pytest.raises(ValueError) as error:
        load_train_file(_write(tmp_path, text, 'train.yaml'))
    message = _one_line(error)
    assert f"unknown key '{key}'" in message and f"did you mean '{nearest}'" in message


def test_every_shipped_config_file_still_loads():
    for path in sorted((ROOT / 'config').glob('bridge_*.yaml')):
        assert isinstance(load_scenario(path), Scenario), path
    assert load_train_file(ROOT / 'config' / 'train_example.yaml').n_axles == 8


@pytest.mark.parametrize('spelling', ['2.152e6', '2.152e+6', '2.152E6', '2152000.0', '2152000'])
def test_numbers_as_yaml_1_2_reads_them(tmp_path, spelling):
    # YAML 1.1 (PyYAML) reads 2.152e6 as the string '2.152e6': "must be a finite number"
    scenario = load_scenario(_write(
        tmp_path, f'bridge: paper_bridge_1\ndampers: {PAPER_DAMPERS_1 % spelling}\n'))
    assert scenario.retrofit.material.storage_modulus_pa == 2.152e6
    reference = paper_scenario('paper_bridge_1', True, 'consistent', include_damper_stiffness=True)
    assert scenario.modal_system().total_damping_ratio == pytest.approx(
        reference.modal_system().total_damping_ratio, rel=1e-12)


def test_yaml_1_2_numbers_in_train_files(tmp_path):
    train = load_train_file(_write(
        tmp_path, 'axles:\n  - {offset_m: 0, load_n: 1.7e5}\n  - {offset_m: 3e0, load_n: 2e5}\n',
        'train.yaml'))
    assert train.axle_loads_n.tolist() == [1.7e5, 2e5] and train.length_m == 3.0


def test_quoted_numbers_stay_text_and_other_scalars_are_unchanged():
    data = yamlio.parse_yaml('a: "1e5"\nb: 10\nc: 1.5\nd: .inf\ne: true\nf: 1e\ng: null\n')
    assert data == {'a': '1e5', 'b': 10, 'c': 1.5, 'd': float('inf'), 'e': True, 'f': '1e',
                    'g': None}
    assert isinstance(data['b'], int)


def test_alias_bomb_is_refused_without_expanding_or_quoting_it(tmp_path):
    # before: 328 bytes delayed start-up 18 s and wrote a 226 MB log line
    assert len(ALIAS_BOMB) < 400
    with pytest.raises(ValueError) as error:
        load_scenario(_write(tmp_path, ALIAS_BOMB))
    message = _one_line(error)
    assert f'aliases expand the document beyond {yamlio.MAX_NODES} nodes' in message
    assert 'lol' not in message


def test_small_aliases_and_merge_keys_are_fine():
    data = yamlio.parse_yaml('base: &b {offset_m: 0.0}\nx: *b\ny: {<<: *b, load_n: 1.0}\n')
    assert data['x'] == {'offset_m': 0.0} and data['y'] == {'offset_m': 0.0, 'load_n': 1.0}


@pytest.mark.parametrize('text, message', [
    ('a: &x [*x]\n', 'an alias refers to itself'),
    ('bridge: paper_bridge_1\nsolver: {n_modes: 1}\nsolver: {n_modes: 3}\n',
     "duplicate key 'solver' at line 3 (first at line 2)"),
    ('bridge: [unclosed\n', 'is not valid YAML: expected'),
    ('bridge: paper_bridge_1\n\tsolver: {}\n', 'is not valid YAML'),
])
def test_bad_documents_are_one_line(tmp_path, text, message):
    with pytest.raises(ValueError) as error:
        load_scenario(_write(tmp_path, text))
    assert message in _one_line(error)


def test_huge_values_are_cut_in_messages(tmp_path):
    for text in (f'bridge: {"x" * 100_000}\n', f'bridge: {{preset: {"p" * 100_000}}}\n',
                 f'bridge: paper_bridge_1\nsolver: {{model: {"m" * 100_000}}}\n',
                 f'bridge: paper_bridge_1\n? {"k" * 100_000}\n: 1\n'):
        with pytest.raises(ValueError) as error:
            load_scenario(_write(tmp_path, text))
        assert '... (1000' in _one_line(error)


def test_binary_large_and_unreadable_files_are_one_line(tmp_path):
    binary = tmp_path / 'binary.yaml'
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ValueError) as error:
        load_scenario(binary)
    assert 'binary.yaml' in _one_line(error)
    large = tmp_path / 'large.yaml'
    large.write_text('# ' + 'x' * yamlio.MAX_BYTES + '\n')
    with pytest.raises(ValueError, match=f'larger than {yamlio.MAX_BYTES} bytes'):
        load_scenario(large)
    # reading /proc/self/mem from offset 0 fails with EIO: the reason is in the line
    with pytest.raises(ValueError) as error:
        yamlio.load_yaml('/proc/self/mem', 'scenario file')
    assert "scenario file '/proc/self/mem' cannot be read: Input/output error" == _one_line(error)


def test_permission_denied_is_one_line(tmp_path, monkeypatch):
    path = _write(tmp_path, 'bridge: paper_bridge_1\n')

    def refuse(self, *args, **kwargs):
        raise PermissionError(errno.EACCES, 'Permission denied', str(self))

    monkeypatch.setattr(Path, 'open', refuse)
    with pytest.raises(ValueError) as error:
        load_scenario(path)
    assert _one_line(error).endswith('cannot be read: Permission denied')


@pytest.mark.parametrize('n_modes', [31, 3000, 100_000])
def test_n_modes_is_bounded_in_the_loader(tmp_path, n_modes):
    # before: 100000 tried 74.5 GiB, 3000 hung the simulator and ignored SIGINT
    with pytest.raises(ValueError) as error:
        load_scenario(_write(tmp_path,
                             f'bridge: paper_bridge_1\nsolver: {{n_modes: {n_modes}}}\n'))
    assert 'solver.n_modes must be a positive integer in [1, 30] modes' in _one_line(error)
    with pytest.raises(ValueError, match=r'n_modes must be finite and in \[1, 30\]'):
        Scenario(paper_scenario('paper_bridge_1').bridge, n_modes=n_modes)


def test_the_largest_n_modes_loads(tmp_path):
    scenario = load_scenario(_write(tmp_path, 'bridge: paper_bridge_1\nsolver: {n_modes: 30}\n'))
    assert scenario.n_modes == N_MODES.high == 30


@pytest.mark.parametrize('text, message', [
    ('bridge: {preset: paper_bridge_1, span_m: 1.0e300}\n',
     'bridge.span_m must be finite and in [1, 500] m, got 1e+300'),
    ('bridge: paper_bridge_1\ndescription: [1, 2]\n', 'description must be text'),
    ('bridge: {preset: paper_bridge_1, name: ""}\n', 'bridge.name must be a text of 1 to 100'),
])
def test_scenario_values_out_of_bounds(tmp_path, text, message):
    with pytest.raises(ValueError) as error:
        load_scenario(_write(tmp_path, text))
    assert message in _one_line(error)


@pytest.mark.parametrize('text, message', [
    ('axles:\n  - {offset_m: 0.0, load_n: 1.0e5}\n  - {offset_m: 1.0e300, load_n: 1.0e5}\n',
     'axle 2 offset_m must be finite and in [0, 5000] m, got 1e+300'),
    ('axles:\n  - {offset_m: 0.0, load_n: 1.0e300}\n',
     'axle 1 load_n must be finite and in [1, 1e+06] N, got 1e+300'),
    ('name: [a]\naxles:\n  - {offset_m: 0.0, load_n: 1.0e5}\n', 'name must be text'),
    ('name: ' + 'n' * 101 + '\naxles:\n  - {offset_m: 0.0, load_n: 1.0e5}\n',
     'name length must be finite and in [1, 100] characters, got 101'),
    ('axles:\n' + '  - {offset_m: 0.0, load_n: 1.0e5}\n' * 1001,
     'axle count must be in [1, 1000] axles, got 1001'),
])
def test_train_file_values_out_of_bounds(tmp_path, text, message):
    with pytest.raises(ValueError) as error:
        load_train_file(_write(tmp_path, text, 'train.yaml'))
    assert message in _one_line(error)


def test_a_million_axle_csv_is_refused_after_the_bound(tmp_path):
    path = tmp_path / 'long.csv'
    path.write_text('offset_m,load_n\n' + ''.join(f'{k},1e5\n' for k in range(1_000_000)))
    with pytest.raises(ValueError) as error:
        load_train_file(path)
    assert 'axle count must be in [1, 1000] axles, got more than 1000' in _one_line(error)


def test_integer_bounds_refuse_fractions_and_bools():
    count = Bound('count', 1, 10, 'items', integer=True)
    assert count.check(3) == 3 and isinstance(count.check(3), int)
    for bad in (2.5, True, '3'):
        with pytest.raises(ValueError, match='count must be an integer in'):
            count.check(bad)
    assert Bound('x', 0.0, 1.0, 'm').check(1) == 1.0
