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
Train-passage publisher: a wheel detector with weigh-in-motion at the bridge entrance.

Plays one passage or a schedule (count, interval, per-passage train and speed). Each axle is
published on ``/train/axle_events`` when the clock reaches its entry instant, stamped with that
instant (first-axle instant + offset / speed, to the ns), and each passage is described once on
the latched ``/train/passage`` just before its first axle. With ``publish_clock`` the node is
the graph's time source: it drives ``/clock`` at ``real_time_factor`` times wall time and
schedules the axles on that simulated time.

No passage starts into an unready graph: the first one waits until every node of
``wait_for_nodes`` (by name; default the bridge simulator) subscribes to its topic
(``live.readiness``) and ``min_subscribers`` are there; while it waits, /clock stands still.
Speeds and trains are checked against ``physics.plausibility``, the bounds the simulator
applies to the messages.
"""

from __future__ import annotations

import math
import time
from typing import Optional

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg

from . import conversions as conv
from . import topics
from .params import accept, declare, reject, resolve_config_file

from .. import contract
from ..contract import admission, ns_to_s, s_to_ns
from ..contract.records import AxleEvent, PassageDescription
from ..live.readiness import missing, parse_wait_for
from ..physics.plausibility import SPEED_KMH
from ..physics.trains import get_train, Train
from ..physics.units import kmh_to_m_per_s, m_per_s_to_kmh

NODE_NAME = 'train_publisher'
MIN_WALL_PERIOD_S = 0.001
READY_CHECK_PERIOD_S = 0.05          # wall time between two looks at the graph while waiting
READY_LOG_PERIOD_S = 10.0            # and between two lines saying what is still missing
DEFAULT_WAIT_FOR_NODES = ['bridge_simulator']
RECORDER_NODE = contract.RECORDER_NODE
# what the recorder must have subscribed (besides this node's two topics) with wait_for_recorder
RECORDED_STREAMS = (topics.ACCELERATION.name, topics.DISPLACEMENT.name, topics.PASSAGE_PEAKS.name)
# a recorder seen in the graph without wait_for_recorder is waited for this long (wall time)
RECORDER_SEEN_WAIT_S = 15.0
# no first passage before this long after start (wall time): the graph's other nodes (a
# recorder started before this one) take a moment to be discovered, and a node not yet
# discovered cannot be waited for
GRAPH_SETTLE_S = 2.0
# the passage description goes out this long (ROS time) before its first axle, so that the
# simulator knows every axle's instant before the first one is due
DESCRIPTION_LEAD_S = 1.0
# the simulated clock advances at most this many timer periods a tick: a tick that comes late
# (a busy machine) slows simulated time instead of publishing a burst the consumers cannot take
CLOCK_BURST_TICKS = 10


def check_speed_kmh(speed_kmh: float, what: str = 'speed_kmh') -> float:
    """Return a speed [km/h] within ``plausibility.SPEED_KMH``, else ValueError naming it."""
    return SPEED_KMH.check(speed_kmh, what)


def check_train(train: Train) -> None:
    """Return a train within the bounds the simulator applies to its messages (count, axles)."""
    try:
        admission.check_axle_count(train.n_axles, 'axles')
        admission.admit_train(train)
    except ValueError as error:
        raise ValueError(f'train {train.name!r}: {error}') from None


def _train_path(name: str) -> str:
    """Look a train file name up in the package's config directory too."""
    if name.lower().endswith(('.yaml', '.yml', '.csv')):
        try:
            return str(resolve_config_file(name))
        except ValueError:
            return name       # load_train_file reports the missing file
    return name


