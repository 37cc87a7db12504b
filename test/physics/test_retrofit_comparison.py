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

"""The three retrofit families on one deck: the rows follow from their own envelopes."""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics.bridge import PAPER_BRIDGE_1
from ved_bridge_sim.physics.outputs import output_history
from ved_bridge_sim.physics.retrofit_comparison import (compare_retrofits, FAMILIES,
                                                        ved_device_rows)
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.trains import hslm_a

TRAINS = [hslm_a('HSLM-A1'), hslm_a('HSLM-A8')]
SPEEDS = np.arange(240.0, 341.0, 2.0)


@pytest.fixture(scope='module')
def comparison():
    return compare_retrofits('paper_bridge_1', trains=TRAINS, speeds_kmh=SPEEDS,
                             refine_step_kmh=None)


def test_one_row_per_family_with_its_devices(comparison):
    assert tuple(r.family for r in comparison.rows) == FAMILIES
    tmd = comparison.row('TMD')
    assert tmd.added_mass_kg == pytest.approx(0.02 * PAPER_BRIDGE_1.modal_mass_kg, rel=1e-14)
    assert comparison.row('VED').n_devices == 4 and comparison.row('fluid').n_devices == 4
    for row in comparison.rows:
        assert row.cost_proxy_j == pytest.approx(
            row.n_devices * row.peak_device_force_n * row.peak_device_stroke_m, rel=1e-14)
        assert (row.peak_device_force_n > 0.0) == (row.family != 'none')
    assert comparison.row('none').peak_acceleration_m_per_s2 > \
        2.0 * comparison.row('VED').peak_acceleration_m_per_s2
    assert len(comparison.table_lines()) == 1 + len(FAMILIES)


def test_the_highest_compliant_speed_is_read_off_the_envelope(comparison):
    limit = comparison.acceleration_limit_m_per_s2
    for row in comparison.rows:
        curve = comparison.envelope_acceleration_m_per_s2[row.family]
        assert curve.max() == pytest.approx(row.peak_acceleration_m_per_s2, rel=1e-14)
        if math.isnan(row.highest_compliant_speed_kmh):
            assert curve[0] > limit
            continue
        upto = SPEEDS <= row.highest_compliant_speed_kmh
        assert np.all(curve[upto] <= limit)
        if row.highest_compliant_speed_kmh < SPEEDS[-1]:
            assert curve[np.flatnonzero(~upto)[0]] > limit


def test_ved_forces_are_k_e_plus_c_e_dot_of_eq_5d_elongations():
    system = paper_scenario('paper_bridge_1', True, 'paper',
                            include_damper_stiffness=True).modal_system()
    strokes, forces = ved_device_rows(system)
    retrofit = system.retrofit
    x, theta, e, span = 2.4, 1.05, retrofit.eccentricity_m, PAPER_BRIDGE_1.span_m
    phi = math.pi * e / span * math.cos(theta) * math.cos(math.pi * x / span) + \
        math.sin(theta) * math.sin(math.pi * x / span)                       # Eq 5d
    k_d = retrofit.material.storage_modulus_pa * retrofit.shear_area_m2 / \
        retrofit.shear_thickness_m                                           # Eq 5e
    c_d = (system.damping_n_s_per_m[0, 0] - PAPER_BRIDGE_1.modal_damping_n_s_per_m(1)) / (
        4 * phi**2)
    assert np.abs(strokes[:, 0]) == pytest.approx(np.full(4, phi), rel=1e-13)
    np.testing.assert_allclose(np.abs(forces), np.tile([k_d * phi, c_d * phi], (4, 1)),
                               rtol=1e-12)
    train, speed = hslm_a('HSLM-A8'), 286.5 / 3.6
    times = np.linspace(0.0, 6.0, 601)
    _, e_j, e_dot = output_history(system, strokes[0], train, speed, times)
    _, f_j, _ = output_history(system, forces[0], train, speed, times)
    np.testing.assert_allclose(f_j, k_d * e_j + c_d * e_dot,
                               atol=1e-9 * np.abs(f_j).max())


def test_the_optimised_tmd_row_does_not_lose_to_den_hartog():
    result = compare_retrofits('paper_bridge_1', trains=TRAINS, speeds_kmh=SPEEDS,
                               refine_step_kmh=None, optimise_tmd=True)
    tuned, den_hartog = result.row('TMD-opt'), result.row('TMD')
    assert tuned.peak_acceleration_m_per_s2 <= den_hartog.peak_acceleration_m_per_s2
    assert tuned.added_mass_kg == den_hartog.added_mass_kg
    assert 'optimised' in tuned.description
