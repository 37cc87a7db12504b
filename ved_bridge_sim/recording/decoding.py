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
Decoding a recorded run for the report: the suite's topics of an MCAP file as plain data.

Decodes with ``mcap_ros2`` from the schemas stored in the file, so it works on recordings made
by other tools (rosbag2, Foxglove) that use the same topics and types (docs/ARCHITECTURE.md).
Passages come from ``/train/passage`` (else from the peaks or verdicts). The twin's topics
(measured and predicted acceleration, detector pulses, ``/twin/passage``) are decoded beside
them. No rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Optional

import numpy as np

from . import suite
from .reading import iter_decoded, Recording

from .. import contract as c
from ..contract import layouts
from ..contract.records import entry_instant_ns
from ..physics.units import kmh_to_m_per_s

PARAMETER_EVENT_TYPE = c.PARAMETER_EVENT_TYPE
# a viaduct's span topics (contract.VIADUCT_TOPICS): its peaks and verdicts by span, decoded;
# the streams of spans >= 2 are known, not summarised (the span rows use the exact peaks)
SPAN_PEAKS_TOPICS = {c.span_topic_name(c.PASSAGE_PEAKS.name, k): k
                     for k in range(2, c.RECORDED_SPANS + 1)}
SPAN_VERDICT_TOPICS = {c.span_topic_name(c.VERDICT.name, k, keep_first=False): k
                       for k in range(1, c.RECORDED_SPANS + 1)}
SPAN_TOPIC_TYPES = {t.name: t.type_name for t in c.VIADUCT_TOPICS}


_stamp_ns = layouts.read_stamp


def float_or_nan(text: Any) -> float:
    """Return the number of a diagnostic value (NaN when it is missing or not a number)."""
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
class RecordedPassage:
    """
    One passage of a recording.

    As described on ``/train/passage``, or inferred from its peaks or verdict (then without
    axles or length).
    """

    first_entry_ns: int
    train: str
    axle_count: int
    speed_m_per_s: float
    length_m: float = 0.0  # first to last axle

    def last_entry_ns(self) -> int:
        """Entry instant of the last axle [ns] (the first's without a length or speed)."""
        if not (self.length_m > 0.0 and self.speed_m_per_s > 0.0):
            return self.first_entry_ns
        return entry_instant_ns(self.first_entry_ns, self.length_m, self.speed_m_per_s)


@dataclass
class RunData:
    """Everything the report uses, decoded from one file."""

    path: Path
    acceleration: Stream = field(default_factory=Stream)
    displacement: Stream = field(default_factory=Stream)
    passages: list[RecordedPassage] = field(default_factory=list)
    axle_events: list[dict[str, Any]] = field(default_factory=list)
    peaks: list[dict[str, Any]] = field(default_factory=list)
    verdicts: list[dict[str, Any]] = field(default_factory=list)
    diagnostics: list[dict[str, Any]] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    ignored_topics: dict[str, str] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    malformed: dict[str, int] = field(default_factory=dict)   # by topic: messages not read
    node_parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    parameter_changes: list[dict[str, Any]] = field(default_factory=list)
    # the twin's topics: streams as published (z up), pulses as (time_ref ns, detector)
    measured: Stream = field(default_factory=Stream)
    predicted: Stream = field(default_factory=Stream)
    pulses: list[tuple[int, str]] = field(default_factory=list)
    twin_passages: list[dict[str, Any]] = field(default_factory=list)
    # a viaduct's spans: peaks of spans >= 2 and every span's verdict, each with '_span'
    span_peaks: list[dict[str, Any]] = field(default_factory=list)
    span_verdicts: list[dict[str, Any]] = field(default_factory=list)

    @property
    def has_suite_streams(self) -> bool:
        """Anything of the simulated graph (streams, peaks or verdicts)."""
        return bool(self.acceleration.value or self.displacement.value or self.verdicts
                    or self.peaks)

    def latency_budget_s(self) -> Optional[float]:
        """Return the simulator's latency budget [s] if its parameters were recorded."""
        for values in self.node_parameters.values():
            if isinstance(values.get('latency_budget_s'), (int, float)):
                return float(values['latency_budget_s'])
        return None


def _level(value: Any) -> int:
    """Return a DiagnosticStatus level (a ``byte``: int, or bytes in some decoders)."""
    return int(layouts.level_of(value))


_status_values = layouts.status_values


def _parameter_value(value: Any) -> Any:
    """Return the Python value of an rcl_interfaces/ParameterValue (by its type field)."""
    fields = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
              5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
              8: 'double_array_value', 9: 'string_array_value'}
    kind = _level(value.type)
    if kind not in fields:
        return None
    result = getattr(value, fields[kind])
    return list(result) if kind >= 5 else result


