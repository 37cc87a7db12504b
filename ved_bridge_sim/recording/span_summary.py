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

"""
The report's rows of a viaduct: one per passage and span, from the recorded span topics.

Span 1's exact peaks are on ``/bridge/passage_peaks``, span k's on
``/bridge/span_<k>/passage_peaks``; every span's verdict on ``/compliance/span_<k>/verdict``
(docs/TOPICS.md, "A viaduct of spans"). A recording of one deck has no span rows.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from .decoding import float_or_nan, RunData

from .. import contract as c
from ..contract import NS_PER_S


@dataclass(frozen=True)
class SpanRow:
    """One span of one passage: its exact peaks and its verdict (NaN, '-' when not recorded)."""

    passage: int
    span: int
    train: str
    speed_kmh: float
    first_entry_s: float
    exact_peak_acceleration_m_per_s2: float
    exact_peak_displacement_m: float
    acceleration_limit_m_per_s2: float
    displacement_limit_m: float
    verdict: str
    incomplete_reason: str


def span_rows(run: RunData) -> list[SpanRow]:
    """Return the span rows of a run, by passage (first-entry stamp) then span."""
    if not run.span_verdicts and not run.span_peaks:
        return []
    peaks = {(1, e['_stamp_ns']): e for e in run.peaks}
    peaks.update({(e['_span'], e['_stamp_ns']): e for e in run.span_peaks})
    verdicts = {(e['_span'], e['_stamp_ns']): e for e in run.span_verdicts}
    keys = set(verdicts) | {k for k in peaks if k[0] > 1 or run.span_verdicts}
    stamps = sorted({stamp for _, stamp in keys})
    n_spans = max(span for span, _ in keys)
    rows = []
    for index, stamp in enumerate(stamps, start=1):
        for span in range(1, n_spans + 1):
            p, v = peaks.get((span, stamp)), verdicts.get((span, stamp))
            if p is None and v is None:
                continue
            either = v or p
            rows.append(SpanRow(
                index, span, either.get(c.TRAIN_KEY, '?'),
                float_or_nan(either.get(c.SPEED_KEY)), stamp / NS_PER_S,
                float_or_nan((p or {}).get(c.PEAK_ACCELERATION_KEY)),
                float_or_nan((p or {}).get(c.PEAK_DISPLACEMENT_KEY)),
                float_or_nan((v or {}).get(c.ACCELERATION_LIMIT_KEY)),
                float_or_nan((v or {}).get(c.DISPLACEMENT_LIMIT_KEY)),
                (v or {}).get(c.VERDICT_KEY, '-'),
                (v or p).get(c.INCOMPLETE_REASON_KEY, '')))
    return rows


def _num(value: float, fmt: str) -> str:
    return '-' if math.isnan(value) else fmt.format(value)


def format_span_table(rows: list[SpanRow]) -> str:
    """Format the span rows as a Markdown table (empty text without rows)."""
    if not rows:
        return ''
    lines = ['| passage | span | train | speed (km/h) | exact peak a (m/s^2) | a limit (m/s^2) '
             '| exact peak w (mm) | w limit (mm) | verdict | reason |',
             '|' + '---|' * 10]
    for r in rows:
        lines.append(
            f'| {r.passage} | {r.span} | {r.train} | {_num(r.speed_kmh, "{:.1f}")} | '
            f'{_num(r.exact_peak_acceleration_m_per_s2, "{:.3f}")} | '
            f'{_num(r.acceleration_limit_m_per_s2, "{:g}")} | '
            f'{_num(r.exact_peak_displacement_m * 1e3, "{:.2f}")} | '
            f'{_num(r.displacement_limit_m * 1e3, "{:.2f}")} | {r.verdict} | '
            f'{r.incomplete_reason or "-"} |')
    return '\n'.join(lines)


__all__ = ['format_span_table', 'span_rows', 'SpanRow']
