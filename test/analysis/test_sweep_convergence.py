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

"""``ved-bridge sweep``: each maximum with more modes, ``--modes converged``, the cut-off."""

import csv
import json

import pytest

from ved_bridge_sim import cli
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.physics.units import kmh_to_m_per_s


def _peak(n_modes, train, speed_kmh):
    system = paper_scenario('paper_bridge_1', False, 'consistent', n_modes).solver_system()
    return passage_peaks(system, hslm_a(train), kmh_to_m_per_s(speed_kmh))


@pytest.mark.slow
def test_the_sweep_prints_and_writes_each_maximum_with_more_modes(tmp_path, capsys):
    code = cli.main(['sweep', '--bridge', 'paper_bridge_1', '--no-dampers', '--train', 'A1',
                     '--train', 'A8', '--min-kmh', '200', '--max-kmh', '300', '--step-kmh', '5',
                     '--modes', 'converged', '--convergence-tolerance', '0.005', '--quiet',
                     '--no-plots', '--out', str(tmp_path)])
    assert code == 0
    out = capsys.readouterr().out
    data = json.loads((tmp_path / 'sweep_paper_bridge_1_bare.json').read_text())
    convergence = data['mode_convergence']
    with (tmp_path / 'sweep_paper_bridge_1_bare_maxima.csv').open() as stream:
        rows = {r['train']: r for r in csv.DictReader(stream)}
    for item in convergence['maxima']:
        n1 = _peak(1, item['train'], item['speed_kmh']).peak_acceleration_m_per_s2
        n3 = _peak(3, item['train'], item['speed_kmh']).peak_acceleration_m_per_s2
        assert item['peak_acceleration_m_per_s2'] == pytest.approx(n1, rel=1e-12)
        assert item['more_modes'] == 3
        assert item['more_modes_peak_acceleration_m_per_s2'] == pytest.approx(n3, rel=1e-12)
        assert item['acceleration_change'] == pytest.approx(n3 / n1 - 1.0, rel=1e-9)
        row = rows[item['train']]
        assert float(row['more_modes_peak_acceleration_m_per_s2']) == pytest.approx(n3, rel=1e-9)
        # the printed line: the train, its maximum, the 3-mode peak and the change in %
        line = next(x for x in out.splitlines() if x.startswith(item['train'] + ' '))
        assert f'{n3:.3f}' in line and f'{100 * (n3 / n1 - 1):+.2f} %' in line
    worst = convergence['worst']
    assert worst['train'] == 'HSLM-A8'
    # --modes converged: the counts 1, 3, 5, ... until two differ by less than 0.5 %
    counts, values = [1], [_peak(1, 'HSLM-A8', worst['speed_kmh']).peak_acceleration_m_per_s2]
    while abs(values[-1] / values[-2] - 1.0) >= 0.005 if len(values) > 1 else True:
        counts.append(counts[-1] + 2)
        values.append(_peak(counts[-1], 'HSLM-A8',
                            worst['speed_kmh']).peak_acceleration_m_per_s2)
    converged = convergence['converged']
    assert converged['n_modes'] == counts[-1] and converged['mode_counts'] == counts
    assert converged['peak_acceleration_m_per_s2'][-1] == pytest.approx(values[-1], rel=1e-12)
    assert f'converged modes: {counts[-1]} (peak acceleration {values[-1]:.4f}' in out
    # the Eurocode cut-off of this deck (n0 = 3.18 Hz: 30 Hz keeps modes 1..3)
    cutoff = convergence['eurocode_cutoff']
    assert cutoff['n_modes'] == 3
    assert cutoff['peak_acceleration_m_per_s2'] == pytest.approx(
        _peak(3, 'HSLM-A8', worst['speed_kmh']).peak_acceleration_m_per_s2, rel=1e-12)
    assert 'Eurocode cut-off max(30 Hz, 1.5 n0, n3)' in out
    # the envelope itself is the 1-mode one, as before
    assert data['maxima'][0]['value'] == pytest.approx(
        convergence['maxima'][0]['peak_acceleration_m_per_s2'], rel=1e-12)


def test_converged_is_refused_where_it_would_not_stop(tmp_path, capsys):
    code = cli.main(['sweep', '--bridge', 'paper_bridge_1', '--no-dampers', '--train', 'A8',
                     '--min-kmh', '280', '--max-kmh', '290', '--step-kmh', '5',
                     '--refine-step-kmh', '1', '--modes', 'converged',
                     '--convergence-tolerance', '1e-6', '--quiet', '--no-plots',
                     '--out', str(tmp_path)])
    assert code == 2
    assert 'not converged' in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
