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
``mcap_recorder``: record topics to a ROS 2 MCAP file, byte for byte as received.

Subscriptions are raw (the CDR bytes are stored as they arrive, never deserialised), created
as soon as a publisher appears, with the QoS its publishers offer (reliable and transient local
when all of them are, so latched descriptions and verdicts are caught even when published before
the recorder started). Each channel carries the publishers' ``offered_qos_profiles`` and the
``topic_type_hash``; the schemas are built from the installed ``.msg`` files.

Default topics: every topic of the suite (docs/ARCHITECTURE.md) and ``/parameter_events`` (so
run-time parameter changes are in the file); ``all_topics`` records whatever is discovered.

Provenance: a ``ved_bridge_sim.provenance`` metadata record at start (package version, host,
start time, recorder parameters, the run configuration and its SHA-256), one
``ved_bridge_sim.node_parameters`` record per node of the graph (all its parameters, read
through its parameter services), and ``ved_bridge_sim.run_end`` at a clean finish.

Timing: ``log_time`` is the receive time on the recorder's clock (sim time with
``use_sim_time``; messages that arrive before the first ``/clock`` get its first value),
``publish_time`` the sender's source timestamp, as rosbag2 does.

SIGINT and SIGTERM finish the file (summary, Statistics, footer) after taking the messages
still queued (up to 3 s). The subscriptions keep the last 10000 messages, so a burst that the
recorder takes a moment to write is not dropped. Chunks close every
``chunk_duration_s`` and are synced, so a SIGKILL loses at most the open chunk and
``ved-bridge recover`` rebuilds the index. A path that cannot be written, or too little free
space, stops the node at start with one clear line; a write error later (disk full) stops the
recording cleanly and leaves a truncated file that readers reject and ``recover`` repairs.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
from pathlib import Path
import shutil
import sys
import time
from typing import Any, Optional, Sequence

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidTopicNameException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.validate_full_topic_name import validate_full_topic_name
from std_msgs.msg import Empty

from .parameter_reader import ParameterHarvester
from .params import BatchTakeUnavailable, declare, run_node, take_queued
from .rclpy_qos import (message_class, qos_from_rclpy, rclpy_qos,
                        subscription_qos)

from ..contract import RECORDER_MATCHED_TOPIC
from ..recording import suite
from ..recording.errors import RecorderStartError, RecordingWriteError, SchemaError
from ..recording.run_provenance import canonical_sha256, start_record
from ..recording.schemas import message_schema
from ..recording.suite import (DEFAULT_RECORDED_TOPICS, NODE_PARAMETERS_RECORD,
                               PROVENANCE_RECORD, RUN_END_RECORD)
from ..recording.writer import COMPRESSIONS, McapRecordingWriter

HIDDEN_TOPICS = ('/rosout', '/parameter_events')
DRAIN_LIMIT_S = 3.0  # at most this long to take queued messages after SIGINT / SIGTERM


QUEUE_DEPTH_RANGE = (1, 100_000)
CHUNK_SIZE_RANGE_BYTES = (1, 1 << 30)


