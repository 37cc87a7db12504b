"""
QoS profiles as rosbag2 stores them in MCAP channel metadata (``offered_qos_profiles``).

rosbag2 Jazzy (metadata version 9) writes a YAML list, one entry per publisher, with string
enums (``keep_last``, ``reliable``, ``transient_local``, ``automatic``) and durations as
``{sec, nsec}``. No rclpy import here: the node modules convert ``rclpy.qos.QoSProfile``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Iterable, Sequence

import yaml

HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
LIVELINESS = ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic', 'unknown',
              'best_available')
# RMW_DURATION_INFINITE as rmw reports it for a publisher without a deadline or lifespan.
INFINITE_NS = 9223372036854775807


@dataclass(frozen=True)
class QosProfile:
    """One publisher's offered QoS, with rmw's policy names and durations in ns."""

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = 'automatic'
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (('history', HISTORY), ('reliability', RELIABILITY),
                              ('durability', DURABILITY), ('liveliness', LIVELINESS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f'{name} must be one of {allowed}, got {getattr(self, name)!r}')
        if self.depth < 0:
            raise ValueError(f'depth must be >= 0, got {self.depth!r}')

    @property
    def latched(self) -> bool:
        """True for transient local durability: late subscribers get the last messages."""
        return self.durability == 'transient_local'

    def to_dict(self) -> dict[str, Any]:
        """The rosbag2 v9 mapping."""
        return {
            'history': self.history,
            'depth': int(self.depth),
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': _duration(self.deadline_ns),
            'lifespan': _duration(self.lifespan_ns),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': _duration(self.liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> 'QosProfile':
        """Parse one entry (string enums of v9, or the integers of rosbag2 <= v8)."""
        return cls(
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

    def as_fields(self) -> dict[str, Any]:
        """Plain fields (for provenance)."""
        return asdict(self)


def dump_profiles(profiles: Iterable[QosProfile]) -> str:
    """YAML text for the ``offered_qos_profiles`` channel metadata."""
    return yaml.safe_dump([p.to_dict() for p in profiles], default_flow_style=False,
                          sort_keys=False)


def load_profiles(text: str) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` (empty text: no profile)."""
    if not text or not text.strip():
        return []
    data = yaml.safe_load(text)
    if not isinstance(data, list):
        raise ValueError('offered_qos_profiles must be a YAML list')
    return [QosProfile.from_dict(entry) for entry in data]


def replay_profile(profiles: Sequence[QosProfile], default_depth: int = 10) -> QosProfile:
    """
    The profile a player offers for recorded offers (rosbag2 ``adapt_offer_to_recorded_offers``).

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
    return {'sec': int(ns) // 1_000_000_000, 'nsec': int(ns) % 1_000_000_000}


def _ns(value: Any) -> int:
    if not isinstance(value, dict):
        return INFINITE_NS
    return int(value.get('sec', 0)) * 1_000_000_000 + int(value.get('nsec', 0))


def _enum(value: Any, allowed: tuple[str, ...]) -> str:
    if isinstance(value, bool):
        raise ValueError(f'QoS policy must be a name or integer, got {value!r}')
    if isinstance(value, int):
        return allowed[value] if 0 <= value < len(allowed) else 'unknown'
    value = str(value).lower()
    return value if value in allowed else 'unknown'
