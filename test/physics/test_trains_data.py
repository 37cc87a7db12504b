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

"""Real trains shipped as data files, and the HSLM-A coverage check."""

import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.sweep import default_speeds_kmh, hslm_coverage
from ved_bridge_sim.physics.trains import (DATA_TRAINS_DIR, get_train, hslm_a, hslm_a_trains,
                                           real_train, real_train_names, Train)

G_M_PER_S2 = 9.81

# Goicolea (2014), "Simplified Mechanical Description of AVE S-103 - ICE3 Velaro E", as
# transcribed in TTB-2D (Cantero 2022), TrainProp_AVE_S103_ICE3_Velaro_E_C*.m:
# (body mass [kg], front and rear distance pivot -> coach end [m]) per coach; every coach has
# pivots 17.375 m apart, bogies of 3.5 t with a 2.5 m wheelbase and wheelsets of 1.8 t.
AVE_S103_COACHES = [(47800, 4.76, 3.7)] + [(47800, 3.7, 3.7)] * 2 + [(41200, 3.7, 3.7)] * 2 + [
    (47800, 3.7, 3.7)] * 2 + [(47800, 3.7, 4.76)]
PIVOTS_M, WHEELBASE_M, BOGIE_KG, WHEELSET_KG = 17.375, 2.5, 3500.0, 1800.0


def _ave_s103_from_source():
    """Axles of the 8 coaches: TTB-2D's layout rule and the statics of a rigid body on 2 bogies."""
    offsets, loads, first = [], [], 0.0
    for k, (body, front, rear) in enumerate(AVE_S103_COACHES):
        if k:
            first += PIVOTS_M + AVE_S103_COACHES[k - 1][2] + front   # pivot to pivot
        axle = (body / 4 + BOGIE_KG / 2 + WHEELSET_KG) * G_M_PER_S2     # CoG between pivots
        offsets += [first, first + WHEELBASE_M, first + PIVOTS_M, first + PIVOTS_M + WHEELBASE_M]
        loads += [axle] * 4
    return np.array(offsets), np.array(loads)


def test_shipped_trains_are_selectable_by_name_and_cite_their_source():
    assert 'AVE_S103' in real_train_names()
    for name in real_train_names():
        header = (DATA_TRAINS_DIR / f'{name}.yaml').read_text().split('name:')[0]
        assert 'Source:' in header
        train = get_train(name)
        assert train.name == name and train.source
    assert get_train('ave-s103').name == real_train('AVE S103').name == 'AVE_S103'
    with pytest.raises(ValueError, match="unknown train 'Thalys'.*AVE_S103"):
        get_train('Thalys')


def test_ave_s103_file_matches_its_source():
    train = get_train('AVE_S103')
    offsets, loads = _ave_s103_from_source()
    assert train.n_axles == 32
    assert train.axle_offsets_m == pytest.approx(offsets, abs=5e-4)      # file: 1 mm
    assert train.axle_loads_n == pytest.approx(loads, abs=0.05)          # file: 0.1 N
    # the axle loads carry the whole train: 6 x 62.0 t + 2 x 55.4 t
    masses = sum(body + 2 * BOGIE_KG + 4 * WHEELSET_KG for body, _, _ in AVE_S103_COACHES)
    assert masses == pytest.approx(482_800.0)
    assert train.total_load_n == pytest.approx(masses * G_M_PER_S2, rel=1e-6)
    # intermediate coaches 24.775 m long (3.7 + 17.375 + 3.7), the regular spacing D
    assert train.coach_length_m == pytest.approx(24.775)
    assert np.diff(train.axle_offsets_m[::4]) == pytest.approx(np.full(7, 24.775), abs=5e-4)


def test_coverage_of_an_hslm_train_by_its_own_envelope_is_one_at_most():
    system = paper_scenario('paper_bridge_2', with_dampers=False).modal_system()
    speeds = default_speeds_kmh(150.0, 400.0, 5.0)
    row = hslm_coverage(system, [hslm_a('A5')], speeds)[0]
    # the envelope is the maximum over A1..A10, A5 among them: ratio <= 1 at every speed
    assert row.acceleration_ratio_at_speed <= 1.0 + 1e-12
    assert row.displacement_ratio_at_speed <= 1.0 + 1e-12
    assert row.covered and row.covered_at_every_speed


def test_coverage_ratio_is_linear_in_the_loads():
    # the model is linear: a train with twice the loads of A1, against an envelope of A1 alone,
    # has ratio 2 speed by speed and for the maxima (not covered)
    system = paper_scenario('paper_bridge_1', with_dampers=False).modal_system()
    a1 = hslm_a('A1')
    heavy = Train('2xA1', a1.axle_offsets_m, 2.0 * a1.axle_loads_n)
    speeds = default_speeds_kmh(200.0, 300.0, 10.0)
    row = hslm_coverage(system, [heavy], speeds, [a1])[0]
    assert row.acceleration_ratio_at_speed == pytest.approx(2.0, rel=1e-9)
    assert row.acceleration_ratio_of_maxima == pytest.approx(2.0, rel=1e-9)
    assert row.displacement_ratio_of_maxima == pytest.approx(2.0, rel=1e-9)
    assert not row.covered


def test_coverage_table_of_the_real_trains_on_the_paper_bridges():
    # the table of docs/VALIDATION.md (bare decks, first mode, 100..420 km/h at 1 km/h): the
    # AVE S-103 is covered by the HSLM-A maxima on both decks, not speed by speed on bridge 2
    speeds = default_speeds_kmh()
    trains = [get_train(name) for name in real_train_names()]
    rows = {}
    for bridge in ('paper_bridge_1', 'paper_bridge_2'):
        system = paper_scenario(bridge, with_dampers=False).modal_system()
        rows[bridge] = hslm_coverage(system, trains, speeds, hslm_a_trains())[0]
    assert rows['paper_bridge_1'].covered_at_every_speed
    assert rows['paper_bridge_2'].covered and not rows['paper_bridge_2'].covered_at_every_speed


def test_a_study_names_real_and_hslm_b_trains_as_it_names_hslm_a():
    from ved_bridge_sim.config_files import config_dir
    from ved_bridge_sim.physics.yamlio import load_yaml
    from ved_bridge_sim.study.inventory import study_from_mapping

    data = load_yaml(config_dir() / 'study_example.yaml', 'study file')
    data['analysis']['trains'] = ['HSLM-A8', 'AVE_S103', 'HSLM-B12-3.00']
    study = study_from_mapping(data, 'study.yaml', config_dir())
    assert study.analysis.trains == ('HSLM-A8', 'AVE_S103', 'HSLM-B12-3.00')
    data['analysis']['trains'] = ['HSLM-A8', 'Thalys']
    with pytest.raises(ValueError, match="study.yaml: analysis.trains: unknown train 'Thalys'"):
        study_from_mapping(data, 'study.yaml', config_dir())
