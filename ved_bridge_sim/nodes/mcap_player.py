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
``mcap_player`` / ``ved-bridge play FILE``: republish a recorded MCAP file into a live graph.

Messages go out in log-time order with their recorded spacing divided by ``rate``, from the
stored CDR bytes (never re-serialised), each topic with the QoS its recorded publishers offered
(``offered_qos_profiles``: a latched topic is replayed transient local; a file written by
another tool without them gets the suite's documented QoS for the suite's topics, and the
player says so); ``/parameter_events`` and ``/rosout`` only when asked for by name. With
``clock`` the player publishes ``/clock`` from the recorded time at ``clock_frequency_hz`` of
recorded time, and only then (the recorded ``/clock`` channel is not replayed), so nodes with
``use_sim_time`` follow the recording at any rate. Damaged chunks are skipped with one line
saying how many messages were dropped (:func:`.reading.open_recording`); a topic asked for
that the file does not have is refused. ``start_offset_s``
and ``duration_s`` replay a window of the recording (one passage, say); latched topics then
first get their last message from before the window, the state a late subscriber would see.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from typing import Any, Optional, Sequence

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rosgraph_msgs.msg import Clock

from .params import run_node
from .rclpy_qos import message_class, rclpy_qos

from ..contract import layouts, NS_PER_S, STREAM_DEPTH
from ..physics.plausibility import Bound, CLOCK_FREQUENCY_HZ
from ..recording.qos import load_profiles, replay_profile
from ..recording.reading import open_recording, Recording, RecordingInputError
from ..recording.suite import CLOCK, CLOCK_QOS, TOPIC_QOS

# the replay's speed factor: 1000x replays an hour in 3.6 s, at most what the publishers and
# the executor can keep up with (docs/RECORDING.md); beyond that a typo
PLAY_RATE = Bound('rate', 0.001, 1000.0, '')

DAMAGED_EXIT_CODE = 3  # played, without the damaged chunks of the file
NOT_REPLAYED_BY_DEFAULT = ('/parameter_events', '/rosout')


