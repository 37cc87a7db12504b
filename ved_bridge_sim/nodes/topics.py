"""
Every topic of the graph: name, message type and QoS, in one place (docs/ARCHITECTURE.md).

Streams and events are reliable (a lost sample or axle is an error, not noise), descriptions
and verdicts are latched (transient local, depth 1) so that late joiners get the latest one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rclpy.validate_full_topic_name import validate_full_topic_name

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.exceptions import InvalidTopicNameException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

STREAM_DEPTH = 1000
DIAGNOSTICS_DEPTH = 100

EVENTS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
STREAM_QOS = EVENTS_QOS
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DIAGNOSTICS_DEPTH,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
# rclpy's TimeSource subscribes to /clock best effort with depth 1.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class Topic:
    """A topic of the contract: default name, message type and QoS profile."""

    name: str
    msg_type: Any
    qos: QoSProfile


AXLE_EVENTS = Topic('/train/axle_events', JointState, EVENTS_QOS)
PASSAGE = Topic('/train/passage', JointState, LATCHED_QOS)
ACCELERATION = Topic('/bridge/midspan/acceleration', Imu, STREAM_QOS)
DISPLACEMENT = Topic('/bridge/midspan/displacement', PointStamped, STREAM_QOS)
PASSAGE_PEAKS = Topic('/bridge/passage_peaks', DiagnosticArray, LATCHED_QOS)
VERDICT = Topic('/compliance/verdict', DiagnosticArray, LATCHED_QOS)
DIAGNOSTICS = Topic('/diagnostics', DiagnosticArray, DIAGNOSTICS_QOS)
CLOCK = Topic('/clock', Clock, CLOCK_QOS)

ALL_TOPICS = (AXLE_EVENTS, PASSAGE, ACCELERATION, DISPLACEMENT, PASSAGE_PEAKS, VERDICT,
              DIAGNOSTICS, CLOCK)

ENTRANCE_FRAME = 'bridge_entrance'
MIDSPAN_FRAME = 'deck_midspan'


def check_topic_name(name: str, parameter: str) -> str:
    """
    A topic parameter's value if it is a valid ROS topic name, else ValueError naming it.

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
