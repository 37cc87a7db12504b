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

"""``ved-bridge`` with HSLM-B, real trains and a track that spreads the loads, as a process."""

import csv
import json
import os
import subprocess
import sys

import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.track import LoadDistribution
from ved_bridge_sim.physics.trains import hslm_a

pytestmark = pytest.mark.processes

SHORT_DECK = """description: a 5 m slab (HSLM-B span)
bridge: {name: slab_5m, span_m: 5.0, bending_stiffness_n_m2: 1.2e9,
         mass_per_length_kg_per_m: 12000.0, damping_ratio: 0.02}
track: {load_distribution: sleepers_ballast, sleeper_spacing_m: 0.6, ballast_depth_m: 0.35}
"""


def _run(*args):
    env = dict(os.environ, MPLBACKEND='Agg')
    return subprocess.run([sys.executable, '-m', 'ved_bridge_sim.cli', *args], env=env,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_sweep_of_a_short_span_picks_hslm_b_and_spreads_the_loads(tmp_path):
    deck = tmp_path / 'slab.yaml'
    deck.write_text(SHORT_DECK)
    done = _run('sweep', '--bridge', str(deck), '--min-kmh', '200', '--max-kmh', '240',
                '--step-kmh', '5', '--no-plots', '--quiet', '--out', str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert 'spread 4:1 through 0.35 m of ballast' in done.stdout
    data = json.loads((tmp_path / 'sweep_slab_5m_bare.json').read_text())
    trains = {m['train'] for m in data['maxima']}
    assert len(trains) == 121 and all(name.startswith('HSLM-B') for name in trains)
    both = _run('sweep', '--bridge', str(deck), '--trains', 'both', '--train', 'AVE_S103',
                '--min-kmh', '200', '--max-kmh', '210', '--step-kmh', '5', '--no-plots',
                '--quiet', '--out', str(tmp_path / 'both'))
    assert both.returncode == 0, both.stderr
    assert 'HSLM-A10 ' in both.stdout and 'HSLM-B20-3.50' in both.stdout
    assert 'AVE_S103' in both.stdout


def test_sweep_options_override_the_track_and_reach_the_solver(tmp_path):
    done = _run('sweep', '--bridge', 'paper_bridge_2', '--no-dampers', '--train', 'A2',
                '--min-kmh', '220', '--max-kmh', '220', '--load-distribution',
                'sleepers_ballast', '--ballast-depth-m', '0.4', '--no-plots', '--quiet',
                '--out', str(tmp_path))
    assert done.returncode == 0, done.stderr
    data = json.loads((tmp_path / 'sweep_paper_bridge_2_bare.json').read_text())
    value = [m for m in data['maxima'] if m['quantity'] == 'acceleration'][0]['value']
    system = paper_scenario('paper_bridge_2', with_dampers=False).modal_system()
    spread = LoadDistribution('sleepers_ballast', 0.6, 0.4).apply(hslm_a('A2'))
    assert value == pytest.approx(
        passage_peaks(system, spread, 220 / 3.6).peak_acceleration_m_per_s2, rel=1e-9)
    assert value < passage_peaks(system, hslm_a('A2'), 220 / 3.6).peak_acceleration_m_per_s2


def test_passage_of_a_real_train_and_the_coverage_table(tmp_path):
    done = _run('passage', '--bridge', 'paper_bridge_1', '--train', 'AVE_S103', '--speed-kmh',
                '286', '--no-plots', '--out', str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert 'AVE_S103 at 286 km/h' in done.stdout
    table = _run('coverage', '--bridge', 'paper_bridge_2', '--no-dampers', '--min-kmh', '150',
                 '--max-kmh', '400', '--step-kmh', '2', '--out', str(tmp_path))
    assert table.returncode == 0, table.stderr
    line = [row for row in table.stdout.splitlines() if row.startswith('AVE_S103')][0]
    assert 'covered' in line
    with (tmp_path / 'coverage_paper_bridge_2.csv').open() as stream:
        rows = list(csv.DictReader(stream))
    assert [r['train'] for r in rows] == ['AVE_S103']
    assert float(rows[0]['acceleration_ratio_of_maxima']) < 1.0


@pytest.mark.parametrize('argv, message', [
    (['--ballast-depth-m', '5'], 'ballast_depth_m must be finite and in [0.05, 1.5] m, got 5'),
    (['--ballast-depth-m', '0.3'], 'track.ballast_depth_m needs load_distribution'),
    (['--load-distribution', 'sleepers_ballast'], 'track.ballast_depth_m is missing'),
    (['--train', 'Thalys'], "unknown train 'Thalys'"),
    (['--train', 'HSLM-B25-3.0'], 'HSLM-B: N must be an integer in [10, 20]'),
    (['--trains', 'hslm-c'], "invalid choice: 'hslm-c'"),
])
def test_bad_trains_and_track_options_are_one_line_and_exit_2(argv, message, tmp_path):
    done = _run('sweep', '--bridge', 'paper_bridge_2', '--min-kmh', '200', '--max-kmh', '201',
                '--no-plots', '--quiet', '--out', str(tmp_path), *argv)
    assert done.returncode == 2
    assert message in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
