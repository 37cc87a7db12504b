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

"""The predicted compliance between envelopes at grid nodes against the envelope itself."""

import numpy as np
import pytest

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.trains import hslm_a_trains
from ved_bridge_sim.twin.compliance_grid import ComplianceGrid, DAMPING_STEP, PEAK_TOLERANCE
from ved_bridge_sim.twin.health import predicted_compliance, updated_scenario


def _grid(scenario, one_mode=True):
    """Return the twin's grid: nodes in xi_T at the design n0 (one mode), or in (xi_T, n0)."""
    reference = scenario.modal_system().first_frequency_hz if one_mode else None
    return ComplianceGrid(lambda xi, n0: updated_scenario(scenario, xi, n0).modal_system(),
                          reference_frequency_hz=reference)


@pytest.mark.slow
@pytest.mark.parametrize('one_mode', [True, False])
@pytest.mark.parametrize('config, seed', [('bridge_1_veds.yaml', 1), ('bridge_2_veds.yaml', 2)])
def test_the_interpolated_compliance_is_the_envelopes_within_its_tolerance(
        config, seed, one_mode):
    scenario = load_scenario(resolve_config_file(config))
    design = scenario.modal_system()
    assert design.n_modes == 1
    grid = _grid(scenario, one_mode)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        # an estimate anywhere from half the design xi_T (dampers failing) to above it
        xi = design.total_damping_ratio * rng.uniform(0.5, 1.1)
        n0 = design.first_frequency_hz * rng.uniform(0.97, 1.03)
        direct_peaks = grid._peaks(updated_scenario(scenario, xi, n0).modal_system())
        worst = direct_peaks.max()
        got = grid.interpolated_peaks(xi, n0)
        assert np.max(np.abs(got - direct_peaks)) <= PEAK_TOLERANCE * worst
        reused, direct = grid.compliance(xi, n0), predicted_compliance(scenario, xi, n0)
        # the same verdict: every train's first speed above the limit, exactly
        assert reused.exceeding == direct.exceeding
        assert reused.limit_m_per_s2 == direct.limit_m_per_s2
        assert reused.worst_peak_m_per_s2 == pytest.approx(direct.worst_peak_m_per_s2,
                                                           rel=PEAK_TOLERANCE)
        # the worst train and speed: the direct's, or one whose direct peak ties it within the
        # tolerance
        k = [t.name for t in grid.trains].index(reused.worst_train)
        j = int(np.flatnonzero(grid.speeds_kmh == reused.worst_speed_kmh)[0])
        assert direct_peaks[k, j] >= worst * (1.0 - 2.0 * PEAK_TOLERANCE)
        # a second estimate between the same nodes: no envelope run
        before = grid.envelopes_run
        grid.compliance(xi * (1.0 + 1e-6), n0 * (1.0 + 1e-7))
        assert grid.envelopes_run == before


@pytest.mark.slow
def test_the_cases_near_the_limit_are_computed_exactly():
    scenario = load_scenario(resolve_config_file('bridge_1_veds.yaml'))
    design = scenario.modal_system()
    xi, n0 = 0.8 * design.total_damping_ratio, design.first_frequency_hz
    grid = _grid(scenario)
    peaks = grid.interpolated_peaks(xi, n0)
    assert grid.envelopes_run == 2                      # the two xi_T nodes around it
    # a limit at one interpolated peak: the interpolation could put it on either side
    grid.limit_m_per_s2 = float(peaks[3, 150])
    result = grid.compliance(xi, n0)
    assert grid.direct_runs == 1 and 1 <= grid.direct_cases < peaks.size // 10
    assert grid.envelopes_run == 2                      # no whole envelope for it
    direct_peaks = grid._peaks(updated_scenario(scenario, xi, n0).modal_system())
    expected = [(t.name, float(grid.speeds_kmh[np.flatnonzero(row > grid.limit_m_per_s2)[0]]))
                for t, row in zip(grid.trains, direct_peaks) if np.any(row > grid.limit_m_per_s2)]
    assert list(result.exceeding) == expected
    assert result.worst_peak_m_per_s2 == pytest.approx(float(direct_peaks.max()),
                                                       rel=PEAK_TOLERANCE)


def test_a_bad_step_or_estimate_is_refused():
    with pytest.raises(ValueError, match='damping_step must be in'):
        ComplianceGrid(lambda xi, n0: None, damping_step=0.0)
    with pytest.raises(ValueError, match='need a positive xi_T and n0'):
        ComplianceGrid(lambda xi, n0: None).interpolated_peaks(-0.01, 3.0)


@pytest.mark.parametrize('one_mode', [True, False])
def test_nodes_not_kept_give_the_direct_envelope_and_the_prefetch_computes_them_once(one_mode):
    scenario = load_scenario(resolve_config_file('bridge_1_veds.yaml'))
    design = scenario.modal_system()
    trains, speeds = hslm_a_trains()[:2], np.arange(200.0, 300.0, 2.5)

    def grid():
        reference = design.first_frequency_hz if one_mode else None
        return ComplianceGrid(lambda xi, n0: updated_scenario(scenario, xi, n0).modal_system(),
                              trains=trains, speeds_kmh=speeds, reference_frequency_hz=reference)

    twin_grid = grid()
    xi, n0 = design.total_damping_ratio * 0.9, design.first_frequency_hz * 1.01
    # no node kept (a first passage, a damper failed since the last): the direct envelope at
    # the estimate, one envelope on the compliance's speeds, no node computed
    got = twin_grid.compliance(xi, n0)
    direct = predicted_compliance(scenario, xi, n0, speeds, trains)
    assert twin_grid.direct_envelopes == twin_grid.envelopes_run == 1
    assert not twin_grid._nodes
    assert got.exceeding == direct.exceeding
    assert (got.worst_train, got.worst_speed_kmh) == (direct.worst_train, direct.worst_speed_kmh)
    assert got.worst_peak_m_per_s2 == direct.worst_peak_m_per_s2
    # between passages: the estimate's bracket first, then its neighbours, each node once
    per_xi = 1 if one_mode else 2
    counts = [twin_grid.prefetch(xi, n0) for _ in range(4 * per_xi + 2)]
    assert counts == [1] * (4 * per_xi) + [0, 0]
    assert twin_grid.envelopes_run == 1 + sum(counts)
    u = np.log(xi) / np.log1p(DAMPING_STEP)
    i = int(np.floor(u))
    added = [node[0] for node in twin_grid._nodes]
    assert set(added[:2 * per_xi]) == {i, i + 1}                       # the bracket first
    assert added[2 * per_xi] == (i - 1 if u - i < 0.5 else i + 2)      # the nearer side next
    assert set(added[2 * per_xi:]) == {i - 1, i + 2}
    # the next passage's estimate, the same or a node step lower or higher: read from kept
    # nodes only, the peaks of a grid that computed its nodes when they were asked for
    before = twin_grid.envelopes_run
    again = twin_grid.compliance(xi, n0)
    assert twin_grid.envelopes_run == before and twin_grid.direct_envelopes == 1
    assert again.exceeding == direct.exceeding
    for factor in (1.0 / (1.0 + DAMPING_STEP), 1.0 + DAMPING_STEP):
        got = twin_grid.interpolated_peaks(xi * factor, n0)
        assert twin_grid.envelopes_run == before
        assert np.array_equal(got, grid().interpolated_peaks(xi * factor, n0))
