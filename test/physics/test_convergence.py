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

"""The mode convergence of a passage's peaks (physics/convergence.py)."""

import math

import pytest

from ved_bridge_sim.physics.convergence import mode_convergence
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.physics.units import kmh_to_m_per_s


@pytest.mark.parametrize('n_modes, more', [(1, 3), (3, 6), (20, 30), (30, 30)])
def test_more_modes_are_twice_and_at_least_two_more_within_the_bound(n_modes, more):
    scenario = paper_scenario('paper_bridge_2', False, n_modes=n_modes)
    result = mode_convergence(scenario, hslm_a('A2'), kmh_to_m_per_s(219.2))
    assert (result.n_modes, result.more_modes) == (n_modes, more)
    if more == n_modes:
        assert math.isnan(result.acceleration_change)
        assert 'not checked' in result.summary()


def test_the_more_modes_peaks_are_the_passage_solved_with_them_apart():
    train, speed = hslm_a('A8'), kmh_to_m_per_s(200.0)
    result = mode_convergence(paper_scenario('paper_bridge_1', True, 'paper'), train, speed)
    alone = paper_scenario('paper_bridge_1', True, 'paper', n_modes=3)
    expected = passage_peaks(alone.solver_system(), train, speed)
    assert result.more_peaks == expected
    assert result.acceleration_change == pytest.approx(
        expected.peak_acceleration_m_per_s2 / result.peaks.peak_acceleration_m_per_s2 - 1.0,
        rel=1e-14)


def test_an_even_mode_does_not_move_the_mid_span_so_one_mode_is_checked_against_three():
    # phi_2(L / 2) = sin(pi) = 0: the mid-span response with 2 modes is the 1-mode one
    train, speed = hslm_a('A8'), kmh_to_m_per_s(286.5)
    one = passage_peaks(paper_scenario('paper_bridge_1', False, n_modes=1).solver_system(),
                        train, speed)
    two = passage_peaks(paper_scenario('paper_bridge_1', False, n_modes=2).solver_system(),
                        train, speed)
    assert two.peak_acceleration_m_per_s2 == pytest.approx(one.peak_acceleration_m_per_s2,
                                                           rel=1e-9)
    result = mode_convergence(paper_scenario('paper_bridge_1', False, n_modes=1), train, speed)
    assert result.more_modes == 3 and abs(result.acceleration_change) > 1e-3
