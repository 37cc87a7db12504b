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

"""Damper layout optimisation (paper Fig 3, Table 3, Eq 5d/10) against a brute grid."""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics.bridge import bridge_preset
from ved_bridge_sim.physics.optimise import (best_inclination_rad, damping_map,
                                             total_damping_ratio)
from ved_bridge_sim.physics.scenario import paper_linearisation, paper_retrofit

# Table 3: (x [m], theta [rad]).
TABLE_3 = {'paper_bridge_1': (2.4, 1.05), 'paper_bridge_2': (0.776, 1.13)}


@pytest.fixture(scope='module', params=sorted(TABLE_3))
def case(request):
    name = request.param
    bridge = bridge_preset(name)
    retrofit = paper_retrofit(name)
    lin = paper_linearisation(name, 'paper')
    return name, bridge, retrofit, lin, damping_map(bridge, retrofit, lin, n_positions=26,
                                                    n_inclinations=21)


def test_optimiser_beats_a_fine_brute_grid(case):
    _, bridge, retrofit, lin, result = case
    xs = np.linspace(0.0, 2.5, 251)
    thetas = np.linspace(math.pi / 4, math.pi / 2, 157)
    # Eq 10 is proportional to phi_1^2 (Eq 5d), so a brute grid of phi_1^2 locates the maximum;
    # its value is read through the model at the best node.
    a = math.pi * retrofit.eccentricity_m / bridge.span_m
    k = math.pi * xs[None, :] / bridge.span_m
    phi2 = (a * np.cos(thetas[:, None]) * np.cos(k) + np.sin(thetas[:, None]) * np.sin(k)) ** 2
    q, j = np.unravel_index(np.argmax(phi2), phi2.shape)
    brute = total_damping_ratio(bridge, retrofit, xs[j], thetas[q], lin)
    assert result.optimum_total_damping_ratio >= brute - 1e-12
    assert result.optimum_total_damping_ratio >= result.grid_best_total_damping_ratio
    assert result.optimum_position_m == pytest.approx(xs[j], abs=0.011)
    assert result.optimum_inclination_rad == pytest.approx(thetas[q], abs=0.011)


def test_optimum_matches_the_closed_form_of_eq_5d(case):
    _, bridge, retrofit, _, result = case
    # phi_1^2 grows with x up to mid-span, so the optimum is on the boundary x = 2.5 m, with
    # tan(theta*) = tan(pi x / L) / (pi e / L).
    assert result.optimum_position_m == pytest.approx(2.5, abs=1e-9)
    assert result.optimum_inclination_rad == pytest.approx(
        best_inclination_rad(2.5, retrofit.eccentricity_m, bridge.span_m), abs=1e-5)


def test_paper_table_3_is_the_optimum_of_x_up_to_0_08_l(case):
    # The paper's x is 0.08 L for both bridges (2.4 / 30, 0.776 / 9.7), not the optimum over
    # its stated x in [0, 2.5] m: its search evidently stopped at x/L = 0.08. At that x its
    # theta is within 0.03 rad of the closed-form optimum (1.022 and 1.145 rad), where the map is
    # flat: xi_T differs by less than 0.1 % of itself.
    name, bridge, retrofit, lin, _ = case
    x_paper, theta_paper = TABLE_3[name]
    assert x_paper / bridge.span_m == pytest.approx(0.08, abs=1e-4)
    capped = damping_map(bridge, retrofit, lin, position_max_m=x_paper, n_positions=11,
                         n_inclinations=11)
    assert capped.optimum_position_m == pytest.approx(x_paper, abs=1e-9)
    assert capped.optimum_inclination_rad == pytest.approx(theta_paper, abs=0.03)
    at_paper = total_damping_ratio(bridge, retrofit, x_paper, theta_paper, lin)
    assert at_paper == pytest.approx(capped.optimum_total_damping_ratio, rel=1e-3)


def test_the_optimum_does_not_depend_on_the_convention():
    bridge = bridge_preset('paper_bridge_1')
    retrofit = paper_retrofit('paper_bridge_1')
    a = damping_map(bridge, retrofit, paper_linearisation('paper_bridge_1', 'consistent'),
                    n_positions=6, n_inclinations=6)
    b = damping_map(bridge, retrofit, paper_linearisation('paper_bridge_1', 'printed'),
                    n_positions=6, n_inclinations=6)
    assert a.optimum_inclination_rad == pytest.approx(b.optimum_inclination_rad, abs=1e-5)
    assert a.optimum_total_damping_ratio > b.optimum_total_damping_ratio


def test_bad_inputs_raise():
    bridge = bridge_preset('paper_bridge_2')
    retrofit = paper_retrofit('paper_bridge_2')
    with pytest.raises(ValueError, match='position_max_m'):
        damping_map(bridge, retrofit, position_max_m=6.0)
    with pytest.raises(ValueError, match='inclination_rad'):
        total_damping_ratio(bridge, retrofit, 1.0, 0.5)
    with pytest.raises(ValueError, match='n_dampers'):
        total_damping_ratio(bridge, retrofit, 1.0, 1.0, n_dampers=6)