class McapPlayer(Node):
    """
    Publishers for the channels of one recording; :meth:`play` sends the messages.

    Parameters (ROS): ``file``, ``rate`` (> 0, 1 = recorded timing), ``clock`` (publish
    ``/clock`` from the recorded time), ``clock_frequency_hz`` (of recorded time),
    ``clock_tail_s`` (keep ``/clock`` going that long of recorded time after the last message),
    ``topics`` (empty: all), ``wait_for_subscribers_s`` (wait that long at most for every
    replayed volatile topic to have a subscriber before starting; latched topics reach late
    subscribers anyway), ``start_offset_s`` (skip that much recorded time from the first
    message) and ``duration_s`` (replay that much recorded time, 0 for all).

    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('mcap_player', **kwargs)
        self.file = self.declare_parameter('file', '').value
        self.rate = float(self.declare_parameter('rate', 1.0).value)
        self.publish_clock = bool(self.declare_parameter('clock', False).value)
        self.clock_frequency_hz = float(self.declare_parameter('clock_frequency_hz', 100.0).value)
        self.topics = [t for t in self.declare_parameter('topics', ['']).value if t]
        self.wait_for_subscribers_s = float(
            self.declare_parameter('wait_for_subscribers_s', 0.0).value)
        self.clock_tail_s = float(self.declare_parameter('clock_tail_s', 0.0).value)
        self.start_offset_s = float(self.declare_parameter('start_offset_s', 0.0).value)
        self.duration_s = float(self.declare_parameter('duration_s', 0.0).value)
        if not self.file:
            raise ValueError('no file to play: set the file parameter')
        for name, rule in (('rate', '> 0'), ('clock_frequency_hz', '> 0'),
                           ('clock_tail_s', '>= 0'), ('wait_for_subscribers_s', '>= 0'),
                           ('start_offset_s', '>= 0'), ('duration_s', '>= 0')):
            value = getattr(self, name)
            if not (math.isfinite(value) and (value > 0.0 if rule == '> 0' else value >= 0.0)):
                raise ValueError(f'{name} must be finite and {rule}, got {value!r}')
        CLOCK_FREQUENCY_HZ.check(self.clock_frequency_hz, 'clock_frequency_hz')  # bounded work
        PLAY_RATE.check(self.rate, 'rate')   # a rate no publisher keeps up with is a typo
        self.recording: Recording = open_recording(self.file)
        missing = [t for t in self.topics if t not in self.recording.channels()]
        if missing:
            self.recording.close()
            raise ValueError(f'topics {missing} are not in {self.file} (it has '
                             f'{sorted(self.recording.channels())})')
        self.defaulted_qos: list[str] = []
        self._channel_publishers: dict[int, Any] = {}
        self._latched: set[int] = set()
        self.skipped: dict[str, str] = {}
        self._build_publishers()
        if not self._channel_publishers:
            why = '; '.join(f'{t}: {r}' for t, r in sorted(self.skipped.items()))
            self.recording.close()
            raise ValueError(f'nothing to replay from {self.file}: '
                             + (why or 'no channel left after --topics and the defaults'))
        self._clock_publisher = (self.create_publisher(Clock, CLOCK, rclpy_qos(CLOCK_QOS))
                                 if self.publish_clock else None)
        self.stop_event = threading.Event()
        self.finished = threading.Event()
        self._play_thread: Optional[threading.Thread] = None
        self._play_error: Optional[BaseException] = None
        self.published = 0

    def _build_publishers(self) -> None:
        wanted = set(self.topics)
        for channel_id, channel in self.recording.summary.channels.items():
            topic = channel.topic
            if wanted and topic not in wanted:
                continue
            if not wanted and topic in NOT_REPLAYED_BY_DEFAULT:
                continue  # events of the recorded nodes, not of the live ones
            if self.publish_clock and topic == CLOCK:
                continue
            schema = self.recording.summary.schemas.get(channel.schema_id)
            if schema is None or channel.message_encoding != 'cdr':
                self.skipped[topic] = 'no ROS 2 schema or not cdr'
                continue
            try:
                msg_type = message_class(schema.name)
            except (ImportError, AttributeError, ValueError) as err:
                self.skipped[topic] = f'type {schema.name} not installed ({err})'
                continue
            try:
                offers = load_profiles(channel.metadata.get('offered_qos_profiles', ''))
            except ValueError as err:
                self.get_logger().warning(f'{topic}: bad offered_qos_profiles ({err})')
                offers = []
            if not offers and topic in TOPIC_QOS:
                offers = [TOPIC_QOS[topic]]  # a file of another tool: the suite's contract
                self.defaulted_qos.append(topic)
            qos = rclpy_qos(replay_profile(offers, STREAM_DEPTH))
            if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                self._latched.add(channel_id)
            self._channel_publishers[channel_id] = self.create_publisher(msg_type, topic, qos)
        for topic, reason in self.skipped.items():
            self.get_logger().warning(f'not replaying {topic}: {reason}')
        if self.defaulted_qos:
            self.get_logger().info(
                f'no offered_qos_profiles in the file for {self.defaulted_qos}: replaying '
                "them with the suite's documented QoS (docs/TOPICS.md; latched ones "
                'transient local)')

    def _wait_for_subscribers(self) -> None:
        deadline = time.monotonic() + self.wait_for_subscribers_s
        while time.monotonic() < deadline and not self.stop_event.is_set():
            if all(p.get_subscription_count() > 0 for i, p in self._channel_publishers.items()
                   if i not in self._latched):
                return
            time.sleep(0.02)

    def _clock_to(self, time_ns: int) -> None:
        if self._clock_publisher is not None:
            msg = Clock()
            layouts.write_stamp(msg.clock, time_ns)
            self._clock_publisher.publish(msg)

    def play(self) -> int:
        """Publish every message at its recorded time / rate; returns the count published."""
        if self.wait_for_subscribers_s > 0.0:
            self._wait_for_subscribers()
        ids = list(self._channel_publishers)
        if not ids:
            return 0
        topics = [self.recording.summary.channels[i].topic for i in ids]
        reader = self.recording.reader
        window_start, window_end = self._window()
        if window_start is not None:
            self._publish_latched_state(topics, window_start)
        start_wall = None
        first_ns = last_ns = 0
        clock_step_ns = int(NS_PER_S / self.clock_frequency_hz)
        next_clock_ns = None
        for _, channel, message in reader.iter_messages(
                topics=topics, log_time_order=True, starting_at=window_start,
                ending_before=window_end):
            if self.stop_event.is_set():
                break
            if start_wall is None:
                first_ns = message.log_time
                self._clock_to(first_ns)
                next_clock_ns = first_ns + clock_step_ns
                start_wall = time.monotonic()
            # /clock ticks of recorded time up to this message, each at its wall instant
            while self._clock_publisher is not None and next_clock_ns < message.log_time:
                self._sleep_until(start_wall + (next_clock_ns - first_ns) / NS_PER_S / self.rate)
                self._clock_to(next_clock_ns)
                next_clock_ns += clock_step_ns
            self._sleep_until(start_wall + (message.log_time - first_ns) / NS_PER_S / self.rate)
            if self.stop_event.is_set():
                break
            self._channel_publishers[channel.id].publish(message.data)
            self.published += 1
            last_ns = message.log_time
        if self._clock_publisher is not None and start_wall is not None and self.clock_tail_s:
            # keep the clock going after the last message: time-driven consumers finish
            end_ns = last_ns + int(self.clock_tail_s * NS_PER_S)
            while next_clock_ns <= end_ns and not self.stop_event.is_set():
                self._sleep_until(start_wall + (next_clock_ns - first_ns) / NS_PER_S / self.rate)
                self._clock_to(next_clock_ns)
                next_clock_ns += clock_step_ns
        return self.published

    def _window(self) -> tuple[Optional[int], Optional[int]]:
        """Recorded-time window [start, end) [ns] of the replay (None: open)."""
        if not (self.start_offset_s or self.duration_s):
            return None, None
        statistics = self.recording.summary.statistics
        first = statistics.message_start_time if statistics else 0
        start = first + int(round(self.start_offset_s * NS_PER_S))
        end = start + int(round(self.duration_s * NS_PER_S)) if self.duration_s else None
        return start, end

    def _publish_latched_state(self, topics: list[str], before_ns: int) -> None:
        """Each latched channel's last message before the window, once, before playing it."""
        latched = [self.recording.summary.channels[i].topic for i in self._latched]
        if not latched:
            return
        last = {}
        for _, channel, message in self.recording.reader.iter_messages(
                topics=[t for t in topics if t in latched], ending_before=before_ns):
            last[channel.id] = message
        for channel_id, message in last.items():
            self._channel_publishers[channel_id].publish(message.data)
            self.published += 1

    def _sleep_until(self, wall: float) -> None:
        delay = wall - time.monotonic()
        if delay > 0.0:
            self.stop_event.wait(delay)

    def start_playing(self) -> None:
        """:meth:`play` in a thread of its own; :attr:`finished` is set when it returns."""
        self._play_thread = threading.Thread(target=self._play_to_end, name='mcap_player_play',
                                             daemon=True)
        self._play_thread.start()

    def _play_to_end(self) -> None:
        try:
            self.play()
        except BaseException as err:  # handed to stop_playing, raised in the main thread
            self._play_error = err
        finally:
            self.finished.set()

    def stop_playing(self) -> int:
        """Stop the replay :meth:`start_playing` started; the count published (its error)."""
        self.stop_event.set()
        if self._play_thread is not None:
            self._play_thread.join()
        if self._play_error is not None:
            raise self._play_error
        return self.published

    def destroy_node(self) -> None:
        """Close the file and destroy the node."""
        self.recording.close()
        super().destroy_node()


