"""
Message layouts: the only module that knows which field of which message carries what.

Library values are positive downwards; ROS messages follow REP 103 (z up), so ``z = -w``.
Stamps are integer nanoseconds of ROS time; the library works in seconds from an origin.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import Imu, JointState

from ..contract import (AXLE_SEPARATOR, axle_name, AXLES_EXPECTED_KEY,  # noqa: F401
                        AXLES_SEEN_KEY, COMPLETE_KEY, INCOMPLETE_REASON_KEY, NS_PER_S,
                        PEAK_KEYS, PEAK_SOURCE_KEY, PEAKS_STATUS_NAME, REJECTED_SAMPLES_KEY,
                        split_axle_name, VERDICT_KEYS, VERDICT_STATUS_NAME)
from ..live.simulator import PassagePeaksReport
from ..physics.compliance import Level, PassageVerdict
from ..physics.solver import PassagePeaks
from ..physics.trains import Train
from ..physics.units import m_per_s_to_kmh
from .topics import ENTRANCE_FRAME, MIDSPAN_FRAME


# ------------------------------------------------------------------------------------ time

def time_msg(stamp_ns: int) -> Time:
    """builtin_interfaces/Time of an integer ns stamp."""
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def stamp_ns(stamp: Time) -> int:
    """Integer ns of a builtin_interfaces/Time."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_s(value_ns: int) -> float:
    """ROS time in seconds (float) of an ns stamp."""
    return value_ns / NS_PER_S


def s_to_ns(value_s: float) -> int:
    """Nearest integer ns of a time in seconds."""
    return int(round(value_s * NS_PER_S))


# ------------------------------------------------------------------------------ axle events

@dataclass(frozen=True)
class AxleEvent:
    """One axle reaching the bridge entrance: its instant [ns], load [N] and speed [m/s]."""

    train: str
    axle_index: int
    stamp_ns: int
    load_n: float
    speed_m_per_s: float

    @property
    def name(self) -> str:
        """``<train>/axle_<k>``."""
        return axle_name(self.train, self.axle_index)


def axle_event_msg(event: AxleEvent) -> JointState:
    """JointState of one axle event (``/train/axle_events``)."""
    msg = JointState()
    msg.header.stamp = time_msg(event.stamp_ns)
    msg.header.frame_id = ENTRANCE_FRAME
    msg.name = [event.name]
    msg.position = [0.0]
    msg.velocity = [float(event.speed_m_per_s)]
    msg.effort = [float(event.load_n)]
    return msg


def axle_events_from_msg(msg: JointState) -> list[AxleEvent]:
    """
    The axle events of one JointState (normally one).

    Raises
    ------
    ValueError
        For a malformed message (array lengths, names); values are not judged here.

    """
    count = len(msg.name)
    if count == 0 or len(msg.velocity) != count or len(msg.effort) != count:
        raise ValueError(f'axle event needs name, velocity and effort of equal non-zero length, '
                         f'got {count}, {len(msg.velocity)}, {len(msg.effort)}')
    stamp = stamp_ns(msg.header.stamp)
    events = []
    for name, speed, load in zip(msg.name, msg.velocity, msg.effort):
        train, index = split_axle_name(name)
        events.append(AxleEvent(train, index, stamp, float(load), float(speed)))
    return events


# --------------------------------------------------------------------------------- passages

@dataclass(frozen=True)
class PassageDescription:
    """A passage: the train, its first axle's entry instant [ns] and its speed [m/s]."""

    train: Train
    first_entry_ns: int
    speed_m_per_s: float

    @property
    def speed_kmh(self) -> float:
        """Speed [km/h]."""
        return m_per_s_to_kmh(self.speed_m_per_s)

    def entry_ns(self, index: int) -> int:
        """Entry instant of axle ``index`` (from 1), rounded to ns."""
        return self.first_entry_ns + s_to_ns(
            float(self.train.axle_offsets_m[index - 1]) / self.speed_m_per_s)

    def axle_events(self) -> list[AxleEvent]:
        """The axle events of this passage, in entry order."""
        return [AxleEvent(self.train.name, k, self.entry_ns(k), float(load), self.speed_m_per_s)
                for k, load in enumerate(self.train.axle_loads_n, start=1)]


def passage_msg(passage: PassageDescription) -> JointState:
    """JointState of a whole passage (``/train/passage``)."""
    msg = JointState()
    msg.header.stamp = time_msg(passage.first_entry_ns)
    msg.header.frame_id = ENTRANCE_FRAME
    train = passage.train
    msg.name = [axle_name(train.name, k) for k in range(1, train.n_axles + 1)]
    msg.position = [-float(x) for x in train.axle_offsets_m]
    msg.velocity = [float(passage.speed_m_per_s)] * train.n_axles
    msg.effort = [float(p) for p in train.axle_loads_n]
    return msg