class McapRecorder(Node):
    """Record topics to one MCAP file; call :meth:`finish` (or signal the process) to end it."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('mcap_recorder', **kwargs)
        p = self._declare_parameters()
        self._output = Path(p['output_path']).expanduser()
        self._check_output(p['min_free_bytes'], p['overwrite'])
        self._depth = p['queue_depth']
        self._wanted = [t for t in p['topics'] if t]
        self._all_topics = p['all_topics']
        self._exclude = set(p['exclude_topics'])
        self._query_parameters = p['record_node_parameters']
        self._max_duration_s = p['max_duration_s']
        self._started_monotonic = time.monotonic()
        self._topic_channels: dict[str, int] = {}
        self._raw_subscriptions: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._pending: list[tuple[int, bytes, int]] = []
        self._harvester = ParameterHarvester(self, self._store_parameters)
        self._node_parameters: dict[str, dict[str, Any]] = {}
        self.failure: Optional[str] = None
        self.stop_requested = False
        self._batch_take = True
        provenance = self._provenance(p)  # before the file exists: a bad input writes nothing
        try:
            self._writer = McapRecordingWriter(
                self._output, chunk_size_bytes=p['chunk_size_bytes'],
                chunk_duration_s=p['chunk_duration_s'], compression=p['compression'],
                fsync=p['fsync'])
        except RecordingWriteError as err:
            raise RecorderStartError(str(err)) from None
        try:
            self._writer.start()
            self._writer.add_metadata(PROVENANCE_RECORD, provenance)
        except RecordingWriteError as err:
            self._writer.abort()
            self._output.unlink(missing_ok=True)
            raise RecorderStartError(f'cannot start recording to {self._output}: '
                                     + str(err).split(' Recording stopped')[0]) from None
        self._matched_marker = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(p['discovery_period_s'], self._on_discovery,
                                                  clock=steady)
        self._chunk_timer = self.create_timer(max(p['chunk_duration_s'] / 2.0, 0.05),
                                              self._on_chunk_timer, clock=steady)
        if not self._all_topics:
            # the suite's topics at once (a passage, peak or verdict published before the
            # recorder started is still recorded), but the simulator's streams once their
            # publisher is known: then "the recorder subscribes the acceleration" (the train
            # publisher's wait_for_recorder) means it has discovered the simulator's
            # publisher, and a passage's first seconds are not lost while the two still
            # discover each other (up to DDS's 3 s announcement period, measured)
            for topic, type_name in suite.TOPIC_TYPES.items():
                if topic in self._wanted and topic not in suite.DISCOVERED_STREAMS:
                    self._subscribe(topic, type_name, [], self._contract_qos(topic))
        self._on_discovery()
        self.get_logger().info(
            f'recording {"all topics" if self._all_topics else self._wanted} to {self._output}')

    # ---------------------------------------------------------------------------- set-up

    def _declare_parameters(self) -> dict[str, Any]:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime('%Y%m%d_%H%M%S')
        specs = [
            ('output_path', f'ved_bridge_{stamp}.mcap', 'MCAP file to write [path]', None),
            ('topics', list(DEFAULT_RECORDED_TOPICS), 'topics to record [names]', None),
            ('all_topics', False, 'record every topic discovered [bool]', None),
            ('exclude_topics', list(HIDDEN_TOPICS), 'topics never recorded with all_topics '
             '[names]', None),
            ('overwrite', False, 'replace output_path if it exists [bool]', None),
            ('queue_depth', 10000, 'subscription history depth [messages]', QUEUE_DEPTH_RANGE),
            ('chunk_size_bytes', 262144, 'close a chunk at this size [bytes]',
             CHUNK_SIZE_RANGE_BYTES),
            ('chunk_duration_s', 0.5, 'close and sync a chunk at this age (wall time) [s]',
             (0.01, 3600.0)),
            ('compression', '', 'chunk compression: empty, zstd or lz4 [-]', None),
            ('fsync', True, 'sync the file after each chunk [bool]', None),
            ('min_free_bytes', 16 * 1024 * 1024, 'refuse to start below this free space '
             '[bytes]', (0, 2**62)),
            ('discovery_period_s', 0.2, 'how often to look for new topics and nodes [s]',
             (0.01, 60.0)),
            ('record_node_parameters', True, "store every node's parameters [bool]", None),
            ('run_config', '', 'JSON or YAML text describing the run (stored and hashed) [-]',
             None),
            ('run_config_file', '', 'scenario/train file describing the run (stored, hashed) '
             '[path]', None),
            ('max_duration_s', 0.0, 'stop by itself after this wall time, 0 = never [s]',
             (0.0, 1.0e7)),
        ]
        values = {}
        for name, default, description, value_range in specs:
            values[name] = declare(self, name, default, description, value_range=value_range,
                                   read_only=True)
        for name in ('topics', 'exclude_topics'):
            bad = [t for t in values[name] if not isinstance(t, str) or not t.strip()]
            if bad or (name == 'topics' and not values[name] and not values['all_topics']):
                raise RecorderStartError(f'{name} must be a list of topic names, none empty, '
                                         f'got {values[name]!r}')
            for topic in values[name]:
                try:
                    validate_full_topic_name(topic if topic.startswith('/') else '/' + topic)
                except InvalidTopicNameException as error:
                    raise RecorderStartError(f'{name} entry {topic!r} is not a valid ROS topic '
                                             f'name: {error}') from None
        if values['compression'] not in COMPRESSIONS:
            raise RecorderStartError(f'compression must be one of {COMPRESSIONS}, '
                                     f'got {values["compression"]!r}')
        return values

    def _check_output(self, min_free_bytes: int, overwrite: bool) -> None:
        path = self._output
        if path.is_dir():
            raise RecorderStartError(f'output {path} is a directory; give a file name')
        if path.exists() and not overwrite:
            raise RecorderStartError(f'{path} exists; choose another output_path or set '
                                     'overwrite:=true')
        folder = path.parent if str(path.parent) else Path('.')
        if not folder.is_dir():
            raise RecorderStartError(f'cannot record to {path}: folder {folder} does not exist')
        if not os.access(folder, os.W_OK | os.X_OK):
            raise RecorderStartError(f'cannot record to {path}: folder {folder} is not writable')
        if path.exists() and not os.access(path, os.W_OK):
            raise RecorderStartError(f'cannot record to {path}: the file is not writable')
        free = shutil.disk_usage(folder).free
        if free < min_free_bytes:
            raise RecorderStartError(
                f'cannot record to {path}: only {free / 2**20:.1f} MiB free in {folder} '
                f'(min_free_bytes = {min_free_bytes / 2**20:.1f} MiB)')

    def _provenance(self, p: dict[str, Any]) -> dict[str, str]:
        file_text = ''
        if p['run_config_file']:
            try:
                file_text = Path(p['run_config_file']).expanduser().read_text()
            except OSError as err:
                raise RecorderStartError(f'run_config_file {p["run_config_file"]!r}: '
                                         f'{err.strerror}') from None
        try:
            rmw = rclpy.get_rmw_implementation_identifier()
        except Exception:  # only informative
            rmw = os.environ.get('RMW_IMPLEMENTATION', '')
        return start_record(p, file_text, rmw, self.get_parameter('use_sim_time').value)

    # --------------------------------------------------------------------------- discovery

    def _on_discovery(self) -> None:
        if self.stop_requested:
            return
        if self._max_duration_s > 0.0 and (
                time.monotonic() - self._started_monotonic >= self._max_duration_s):
            self.get_logger().info(f'max_duration_s = {self._max_duration_s} reached')
            self.stop_requested = True
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._raw_subscriptions or topic in self._skipped:
                continue
            if self._all_topics:
                if topic in self._exclude:
                    continue
            elif topic not in self._wanted:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            if not self._all_topics and topic in suite.DISCOVERED_STREAMS:
                self._subscribe(topic, suite.TOPIC_TYPES[topic], publishers,
                                self._contract_qos(topic))
                continue
            self._subscribe(topic, types[0], publishers)
        self._mark_matched()
        if self._query_parameters:
            self._harvester.poll()

    def _mark_matched(self) -> None:
        """Subscribe to the readiness marker once every stream subscription has matched."""
        if self._matched_marker is not None or self._all_topics:
            return
        streams = [t for t in suite.DISCOVERED_STREAMS if t in self._wanted]
        subscriptions = [self._raw_subscriptions.get(t) for t in streams]
        if not streams or any(s is None or s.get_publisher_count() < 1 for s in subscriptions):
            return
        self._matched_marker = self.create_subscription(
            Empty, RECORDER_MATCHED_TOPIC, lambda msg: None, 1)
        self.get_logger().info(f'the streams are matched ({", ".join(streams)}): a passage '
                               f'starting now is recorded whole')

    def _contract_qos(self, topic: str) -> QoSProfile:
        """Return the contract QoS of a suite topic, at the recorder's depth."""
        return rclpy_qos(dataclasses.replace(suite.TOPIC_QOS[topic], depth=self._depth))

    def _subscribe(self, topic: str, type_name: str, publishers: Sequence[Any],
                   qos: Optional[QoSProfile] = None) -> None:
        """
        Make a raw subscription; the channel is registered with the first message.

        ``qos`` (a contract topic subscribed before any publisher exists) or the request that
        matches every offer of ``publishers``.

        """
        try:
            msg_type = message_class(type_name)
            message_schema(type_name)
        except (ImportError, AttributeError, ValueError, SchemaError) as err:
            self._skipped.add(topic)
            self.get_logger().warning(f'not recording {topic}: type {type_name} unavailable '
                                      f'({err})')
            return
        offers = [qos_from_rclpy(info.qos_profile) for info in publishers]
        request = qos if qos is not None else subscription_qos(offers, self._depth)

        def on_message(data: bytes, info: Any) -> None:
            self._on_message(topic, type_name, data, info)
            self._take_queued(topic, type_name)

        self._raw_subscriptions[topic] = self.create_subscription(
            msg_type, topic, on_message, request, raw=True)
        latched = ' (transient local)' if request.durability == \
            DurabilityPolicy.TRANSIENT_LOCAL else ''
        self.get_logger().info(f'recording {topic} [{type_name}]{latched}')

    def _register_channel(self, topic: str, type_name: str) -> Optional[int]:
        offers = [qos_from_rclpy(info.qos_profile)
                  for info in self.get_publishers_info_by_topic(topic)]
        if not offers and topic in suite.TOPIC_QOS:
            offers = [suite.TOPIC_QOS[topic]]
        schema = message_schema(type_name)
        try:
            schema_id = self._writer.add_schema(schema)
            channel_id = self._writer.add_channel(topic, schema_id, offers, schema.type_hash)
        except RecordingWriteError as err:
            self._fail(str(err))
            return None
        self._topic_channels[topic] = channel_id
        return channel_id

    def _store_parameters(self, node: str, values: dict[str, Any]) -> bool:
        if not self._writer.is_open:
            return False
        values = dict(sorted(values.items()))
        self._node_parameters[node] = values
        record = {'node': node, 'sha256': canonical_sha256(values),
                  'parameters_json': json.dumps(values, sort_keys=True, default=str)}
        record.update({f'param:{k}': json.dumps(v, default=str) for k, v in values.items()})
        try:
            self._writer.add_metadata(NODE_PARAMETERS_RECORD, record)
        except RecordingWriteError as err:
            self._fail(str(err))
            return True
        self.get_logger().info(f'stored {len(values)} parameters of {node}')
        return True

    # ---------------------------------------------------------------------------- messages

    def _on_message(self, topic: str, type_name: str, data: bytes, info: Any) -> None:
        if not self._writer.is_open:
            return
        channel_id = self._topic_channels.get(topic)
        if channel_id is None:
            channel_id = self._register_channel(topic, type_name)
            if channel_id is None:
                return
        now_ns = self.get_clock().now().nanoseconds
        publish_ns = int(info.get('source_timestamp', 0)) if isinstance(info, dict) else 0
        try:
            if now_ns == 0:
                # use_sim_time and no /clock yet: keep until the clock starts.
                self._pending.append((channel_id, bytes(data), publish_ns))
                return
            if self._pending:
                for pending_channel, pending_data, pending_publish in self._pending:
                    self._writer.add_message(pending_channel, now_ns, pending_data,
                                             pending_publish)
                self._pending.clear()
            self._writer.add_message(channel_id, now_ns, data, publish_ns)
        except RecordingWriteError as err:
            self._fail(str(err))

    def _take_queued(self, topic: str, type_name: str) -> None:
        """
        Store the topic's messages already queued in this callback (``params.take_queued``).

        It keeps the recorder ahead of a 400 Hz pair of streams at several times real time.
        """
        if not self._batch_take:
            return
        subscription = self._raw_subscriptions.get(topic)
        if subscription is None:
            return
        try:
            for msg, info in take_queued(subscription):
                if not self._writer.is_open:
                    return
                self._on_message(topic, type_name, msg, info)
        except BatchTakeUnavailable as err:
            self._batch_take = False
            self.get_logger().warning(f'batched take unavailable ({err}); one message per '
                                      'executor wake-up', once=True)

    def _on_chunk_timer(self) -> None:
        if not self._writer.is_open:
            return
        try:
            self._writer.close_chunk_if_old()
        except RecordingWriteError as err:
            self._fail(str(err))

    def _fail(self, reason: str) -> None:
        if self.failure is None:
            self.failure = reason
            self.get_logger().error(reason)
        self.stop_requested = True

    # ------------------------------------------------------------------------------- end

    @property
    def parameters_pending(self) -> bool:
        """Tell whether a node's parameters were asked for and are not all in."""
        return self._harvester.pending

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._writer.message_count

    @property
    def output(self) -> Path:
        """Return the file being written."""
        return self._output

    def finish(self) -> bool:
        """Finish the file (summary, Statistics, footer); False if the recording failed."""
        for node, state, requests in self._harvester.unfinished():
            self.get_logger().warning(f'parameters of {node} not stored: {state} '
                                      f'({requests} request(s))')
        if self._writer.is_open:
            try:
                now_ns = self.get_clock().now().nanoseconds
                for channel_id, data, publish_ns in self._pending:
                    self._writer.add_message(channel_id, now_ns, data, publish_ns)
                self._pending.clear()
                counts = {topic: self._writer.statistics().channel_message_counts.get(cid, 0)
                          for topic, cid in self._topic_channels.items()}
                self._writer.add_metadata(RUN_END_RECORD, {
                    'end_time_utc': datetime.datetime.now(datetime.timezone.utc).isoformat(),
                    'end_time_ns': str(time.time_ns()),
                    'message_counts_json': json.dumps(counts, sort_keys=True),
                    'nodes_json': json.dumps(sorted(self._node_parameters)),
                    'graph_parameters_sha256': canonical_sha256(self._node_parameters),
                })
                self._writer.finish()
            except RecordingWriteError as err:
                self._fail(str(err))
        if self.failure is None:
            self.get_logger().info(f'finished {self._output}: {self._writer.message_count} '
                                   f'messages, {self._writer.bytes_written} bytes')
        self._writer.abort()
        return self.failure is None


