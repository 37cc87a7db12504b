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
The report's analysis of a decoded run.

per-passage rows, the simulator's counters, the alarm state, and the Markdown table.

Each sample belongs to the passage whose first axle entered last before it. A passage must be
covered by both streams from its first entry to its last exit plus the free vibration:
samples missing at its start, its end or in gaps are lost, and such a passage is
``incomplete`` from the streams.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from .decoding import float_or_nan, RecordedPassage, RunData, Stream

from .. import contract as c
from ..contract import NS_PER_S
from ..physics.eurocode import acceleration_limit_m_per_s2
from ..physics.units import m_per_s_to_kmh

DEFAULT_ACCELERATION_LIMIT = acceleration_limit_m_per_s2('ballasted')
DEFAULT_LATE_THRESHOLD_S = 0.2
MONITOR_PREFIX = c.MONITOR_NODE
SIMULATOR_PREFIX = c.SIMULATOR_NODE


@dataclass
class PassageSummary:
    """One row of the summary table."""

    index: int
    train: str
    speed_kmh: float
    first_entry_s: float
    axles_announced: int
    axles_received: int
    axles_late: int
    simulator_late_axles: Optional[int]
    max_event_delay_s: float
    samples: int
    missing_samples: int
    peak_acceleration_m_per_s2: float
    time_of_peak_acceleration_s: float
    peak_displacement_m: float
    time_of_peak_displacement_s: float
    exact_peak_acceleration_m_per_s2: float
    exact_peak_displacement_m: float
    acceleration_limit_m_per_s2: float
    displacement_limit_m: float
    acceleration_margin_m_per_s2: float
    displacement_margin_m: float
    monitor_verdict: str
    stream_verdict: str
    start_ns: int = 0
    end_ns: int = 0
    monitor_incomplete_reason: str = ''
    stream_incomplete_reason: str = ''
    covered_until_s: float = math.nan   # the passage's extent the streams must cover


@dataclass(frozen=True)
class DeckExtent:
    """How long a passage lasts beyond its last axle's entry: span and free vibration."""

    span_m: Optional[float]
    free_vibration_s: float
    source: str


def deck_extent(run: RunData) -> DeckExtent:
    """
    Return the deck span and the free-vibration time the monitor follows (2 / n0, its rule).

    From the recorded parameters of the nodes: a node's ``scenario_file`` (if it can be read
    here), else ``span_m`` and ``first_frequency_hz``. Unknown: the passage ends at its last
    axle's entry (a lower bound).
    """
    from ..physics.scenario import load_scenario
    for node, values in sorted(run.node_parameters.items()):
        name = values.get('scenario_file')
        if isinstance(name, str) and name:
            config = Path(__file__).resolve().parents[2] / 'config' / name
            for candidate in (Path(name).expanduser(), config):
                try:
                    bridge = load_scenario(candidate).bridge
                except (OSError, ValueError, TypeError, KeyError):
                    continue
                return DeckExtent(float(bridge.span_m), 2.0 / bridge.natural_frequency_hz(1),
                                  f'{node} scenario_file {name}')
    for node, values in sorted(run.node_parameters.items()):
        span, n0 = values.get('span_m'), values.get('first_frequency_hz')
        if isinstance(span, (int, float)) and isinstance(n0, (int, float)) and span > 0 \
                and n0 > 0:
            return DeckExtent(float(span), 2.0 / float(n0), f'{node} parameters')
    return DeckExtent(None, 0.0, "no span recorded: passages end at their last axle's entry")


def _nominal_period_ns(stream: Stream) -> float:
    """Get the stream's sampling period [ns]: the median spacing of its stamps (0 if unknown)."""
    t = np.unique(np.asarray(stream.stamp_ns, dtype=np.int64))
    return float(np.median(np.diff(t))) if t.size > 2 else 0.0


