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
The field layout of every message type of the contract: which field carries what.

The one module that knows message fields. Readers take any object with the message's
attributes (an rclpy message, or one decoded from MCAP by ``mcap_ros2``) and return records;
writers fill an empty message the caller made (``nodes/conversions.py`` gives rclpy's) and
make its sub-messages through ``make(type_name)``. Readers check the structure (array
lengths, names, keys) and raise ``ValueError``; the values are judged by :mod:`.admission`.

Library values are positive downwards; ROS messages follow REP 103 (z up), so ``z = -w``.
Stamps are ``builtin_interfaces/Time`` (sec, nanosec) of integer ns.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Iterable, Optional, Sequence

from . import (ACCELEROMETER_FRAME, AXLES_EXPECTED_KEY, AXLES_SEEN_KEY, COMPLETE_KEY,
               ENTRANCE_FRAME, INCOMPLETE_REASON_KEY, LEVEL_NAMES, MIDSPAN_FRAME, NS_PER_S,
               PEAK_KEYS, PEAK_SOURCE_KEY, PEAKS_STATUS_NAME, REJECTED_SAMPLES_KEY,
               split_axle_name, VERDICT_KEYS, VERDICT_STATUS_NAME)
from .records import (AxleEvent, PassageDescription, PassagePeaksReport, StatusReport,
                      VerdictReport)

from ..physics.compliance import Level, PassageVerdict
from ..physics.solver import PassagePeaks
from ..physics.trains import Train

Make = Callable[[str], Any]           # a message type name -> an empty message of it
STATUS_TYPE = 'diagnostic_msgs/msg/DiagnosticStatus'
KEY_VALUE_TYPE = 'diagnostic_msgs/msg/KeyValue'
AXES = ('x', 'y', 'z')

# ------------------------------------------------------------------------------------ time


def write_stamp(stamp: Any, stamp_ns: int) -> Any:
    """Set a builtin_interfaces/Time to an integer ns stamp; returns it."""
    stamp.sec, stamp.nanosec = divmod(int(stamp_ns), NS_PER_S)
    return stamp


def read_stamp(stamp: Any) -> int:
    """Integer ns of a builtin_interfaces/Time."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


# ------------------------------------------------------------------------------ axle events

def write_axle_event(msg: Any, event: AxleEvent) -> Any:
    """``/train/axle_events`` (sensor_msgs/JointState): one axle at the entrance."""
    write_stamp(msg.header.stamp, event.stamp_ns)
    msg.header.frame_id = ENTRANCE_FRAME
    msg.name = [event.name]
    msg.position = [0.0]
    msg.velocity = [float(event.speed_m_per_s)]
    msg.effort = [float(event.load_n)]
    return msg


def read_axle_events(msg: Any) -> list[AxleEvent]:
    """
    Read the axle events of one JointState (normally one).

    Raises
    ------
    ValueError
        For a malformed message (array lengths, names); values are not judged here.

    """
    count = len(msg.name)
    if count == 0 or len(msg.velocity) != count or len(msg.effort) != count:
        raise ValueError(f'axle event needs name, velocity and effort of equal non-zero length, '
                         f'got {count}, {len(msg.velocity)}, {len(msg.effort)}')
    stamp = read_stamp(msg.header.stamp)
    events = []
    for name, speed, load in zip(msg.name, msg.velocity, msg.effort):
        train, index = split_axle_name(name)
        events.append(AxleEvent(train, index, stamp, float(load), float(speed)))
    return events


# --------------------------------------------------------------------------------- passages

def write_passage(msg: Any, passage: PassageDescription) -> Any:
    """``/train/passage`` (JointState): per axle its name, -offset [m], speed, load."""
    write_stamp(msg.header.stamp, passage.first_entry_ns)
    msg.header.frame_id = ENTRANCE_FRAME
    train = passage.train
    msg.name = [event.name for event in passage.axle_events()]
    msg.position = [-float(x) for x in train.axle_offsets_m]
    msg.velocity = [float(passage.speed_m_per_s)] * train.n_axles
    msg.effort = [float(p) for p in train.axle_loads_n]
    return msg


def read_passage(msg: Any) -> PassageDescription:
    """Parse ``/train/passage``; ValueError for a malformed message."""
    count = len(msg.name)
    if count == 0 or not (len(msg.position) == len(msg.velocity) == len(msg.effort) == count):
        raise ValueError('passage needs name, position, velocity and effort of equal length')
    trains = {split_axle_name(name)[0] for name in msg.name}
    if len(trains) != 1:
        raise ValueError(f'passage mixes trains {sorted(trains)}')
    train = Train(trains.pop(), [-float(x) for x in msg.position], list(msg.effort))
    return PassageDescription(train, read_stamp(msg.header.stamp), float(msg.velocity[0]))


# ---------------------------------------------------------------------------------- streams

def write_acceleration(msg: Any, stamp_ns: int, acceleration_m_per_s2: float,
                       frame_id: str = MIDSPAN_FRAME, axis: str = 'z') -> Any:
    """
    Write one acceleration sample into a sensor_msgs/Imu.

    Positive downwards in, positive up on ``axis`` out: the simulator's stream, and the
    twin's measured and predicted ones
    (``frame_id`` ACCELEROMETER_FRAME); orientation and angular velocity flagged absent.

    """
    write_stamp(msg.header.stamp, stamp_ns)
    msg.header.frame_id = frame_id
    msg.orientation_covariance[0] = -1.0
    msg.angular_velocity_covariance[0] = -1.0
    setattr(msg.linear_acceleration, axis, -float(acceleration_m_per_s2))
    return msg


def read_acceleration(msg: Any, axis: str = 'z') -> tuple[int, float]:
    """(stamp ns, acceleration positive downwards [m/s^2]) of an Imu."""
    return read_stamp(msg.header.stamp), -float(getattr(msg.linear_acceleration, axis))


def write_displacement(msg: Any, stamp_ns: int, displacement_m: float,
                       frame_id: str = MIDSPAN_FRAME) -> Any:
    """geometry_msgs/PointStamped of one displacement sample (down in, ``point.z`` up out)."""
    write_stamp(msg.header.stamp, stamp_ns)
    msg.header.frame_id = frame_id
    msg.point.z = -float(displacement_m)
    return msg


def read_displacement(msg: Any) -> tuple[int, float]:
    """(stamp ns, displacement positive downwards [m]) of a PointStamped."""
    return read_stamp(msg.header.stamp), -float(msg.point.z)


# ---------------------------------------------------------------------- wheel detectors

def write_pulse(msg: Any, detector: str, pulse_ns: int, received_ns: int) -> Any:
    """
    sensor_msgs/TimeReference of one wheel-detector pulse.

    ``time_ref`` the pulse on the detector clock, ``source`` the detector's name,
    ``header.stamp`` when it was received.
    """
    write_stamp(msg.header.stamp, received_ns)
    write_stamp(msg.time_ref, pulse_ns)
    msg.source = detector
    return msg


def read_pulse(msg: Any) -> tuple[str, int]:
    """(detector name, pulse instant on the detector clock [ns])."""
    return str(msg.source), read_stamp(msg.time_ref)


# ------------------------------------------------------------------------------ diagnostics

def level_byte(level: Level) -> bytes:
    """DiagnosticStatus.level of a level, as rclpy takes it (a byte)."""
    return bytes([int(level)])


def level_of(value: bytes | int) -> Level:
    """Return the Level of a DiagnosticStatus.level (bytes in rclpy, int from some decoders)."""
    return Level(value[0] if isinstance(value, (bytes, bytearray)) else int(value))


def level_named(name: str) -> Level:
    """Return the Level called ``name`` (OK, WARN, ERROR, STALE)."""
    return Level({text: level for level, text in LEVEL_NAMES.items()}[name])


def status_values(status: Any) -> dict[str, str]:
    """Return the key/values of a DiagnosticStatus."""
    return {kv.key: kv.value for kv in status.values}


def number(value: Optional[float]) -> str:
    """Format a number as a diagnostic value (full precision; 'nan' when unknown)."""
    return 'nan' if value is None or not math.isfinite(value) else repr(float(value))


def short_number(value: float, digits: int = 10) -> str:
    """Format a number as a diagnostic value at ``digits`` significant digits ('nan': unknown)."""
    return f'{value:.{digits}g}' if math.isfinite(value) else 'nan'


def _key_values(make: Make, pairs: Iterable[tuple[str, str]]) -> list[Any]:
    out = []
    for key, value in pairs:
        kv = make(KEY_VALUE_TYPE)
        kv.key, kv.value = key, value
        out.append(kv)
    return out


def _status(make: Make, level: Level, name: str, message: str, hardware_id: str,
            pairs: Iterable[tuple[str, str]]) -> Any:
    status = make(STATUS_TYPE)
    status.level = level_byte(level)
    status.name, status.message, status.hardware_id = name, message, hardware_id
    status.values = _key_values(make, pairs)
    return status


def _float(values: dict[str, str], key: str) -> float:
    if key not in values:
        raise ValueError(f'diagnostic status has no key {key!r}')
    return float(values[key])


def _count(value: Optional[int]) -> str:
    return 'unknown' if value is None else str(int(value))


def _parse_count(values: dict[str, str], key: str) -> Optional[int]:
    text = values.get(key, 'unknown')
    if text == 'unknown':
        return None
    try:
        return int(text)
    except ValueError:
        raise ValueError(f'diagnostic value {key!r} must be an integer or unknown, '
                         f'got {text!r}') from None


def _parse_complete(values: dict[str, str]) -> str:
    """Return the incomplete reason of a status ('' when complete); check that the keys agree."""
    reason = values.get(INCOMPLETE_REASON_KEY, '')
    complete = values.get(COMPLETE_KEY, 'true' if not reason else 'false')
    if complete not in ('true', 'false'):
        raise ValueError(f'diagnostic value {COMPLETE_KEY!r} must be true or false, '
                         f'got {complete!r}')
    if (complete == 'true') != (not reason):
        raise ValueError(f'{COMPLETE_KEY!r} = {complete} contradicts {INCOMPLETE_REASON_KEY!r}'
                         f' = {reason!r}')
    return reason


def write_peaks(msg: Any, report: PassagePeaksReport, make: Make,
                hardware_id: str = MIDSPAN_FRAME) -> Any:
    """``/bridge/passage_peaks`` (DiagnosticArray): one passage's exact peaks (WARN partial)."""
    p = report.peaks
    numbers = (report.speed_kmh, p.peak_acceleration_m_per_s2, p.time_of_peak_acceleration_s,
               p.displacement_at_peak_acceleration_m, p.peak_displacement_m,
               p.time_of_peak_displacement_s, p.acceleration_at_peak_displacement_m_per_s2)
    message = (f'{report.train} at {report.speed_kmh:.1f} km/h: peak acceleration '
               f'{p.peak_acceleration_m_per_s2:.3f} m/s^2, peak displacement '
               f'{p.peak_displacement_m * 1e3:.2f} mm')
    if not report.complete:
        message = f'partial ({report.incomplete_reason}): {message}'
    pairs = ([(PEAK_KEYS[0], report.train)]
             + [(key, repr(float(x))) for key, x in zip(PEAK_KEYS[1:], numbers)]
             + [(AXLES_SEEN_KEY, _count(report.axles_seen)),
                (AXLES_EXPECTED_KEY, _count(report.axles_expected)),
                (COMPLETE_KEY, 'true' if report.complete else 'false'),
                (INCOMPLETE_REASON_KEY, report.incomplete_reason)])
    level = Level.OK if report.complete else Level.WARN
    write_stamp(msg.header.stamp, report.first_entry_ns)
    msg.status = [_status(make, level, PEAKS_STATUS_NAME, message, hardware_id, pairs)]
    return msg


def read_peaks(msg: Any) -> PassagePeaksReport:
    """Parse ``/bridge/passage_peaks``; ValueError for a missing key."""
    if not msg.status:
        raise ValueError('passage peaks message has no status')
    values = status_values(msg.status[0])
    if PEAK_KEYS[0] not in values:
        raise ValueError(f'diagnostic status has no key {PEAK_KEYS[0]!r}')
    numbers = [_float(values, key) for key in PEAK_KEYS[1:]]
    return PassagePeaksReport(values[PEAK_KEYS[0]], numbers[0], read_stamp(msg.header.stamp),
                              PassagePeaks(*numbers[1:]),
                              _parse_count(values, AXLES_SEEN_KEY),
                              _parse_count(values, AXLES_EXPECTED_KEY), _parse_complete(values))


def write_verdict(msg: Any, report: VerdictReport, make: Make,
                  hardware_id: str = MIDSPAN_FRAME) -> Any:
    """
    ``/compliance/verdict`` (DiagnosticArray): one passage verdict.

    Level OK for pass, ERROR for fail, WARN for incomplete (with its reason).

    """
    v = report.verdict
    word = v.outcome
    numbers = (v.speed_kmh, v.peak_acceleration_m_per_s2, v.time_of_peak_acceleration_s,
               v.peak_displacement_m, v.acceleration_limit_m_per_s2, v.displacement_limit_m,
               v.acceleration_margin_m_per_s2, v.displacement_margin_m)
    message = (f'{word}: {v.train} at {v.speed_kmh:.1f} km/h, peak acceleration '
               f'{v.peak_acceleration_m_per_s2:.3f} m/s^2 (limit '
               f'{v.acceleration_limit_m_per_s2:g}), peak displacement '
               f'{v.peak_displacement_m * 1e3:.2f} mm (limit '
               f'{v.displacement_limit_m * 1e3:.2f} mm)')
    if not v.complete:
        message = f'{message}; {v.incomplete_reason}'
    pairs = ([(VERDICT_KEYS[0], v.train)]
             + [(key, repr(float(x))) for key, x in zip(VERDICT_KEYS[1:-1], numbers)]
             + [(VERDICT_KEYS[-1], word), (PEAK_SOURCE_KEY, v.peak_source),
                (COMPLETE_KEY, 'true' if v.complete else 'false'),
                (INCOMPLETE_REASON_KEY, v.incomplete_reason),
                (REJECTED_SAMPLES_KEY, str(int(v.rejected_samples)))])
    write_stamp(msg.header.stamp, report.first_entry_ns)
    msg.status = [_status(make, v.level, VERDICT_STATUS_NAME, message, hardware_id, pairs)]
    return msg


def read_verdict(msg: Any) -> VerdictReport:
    """Parse ``/compliance/verdict``; ValueError for a missing key or a contradiction."""
    if not msg.status:
        raise ValueError('verdict message has no status')
    values = status_values(msg.status[0])
    for key in (VERDICT_KEYS[0], VERDICT_KEYS[-1]):
        if key not in values:
            raise ValueError(f'diagnostic status has no key {key!r}')
    numbers = [_float(values, key) for key in VERDICT_KEYS[1:-1]]
    rejected = _parse_count(values, REJECTED_SAMPLES_KEY)
    verdict = PassageVerdict(values[VERDICT_KEYS[0]], *numbers[:6],
                             values.get(PEAK_SOURCE_KEY, 'exact'), _parse_complete(values),
                             rejected or 0)
    if verdict.outcome != values[VERDICT_KEYS[-1]]:
        raise ValueError(f'verdict {values[VERDICT_KEYS[-1]]!r} contradicts its margins and '
                         f'completeness ({verdict.outcome})')
    return VerdictReport(verdict, read_stamp(msg.header.stamp))


def write_statuses(msg: Any, reports: Sequence[StatusReport], now_ns: int, make: Make) -> Any:
    """Fill a DiagnosticArray of node statuses (``/diagnostics``, ``/twin/passage``); stamp now."""
    write_stamp(msg.header.stamp, now_ns)
    msg.status = [_status(make, r.level, r.name, r.message, r.hardware_id, r.values)
                  for r in reports]
    return msg


def read_statuses(msg: Any, name: Optional[str] = None) -> list[StatusReport]:
    """Read the statuses of a DiagnosticArray (only those called ``name`` when given)."""
    return [StatusReport(s.name, level_of(s.level), s.message,
                         tuple((kv.key, kv.value) for kv in s.values), s.hardware_id)
            for s in msg.status if name is None or s.name == name]


def status_report(name: str, level: str, message: str, values: dict[str, float | str],
                  hardware_id: str = ACCELEROMETER_FRAME) -> StatusReport:
    """Build a status of the twin's layout: numbers at 10 significant digits, level by name."""
    return StatusReport(name, level_named(level), message,
                        tuple((k, v if isinstance(v, str) else short_number(v))
                              for k, v in values.items()), hardware_id)


__all__ = ['AXES', 'level_byte', 'level_named', 'level_of', 'number', 'read_acceleration',
           'read_axle_events', 'read_displacement', 'read_passage', 'read_peaks', 'read_pulse',
           'read_stamp', 'read_statuses', 'read_verdict', 'short_number', 'status_report',
           'status_values', 'write_acceleration', 'write_axle_event', 'write_displacement',
           'write_passage', 'write_peaks', 'write_pulse', 'write_stamp', 'write_statuses',
           'write_verdict']
