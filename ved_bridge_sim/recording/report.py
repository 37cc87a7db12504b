"""
``ved-bridge report FILE``: summary table, plots and CSV of a recorded run (no rclpy).

Decodes the suite's topics (docs/ARCHITECTURE.md) with ``mcap_ros2`` from the schemas stored in
the file, so it works on recordings made by other tools (rosbag2, Foxglove) that use the same
topics and types. Passages come from ``/train/passage`` (else from the peaks or verdicts, else
the whole stream is one passage); each sample belongs to the passage whose first axle entered
last before it.

Written to ``<stem>_report/`` next to the file: ``summary.csv`` and ``summary.md`` (per passage:
train, speed, axles announced / received / late, peak acceleration and displacement with their
times from the streams, the simulator's exact peaks, limits, margins, the monitor's verdict and
the verdict of the recorded streams), ``passage_<n>.png`` (acceleration and displacement vs time
with the limit lines and the monitor's alarm state), ``peaks.png`` (peak vs passage), one CSV
per stream and ``summary.json`` (the rows, the notes and the file's integrity).

A passage must be covered by both streams from its first entry to its last exit plus the free
vibration: samples missing at its start, its end or in gaps are lost, and such a passage is
``incomplete`` from the streams. A file with damaged chunks is read without them
(:func:`.reading.open_recording`) and the report says it is damaged. Everything is written to
a staging folder first and moved in, so a full disk leaves no partial report.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
from dataclasses import dataclass, field
import json
import math
import os
from pathlib import Path
import shutil
import sys
from typing import Any, Optional, Sequence

import numpy as np

from .. import contract as c
from ..contract import NS_PER_S
from ..physics.eurocode import acceleration_limit_m_per_s2
from ..physics.trains import Train
from ..physics.units import kmh_to_m_per_s, m_per_s_to_kmh
from . import suite
from .reading import iter_decoded, open_recording, Recording, RecordingInputError

NS = NS_PER_S  # the name demo.py imports
LEVEL_NAMES = c.LEVEL_NAMES
DEFAULT_ACCELERATION_LIMIT = acceleration_limit_m_per_s2('ballasted')
DEFAULT_LATE_THRESHOLD_S = 0.2
PARAMETER_EVENT_TYPE = c.PARAMETER_EVENT_TYPE
DAMAGED_EXIT_CODE = 3  # the report was written, from a file with damaged chunks dropped


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def _passage_length_m(msg: Any) -> float:
    """First to last axle [m] of a ``/train/passage`` message; 0 when it is malformed."""
    count = len(msg.name)
    if count == 0 or not (len(msg.position) == len(msg.velocity) == len(msg.effort) == count):
        return 0.0
    try:
        trains = {c.split_axle_name(name)[0] for name in msg.name}
        if len(trains) != 1:
            return 0.0
        return float(Train(trains.pop(), [-float(x) for x in msg.position],
                           list(msg.effort)).length_m)
    except ValueError:
        return 0.0


def _float(text: Any) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


@dataclass
class Stream:
    """A sampled stream: stamps and receive times [ns], values as published (z up)."""

    stamp_ns: list[int] = field(default_factory=list)
    log_ns: list[int] = field(default_factory=list)
    value: list[float] = field(default_factory=list)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(stamps in ns as int64, values) sorted by stamp."""
        t = np.asarray(self.stamp_ns, dtype=np.int64)
        v = np.asarray(self.value, dtype=float)
        order = np.argsort(t, kind='stable')
        return t[order], v[order]


@dataclass
class Passage:
    """One passage as announced on ``/train/passage`` (or inferred)."""

    first_entry_ns: int
    train: str
    axle_count: int
    speed_m_per_s: float
    length_m: float = 0.0  # first to last axle

    def last_entry_ns(self) -> int:
        """Entry instant of the last axle [ns] (the first's without a length or speed)."""
        if not (self.length_m > 0.0 and self.speed_m_per_s > 0.0):
            return self.first_entry_ns
        return self.first_entry_ns + int(round(self.length_m / self.speed_m_per_s * NS_PER_S))


