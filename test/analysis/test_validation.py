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

"""docs/VALIDATION.md is generated from the reproduction and stays true to it."""

from pathlib import Path

import pytest

from ved_bridge_sim.analysis import reproduce, validation

DOC = Path(__file__).resolve().parents[2] / 'docs' / 'VALIDATION.md'
IMAGE_KEYS = [f'{kind}_{name}' for kind in ('map', 'history', 'design', 'table6', 'area')
              for name in ('paper_bridge_1', 'paper_bridge_2')]


@pytest.fixture(scope='module')
def result():
    return reproduce.reproduce('paper')


def test_markdown_has_every_table(result):
    text = validation.validation_markdown(
        result, {k: f'img/{k}.png' for k in IMAGE_KEYS},
        {'consistent': reproduce.table_4('consistent')}, reproduce.xi_t_readings(), [])
    for heading in ('## Table 1', '## Table 3', '## Table 4', '## Table 5', '## Table 6',
                    '## Tables 7 and 8', '## Critical speeds', "## The paper's inconsistencies",
                    '## xi_T'):
        assert heading in text
    assert text.count('| paper |') > 60


def test_committed_document_matches_the_reproduction(result):
    # The tables of docs/VALIDATION.md must be what the code computes now: regenerate with
    # `ved-bridge reproduce --validation docs/VALIDATION.md --images docs/img`.
    assert DOC.is_file(), 'docs/VALIDATION.md is missing: regenerate it'
    text = DOC.read_text()
    for section in ('Table 4', 'Tables 7 and 8', 'Table 5', 'Table 6'):
        with_note = section not in ('Table 4', 'Tables 7 and 8')
        assert validation.cells_table(result.sections[section], with_note) in text, section


def test_interaction_sections_are_appended_and_committed(result):
    # interaction and comfort: the generator appends what
    # analysis/interaction_comparison.py computes
    text = validation.validation_markdown(result, {k: f'img/{k}.png' for k in IMAGE_KEYS}, {},
                                          reproduce.xi_t_readings(), [],
                                          '## Vehicle-bridge interaction\n')
    assert text.endswith('\n\n## Vehicle-bridge interaction\n')
    committed = DOC.read_text()
    for heading in ('## Vehicle-bridge interaction',
                    '## Passenger comfort'):
        assert heading in committed