def _recorded_passage(msg: Any) -> RecordedPassage:
    """
    Decode a ``/train/passage`` message through the contract's layout.

    A malformed one is kept with what can be read of it (its stamp, first name and speed; no
    length).
    """
    try:
        d = layouts.read_passage(msg)
        return RecordedPassage(d.first_entry_ns, d.train_name, d.n_axles, d.speed_m_per_s,
                               float(d.train.length_m))
    except ValueError:
        names = list(msg.name)
        train = names[0].split(c.AXLE_SEPARATOR)[0] if names else '?'
        speed = float(msg.velocity[0]) if len(msg.velocity) else math.nan
        return RecordedPassage(_stamp_ns(msg.header.stamp), train, len(names), speed)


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
        elif topic in SPAN_TOPIC_TYPES and found == SPAN_TOPIC_TYPES[topic]:
            if topic in SPAN_PEAKS_TOPICS or topic in SPAN_VERDICT_TOPICS:
                usable.append(topic)
        elif expected is None:
            run.ignored_topics[topic] = f'not a suite topic ({found})'
        elif found != expected:
            run.ignored_topics[topic] = f'type {found}, expected {expected}'
        elif topic != suite.CLOCK:
            usable.append(topic)
    for item in iter_decoded(recording, usable, run.errors):
        msg, topic = item.message, item.topic
        if topic in (suite.ACCELERATION, suite.MEASURED_ACCELERATION,
                     suite.PREDICTED_ACCELERATION):
            stream = {suite.ACCELERATION: run.acceleration,
                      suite.MEASURED_ACCELERATION: run.measured,
                      suite.PREDICTED_ACCELERATION: run.predicted}[topic]
            stamp, down = layouts.read_acceleration(msg)
            stream.stamp_ns.append(stamp)
            stream.log_ns.append(item.log_time_ns)
            stream.value.append(-down)                  # as published (z up)
        elif topic == suite.WHEEL_DETECTORS:
            detector, pulse_ns = layouts.read_pulse(msg)
            run.pulses.append((pulse_ns, detector))
        elif topic == suite.TWIN_PASSAGE:
            for status in msg.status:
                entry = _status_values(status)
                entry['_stamp_ns'] = _stamp_ns(msg.header.stamp)
                entry['_level'] = _level(status.level)
                entry['_message'] = status.message
                run.twin_passages.append(entry)
        elif topic == suite.DISPLACEMENT:
            stamp, down = layouts.read_displacement(msg)
            run.displacement.stamp_ns.append(stamp)
            run.displacement.log_ns.append(item.log_time_ns)
            run.displacement.value.append(-down)        # as published (z up)
        elif topic == suite.PASSAGE:
            run.passages.append(_recorded_passage(msg))
        elif topic == suite.AXLE_EVENTS:
            try:
                events = layouts.read_axle_events(msg)
            except ValueError as error:
                run.malformed[topic] = run.malformed.get(topic, 0) + 1
                run.errors.setdefault(topic, f'malformed message(s) not counted: {error}')
                continue
            for event in events:
                run.axle_events.append({
                    'stamp_ns': event.stamp_ns, 'log_ns': item.log_time_ns, 'name': event.name,
                    'speed_m_per_s': event.speed_m_per_s, 'load_n': event.load_n})
        elif topic in SPAN_PEAKS_TOPICS or topic in SPAN_VERDICT_TOPICS:
            for status in msg.status:
                entry = _status_values(status)
                entry['_stamp_ns'] = _stamp_ns(msg.header.stamp)
                entry['_level'] = _level(status.level)
                if topic in SPAN_PEAKS_TOPICS:
                    entry['_span'] = SPAN_PEAKS_TOPICS[topic]
                    run.span_peaks.append(entry)
                else:
                    entry['_span'] = SPAN_VERDICT_TOPICS[topic]
                    run.span_verdicts.append(entry)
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
            speed_kmh = float_or_nan(entry.get(c.SPEED_KEY))
            run.passages.append(RecordedPassage(stamp, entry.get(c.TRAIN_KEY, '?'), 0,
                                                kmh_to_m_per_s(speed_kmh)))
    run.passages.sort(key=lambda p: p.first_entry_ns)
    unique = []
    for passage in run.passages:  # a latched passage can be recorded twice
        if not unique or unique[-1].first_entry_ns != passage.first_entry_ns:
            unique.append(passage)
    run.passages = unique
    return run