@dataclass
class RunData:
    """Everything the report uses, decoded from one file."""

    path: Path
    acceleration: Stream = field(default_factory=Stream)
    displacement: Stream = field(default_factory=Stream)
    passages: list[Passage] = field(default_factory=list)
    axle_events: list[dict[str, Any]] = field(default_factory=list)
    peaks: list[dict[str, Any]] = field(default_factory=list)
    verdicts: list[dict[str, Any]] = field(default_factory=list)
    diagnostics: list[dict[str, Any]] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    ignored_topics: dict[str, str] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    node_parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    parameter_changes: list[dict[str, Any]] = field(default_factory=list)

    def latency_budget_s(self) -> Optional[float]:
        """The simulator's latency budget [s] if its parameters were recorded."""
        for values in self.node_parameters.values():
            if isinstance(values.get('latency_budget_s'), (int, float)):
                return float(values['latency_budget_s'])
        return None


def _level(value: Any) -> int:
    """A DiagnosticStatus level (a ``byte``: int, or bytes in some decoders)."""
    return value[0] if isinstance(value, (bytes, bytearray)) else int(value)


def _status_values(status: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def _parameter_value(value: Any) -> Any:
    """The Python value of an rcl_interfaces/ParameterValue (by its type field)."""
    fields = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
              5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
              8: 'double_array_value', 9: 'string_array_value'}
    kind = _level(value.type)
    if kind not in fields:
        return None
    result = getattr(value, fields[kind])
    return list(result) if kind >= 5 else result


def load_run(recording: Recording) -> RunData:
    """Decode the suite's topics of an open recording; other topics are listed as ignored."""
    run = RunData(recording.path, metadata=recording.metadata(),
                  counts=recording.message_counts(),
                  node_parameters=recording.node_parameters())
    channels = recording.channels()
    usable = []
    for topic, (channel, schema) in channels.items():
        expected = suite.TOPIC_TYPES.get(topic)
        found = schema.name if schema else '(no schema)'
        if topic == suite.PARAMETER_EVENTS and found == PARAMETER_EVENT_TYPE:
            usable.append(topic)
        elif expected is None:
            run.ignored_topics[topic] = f'not a suite topic ({found})'
        elif found != expected:
            run.ignored_topics[topic] = f'type {found}, expected {expected}'
        elif topic != suite.CLOCK:
            usable.append(topic)
    for item in iter_decoded(recording, usable, run.errors):
        msg, topic = item.message, item.topic
        if topic == suite.ACCELERATION:
            run.acceleration.stamp_ns.append(_stamp_ns(msg.header.stamp))
            run.acceleration.log_ns.append(item.log_time_ns)
            run.acceleration.value.append(float(msg.linear_acceleration.z))
        elif topic == suite.DISPLACEMENT:
            run.displacement.stamp_ns.append(_stamp_ns(msg.header.stamp))
            run.displacement.log_ns.append(item.log_time_ns)
            run.displacement.value.append(float(msg.point.z))
        elif topic == suite.PASSAGE:
            names = list(msg.name)
            length_m = _passage_length_m(msg)
            train = names[0].split(c.AXLE_SEPARATOR)[0] if names else '?'
            speed = float(msg.velocity[0]) if len(msg.velocity) else math.nan
            run.passages.append(Passage(_stamp_ns(msg.header.stamp), train, len(names), speed,
                                        length_m))
        elif topic == suite.AXLE_EVENTS:
            for k, name in enumerate(msg.name):
                run.axle_events.append({
                    'stamp_ns': _stamp_ns(msg.header.stamp), 'log_ns': item.log_time_ns,
                    'name': name,
                    'speed_m_per_s': float(msg.velocity[k]) if k < len(msg.velocity) else math.nan,
                    'load_n': float(msg.effort[k]) if k < len(msg.effort) else math.nan})
        elif topic in (suite.PASSAGE_PEAKS, suite.VERDICT):
            for status in msg.status:
                entry = _status_values(status)
                entry['_stamp_ns'] = _stamp_ns(msg.header.stamp)
                entry['_level'] = _level(status.level)
                entry['_message'] = status.message
                (run.peaks if topic == suite.PASSAGE_PEAKS else run.verdicts).append(entry)
        elif topic == suite.PARAMETER_EVENTS:
            for parameter in msg.changed_parameters:
                run.parameter_changes.append({
                    'stamp_ns': _stamp_ns(msg.stamp), 'node': msg.node,
                    'name': parameter.name, 'value': _parameter_value(parameter.value)})
        elif topic == suite.DIAGNOSTICS:
            for status in msg.status:
                level = _level(status.level)
                run.diagnostics.append({
                    'stamp_ns': _stamp_ns(msg.header.stamp), 'log_ns': item.log_time_ns,
                    'name': status.name, 'level': level, 'message': status.message,
                    'values': _status_values(status)})
    if not run.passages:
        stamps = sorted({e['_stamp_ns'] for e in run.peaks + run.verdicts})
        for stamp in stamps:
            entry = next(e for e in run.verdicts + run.peaks if e['_stamp_ns'] == stamp)
            speed_kmh = _float(entry.get(c.SPEED_KEY))
            run.passages.append(Passage(stamp, entry.get(c.TRAIN_KEY, '?'), 0,
                                        kmh_to_m_per_s(speed_kmh)))
    run.passages.sort(key=lambda p: p.first_entry_ns)
    unique = []
    for passage in run.passages:  # a latched passage can be recorded twice
        if not unique or unique[-1].first_entry_ns != passage.first_entry_ns:
            unique.append(passage)
    run.passages = unique
    return run


