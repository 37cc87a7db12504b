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

"""``ved-bridge identify FILE.csv --deck FILE`` on a file the emulator writes (its --deck)."""

import csv
from pathlib import Path

import pytest

from ved_bridge_sim.cli import main as cli_main
from ved_bridge_sim.physics.continuous_beam import load_deck_file
from ved_bridge_sim.twin.emulator import main as emulator_main
from ved_bridge_sim.twin.measured_csv import read_measured_csv

THREE_SPAN = Path(__file__).resolve().parents[2] / 'config' / 'deck_three_span.yaml'


@pytest.mark.slow
def test_identify_command_on_an_emulator_file(tmp_path, capsys):
    measured = tmp_path / 'deck.csv'
    assert emulator_main([str(measured), '--deck', str(THREE_SPAN), '--seed', '4',
                          '--first-mode-damping', '0.005,0.02',
                          '--first-mode-shifts=-0.05,0.05']) == 0
    data = read_measured_csv(measured)
    design_hz = float(load_deck_file(THREE_SPAN).deck_modes().frequencies_hz[0])
    assert data.truth[1] == pytest.approx((design_hz * 0.95, 0.005), rel=1e-7)
    assert data.truth[2] == pytest.approx((design_hz * 1.05, 0.02), rel=1e-7)
    capsys.readouterr()
    assert cli_main(['identify', str(measured), '--deck', str(THREE_SPAN), '--clock-offset-s',
                     '0.012', '--compliance-step-kmh', '80', '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'sensor at 32.5 m' in out and 'fitted beside it' in out
    assert 'predicted compliance at the identified first mode' in out
    with (tmp_path / 'identify_deck_deck.csv').open() as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 2
    for row, truth in zip(rows, (data.truth[1], data.truth[2])):
        assert row['status'] == 'identified'
        assert abs(float(row['first_frequency_hz']) - truth[0]) < 3 * float(
            row['first_frequency_sigma_hz'])
        assert abs(float(row['first_mode_damping_ratio']) - truth[1]) < 3 * float(
            row['first_mode_damping_sigma'])
        assert row['fitted_modes'].startswith('1 3')   # mode 2 has its node at 32.5 m
    assert cli_main(['identify', str(measured), '--deck', str(THREE_SPAN), '--bridge',
                     'paper_bridge_1', '--out', str(tmp_path)]) == 2
    assert '--bridge does not apply' in capsys.readouterr().err


def test_deck_options_without_a_deck_are_refused(capsys):
    example = Path(__file__).resolve().parents[2] / 'config' / 'measured_example.csv'
    assert cli_main(['identify', str(example), '--sensor-m', '12.5', '--no-plots']) == 2
    assert '--sensor-m applies with --deck' in capsys.readouterr().err