def _coverage(stream: Stream, name: str, window: tuple[int, int], cover: tuple[int, int],
              period_ns: float) -> tuple[int, str]:
    """
    Count the samples lost and say why.

    Gaps inside the passage's ``window`` [start, end) ns, and the slots of ``cover`` (first
    entry to last exit plus free vibration) before the stream's first sample and after its last
    one (a stream that starts late or stops early).
    """
    start, end = cover
    every = np.unique(np.asarray(stream.stamp_ns, dtype=np.int64))
    inside = (every >= window[0]) & (every < window[1])
    gaps = 0
    if inside.any() and period_ns > 0:
        # gaps, with the neighbours outside the window: a gap across its edges counts inside
        first, last = np.flatnonzero(inside)[[0, -1]]
        near = every[max(first - 1, 0):last + 2]
        for a, b in zip(near[:-1], near[1:]):
            slots = int(round((b - a) / period_ns)) - 1
            if slots > 0:
                stamps = a + period_ns * np.arange(1, slots + 1)
                gaps += int(np.count_nonzero((stamps >= window[0]) & (stamps < window[1])))
    t = every[(every >= start) & (every < end)]
    if t.size == 0:  # at least the slots of the passage (the grid's phase is unknown)
        lost = max(gaps, int((end - start) // period_ns)) if period_ns > 0 else 0
        return lost, f'{name}: no sample during the passage' + (
            f' ({lost} samples lost)' if lost else '')
    if period_ns <= 0:
        return 0, ''
    # before the stream's first sample and after its last (a gap to a neighbour counts above)
    head = max(int((int(t[0]) - start) // period_ns), 0) if t[0] == every[0] else 0
    tail = max(int((end - 1 - int(t[-1])) // period_ns), 0) if t[-1] == every[-1] else 0
    parts = []
    if head:
        parts.append(f'the stream starts {(int(t[0]) - start) / NS_PER_S:.3f} s after the first '
                     'entry')
    if tail:
        parts.append(f'the stream ends {(end - int(t[-1])) / NS_PER_S:.3f} s before the passage '
                     'does')
    if gaps:
        parts.append(f'{gaps} lost in gaps')
    lost = head + tail + gaps
    return lost, (f'{name}: {lost} samples lost ({", ".join(parts)})' if lost else '')


def _windows(run: RunData) -> list[tuple[Optional[RecordedPassage], int, int]]:
    t_all = (run.acceleration.stamp_ns + run.displacement.stamp_ns
             + [e['stamp_ns'] for e in run.axle_events])
    lo = min(t_all) if t_all else 0
    hi = max(t_all) + 1 if t_all else 1
    if not run.passages:
        return [(None, lo, hi)]
    out = []
    for i, passage in enumerate(run.passages):
        start = passage.first_entry_ns if i else min(lo, passage.first_entry_ns)
        end = run.passages[i + 1].first_entry_ns if i + 1 < len(run.passages) else hi
        out.append((passage, start, max(end, start + 1)))
    return out


def _peak(stream: Stream, start: int, end: int) -> tuple[float, float, int]:
    t, v = stream.arrays()
    mask = (t >= start) & (t < end)
    if not mask.any():
        return math.nan, math.nan, 0
    tw, vw = t[mask], np.abs(v[mask])
    k = int(np.argmax(vw))
    return float(vw[k]), tw[k] / NS_PER_S, int(mask.sum())


def summarise(run: RunData, acceleration_limit: Optional[float] = None,
              displacement_limit: Optional[float] = None,
              late_threshold_s: Optional[float] = None,
              damaged_spans_ns: Sequence[tuple[int, int]] = ()) -> list[PassageSummary]:
    """
    Per-passage rows.

    A passage must be covered by both streams from its first axle's entry to its last axle's
    exit plus the free vibration (:func:`deck_extent`; up to the next passage at most):
    samples missing at its start, at its end or in gaps count as lost, and a passage with lost
    samples (or in the time of a damaged chunk, ``damaged_spans_ns``) is judged
    ``incomplete`` from the streams, never pass or fail.

    Limits: given, else the monitor's (from its verdicts), else 3.5 m/s^2 and none. An axle
    event is late when the recorder received it more than ``late_threshold_s`` after its stamp
    (default: the simulator's recorded ``latency_budget_s``, else 0.2 s).

    """
    if late_threshold_s is None:
        late_threshold_s = run.latency_budget_s() or DEFAULT_LATE_THRESHOLD_S
    rows = []
    windows = _windows(run)
    extent = deck_extent(run)
    periods = {name: _nominal_period_ns(stream) for name, stream in
               (('acceleration', run.acceleration), ('displacement', run.displacement))}
    for i, (passage, start, end) in enumerate(windows, start=1):
        stamp = passage.first_entry_ns if passage else None
        verdict = next((v for v in run.verdicts if v['_stamp_ns'] == stamp), None)
        peaks = next((p for p in run.peaks if p['_stamp_ns'] == stamp), None)
        if verdict is None and passage is None and run.verdicts:
            verdict = run.verdicts[-1]
        if peaks is None and passage is None and run.peaks:
            peaks = run.peaks[-1]
        a_limit = acceleration_limit if acceleration_limit is not None else float_or_nan(
            (verdict or {}).get(c.ACCELERATION_LIMIT_KEY, DEFAULT_ACCELERATION_LIMIT))
        w_limit = displacement_limit if displacement_limit is not None else float_or_nan(
            (verdict or {}).get(c.DISPLACEMENT_LIMIT_KEY))
        a_peak, a_time, n_samples = _peak(run.acceleration, start, end)
        w_peak, w_time, _ = _peak(run.displacement, start, end)
        if passage is not None:
            cover_start = passage.first_entry_ns
            cover_end = passage.last_entry_ns() + 1
            if extent.span_m is not None and passage.speed_m_per_s > 0:
                cover_end += int((extent.span_m / passage.speed_m_per_s
                                  + extent.free_vibration_s) * NS_PER_S)
            if i < len(windows):  # up to the next passage at most
                cover_end = min(cover_end, end)
        else:
            cover_start, cover_end = start, end
        missing, reasons = 0, []
        for name, stream in (('acceleration', run.acceleration),
                             ('displacement', run.displacement)):
            if not stream.stamp_ns and name == 'displacement' and run.acceleration.stamp_ns:
                continue  # a file without the displacement stream: judged on acceleration
            lost, why = _coverage(stream, name, (start, end),
                                  (cover_start, max(cover_end, cover_start + 1)), periods[name])
            if name == 'acceleration':
                missing = lost
            if why:
                reasons.append(why)
        for lo, hi in damaged_spans_ns:
            if lo < end and hi >= start:
                reasons.append(f'a damaged chunk of the file ({lo / NS_PER_S:.3f}-'
                               f'{hi / NS_PER_S:.3f} s) was dropped in this passage')
        events = [e for e in run.axle_events
                  if start <= e['stamp_ns'] < end
                  and (passage is None or e['name'].startswith(passage.train + '/'))]
        delays = [(e['log_ns'] - e['stamp_ns']) / NS_PER_S for e in events]
        if passage is not None and passage.axle_count == 0:
            reasons.append('the passage description has no axle')
        elif passage is not None and len(events) < passage.axle_count:
            # streams that cover the time window are no evidence that the train crossed
            reasons.append(f'{len(events)} of {passage.axle_count} axles recorded')
        a_margin = a_limit - a_peak
        w_margin = w_limit - w_peak
        if reasons:
            stream_verdict = 'incomplete'
        elif math.isnan(a_peak) and math.isnan(w_peak):
            stream_verdict = 'no data'
        else:
            fails = (a_margin < 0) or (not math.isnan(w_margin) and w_margin < 0)
            stream_verdict = 'fail' if fails else 'pass'
        train = passage.train if passage else (verdict or peaks or {}).get(c.TRAIN_KEY, '?')
        speed = m_per_s_to_kmh(passage.speed_m_per_s) if passage else float_or_nan(
            (verdict or peaks or {}).get(c.SPEED_KEY))
        rows.append(PassageSummary(
            index=i, train=train, speed_kmh=speed, first_entry_s=(stamp or start) / NS_PER_S,
            axles_announced=passage.axle_count if passage else 0,
            axles_received=len(events), axles_late=sum(d > late_threshold_s for d in delays),
            simulator_late_axles=_simulator_delta(run, c.SIMULATOR_EVENT_KEYS[1], start,
                                                  end if i < len(windows) else None),
            max_event_delay_s=max(delays) if delays else math.nan,
            samples=n_samples, missing_samples=missing,
            peak_acceleration_m_per_s2=a_peak, time_of_peak_acceleration_s=a_time,
            peak_displacement_m=w_peak, time_of_peak_displacement_s=w_time,
            exact_peak_acceleration_m_per_s2=float_or_nan(
                (peaks or {}).get(c.PEAK_ACCELERATION_KEY)),
            exact_peak_displacement_m=float_or_nan((peaks or {}).get(c.PEAK_DISPLACEMENT_KEY)),
            acceleration_limit_m_per_s2=a_limit, displacement_limit_m=w_limit,
            acceleration_margin_m_per_s2=a_margin, displacement_margin_m=w_margin,
            monitor_verdict=(verdict or {}).get(c.VERDICT_KEY, 'none'),
            stream_verdict=stream_verdict, start_ns=start, end_ns=end,
            monitor_incomplete_reason=(verdict or {}).get(c.INCOMPLETE_REASON_KEY, ''),
            stream_incomplete_reason='; '.join(reasons),
            covered_until_s=cover_end / NS_PER_S))
    return rows


def _simulator_delta(run: RunData, key: str, start: int, end: Optional[int]) -> Optional[int]:
    """Increase of a counter of the simulator's status over [start, end) (end None: to the end)."""
    statuses = sorted((d['stamp_ns'], d['values'][key]) for d in run.diagnostics
                      if d['name'].startswith(SIMULATOR_PREFIX) and key in d.get('values', {}))
    if not statuses:
        return None
    before = [v for t, v in statuses if t < start]
    until = [v for t, v in statuses if end is None or t < end]
    first = float_or_nan(before[-1]) if before else 0.0
    last = float_or_nan(until[-1]) if until else first
    return int(max(last - first, 0.0)) if math.isfinite(last - first) else None


def simulator_notes(run: RunData) -> list[str]:
    """
    Say what the simulator itself counted (its last status on /diagnostics).

    Samples published against samples recorded up to that status, late, rejected and duplicate
    axle events.
    """
    statuses = [d for d in run.diagnostics if d['name'].startswith(SIMULATOR_PREFIX)
                and c.SAMPLES_PUBLISHED_KEY in d.get('values', {})]
    if not statuses:
        return []
    last = max(statuses, key=lambda d: d['log_ns'])
    values = last['values']
    published = int(float_or_nan(values.get(c.SAMPLES_PUBLISHED_KEY)))
    recorded = sum(1 for t in run.acceleration.log_ns if t <= last['log_ns'])
    lost = max(published - recorded, 0)
    notes = [f'simulator (status at {last["stamp_ns"] / NS_PER_S:.3f} s): {published} '
             f'acceleration samples published, {recorded} recorded by then '
             f'({lost} missing from the file)']
    counts = [(key, values[key]) for key in c.SIMULATOR_EVENT_KEYS if key in values]
    if counts:
        notes.append('simulator: ' + ', '.join(f'{k.lower()} {v}' for k, v in counts))
    return notes


def alarm_states(run: RunData, start: int, end: int) -> list[tuple[int, int]]:
    """
    (stamp, level) steps of the alarm state in [start, end).

    The compliance monitor's status level when it is recorded, else the worst last level over
    all statuses.

    """
    entries = sorted((d['stamp_ns'], d['name'], d['level']) for d in run.diagnostics)
    if any(name.startswith(MONITOR_PREFIX) for _, name, _ in entries):
        entries = [e for e in entries if e[1].startswith(MONITOR_PREFIX)]
    last: dict[str, int] = {}
    steps: list[tuple[int, int]] = []
    for stamp, name, level in entries:
        if stamp >= end:
            break
        last[name] = level
        worst = max(last.values())
        if steps and steps[-1][0] == stamp:
            steps[-1] = (stamp, worst)
        elif not steps or steps[-1][1] != worst:
            steps.append((stamp, worst))
    return [(max(t, start), level) for k, (t, level) in enumerate(steps)
            if k + 1 >= len(steps) or steps[k + 1][0] > start]


def alarm_spans(run: RunData, start: int, end: int) -> list[tuple[int, int, int]]:
    """(t0, t1, level) spans of WARN, ERROR or STALE alarm state, times in ns."""
    steps = alarm_states(run, start, end)
    spans = []
    for k, (t, level) in enumerate(steps):
        t_next = steps[k + 1][0] if k + 1 < len(steps) else end
        if level in (1, 2, 3) and t_next > t:
            spans.append((t, t_next, level))
    return spans


TABLE_COLUMNS = [
    ('#', 'index', '{}'), ('train', 'train', '{}'), ('km/h', 'speed_kmh', '{:.1f}'),
    ('axles', None, None), ('late', None, None),
    ('peak a (m/s^2)', 'peak_acceleration_m_per_s2', '{:.3f}'),
    ('at (s after entry)', None, None),
    ('exact a', 'exact_peak_acceleration_m_per_s2', '{:.3f}'),
    ('a limit', 'acceleration_limit_m_per_s2', '{:g}'),
    ('a margin', 'acceleration_margin_m_per_s2', '{:+.3f}'),
    ('peak w (mm)', None, None), ('w limit (mm)', None, None),
    ('lost samples', 'missing_samples', '{}'),
    ('monitor', 'monitor_verdict', '{}'), ('streams', 'stream_verdict', '{}'),
]


def _cell(row: PassageSummary, header: str, attr: Optional[str], fmt: Optional[str]) -> str:
    if header == 'axles':
        return f'{row.axles_received}/{row.axles_announced}'
    if header == 'late':  # the simulator's count when recorded, else the recorder's
        return str(row.simulator_late_axles if row.simulator_late_axles is not None
                   else row.axles_late)
    if header == 'at (s after entry)':
        return _num(row.time_of_peak_acceleration_s - row.first_entry_s, '{:.3f}')
    if header == 'peak w (mm)':
        return _num(row.peak_displacement_m * 1e3, '{:.2f}')
    if header == 'w limit (mm)':
        return _num(row.displacement_limit_m * 1e3, '{:.2f}')
    value = getattr(row, attr)
    return _num(value, fmt) if isinstance(value, float) else fmt.format(value)


def _num(value: float, fmt: str) -> str:
    return '-' if value is None or (isinstance(value, float) and math.isnan(value)) \
        else fmt.format(value)


def format_table(rows: list[PassageSummary]) -> str:
    """Format the summary as a Markdown table."""
    headers = [h for h, _, _ in TABLE_COLUMNS]
    lines = ['| ' + ' | '.join(headers) + ' |', '|' + '---|' * len(headers)]
    for row in rows:
        lines.append('| ' + ' | '.join(_cell(row, h, a, f) for h, a, f in TABLE_COLUMNS) + ' |')
    return '\n'.join(lines)