class TrainPublisher(Node):
    """Emits axle-load events and passage descriptions, optionally the simulated clock."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._declare_parameters()
        self._schedule = self._build_schedule()
        self._events_pub = self.create_publisher(topics.AXLE_EVENTS.msg_type,
                                                 self._p['axle_events_topic'],
                                                 topics.EVENTS_QOS)
        self._passage_pub = self.create_publisher(topics.PASSAGE.msg_type,
                                                  self._p['passage_topic'], topics.LATCHED_QOS)
        self._clock_pub = None
        self._passage_index = 0
        self._pending: list[AxleEvent] = []
        self._current: Optional[PassageDescription] = None
        self._next_start_ns: Optional[int] = None
        self._done_logged = False
        self._waiting_logged = False
        self._ready_checked_s = -1.0
        self._ready_logged_s = -READY_LOG_PERIOD_S
        self.events_published = 0
        self.passages_started = 0
        self.clock_slowed_s = 0.0
        self._started_s = time.monotonic()
        self._recorder_seen_s: Optional[float] = None
        if self._p['publish_clock']:
            self._clock_pub = self.create_publisher(ClockMsg, topics.CLOCK.name,
                                                    topics.CLOCK_QOS)
            # the wall time at start, to the whole second: the stream's sample grid then has
            # the same phase against the first axle in every run (stamps are multiples of the
            # sample period), so two runs give the same samples, not only the same peaks
            start_s = self._p['clock_start_s'] or float(math.floor(time.time()))
            self._sim_start_ns = s_to_ns(start_s)
            self._sim_now_ns = self._sim_start_ns
            self._wall_start_ns: Optional[int] = None
            self._wall_last_ns = 0
            rtf = self._p['real_time_factor']
            period = max(self._p['clock_step_s'] / rtf, MIN_WALL_PERIOD_S)
            self._clock_tick_ns = s_to_ns(period * rtf)      # simulated time a tick
            self.create_timer(period, self._on_clock_tick,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        else:
            self.create_timer(self._p['publish_period_s'], self._on_tick)
        names = ', '.join(f'{t.name} at {m_per_s_to_kmh(v):.6g} km/h'
                          for t, v in self._schedule[:3])
        count = self._p['passages'] or 'unlimited'
        self.get_logger().info(
            f'{count} passage(s) of {names}{" ..." if len(self._schedule) > 3 else ""}, '
            f'{self._p["interval_s"]:g} s apart'
            + (f'; driving /clock at {self._p["real_time_factor"]:g}x real time'
               if self._clock_pub else ''))

    # ---------------------------------------------------------------------------- parameters

    def _declare_parameters(self) -> None:
        self._p = {
            'train': declare(self, 'train', 'HSLM-A8',
                             'Train name (HSLM-A1..A10, HSLM-B<N>-<d> e.g. HSLM-B15-3.00, '
                             'AVE_S103) or a train file (.yaml/.csv) '
                             '[name or path]', read_only=True),
            'speed_kmh': declare(self, 'speed_kmh', 286.5, 'Train speed [km/h]',
                                 value_range=(SPEED_KMH.low, SPEED_KMH.high), read_only=True),
            'schedule_trains': declare(
                self, 'schedule_trains', Parameter.Type.STRING_ARRAY,
                'Per-passage trains, used in turn (empty: train) [names or paths]',
                read_only=True),
            'schedule_speeds_kmh': declare(
                self, 'schedule_speeds_kmh', Parameter.Type.DOUBLE_ARRAY,
                f'Per-passage speeds, used in turn (empty: speed_kmh), each '
                f'{SPEED_KMH.rule()} [km/h]', read_only=True),
            'passages': declare(self, 'passages', 1, 'Number of passages, 0 for no end [-]',
                                value_range=(0, 1_000_000), read_only=True),
            'interval_s': declare(
                self, 'interval_s', 10.0,
                "From a passage's last axle entering to the next passage's first [s]",
                value_range=(0.0, 100000.0), read_only=True),
            'start_delay_s': declare(
                self, 'start_delay_s', 1.0,
                'From start (once min_subscribers are there) to the first axle [s]',
                value_range=(0.0, 100000.0), read_only=True),
            'min_subscribers': declare(
                self, 'min_subscribers', 1,
                'Wait for this many subscribers of the axle events before starting [-]',
                value_range=(0, 100), read_only=True),
            'wait_for_nodes': declare(
                self, 'wait_for_nodes', list(DEFAULT_WAIT_FOR_NODES),
                'Nodes that must be subscribed before the first passage starts: node (to the '
                'axle events) or node:/topic (e.g. mcap_recorder:/bridge/midspan/'
                'acceleration); [''] waits for nobody [node names]', read_only=True),
            'wait_for_recorder': declare(
                self, 'wait_for_recorder', False,
                f'Also wait for {RECORDER_NODE} to subscribe to the axle events, the passages, '
                f'the streams and the peaks (recording: it misses nothing) [bool]',
                read_only=True),
            'publish_period_s': declare(
                self, 'publish_period_s', 0.005,
                'How often due axles are published (wall or ROS time) [s]',
                value_range=(0.0005, 0.1), read_only=True),
            'publish_clock': declare(
                self, 'publish_clock', False,
                'Drive /clock (simulated time) from this node [bool]', read_only=True),
            'real_time_factor': declare(
                self, 'real_time_factor', 1.0,
                'Simulated seconds per wall second when publish_clock is on [-]',
                value_range=(0.01, 1000.0), read_only=True),
            'clock_step_s': declare(
                self, 'clock_step_s', 0.01,
                'Simulated time between /clock messages (at least 1 ms of wall time apart) '
                '[s]', value_range=(0.0001, 1.0), read_only=True),
            'clock_start_s': declare(
                self, 'clock_start_s', 0.0,
                'Simulated time of the first /clock message, 0 for the wall time at start [s]',
                value_range=(0.0, 1.0e10), read_only=True),
            'axle_events_topic': declare(self, 'axle_events_topic', topics.AXLE_EVENTS.name,
                                         'Axle-load events [topic]', read_only=True),
            'passage_topic': declare(self, 'passage_topic', topics.PASSAGE.name,
                                     'Latched passage descriptions [topic]', read_only=True),
        }
        for name in ('axle_events_topic', 'passage_topic'):
            topics.check_topic_name(self._p[name], name)
        entries = [e for e in self._p['wait_for_nodes'] if e != '']
        if self._p['wait_for_recorder']:
            entries += [RECORDER_NODE, f'{RECORDER_NODE}:{self._p["passage_topic"]}',
                        f'{RECORDER_NODE}:{contract.RECORDER_MATCHED_TOPIC}'] + [
                f'{RECORDER_NODE}:{topic}' for topic in RECORDED_STREAMS]
        requirements = parse_wait_for(entries, self._p['axle_events_topic'])
        for r in requirements:
            topics.check_topic_name(r.topic, f'wait_for_nodes entry {r.node}:{r.topic}')
        self._requirements = tuple(
            type(r)(r.node, self.resolve_topic_name(r.topic)) for r in requirements)

    def _on_set_parameters(self, parameters: list[Parameter]):
        for p in parameters:
            if p.type_ == Parameter.Type.DOUBLE and not math.isfinite(p.value):
                return reject(f'{p.name} must be finite, got {p.value!r}')
            if p.name == 'schedule_speeds_kmh' and p.value is not None:
                for v in p.value:
                    try:
                        check_speed_kmh(v, 'schedule_speeds_kmh')
                    except ValueError as error:
                        return reject(str(error))
        return accept()

    def _build_schedule(self) -> list[tuple[Train, float]]:
        """(train, speed [m/s]) of each passage of the schedule, checked."""
        names = list(self._p['schedule_trains'] or []) or [self._p['train']]
        speeds = list(self._p['schedule_speeds_kmh'] or []) or [self._p['speed_kmh']]
        trains = {name: get_train(_train_path(name)) for name in set(names)}
        what = 'schedule_speeds_kmh' if self._p['schedule_speeds_kmh'] else 'speed_kmh'
        count = max(len(names), len(speeds))
        for train in trains.values():
            check_train(train)
        return [(trains[names[k % len(names)]],
                 kmh_to_m_per_s(check_speed_kmh(speeds[k % len(speeds)], what)))
                for k in range(count)]

    # -------------------------------------------------------------------------------- timing

    def _on_clock_tick(self) -> None:
        wall_ns = time.monotonic_ns()
        if self._wall_start_ns is not None:
            elapsed_ns = wall_ns - self._wall_last_ns
            advance_ns = min(int(elapsed_ns * self._p['real_time_factor']),
                             CLOCK_BURST_TICKS * self._clock_tick_ns)
            self._sim_now_ns += advance_ns
            self._wall_last_ns = wall_ns
            if advance_ns < elapsed_ns * self._p['real_time_factor']:
                self.clock_slowed_s += (elapsed_ns * self._p['real_time_factor']
                                        - advance_ns) / 1e9
                self.get_logger().warning(
                    f'/clock ticks came late (a busy machine): simulated time slowed, '
                    f'{self.clock_slowed_s:.3f} s behind {self._p["real_time_factor"]:g}x '
                    f'wall time so far', throttle_duration_sec=5.0)
        self._advance(self._sim_now_ns)
        msg = ClockMsg()
        msg.clock = conv.time_msg(self._sim_now_ns)
        self._clock_pub.publish(msg)

    def _on_tick(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if now_ns > 0:
            self._advance(now_ns)

    def _ready(self) -> bool:
        """Every node of wait_for_nodes is subscribed, and min_subscribers are there."""
        now_s = time.monotonic()
        if now_s - self._ready_checked_s < READY_CHECK_PERIOD_S or \
                now_s - self._started_s < GRAPH_SETTLE_S:
            return False
        self._ready_checked_s = now_s
        wanted = self._p['min_subscribers']
        have = self._events_pub.get_subscription_count()
        requirements = self._requirements + self._seen_recorder(now_s)
        subscribers = {
            topic: [(i.node_name, i.node_namespace)
                    for i in self.get_subscriptions_info_by_topic(topic)]
            for topic in {r.topic for r in requirements}}
        absent = missing(requirements, subscribers)
        if have >= wanted and not absent:
            if self._waiting_logged:
                self.get_logger().info('graph ready: every awaited node is subscribed')
            return True
        if now_s - self._ready_logged_s >= READY_LOG_PERIOD_S:
            self._waiting_logged = True
            self._ready_logged_s = now_s
            lacking = ', '.join(str(r) for r in absent) or 'none'
            self.get_logger().info(
                f'waiting before the first passage: {wanted} subscriber(s) of '
                f'{self._p["axle_events_topic"]} (have {have}); nodes not yet subscribed: '
                f'{lacking}')
        return False

    def _seen_recorder(self, now_s: float) -> tuple:
        """
        Check the recorder's requirements when one runs in the graph without wait_for_recorder.

        A recorder started before the graph records the first passage whole only if it has
        matched the streams first; it is waited for at most RECORDER_SEEN_WAIT_S (a recorder
        set to other topics never subscribes to the streams).

        """
        if self._p['wait_for_recorder'] or RECORDER_NODE not in self.get_node_names():
            return ()
        if self._recorder_seen_s is None:
            self._recorder_seen_s = now_s
            self.get_logger().info(f'{RECORDER_NODE} runs in the graph: the first passage '
                                   f'waits until it records the streams')
        if now_s - self._recorder_seen_s > RECORDER_SEEN_WAIT_S:
            self.get_logger().warning(
                f'{RECORDER_NODE} has not subscribed to the streams within '
                f'{RECORDER_SEEN_WAIT_S:g} s: starting without it', once=True)
            return ()
        entries = [f'{RECORDER_NODE}:{self.resolve_topic_name(topic)}'
                   for topic in RECORDED_STREAMS + (contract.RECORDER_MATCHED_TOPIC,)]
        return parse_wait_for(entries, self._p['axle_events_topic'])

    def _advance(self, now_ns: int) -> None:
        if self._next_start_ns is None:
            if not self._ready():
                return
            if self._clock_pub is not None and self._wall_start_ns is None:
                self._wall_start_ns = self._wall_last_ns = time.monotonic_ns()
            self._next_start_ns = now_ns + s_to_ns(self._p['start_delay_s'])
        while True:
            if not self._pending:
                if not self._start_passage(now_ns):
                    return
            event = self._pending[0]
            if event.stamp_ns > now_ns:
                return
            self._pending.pop(0)
            self._events_pub.publish(conv.axle_event_msg(event))
            self.events_published += 1
            if not self._pending:
                self._next_start_ns = event.stamp_ns + s_to_ns(self._p['interval_s'])

    def _start_passage(self, now_ns: int) -> bool:
        count = self._p['passages']
        if count and self._passage_index >= count:
            if not self._done_logged:
                self._done_logged = True
                self.get_logger().info(f'all {count} passage(s) played')
            return False
        if now_ns < self._next_start_ns - s_to_ns(DESCRIPTION_LEAD_S):
            return False
        train, speed_m_per_s = self._schedule[self._passage_index % len(self._schedule)]
        passage = PassageDescription(train, self._next_start_ns, speed_m_per_s)
        self._passage_index += 1
        self.passages_started += 1
        self._current = passage
        self._pending = passage.axle_events()
        self._passage_pub.publish(conv.passage_msg(passage))
        self.get_logger().info(
            f'passage {self._passage_index}{"/" + str(count) if count else ""}: {train.name} '
            f'at {passage.speed_kmh:.6g} km/h, {train.n_axles} axles, first entry at '
            f'{ns_to_s(passage.first_entry_ns):.6f} s')
        return True

    @property
    def finished(self) -> bool:
        """All scheduled passages played (never for passages = 0)."""
        count = self._p['passages']
        return bool(count) and self._passage_index >= count and not self._pending


def main(args=None) -> None:
    """Console script ``train_publisher``."""
    from .params import exit_with, run_node

    exit_with(run_node(lambda: TrainPublisher(), NODE_NAME, args))


if __name__ == '__main__':
    main()

__all__ = ['TrainPublisher', 'check_speed_kmh', 'main']
