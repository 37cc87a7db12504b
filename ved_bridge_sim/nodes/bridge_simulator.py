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
Bridge simulator: axle-load events in, exact mid-span acceleration and displacement out.

The sample at instant t is the exact solution of the scenario's model for the axles whose
entry stamps are before t (the engine of ``physics.streaming``; stamps, never arrival times). The
samples lie on a fixed grid of ROS time (multiples of 1 / ``output_rate_hz``) and are computed
``latency_budget_s`` behind the clock; a sample that a described axle not yet received would
change waits for it (at most ``max_axle_wait_s`` of wall time, then the axle is given up and
its passage reported partial), so the streams are exact at any load of the machine. An event
of no description later than that is superposed exactly from then on and counted
(``Late axles`` on /diagnostics, a throttled warning). Per passage, the library's exact peaks
of the whole response in its window (``streaming.window_peaks``, an earlier passage still ringing
included) go to ``/bridge/passage_peaks`` once its last axle (by the axle count of
``/train/passage``) has left and the free-vibration duration has passed; a passage not
seen whole (fewer axles than its description, the first ones missed, no description, axles
shed under overload) is published all the same, flagged partial with its reason
(``live.passages``). Every incoming value is checked against ``physics.plausibility`` and the
work per callback is bounded (``contract.admission``): refusals and shed axles are counted on
/diagnostics.

A scenario with a ``viaduct:`` section is simulated span by span (``live.spans``): span 1 on
the topics above, span k on ``/bridge/span_<k>/...`` (``contract.span_topic_name``), each
span's engine status on /diagnostics (docs/TOPICS.md, "A viaduct of spans"). A scenario
with a ``deck:`` (a continuous deck or an FE export, docs/DECKS.md) is streamed the same
way, sensor k as span k, each on the deck's exact engine (``physics.deck_streaming``).
"""

from __future__ import annotations

import math

from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from . import conversions as conv
from . import topics
from .params import (accept, BatchTakeUnavailable, declare, reject, resolve_config_file,
                     take_queued)

from .. import contract
from ..contract import layouts, s_to_ns
from ..contract.records import StatusReport
from ..live.simulator import DRAIN_AXLE_BUDGET, SimulatorSettings
from ..live.spans import ViaductSimulator
from ..physics.plausibility import FUTURE_STAMP_S, MAX_AXLE_WAIT_S
from ..physics.scenario import load_scenario, Scenario

NODE_NAME = 'bridge_simulator'
STATUS_NAME = contract.SIMULATOR_STATUS_NAME


def sampled_peak_error(frequency_hz: float, output_rate_hz: float) -> float:
    """Worst relative error of a sampled sinusoid's peak, 1 - cos(pi f / fs)."""
    return 1.0 - math.cos(math.pi * min(frequency_hz / output_rate_hz, 0.5))


