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

"""Each retrofit family's critical passage with more modes (physics/retrofit_comparison.py)."""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics.fluid_dampers import add_fluid_dampers, symmetric_fluid_dampers
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.retrofit_comparison import compare_retrofits
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.tmd import build_tmd_system, TunedMassDamper
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.physics.units import kmh_to_m_per_s


@pytest.mark.slow
def test_each_family_row_holds_its_critical_passage_solved_with_three_modes():
    trains = [hslm_a('A9'), hslm_a('A10')]
    result = compare_retrofits('paper_bridge_1', trains=trains,
                               speeds_kmh=np.arange(290.0, 331.0, 1.0), refine_step_kmh=0.2)
    bridge = paper_scenario('paper_bridge_1', False).bridge
    # the families built here on 3 modes: the deck, the paper's VEDs, a Den Hartog TMD of
    # mu = 0.02 at mid-span, 4 fluid dampers of 2 MN s/m on the VEDs' Table 3 mounts
    bare = build_modal_system(bridge, None, None, 3)
    systems = {'none': bare,
               'VED': paper_scenario('paper_bridge_1', True, 'paper', n_modes=3).modal_system(),
               'TMD': build_tmd_system(bare, TunedMassDamper(15.0, mass_ratio=0.02)),
               'fluid': add_fluid_dampers(bare, symmetric_fluid_dampers(2.0e6, 4, 2.4, 1.05,
                                                                        1.5, 30.0))}
    for family, system in systems.items():
        row = result.row(family)
        train = next(t for t in trains if t.name == row.critical_train)
        expected = passage_peaks(system, train, kmh_to_m_per_s(row.critical_speed_kmh))
        assert row.more_modes == 3
        assert row.more_modes_peak_acceleration_m_per_s2 == pytest.approx(
            expected.peak_acceleration_m_per_s2, rel=1e-12)
        assert row.mode_convergence_acceleration_change == pytest.approx(
            expected.peak_acceleration_m_per_s2 / row.peak_acceleration_m_per_s2 - 1, rel=1e-9)
    line = next(x for x in result.table_lines() if x.startswith('TMD '))
    change = result.row('TMD').mode_convergence_acceleration_change
    assert f'({100 * change:+.1f} %)' in line


@pytest.mark.slow
def test_at_the_bound_of_the_modes_nothing_is_added():
    result = compare_retrofits('paper_bridge_2', n_modes=30, trains=[hslm_a('A2')],
                               speeds_kmh=[219.0, 220.0], refine_step_kmh=None)
    for row in result.rows:
        assert row.more_modes == 30 and math.isnan(row.more_modes_peak_acceleration_m_per_s2)
    assert all(line.endswith('n/a') for line in result.table_lines()[1:])
