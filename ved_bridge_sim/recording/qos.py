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
QoS profiles as rosbag2 stores them in MCAP channel metadata (``offered_qos_profiles``).

rosbag2 Jazzy (metadata version 9) writes a YAML list, one entry per publisher, with string
enums (``keep_last``, ``reliable``, ``transient_local``, ``automatic``) and durations as
``{sec, nsec}``. The profile itself is :class:`ved_bridge_sim.contract.QosProfile`; no rclpy
import here (:mod:`ved_bridge_sim.nodes.rclpy_qos` converts ``rclpy.qos.QoSProfile``).
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

import yaml

from ..contract import (DURABILITY, HISTORY, INFINITE_NS, LIVELINESS, NS_PER_S,  # noqa: F401
                        QosProfile, RELIABILITY)
from ..physics.yamlio import parse_yaml


def profile_to_dict(profile: QosProfile) -> dict[str, Any]:
    """Return the rosbag2 v9 mapping of one profile."""
    return {
        'history': profile.history,
        'depth': int(profile.depth),
        'reliability': profile.reliability,
        'durability': profile.durability,
        'deadline': _duration(profile.deadline_ns),
        'lifespan': _duration(profile.lifespan_ns),
        'liveliness': profile.liveliness,
        'liveliness_lease_duration': _duration(profile.liveliness_lease_duration_ns),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def profile_from_dict(data: dict[str, Any]) -> QosProfile:
    """Parse one entry (string enums of v9, or the integers of rosbag2 <= v8)."""
    return QosProfile(
        history=_enum(data.get('history', 'keep_last'), HISTORY),
        depth=int(data.get('depth', 10)),
        reliability=_enum(data.get('reliability', 'reliable'), RELIABILITY),
        durability=_enum(data.get('durability', 'volatile'), DURABILITY),
        deadline_ns=_ns(data.get('deadline')),
        lifespan_ns=_ns(data.get('lifespan')),
        liveliness=_enum(data.get('liveliness', 'automatic'), LIVELINESS),
        liveliness_lease_duration_ns=_ns(data.get('liveliness_lease_duration')),
        avoid_ros_namespace_conventions=bool(
            data.get('avoid_ros_namespace_conventions', False)),
    )


def dump_profiles(profiles: Iterable[QosProfile]) -> str:
    """YAML text for the ``offered_qos_profiles`` channel metadata."""
    return yaml.safe_dump([profile_to_dict(p) for p in profiles], default_flow_style=False,
                          sort_keys=False)


def load_profiles(text: str) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` (empty text: no profile)."""
    if not text or not text.strip():
        return []
    data = parse_yaml(text, 'offered_qos_profiles')  # bounded aliases, one-line errors
    if not isinstance(data, list):
        raise ValueError('offered_qos_profiles must be a YAML list')
    return [profile_from_dict(entry) for entry in data]


def replay_profile(profiles: Sequence[QosProfile], default_depth: int = 10) -> QosProfile:
    """
    Return the profile a player offers for recorded offers.

    rosbag2 ``adapt_offer_to_recorded_offers``.

    All offers alike in reliability and durability: that profile (so a latched topic replays
    latched); otherwise, or without offers, reliable volatile keep-last.

    """
    if not profiles:
        return QosProfile(depth=default_depth)
    first = profiles[0]
    if all(p.reliability == first.reliability and p.durability == first.durability
           for p in profiles):
        return first
    return QosProfile(depth=max(p.depth for p in profiles))


def _duration(ns: int) -> dict[str, int]:
    return {'sec': int(ns) // NS_PER_S, 'nsec': int(ns) % NS_PER_S}


def _ns(value: Any) -> int:
    if not isinstance(value, dict):
        return INFINITE_NS
    return int(value.get('sec', 0)) * NS_PER_S + int(value.get('nsec', 0))


def _enum(value: Any, allowed: tuple[str, ...]) -> str:
    if isinstance(value, bool):
        raise ValueError(f'QoS policy must be a name or integer, got {value!r}')
    if isinstance(value, int):
        return allowed[value] if 0 <= value < len(allowed) else 'unknown'
    value = str(value).lower()
    return value if value in allowed else 'unknown'
