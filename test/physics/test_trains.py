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

"""HSLM-A geometry, user trains, deck properties and the EN 1991-2 rules."""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics import eurocode
from ved_bridge_sim.physics.bridge import Bridge, bridge_preset, PAPER_BRIDGE_1, PAPER_BRIDGE_2
from ved_bridge_sim.physics.trains import (get_train, hslm_a, HSLM_A_NAMES, HSLM_A_PARAMETERS,
                                           load_train_file, Train)

# EUROCODE.md section 1 (EN 1991-2 Table 6.3; cross-checked against CALDINTAV's a01..a10.def)
FIRST_TO_LAST_AXLE_M = {
    'HSLM-A1': 397.525, 'HSLM-A2': 398.525, 'HSLM-A3': 397.525, 'HSLM-A4': 394.525,
    'HSLM-A5': 389.525, 'HSLM-A6': 382.525, 'HSLM-A7': 397.525, 'HSLM-A8': 387.525,
    'HSLM-A9': 375.525, 'HSLM-A10': 388.525,
}


@pytest.mark.parametrize('name', HSLM_A_NAMES)
def test_hslm_a_axle_count_length_and_load(name):
    n_coaches, coach_m, bogie_m, load_n = HSLM_A_PARAMETERS[name]
    train = hslm_a(name)
    assert train.n_axles == 2 * (n_coaches + 1) + 12
    assert train.length_m == pytest.approx(FIRST_TO_LAST_AXLE_M[name], abs=1e-9)
    assert np.all(train.axle_loads_n == load_n)
    assert train.coach_length_m == coach_m
    # mirrored: the gaps read the same from the back
    gaps = np.diff(train.axle_offsets_m)
    assert np.allclose(gaps, gaps[::-1], atol=1e-12)
    # articulated bogies at pitch D with axles d apart
    assert np.allclose(gaps[6:-6:2], bogie_m)
    assert np.allclose(gaps[7:-7:2], coach_m - bogie_m)


def test_hslm_a8_example_positions():
    # EUROCODE.md: 0, 3, 14, 17, 20.525, 23.025, 42.5125, 45.0125, 67.5125, ... 387.525 m
    offsets = hslm_a('A8').axle_offsets_m
    assert offsets[:9] == pytest.approx([0, 3, 14, 17, 20.525, 23.025, 42.5125, 45.0125, 67.5125])
    assert offsets[-8:] == pytest.approx([342.5125, 345.0125, 364.5, 367.0, 370.525, 373.525,
                                          384.525, 387.525])


def test_train_names_accepted_and_unknown_rejected():
    assert hslm_a(8).name == hslm_a('a8').name == hslm_a('HSLM-A8').name == 'HSLM-A8'
    with pytest.raises(ValueError, match='unknown train'):
        hslm_a('A11')
    with pytest.raises(ValueError, match='unknown train'):
        get_train('ICE3')


def test_user_train_yaml_and_csv(tmp_path):
    yaml_file = tmp_path / 'two.yaml'
    yaml_file.write_text('name: two_axles\ncoach_length_m: 10.0\naxles:\n'
                         '  - {offset_m: 0.0, load_n: 1.0e5}\n'
                         '  - {offset_m: 2.5, load_n: 1.2e5}\n')
    train = load_train_file(yaml_file)
    assert train.name == 'two_axles' and train.n_axles == 2 and train.total_load_n == 2.2e5
    csv_file = tmp_path / 'three.csv'
    csv_file.write_text('offset_m,load_n\n0,100000\n3.0,100000\n6.0,90000\n')
    assert get_train(str(csv_file)).axle_offsets_m.tolist() == [0.0, 3.0, 6.0]


@pytest.mark.parametrize('body, message', [
    ('offset_m,load_n\n0,100000\n3.0,-5\n', 'positive and finite'),
    ('offset_m,load_n\n0,100000\n3.0,nan\n', 'positive and finite'),
    ('offset_m,load_n\n0,100000\n3.0,\n', 'has no load_n'),
    ('offset_m,load_n\n0,100000\n-3.0,100000\n', 'non-decreasing'),
    ('offset_m,load_n\n0,100000\n0.0,100000\n', 'axles 1 and 2 are both at 0.0 m'),
    ('offset_m,load_n\n', 'at least one axle'),
    ('offset,load\n0,1\n', 'header must name'),
])
def test_user_train_validation(tmp_path, body, message):
    file = tmp_path / 'bad.csv'
    file.write_text(body)
    with pytest.raises(ValueError, match=message):
        load_train_file(file)


def test_train_validation_direct():
    with pytest.raises(ValueError, match='at least one axle'):
        Train('empty', [], [])
    with pytest.raises(ValueError, match='offsets but'):
        Train('mismatch', [0.0, 1.0], [1.0])


def test_paper_bridges_table_1_and_beam_formula():
    # Table 1 gives omega_b = 20 and 80.42 rad/s; (pi / L)^2 sqrt(EI / m) gives 20.08 and 80.33.
    assert PAPER_BRIDGE_1.circular_frequency_rad_per_s(1) == 20.0
    assert PAPER_BRIDGE_2.circular_frequency_rad_per_s(1) == 80.42
    assert PAPER_BRIDGE_1.beam_theory_circular_frequency_rad_per_s(1) == pytest.approx(
        20.08, abs=0.005)
    assert PAPER_BRIDGE_2.beam_theory_circular_frequency_rad_per_s(1) == pytest.approx(
        80.33, abs=0.005)
    # omega_n = n^2 omega_1 for a simply supported beam
    assert PAPER_BRIDGE_1.natural_frequency_hz(3) == pytest.approx(9 * 20.0 / (2 * math.pi))
    assert PAPER_BRIDGE_1.modal_mass_kg == 0.5 * 25000.0 * 30.0


