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
Every topic of the graph with its rclpy message type and QoS profile.

Names, type names and QoS are the contract's (:mod:`ved_bridge_sim.contract`, plain data);
this module only adds the rclpy classes. Streams and events are reliable (a lost sample or axle
is an error, not noise), descriptions and verdicts are latched (transient local, depth 1) so
that late joiners get the latest one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.exceptions import InvalidTopicNameException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.validate_full_topic_name import validate_full_topic_name
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, TimeReference

from .. import contract
from ..contract import (DIAGNOSTICS_DEPTH, ENTRANCE_FRAME, MIDSPAN_FRAME,  # noqa: F401
                        STREAM_DEPTH)


def rclpy_profile(profile: contract.QosProfile) -> QoSProfile:
    """Return the rclpy profile of a contract profile (keep last, its depth and policies)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=profile.depth,
                      reliability=ReliabilityPolicy[profile.reliability.upper()],
                      durability=DurabilityPolicy[profile.durability.upper()])


EVENTS_QOS = rclpy_profile(contract.EVENTS_QOS)
STREAM_QOS = EVENTS_QOS
STREAM_RECEIVE_QOS = rclpy_profile(contract.STREAM_RECEIVE_QOS)
LATCHED_QOS = rclpy_profile(contract.LATCHED_QOS)
DIAGNOSTICS_QOS = rclpy_profile(contract.DIAGNOSTICS_QOS)
# rclpy's TimeSource subscribes to /clock best effort with depth 1.
CLOCK_QOS = rclpy_profile(contract.CLOCK_QOS)


@dataclass(frozen=True)
class Topic:
    """A topic of the contract: default name, message type and QoS profile."""

    name: str
    msg_type: Any
    qos: QoSProfile


_QOS = {contract.EVENTS_QOS: EVENTS_QOS, contract.LATCHED_QOS: LATCHED_QOS,
        contract.DIAGNOSTICS_QOS: DIAGNOSTICS_QOS, contract.CLOCK_QOS: CLOCK_QOS}


def _topic(plain: contract.Topic, msg_type: Any) -> Topic:
    return Topic(plain.name, msg_type, _QOS[plain.qos])


AXLE_EVENTS = _topic(contract.AXLE_EVENTS, JointState)
PASSAGE = _topic(contract.PASSAGE, JointState)
ACCELERATION = _topic(contract.ACCELERATION, Imu)
DISPLACEMENT = _topic(contract.DISPLACEMENT, PointStamped)
PASSAGE_PEAKS = _topic(contract.PASSAGE_PEAKS, DiagnosticArray)
VERDICT = _topic(contract.VERDICT, DiagnosticArray)
DIAGNOSTICS = _topic(contract.DIAGNOSTICS, DiagnosticArray)
CLOCK = _topic(contract.CLOCK, Clock)

MEASURED_ACCELERATION = _topic(contract.MEASURED_ACCELERATION, Imu)
WHEEL_DETECTORS = _topic(contract.WHEEL_DETECTORS, TimeReference)
PREDICTED_ACCELERATION = _topic(contract.PREDICTED_ACCELERATION, Imu)
TWIN_PASSAGE = _topic(contract.TWIN_PASSAGE, DiagnosticArray)

ALL_TOPICS = (AXLE_EVENTS, PASSAGE, ACCELERATION, DISPLACEMENT, PASSAGE_PEAKS, VERDICT,
              DIAGNOSTICS, CLOCK, MEASURED_ACCELERATION, WHEEL_DETECTORS,
              PREDICTED_ACCELERATION, TWIN_PASSAGE)

# a viaduct's span topics up to contract.RECORDED_SPANS spans (same types as span 1's)
_MSG_TYPES = {plain.type_name: {t.name: t.msg_type for t in ALL_TOPICS}[plain.name]
              for plain in contract.ALL_TOPICS}
VIADUCT_TOPICS = tuple(_topic(plain, _MSG_TYPES[plain.type_name])
                       for plain in contract.VIADUCT_TOPICS)


def check_topic_name(name: str, parameter: str) -> str:
    """
    Return a topic parameter's value if it is a valid ROS topic name, else ValueError naming it.

    Relative names (``train/axle_events``) and ``~`` are resolved by rclpy against the node's
    namespace; the check is that of the fully qualified form, so a bad name stops the node at
    start with one line instead of a traceback from ``create_publisher``.

    """
    full = name if name.startswith('/') else '/' + name.lstrip('~/')
    try:
        validate_full_topic_name(full)
    except InvalidTopicNameException as error:
        rule = str(error).splitlines()[0].rstrip(':')
        raise ValueError(f'{parameter} must be a valid ROS topic name, got {name!r} '
                         f'({rule})') from None
    return name
