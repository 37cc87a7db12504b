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

"""``ved-bridge deck`` in-process: envelope, convergence beside it, verdicts, files."""

import csv
import json

import numpy as np
import pytest

from ved_bridge_sim import cli
from ved_bridge_sim.physics import solver
from ved_bridge_sim.physics.bridge import Bridge
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.trains import hslm_a


def test_one_span_deck_file_equals_the_simply_supported_sweep(tmp_path, capsys):
    deck = tmp_path / 'one.yaml'
    deck.write_text('name: one span\nspans_m: [20.0]\nbending_stiffness_n_m2: 4.0e10\n'
                    'mass_per_length_kg_per_m: 15000.0\ndamping_ratio: 0.015\nmodes: 3\n')
    out = tmp_path / 'out'
    assert cli.main(['deck', '--deck', str(deck), '--train', 'A1', '--train', 'A5',
                     '--min-kmh', '150', '--max-kmh', '250', '--step-kmh', '5',
                     '--refine-step-kmh', '1', '--quiet', '--out', str(out)]) == 0
    printed = capsys.readouterr().out
    data = json.loads((out / 'deck_one_span.json').read_text())
    maximum = data['maxima'][0]
    # the same deck through the simply supported solver at the speed the command reports
    bridge = Bridge(name='one span', span_m=20.0, mass_per_length_kg_per_m=15000.0,
                    bending_stiffness_n_m2=4.0e10, damping_ratio=0.015)
    train = hslm_a(int(maximum['train'].split('A')[-1]))
    expected = solver.batch_peaks(build_modal_system(bridge, n_modes=3), [train],
                                  [maximum['speed_kmh'] / 3.6], 'numpy')
    assert maximum['peak_acceleration_m_per_s2'] == pytest.approx(
        float(expected.peak_acceleration_m_per_s2[0, 0]), rel=1e-10)
    # and no grid speed of either train beats it
    speeds = np.arange(150.0, 250.1, 5.0) / 3.6
    grid = solver.batch_peaks(build_modal_system(bridge, n_modes=3), [hslm_a(1), hslm_a(5)],
                              speeds, 'numpy')
    assert grid.peak_acceleration_m_per_s2.max() <= maximum['peak_acceleration_m_per_s2']
    assert 'with 6 modes' in printed and 'span 1 (20 m)' in printed
    with (out / 'deck_one_span.csv').open() as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 2 * speeds.size
    assert set(rows[0]) == {'train', 'speed_kmh', 'sensor_m', 'peak_acceleration_m_per_s2',
                            'time_of_peak_acceleration_s', 'peak_displacement_m',
                            'time_of_peak_displacement_s'}


def test_three_span_example_prints_every_sensor_and_span(tmp_path, capsys):
    out = tmp_path / 'out'
    assert cli.main(['deck', '--deck', 'deck_three_span.yaml', '--train', 'A8',
                     '--min-kmh', '200', '--max-kmh', '260', '--step-kmh', '10',
                     '--refine-step-kmh', '2', '--quiet', '--out', str(out)]) == 0
    printed = capsys.readouterr().out
    data = json.loads(next(out.glob('deck_*.json')).read_text())
    assert [m['sensor_m'] for m in data['maxima']] == [10.0, 32.5, 55.0]
    assert [s['span'] for s in data['spans']] == [1, 2, 3]
    assert data['convergence_modes'] == max(2 * data['n_modes'], data['n_modes'] + 2)
    for m, s in zip(data['maxima'], data['spans']):
        assert s['peak_acceleration_m_per_s2'] == m['peak_acceleration_m_per_s2']
        assert m['more_modes'] == data['convergence_modes']
        more = m['peak_acceleration_more_modes_m_per_s2']
        assert more == pytest.approx(m['peak_acceleration_m_per_s2'], rel=0.3)
        assert s['verdict'] == ('pass' if s['peak_acceleration_m_per_s2'] <= 3.5
                                else 'FAIL (acceleration)')
    assert printed.count('limit 3.5 m/s^2 (ballasted') == 3


def test_bad_deck_file_is_one_line_and_exit_2(tmp_path, capsys):
    deck = tmp_path / 'bad.yaml'
    deck.write_text('spans_m: [20.0, 25.0]\nbending_stiffness_n_m2: 4.0e10\n'
                    'mass_per_length_kg_per_m: 15000.0\nspan_count: 2\n')
    assert cli.main(['deck', '--deck', str(deck), '--train', 'A1']) == 2
    error = capsys.readouterr().err.strip()
    assert "unknown key 'span_count'" in error and error.count('\n') == 0
