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

"""``ved-bridge identify`` on emulated CSV files, read back with the standard csv module."""

import csv
from dataclasses import replace
import subprocess
import sys

import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS, emulate_campaign, SensorModel
from ved_bridge_sim.twin.measured_csv import read_measured_csv, write_measured_csv


def _run(*args):
    return subprocess.run([sys.executable, '-m', 'ved_bridge_sim.cli', 'identify', *args],
                          capture_output=True, text=True, timeout=300)


@pytest.fixture(scope='module')
def campaign(tmp_path_factory):
    folder = tmp_path_factory.mktemp('identify')
    scenario = paper_scenario('paper_bridge_2', True, 'consistent', 1, True)
    passages = emulate_campaign(
        scenario, [hslm_a('A8'), hslm_a('A5'), hslm_a('A8'), hslm_a('A2')],
        [300 / 3.6, 250 / 3.6, 280 / 3.6, 320 / 3.6], [1.0, 1.0, 0.7, 0.7],
        SensorModel(500.0, 0.02, clock_offset_s=0.01, dropout_fraction=0.01), seed=5)
    # passage 2: detector D2 dead
    passages[1] = replace(passages[1], pulses_s=(passages[1].pulses_s[0], np.array([])))
    path = write_measured_csv(folder / 'measured.csv', DEFAULT_DETECTORS, passages)
    out = folder / 'out'
    result = _run(str(path), '--bridge', 'paper_bridge_2', '--out', str(out))
    return passages, path, out, result


@pytest.mark.processes
@pytest.mark.slow
def test_round_trip_of_the_format(campaign):
    passages, path, _, _ = campaign
    data = read_measured_csv(path)
    assert [d.name for d in data.detectors] == ['D1', 'D2']
    expected = np.concatenate([p.acceleration_m_per_s2 for p in passages])
    # written with 6 significant digits, z up; read back positive downwards
    np.testing.assert_allclose(data.acceleration_m_per_s2, expected, rtol=1e-5, atol=1e-9)
    assert data.pulses_s[0].size == sum(p.pulses_s[0].size for p in passages)
    assert data.truth[3] == pytest.approx((passages[2].first_frequency_hz,
                                           passages[2].total_damping_ratio), rel=1e-7)


@pytest.mark.processes
@pytest.mark.slow
def test_a_row_per_passage_with_the_truth_inside_the_interval(campaign):
    passages, _, out, result = campaign
    assert result.returncode == 0, result.stderr
    with (out / 'identify_measured.csv').open(newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert [int(r['passage']) for r in rows] == [1, 2, 3, 4]
    assert rows[1]['train_status'] == 'failed' and rows[1]['fit_status'] == 'not identified'
    assert 'detector D2 dead' in rows[1]['reasons']
    for row, passage in zip(rows, passages):
        if row['train_status'] == 'failed':
            continue
        assert row['train'] == passage.train.name
        assert float(row['speed_kmh']) == pytest.approx(passage.speed_m_per_s * 3.6, rel=1e-3)
        for value, sigma, truth in (('n0_hz', 'n0_sigma_hz', passage.first_frequency_hz),
                                    ('xi_total', 'xi_total_sigma', passage.total_damping_ratio)):
            assert abs(float(row[value]) - truth) < 4.0 * float(row[sigma]), (row, truth)
        assert float(row['truth_xi_total']) == pytest.approx(passage.total_damping_ratio)
        # the clock offset (10 ms) measured by the prediction
        assert float(row['timing_offset_s']) == pytest.approx(0.01, abs=3e-3)
    # passages 3 and 4 lost 30 % of the damper area: not OK any more
    assert rows[0]['health'] == 'OK' and rows[-1]['health'] in ('WARN', 'ERROR')
    assert 'at the identified damping' in result.stdout
    png = (out / 'identify_measured_trend.png').read_bytes()
    assert png[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.processes
def test_bad_file_is_one_line(tmp_path):
    bad = tmp_path / 'bad.csv'
    bad.write_text('# ved-bridge measured v1\n# detector,D1,-150\n# detector,D2,-50\n'
                   'time_s,source,value\n1.0,acc,0.1\n1.1,D3,1\n')
    result = _run(str(bad), '--out', str(tmp_path / 'o'))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert 'bad.csv:6: source must be' in lines[0] and "'D3'" in lines[0]
    bad.write_text('# ved-bridge measured v1\n# detector,D1,-150\n# detector,D2,-50\n'
                   'time_s,source,value\nnan,acc,0.1\n')
    result = _run(str(bad), '--out', str(tmp_path / 'o'))
    assert result.returncode == 2 and 'time_s must be finite' in result.stderr


def test_the_example_file_is_what_the_emulator_writes(tmp_path):
    from ved_bridge_sim.config_files import resolve_config_file
    from ved_bridge_sim.twin import emulator

    fresh = tmp_path / 'example.csv'
    assert emulator.main([str(fresh)]) == 0
    shipped = resolve_config_file('measured_example.csv', 'measured CSV')
    assert fresh.read_text() == shipped.read_text()


@pytest.mark.processes
@pytest.mark.slow
def test_library_demo_twin_goes_warn_then_error_and_the_critical_speed_falls(tmp_path):
    result = subprocess.run(
        [sys.executable, '-m', 'ved_bridge_sim.cli', 'demo', '--twin', '--no-ros', '--passages',
         '8', '--final-area', '0.4', '-o', str(tmp_path)], capture_output=True, text=True,
        timeout=300)
    assert result.returncode == 0, result.stderr
    rows = [line.split() for line in result.stdout.splitlines()
            if line[:3].strip().isdigit()]
    assert len(rows) == 8
    levels = [r[9] if r[5] == '+-' else r[8] for r in rows]
    assert levels[0] == 'OK' and 'ERROR' in levels
    assert 'WARN' in levels and levels.index('WARN') < levels.index('ERROR')
    speeds = [float(line.rsplit('above ', 1)[1].split()[0]) for line in
              result.stdout.splitlines() if line[:3].strip().isdigit() and 'above' in line]
    assert speeds[-1] < speeds[0]
    data = read_measured_csv(tmp_path / 'twin_demo_measured.csv')
    # truth: area 100 -> 40 %, the added damping falls with it
    assert data.truth[8][1] < data.truth[1][1]
    assert (tmp_path / 'twin_demo_trend.png').read_bytes()[:4] == b'\x89PNG'
