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
``foxglove_server`` against a WebSocket client written here from the Foxglove protocol.

The client follows the Foxglove WebSocket protocol (the ``websockets`` package, subprotocol
``foxglove.sdk.v1`` as foxglove-sdk 0.30 accepts it): JSON text ops ``serverInfo``,
``advertise``, ``subscribe``, ``unsubscribe``, ``getParameters``, ``setParameters``,
``parameterValues``, ``status``; binary op 0x01 message data (uint32 subscription id, uint64
log time ns, payload) and 0x02 time (uint64 ns), little
endian.

The CDR payloads are decoded with mcap_ros2 (a decoder we did not write) from the schema text
the server advertised, and compared with what a ROS subscriber of the same graph received.
"""

import itertools
import json
import os
from pathlib import Path
import socket
import struct
import subprocess
import sys
import threading
import time

from mcap.records import Schema as McapSchema
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from ved_bridge_sim import contract
from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.foxglove_server import FoxgloveServer, STATUS_NAME, SUBPROTOCOL
from ved_bridge_sim.nodes.graph import GraphOptions, run_graph
from ved_bridge_sim.nodes.probe import GraphProbe
from ved_bridge_sim.recording.schemas import message_schema

from websockets.sync.client import connect

ROOT = Path(__file__).resolve().parents[2]
STREAMS = (contract.ACCELERATION.name, contract.DISPLACEMENT.name)
WAIT_S = 30.0
LINGER_S = 1.5
PERIOD_NS = 5_000_000   # the simulator's default output rate, 200 Hz (checked below)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class FoxgloveClient:
    """A Foxglove WebSocket protocol client: a reader thread keeps every op received."""

    def __init__(self, port: int, timeout_s: float = WAIT_S) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.ws = connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL],
                                  max_size=None, open_timeout=2.0).__enter__()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        self.lock = threading.Lock()
        self.text: list[dict] = []
        self.data: list[tuple[int, int, bytes]] = []   # (subscription id, log time ns, cdr)
        self.times_ns: list[int] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()
        self.server_info = self.wait_op('serverInfo')
        self.wait_op('advertise')   # every channel exists before the server starts
        self.channels = {}
        self.next_id = 1
        self.subscriptions: dict[int, str] = {}

    def _read(self) -> None:
        try:
            for frame in self.ws:
                with self.lock:
                    if isinstance(frame, str):
                        self.text.append(json.loads(frame))
                    elif frame[0] == 0x01:
                        sub_id, log_ns = struct.unpack_from('<IQ', frame, 1)
                        self.data.append((sub_id, log_ns, bytes(frame[13:])))
                    elif frame[0] == 0x02:
                        self.times_ns.append(struct.unpack_from('<Q', frame, 1)[0])
        except Exception:  # connection closed
            pass

    def wait_op(self, op: str, where=lambda m: True, timeout_s: float = WAIT_S) -> dict:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                for m in self.text:
                    if m.get('op') == op and where(m):
                        return m
            time.sleep(0.02)
        raise AssertionError(f'no {op} op within {timeout_s} s; got {self.text}')

    def advertised(self) -> dict[str, dict]:
        with self.lock:
            return {c['topic']: c for m in self.text if m['op'] == 'advertise'
                    for c in m['channels']}

    def subscribe(self, topics) -> None:
        channels = self.advertised()
        subs = []
        for topic in topics:
            self.subscriptions[self.next_id] = topic
            subs.append({'id': self.next_id, 'channelId': channels[topic]['id']})
            self.next_id += 1
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    def parameters(self, op: str, request_id: str, **fields) -> dict:
        self.ws.send(json.dumps({'op': op, 'id': request_id, **fields}))
        return self.wait_op('parameterValues', lambda m: m.get('id') == request_id)

    def messages(self, topic: str) -> list[tuple[int, bytes]]:
        with self.lock:
            return [(t, d) for s, t, d in self.data if self.subscriptions.get(s) == topic]

    def close(self) -> None:
        self.ws.close()
        self.reader.join(5.0)


def decoder(channel: dict):
    schema = McapSchema(id=1, name=channel['schemaName'], encoding=channel['schemaEncoding'],
                        data=channel['schema'].encode())
    return DecoderFactory().decoder_for(channel['encoding'], schema)


class Spinner:
    """A probe node in its own context, spun in a thread."""

    def __init__(self, **kwargs) -> None:
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = GraphProbe(context=self.context, **kwargs)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:
                if self.context.ok():
                    raise

    def subscriber_nodes(self, topic: str) -> set[str]:
        return {i.node_name for i in self.node.get_subscriptions_info_by_topic(topic)}

    def wait(self, condition, what: str, timeout_s: float = WAIT_S) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            assert time.monotonic() < deadline, what
            time.sleep(0.05)

    def stop(self) -> None:
        rclpy.try_shutdown(context=self.context)
        self.thread.join(5.0)
        self.node.destroy_node()


def common_window(probe, messages, ros_stamps, fields, decode) -> list[tuple]:
    """
    Return (stamp ns, value, log time ns) of the client's messages, sorted.

    Only those within the stamps both the client and the ROS subscriber received, once the
    client has the ROS subscriber's last.
    """
    def decoded():
        return sorted(fields(decode(d)) + (t,) for t, d in messages())

    probe.wait(lambda: messages() and decoded()[-1][0] >= ros_stamps[-1],
               'the client never got the last sample the ROS subscriber got', timeout_s=5.0)
    got = decoded()
    return [g for g in got if ros_stamps[0] <= g[0] <= ros_stamps[-1]]


def assert_every_sample(got, ros_stamps, ros_values, period_ns: int) -> None:
    """
    Check that the client's samples (stamp ns, value, ...) are the whole stream.

    One per output period, none missing or repeated; every sample the ROS subscriber got there
    is among them with the same value. (The ROS subscriber, a Python node in this busy test
    process, may itself miss a few; the server's are checked by the spacing.)
    """
    stamps = np.array([g[0] for g in got], dtype=np.int64)
    assert len(stamps) > 500
    assert set(np.diff(stamps)) == {period_ns}, 'the client missed or repeated samples'
    by_stamp = {g[0]: g[1] for g in got}
    inside = (ros_stamps >= stamps[0]) & (ros_stamps <= stamps[-1])
    assert inside.sum() > 0.5 * len(stamps)
    assert all(s in by_stamp for s in ros_stamps[inside])
    np.testing.assert_array_equal([by_stamp[s] for s in ros_stamps[inside]],
                                  ros_values[inside])


def run_in_thread(options: GraphOptions) -> tuple[threading.Thread, dict]:
    result = {}

    def target():
        try:
            # the stream's tail reaches the server before the graph stops (as the demo does)
            result['verdicts'] = run_graph(options, on_verdict=lambda *_: time.sleep(LINGER_S))
        except BaseException as error:  # reported by the test
            result['error'] = error

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    return thread, result


# ------------------------------------------------------------------------- live graph

@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_streams_decode_to_what_ros_received_on_sim_time_and_subscribe_on_demand():
    port = free_port()
    probe = Spinner(name='fox_probe')
    ready = ['fox_probe:' + t for t in STREAMS] + ['foxglove_server:' + t for t in STREAMS]
    thread, result = run_in_thread(GraphOptions(
        passages=1, foxglove=True, wait_for_nodes=ready,
        node_parameters={'foxglove_server': {'port': port}}))
    client = FoxgloveClient(port)
    try:
        assert client.server_info['capabilities'] == ['parameters', 'parametersSubscribe',
                                                      'time']
        channels = client.advertised()
        assert set(channels) == {t.name for t in contract.ALL_TOPICS}
        # every topic the layout made for recordings reads is served live
        layout = (ROOT / 'config' / 'foxglove_layout.json').read_text()
        used = {t.name for t in contract.ALL_TOPICS if f'"{t.name}' in layout}
        assert {contract.ACCELERATION.name, contract.DIAGNOSTICS.name,
                contract.VERDICT.name} <= used <= set(channels)
        for topic in contract.ALL_TOPICS:
            recorded = message_schema(topic.type_name)    # what the recorder writes
            assert channels[topic.name]['encoding'] == 'cdr'
            assert channels[topic.name]['schemaEncoding'] == 'ros2msg'
            assert channels[topic.name]['schemaName'] == recorded.name
            assert channels[topic.name]['schema'].encode() == recorded.data
        # nothing subscribed in ROS before a client watches (the server is up and on /clock)
        probe.wait(lambda: 'foxglove_server' in probe.subscriber_nodes(contract.CLOCK.name),
                   'the server never subscribed /clock')
        for topic in STREAMS + (contract.VERDICT.name,):
            assert 'foxglove_server' not in probe.subscriber_nodes(topic)
        client.subscribe(STREAMS + (contract.VERDICT.name, contract.CLOCK.name))
        # parameters are answered while the streams flow (the SDK thread waits for ROS)
        rate = []
        for attempt in itertools.count():
            rate = client.parameters('getParameters', f'rate{attempt}', parameterNames=[
                '/bridge_simulator.output_rate_hz'])['parameters']
            if rate or not thread.is_alive():
                break
            time.sleep(0.2)
        assert rate == [{'name': '/bridge_simulator.output_rate_hz', 'type': 'float64',
                         'value': 200.0}]
        thread.join(240.0)
        assert 'error' not in result, result.get('error')
        assert len(result['verdicts']) == 1
        # the simulator streams all the time: compare where both listened, which covers the
        # passage (its peak is in it)
        stamps, values = probe.node.stream('acceleration')
        imu = decoder(channels[STREAMS[0]])
        got = common_window(probe, lambda: client.messages(STREAMS[0]), stamps, lambda m: (
            m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m.linear_acceleration.z),
            imu)
        # the probe converts to the library's sign (positive downwards): z = -a (REP 103)
        assert_every_sample(got, stamps, -values, PERIOD_NS)
        peak = result['verdicts'][0].peak_acceleration_m_per_s2
        assert max(abs(g[1]) for g in got) == pytest.approx(peak, rel=0.02)
        d_stamps, d_values = probe.node.stream('displacement')
        point = decoder(channels[STREAMS[1]])
        got_d = common_window(probe, lambda: client.messages(STREAMS[1]), d_stamps, lambda m: (
            m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m.point.z), point)
        assert_every_sample(got_d, d_stamps, -d_values, PERIOD_NS)
        # the verdict the graph judged, latched, decoded from the client's copy
        verdicts = [decoder(channels[contract.VERDICT.name])(d)
                    for _, d in client.messages(contract.VERDICT.name)]
        outcome = {kv.key: kv.value for kv in verdicts[-1].status[0].values}['Verdict']
        assert outcome == result['verdicts'][0].outcome
        # the server time takes /clock's exact values (both copies are best effort, keep last
        # 1: some are lost on either side; a wall or resampled clock would share none), sim
        # time, which also stamps the messages (log time at reception: after the sample's own
        # stamp, before the last time broadcast)
        clock = decoder(channels[contract.CLOCK.name])
        clock_ns = {m.clock.sec * 10**9 + m.clock.nanosec
                    for m in (clock(d) for _, d in client.messages(contract.CLOCK.name))}
        times = client.times_ns
        assert len(times) > 100 and times == sorted(times)
        after = {t for t in times if t >= min(clock_ns)}   # once the channel was watched
        assert len(after) > 100 and len(after & clock_ns) >= 0.5 * len(after)
        assert all(stamp <= log_ns <= times[-1] for stamp, _, log_ns in got)
        assert times[-1] >= stamps[-1]
    finally:
        client.close()
        probe.stop()


def _start(module: str, *ros_args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', module, '--ros-args', *ros_args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ))


def _stop(process: subprocess.Popen) -> str:
    process.send_signal(2)
    try:
        out, _ = process.communicate(timeout=10.0)
    except subprocess.TimeoutExpired:
        process.kill()
        out, _ = process.communicate()
    return out


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_parameters_round_trip_with_the_nodes_own_validation(context):
    port = free_port()
    monitor = _start('ved_bridge_sim.nodes.compliance_monitor',
                     '-p', 'scenario_file:=bridge_1_veds.yaml')
    server = _start('ved_bridge_sim.nodes.foxglove_server', '-p', f'port:={port}')
    observer = rclpy.create_node('fox_param_observer', context=context)
    from rclpy.parameter_client import AsyncParameterClient
    ros_params = AsyncParameterClient(observer, 'compliance_monitor')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(observer)
    client = None

    def ros_value(name):
        assert ros_params.wait_for_services(WAIT_S)
        future = ros_params.get_parameters([name])
        executor.spin_until_future_complete(future, timeout_sec=WAIT_S)
        return rclpy.parameter.parameter_value_to_python(future.result().values[0])

    try:
        assert ros_params.wait_for_services(WAIT_S)
        client = FoxgloveClient(port)
        wanted = {'/compliance_monitor.lowpass', '/compliance_monitor.hold_time_s'}
        deadline = time.monotonic() + WAIT_S
        for attempt in itertools.count():   # until the server has discovered the monitor
            every = client.parameters('getParameters', f'all{attempt}', parameterNames=[])
            names = {p['name'] for p in every['parameters']}
            if wanted <= names or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        assert wanted <= names
        assert not any(n.startswith('/bridge_simulator.') for n in names)  # not running
        lowpass = ros_value('lowpass')
        answer = client.parameters('setParameters', 'set1', parameters=[
            {'name': '/compliance_monitor.lowpass', 'value': not lowpass}])
        assert answer['parameters'] == [{'name': '/compliance_monitor.lowpass',
                                         'value': not lowpass}]
        assert ros_value('lowpass') is (not lowpass)
        # a whole number for a double parameter is taken as a float
        hold = client.parameters('getParameters', 'g2',
                                 parameterNames=['/compliance_monitor.hold_time_s'])
        assert hold['parameters'][0]['type'] == 'float64'
        answer = client.parameters('setParameters', 'set2', parameters=[
            {'name': '/compliance_monitor.hold_time_s', 'value': 3}])
        assert ros_value('hold_time_s') == 3.0
        # outside the declared range: the node refuses, the value stays, the reason is shown
        answer = client.parameters('setParameters', 'set3', parameters=[
            {'name': '/compliance_monitor.hold_time_s', 'value': -5.0}])
        assert answer['parameters'][0]['value'] == 3.0
        assert ros_value('hold_time_s') == 3.0
        status = client.wait_op('status', lambda m: 'hold_time_s' in m['message'])
        assert status['level'] == 2 and 'refused by compliance_monitor' in status['message']
        # the wrong type: refused here with the rule, the node never asked
        client.parameters('setParameters', 'set4', parameters=[
            {'name': '/compliance_monitor.hold_time_s', 'value': 'long'}])
        status = client.wait_op('status', lambda m: "'long' refused" in m['message'])
        assert 'expected a number' in status['message']
        assert ros_value('hold_time_s') == 3.0
        # a change made in ROS reaches a client subscribed to that parameter
        client.ws.send(json.dumps({'op': 'subscribeParameterUpdates',
                                   'parameterNames': ['/compliance_monitor.hold_time_s']}))
        # a request after it, answered, so the server took the subscription (in order)
        client.parameters('getParameters', 'after-subscribe', parameterNames=[])
        future = ros_params.set_parameters([rclpy.parameter.Parameter('hold_time_s',
                                                                      value=7.5)])
        executor.spin_until_future_complete(future, timeout_sec=WAIT_S)
        assert future.result().results[0].successful
        update = client.wait_op('parameterValues', lambda m: 'id' not in m and any(
            p['name'] == '/compliance_monitor.hold_time_s' and p['value'] == 7.5
            for p in m['parameters']))
        assert update['parameters'][0]['type'] == 'float64'
    finally:
        if client is not None:
            client.close()
        observer.destroy_node()
        server_log = _stop(server)
        _stop(monitor)
    assert 'hold_time_s' in server_log and 'refused' in server_log
    assert 'Callback failed' not in server_log      # every SDK callback is answered


class StalledClient:
    """Opens the WebSocket, subscribes, then never reads (a tiny receive buffer)."""

    def __init__(self, port: int, channel_ids: list[int]) -> None:
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.connect(('127.0.0.1', port))
        key = 'dGhlIHNhbXBsZSBub25jZQ=='
        self.sock.sendall((f'GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n'
                           f'Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n'
                           f'Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {SUBPROTOCOL}'
                           '\r\n\r\n').encode())
        response = b''
        while b'\r\n\r\n' not in response:
            response += self.sock.recv(1)
        assert response.startswith(b'HTTP/1.1 101'), response
        subs = [{'id': k + 1, 'channelId': c} for k, c in enumerate(channel_ids)]
        self._send_text(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    def _send_text(self, text: str) -> None:
        payload = text.encode()
        mask = os.urandom(4)
        header = bytes([0x81]) + (bytes([0x80 | 126]) + struct.pack('>H', len(payload))
                                  if len(payload) >= 126 else bytes([0x80 | len(payload)]))
        self.sock.sendall(header + mask + bytes(b ^ mask[k % 4] for k, b in enumerate(payload)))

    def close(self) -> None:
        self.sock.close()


def read_frames(sock: socket.socket) -> list[bytes]:
    """Read the unmasked server frames' payloads until the socket is quiet for its timeout."""
    buffer = b''
    try:
        while True:
            chunk = sock.recv(1 << 16)
            if not chunk:
                break
            buffer += chunk
    except socket.timeout:
        pass
    frames, at = [], 0
    while at + 2 <= len(buffer):
        size, start = buffer[at + 1] & 0x7F, at + 2
        if size == 126:
            size, start = struct.unpack_from('>H', buffer, at + 2)[0], at + 4
        elif size == 127:
            size, start = struct.unpack_from('>Q', buffer, at + 2)[0], at + 10
        if start + size > len(buffer):
            break
        frames.append(buffer[start:start + size])
        at = start + size
    return frames


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_a_client_that_stops_reading_never_stalls_the_graph():
    port = free_port()
    probe = Spinner(name='fox_probe')
    ready = ['fox_probe:' + t for t in STREAMS] + ['foxglove_server:' + t for t in STREAMS]
    thread, result = run_in_thread(GraphOptions(
        passages=1, foxglove=True, wait_for_nodes=ready,
        node_parameters={'foxglove_server': {'port': port}}))
    reader = FoxgloveClient(port)
    channels = reader.advertised()
    stalled = StalledClient(port, [channels[t]['id'] for t in STREAMS])
    try:
        reader.subscribe(STREAMS)
        thread.join(240.0)
        assert 'error' not in result, result.get('error')
        assert len(result['verdicts']) == 1          # the graph finished its passage
        # the reading client got every sample the ROS subscriber got while both listened
        stamps, _ = probe.node.stream('acceleration')
        imu = decoder(channels[STREAMS[0]])
        got = common_window(probe, lambda: reader.messages(STREAMS[0]), stamps, lambda m: (
            m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m.linear_acceleration.z),
            imu)
        assert_every_sample(got, stamps, -probe.node.stream('acceleration')[1], PERIOD_NS)
        status = probe.node.status_values(STATUS_NAME)
        assert 0 < int(status[f'Forwarded {STREAMS[0]} (messages)']) <= len(
            reader.messages(STREAMS[0]))
        assert status['Clients watching'] == '2'
        assert status['Send queue per client (messages)'] == '1024'
    finally:
        stalled.close()
        reader.close()
        probe.stop()


# ---------------------------------------------------------- the bounded send queue

@pytest.mark.ros
def test_the_send_queue_is_bounded_and_forwarding_never_waits(context):
    node = FoxgloveServer(context=context, parameter_overrides=[
        rclpy.parameter.Parameter('port', value=0),
        rclpy.parameter.Parameter('message_backlog_size', value=16)])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        reader = FoxgloveClient(node.port)
        channel = reader.advertised()[contract.DIAGNOSTICS.name]
        stalled = StalledClient(node.port, [channel['id']])
        while contract.DIAGNOSTICS.name not in node.subscribed_topics:
            executor.spin_once(timeout_sec=0.05)
        forward = node.forwarder(contract.DIAGNOSTICS.name)
        payload = bytes(1000)
        for _ in range(20000):                 # 20 MB: more than the socket buffers hold
            forward(payload)
        stalled.sock.settimeout(2.0)
        received = len([f for f in read_frames(stalled.sock) if f[:1] == b'\x01'])
        assert node.counters.forwarded_by_topic[contract.DIAGNOSTICS.name] == 20000
        assert 0 < received < 20000            # the oldest were dropped for this client
        # the last watcher gone, the topic is unsubscribed in ROS (nothing more is taken)
        stalled.close()
        deadline = time.monotonic() + WAIT_S
        while contract.DIAGNOSTICS.name in node.subscribed_topics:
            assert time.monotonic() < deadline, 'still subscribed after the client left'
            executor.spin_once(timeout_sec=0.05)
        reader.close()
    finally:
        node.destroy_node()


# A fresh process: foxglove-sdk notices one send-queue overflow per process (see
# live/foxglove_channels.py), so the first overflow of this child is the one it reports.
_OVERFLOW_CHILD = r"""
import json, sys, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
sys.path.insert(0, sys.argv[1])
from test_foxglove_server import FoxgloveClient, StalledClient
from ved_bridge_sim import contract
from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.foxglove_server import FoxgloveServer, STATUS_NAME

context = rclpy.Context()
rclpy.init(context=context)
node = FoxgloveServer(context=context, parameter_overrides=[
    Parameter('port', value=0), Parameter('message_backlog_size', value=16),
    Parameter('status_period_s', value=0.2)])
listener = rclpy.create_node('overflow_probe', context=context)
statuses = []
listener.create_subscription(
    topics.DIAGNOSTICS.msg_type, contract.DIAGNOSTICS.name,
    lambda msg: statuses.extend((ord(s.level), s.message, {v.key: v.value for v in s.values})
                                for s in msg.status if s.name == STATUS_NAME),
    topics.DIAGNOSTICS_QOS)
executor = SingleThreadedExecutor(context=context)
executor.add_node(node)
executor.add_node(listener)


def spin_until(check, timeout_s=20.0):
    deadline = time.monotonic() + timeout_s
    while not check():
        assert time.monotonic() < deadline
        executor.spin_once(timeout_sec=0.05)


reader = FoxgloveClient(node.port)
channel = reader.advertised()[contract.DIAGNOSTICS.name]
stalled = StalledClient(node.port, [channel['id']])
spin_until(lambda: contract.DIAGNOSTICS.name in node.subscribed_topics)
spin_until(lambda: statuses)
before = statuses[-1]
forward = node.forwarder(contract.DIAGNOSTICS.name)
for _ in range(20000):
    forward(bytes(1000))
statuses.clear()
spin_until(lambda: any(level == 1 for level, _, _ in statuses))
after = [s for s in statuses if s[0] == 1][0]
host, port = stalled.sock.getsockname()
print(json.dumps({'before': before[2]['Dropped messages'], 'before_level': before[0],
                  'after': after[2]['Dropped messages'], 'message': after[1],
                  'stalled': f'{host}:{port}'}))
stalled.close()
reader.close()
node.destroy_node()
"""


@pytest.mark.processes
def test_an_overflowing_send_queue_turns_the_status_to_warn_with_its_client():
    done = subprocess.run([sys.executable, '-c', _OVERFLOW_CHILD, str(Path(__file__).parent)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    # before: a sound "none" (the SDK notices the first overflow of a process)
    assert seen['before'].startswith('none: no client send queue has overflowed')
    assert seen['before_level'] == 0
    # after: WARN, naming the stalled client (not the reading one), drops not counted
    assert seen['after'].startswith(f'yes: the send queue of client {seen["stalled"]} '
                                    'overflowed'), seen
    assert 'further drops are not counted' in seen['after']
    assert 'messages dropped' in seen['message']


def test_the_launch_file_starts_the_server_on_its_argument(monkeypatch):
    import importlib.util

    from test_config import _fake_launch_modules

    made = _fake_launch_modules(monkeypatch)
    spec = importlib.util.spec_from_file_location(
        'ved_launch', ROOT / 'launch' / 'ved_bridge_sim.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.generate_launch_description()
    arguments = {args[0]: kw for kind, args, kw in made if kind == 'DeclareLaunchArgument'}
    assert arguments['foxglove']['default_value'] == 'false'
    assert arguments['foxglove_port']['default_value'] == '8765'
    node, = [kw for kind, _, kw in made if kind == 'Node'
             and kw['executable'] == 'foxglove_server']
    assert node['condition'] == ('IfCondition', (('LaunchConfiguration', ('foxglove',), {}),),
                                 {})
    port = node['parameters'][0]['port']
    assert port == ('ParameterValue', (('LaunchConfiguration', ('foxglove_port',), {}),),
                    {'value_type': int})
    assert 'use_sim_time' in node['parameters'][0]


# ---------------------------------------------------------- a viaduct's span topics

@pytest.mark.ros
def test_a_span_topic_is_offered_once_its_publisher_appears_and_forwards_cdr(context):
    span_topic = contract.span_topic(contract.ACCELERATION, 2)
    node = FoxgloveServer(context=context, parameter_overrides=[
        rclpy.parameter.Parameter('port', value=0)])
    publisher_node = rclpy.create_node('span_publisher', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(publisher_node)
    client = None
    try:
        client = FoxgloveClient(node.port)
        for _ in range(10):              # two retry periods: no publisher, no channel
            executor.spin_once(timeout_sec=0.05)
        assert span_topic.name not in client.advertised()
        assert contract.ACCELERATION.name in client.advertised()
        imu = topics.VIADUCT_TOPICS[0]
        assert imu.name == span_topic.name
        publisher = publisher_node.create_publisher(imu.msg_type, imu.name, imu.qos)
        deadline = time.monotonic() + WAIT_S
        while span_topic.name not in client.advertised():
            assert time.monotonic() < deadline, 'the span topic was never advertised'
            executor.spin_once(timeout_sec=0.05)
        channel = client.advertised()[span_topic.name]
        assert channel['schemaName'] == 'sensor_msgs/msg/Imu'
        client.subscribe([span_topic.name])
        while span_topic.name not in node.subscribed_topics:
            assert time.monotonic() < deadline, 'never subscribed in ROS'
            executor.spin_once(timeout_sec=0.05)
        message = imu.msg_type()
        message.header.frame_id = contract.span_frame(2)
        message.linear_acceleration.z = -1.25
        while not client.messages(span_topic.name):
            assert time.monotonic() < deadline, 'no message forwarded'
            publisher.publish(message)
            executor.spin_once(timeout_sec=0.05)
        decoded = decoder(channel)(client.messages(span_topic.name)[0][1])
        assert decoded.header.frame_id == 'span_2/deck_midspan'
        assert decoded.linear_acceleration.z == -1.25
    finally:
        if client is not None:
            client.close()
        publisher_node.destroy_node()
        node.destroy_node()


@pytest.mark.ros
def test_span_topics_off_offers_none_and_an_unknown_topic_is_refused(context):
    with pytest.raises(ValueError, match='nor a span topic of a viaduct'):
        FoxgloveServer(context=context, parameter_overrides=[
            rclpy.parameter.Parameter('port', value=0),
            rclpy.parameter.Parameter('topics', value=['/bridge/span_9/midspan/acceleration'])])
    node = FoxgloveServer(context=context, parameter_overrides=[
        rclpy.parameter.Parameter('port', value=0),
        rclpy.parameter.Parameter('span_topics', value=False),
        rclpy.parameter.Parameter('topics', value=[contract.CLOCK.name,
                                                   '/compliance/span_3/verdict'])])
    publisher_node = rclpy.create_node('span_publisher', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(publisher_node)
    client = None
    try:
        span_2 = topics.VIADUCT_TOPICS[0]
        publisher_node.create_publisher(span_2.msg_type, span_2.name, span_2.qos)
        client = FoxgloveClient(node.port)
        deadline = time.monotonic() + 2.0       # ten retry periods with span 2's publisher up
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        # named in topics: offered at once, publisher or not; the others never
        assert sorted(client.advertised()) == ['/clock', '/compliance/span_3/verdict']
    finally:
        if client is not None:
            client.close()
        publisher_node.destroy_node()
        node.destroy_node()