class BridgeSimulator(Node):
    """The deck as a live, exact, deterministic simulation (an adapter over LiveSimulator)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._declare_parameters()
        scenario_path = resolve_config_file(self._p['scenario_file'])
        self.scenario: Scenario = load_scenario(scenario_path)
        settings = SimulatorSettings(
            output_rate_hz=self._p['output_rate_hz'],
            latency_budget_ns=s_to_ns(self._p['latency_budget_s']),
            future_bound_ns=s_to_ns(self._p['future_bound_s']),
            max_catch_up_ns=s_to_ns(self._p['max_catch_up_s']),
            passage_gap_ns=s_to_ns(self._p['passage_gap_s']),
            max_open_passages=self._p['max_open_passages'],
            max_axle_wait_ns=s_to_ns(self._p['max_axle_wait_s']))
        # a simulator per span of a viaduct (one for one deck); span 1 is self.sim
        self.viaduct = ViaductSimulator(self.scenario, settings, self._log)
        self.sim = self.viaduct.spans[0]
        self.system = self.sim.system          # linearised, fractional or the deck's engine

        # span 1 on the topic parameters, span k under /bridge/span_<k>/ (contract)
        self._span_pubs = tuple(
            (self.create_publisher(topics.ACCELERATION.msg_type, contract.span_topic_name(
                self._p['acceleration_topic'], k), topics.STREAM_QOS),
             self.create_publisher(topics.DISPLACEMENT.msg_type, contract.span_topic_name(
                 self._p['displacement_topic'], k), topics.STREAM_QOS),
             self.create_publisher(topics.PASSAGE_PEAKS.msg_type, contract.span_topic_name(
                 self._p['passage_peaks_topic'], k), topics.LATCHED_QOS),
             contract.span_frame(k))
            for k in range(1, self.viaduct.n_spans + 1))
        self._acc_pub, self._disp_pub, self._peaks_pub, _ = self._span_pubs[0]
        self._status_pub = self.create_publisher(topics.DIAGNOSTICS.msg_type,
                                                 topics.DIAGNOSTICS.name, topics.DIAGNOSTICS_QOS)
        self._events_sub = self.create_subscription(
            JointState, self._p['axle_events_topic'], self._on_axle_event,
            topics.STREAM_RECEIVE_QOS)
        self.create_subscription(JointState, self._p['passage_topic'], self._on_passage,
                                 topics.LATCHED_QOS)
        self.create_timer(self._p['publish_period_s'], self._on_tick)
        self.create_timer(self._p['status_period_s'], self._on_status)
        self._log_start(scenario_path)
        self._on_status()          # the first status at once, not one status period later

    def _log(self, severity: str, text: str) -> None:
        # one call site per severity: rclpy keys a logging call's context on its call site
        if severity == 'error':
            self.get_logger().error(text)
        elif severity == 'warning':
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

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
                "simulated time this node's /clock may lag the publisher's) [s]",
                value_range=(FUTURE_STAMP_S.low, FUTURE_STAMP_S.high)),
            'max_catch_up_s': declare(
                self, 'max_catch_up_s', 30.0,
                'A forward clock jump longer than this skips samples instead of publishing '
                'them all at once [s]', value_range=(0.1, 3600.0), read_only=True),
            'passage_gap_s': declare(
                self, 'passage_gap_s', 2.0,
                'Without a passage description, a passage ends when no axle came for this '
                'long [s]', value_range=(0.01, 3600.0), read_only=True),
            'max_axle_wait_s': declare(
                self, 'max_axle_wait_s', 2.0,
                'Wall time a sample waits for a described axle that has not arrived before '
                'the axle is given up and its passage reported partial (at most '
                f"{MAX_AXLE_WAIT_S:g} s, so that the monitor's peaks_wait_s always covers "
                'it) [s]', value_range=(0.0, MAX_AXLE_WAIT_S), read_only=True),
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
            if p.name == 'future_bound_s' and hasattr(self, 'viaduct'):
                self._p['future_bound_s'] = p.value
                for sim in self.viaduct.spans:
                    sim.future_bound_ns = s_to_ns(p.value)
        return accept()

    def _log_start(self, scenario_path) -> None:
        bridge = self.scenario.bridge
        rate = self._p['output_rate_hz']
        top_hz = self.viaduct.top_frequency_hz
        error = sampled_peak_error(top_hz, rate)
        # a deck by its modes runs all of them (the scenario's n_modes is capped at 30)
        modes = (self.scenario.deck.n_modes if self.scenario.deck is not None
                 else self.scenario.n_modes)
        self.get_logger().info(
            f'{self.scenario.description or bridge.name} from {str(scenario_path)!r}: '
            f'{"deck" if self.scenario.deck is not None else "span"} '
            f'{bridge.span_m:g} m, n0 {bridge.natural_frequency_hz(1):.3f} Hz, '
            f'{modes} mode(s), model {self.scenario.model}; '
            f'{rate:g} Hz output, {self._p["latency_budget_s"]:g} s behind the clock')
        for k, line in enumerate(self.viaduct.deck_lines(), start=1):
            topic = contract.span_topic_name(self._p['acceleration_topic'], k)
            self.get_logger().info(f'span {k} of {self.viaduct.n_spans}: {line}; on {topic} ...')
        for k, (span, start) in enumerate(zip(self.scenario.spans[1:],
                                              self.scenario.span_starts_m[1:]), start=2):
            self.get_logger().info(
                f'span {k} of {self.viaduct.n_spans}: {span.bridge.name}, span '
                f'{span.bridge.span_m:g} m from {start:g} m, n0 '
                f'{span.bridge.natural_frequency_hz(1):.3f} Hz, '
                + ('with dampers' if span.retrofit is not None else 'no VEDs')
                + f'; on {contract.span_topic_name(self._p["acceleration_topic"], k)} ...')
        if error > 0.005:
            self.get_logger().info(
                f'{rate:g} Hz samples mode {modes} ({top_hz:.1f} Hz) '
                f'{rate / top_hz:.1f} times per period: sampled peaks may be up to '
                f'{100 * error:.1f} % low; the exact peaks are on '
                f'{self._p["passage_peaks_topic"]}')

    # ------------------------------------------------------------------------------- events

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_axle_event(self, msg: JointState) -> None:
        self._take_message(msg, DRAIN_AXLE_BUDGET)

    def _take_message(self, msg: JointState, budget: int) -> int:
        """Admit the axles of one message (at most ``budget``); returns the axles it carried."""
        count = len(msg.name)
        if not self.viaduct.admit_message(count, budget):
            return max(count, 1)
        try:
            events = layouts.read_axle_events(msg)
        except ValueError as error:
            self.viaduct.reject('malformed', f'malformed axle event rejected: {error}')
            return count
        self.viaduct.take_axles(events, self._now_ns())
        return count

    def _on_passage(self, msg: JointState) -> None:
        if not self.viaduct.admit_description_size(len(msg.name)):
            return
        try:
            description = layouts.read_passage(msg)
        except ValueError as error:
            self.viaduct.description_refused(f'passage description ignored: {error}')
            return
        self.viaduct.take_description(description, self._now_ns())

    # ------------------------------------------------------------------------------ samples

    def _drain_events(self) -> None:
        """
        Take every axle event already received before computing samples.

        The executor takes one message per subscription and cycle, so a backlog of events
        would otherwise fall behind a timer that follows the clock: draining first makes
        "the axles with stamps before t" mean every event that has reached this process.

        """
        budget = DRAIN_AXLE_BUDGET
        try:
            # the queue holds at most its depth (contract.RECEIVE_DEPTH) messages
            for msg, _ in take_queued(self._events_sub, contract.RECEIVE_DEPTH):
                budget -= self._take_message(msg, budget)
        except BatchTakeUnavailable:
            return

    def _on_tick(self) -> None:
        now_ns = self._now_ns()
        if now_ns <= 0:
            return
        self.viaduct.listen_from(now_ns)
        self._drain_events()
        ticks = self.viaduct.tick(now_ns)
        for tick, (acc_pub, disp_pub, peaks_pub, frame) in zip(ticks, self._span_pubs):
            for sample in tick.samples:
                acc_pub.publish(conv.acceleration_msg(sample.stamp_ns,
                                                      sample.acceleration_m_per_s2, frame))
                disp_pub.publish(conv.displacement_msg(sample.stamp_ns, sample.displacement_m,
                                                       frame))
            for report in tick.reports:
                peaks_pub.publish(conv.passage_peaks_msg(report, frame))

    # ------------------------------------------------------------------------------- status

    def _on_status(self) -> None:
        reports = []
        for k, sim in enumerate(self.viaduct.spans, start=1):
            level, message, values = sim.status()
            name = STATUS_NAME if k == 1 else f'{STATUS_NAME} (span {k})'
            reports.append(StatusReport(name, level, message, values, contract.span_frame(k)))
        self._status_pub.publish(conv.status_msg(reports, self._now_ns()))


def main(args=None) -> None:
    """Console script ``bridge_simulator``."""
    from .params import exit_with, run_node

    exit_with(run_node(lambda: BridgeSimulator(), NODE_NAME, args))


if __name__ == '__main__':
    main()

__all__ = ['BridgeSimulator', 'main', 'sampled_peak_error']
