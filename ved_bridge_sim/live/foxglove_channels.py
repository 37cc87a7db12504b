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
The live Foxglove view without ROS: who watches which topic, parameter names and values.

The ``foxglove_server`` node (nodes/foxglove_server.py) is an adapter over this module and the
Foxglove SDK: a topic is subscribed in ROS only while a WebSocket client watches it
(:class:`Watchers`), a ROS parameter ``name`` of node ``node`` is the Foxglove parameter
``/node.name`` (the foxglove_bridge convention), and a value a client sends is checked against
the parameter's ROS type before it is sent to the node (:func:`coerce_value`), which then
applies its own validation. :class:`OverflowNotices` turns the SDK's one send-queue overflow
notice into the drop line of the server's status (foxglove-sdk counts no drops; see there).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import re
import threading
from typing import Any, Iterable, Mapping, Optional

PARAMETER_SEPARATOR = '.'
# rcl_interfaces/msg/ParameterType codes -> names (0 = not set)
ROS_PARAMETER_TYPES = {1: 'bool', 2: 'integer', 3: 'double', 4: 'string', 5: 'byte_array',
                       6: 'bool_array', 7: 'integer_array', 8: 'double_array',
                       9: 'string_array'}


def parameter_name(node: str, name: str) -> str:
    """Foxglove name of ROS parameter ``name`` of ``node``: ``/node.name``."""
    return '/' + node.strip('/') + PARAMETER_SEPARATOR + name


def split_parameter_name(full_name: str, nodes: Iterable[str]) -> tuple[str, str]:
    """
    ``'/compliance_monitor.lowpass'`` -> ``('compliance_monitor', 'lowpass')``.

    Raises ``ValueError`` naming the rule when the name is not ``/<node>.<parameter>`` of one
    of ``nodes`` (node names without a leading ``/``).

    """
    known = sorted(n.strip('/') for n in nodes)
    head, dot, tail = full_name.lstrip('/').partition(PARAMETER_SEPARATOR)
    if not dot or not tail or head not in known:
        raise ValueError(f'parameter {full_name!r}: a name is /<node>.<parameter> with <node> '
                         f'one of {known}')
    return head, tail


def coerce_value(full_name: str, ros_type: str, value: Any) -> Any:
    """
    Coerce ``value`` to the Python value of a ROS parameter of type ``ros_type``.

    ``ros_type`` is a name of ``ROS_PARAMETER_TYPES``; a value that does not fit gives a
    ``ValueError`` naming the parameter, the value and the rule.

    JSON has one number type: an integer sent for a double parameter is taken as a float, a
    whole float for an integer parameter as an int; a bool is never a number.

    """
    def refuse(rule: str) -> ValueError:
        return ValueError(f'parameter {full_name}: {value!r} refused: {rule}')

    def scalar(kind: str, item: Any) -> Any:
        if kind == 'bool':
            if isinstance(item, bool):
                return item
            raise refuse('expected true or false')
        if kind == 'string':
            if isinstance(item, str):
                return item
            raise refuse('expected a string')
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise refuse(f'expected a number ({kind})')
        if kind == 'double':
            if not math.isfinite(float(item)):
                raise refuse('expected a finite number')
            return float(item)
        if isinstance(item, float) and not item.is_integer():
            raise refuse('expected an integer')
        return int(item)

    if ros_type in ('bool', 'integer', 'double', 'string'):
        return scalar(ros_type, value)
    if ros_type in ('bool_array', 'integer_array', 'double_array', 'string_array'):
        if not isinstance(value, list):
            raise refuse(f'expected a list ({ros_type})')
        return [scalar(ros_type[:-len('_array')], item) for item in value]
    raise refuse(f'parameters of type {ros_type!r} cannot be set from Foxglove')


