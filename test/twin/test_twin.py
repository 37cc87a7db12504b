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

"""The twin refuses a scenario it would fit wrongly: no dampers, fluid dampers, a viaduct."""

from pathlib import Path

import pytest

from ved_bridge_sim.physics.scenario import load_scenario, paper_scenario
from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS
from ved_bridge_sim.twin.twin import check_tracked_scenario, Twin, TwinSettings

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def test_a_scenario_with_fluid_dampers_is_refused_not_fitted():
    # a TMD is tracked by its two-mode fit (test_tmd_twin.py); fluid dampers are not
    scenario = load_scenario(CONFIG / 'bridge_1_fluid.yaml')
    assert scenario.has_supplementary_dampers
    with pytest.raises(ValueError, match='fluid_dampers is not supported'):
        check_tracked_scenario(scenario)
    with pytest.raises(ValueError, match='fluid_dampers is not supported'):
        Twin(scenario, TwinSettings(tuple(DEFAULT_DETECTORS)))


def test_a_viaduct_is_refused_not_read_as_its_first_span():
    scenario = load_scenario(CONFIG / 'viaduct_three_spans.yaml')
    assert len(scenario.spans) == 3
    with pytest.raises(ValueError, match='viaduct of 3 spans'):
        Twin(scenario, TwinSettings(tuple(DEFAULT_DETECTORS)))


def test_a_deck_without_dampers_is_refused_and_the_paper_veds_are_tracked():
    with pytest.raises(ValueError, match='the scenario has none'):
        check_tracked_scenario(paper_scenario('paper_bridge_1', with_dampers=False))
    scenario = paper_scenario('paper_bridge_1', with_dampers=True)
    check_tracked_scenario(scenario)
    assert Twin(scenario, TwinSettings(tuple(DEFAULT_DETECTORS))).count == 0


def test_a_deck_by_its_modes_is_refused_with_where_to_identify_it():
    # before: "the twin tracks dampers; the scenario has none", true but no help
    scenario = load_scenario(CONFIG / 'deck_three_span_live.yaml')
    assert scenario.deck is not None
    with pytest.raises(ValueError, match=r'a deck by its modes \(deck: .*deck_three_span.yaml\)'
                                         r'.*ved-bridge identify FILE.csv --deck '):
        Twin(scenario, TwinSettings(tuple(DEFAULT_DETECTORS)))