def passage_from_msg(msg: JointState) -> PassageDescription:
    """Parse ``/train/passage``; ValueError for a malformed message."""
    count = len(msg.name)
    if count == 0 or not (len(msg.position) == len(msg.velocity) == len(msg.effort) == count):
        raise ValueError('passage needs name, position, velocity and effort of equal length')
    trains = {split_axle_name(name)[0] for name in msg.name}
    if len(trains) != 1:
        raise ValueError(f'passage mixes trains {sorted(trains)}')
    speed = float(msg.velocity[0])
    train = Train(trains.pop(), [-float(x) for x in msg.position], list(msg.effort))
    return PassageDescription(train, stamp_ns(msg.header.stamp), speed)


# ---------------------------------------------------------------------------------- samples

def acceleration_msg(sample_ns: int, acceleration_m_per_s2: float) -> Imu:
    """Imu with the mid-span acceleration (positive downwards in, z up out)."""
    msg = Imu()
    msg.header.stamp = time_msg(sample_ns)
    msg.header.frame_id = MIDSPAN_FRAME
    msg.orientation_covariance[0] = -1.0
    msg.angular_velocity_covariance[0] = -1.0
    msg.linear_acceleration.z = -float(acceleration_m_per_s2)
    return msg


def displacement_msg(sample_ns: int, displacement_m: float) -> PointStamped:
    """PointStamped with the mid-span displacement (positive downwards in, z up out)."""
    msg = PointStamped()
    msg.header.stamp = time_msg(sample_ns)
    msg.header.frame_id = MIDSPAN_FRAME
    msg.point.z = -float(displacement_m)
    return msg


def acceleration_from_msg(msg: Imu) -> tuple[int, float]:
    """(stamp ns, acceleration positive downwards [m/s^2])."""
    return stamp_ns(msg.header.stamp), -float(msg.linear_acceleration.z)


def displacement_from_msg(msg: PointStamped) -> tuple[int, float]:
    """(stamp ns, displacement positive downwards [m])."""
    return stamp_ns(msg.header.stamp), -float(msg.point.z)


# ---------------------------------------------------------------------------- diagnostics

def _value(number: float) -> str:
    return repr(float(number))


def _values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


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
    """The incomplete reason of a status ('' when complete); checks that the keys agree."""
    reason = values.get(INCOMPLETE_REASON_KEY, '')
    complete = values.get(COMPLETE_KEY, 'true' if not reason else 'false')
    if complete not in ('true', 'false'):
        raise ValueError(f'diagnostic value {COMPLETE_KEY!r} must be true or false, '
                         f'got {complete!r}')
    if (complete == 'true') != (not reason):
        raise ValueError(f'{COMPLETE_KEY!r} = {complete} contradicts {INCOMPLETE_REASON_KEY!r}'
                         f' = {reason!r}')
    return reason


def passage_peaks_msg(report: PassagePeaksReport, hardware_id: str = MIDSPAN_FRAME
                      ) -> DiagnosticArray:
    """DiagnosticArray of one passage's exact peaks (``/bridge/passage_peaks``)."""
    p = report.peaks
    numbers = (report.speed_kmh, p.peak_acceleration_m_per_s2, p.time_of_peak_acceleration_s,
               p.displacement_at_peak_acceleration_m, p.peak_displacement_m,
               p.time_of_peak_displacement_s, p.acceleration_at_peak_displacement_m_per_s2)
    message = (f'{report.train} at {report.speed_kmh:.1f} km/h: peak acceleration '
               f'{p.peak_acceleration_m_per_s2:.3f} m/s^2, peak displacement '
               f'{p.peak_displacement_m * 1e3:.2f} mm')
    if not report.complete:
        message = f'partial ({report.incomplete_reason}): {message}'
    status = DiagnosticStatus(
        level=DiagnosticStatus.OK if report.complete else DiagnosticStatus.WARN,
        name=PEAKS_STATUS_NAME, hardware_id=hardware_id, message=message)
    status.values = [KeyValue(key=PEAK_KEYS[0], value=report.train)] + [
        KeyValue(key=key, value=_value(x)) for key, x in zip(PEAK_KEYS[1:], numbers)] + [
        KeyValue(key=AXLES_SEEN_KEY, value=_count(report.axles_seen)),
        KeyValue(key=AXLES_EXPECTED_KEY, value=_count(report.axles_expected)),
        KeyValue(key=COMPLETE_KEY, value='true' if report.complete else 'false'),
        KeyValue(key=INCOMPLETE_REASON_KEY, value=report.incomplete_reason)]
    msg = DiagnosticArray()
    msg.header.stamp = time_msg(report.first_entry_ns)
    msg.status = [status]
    return msg


