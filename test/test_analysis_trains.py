"""The trains sections of docs/VALIDATION.md (HSLM-B, load distribution, real trains) are what
the code computes now."""

from pathlib import Path

from ved_bridge_sim.analysis.trains_validation import trains_markdown

DOC = Path(__file__).resolve().parents[1] / 'docs' / 'VALIDATION.md'


def test_committed_trains_sections_match_the_code():
    # regenerate with `ved-bridge reproduce --validation docs/VALIDATION.md --images docs/img`
    text = trains_markdown()
    for heading in ('## HSLM-B', '## Axle load distribution',
                    '## Real trains'):
        assert heading in text
    assert text in DOC.read_text()          # followed by the interaction sections
