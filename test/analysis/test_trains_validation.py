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

"""The trains sections of docs/VALIDATION.md are what the code computes now."""

from pathlib import Path

from ved_bridge_sim.analysis.trains_validation import trains_markdown

DOC = Path(__file__).resolve().parents[2] / 'docs' / 'VALIDATION.md'


def test_committed_trains_sections_match_the_code():
    # regenerate with `ved-bridge reproduce --validation docs/VALIDATION.md --images docs/img`
    text = trains_markdown()
    for heading in ('## HSLM-B', '## Axle load distribution', '## Real trains'):
        assert heading in text
    assert text in DOC.read_text()          # followed by the interaction sections
