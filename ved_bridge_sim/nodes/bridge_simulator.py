"""
Bridge simulator: axle-load events in, exact mid-span acceleration and displacement out.

The sample at instant t is the exact solution of the scenario's model for the axles whose
entry stamps are before t (the engine of ``physics.streaming``; stamps, never arrival times). The
samples lie on a fixed grid of ROS time (multiples of 1 / ``output_rate_hz``) and are computed
``latency_budget_s`` behind the clock, so that events arriving a little late still count at
their true instant; an event later than that is superposed exactly from then on and counted
(``Late axles`` on /diagnostics, a throttled warning). Per passage, the library's exact peaks
of the whole response in its window (``streaming.window_peaks``, an earlier passage still ringing
included) go to ``/bridge/passage_peaks`` once its last axle (by the axle count of
``/train/passage``) has left and the free-vibration duration has passed; a passage not
seen whole (fewer axles than its description, the first ones missed, no description, axles
shed under overload) is published all the same, flagged partial with its reason
(``live.passages``). Every incoming value is checked against ``physics.plausibility`` and the
work per callback is bounded (``live.admission``): refusals and shed axles are counted on
/diagnostics.
"""

from __future__ import annotations

from collections import Counter, deque
import math
import time
from typing import Optional

import numpy as np
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from .. import contract
from ..physics.compliance import Level
from ..physics.plausibility import FUTURE_STAMP_S
from ..physics.scenario import load_scenario, Scenario
from ..physics.solver import free_vibration_duration_s, passage_peaks, PassagePeaks
from ..physics.streaming import make_streaming_engine, window_peaks
from ..physics.trains import Train
from ..physics.units import m_per_s_to_kmh
from ..live import admission
from ..live.passages import Axle, Description, Passage, PassageTracker
from . import conversions as conv
from . import topics
from .params import accept, declare, reject, resolve_config_file

NODE_NAME = 'bridge_simulator'
STATUS_NAME = contract.SIMULATOR_STATUS_NAME
DUPLICATE_MEMORY = 100_000
# axle events taken per tick before the samples: beyond it, queued messages are shed (counted)
DRAIN_AXLE_BUDGET = 5_000
# rejections logged one line each per status period; beyond that they are counted only
REJECTION_LOG_LINES = 20
# distinct speeds on the deck at once: each is a group the engine sums at every sample
# (about 15 us each here), so an axle bringing one more is shed (a train has one speed)
MAX_DECK_SPEEDS = 64


def sampled_peak_error(frequency_hz: float, output_rate_hz: float) -> float:
    """Worst relative error of a sampled sinusoid's peak, 1 - cos(pi f / fs)."""
    return 1.0 - math.cos(math.pi * min(frequency_hz / output_rate_hz, 0.5))


