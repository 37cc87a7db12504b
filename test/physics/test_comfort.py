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

"""Passenger comfort (EN 1990 A2.4.4.3) against Table A2.9 and the Figure A2.3 reading."""

import math

import pytest

from ved_bridge_sim.physics.comfort import (comfort_level, deflection_comfort,
                                            figure_a2_3_span_to_deflection)
from ved_bridge_sim.physics.scenario import scenario_from_mapping


@pytest.mark.parametrize('acceleration, level', [
    (0.0, 'very_good'), (1.0, 'very_good'), (1.0001, 'good'), (1.3, 'good'),
    (1.31, 'acceptable'), (2.0, 'acceptable'), (2.01, 'not_acceptable'),
    (math.nan, 'not_computed')])
def test_table_a2_9_levels(acceleration, level):
    # EN 1990 A2.4.4.3.1 Table A2.9: b_v 1.0 very good, 1.3 good, 2.0 acceptable [m/s^2]
    assert comfort_level(acceleration) == level


@pytest.mark.parametrize('span_m, speed_kmh, expected', [
    # the source's polyline nodes (bacadra ecode.dz_comfort)
    (10.0, 120.0, 800.0), (22.0, 120.0, 900.0), (35.0, 120.0, 600.0),
    (29.0, 160.0, 1200.0), (37.0, 200.0, 1550.0), (40.0, 220.0, 1700.0),
    (102.0, 220.0, 600.0),
    # linear between nodes: 120 km/h at 28.5 m, halfway from 900 (22 m) to 600 (35 m)
    (28.5, 120.0, 750.0),
    # linear in speed: 14 m, 1000 at 200 km/h and 1200 at 220 km/h -> 1100 at 210 km/h
    (14.0, 210.0, 1100.0),
    # below 120 km/h the 120 km/h curve
    (10.0, 80.0, 800.0),
])
def test_figure_a2_3_reading(span_m, speed_kmh, expected):
    assert figure_a2_3_span_to_deflection(span_m, speed_kmh) == pytest.approx(expected, rel=1e-12)


def test_figure_not_available_beyond_its_reading():
    assert figure_a2_3_span_to_deflection(30.0, 286.5) is None
    assert figure_a2_3_span_to_deflection(130.0, 160.0) is None
    check = deflection_comfort(30.0, 286.5, 0.02)
    assert not check.available and check.passes is None
    assert check.verdict() == 'n/a (Figure A2.3 not read above 220 km/h)'


def test_deflection_limit_of_bridge_2_at_its_resonance():
    # 9.7 m at 219.2 km/h: Figure 1000 (200 km/h) .. 1200 (220 km/h) -> 1000 + 200 x 19.2 / 20
    # = 1192; single span x 0.7 = 834.4; very good (b_v = 1): delta <= 9.7 / 834.4 m
    check = deflection_comfort(9.7, 219.2, 0.0020)
    assert check.required_span_to_deflection == pytest.approx(0.7 * 1192.0)
    assert check.deflection_limit_m == pytest.approx(9.7 / 834.4)
    assert check.passes and check.verdict() == 'pass'
    # acceptable (b_v = 2): 834.4 / 2 = 417 is below the floor of 600
    acceptable = deflection_comfort(9.7, 219.2, 0.0020, level='acceptable')
    assert acceptable.required_span_to_deflection == 600.0
    # three or more spans: no 0.7
    series = deflection_comfort(9.7, 219.2, 0.0090, single_span=False)
    assert series.required_span_to_deflection == pytest.approx(1192.0)
    assert series.passes is False and series.verdict() == 'FAIL'


def test_refusals_name_the_field():
    with pytest.raises(ValueError, match='comfort level must be one of'):
        deflection_comfort(9.7, 200.0, 0.001, level='excellent')
    with pytest.raises(ValueError, match='deflection_m must be finite and >= 0, got -0.001'):
        deflection_comfort(9.7, 200.0, -0.001)
    with pytest.raises(ValueError, match='span_m must be positive'):
        figure_a2_3_span_to_deflection(math.inf, 200.0)


@pytest.mark.parametrize('vehicle, message', [
    ({'model': 'tgv'}, "x.yaml: vehicle.model must be one of ice3, moving_force, got 'tgv'"),
    ({'model': 'ice3', 'body_mas_kg': 1.0},
     "x.yaml: unknown key 'vehicle.body_mas_kg' (did you mean 'body_mass_kg'?)"),
    ({'model': 'ice3', 'body_mass_kg': -5.0},
     "x.yaml: vehicle 'ice3': body_mass_kg must be finite and in [0, 1e+06] kg, got -5.0"),
    ({'model': 'ice3', 'primary_stiffness_n_per_m': '2e6'},
     "x.yaml: vehicle.primary_stiffness_n_per_m must be a finite number, got '2e6'"),
    ('ice3', "x.yaml: vehicle must be null or a mapping with model, got 'ice3'"),
    ({'body_mass_kg': 1.0}, 'x.yaml: vehicle.model is required (ice3 or moving_force)'),
])
def test_scenario_vehicle_refused_in_one_line(vehicle, message):
    with pytest.raises(ValueError) as error:
        scenario_from_mapping({'bridge': 'paper_bridge_2', 'vehicle': vehicle}, 'x.yaml')
    assert str(error.value) == message


def test_scenario_vehicle_read_with_overrides():
    scenario = scenario_from_mapping({'bridge': 'paper_bridge_2', 'vehicle': {
        'model': 'ice3', 'body_mass_kg': 10000.0}}, 'x.yaml')
    assert scenario.vehicle.body_mass_kg == 10000.0
    assert scenario.vehicle.bogie_mass_kg == 1750.0
    assert scenario_from_mapping({'bridge': 'paper_bridge_2'}, 'x.yaml').vehicle is None
    with pytest.raises(ValueError, match='vehicle needs solver.model linearised'):
        scenario_from_mapping({'bridge': 'paper_bridge_2', 'vehicle': {'model': 'ice3'},
                               'solver': {'model': 'fractional'}}, 'x.yaml')
