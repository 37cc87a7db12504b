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

"""``ved-bridge optimise --compare-retrofits`` as a user runs it: the table, the CSV, the plot."""

import csv
import os
import subprocess
import sys

import pytest

from ved_bridge_sim.physics.retrofit_comparison import compare_retrofits

pytestmark = [pytest.mark.processes, pytest.mark.slow]


def test_the_retrofit_families_are_compared_in_one_table(tmp_path):
    env = dict(os.environ, MPLBACKEND='Agg')
    done = subprocess.run([sys.executable, '-m', 'ved_bridge_sim.cli', 'optimise', '--bridge',
                           'paper_bridge_1', '--compare-retrofits', '--out', str(tmp_path)],
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert [line.split()[0] for line in lines[2:]] == ['none', 'VED', 'TMD', 'fluid']
    with open(tmp_path / 'retrofits_paper_bridge_1.csv', newline='') as handle:
        rows = {row['family']: row for row in csv.DictReader(handle)}
    # the library's comparison computed here, apart from the CLI (the CSV has 10 digits)
    expected = compare_retrofits('paper_bridge_1', 'paper')
    for row in expected.rows:
        got = rows[row.family]
        assert float(got['peak_acceleration_m_per_s2']) == pytest.approx(
            row.peak_acceleration_m_per_s2, rel=1e-9)
        assert float(got['added_mass_kg']) == pytest.approx(row.added_mass_kg)
    # the bare deck exceeds 3.5 m/s^2 at resonance, every retrofit lowers its peak
    bare = float(rows['none']['peak_acceleration_m_per_s2'])
    assert bare > 3.5
    retrofits = ('VED', 'TMD', 'fluid')
    assert all(float(rows[f]['peak_acceleration_m_per_s2']) < bare for f in retrofits)
    assert float(rows['TMD']['added_mass_kg']) > 0.0 == float(rows['VED']['added_mass_kg'])
    assert (tmp_path / 'retrofits_paper_bridge_1.png').stat().st_size > 10_000


def test_a_scenario_file_is_refused_with_the_reason(tmp_path):
    done = subprocess.run([sys.executable, '-m', 'ved_bridge_sim.cli', 'optimise', '--bridge',
                           'bridge_1_veds.yaml', '--compare-retrofits', '--out', str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert '--compare-retrofits compares on a paper preset' in done.stderr