# ---------------------------------------------------------------------------------- analysis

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
    The deck span and the free-vibration time the monitor follows (2 / n0, its rule), from
    the recorded parameters of the nodes: a node's ``scenario_file`` (if it can be read here),
    else ``span_m`` and ``first_frequency_hz``. Unknown: the passage ends at its last axle's
    entry (a lower bound).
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
    return DeckExtent(None, 0.0, 'no span recorded: passages end at their last axle\'s entry')


def _nominal_period_ns(stream: Stream) -> float:
    """The stream's sampling period [ns]: the median spacing of its stamps (0 if unknown)."""
    t = np.unique(np.asarray(stream.stamp_ns, dtype=np.int64))
    return float(np.median(np.diff(t))) if t.size > 2 else 0.0


def _coverage(stream: Stream, name: str, window: tuple[int, int], cover: tuple[int, int],
              period_ns: float) -> tuple[int, str]:
    """
    Samples lost and why: gaps inside the passage's ``window`` [start, end) ns, and the slots
    of ``cover`` (first entry to last exit plus free vibration) before the stream's first
    sample and after its last one (a stream that starts late or stops early).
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


def _windows(run: RunData) -> list[tuple[Optional[Passage], int, int]]:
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
        a_limit = acceleration_limit if acceleration_limit is not None else _float(
            (verdict or {}).get(c.ACCELERATION_LIMIT_KEY, DEFAULT_ACCELERATION_LIMIT))
        w_limit = displacement_limit if displacement_limit is not None else _float(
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
        speed = m_per_s_to_kmh(passage.speed_m_per_s) if passage else _float(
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
            exact_peak_acceleration_m_per_s2=_float(
                (peaks or {}).get(c.PEAK_ACCELERATION_KEY)),
            exact_peak_displacement_m=_float((peaks or {}).get(c.PEAK_DISPLACEMENT_KEY)),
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
    first = _float(before[-1]) if before else 0.0
    last = _float(until[-1]) if until else first
    return int(max(last - first, 0.0)) if math.isfinite(last - first) else None


def simulator_notes(run: RunData) -> list[str]:
    """
    What the simulator itself counted (its last status on /diagnostics): samples published
    against samples recorded up to that status, late, rejected and duplicate axle events.

    """
    statuses = [d for d in run.diagnostics if d['name'].startswith(SIMULATOR_PREFIX)
                and c.SAMPLES_PUBLISHED_KEY in d.get('values', {})]
    if not statuses:
        return []
    last = max(statuses, key=lambda d: d['log_ns'])
    values = last['values']
    published = int(_float(values.get(c.SAMPLES_PUBLISHED_KEY)))
    recorded = sum(1 for t in run.acceleration.log_ns if t <= last['log_ns'])
    lost = max(published - recorded, 0)
    notes = [f'simulator (status at {last["stamp_ns"] / NS_PER_S:.3f} s): {published} '
             f'acceleration samples published, {recorded} recorded by then '
             f'({lost} missing from the file)']
    counts = [(key, values[key]) for key in c.SIMULATOR_EVENT_KEYS if key in values]
    if counts:
        notes.append('simulator: ' + ', '.join(f'{k.lower()} {v}' for k, v in counts))
    return notes


# ----------------------------------------------------------------------------------- output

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
    """The summary as a Markdown table."""
    headers = [h for h, _, _ in TABLE_COLUMNS]
    lines = ['| ' + ' | '.join(headers) + ' |', '|' + '---|' * len(headers)]
    for row in rows:
        lines.append('| ' + ' | '.join(_cell(row, h, a, f) for h, a, f in TABLE_COLUMNS) + ' |')
    return '\n'.join(lines)


def _write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> None:
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        writer.writerows(rows)


def write_csv_exports(run: RunData, rows: list[PassageSummary], folder: Path) -> list[Path]:
    """One CSV per stream plus summary.csv; returns the paths."""
    out = []
    for name, stream, column in (('acceleration', run.acceleration, 'acceleration_z_m_per_s2'),
                                 ('displacement', run.displacement, 'displacement_z_m')):
        path = folder / f'{name}.csv'
        _write_csv(path, ['stamp_s', 'log_time_s', column],
                   [[s / NS_PER_S, lg / NS_PER_S, v] for s, lg, v in
                    zip(stream.stamp_ns, stream.log_ns, stream.value)])
        out.append(path)
    path = folder / 'axle_events.csv'
    _write_csv(path, ['stamp_s', 'log_time_s', 'axle', 'speed_m_per_s', 'load_n'],
               [[e['stamp_ns'] / NS_PER_S, e['log_ns'] / NS_PER_S, e['name'], e['speed_m_per_s'],
                 e['load_n']] for e in run.axle_events])
    out.append(path)
    path = folder / 'passages.csv'
    _write_csv(path, ['first_entry_s', 'train', 'axle_count', 'speed_m_per_s'],
               [[p.first_entry_ns / NS_PER_S, p.train, p.axle_count, p.speed_m_per_s]
                for p in run.passages])
    out.append(path)
    for name, entries in (('passage_peaks', run.peaks), ('verdicts', run.verdicts)):
        keys = sorted({k for e in entries for k in e if not k.startswith('_')})
        path = folder / f'{name}.csv'
        _write_csv(path, ['stamp_s', 'level'] + keys,
                   [[e['_stamp_ns'] / NS_PER_S, LEVEL_NAMES.get(e['_level'], e['_level'])]
                    + [e.get(k, '') for k in keys] for e in entries])
        out.append(path)
    path = folder / 'diagnostics.csv'
    _write_csv(path, ['stamp_s', 'log_time_s', 'name', 'level', 'message'],
               [[d['stamp_ns'] / NS_PER_S, d['log_ns'] / NS_PER_S, d['name'],
                 LEVEL_NAMES.get(d['level'], d['level']), d['message']]
                for d in run.diagnostics])
    out.append(path)
    path = folder / 'summary.csv'
    fields = [f for f in PassageSummary.__dataclass_fields__]
    _write_csv(path, fields, [[getattr(r, f) for f in fields] for r in rows])
    out.append(path)
    return out


MONITOR_PREFIX = c.MONITOR_NODE
SIMULATOR_PREFIX = c.SIMULATOR_NODE


def _alarm_states(run: RunData, start: int, end: int) -> list[tuple[int, int]]:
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


def _alarm_spans(run: RunData, start: int, end: int) -> list[tuple[int, int, int]]:
    """(t0, t1, level) spans of WARN, ERROR or STALE alarm state, times in ns."""
    steps = _alarm_states(run, start, end)
    spans = []
    for k, (t, level) in enumerate(steps):
        t_next = steps[k + 1][0] if k + 1 < len(steps) else end
        if level in (1, 2, 3) and t_next > t:
            spans.append((t, t_next, level))
    return spans


def write_plots(run: RunData, rows: list[PassageSummary], folder: Path) -> list[Path]:
    """passage_<n>.png for every passage and peaks.png; returns the paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    colours = {1: '#f2c14e', 2: '#e4572e', 3: '#9e9e9e'}
    out = []
    for row in rows:
        fig, (ax_a, ax_w, ax_s) = plt.subplots(
            3, 1, sharex=True, figsize=(9, 7), gridspec_kw={'height_ratios': [3, 3, 1]})
        origin = row.first_entry_s
        for ax, stream, scale, limit, label in (
                (ax_a, run.acceleration, 1.0, row.acceleration_limit_m_per_s2,
                 'acceleration z (m/s$^2$)'),
                (ax_w, run.displacement, 1e3, row.displacement_limit_m * 1e3,
                 'displacement z (mm)')):
            t, v = stream.arrays()
            mask = (t >= row.start_ns) & (t < row.end_ns)
            ax.plot(t[mask] / NS_PER_S - origin, v[mask] * scale, lw=0.8, color='#1f4e79')
            if not math.isnan(limit):
                for sign in (1, -1):
                    ax.axhline(sign * limit, color='#e4572e', ls='--', lw=1.0)
                ax.text(0.995, 0.98, f'limit ±{limit:g}', transform=ax.transAxes,
                        ha='right', va='top', fontsize=8, color='#e4572e')
            for lo, hi, level in _alarm_spans(run, row.start_ns, row.end_ns):
                ax.axvspan(lo / NS_PER_S - origin, hi / NS_PER_S - origin,
                           color=colours[level], alpha=0.2, lw=0)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        ax_a.set_title(f'passage {row.index}: {row.train} at {row.speed_kmh:.1f} km/h - '
                       f'monitor {row.monitor_verdict}, streams {row.stream_verdict} '
                       '(shaded: WARN / ERROR)', fontsize=10)
        states = _alarm_states(run, row.start_ns, row.end_ns)
        if states:
            states.append((row.end_ns, states[-1][1]))
            ax_s.step([t / NS_PER_S - origin for t, _ in states], [lv for _, lv in states],
                      where='post', color='#e4572e')
        ax_s.set_yticks(list(LEVEL_NAMES), list(LEVEL_NAMES.values()), fontsize=7)
        ax_s.set_ylim(-0.5, 3.5)
        ax_s.set_ylabel('monitor', fontsize=8)
        ax_s.grid(alpha=0.3)
        ax_s.set_xlabel('time after first axle entry (s)')
        fig.tight_layout()
        path = folder / f'passage_{row.index}.png'
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    fig, (ax_a, ax_w) = plt.subplots(1, 2, figsize=(10, 4))
    index = [r.index for r in rows]
    ax_a.plot(index, [r.peak_acceleration_m_per_s2 for r in rows], 'o-', label='recorded')
    ax_a.plot(index, [r.exact_peak_acceleration_m_per_s2 for r in rows], 'x',
              label='exact (simulator)')
    ax_a.plot(index, [r.acceleration_limit_m_per_s2 for r in rows], 'r--', label='limit')
    ax_a.set_ylabel('peak |acceleration| (m/s$^2$)')
    ax_w.plot(index, [r.peak_displacement_m * 1e3 for r in rows], 'o-', label='recorded')
    ax_w.plot(index, [r.exact_peak_displacement_m * 1e3 for r in rows], 'x',
              label='exact (simulator)')
    ax_w.plot(index, [r.displacement_limit_m * 1e3 for r in rows], 'r--', label='limit')
    ax_w.set_ylabel('peak |displacement| (mm)')
    for ax in (ax_a, ax_w):
        ax.set_xlabel('passage')
        ax.set_xticks(index)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = folder / 'peaks.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    out.append(path)
    return out