def drain(executor: Any, recorder: McapRecorder, quiet_s: float = 0.2,
          limit_s: float = DRAIN_LIMIT_S) -> None:
    """
    Drain the recorder after a stop request.

    Take what is still queued until ``quiet_s`` without a message, and the answers of
    parameter requests already sent; at most ``limit_s``.
    """
    deadline = time.monotonic() + limit_s
    last_count, last_change = recorder.message_count, time.monotonic()
    while time.monotonic() < deadline and (time.monotonic() - last_change < quiet_s
                                           or recorder.parameters_pending):
        executor.spin_once(timeout_sec=0.02)
        if recorder.message_count != last_count:
            last_count, last_change = recorder.message_count, time.monotonic()


def finish_after_spin(executor: Any, recorder: McapRecorder) -> int:
    """
    ``run_node``'s ``after_spin`` of the recorder: drain, then finish the file; the exit code.

    The drain (:func:`drain`) is skipped after a write failure; the file is finished (or left
    truncated for ``recover`` when that fails) whatever happens. 0 when the recording is whole.

    """
    try:
        if recorder.failure is None:
            drain(executor, recorder)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError as err:
        if 'context is not valid' not in str(err):
            raise
    finally:
        ok = recorder.finish()
    return 0 if ok else 1


def _stop_requested(recorder: McapRecorder) -> bool:
    return recorder.stop_requested