def passage_peaks_from_msg(msg: DiagnosticArray) -> PassagePeaksReport:
    """Parse ``/bridge/passage_peaks``; ValueError for a missing key."""
    if not msg.status:
        raise ValueError('passage peaks message has no status')
    values = _values(msg.status[0])
    if PEAK_KEYS[0] not in values:
        raise ValueError(f'diagnostic status has no key {PEAK_KEYS[0]!r}')
    numbers = [_float(values, key) for key in PEAK_KEYS[1:]]
    return PassagePeaksReport(values[PEAK_KEYS[0]], numbers[0], stamp_ns(msg.header.stamp),
                              PassagePeaks(*numbers[1:]),
                              _parse_count(values, AXLES_SEEN_KEY),
                              _parse_count(values, AXLES_EXPECTED_KEY), _parse_complete(values))


def verdict_msg(verdict: PassageVerdict, first_entry_ns: int,
                hardware_id: str = MIDSPAN_FRAME) -> DiagnosticArray:
    """
    DiagnosticArray of one passage verdict (``/compliance/verdict``).

    Level OK for pass, ERROR for fail, WARN for incomplete (with its reason).

    """
    v = verdict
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
    status = DiagnosticStatus(level=level_byte(v.level), name=VERDICT_STATUS_NAME,
                              hardware_id=hardware_id, message=message)
    status.values = ([KeyValue(key=VERDICT_KEYS[0], value=v.train)]
                     + [KeyValue(key=key, value=_value(x))
                        for key, x in zip(VERDICT_KEYS[1:-1], numbers)]
                     + [KeyValue(key=VERDICT_KEYS[-1], value=word),
                        KeyValue(key=PEAK_SOURCE_KEY, value=v.peak_source),
                        KeyValue(key=COMPLETE_KEY, value='true' if v.complete else 'false'),
                        KeyValue(key=INCOMPLETE_REASON_KEY, value=v.incomplete_reason),
                        KeyValue(key=REJECTED_SAMPLES_KEY, value=str(int(v.rejected_samples)))])
    msg = DiagnosticArray()
    msg.header.stamp = time_msg(first_entry_ns)
    msg.status = [status]
    return msg


def verdict_from_msg(msg: DiagnosticArray) -> tuple[PassageVerdict, int]:
    """Parse ``/compliance/verdict``: (verdict, first entry ns); ValueError for a missing key."""
    if not msg.status:
        raise ValueError('verdict message has no status')
    values = _values(msg.status[0])
    for key in (VERDICT_KEYS[0], VERDICT_KEYS[-1]):
        if key not in values:
            raise ValueError(f'diagnostic status has no key {key!r}')
    numbers = [_float(values, key) for key in VERDICT_KEYS[1:-1]]
    rejected = _parse_count(values, REJECTED_SAMPLES_KEY)
    verdict = PassageVerdict(values['Train'], numbers[0], numbers[1], numbers[2], numbers[3],
                             numbers[4], numbers[5], values.get(PEAK_SOURCE_KEY, 'exact'),
                             _parse_complete(values), rejected or 0)
    if verdict.outcome != values['Verdict']:
        raise ValueError(f'verdict {values["Verdict"]!r} contradicts its margins and '
                         f'completeness ({verdict.outcome})')
    return verdict, stamp_ns(msg.header.stamp)


def level_byte(level: Level) -> bytes:
    """DiagnosticStatus.level (a byte) of a level."""
    return bytes([int(level)])


def level_of(value: bytes | int) -> Level:
    """The Level of a DiagnosticStatus.level (bytes in rclpy)."""
    return Level(value[0] if isinstance(value, (bytes, bytearray)) else int(value))


@dataclass(frozen=True)
class StatusReport:
    """A node status for ``/diagnostics``: level, message and unit-carrying key/values."""

    name: str
    level: Level
    message: str
    values: tuple[tuple[str, str], ...] = ()
    hardware_id: str = MIDSPAN_FRAME


def status_msg(reports: Sequence[StatusReport], now_ns: int) -> DiagnosticArray:
    """DiagnosticArray of node statuses, stamped now."""
    msg = DiagnosticArray()
    msg.header.stamp = time_msg(now_ns)
    msg.status = [DiagnosticStatus(level=level_byte(r.level), name=r.name, message=r.message,
                                   hardware_id=r.hardware_id,
                                   values=[KeyValue(key=k, value=v) for k, v in r.values])
                  for r in reports]
    return msg


def status_from_msg(msg: DiagnosticArray, name: Optional[str] = None) -> list[StatusReport]:
    """The statuses of a DiagnosticArray (only those called ``name`` when given)."""
    out = []
    for s in msg.status:
        if name is None or s.name == name:
            out.append(StatusReport(s.name, level_of(s.level), s.message,
                                    tuple((kv.key, kv.value) for kv in s.values),
                                    s.hardware_id))
    return out


def number(value: float) -> str:
    """A number as a diagnostic value (full precision; 'nan' when unknown)."""
    return 'nan' if value is None or not math.isfinite(value) else _value(value)