@dataclass
class ReportResult:
    """What :func:`make_report` wrote."""

    folder: Path
    rows: list[PassageSummary]
    table: str
    files: list[Path]
    notes: list[str]
    integrity: Any = None


def make_report(path: Path, output_dir: Optional[Path] = None,
                acceleration_limit: Optional[float] = None,
                displacement_limit: Optional[float] = None,
                late_threshold_s: Optional[float] = None, plots: bool = True) -> ReportResult:
    """
    Read a recording and write the report folder.

    Raises
    ------
    RecordingInputError
        Bad file (not MCAP, truncated, no summary, empty) or no suite stream in it.

    """
    path = Path(path)
    for name, value, low in (('acceleration limit (m/s^2)', acceleration_limit, 'gt'),
                             ('displacement limit (m)', displacement_limit, 'gt'),
                             ('late threshold (s)', late_threshold_s, 'ge')):
        if value is not None and not (math.isfinite(value) and (
                value > 0.0 if low == 'gt' else value >= 0.0)):
            rule = '> 0' if low == 'gt' else '>= 0'
            raise ValueError(f'{name} must be finite and {rule}, got {value!r}')
    with open_recording(path) as recording:
        run = load_run(recording)
        integrity = recording.integrity
    notes = [] if integrity.ok else [integrity.line(path)]
    if integrity.chunks_without_crc:
        notes.append(f'{integrity.chunks_without_crc} of {integrity.chunks} chunks have no CRC '
                     '(written without one): their data cannot be checked')
    notes += [f'ignored {t}: {why}' for t, why in sorted(run.ignored_topics.items())]
    notes += [f'could not decode {t}: {why}' for t, why in sorted(run.errors.items())]
    notes += simulator_notes(run)
    notes += [f'parameter changed at {c["stamp_ns"] / NS_PER_S:.3f} s: {c["node"]} {c["name"]} = '
              f'{c["value"]!r}' for c in run.parameter_changes]
    if not (run.acceleration.value or run.displacement.value or run.verdicts or run.peaks):
        found = ', '.join(f'{t} ({n})' for t, n in sorted(run.counts.items())) or 'none'
        raise RecordingInputError(
            f'{path}: no acceleration, displacement, peaks or verdict messages of the suite '
            f'(topics {suite.ACCELERATION}, {suite.DISPLACEMENT}, {suite.VERDICT} with their '
            f'contract types); topics found: {found}' + (f'; {"; ".join(notes)}' if notes else ''))
    rows = summarise(run, acceleration_limit, displacement_limit, late_threshold_s,
                     integrity.damaged_spans_ns)
    for row in rows:
        if row.stream_incomplete_reason:
            notes.append(f'passage {row.index}: streams incomplete: '
                         f'{row.stream_incomplete_reason}')
        if row.monitor_incomplete_reason:
            notes.append(f'passage {row.index}: monitor {row.monitor_verdict}: '
                         f'{row.monitor_incomplete_reason}')
    folder = Path(output_dir) if output_dir else path.with_name(f'{path.stem}_report')
    table = format_table(rows)
    with _AtomicFolder(folder) as staging:
        files = write_csv_exports(run, rows, staging)
        if plots:
            files += write_plots(run, rows, staging)
        summary_md = staging / 'summary.md'
        summary_md.write_text('\n'.join(_summary_header(path, run, integrity) + [table, '']
                                        + [f'- {n}' for n in notes]) + '\n')
        summary_json = staging / 'summary.json'
        summary_json.write_text(json.dumps(_json_safe({
            'file': str(path), 'integrity': integrity.as_dict(), 'notes': notes,
            'passages': [dataclasses.asdict(r) for r in rows]}), indent=1) + '\n')
        files += [summary_md, summary_json]
    files = [folder / f.name for f in files]
    return ReportResult(folder, rows, table, files, notes, integrity)