def main(args: Optional[Sequence[str]] = None) -> int:
    """Console script ``mcap_recorder``: record until SIGINT / SIGTERM (exit 0) or a failure."""
    problem = _bad_parameter_override(sys.argv if args is None else args)
    if problem:
        print(f'mcap_recorder: cannot start: {problem}', file=sys.stderr)
        return 1
    return run_node(McapRecorder, 'mcap_recorder', args, stop_requested=_stop_requested,
                    after_spin=finish_after_spin)


def _bad_parameter_override(argv: Sequence[str]) -> str:
    """
    Why a ``-p name:=value`` of the command line cannot be a parameter ('' if all can).

    Rcl takes the value as YAML and refuses mappings and nested lists with a log line of its own
    and an error, so they are caught first and said in one line.
    """
    import yaml
    argv = list(argv)
    for flag, rule in zip(argv, argv[1:]):
        if flag not in ('-p', '--param') or ':=' not in rule:
            continue
        name, _, text = rule.partition(':=')
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            continue  # rcl takes it as a string
        if isinstance(value, dict) or (
                isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value)):
            return (f'parameter {name}: value {text!r} is a YAML mapping or nested list; a '
                    'parameter is a scalar or a flat list (for text, quote it: '
                    f'-p \'{name}:="{text}"\')')
    return ''


if __name__ == '__main__':
    sys.exit(main())