class Watchers:
    """
    Which WebSocket clients watch which topic (thread-safe: the SDK calls from its threads).

    :meth:`add` and :meth:`remove` say whether the topic's watched state changed, so the node
    subscribes in ROS on the first watcher and unsubscribes after the last.

    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._by_topic: dict[str, set[int]] = {}

    def add(self, client_id: int, topic: str) -> bool:
        """Client ``client_id`` watches ``topic``; True if it is the first."""
        with self._lock:
            clients = self._by_topic.setdefault(topic, set())
            first = not clients
            clients.add(client_id)
            return first

    def remove(self, client_id: int, topic: str) -> bool:
        """Client ``client_id`` stops watching ``topic``; True if nobody watches it now."""
        with self._lock:
            clients = self._by_topic.get(topic)
            if not clients or client_id not in clients:
                return False
            clients.discard(client_id)
            if clients:
                return False
            del self._by_topic[topic]
            return True

    def topics(self) -> frozenset[str]:
        """Return the topics at least one client watches."""
        with self._lock:
            return frozenset(self._by_topic)

    def clients(self) -> frozenset[int]:
        """Return the clients watching at least one topic."""
        with self._lock:
            return frozenset(c for clients in self._by_topic.values() for c in clients)


@dataclass
class ServerCounters:
    """What the server did, for its /diagnostics status (thread-safe counters)."""

    forwarded_by_topic: dict[str, int] = field(default_factory=dict)
    bytes_forwarded: int = 0
    parameter_gets: int = 0
    parameter_sets: int = 0
    parameter_refusals: int = 0
    last_refusal: str = ''
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def forwarded(self, topic: str, size_bytes: int) -> None:
        """One message of ``size_bytes`` handed to the server for ``topic``."""
        with self._lock:
            self.forwarded_by_topic[topic] = self.forwarded_by_topic.get(topic, 0) + 1
            self.bytes_forwarded += size_bytes

    def refused(self, reason: str) -> None:
        """Count a parameter set that we or the node refused, and keep its reason."""
        with self._lock:
            self.parameter_refusals += 1
            self.last_refusal = reason


# foxglove-sdk 0.30's notice when a client's send queue is full and its oldest messages are
# dropped (logger foxglove.websocket.connected_client.send_lossy, level INFO). The SDK logs
# it once per process (measured: one line for thousands of drops, of one of two stalled
# clients, and none for a second server in the same process) and counts nothing.
_OVERFLOW_NOTICE = re.compile(r'outbox for client (\S+) full')


class OverflowNotices:
    """
    The SDK's send-queue overflow notices seen in this process (thread-safe; one per process).

    What a server can say from them (:meth:`drops`): no drop at all while no notice has been
    seen since the process started to observe; the client and time of the first overflow
    once one is seen; nothing sound when the process's one notice was used before the server
    started, or when the SDK's INFO lines are not observed.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._notices: list[tuple[float, str]] = []
        self.observing: Optional[str] = None     # None: observed; else why not

    def record(self, message: str, wall_time_s: float) -> bool:
        """One SDK log line; True when it is an overflow notice."""
        match = _OVERFLOW_NOTICE.search(message)
        if match is None:
            return False
        with self._lock:
            self._notices.append((wall_time_s, match.group(1)))
        return True

    def count(self) -> int:
        """Notices seen so far in this process."""
        with self._lock:
            return len(self._notices)

    def drops(self, seen_before_start: int) -> tuple[bool, str]:
        """
        Return (dropped, the status text) of the server.

        For a server that started after ``seen_before_start`` notices of this process.
        """
        with self._lock:
            notices = list(self._notices)
        if self.observing is not None:
            return False, f'not observed: {self.observing}; foxglove-sdk counts no drops'
        if seen_before_start:
            return False, ('not observable: foxglove-sdk reports one send-queue overflow per '
                           'process, and this process reported it before this server started')
        if len(notices) == seen_before_start:
            return False, ('none: no client send queue has overflowed (foxglove-sdk reports '
                           'the first overflow of the process)')
        wall_time_s, client = notices[seen_before_start]
        return True, (f'yes: the send queue of client {client} overflowed at wall time '
                      f'{wall_time_s:.3f} s and its oldest messages were dropped; further '
                      'drops are not counted (foxglove-sdk reports the first overflow only)')


def status_values(address: str, watched: Iterable[str], clients: int, backlog_messages: int,
                  counters: ServerCounters, topics: Iterable[str],
                  dropped: str = 'not counted: foxglove-sdk counts no drops'
                  ) -> tuple[tuple[str, str], ...]:
    """Build the key/values of the server's /diagnostics status (keys carry their units)."""
    values = [('Address', address), ('Clients watching', str(clients)),
              ('Watched topics', ' '.join(sorted(watched)) or '(none)'),
              ('Send queue per client (messages)', str(backlog_messages)),
              ('Dropped messages', dropped),
              ('Bytes forwarded (B)', str(counters.bytes_forwarded)),
              ('Parameter gets', str(counters.parameter_gets)),
              ('Parameter sets', str(counters.parameter_sets)),
              ('Parameter refusals', str(counters.parameter_refusals)),
              ('Last refusal', counters.last_refusal or '(none)')]
    counts: Mapping[str, int] = dict(counters.forwarded_by_topic)
    values += [(f'Forwarded {topic} (messages)', str(counts.get(topic, 0))) for topic in topics]
    return tuple(values)