def _json_safe(value: Any) -> Any:
    """NaN and infinities as null (JSON has none)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


class _AtomicFolder:
    """
    Write a report into a hidden staging folder next to ``folder``, then move each file in
    (renames: no space needed); on any error the staging folder is removed, and the error is
    raised as :class:`ReportWriteError` naming the file, so no partial output is left.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.staging = folder.with_name(f'.{folder.name}.tmp-{os.getpid()}')

    def __enter__(self) -> Path:
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            self.staging.mkdir()
        except OSError as err:
            raise ReportWriteError(f'cannot write the report to {err.filename or self.folder}'
                                   f': {err.strerror}') from None
        return self.staging

    def __exit__(self, kind, error, _traceback) -> bool:
        try:
            if kind is None:
                for item in sorted(self.staging.iterdir()):
                    os.replace(item, self.folder / item.name)
        except OSError as err:
            error = err
        finally:
            shutil.rmtree(self.staging, ignore_errors=True)
        if isinstance(error, OSError):
            raise ReportWriteError(f'cannot write the report file '
                                   f'{error.filename or self.folder}: {error.strerror or error}; '
                                   'nothing was written') from None
        return False


class ReportWriteError(RecordingInputError):
    """The report could not be written (disk full, no permission)."""


def _summary_header(path: Path, run: RunData, integrity: Any) -> list[str]:
    header = [f'# Report of {path.name}', '']
    if not integrity.ok:
        header += [f'**DAMAGED FILE**: {integrity.line(path.name)}', '']
    provenance = run.metadata.get(suite.PROVENANCE_RECORD, {})
    if provenance:
        header += [f'Recorded {provenance.get("start_time_utc", "?")} on '
                   f'{provenance.get("host", "?")} with ved_bridge_sim '
                   f'{provenance.get("package_version", "?")}; run configuration SHA-256 '
                   f'{provenance.get("run_config_sha256", "?")[:16]}...', '']
    return header


