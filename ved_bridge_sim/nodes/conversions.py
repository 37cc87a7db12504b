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
The rclpy side of :mod:`ved_bridge_sim.contract.layouts`: messages of rclpy's classes.

The layouts know which field carries what; this module only makes the empty rclpy messages
they fill (its ``make`` gives them their diagnostic sub-messages). Readers need no rclpy:
nodes parse with ``contract.layouts.read_*`` directly.
"""

from __future__ import annotations

from typing import Any, Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import Imu, JointState, TimeReference

from ..contract import layouts, MIDSPAN_FRAME
from ..contract.records import (AxleEvent, PassageDescription, PassagePeaksReport,
                                StatusReport, VerdictReport)

_SUB_MESSAGES = {layouts.STATUS_TYPE: DiagnosticStatus, layouts.KEY_VALUE_TYPE: KeyValue}


def make(type_name: str) -> Any:
    """Make an empty rclpy message of a diagnostic sub-message type (the layouts' factory)."""
    return _SUB_MESSAGES[type_name]()


def time_msg(stamp_ns: int) -> Time:
    """builtin_interfaces/Time of an integer ns stamp."""
    return layouts.write_stamp(Time(), stamp_ns)


def axle_event_msg(event: AxleEvent) -> JointState:
    """``/train/axle_events``."""
    return layouts.write_axle_event(JointState(), event)


def passage_msg(passage: PassageDescription) -> JointState:
    """``/train/passage``."""
    return layouts.write_passage(JointState(), passage)


def acceleration_msg(stamp_ns: int, acceleration_m_per_s2: float,
                     frame_id: str = MIDSPAN_FRAME, axis: str = 'z') -> Imu:
    """Make an acceleration sample (positive downwards in): simulated, measured or predicted."""
    return layouts.write_acceleration(Imu(), stamp_ns, acceleration_m_per_s2, frame_id, axis)


def displacement_msg(stamp_ns: int, displacement_m: float,
                     frame_id: str = MIDSPAN_FRAME) -> PointStamped:
    """Make a displacement sample (positive downwards in)."""
    return layouts.write_displacement(PointStamped(), stamp_ns, displacement_m, frame_id)


def pulse_msg(detector: str, pulse_ns: int, received_ns: int) -> TimeReference:
    """One wheel-detector pulse."""
    return layouts.write_pulse(TimeReference(), detector, pulse_ns, received_ns)


def passage_peaks_msg(report: PassagePeaksReport, hardware_id: str = MIDSPAN_FRAME
                      ) -> DiagnosticArray:
    """``/bridge/passage_peaks``."""
    return layouts.write_peaks(DiagnosticArray(), report, make, hardware_id)


def verdict_msg(report: VerdictReport, hardware_id: str = MIDSPAN_FRAME) -> DiagnosticArray:
    """``/compliance/verdict``."""
    return layouts.write_verdict(DiagnosticArray(), report, make, hardware_id)


def status_msg(reports: Sequence[StatusReport], now_ns: int) -> DiagnosticArray:
    """Node statuses (``/diagnostics``, ``/twin/passage``), stamped now."""
    return layouts.write_statuses(DiagnosticArray(), reports, now_ns, make)


__all__ = ['acceleration_msg', 'axle_event_msg', 'displacement_msg', 'make', 'passage_msg',
           'passage_peaks_msg', 'pulse_msg', 'status_msg', 'time_msg', 'verdict_msg']
