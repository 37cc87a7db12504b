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
The paper's Tables 3-5, 7, 8 and the numbers of its text, reproduced with stated tolerances.

Source: ved_railway_bridges_paper.md (values in ved_bridge_sim.analysis.paper, each with its
table or section). Relative errors are ours / paper - 1.
"""

import math

import pytest

from ved_bridge_sim.analysis import paper, reproduce


@pytest.fixture(scope='module')
def table_4_cells():
    return reproduce.table_4('paper')


def _cell(cells, row_start, quantity):
    matches = [c for c in cells if c.row.startswith(row_start) and c.quantity == quantity]
    assert len(matches) == 1, (row_start, quantity, [c.row for c in cells])
    return matches[0]


def test_published_values_are_self_consistent():
    # J1, J2 (Eq 12-13) recomputed from the paper's own Table 4 give its quoted percentages.
    for name in paper.BRIDGES:
        without = paper.TABLE_4[(name, False)]
        with_ = paper.TABLE_4[(name, True)]
        j1 = 1 - with_['peak_acceleration_m_per_s2'] / without['peak_acceleration_m_per_s2']
        j2 = 1 - with_['peak_displacement_m'] / without['peak_displacement_m']
        assert j1 == pytest.approx(paper.EFFICIENCY[name]['j1'].value, abs=1e-4)
        assert j2 == pytest.approx(paper.EFFICIENCY[name]['j2'].value, abs=2e-4)
    # Table 6 and Tables 7/8 repeat the Table 4 values of the design trains.
    assert paper.TABLE_6[('paper_bridge_1', True)][7] == paper.TABLE_7_8['paper_bridge_1'][4][4]
    assert paper.TABLE_6[('paper_bridge_2', True)][1] == paper.TABLE_7_8['paper_bridge_2'][4][4]


def test_table_4_under_the_paper_calibration(table_4_cells):
    # Known values: bridge 1 bare 7.538 m/s^2, 23.66 mm; calibrated 3.192 m/s^2, 12.64 mm;
    # bridge 2 bare 6.073 m/s^2, 2.005 mm; calibrated 3.337 m/s^2.
    expected = {('bridge 1, without', 'peak acceleration'): 7.538,
                ('bridge 1, without', 'peak displacement'): 23.66,
                ('bridge 1, with VEDs', 'peak acceleration'): 3.192,
                ('bridge 1, with VEDs', 'peak displacement'): 12.64,
                ('bridge 2, without', 'peak acceleration'): 6.073,
                ('bridge 2, without', 'peak displacement'): 2.005,
                ('bridge 2, with VEDs', 'peak acceleration'): 3.337}
    for (row, quantity), value in expected.items():
        assert _cell(table_4_cells, row, quantity).ours == pytest.approx(value, abs=5e-3)
    # Every cell within 2 % of the paper. The largest, bridge 2 bare (-1.6 % acceleration,
    # -1.4 % displacement), is on the bare deck, so it is not the dampers: the paper's own
    # response curve is unknown to us (time step, axle model); we solve exactly.
    for cell in table_4_cells:
        assert abs(cell.relative_error) < 0.02, cell


def test_efficiency_indicators(table_4_cells):
    # J2 of bridge 2 is a difference of close numbers (1 - 1.58 / 2.0): the -1.4 % of the bare
    # displacement becomes -0.8 points; tolerance 1 percentage point.
    for cell in reproduce.efficiency(table_4_cells):
        assert cell.ours == pytest.approx(cell.paper, abs=1.0), cell


def test_total_damping_ratio_readings():
    cells = {(c.row, c.convention): c.ours for c in reproduce.total_damping()}
    # The paper calibration imposes xi_T; the consistent reading gives 7.51 % / 8.74 %, the
    # printed one 1.33 % / 2.08 %: neither is the paper's 3.86 % / 3.89 %.
    assert cells[('bridge 1', 'paper')] == pytest.approx(3.86, abs=1e-9)
    assert cells[('bridge 2', 'paper')] == pytest.approx(3.89, abs=1e-9)
    assert cells[('bridge 1', 'consistent')] == pytest.approx(7.51, abs=0.01)
    assert cells[('bridge 2', 'consistent')] == pytest.approx(8.74, abs=0.01)
    assert cells[('bridge 1', 'printed')] == pytest.approx(1.325, abs=0.01)
    assert cells[('bridge 2', 'printed')] == pytest.approx(2.084, abs=0.01)


def test_no_reading_reproduces_the_published_xi_t():
    readings = reproduce.xi_t_readings()
    assert len(readings) == 24
    # The best of this family is still 34 % off for one bridge: the paper's xi_T cannot be
    # recovered from its Eq 5e/8-10 and data (see docs/VALIDATION.md).
    assert readings[0].worst_relative_error > 0.3
    consistent_2444 = [r for r in readings if r.label.startswith('G_C = 2.444')
                       and 'rad/s' in r.label and 'without' in r.label
                       and r.label.endswith('; 1/(m omega_b L)')]
    assert consistent_2444[0].total_damping_ratio['paper_bridge_2'] == pytest.approx(
        0.0844, abs=5e-4)


def test_table_5_is_the_modal_dashpot_of_the_published_xi_t():
    # 2 M omega_b (xi_T - xi_b) with the paper's xi_T: 429.0 and 143.8 kN s/m against its
    # 434.2 and 145 (within 1.5 %); the sum of the four dampers' own dashpots is 10x larger.
    for cell in reproduce.table_5('paper'):
        assert abs(cell.relative_error) < 0.015, cell


def test_tables_7_and_8():
    # Under the paper calibration (the same dashpot scale for every N_d, A) every cell is within
    # 2.5 %; the largest (-2.2 %, bridge 2, N_d = 4, A = 0.06) carries the -1.6 % of the bare
    # deck of Table 4.
    cells = reproduce.tables_7_8('paper')
    assert len(cells) == 24
    for cell in cells:
        assert abs(cell.relative_error) < 0.025, cell


def test_critical_speeds():
    cells = reproduce.critical_speeds()
    v1 = _cell(cells, 'bridge 1', 'v_1 = n0 D / 1')
    assert v1.ours == pytest.approx(286.48, abs=0.01)      # 20 rad/s * 25 m / (2 pi) * 3.6
    # Bridge 2: 220 km/h is the i = 4 resonance n0 D / 4 = 218.9 km/h (i = 1 would be 875 km/h);
    # the peak of the exact response is at 219.2 km/h.
    v4 = _cell(cells, 'bridge 2', 'v_4 = n0 D / 4')
    assert v4.ours == pytest.approx(218.9, abs=0.05)
    peak = _cell(cells, 'bridge 2', 'speed of the peak acceleration (0.1 km/h)')
    assert peak.ours == pytest.approx(219.2, abs=0.15)


def test_damper_stiffness_shift():
    speed, peak = reproduce.stiffness_shift('paper')
    assert speed.ours == pytest.approx(289.8, abs=0.05)
    # 3.22 against the paper's 3.29 (-2 %): the paper does not say how its dashpot was
    # calibrated in this run; we keep the Table 4 calibration.
    assert abs(peak.relative_error) < 0.03


def test_higher_modes_are_not_negligible_for_bridge_1():
    # The paper: "the higher frequencies exceed the limit of 30 Hz". Bridge 1's n3 = 28.6 Hz is
    # below 30 Hz; with modes up to the EN 1990 A2 cut-off the acceleration rises by ~5 %.
    cells = reproduce.multi_mode('paper')
    single = {(c.row, c.quantity): c.ours for c in reproduce.table_4('paper')}
    for cell in cells:
        if cell.quantity == 'peak acceleration' and cell.row.startswith('bridge 1'):
            base = single[(cell.row.rsplit(',', 1)[0], cell.quantity)]
            assert cell.ours / base - 1 == pytest.approx(0.05, abs=0.01)


def test_paper_g_c_and_damping_facts():
    moduli = reproduce.loss_moduli_pa()
    assert moduli['paper_bridge_1'] == pytest.approx(2.453e6, rel=1e-3)
    assert moduli['paper_bridge_2'] == pytest.approx(2.561e6, rel=1e-3)
    damping = reproduce.paper_lower_bound_damping()
    assert damping['paper_bridge_1'] == pytest.approx(0.01, abs=1e-4)
    assert damping['paper_bridge_2'] == pytest.approx(0.0203, abs=5e-4)


def test_cell_relative_error():
    cell = reproduce.Cell('T', 'r', 'q', 'u', 2.0, 2.1, 'paper')
    assert cell.relative_error == pytest.approx(0.05)
    assert math.isnan(reproduce.Cell('T', 'r', 'q', 'u', 0.0, 1.0, 'paper').relative_error)
    with pytest.raises(ValueError, match='convention'):
        reproduce.reproduce('fudged')
