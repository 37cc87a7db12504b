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
The summary's rule on a hand-made dataset.

The smallest passing design (N_d x A, then fewer dampers, then the lower worst peak), a design
failing at one temperature, none needed, none in the grid, an incomplete bridge; the report
files read back by csv and PNG signature.
"""

import csv
import json

from ved_bridge_sim.study.cases import RESULT_FIELDS
from ved_bridge_sim.study.runner import write_part
from ved_bridge_sim.study.study_report import (INCOMPLETE, NONE_IN_GRID, NONE_NEEDED,
                                               summarise, write_report)

DESIGNS = ['none', '4x0.1m2@a', '8x0.05m2@a', '4x0.1m2@b', '2x0.2m2@a']


def row(key, design, n, area, temperature, peak, limit=3.5):
    values = {name: None for name, _ in RESULT_FIELDS}
    values.update(key=key, design_id=design, n_dampers=n, shear_area_m2=area,
                  temperature_c=temperature, peak_acceleration_m_per_s2=peak,
                  acceleration_limit_m_per_s2=limit, critical_train='HSLM-A8',
                  critical_speed_kmh=280.0, verdict='pass' if peak <= limit else 'fail')
    return values


def bridge_rows(name, bare, designs):
    rows = [row(f'{name}-bare', 'none', 0, 0.0, float('nan'), bare)]
    for design, n, area, peaks in designs:
        rows += [row(f'{name}-{design}-{t}', design, n, area, t, p)
                 for t, p in zip((0.0, 40.0), peaks)]
    return rows


def test_the_smallest_passing_design_and_the_states(tmp_path):
    data = {
        # 4x0.1@a fails at 40 C; 8x0.05@a, 4x0.1@b and 2x0.2@a pass, all N_d x A = 0.4 m^2:
        # the fewest dampers wins, though its worst peak is the highest
        'A': bridge_rows('A', 9.0, [('4x0.1m2@a', 4, 0.1, (3.0, 3.6)),
                                    ('8x0.05m2@a', 8, 0.05, (2.0, 2.5)),
                                    ('4x0.1m2@b', 4, 0.1, (3.1, 3.3)),
                                    ('2x0.2m2@a', 2, 0.2, (3.4, 3.45))]),
        # the same without the 2-damper design: the lower worst peak decides the 4-damper tie
        'B': bridge_rows('B', 9.0, [('4x0.1m2@a', 4, 0.1, (3.0, 3.2)),
                                    ('8x0.05m2@a', 8, 0.05, (2.0, 2.5)),
                                    ('4x0.1m2@b', 4, 0.1, (3.1, 3.3)),
                                    ('2x0.2m2@a', 2, 0.2, (3.4, 3.6))]),
        'C': bridge_rows('C', 3.0, []),
        'D': bridge_rows('D', 9.0, [('4x0.1m2@a', 4, 0.1, (5.0, 6.0))]),
        'E': bridge_rows('E', 9.0, [('4x0.1m2@a', 4, 0.1, (3.0, 3.1))])[:-1],
    }
    expected_counts = {'A': 9, 'B': 9, 'C': 1, 'D': 3, 'E': 3}
    for name, rows in data.items():
        write_part(tmp_path, name, rows)
    (tmp_path / '_study.json').write_text(json.dumps({
        'study_hash': 'x', 'description': 'hand made', 'source': 'test',
        'n_cases': sum(expected_counts.values()), 'cases_per_bridge': expected_counts,
        'bridges': list(data), 'designs': DESIGNS, 'temperatures_c': [0.0, 40.0]}))
    (tmp_path / '_rejected.json').write_text(json.dumps([
        {'row': 6, 'bridge_id': 'F', 'reason': 'span_m must be finite and in [1, 500] m'}]))
    summary = summarise(tmp_path)
    found = {b.bridge_id: b for b in summary.bridges}
    assert found['A'].smallest_design == '2x0.2m2@a'
    assert found['A'].design_verdicts['4x0.1m2@a'] == 'fail'      # fails at 40 C only
    assert found['B'].smallest_design == '4x0.1m2@a'              # worst 3.2 < 3.3
    assert found['B'].smallest_design_worst_peak_m_per_s2 == 3.2
    assert found['B'].smallest_design_worst_temperature_c == 40.0
    assert found['C'].smallest_design == NONE_NEEDED
    assert found['D'].smallest_design == NONE_IN_GRID
    assert found['E'].smallest_design == INCOMPLETE and not found['E'].complete
    assert [b.bridge_id for b in summary.worst(2)] == ['A', 'B']   # 9.0 / 3.5, first found
    paths = write_report(summary, tmp_path / 'report')
    with (tmp_path / 'report' / 'summary.csv').open() as stream:
        table = {r['bridge_id']: r for r in csv.DictReader(stream)}
    assert table['E']['smallest_passing_design'] == INCOMPLETE
    assert table['E']['cases_found'] == '2' and table['E']['cases_expected'] == '3'
    assert table['A']['design:4x0.1m2@a'] == 'fail'
    text = (tmp_path / 'report' / 'summary.md').read_text()
    assert 'row 6 (F): span_m must be finite' in text
    for path in paths:
        if path.suffix == '.png':
            assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
