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
``foxglove_server``: the running graph live in Foxglove, over the Foxglove WebSocket protocol.

Built on the official Foxglove SDK (``foxglove-sdk``, its WebSocket server). Every suite topic
is advertised as a channel with message encoding ``cdr`` and a ``ros2msg`` schema: the schema
name, text and type hash the MCAP recorder writes (recording/schemas.py), so a layout made on
a recording (config/foxglove_layout.json) works live. Messages are the CDR bytes as received
(raw subscriptions, never deserialised; what is already queued is taken in the same callback,
as the recorder does), logged at the receive time on this node's clock (sim time with
``use_sim_time``).

- Time: with ``use_sim_time`` every /clock message is broadcast as the server time (the
  ``time`` capability); on wall time the wall clock is broadcast at 10 Hz.
- Subscriptions on demand: a topic is subscribed in ROS only while a client watches it, and
  only once a publisher of it is known (retried every 0.2 s).
- Send queue: ``message_backlog_size`` messages per client (the SDK's bound); when a client
  does not read, the oldest are dropped there and nothing here waits for it.
- Parameters capability: ``/<node>.<parameter>`` for every parameter of ``parameter_nodes``
  (the monitor and the simulator), read and set through their parameter services, so the
  node's own ranges and on-set callbacks apply; a refusal is answered with the value kept and
  its reason shown in Foxglove (a status message) and logged. Changes made elsewhere (``ros2
  param set``) reach the clients subscribed to those parameters (/parameter_events).
- /diagnostics: a status ``foxglove_server: websocket`` every ``status_period_s``. Drops: the
  SDK counts none and logs one notice per process when a client's send queue first overflows;
  the node enables the SDK's INFO lines (not printed) to see it, so the status says ``none``
  until then (sound: the first overflow is always noticed), then WARN with that client and
  time (later drops not counted), or that it cannot tell (:class:`OverflowNotices`).

Listens on 127.0.0.1:8765 by default (``host``, ``port``; port 0 takes a free port).
"""

from __future__ import annotations

import logging
import os
import threading
import time
from typing import Any, Callable, Optional

import foxglove
from foxglove import Channel, Schema
from foxglove.websocket import Capability, ServerListener, StatusLevel
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterEvent
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python

from . import conversions as conv
from . import topics
from .params import BatchTakeUnavailable, declare, take_queued

from .. import contract
from ..contract import ALL_TOPICS, CLOCK, layouts, VIADUCT_TOPICS
from ..contract.records import StatusReport
from ..live.foxglove_channels import (coerce_value, OverflowNotices, parameter_name,
                                      ROS_PARAMETER_TYPES, ServerCounters, split_parameter_name,
                                      status_values, Watchers)
from ..physics.compliance import Level
from ..recording.schemas import message_schema

NODE_NAME = 'foxglove_server'
STATUS_NAME = f'{NODE_NAME}: websocket'
DEFAULT_PARAMETER_NODES = ('compliance_monitor', 'bridge_simulator')
WALL_TIME_PERIOD_S = 0.1
RETRY_PERIOD_S = 0.2  # a watched topic without a known publisher is looked at again [s]
PARAMETER_EVENTS_QOS = 100  # /parameter_events history [messages]: a burst of changes
SUBPROTOCOL = 'foxglove.sdk.v1'  # what foxglove-sdk 0.30 accepts (the test client's)


# The SDK's send-queue overflow notices of this process (the SDK logs one per process).
NOTICES = OverflowNotices()
_OBSERVING = threading.Lock()
_observed = False


class _NoticeHandler(logging.Handler):
    """The SDK's log records (Rust, through Python logging): overflow notices are kept."""

    def emit(self, record: logging.LogRecord) -> None:
        NOTICES.record(record.getMessage(), record.created)


def observe_sdk_notices() -> None:
    """Enable the SDK's INFO log lines once per process, kept from the console, and watch them."""
    global _observed
    with _OBSERVING:
        if _observed:
            return
        _observed = True
        wanted = os.environ.get('FOXGLOVE_LOG_LEVEL')    # the SDK takes it over our level
        if wanted and logging.getLevelName(wanted.strip().upper()) not in (
                logging.DEBUG, logging.INFO):
            NOTICES.observing = f"FOXGLOVE_LOG_LEVEL={wanted} hides the SDK's notice"
        sdk = logging.getLogger('foxglove')
        sdk.addHandler(_NoticeHandler(level=logging.INFO))
        sdk.setLevel(logging.INFO)
        sdk.propagate = False                   # the SDK's lines stay off the node's console
        foxglove.set_log_level('INFO')


class _Listener(ServerListener):
    """The SDK's ServerListener: forwards client events to the node (from SDK threads)."""

    def __init__(self, node: 'FoxgloveServer') -> None:
        self._node = node

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self._node.client_watches(client.id, channel.topic, True)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self._node.client_watches(client.id, channel.topic, False)

    def on_get_parameters(self, client: Any, param_names: list[str],
                          request_id: Optional[str] = None) -> list:
        return self._node.get_for_client(param_names)

    def on_set_parameters(self, client: Any, parameters: list,
                          request_id: Optional[str] = None) -> list:
        return self._node.set_for_client(parameters)


class FoxgloveServer(Node):
    """Serve the suite's topics and the monitor's and simulator's parameters to Foxglove."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        observe_sdk_notices()
        p = self._declare_parameters()
        self._p = p
        self._watchers = Watchers()
        self._counters = ServerCounters()
        self._lock = threading.Lock()
        self._pending_status: list[tuple[str, StatusLevel]] = []
        self._types = {t.name: t for t in topics.ALL_TOPICS + topics.VIADUCT_TOPICS}
        self._type_names = {t.name: t.type_name for t in ALL_TOPICS + VIADUCT_TOPICS}
        self._wanted = [t for t in p['topics'] if t]
        unknown = [t for t in self._wanted if t not in self._types]
        if unknown:
            raise ValueError(f'topics: {unknown} not in the suite '
                             f'{[t.name for t in ALL_TOPICS]} nor a span topic of a viaduct '
                             f'(e.g. {VIADUCT_TOPICS[0].name})')
        # a viaduct's span topics: offered once their publisher appears (a one-span graph
        # offers none), unless `topics` names them (offered at once) or span_topics is false
        self._span_offer = [t.name for t in VIADUCT_TOPICS
                            if p['span_topics'] and t.name not in self._wanted]
        self._sdk_context = foxglove.Context()
        self._channels: dict[str, Channel] = {}
        for topic in self._wanted:
            self._add_channel(topic)
        self._raw: dict[str, Any] = {}
        self._batch_take = True
        self._parameter_clients: dict[str, dict[str, Any]] = {}
        for node in p['parameter_nodes']:
            self._parameter_clients[node] = {
                'list': self.create_client(ListParameters, f'/{node}/list_parameters'),
                'get': self.create_client(GetParameters, f'/{node}/get_parameters'),
                'set': self.create_client(SetParameters, f'/{node}/set_parameters')}
        self._wake = self.create_guard_condition(self._on_wake)
        self._notices_before = NOTICES.count()
        try:
            self._server = foxglove.start_server(
                name='ved_bridge_sim', host=p['host'], port=p['port'],
                capabilities=[Capability.Parameters, Capability.Time],
                server_listener=_Listener(self), supported_encodings=['cdr'],
                context=self._sdk_context, message_backlog_size=p['message_backlog_size'])
        except Exception as error:  # the SDK raises its own error types (address in use, ...)
            raise OSError(f'cannot listen on {p["host"]}:{p["port"]}: {error}') from None
        self.port = self._server.port
        self.address = f'{p["host"]}:{self.port}'
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.get_parameter('use_sim_time').value:
            self.create_subscription(topics.CLOCK.msg_type, CLOCK.name, self._on_clock,
                                     topics.CLOCK_QOS)
        else:
            self.create_timer(WALL_TIME_PERIOD_S, self._on_wall_time, clock=steady)
        self.create_subscription(ParameterEvent, contract.PARAMETER_EVENTS,
                                 self._on_parameter_event, PARAMETER_EVENTS_QOS)
        self._diag_pub = self.create_publisher(topics.DIAGNOSTICS.msg_type,
                                               topics.DIAGNOSTICS.name, topics.DIAGNOSTICS_QOS)
        self.create_timer(p['status_period_s'], self._publish_status, clock=steady)
        self.create_timer(RETRY_PERIOD_S, self._on_retry, clock=steady)
        self.get_logger().info(f'Foxglove WebSocket server on ws://{self.address} '
                               f'({len(self._channels)} topics, parameters of '
                               f'{list(self._parameter_clients)})')

    def _add_channel(self, topic: str) -> None:
        schema = message_schema(self._type_names[topic])
        self._channels[topic] = Channel(
            topic, schema=Schema(name=schema.name, encoding=schema.encoding, data=schema.data),
            message_encoding='cdr', context=self._sdk_context,
            metadata={'topic_type_hash': schema.type_hash})

    def _offer_span_topics(self) -> None:
        """Advertise every span topic whose publisher has appeared (a viaduct's simulator)."""
        appeared = [t for t in self._span_offer if self.count_publishers(t) > 0]
        for topic in appeared:
            self._add_channel(topic)
            self._span_offer.remove(topic)
        if appeared:
            self.get_logger().info(f'offering {len(appeared)} span topics of a viaduct, their '
                                   f'publisher seen: {", ".join(appeared)}')

    def _declare_parameters(self) -> dict[str, Any]:
        specs = [
            ('host', '127.0.0.1', 'address to listen on (0.0.0.0: every interface) [-]', None),
            ('port', 8765, 'TCP port to listen on, 0 = any free port [-]', (0, 65535)),
            ('topics', [t.name for t in ALL_TOPICS], 'suite topics offered to clients [names]',
             None),
            ('span_topics', True, "offer a viaduct's span topics (/bridge/span_<k>/..., "
             '/compliance/span_<k>/verdict, k up to 8) once their publisher appears [-]', None),
            ('parameter_nodes', list(DEFAULT_PARAMETER_NODES),
             'nodes whose parameters clients may get and set [names]', None),
            ('message_backlog_size', 1024, 'send queue per client; the oldest are dropped '
             'beyond it [messages]', (1, 1_000_000)),
            ('status_period_s', 1.0, 'period of the /diagnostics status (wall time) [s]',
             (0.05, 3600.0)),
            ('parameter_timeout_s', 2.0, "wait at most this for a node's parameter service "
             '(wall time) [s]', (0.01, 60.0)),
        ]
        return {name: declare(self, name, default, description, value_range=value_range,
                              read_only=True)
                for name, default, description, value_range in specs}

    # ----------------------------------------------------------------- subscriptions

    def client_watches(self, client_id: int, topic: str, watching: bool) -> None:
        """Take a client (un)subscribing ``topic`` (SDK thread): (un)subscribe in ROS if needed."""
        changed = (self._watchers.add(client_id, topic) if watching
                   else self._watchers.remove(client_id, topic))
        if changed:
            self._wake.trigger()

    def _on_wake(self) -> None:
        watched = self._watchers.topics()
        for topic in list(self._raw):
            if topic not in watched:
                self.destroy_subscription(self._raw.pop(topic))
                self.get_logger().info(f'no client watches {topic}: unsubscribed')
        for topic in sorted(watched - set(self._raw)):
            # once a publisher of it is known (retried by _on_retry): then "the server
            # subscribes X" (a graph's wait_for_nodes) means it has discovered X's publisher,
            # and a passage does not start while the two still discover each other (the
            # recorder's rule, nodes/mcap_recorder.py)
            if topic in self._channels and self.count_publishers(topic) > 0:
                self._raw[topic] = self._subscribe(topic)
                self.get_logger().info(f'a client watches {topic}: subscribed')
        with self._lock:
            pending, self._pending_status = self._pending_status, []
        for message, level in pending:
            self._server.publish_status(message, level)

    def _on_retry(self) -> None:
        if self._span_offer:
            self._offer_span_topics()
        if self._watchers.topics() - set(self._raw):     # watched, no publisher known yet
            self._on_wake()

    def forwarder(self, topic: str) -> Callable[[bytes], None]:
        """Get the raw callback of ``topic``: the CDR bytes to the server, at the receive time."""
        channel = self._channels[topic]
        counters = self._counters
        clock = self.get_clock()

        def forward(data: bytes) -> None:
            now_ns = clock.now().nanoseconds
            channel.log(data, log_time=now_ns if now_ns > 0 else None)
            counters.forwarded(topic, len(data))

        return forward

    def _subscribe(self, topic: str) -> Any:
        spec = self._types[topic]
        forward = self.forwarder(topic)
        holder: list = []

        def on_message(data: bytes) -> None:
            forward(data)
            if holder:
                self._take_queued(holder[0], forward)

        holder.append(self.create_subscription(spec.msg_type, topic, on_message, spec.qos,
                                               raw=True))
        return holder[0]

    def _take_queued(self, subscription: Any, forward: Callable[[bytes], None]) -> None:
        """Forward the messages already queued in this callback (``params.take_queued``)."""
        if not self._batch_take:
            return
        try:
            for msg, _ in take_queued(subscription):
                forward(msg)
        except BatchTakeUnavailable as err:
            self._batch_take = False
            self.get_logger().warning(f'batched take unavailable ({err}); one message per '
                                      'executor wake-up', once=True)

    @property
    def counters(self) -> ServerCounters:
        """Return what the server forwarded and the parameter requests it answered."""
        return self._counters

    @property
    def subscribed_topics(self) -> frozenset[str]:
        """Return the topics subscribed in ROS now (those a client watches)."""
        return frozenset(self._raw)

    # -------------------------------------------------------------------------- time

    def _on_clock(self, msg: Any) -> None:
        self._server.broadcast_time(layouts.read_stamp(msg.clock))

    def _on_wall_time(self) -> None:
        self._server.broadcast_time(time.time_ns())

    # -------------------------------------------------------------------- parameters

    def _call(self, node: str, service: str, request: Any) -> Any:
        """Call a parameter service from an SDK thread, answered by the executor; None if not."""
        client = self._parameter_clients[node][service]
        if not client.service_is_ready():
            # a node seen in the graph whose services are not matched yet is waited for
            if node not in self.get_node_names() or not client.wait_for_service(
                    timeout_sec=self._p['parameter_timeout_s']):
                return None
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(self._p['parameter_timeout_s']):
            future.cancel()
            return None
        return future.result()

    def _values(self, node: str, names: Optional[list[str]]) -> dict[str, tuple[str, Any]]:
        """Parameter name -> (ROS type name, value) of ``node`` (all when ``names`` is None)."""
        if names is None:
            listed = self._call(node, 'list', ListParameters.Request())
            if listed is None:
                return {}
            names = sorted(listed.result.names)
        out = {}
        for name in names:  # one by one: a batch with an unknown name answers nothing
            answer = self._call(node, 'get', GetParameters.Request(names=[name]))
            if answer is None or not answer.values:
                continue
            value = answer.values[0]
            if value.type in ROS_PARAMETER_TYPES:
                out[name] = (ROS_PARAMETER_TYPES[value.type], parameter_value_to_python(value))
        return out

    def get_for_client(self, full_names: list[str]) -> list:
        """Foxglove parameters for ``full_names`` (all of every node when empty)."""
        self._counters.parameter_gets += 1
        wanted: dict[str, Optional[list[str]]] = {}
        if not full_names:
            wanted = dict.fromkeys(self._parameter_clients)
        for full in full_names:
            try:
                node, name = split_parameter_name(full, self._parameter_clients)
            except ValueError:
                continue
            names = wanted.setdefault(node, [])
            if names is not None:
                names.append(name)
        out = []
        for node, names in wanted.items():
            for name, (ros_type, value) in self._values(node, names).items():
                out.append(_foxglove_parameter(parameter_name(node, name), ros_type, value))
        return out

    def set_for_client(self, parameters: list) -> list:
        """Set parameters through the nodes' services; answer every one with its value now."""
        self._counters.parameter_sets += 1
        answered = []
        for parameter in parameters:
            full = parameter.name
            try:
                node, name = split_parameter_name(full, self._parameter_clients)
            except ValueError as error:
                self._refuse(str(error))
                continue
            current = self._values(node, [name])
            if name not in current:
                self._refuse(f'parameter {full}: {node} is not running or has no parameter '
                             f'{name!r}')
                continue
            ros_type = current[name][0]
            try:
                value = coerce_value(full, ros_type, parameter.get_value())
            except ValueError as error:
                self._refuse(str(error))
            else:
                result = self._call(node, 'set', SetParameters.Request(parameters=[
                    _ros_parameter(name, ros_type, value)]))
                if result is None:
                    self._refuse(f'parameter {full}: {node} did not answer within '
                                 f'{self._p["parameter_timeout_s"]} s')
                elif not result.results[0].successful:
                    self._refuse(f'parameter {full}: {value!r} refused by {node}: '
                                 f'{result.results[0].reason}')
                else:
                    self.get_logger().info(f'{full} set to {value!r} from Foxglove')
            current = self._values(node, [name])
            if name in current:
                answered.append(_foxglove_parameter(full, *current[name]))
        return answered

    def _on_parameter_event(self, event: ParameterEvent) -> None:
        """Send changes by anyone (ros2 param set, another client) to the clients subscribed."""
        node = event.node.strip('/')
        if node not in self._parameter_clients:
            return
        changed = [_foxglove_parameter(parameter_name(node, p.name),
                                       ROS_PARAMETER_TYPES[p.value.type],
                                       parameter_value_to_python(p.value))
                   for p in list(event.new_parameters) + list(event.changed_parameters)
                   if p.value.type in ROS_PARAMETER_TYPES]
        if changed:
            self._server.publish_parameter_values(changed)

    def _refuse(self, reason: str) -> None:
        self._counters.refused(reason)
        self.get_logger().warning(reason)
        with self._lock:
            self._pending_status.append((reason, StatusLevel.Error))
        self._wake.trigger()

    # --------------------------------------------------------------------- status

    def _publish_status(self) -> None:
        dropped, drops = NOTICES.drops(self._notices_before)
        values = status_values(self.address, self._watchers.topics(),
                               len(self._watchers.clients()), self._p['message_backlog_size'],
                               self._counters, self._wanted, drops)
        message = f'serving {len(self._channels)} topics on ws://{self.address}'
        if dropped:
            message += '; a client was too slow: messages dropped'
        report = StatusReport(STATUS_NAME, Level.WARN if dropped else Level.OK, message,
                              values, hardware_id=NODE_NAME)
        self._diag_pub.publish(conv.status_msg([report], self.get_clock().now().nanoseconds))

    def destroy_node(self) -> None:
        """Stop the WebSocket server, then the node."""
        server = getattr(self, '_server', None)
        if server is not None:
            server.stop()
            self._server = None
        super().destroy_node()


def _foxglove_parameter(full_name: str, ros_type: str, value: Any) -> Any:
    hint = {'double': foxglove.ParameterType.Float64,
            'double_array': foxglove.ParameterType.Float64Array}.get(ros_type)
    if ros_type == 'byte_array':
        return foxglove.Parameter(full_name, value=bytes(value),
                                  type=foxglove.ParameterType.ByteArray)
    return foxglove.Parameter(full_name, value=value, type=hint)


def _ros_parameter(name: str, ros_type: str, value: Any) -> ParameterMsg:
    code = {v: k for k, v in ROS_PARAMETER_TYPES.items()}[ros_type]
    return Parameter(name, Parameter.Type(code), value).to_parameter_msg()


def main(args: Any = None) -> None:
    """Console script ``foxglove_server``."""
    from .params import exit_with, run_node

    exit_with(run_node(lambda: FoxgloveServer(), NODE_NAME, args))


if __name__ == '__main__':
    main()

__all__ = ['FoxgloveServer', 'main']
