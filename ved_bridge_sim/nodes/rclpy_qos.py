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
rclpy adapters of the contract's plain QoS and type names, shared by the recorder and the player.

The recording layer (writer, reader, report) works with the plain
:class:`ved_bridge_sim.contract.QosProfile` and never imports rclpy; this module converts.
"""

from __future__ import annotations

import importlib
from typing import Any, Sequence

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..contract import (DURABILITY, HISTORY, LIVELINESS, QosProfile as PlainQos, RELIABILITY,
                        STREAM_DEPTH)


def qos_from_rclpy(profile: QoSProfile) -> PlainQos:
    """Convert an rclpy QoS profile (as a publisher offers it) in rosbag2's terms."""
    def name(value: Any, names: tuple[str, ...]) -> str:
        index = int(value)
        return names[index] if 0 <= index < len(names) else 'unknown'

    return PlainQos(
        history=name(profile.history, HISTORY), depth=int(profile.depth),
        reliability=name(profile.reliability, RELIABILITY),
        durability=name(profile.durability, DURABILITY),
        deadline_ns=int(profile.deadline.nanoseconds),
        lifespan_ns=int(profile.lifespan.nanoseconds),
        liveliness=name(profile.liveliness, LIVELINESS),
        liveliness_lease_duration_ns=int(profile.liveliness_lease_duration.nanoseconds),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def rclpy_qos(profile: PlainQos, stream_depth: int = STREAM_DEPTH) -> QoSProfile:
    """Return an rclpy profile for a recorded or contract one (unknown history: keep last)."""
    latched = profile.latched
    depth = profile.depth if profile.history == 'keep_last' and profile.depth > 0 else (
        1 if latched else stream_depth)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=(ReliabilityPolicy.BEST_EFFORT if profile.reliability == 'best_effort'
                     else ReliabilityPolicy.RELIABLE),
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def subscription_qos(offers: Sequence[PlainQos], depth: int) -> QoSProfile:
    """
    Return the QoS to request so that every offer connects.

    As rosbag2's ``adapt_request_to_offers``.
    """
    reliable = bool(offers) and all(o.reliability == 'reliable' for o in offers)
    latched = bool(offers) and all(o.durability == 'transient_local' for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def message_class(type_name: str) -> Any:
    """Get the Python class of ``pkg/msg/Type`` (ImportError / AttributeError if not installed)."""
    package, _, short = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), short)
