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

"""Bad input refused with one clear line where it enters: YAML, preset overrides, play, info."""

import os
import subprocess
import sys

from bench_damage_sweep import write_twin_recording
import pytest

from ved_bridge_sim import cli
from ved_bridge_sim.physics.scenario import load_scenario, scenario_from_mapping
from ved_bridge_sim.physics.yamlio import parse_yaml


def _bell(tmp_path, name, text):
    path = tmp_path / name
    path.write_bytes(text.encode())
    return path


@pytest.mark.parametrize('character', ['\x07', '\x01', '\x1b', '\x7f'])
def test_a_control_character_is_one_line_from_the_yaml_reader(character):
    with pytest.raises(ValueError) as error:
        parse_yaml(f'bridge:\n  preset: paper{character}_bridge_1\n', "scenario 'x.yaml'")
    text = str(error.value)
    assert '\n' not in text and "scenario 'x.yaml' is not valid YAML" in text
    assert f'U+{ord(character):04X} at line 2, column 16' in text


def test_a_control_character_at_every_entry_point(tmp_path, capsys):
    bridge = _bell(tmp_path, 'bridge.yaml', 'bridge: paper_bridge_1\ndescription: "a\x07b"\n')
    train = _bell(tmp_path, 'train.yaml', 'name: T\naxles:\n  - {offset_m: 0.0, load_n: 1\x07}\n')
    study = _bell(tmp_path, 'study.yaml', 'bridges: x.csv\n\x07\n')
    # the bridge simulator reads its scenario_file with load_scenario at start-up
    with pytest.raises(ValueError, match='U\\+0007 at line 2'):
        load_scenario(bridge)
    for argv in (['passage', '--bridge', str(bridge), '--train', 'A1', '--speed-kmh', '200'],
                 ['passage', '--bridge', 'paper_bridge_1', '--train', str(train),
                  '--speed-kmh', '200'],
                 ['study', str(study), '--out', str(tmp_path / 'study')]):
        capsys.readouterr()
        assert cli.main(argv + ['--out', str(tmp_path / 'out')] if argv[0] == 'passage'
                        else argv) == 2
        err = capsys.readouterr().err
        assert 'Traceback' not in err and 'U+0007' in err and len(err.strip().splitlines()) == 1


def test_a_preset_bridge_override_is_applied_within_bounds():
    base = scenario_from_mapping({'bridge': 'paper_bridge_1'}).bridge
    stiffer = scenario_from_mapping({'bridge': {'preset': 'paper_bridge_1',
                                                'bending_stiffness_n_m2': 4 * 8.38e10}}).bridge
    # n0 ~ sqrt(EI): four times the stiffness, twice the preset's own (Table 1) frequency
    assert stiffer.natural_frequency_hz() == pytest.approx(2 * base.natural_frequency_hz(),
                                                           rel=1e-12)
    same = scenario_from_mapping({'bridge': {'preset': 'paper_bridge_1',
                                             'bending_stiffness_n_m2': 8.38e10}}).bridge
    assert same.natural_frequency_hz() == base.natural_frequency_hz()
    heavier = scenario_from_mapping({'bridge': {'preset': 'paper_bridge_1',
                                                'mass_per_length_kg_per_m':
                                                4 * base.mass_per_length_kg_per_m}}).bridge
    assert heavier.natural_frequency_hz() == pytest.approx(base.natural_frequency_hz() / 2)
    for key, value, rule in (('bending_stiffness_n_m2', 1e300, '[1e+06, 1e+14] N m^2'),
                             ('mass_per_length_kg_per_m', 1e-3, '[100, 1e+06] kg/m'),
                             ('first_circular_frequency_rad_per_s', 1e9, 'rad/s')):
        with pytest.raises(ValueError) as error:
            scenario_from_mapping({'bridge': {'preset': 'paper_bridge_1', key: value}})
        assert f'bridge.{key} must be finite and in' in str(error.value)
        assert rule in str(error.value)


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    return write_twin_recording(tmp_path_factory.mktemp('inputs') / 'twin.mcap')


@pytest.mark.processes
@pytest.mark.parametrize('rate', ['1e9', '1001', '0.0001'])
def test_play_refuses_an_unbounded_rate(recording, rate):
    done = subprocess.run([sys.executable, '-m', 'ved_bridge_sim.cli', 'play', str(recording),
                           '--rate', rate], capture_output=True, text=True, timeout=60,
                          env={**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    assert done.returncode == 1, done.stdout + done.stderr
    assert 'rate must be finite and in [0.001, 1000]' in done.stderr
    assert 'Traceback' not in done.stderr


@pytest.mark.processes
def test_info_into_a_closed_pipe_stops_quietly(recording):
    read, write = os.pipe()
    os.close(read)       # the reader has gone, as `head -1` once it has its line
    try:
        done = subprocess.run([sys.executable, '-m', 'ved_bridge_sim.cli', 'info',
                               str(recording)], stdout=write, stderr=subprocess.PIPE,
                              text=True, timeout=60)
    finally:
        os.close(write)
    assert done.returncode == 141          # 128 + SIGPIPE, as `yes | head -1` ends yes
    assert done.stderr == ''


@pytest.mark.parametrize('names, chainages, message', [
    (['D1', 'D1'], [-150.0, -50.0], 'detector names must differ (each is a source of pulses), '
                                    "got ['D1', 'D1']"),
    (['D1', 'D2'], [-50.0, -50.0], 'detector chainages must differ (the speed is their '
                                   'distance over the time between their pulses), got '
                                   '[-50.0, -50.0] m'),
])
def test_the_twin_refuses_two_detectors_that_are_one(names, chainages, message):
    # both were accepted: the speed from two pulses at one place is a division by zero
    from ved_bridge_sim.twin.detectors import Detector
    from ved_bridge_sim.twin.twin import TwinSettings

    detectors = tuple(Detector(n, c) for n, c in zip(names, chainages))
    with pytest.raises(ValueError) as error:
        TwinSettings(detectors)
    assert str(error.value) == message


@pytest.mark.processes
def test_the_recorder_refuses_a_topic_that_is_no_topic(tmp_path):
    # it ran and recorded nothing
    result = subprocess.run(
        [os.path.join(os.path.dirname(sys.executable), 'mcap_recorder'), '--ros-args',
         '-p', f'output_path:={tmp_path / "run.mcap"}', '-p', "topics:=['bad topic!']"],
        capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert result.returncode == 1, result.stdout + result.stderr
    assert "topics entry 'bad topic!' is not a valid ROS topic name" in result.stderr
    assert not (tmp_path / 'run.mcap').exists()


@pytest.mark.processes
def test_a_train_file_with_two_axles_at_one_place_is_refused(tmp_path):
    path = tmp_path / 'train.csv'
    path.write_text('offset_m,load_n\n0.0,170000\n3.0,170000\n3.0,170000\n')
    result = subprocess.run(
        [sys.executable, '-m', 'ved_bridge_sim.cli', 'passage', '--bridge', 'paper_bridge_1',
         '--train', str(path), '--speed-kmh', '200', '--out', str(tmp_path / 'out')],
        capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert 'axles 2 and 3 are both at 3.0 m (two axles cannot share a place)' in result.stderr
    assert 'Traceback' not in result.stderr
