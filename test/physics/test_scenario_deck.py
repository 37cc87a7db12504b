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

"""A scenario's ``deck:`` key: the deck by its modes, what it refuses, where it enters."""

import math
from pathlib import Path

import pytest

from ved_bridge_sim import cli
from ved_bridge_sim.physics.scenario import load_scenario, scenario_from_mapping

CONFIG = Path(__file__).resolve().parents[2] / 'config'
EI_N_M2, MASS_KG_PER_M, SPAN_M = 3.0e10, 15000.0, 20.0


def _two_equal_spans(tmp_path):
    (tmp_path / 'two.yaml').write_text(
        f'name: two equal spans\nspans_m: [{SPAN_M}, {SPAN_M}]\n'
        f'bending_stiffness_n_m2: {EI_N_M2}\nmass_per_length_kg_per_m: {MASS_KG_PER_M}\n'
        'damping_ratio: 0.02\nmodes: 3\n')
    scenario = tmp_path / 'live.yaml'
    scenario.write_text('description: two spans live\ndeck: two.yaml\n')
    return scenario


def test_deck_file_beside_the_scenario_gives_its_closed_form_modes(tmp_path):
    scenario = load_scenario(_two_equal_spans(tmp_path))
    deck = scenario.deck
    root = math.sqrt(EI_N_M2 / MASS_KG_PER_M) / (2.0 * math.pi)
    # two equal pinned spans: antisymmetric beta L = pi (each span a simply supported one),
    # then the symmetric root of tan(beta L) = tanh(beta L), beta L = 3.926602
    assert deck.frequencies_hz[0] == pytest.approx((math.pi / SPAN_M) ** 2 * root, rel=1e-9)
    assert deck.frequencies_hz[1] == pytest.approx((3.9266023120 / SPAN_M) ** 2 * root,
                                                   rel=1e-8)
    assert list(deck.sensor_positions_m) == [10.0, 30.0]
    assert scenario.span_lengths_m == (SPAN_M, SPAN_M)
    # the bridge summarises the deck: its length, n0, section and damping
    assert scenario.bridge.span_m == 2 * SPAN_M
    assert scenario.bridge.natural_frequency_hz(1) == pytest.approx(deck.frequencies_hz[0])
    assert scenario.bridge.damping_ratio == 0.02
    with pytest.raises(ValueError, match='not a simply supported span'):
        scenario.modal_system()
    with pytest.raises(ValueError, match='not a simply supported span'):
        scenario.solver_system()


def test_shipped_live_decks_load_continuous_and_fe_export():
    three = load_scenario(CONFIG / 'deck_three_span_live.yaml')
    assert three.span_lengths_m == (20.0, 25.0, 20.0)
    assert list(three.deck.sensor_positions_m) == [10.0, 32.5, 55.0]
    fe = scenario_from_mapping({'deck': 'fe_export_example/deck.yaml'}, 'fe')
    assert fe.span_lengths_m == (20.0, 20.0)
    assert fe.deck.frequencies_hz[0] == pytest.approx(5.553603672697958)
    assert fe.bridge.mass_per_length_kg_per_m == 15000.0   # the export's section


@pytest.mark.parametrize('extra, reason', [
    ({'dampers': 'paper'}, 'dampers is not taken with deck'),
    ({'tmd': {'station_m': 10.0}}, 'tmd is not taken with deck'),
    ({'fluid_dampers': {'n_dampers': 2}}, 'fluid_dampers is not taken with deck'),
    ({'vehicle': {'model': 'ice3'}}, 'interaction is not built'),
    ({'viaduct': {'spans': ['paper_bridge_1']}}, 'a viaduct is of simply supported spans'),
    ({'solver': {'model': 'fractional'}}, 'solver is not taken with deck'),
    ({'bridge': 'paper_bridge_1'}, 'bridge is not taken with deck'),
    ({'track': {'load_distribution': 'sleepers'}}, 'load_distribution must be none'),
])
def test_what_a_deck_scenario_refuses_in_one_line(extra, reason):
    with pytest.raises(ValueError, match=reason) as error:
        scenario_from_mapping({'deck': 'deck_three_span.yaml', **extra}, 'live.yaml')
    assert '\n' not in str(error.value) and str(error.value).startswith('live.yaml')


def test_deck_needs_one_sensor_per_span_and_damping(tmp_path):
    (tmp_path / 'd.yaml').write_text('spans_m: [20.0, 20.0]\nbending_stiffness_n_m2: 3.0e10\n'
                                     'mass_per_length_kg_per_m: 15000.0\nsensors_m: [10.0]\n')
    with pytest.raises(ValueError, match='one sensor per span'):
        scenario_from_mapping({'deck': str(tmp_path / 'd.yaml')}, 'x')
    (tmp_path / 'z.yaml').write_text('spans_m: [20.0, 20.0]\nbending_stiffness_n_m2: 3.0e10\n'
                                     'mass_per_length_kg_per_m: 15000.0\ndamping_ratio: 0.0\n')
    with pytest.raises(ValueError, match=r'damping ratio must be in \(0, 1\)'):
        scenario_from_mapping({'deck': str(tmp_path / 'z.yaml')}, 'x')
    with pytest.raises(ValueError, match="deck file 'missing.yaml' not found"):
        scenario_from_mapping({'deck': 'missing.yaml'}, 'x')


@pytest.mark.parametrize('command', [['passage', '--speed-kmh', '300'], ['sweep'],
                                     ['optimise']])
def test_offline_commands_refuse_a_deck_scenario(command, capsys):
    scenario = str(CONFIG / 'deck_three_span_live.yaml')
    assert cli.main(command + ['--bridge', scenario]) == 2
    error = capsys.readouterr().err.strip()
    assert 'ved-bridge deck --deck deck_three_span.yaml' in error and error.count('\n') == 0
