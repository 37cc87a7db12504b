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


# ------------------------------------------------ envelope maxima, converged count, cut-off

def _independent_peak(scenario, n_modes, train, speed_m_per_s):
    # the solver run with that many modes directly, apart from physics/convergence.py
    from dataclasses import replace
    return passage_peaks(replace(scenario, n_modes=n_modes).solver_system(), train,
                         speed_m_per_s).peak_acceleration_m_per_s2


def test_each_maximum_is_solved_again_with_more_modes_by_the_solver_itself():
    from ved_bridge_sim.physics.convergence import maxima_convergence
    from ved_bridge_sim.physics.sweep import envelope
    scenario = paper_scenario('paper_bridge_1', False)
    trains = [hslm_a('A1'), hslm_a('A8')]
    result = envelope(scenario.solver_system(), trains, [150.0, 200.0, 250.0, 286.0], 0.5)
    checks = maxima_convergence(scenario, {t.name: t for t in trains}, result.maxima)
    assert [c.train for c in checks] == ['HSLM-A1', 'HSLM-A8']
    for check, train in zip(checks, trains):
        top = result.maximum(train.name)
        assert check.speed_kmh == top.speed_kmh
        speed = kmh_to_m_per_s(top.speed_kmh)
        # with N modes: the envelope's own maximum; with 3: the solver with 3 modes
        assert check.convergence.peaks.peak_acceleration_m_per_s2 == pytest.approx(
            top.value, rel=1e-12)
        more = _independent_peak(scenario, 3, train, speed)
        assert check.as_dict()['more_modes_peak_acceleration_m_per_s2'] == more
        assert check.as_dict()['acceleration_change'] == pytest.approx(
            more / top.value - 1.0, rel=1e-12)


@pytest.mark.parametrize('tolerance', [0.02, 0.005, 0.001])
def test_the_converged_count_is_the_first_whose_change_is_below_the_tolerance(tolerance):
    from ved_bridge_sim.physics.convergence import converged_modes
    scenario = paper_scenario('paper_bridge_1', False)
    train, speed = hslm_a('A8'), kmh_to_m_per_s(150.0)
    result = converged_modes(scenario, train, speed, tolerance)
    # the loop written here: 1, 3, 5, ... until |a(n) / a(n - 2) - 1| < tolerance
    counts, values = [1], [_independent_peak(scenario, 1, train, speed)]
    while True:
        counts.append(counts[-1] + 2)
        values.append(_independent_peak(scenario, counts[-1], train, speed))
        if abs(values[-1] / values[-2] - 1.0) < tolerance:
            break
    assert result.n_modes == counts[-1]
    assert list(result.mode_counts) == counts
    assert result.peak == pytest.approx(values[-1], rel=1e-14)
    assert abs(result.change) < tolerance


def test_a_count_not_converged_at_the_bound_is_refused():
    from ved_bridge_sim.physics.convergence import converged_modes
    with pytest.raises(ValueError, match='not converged'):
        converged_modes(paper_scenario('paper_bridge_1', False, n_modes=27), hslm_a('A8'),
                        kmh_to_m_per_s(150.0), 1e-6)
    with pytest.raises(ValueError, match='convergence tolerance'):
        converged_modes(paper_scenario('paper_bridge_1', False), hslm_a('A8'), 40.0, 0.0)


def test_the_eurocode_cutoff_keeps_every_mode_up_to_its_frequency():
    from ved_bridge_sim.physics.convergence import eurocode_cutoff_peaks
    scenario = paper_scenario('paper_bridge_1', False)
    bridge = scenario.bridge
    train, speed = hslm_a('A8'), kmh_to_m_per_s(200.0)
    cutoff = eurocode_cutoff_peaks(scenario, train, speed)
    # EN 1990 A2.4.4.2.1(4)P: max(30 Hz, 1.5 n0, n3); n_i = i^2 n0 on a simply supported span
    n0 = bridge.natural_frequency_hz(1)
    limit = max(30.0, 1.5 * n0, 9.0 * n0)
    count = max(i for i in range(1, 31) if i * i * n0 <= limit * (1 + 1e-12))
    assert cutoff.cutoff_modes == count and cutoff.cutoff_frequency_hz == pytest.approx(limit)
    assert cutoff.cutoff_peaks.peak_acceleration_m_per_s2 == _independent_peak(
        scenario, count, train, speed)
    assert eurocode_cutoff_peaks(paper_scenario('paper_bridge_1', False, n_modes=count),
                                 train, speed) is None
