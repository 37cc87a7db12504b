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
Readiness: which nodes must be subscribed to which topics before the first passage starts.

The train publisher's ``wait_for_nodes`` lists them: ``node`` (that node subscribes to the
axle-event topic) or ``node:topic`` (to another topic, e.g. ``mcap_recorder:/bridge/midspan/
acceleration``). A node is named by its name or its fully qualified name (``/ns/name``).
Counting subscribers is not enough: a recorder started first would count as the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
import re
from typing import Iterable, Mapping, Sequence

_NODE_NAME = re.compile(r'^(/[A-Za-z_][A-Za-z0-9_]*)*/?[A-Za-z_][A-Za-z0-9_]*$')


@dataclass(frozen=True)
class Requirement:
    """Node ``node`` must have a subscription on ``topic``."""

    node: str
    topic: str

    def __str__(self) -> str:
        return f'{self.node} on {self.topic}'


def parse_wait_for(entries: Sequence[str], default_topic: str,
                   what: str = 'wait_for_nodes') -> tuple[Requirement, ...]:
    """
    Parse the requirements of ``wait_for_nodes`` entries; ValueError naming a bad entry.

    Topic names are resolved by the caller (absolute here); ``default_topic`` is the
    axle-event topic.

    """
    out = []
    for entry in entries:
        node, sep, topic = str(entry).partition(':')
        node, topic = node.strip(), topic.strip()
        if sep and not topic:
            raise ValueError(f'{what} entry {entry!r} has an empty topic after ":" (rule: '
                             f'node or node:/topic)')
        if not _NODE_NAME.match(node):
            raise ValueError(f'{what} entry {entry!r}: {node!r} is not a node name (rule: '
                             f'node or node:/topic, node names of letters, digits and _)')
        out.append(Requirement(node, topic if sep else default_topic))
    return tuple(dict.fromkeys(out))


def _names(node_name: str, namespace: str) -> set[str]:
    ns = namespace.rstrip('/')
    return {node_name, f'{ns}/{node_name}', f'{ns}/{node_name}'.lstrip('/')}


def missing(requirements: Iterable[Requirement],
            subscribers: Mapping[str, Iterable[tuple[str, str]]]) -> list[Requirement]:
    """
    Return the requirements not met.

    ``subscribers`` maps a topic to the (node name, namespace) of each of its subscriptions,
    as ``Node.get_subscriptions_info_by_topic`` gives them.

    """
    present: dict[str, set[str]] = {}
    for topic, nodes in subscribers.items():
        names = present.setdefault(topic, set())
        for node_name, namespace in nodes:
            names |= _names(node_name, namespace)
    return [r for r in requirements if r.node not in present.get(r.topic, set())]


__all__ = ['Requirement', 'missing', 'parse_wait_for']