class BridgeSimulator(Node):
    """The deck as a live, exact, deterministic simulation."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._declare_parameters()
        scenario_path = resolve_config_file(self._p['scenario_file'])
        self.scenario: Scenario = load_scenario(scenario_path)
        self._engine = make_streaming_engine(self.scenario)
        self.system = self._engine.system          # linearised or fractional, as the engine
        self._span_m = self.scenario.bridge.span_m
        self._free_ns = conv.s_to_ns(free_vibration_duration_s(self.system))
        self._period_ns = int(round(conv.NS_PER_S / self._p['output_rate_hz']))
        self._budget_ns = conv.s_to_ns(self._p['latency_budget_s'])
        self._catch_up_ns = conv.s_to_ns(self._p['max_catch_up_s'])

        self._epoch_ns: Optional[int] = None
        self._next_ns: Optional[int] = None
        self._last_now_ns: Optional[int] = None
        self._gap_ns = conv.s_to_ns(self._p['passage_gap_s'])
        self._tracker = PassageTracker(self._span_m, self._free_ns, self._gap_ns,
                                       self._p['max_open_passages'])
        self._seen: set = set()
        self._seen_order: deque = deque()
        self.samples_published = 0
        self.events_accepted = 0
        self.late_axles = 0
        self.max_lateness_s = 0.0
        self.rejected_events = 0
        self.duplicate_events = 0
        self.clock_resets = 0
        self.engine_failures = 0
        self.passages_published = 0
        self.partial_passages = 0
        self.shed_events = 0
        self.rejections: Counter = Counter()      # by rule: load_n, speed_m_per_s, stamp, ...
        self._late_since_status = 0
        self._rejected_since_status = 0
        self._shed_since_status = 0
        # hot-path warnings (shed, duplicate, late, partial): one line a second at most
        self._throttles = {key: admission.Throttle(conv.NS_PER_S)
                           for key in ('shed', 'duplicate', 'late', 'partial', 'description')}

        self._acc_pub = self.create_publisher(topics.ACCELERATION.msg_type,
                                              self._p['acceleration_topic'], topics.STREAM_QOS)
        self._disp_pub = self.create_publisher(topics.DISPLACEMENT.msg_type,
                                               self._p['displacement_topic'], topics.STREAM_QOS)
        self._peaks_pub = self.create_publisher(topics.PASSAGE_PEAKS.msg_type,
                                                self._p['passage_peaks_topic'],
                                                topics.LATCHED_QOS)
        self._status_pub = self.create_publisher(topics.DIAGNOSTICS.msg_type,
                                                 topics.DIAGNOSTICS.name, topics.DIAGNOSTICS_QOS)
        self._events_sub = self.create_subscription(
            JointState, self._p['axle_events_topic'], self._on_axle_event, topics.EVENTS_QOS)
        self.create_subscription(JointState, self._p['passage_topic'], self._on_passage,
                                 topics.LATCHED_QOS)
        self.create_timer(self._p['publish_period_s'], self._on_tick)
        self.create_timer(self._p['status_period_s'], self._on_status)
        self._log_start(scenario_path)

    # ---------------------------------------------------------------------------- parameters

    def _declare_parameters(self) -> None:
        self._p = {
            'scenario_file': declare(
                self, 'scenario_file', 'bridge_1_veds.yaml',
                'Scenario YAML (bridge, dampers, solver): a path or a file name in the '
                "package's config directory [path]", read_only=True),
            'output_rate_hz': declare(
                self, 'output_rate_hz', 200.0,
                'Samples per second of ROS time on each stream [Hz]',
                value_range=(1.0, 5000.0), read_only=True),
            'publish_period_s': declare(
                self, 'publish_period_s', 0.01,
                'How often the due samples are computed and published [s]',
                value_range=(0.001, 1.0), read_only=True),
            'latency_budget_s': declare(
                self, 'latency_budget_s', 0.05,
                'How far behind the clock samples are computed, so that late events still '
                'count at their stamps [s]', value_range=(0.0, 10.0), read_only=True),
            'future_bound_s': declare(
                self, 'future_bound_s', 10.0,
                'Events stamped more than this ahead of the clock are rejected (generous: on '
                'simulated time this node\'s /clock may lag the publisher\'s) [s]',
                value_range=(FUTURE_STAMP_S.low, FUTURE_STAMP_S.high)),
            'max_catch_up_s': declare(
                self, 'max_catch_up_s', 30.0,
                'A forward clock jump longer than this skips samples instead of publishing '
                'them all at once [s]', value_range=(0.1, 3600.0), read_only=True),
            'passage_gap_s': declare(
                self, 'passage_gap_s', 2.0,
                'Without a passage description, a passage ends when no axle came for this '
                'long [s]', value_range=(0.01, 3600.0), read_only=True),
            'max_open_passages': declare(
                self, 'max_open_passages', 16,
                'Passages open at once at most; an axle that would open one more is shed '
                '(counted) and the open ones are flagged partial [-]',
                value_range=(1, 1000), read_only=True),
            'passage_topic': declare(self, 'passage_topic', topics.PASSAGE.name,
                                     'Passage descriptions (axle count of each passage) '
                                     '[topic]', read_only=True),
            'status_period_s': declare(
                self, 'status_period_s', 1.0, 'Period of the engine status on /diagnostics [s]',
                value_range=(0.1, 60.0), read_only=True),
            'axle_events_topic': declare(self, 'axle_events_topic', topics.AXLE_EVENTS.name,
                                         'Axle-load events to subscribe to [topic]',
                                         read_only=True),
            'acceleration_topic': declare(self, 'acceleration_topic', topics.ACCELERATION.name,
                                          'Mid-span acceleration stream [topic]',
                                          read_only=True),
            'displacement_topic': declare(self, 'displacement_topic', topics.DISPLACEMENT.name,
                                          'Mid-span displacement stream [topic]',
                                          read_only=True),
            'passage_peaks_topic': declare(self, 'passage_peaks_topic',
                                           topics.PASSAGE_PEAKS.name,
                                           'Exact per-passage peaks [topic]', read_only=True),
        }
        for name in ('axle_events_topic', 'passage_topic', 'acceleration_topic',
                     'displacement_topic', 'passage_peaks_topic'):
            topics.check_topic_name(self._p[name], name)

    def _on_set_parameters(self, parameters: list[Parameter]):
        for p in parameters:
            if p.type_ == Parameter.Type.DOUBLE and not math.isfinite(p.value):
                return reject(f'{p.name} must be finite, got {p.value!r}')
        for p in parameters:
            if p.name == 'future_bound_s' and hasattr(self, '_p'):
                self._p['future_bound_s'] = p.value
        return accept()

    def _log_start(self, scenario_path) -> None:
        bridge = self.scenario.bridge
        rate = self._p['output_rate_hz']
        top_hz = bridge.natural_frequency_hz(self.scenario.n_modes)
        error = sampled_peak_error(top_hz, rate)
        self.get_logger().info(
            f'{self.scenario.description or bridge.name} from {str(scenario_path)!r}: span '
            f'{bridge.span_m:g} m, n0 {bridge.natural_frequency_hz(1):.3f} Hz, '
            f'{self.scenario.n_modes} mode(s), model {self.scenario.model}; '
            f'{rate:g} Hz output, {self._p["latency_budget_s"]:g} s behind the clock')
        if error > 0.005:
            self.get_logger().info(
                f'{rate:g} Hz samples mode {self.scenario.n_modes} ({top_hz:.1f} Hz) '
                f'{rate / top_hz:.1f} times per period: sampled peaks may be up to '
                f'{100 * error:.1f} % low; the exact peaks are on '
                f'{self._p["passage_peaks_topic"]}')

    # ------------------------------------------------------------------------------- events

    def _engine_time_s(self, when_ns: int) -> float:
        return (when_ns - self._epoch_ns) / conv.NS_PER_S

    def _start_grid(self, target_ns: int) -> None:
        """Start (or restart) the sample grid at the first grid instant >= target."""
        first = -(-target_ns // self._period_ns) * self._period_ns
        self._epoch_ns = first
        self._next_ns = first
        self._engine.reset(0.0)

    def _on_axle_event(self, msg: JointState) -> None:
        self._take_message(msg, DRAIN_AXLE_BUDGET)

    def _take_message(self, msg: JointState, budget: int) -> int:
        """Admit the axles of one message (at most ``budget``); returns the axles it carried."""
        count = len(msg.name)
        try:
            admission.check_axle_count(count)
        except admission.Rejection as error:
            self._reject(error.rule, f'axle event message refused: {error}')
            return 1
        if count > budget:
            self._tracker.shed(count)
            self._shed(count, f'{count} axle event(s) shed: more than {DRAIN_AXLE_BUDGET} '
                              f'queued in one cycle')
            return count
        try:
            events = conv.axle_events_from_msg(msg)
        except ValueError as error:
            self._reject('malformed', f'malformed axle event rejected: {error}')
            return count
        now_ns = self.get_clock().now().nanoseconds
        self._tracker.listen_from(now_ns)
        for event in events:
            self._take_event(event, now_ns)
        return count

    def _reject(self, rule: str, text: str) -> None:
        self.rejected_events += 1
        self._rejected_since_status += 1
        self.rejections[rule] += 1
        if self._rejected_since_status <= REJECTION_LOG_LINES:
            self.get_logger().warning(text)
        elif self._rejected_since_status == REJECTION_LOG_LINES + 1:
            self.get_logger().warning(
                f'more than {REJECTION_LOG_LINES} rejected events in this status period: the '
                f'rest are counted on /diagnostics, not logged')

    def _warn(self, key: str, text: str) -> None:
        """A repeating warning, one line a second at most (with the count of those left out)."""
        throttle = self._throttles[key]
        if throttle.ready(time.monotonic_ns()):
            skipped = throttle.take_skipped()
            self.get_logger().warning(
                text + (f' ({skipped} similar line(s) left out)' if skipped else ''))

    def _shed(self, count: int, text: str) -> None:
        self.shed_events += count
        self._shed_since_status += count
        self._warn('shed', f'{text}; {self.shed_events} shed so far')

    def _take_event(self, event: conv.AxleEvent, now_ns: int) -> None:
        try:
            admission.check_axle(event.axle_index, event.stamp_ns, event.load_n,
                                 event.speed_m_per_s, now_ns,
                                 conv.s_to_ns(self._p['future_bound_s']))
        except admission.Rejection as error:
            self._reject(error.rule, f'axle event {event.name} rejected: {error}')
            return
        key = (event.name, event.stamp_ns)
        if key in self._seen:
            self.duplicate_events += 1
            self._warn('duplicate',
                       f'duplicate axle event {event.name} at {event.stamp_ns} ns ignored')
            return
        groups = self._engine.speeds_on_deck
        if event.speed_m_per_s not in groups and len(groups) >= MAX_DECK_SPEEDS:
            self._tracker.shed(1)
            self._shed(1, f'axle event {event.name} shed: {len(groups)} distinct speeds on the '
                          f'deck already (bound {MAX_DECK_SPEEDS})')
            return
        axle = Axle(event.train, event.axle_index, event.stamp_ns, event.load_n,
                    event.speed_m_per_s)
        passage, new = self._tracker.place(axle)
        if passage is None:
            self._shed(1, f'axle event {event.name} shed: {len(self._tracker.open)} passages '
                          f'open (bound max_open_passages = {self._tracker.max_open})')
            return
        self._remember(key)
        if self._epoch_ns is None:
            self._start_grid(now_ns - self._budget_ns)
        try:
            late = self._engine.add_axle(self._engine_time_s(event.stamp_ns), event.load_n,
                                         event.speed_m_per_s)
        except (KeyError, ValueError) as error:
            self._engine_failure(f'adding axle {event.name}', error)
            return
        self.events_accepted += 1
        if late and self.samples_published:
            lateness_s = self._engine.time_s - self._engine_time_s(event.stamp_ns)
            self.late_axles += 1
            self._late_since_status += 1
            self.max_lateness_s = max(self.max_lateness_s, lateness_s)
            self._warn(
                'late',
                f'axle event {event.name} arrived {lateness_s:.3f} s after its samples were '
                f'published (latency budget {self._p["latency_budget_s"]:g} s): superposed '
                f'exactly from now on; {self.late_axles} late so far')
        if new:
            passage.context = self._engine.snapshot()
        self._tracker.add(passage, axle)

    def _remember(self, key) -> None:
        self._seen.add(key)
        self._seen_order.append(key)
        if len(self._seen_order) > DUPLICATE_MEMORY:
            self._seen.discard(self._seen_order.popleft())

    def _on_passage(self, msg: JointState) -> None:
        try:
            admission.check_axle_count(len(msg.name), 'axles in a passage description')
            description = conv.passage_from_msg(msg)
            admission.check_description(description.train.axle_offsets_m,
                                        description.train.axle_loads_n,
                                        description.speed_m_per_s)
        except ValueError as error:
            self._warn('description', f'passage description ignored: {error}')
            return
        self._tracker.listen_from(self.get_clock().now().nanoseconds)
        n = description.train.n_axles
        outcome = self._tracker.describe(Description(
            description.train.name, tuple(description.entry_ns(k) for k in range(1, n + 1)),
            description.speed_m_per_s))
        if outcome.startswith('shed'):
            self._warn('description',
                       f'passage description of {description.train.name} at '
                       f'{description.first_entry_ns} ns not tracked ({outcome}); '
                       f'{self._tracker.shed_descriptions} shed so far')
        elif outcome.startswith('ended'):
            self.get_logger().info(
                f'passage {description.train.name} at {description.first_entry_ns} ns ignored: '
                f'it {outcome}')

    # ------------------------------------------------------------------------------ samples

    def _drain_events(self) -> None:
        """
        Take every axle event already received before computing samples.

        The executor takes one message per subscription and cycle, so a backlog of events
        would otherwise fall behind a timer that follows the clock: draining first makes
        "the axles with stamps before t" mean every event that has reached this process.

        """
        sub = self._events_sub
        budget = DRAIN_AXLE_BUDGET
        try:
            with sub.handle:
                # the queue holds at most its depth (topics.STREAM_DEPTH) messages
                for _ in range(topics.STREAM_DEPTH):
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
                    if taken is None:
                        return
                    budget -= self._take_message(taken[0], budget)
        except (InvalidHandle, AttributeError):
            return

    def _on_tick(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if now_ns <= 0:
            return
        self._tracker.listen_from(now_ns)
        self._drain_events()
        if self._last_now_ns is not None and now_ns < self._last_now_ns:
            self._clock_reset(now_ns)
        self._last_now_ns = now_ns
        target_ns = now_ns - self._budget_ns
        if self._next_ns is None:
            self._start_grid(target_ns)
        if target_ns - self._next_ns > self._catch_up_ns:
            skipped = (target_ns - self._next_ns) / conv.NS_PER_S
            self.get_logger().warning(
                f'clock jumped {skipped:.3f} s forward: resuming samples at the clock')
            self._next_ns = -(-target_ns // self._period_ns) * self._period_ns
        next_close = self._tracker.next_close_ns()
        while self._next_ns <= target_ns:
            sample_ns = self._next_ns
            if next_close is not None and next_close < sample_ns:
                self._close_passages(sample_ns)
                next_close = self._tracker.next_close_ns()
            try:
                w, _, a = self._engine.evaluate(self._engine_time_s(sample_ns))
            except (KeyError, ValueError) as error:
                self._engine_failure(f'evaluating at {sample_ns} ns', error)
                w, _, a = self._engine.evaluate(self._engine_time_s(sample_ns))
            self._acc_pub.publish(conv.acceleration_msg(sample_ns, a))
            self._disp_pub.publish(conv.displacement_msg(sample_ns, w))
            self.samples_published += 1
            self._next_ns = sample_ns + self._period_ns
        if next_close is not None and next_close < self._next_ns:
            self._close_passages(self._next_ns)

    def _engine_failure(self, what: str, error: Exception) -> None:
        """The engine raised: restart it at rest from the next sample, loudly, and go on."""
        self.engine_failures += 1
        self.get_logger().error(
            f'engine failed {what} ({type(error).__name__}: {error}): deck state reset at '
            f'rest; {self.engine_failures} failure(s) so far')
        self._epoch_ns = self._next_ns
        self._engine.reset(0.0)
        self._tracker.engine_reset()        # its engine times are gone: peaks as if at rest

    def _clock_reset(self, now_ns: int) -> None:
        self.clock_resets += 1
        self.get_logger().warning(
            f'clock went back from {conv.ns_to_s(self._last_now_ns):.6f} s to '
            f'{conv.ns_to_s(now_ns):.6f} s: '
            f'deck state reset, {len(self._tracker.open)} open passage(s) dropped')
        self._tracker.clear()
        self._tracker.listen_from(now_ns)
        self._seen.clear()
        self._seen_order.clear()
        self._start_grid(now_ns - self._budget_ns)

    def _close_passages(self, before_ns: int) -> None:
        for passage in self._tracker.due(before_ns):
            if not passage.axles and passage.description is None:
                continue                     # opened for an axle the engine then refused
            report = self._exact_peaks(passage)
            self._peaks_pub.publish(conv.passage_peaks_msg(report))
            self.passages_published += 1
            p = report.peaks
            text = (f'passage {report.train} at {report.speed_kmh:.1f} km/h '
                    f'({passage.axles_seen} axles): peak acceleration '
                    f'{p.peak_acceleration_m_per_s2:.4f} m/s^2, peak displacement '
                    f'{1e3 * p.peak_displacement_m:.3f} mm')
            if report.complete:
                self.get_logger().info(text)
            else:
                self.partial_passages += 1
                self._warn('partial', f'partial {text} ({report.incomplete_reason})')

    def _exact_peaks(self, passage: Passage) -> conv.PassagePeaksReport:
        """
        The library's exact peaks of the passage window, times moved to ROS time.

        With the engine snapshot taken at the passage's first axle, the window (first entry to
        the last exit plus the free-vibration duration) includes whatever still rang on the deck
        (``streaming.window_peaks``); without one (after an engine reset) the deck is taken at
        rest.
        A passage of which no axle arrived has zero peaks (flagged partial).

        """
        reason = passage.incomplete_reason(self._tracker.listening_since_ns)
        expected = passage.axles_expected
        first_ns = passage.first_entry_ns
        if not passage.axles:
            d = passage.description
            t = conv.ns_to_s(first_ns)
            return conv.PassagePeaksReport(
                passage.train, m_per_s_to_kmh(d.speed_m_per_s), first_ns,
                PassagePeaks(0.0, t, 0.0, 0.0, t, 0.0), 0, expected, reason)
        events = sorted(passage.axles, key=lambda e: (e.stamp_ns, e.axle_index))
        speed = events[0].speed_m_per_s
        system = self.system
        if passage.context is not None:
            later = [(self._engine_time_s(e.stamp_ns), e.load_n, e.speed_m_per_s)
                     for e in passage.axles[1:]]            # the first is in the snapshot
            end_s = self._engine_time_s(passage.last_exit_ns) + free_vibration_duration_s(
                system)
            peaks = window_peaks(system, passage.context, later, end_s,
                                 from_time_s=self._engine_time_s(events[0].stamp_ns))
            to_ros_s = conv.ns_to_s(self._epoch_ns)
        else:
            if any(abs(e.speed_m_per_s - speed) > 1e-9 * speed for e in events):
                self.get_logger().warning(
                    f'passage {passage.train}: axle speeds differ; exact peaks use the first '
                    f'axle speed {speed:.4f} m/s with the axles at their stamped entry instants')
            offsets = np.array([(e.stamp_ns - events[0].stamp_ns) / conv.NS_PER_S
                                for e in events]) * speed
            train = Train(passage.train, offsets, [e.load_n for e in events])
            peaks = passage_peaks(system, train, speed)
            to_ros_s = conv.ns_to_s(events[0].stamp_ns)
        shifted = PassagePeaks(
            peaks.peak_acceleration_m_per_s2, to_ros_s + peaks.time_of_peak_acceleration_s,
            peaks.displacement_at_peak_acceleration_m, peaks.peak_displacement_m,
            to_ros_s + peaks.time_of_peak_displacement_s,
            peaks.acceleration_at_peak_displacement_m_per_s2)
        return conv.PassagePeaksReport(passage.train, m_per_s_to_kmh(speed), first_ns, shifted,
                                       passage.axles_seen, expected, reason)

    # ------------------------------------------------------------------------------- status

    def _on_status(self) -> None:
        problems = (self._late_since_status + self._rejected_since_status
                    + self._shed_since_status)
        level = Level.ERROR if self.engine_failures else Level.WARN if problems else Level.OK
        message = (f'{self._late_since_status} late, {self._rejected_since_status} rejected, '
                   f'{self._shed_since_status} shed event(s) in the last period'
                   if problems else 'running')
        self._late_since_status = 0
        self._rejected_since_status = 0
        self._shed_since_status = 0
        by_rule = ', '.join(f'{rule} {n}' for rule, n in sorted(self.rejections.items()))
        values = (
            ('Samples published', str(self.samples_published)),
            ('Axle events accepted', str(self.events_accepted)),
            ('Late axles', str(self.late_axles)),
            ('Largest lateness (s)', conv.number(self.max_lateness_s)),
            ('Rejected events', str(self.rejected_events)),
            ('Duplicate events', str(self.duplicate_events)),
            ('Clock resets', str(self.clock_resets)),
            ('Engine failures', str(self.engine_failures)),
            ('Rejected events by rule', by_rule or 'none'),
            ('Shed events', str(self.shed_events)),
            ('Shed descriptions', str(self._tracker.shed_descriptions)),
            ('Open passages', str(len(self._tracker.open))),
            ('Passages', str(self.passages_published)),
            ('Partial passages', str(self.partial_passages)),
            ('Output rate (Hz)', conv.number(self._p['output_rate_hz'])),
            ('Latency budget (s)', conv.number(self._p['latency_budget_s'])),
        )
        report = conv.StatusReport(STATUS_NAME, level, message, values)
        self._status_pub.publish(
            conv.status_msg([report], self.get_clock().now().nanoseconds))


def main(args=None) -> None:
    """Console script ``bridge_simulator``."""
    from .params import exit_with, run_node

    exit_with(run_node(lambda: BridgeSimulator(), NODE_NAME, args))


if __name__ == '__main__':
    main()

__all__ = ['BridgeSimulator', 'main', 'sampled_peak_error']
