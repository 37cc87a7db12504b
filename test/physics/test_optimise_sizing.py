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

"""Sizing: the smallest N_d (multiple of 4) and shear area A meeting the acceleration limit."""

import pytest

from ved_bridge_sim.physics.optimise import size_dampers
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.sweep import default_speeds_kmh, envelope
from ved_bridge_sim.physics.trains import hslm_a


def _factory(name):
    return lambda n, a: paper_scenario(name, True, 'paper', n_dampers=n,
                                       shear_area_m2=a).modal_system()


def test_bridge_2_up_to_250_kmh_is_the_paper_design_train_case():
    trains = [hslm_a('A1'), hslm_a('A2'), hslm_a('A3')]
    result = size_dampers(_factory('paper_bridge_2'), 250.0, trains=trains, speed_step_kmh=2.0,
                          area_tolerance_m2=2e-3)
    assert result.feasible and result.n_dampers == 4
    assert result.worst_train == 'HSLM-A2'
    assert result.worst_peak_acceleration_m_per_s2 <= 3.5
    # Brute check: the bracket's lower end fails. Table 8 (paper calibration): A = 0.10 gives
    # 3.62 > 3.5 and A = 0.12 gives 3.34, so A lies between.
    assert 0.10 < result.shear_area_m2 < 0.12
    speeds = default_speeds_kmh(100.0, 250.0, 2.0)
    below = envelope(_factory('paper_bridge_2')(4, result.shear_area_m2 - 2e-3), trains, speeds)
    assert below.worst('acceleration').value > 3.5


def test_infeasible_sizing_reports_every_step():
    result = size_dampers(_factory('paper_bridge_2'), 420.0, trains=[hslm_a('A1')],
                          speed_step_kmh=4.0, max_dampers=8, shear_area_range_m2=(0.01, 0.05))
    assert not result.feasible and result.n_dampers is None
    assert [s.n_dampers for s in result.steps] == [4, 8]
    assert all(s.shear_area_m2 is None for s in result.steps)


def test_progress_and_bad_inputs():
    calls = []
    size_dampers(_factory('paper_bridge_1'), 200.0, trains=[hslm_a('A1')], speed_step_kmh=5.0,
                 area_tolerance_m2=0.02, progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1][0] == calls[-1][1]
    with pytest.raises(ValueError, match='max_design_speed_kmh'):
        size_dampers(_factory('paper_bridge_1'), 50.0)
    with pytest.raises(ValueError, match='shear_area_range_m2'):
        size_dampers(_factory('paper_bridge_1'), 300.0, shear_area_range_m2=(0.2, 0.1))
    with pytest.raises(ValueError, match='max_dampers'):
        size_dampers(_factory('paper_bridge_1'), 300.0, max_dampers=2)