# ------------------------------------------------------------------------------------ command

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``ved-bridge play``."""
    parser.add_argument('file', help='MCAP file to replay')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='speed factor (2 = twice as fast as recorded)')
    parser.add_argument('--clock', action='store_true',
                        help='publish /clock from the recorded time (for use_sim_time nodes)')
    parser.add_argument('--clock-frequency', type=float, default=100.0,
                        help='/clock messages per second of recorded time (Hz); no others')
    parser.add_argument('--clock-tail', type=float, default=0.0, metavar='SECONDS',
                        help='with --clock, keep /clock going this long after the last message')
    parser.add_argument('--topics', nargs='*', default=[], help='replay only these topics')
    parser.add_argument('--wait-for-subscribers', type=float, default=0.0, metavar='SECONDS',
                        help='wait up to this long for a subscriber on every volatile topic')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='SECONDS',
                        help='skip this much recorded time from the first message')
    parser.add_argument('--duration', type=float, default=0.0, metavar='SECONDS',
                        help='replay this much recorded time (0: to the end)')


def _overrides(args: argparse.Namespace) -> list:
    from rclpy.parameter import Parameter
    return [Parameter('file', value=str(args.file)), Parameter('rate', value=float(args.rate)),
            Parameter('clock', value=bool(args.clock)),
            Parameter('clock_frequency_hz', value=float(args.clock_frequency)),
            Parameter('clock_tail_s', value=float(args.clock_tail)),
            Parameter('topics', value=list(args.topics) or ['']),
            Parameter('wait_for_subscribers_s', value=float(args.wait_for_subscribers)),
            Parameter('start_offset_s', value=float(args.start_offset)),
            Parameter('duration_s', value=float(args.duration))]


class PlayerStartError(ValueError):
    """The player cannot start: the file cannot be read as asked (the text says why)."""


def _start_player(args: Optional[argparse.Namespace]) -> McapPlayer:
    """Build the player, say what it plays and start playing (``run_node``'s factory)."""
    try:
        player = McapPlayer(parameter_overrides=_overrides(args) if args else [])
    except RecordingInputError as err:
        raise PlayerStartError(str(err)) from None
    integrity = player.recording.integrity
    if not integrity.ok:
        print(f'play: {integrity.line(player.file)}', file=sys.stderr)
    counts = player.recording.message_counts()
    player.get_logger().info(
        f'playing {player.file} at {player.rate:g}x'
        f'{" with /clock" if player.publish_clock else ""}: '
        f'{sum(counts.values())} messages on {len(counts)} topics')
    player.start_playing()
    return player


def _played_all(player: McapPlayer) -> bool:
    return player.finished.is_set()


def _report_played(executor: Any, player: McapPlayer) -> int:
    """``run_node``'s ``after_spin``: stop the replay, say what went out; the exit code."""
    count = player.stop_playing()
    print(f'published {count} messages from {player.file}')
    return 0 if player.recording.integrity.ok else DAMAGED_EXIT_CODE


def run(args: argparse.Namespace, ros_args: Optional[Sequence[str]] = None) -> int:
    """
    Run ``ved-bridge play``: 0 when the file was played (or stopped by Ctrl-C).

    DAMAGED_EXIT_CODE when it was played without its damaged chunks, 1 when it cannot start.
    The messages go out from a thread of their own while the node spins (``run_node``).

    """
    return run_node(lambda: _start_player(args), 'mcap_player', ros_args,
                    stop_requested=_played_all, after_spin=_report_played)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Console script ``mcap_player FILE [--rate R] [--clock] [--ros-args ...]``."""
    from rclpy.utilities import remove_ros_args
    argv = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(prog='mcap_player', description=__doc__.splitlines()[1])
    add_arguments(parser)
    args = parser.parse_args(remove_ros_args(argv)[1:])
    return run(args, ros_args=argv)


if __name__ == '__main__':
    sys.exit(main())