# ------------------------------------------------------------------------------------ command

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``ved-bridge report``."""
    parser.add_argument('file', type=Path, help='MCAP recording of the suite\'s topics')
    parser.add_argument('-o', '--output-dir', type=Path, default=None,
                        help='report folder (default: <stem>_report next to the file)')
    parser.add_argument('--acceleration-limit', type=float, default=None,
                        help='limit in m/s^2 (default: the monitor\'s, else 3.5)')
    parser.add_argument('--displacement-limit', type=float, default=None,
                        help='limit in m (default: the monitor\'s, else none)')
    parser.add_argument('--late-threshold', type=float, default=None, metavar='SECONDS',
                        help='an axle event recorded later than this after its stamp is late '
                             '(default: the simulator\'s latency budget, else 0.2)')
    parser.add_argument('--no-plots', action='store_true', help='tables and CSV only')


def run(args: argparse.Namespace) -> int:
    """Run ``ved-bridge report``: 0 when the report was written, 1 for a bad file."""
    try:
        result = make_report(args.file, args.output_dir, args.acceleration_limit,
                             args.displacement_limit, args.late_threshold, not args.no_plots)
    except ValueError as err:
        print(f'report: {err}', file=sys.stderr)
        return 2
    except RecordingInputError as err:
        print(f'report: {err}', file=sys.stderr)
        return 1
    print(result.table)
    for note in result.notes:
        print(f'note: {note}')
    print(f'report: {result.folder}')
    for path in result.files:
        if path.suffix == '.png':
            print(f'  plot: {path}')
    if not result.integrity.ok:
        print(f'report: {result.integrity.line(args.file)}', file=sys.stderr)
        return DAMAGED_EXIT_CODE
    return 0


def main(argv: Optional[list[str]] = None) -> int:
    """Stand-alone entry point (``python -m ved_bridge_sim.recording.report``)."""
    parser = argparse.ArgumentParser(prog='ved-bridge report', description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