def test_eurocode_mode_count_contradicts_the_paper_for_bridge_1():
    # n3 = 28.6 Hz < 30 Hz: the EN 1990 A2 range includes modes up to 30 Hz -> modes 1..3
    assert PAPER_BRIDGE_1.natural_frequency_hz(3) == pytest.approx(28.65, abs=0.01)
    assert PAPER_BRIDGE_1.eurocode_cutoff_frequency_hz() == 30.0
    assert PAPER_BRIDGE_1.eurocode_mode_count() == 3
    # bridge 2: cut-off max(30, 1.5 n0, n3) = n3 = 115.2 Hz -> modes 1..3
    assert PAPER_BRIDGE_2.eurocode_cutoff_frequency_hz() == pytest.approx(115.2, abs=0.05)
    assert PAPER_BRIDGE_2.eurocode_mode_count() == 3


@pytest.mark.parametrize('span_m, percent', [(5.0, 0.11), (7.0, 0.18), (9.7, 0.31), (10.0, 0.33),
                                             (15.0, 0.65), (20.0, 0.30), (25.0, 0.06),
                                             (30.0, 0.0)])
def test_additional_damping_figure_6_15(span_m, percent):
    # values of EUROCODE.md section 2
    assert 100 * eurocode.additional_damping_ratio(span_m) == pytest.approx(percent, abs=0.006)


def test_table_6_6_lower_bound_and_paper_bridges():
    assert eurocode.lower_bound_damping_ratio('prestressed_concrete', 30.0) == 0.01
    assert eurocode.lower_bound_damping_ratio('steel_composite', 10.0) == pytest.approx(0.0175)
    assert eurocode.lower_bound_damping_ratio('reinforced_concrete', 25.0) == 0.015
    # bridge 2: 1.0 + 0.07 * 10.3 = 1.72 %, + 0.31 % = 2.03 %, about Table 1's 2 %
    assert 100 * PAPER_BRIDGE_2.en1991_damping_ratio() == pytest.approx(2.03, abs=0.01)
    assert PAPER_BRIDGE_1.en1991_damping_ratio() == pytest.approx(0.01)
    with pytest.raises(ValueError, match='deck_type'):
        eurocode.lower_bound_damping_ratio('timber', 10.0)


def test_frequency_limits_figure_6_10():
    assert eurocode.first_frequency_limits_hz(30.0) == pytest.approx((3.15, 7.44), abs=0.01)
    assert eurocode.first_frequency_limits_hz(9.7) == pytest.approx((8.25, 17.3), abs=0.05)
    lower, upper = eurocode.first_frequency_limits_hz(30.0)
    assert lower < PAPER_BRIDGE_1.natural_frequency_hz(1) < upper


def test_limits_and_resonance_speeds():
    assert eurocode.acceleration_limit_m_per_s2('ballasted') == 3.5
    assert eurocode.acceleration_limit_m_per_s2('direct_fastening') == 5.0
    assert eurocode.displacement_limit_m(30.0) == pytest.approx(0.05)
    # paper: 286.5 km/h for bridge 1 and A8; bridge 2's 220 km/h is i = 4 (218.9 km/h)
    v1 = eurocode.resonance_speeds_m_per_s(PAPER_BRIDGE_1.natural_frequency_hz(1), 25.0)
    assert v1[0] * 3.6 == pytest.approx(286.5, abs=0.05)
    v2 = eurocode.resonance_speeds_m_per_s(PAPER_BRIDGE_2.natural_frequency_hz(1), 19.0)
    assert v2[3] * 3.6 == pytest.approx(218.9, abs=0.05)
    assert v2[0] * 3.6 == pytest.approx(875.47, abs=0.01)   # 80.42 / 2 pi * 19 m * 3.6


@pytest.mark.parametrize('field, value', [('span_m', -30.0), ('span_m', float('nan')),
                                          ('damping_ratio', 1.0), ('bending_stiffness_n_m2', 0.0),
                                          ('deck_type', 'glass')])
def test_bridge_validation(field, value):
    values = {'name': 'b', 'span_m': 30.0, 'bending_stiffness_n_m2': 1e10,
              'mass_per_length_kg_per_m': 1e4, 'damping_ratio': 0.01}
    values[field] = value
    with pytest.raises(ValueError, match=field):
        Bridge(**values)


def test_bridge_preset_unknown():
    with pytest.raises(ValueError, match='unknown bridge'):
        bridge_preset('golden_gate')


def test_deck_checks():
    checks = PAPER_BRIDGE_1.deck_checks()
    assert checks.frequency_within_limits          # 3.18 Hz in 3.15..7.44 Hz
    assert checks.en1991_damping_ratio == pytest.approx(0.01)
    low = PAPER_BRIDGE_1.with_damping_ratio(0.01)
    soft = Bridge('soft', 30.0, 83.8e9, 25000.0, 0.01, first_circular_frequency_rad_per_s=15.0)
    assert not soft.deck_checks().frequency_within_limits
    assert 'OUTSIDE' in soft.deck_checks().lines()[0]
    assert 'inside' in low.deck_checks().lines()[0]
