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
The measured streams of a recording, for ``ved-bridge identify RECORDING.mcap`` (no rclpy).

Reads the measured acceleration (``sensor_msgs/msg/Imu``) and the wheel-detector pulses
(``sensor_msgs/msg/TimeReference``) of an MCAP file through :func:`.reading.open_recording`
(every chunk's CRC verified), with the twin's parameters where the recorder stored them
(topics, axis, detector names and chainages, the known clock offset, its scenario file) and
the truth of an emulated campaign from the run configuration. A file with a damaged chunk is
refused: a passage with samples missing would be fitted as if it were whole. Stamps and values
beyond their plausibility bounds are refused; exact repeats (same stamp, same value) dropped
and counted; the accelerometer stamps are checked in their receive order
(:func:`ved_bridge_sim.physics.stamps.checked_samples`, as the CSV reader does) and the faults
kept with the data.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from .errors import RecordingInputError
from .reading import iter_decoded, open_recording
from .twin_summary import recorded_truth

from .. import contract as c
from ..contract import layouts
from ..physics.plausibility import MEASURED_ACCELERATION_M_PER_S2, MEASURED_STAMP_S
from ..physics.stamps import checked_samples, StampFault

IMU_TYPE = c.MEASURED_ACCELERATION.type_name
PULSE_TYPE = c.WHEEL_DETECTORS.type_name
AXES = ('x', 'y', 'z')


@dataclass(frozen=True, eq=False)
class RecordedMeasurements:
    """
    A recording's measured data, acceleration positive downwards (the library's sign).

    ``twin_parameters`` are the recorded parameters of the ``twin`` node ({} when it was not
    in the graph); ``truth`` maps a passage (from 1) to (n0 [Hz], xi_T [-]).

    """

    time_s: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    pulses_s: dict[str, NDArray[np.float64]]
    acceleration_topic: str
    detector_topic: str
    axis: str
    twin_parameters: dict[str, Any] = field(default_factory=dict)
    truth: dict[int, tuple[float, float]] = field(default_factory=dict)
    stamp_faults: tuple[StampFault, ...] = ()    # in receive order, before the sort
    duplicates_dropped: int = 0


def _checked(value: float, bound, what: str, path, topic: str, log_time_ns: int) -> float:
    try:
        return bound.check(value, what)
    except ValueError as err:
        raise RecordingInputError(f'{path}: {topic} message logged at '
                                  f'{log_time_ns / c.NS_PER_S:.9f} s: {err}') from None


def _twin_parameters(node_parameters: dict[str, dict[str, Any]]) -> dict[str, Any]:
    for name, values in node_parameters.items():
        if name.rsplit('/', 1)[-1] == c.TWIN_NODE:
            return values
    return {}


def read_measured_recording(path: os.PathLike | str, acceleration_topic: Optional[str] = None,
                            detector_topic: Optional[str] = None,
                            axis: Optional[str] = None) -> RecordedMeasurements:
    """
    Read the measured samples and pulses of a recording.

    Topics and axis default to the recorded twin's parameters, else the contract's names and
    ``z``. Raises :class:`RecordingInputError` for a file that cannot be read, has a damaged
    chunk, lacks either topic or holds them with another type.

    """
    with open_recording(path) as recording:
        if not recording.integrity.ok:
            raise RecordingInputError(f'{recording.integrity.line(path)}; identify refuses a '
                                      'damaged file (a passage with missing samples would be '
                                      'fitted as if whole)')
        metadata = recording.metadata()
        twin = _twin_parameters(recording.node_parameters())
        acc_topic = acceleration_topic or twin.get('acceleration_topic') or \
            c.MEASURED_ACCELERATION.name
        pulse_topic = detector_topic or twin.get('detector_topic') or c.WHEEL_DETECTORS.name
        axis = axis or twin.get('acceleration_axis') or 'z'
        if axis not in AXES:
            raise ValueError(f'acceleration axis must be one of {AXES}, got {axis!r}')
        channels = recording.channels()
        found = ', '.join(f'{t} ({s.name if s else "no schema"})'
                          for t, (_, s) in sorted(channels.items())) or 'none'
        for topic, type_name in ((acc_topic, IMU_TYPE), (pulse_topic, PULSE_TYPE)):
            if topic not in channels:
                raise RecordingInputError(f'{path}: no topic {topic} ({type_name}) in the '
                                          f'recording; topics found: {found}')
            schema = channels[topic][1]
            if schema is None or schema.name != type_name:
                raise RecordingInputError(
                    f'{path}: topic {topic} has type {schema.name if schema else "none"}, '
                    f'expected {type_name}')
        errors: dict[str, str] = {}
        times, values, pulses = [], [], {}
        for item in iter_decoded(recording, [acc_topic, pulse_topic], errors):
            msg = item.message
            if item.topic == acc_topic:
                ns, down = layouts.read_acceleration(msg, axis)
                _checked(ns / c.NS_PER_S, MEASURED_STAMP_S, 'header.stamp', path, item.topic,
                         item.log_time_ns)
                times.append(ns)
                values.append(_checked(down, MEASURED_ACCELERATION_M_PER_S2,
                                       f'linear_acceleration.{axis}', path, item.topic,
                                       item.log_time_ns))
            else:
                detector, ns = layouts.read_pulse(msg)
                _checked(ns / c.NS_PER_S, MEASURED_STAMP_S, 'time_ref', path, item.topic,
                         item.log_time_ns)
                pulses.setdefault(detector, []).append(ns)
        if errors:
            raise RecordingInputError(f'{path}: cannot decode the measured topics: '
                                      + '; '.join(f'{t}: {why}' for t, why in errors.items()))
    if not times:
        raise RecordingInputError(f'{path}: topic {acc_topic} holds no message')
    t, a, faults, dropped = checked_samples(np.asarray(times, dtype=np.int64) / c.NS_PER_S,
                                            np.asarray(values, dtype=float))
    return RecordedMeasurements(
        t, a, {name: np.sort(np.asarray(v, dtype=np.int64)) / c.NS_PER_S
               for name, v in pulses.items()}, acc_topic, pulse_topic, axis, twin,
        recorded_truth(metadata), faults, dropped)
