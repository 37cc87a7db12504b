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
``twin``: the digital twin on measured data, live (wires ved_bridge_sim.twin).

In: measured mid-span acceleration (``sensor_msgs/Imu``, topic and axis parameters, stamps on
the accelerometer clock), optionally the mid-span displacement (``geometry_msgs/PointStamped``
on ``displacement_topic``, z up, same clock) and wheel-detector pulses
(``sensor_msgs/TimeReference`` on ``/twin/wheel_detectors``, see contract.layouts). Out: one
``/twin/passage`` status per passage (train, speed, n0 and xi_T with 1-sigma, residual RMS,
peak ratio, timing offset, the displacement residual and peaks where measured) and
the damper health on ``/diagnostics`` (OK / WARN / ERROR with hysteresis, the estimates, the
predicted compliance sentence, the input counters and the node's own timing), after each
passage and every ``status_period_s``; and the exact model's prediction at the measured stamps
on ``/twin/predicted/acceleration`` (the Imu layout of the measured stream), before the
passage's status.

The callbacks only append to :class:`~ved_bridge_sim.twin.stream.PassageAssembler` (O(1));
the train identification, the prediction, the fit and the envelope run in one worker process
(:mod:`ved_bridge_sim.twin.worker`: the numba kernels hold the GIL, a thread would stall the
callbacks), and a timer collects their results and publishes, at most
``prediction_batch`` predicted samples a tick (bounded work per callback). Passages are cut
by the stamps (``twin/stream.py``): a pulse's passage never depends on when it came, and the
queued pulses are taken before any sample and before a passage is closed. A passage with a
gap, too few valid samples, a clock step, duplicate stamps, a rate change or late pulses is
incomplete: WARN, its faults named, not fitted, the health left as it was. Stopping the node
stops the worker bounded (``worker.stop``).
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import Future
import gc
import math
import time
from typing import Any, Optional

from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, TimeReference

from . import conversions as conv
from . import topics
from .params import (accept, BatchTakeUnavailable, declare, reject, resolve_config_file,
                     take_queued)

from .. import contract as c
from ..contract import layouts, ns_to_s, s_to_ns
from ..physics.scenario import load_scenario
from ..twin import worker
from ..twin.detectors import Detector
from ..twin.stream import (AssembledPassage, MAX_GAP_PERIODS, MIN_VALID_FRACTION,
                           PassageAssembler)
from ..twin.twin import check_tracked_scenario, PassageResult, Twin, TwinSettings

NODE_NAME = c.TWIN_NODE
PASSAGES_PENDING_KEY = 'Passages pending'
STATUS_NAME = c.TWIN_HEALTH_STATUS_NAME
PASSAGE_STATUS_NAME = c.TWIN_PASSAGE_STATUS_NAME
# a deck with a TMD: its frequency ratio f_tmd / f_design and damping ratio zeta_t with their
# 1-sigma (a passage's two-mode fit on /twin/passage, the tracked values on /diagnostics) and
# the tracked detuning |ratio - 1| the level is set by
TMD_FREQUENCY_RATIO_KEY = 'TMD frequency ratio (-)'
TMD_FREQUENCY_RATIO_SIGMA_KEY = 'TMD frequency ratio sigma (-)'
TMD_DAMPING_RATIO_KEY = 'TMD damping ratio (-)'
TMD_DAMPING_RATIO_SIGMA_KEY = 'TMD damping ratio sigma (-)'
TMD_DETUNING_KEY = 'TMD detuning (-)'
# queued samples taken in one callback beside the one handed over: 0.25 s of data at 200 Hz,
# about 1-2 ms of work (the queued pulses are taken first, so the samples do not run ahead of
# them; the stream cutter waits for the skew it measures anyway)
SAMPLE_BATCH = 50


class _Outgoing:
    """A processed passage waiting for its predicted samples to go out, then its status."""

    def __init__(self, result: PassageResult, sentence: str,
                 passage: AssembledPassage) -> None:
        self.result = result
        self.sentence = sentence
        self.passage = passage
        prediction = result.prediction
        self.time_s = prediction.time_s if prediction is not None else ()
        self.value = prediction.predicted_m_per_s2 if prediction is not None else ()
        self.sent = 0

    @property
    def pending(self) -> int:
        return len(self.time_s) - self.sent


class TwinNode(Node):
    """Measured data in, identification, health and predicted compliance out."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._declare_parameters()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        for name in ('acceleration_topic', 'detector_topic', 'predicted_topic'):
            topics.check_topic_name(self._p[name], name)
        self.scenario = load_scenario(resolve_config_file(self._p['scenario_file']))
        try:
            check_tracked_scenario(self.scenario)
        except ValueError as error:
            raise ValueError(f'scenario_file: {error}') from None
        names, chainages = self._p['detector_names'], self._p['detector_chainages_m']
        if len(names) != len(chainages) or len(names) < 2:
            raise ValueError(f'detector_names ({len(names)}) and detector_chainages_m '
                             f'({len(chainages)}) must have the same length, at least 2')
        detectors = tuple(Detector(n, float(c)) for n, c in zip(names, chainages))
        self.twin = Twin(self.scenario, TwinSettings(detectors,
                                                     clock_offset_s=self._p['clock_offset_s']))
        design_hz, design_xi = self.twin.design_frequency_hz, self.twin.design_damping_ratio
        # the passage stays open as long as the fit reads its free vibration (with a TMD, the
        # lighter damped coupled mode's window: longer than the design xi_T's)
        tail_s = self.twin.free_vibration_s()
        self.assembler = PassageAssembler(detectors, self._p['quiet_s'], tail_s,
                                          self._p['clock_offset_s'],
                                          max_gap_periods=self._p['max_gap_periods'],
                                          min_valid_fraction=self._p['min_valid_fraction'])
        self._worker = worker.start(self.scenario, self.twin.settings)
        self._worker.submit(worker.warm_up)     # the process and its kernels, before any data
        self._identifying: Optional[Future] = None
        self._processing: Optional[Future] = None
        self._prefetching: Optional[Future] = None
        self._processed: Optional[AssembledPassage] = None
        self.results: list[PassageResult] = []
        self.compliance_sentence = 'no identified passage yet'
        self._outbox: deque[_Outgoing] = deque()
        # what came in, and how long the callbacks took (the health status carries them)
        self.samples_received = 0
        self.pulses_received = 0
        self.incomplete_passages = 0
        self.longest_callback_s = 0.0
        self.longest_callback_cpu_s = 0.0
        self.largest_sample_lag_s = 0.0
        self.predicted_published = 0
        self.failed_jobs = 0
        self.prefetched_nodes = 0       # compliance grid nodes computed between passages
        # callback -> (longest wall time, longest CPU time of this thread) [s]
        self.longest_by_callback_s: dict[str, tuple[float, float]] = {}
        self._axis = self._p['acceleration_axis']
        self._sample_sub = self.create_subscription(
            Imu, self._p['acceleration_topic'], self._on_sample, topics.STREAM_RECEIVE_QOS)
        self._batch_take = True
        self._pulse_sub = self.create_subscription(
            TimeReference, self._p['detector_topic'], self._on_pulse, topics.STREAM_RECEIVE_QOS)
        self._predicted_pub = self.create_publisher(
            Imu, self._p['predicted_topic'], topics.PREDICTED_ACCELERATION.qos)
        if self._p['displacement_topic']:
            topics.check_topic_name(self._p['displacement_topic'], 'displacement_topic')
            self.create_subscription(PointStamped, self._p['displacement_topic'],
                                     self._on_displacement, topics.STREAM_RECEIVE_QOS)
        self._passage_pub = self.create_publisher(
            topics.TWIN_PASSAGE.msg_type, topics.TWIN_PASSAGE.name, topics.TWIN_PASSAGE.qos)
        self._status_pub = self.create_publisher(
            topics.DIAGNOSTICS.msg_type, topics.DIAGNOSTICS.name, topics.DIAGNOSTICS_QOS)
        self.create_timer(self._p['poll_period_s'], self._on_poll)
        self.create_timer(self._p['status_period_s'], self._on_status_timer)
        # what the start built (scenario, train library, rclpy) never changes: keep it out of
        # the collector's full passes, which otherwise walk it inside a sample's callback
        gc.freeze()
        self.get_logger().info(
            f'twin of {self.scenario.description}: design n0 {design_hz:.4f} Hz, xi_T '
            f'{100 * design_xi:.2f} %; detectors '
            + ', '.join(f'{d.name} at {d.chainage_m:g} m' for d in detectors))

    def _declare_parameters(self) -> None:
        self._p = {
            'scenario_file': declare(
                self, 'scenario_file', 'bridge_1_veds.yaml',
                'Scenario YAML of the design the twin compares with [path]', read_only=True),
            'detector_names': declare(
                self, 'detector_names', ['D1', 'D2'],
                'Wheel-detector names, as in TimeReference.source [-]', read_only=True),
            'detector_chainages_m': declare(
                self, 'detector_chainages_m', [-150.0, -50.0],
                'Chainage of each detector, negative ahead of the span entrance [m]',
                read_only=True),
            'acceleration_topic': declare(
                self, 'acceleration_topic', topics.MEASURED_ACCELERATION.name,
                'Measured mid-span acceleration topic (sensor_msgs/Imu) [-]', read_only=True),
            'acceleration_axis': declare(
                self, 'acceleration_axis', 'z',
                'Imu linear_acceleration axis pointing up at mid-span (x, y or z) [-]',
                read_only=True, constraints='x, y or z'),
            'detector_topic': declare(
                self, 'detector_topic', c.WHEEL_DETECTORS.name,
                'Wheel-detector pulses (sensor_msgs/TimeReference) [-]', read_only=True),
            'predicted_topic': declare(
                self, 'predicted_topic', topics.PREDICTED_ACCELERATION.name,
                'Predicted mid-span acceleration at the measured stamps (sensor_msgs/Imu) [-]',
                read_only=True),
            'displacement_topic': declare(
                self, 'displacement_topic', '',
                'Optional measured mid-span displacement (geometry_msgs/PointStamped, z up, '
                f'e.g. {c.MEASURED_DISPLACEMENT.name}); empty: none [-]', read_only=True),
            'clock_offset_s': declare(
                self, 'clock_offset_s', 0.0,
                'Accelerometer minus detector clock, known part [s]', value_range=(-10.0, 10.0),
                read_only=True),
            'quiet_s': declare(
                self, 'quiet_s', 2.0, "Time without a pulse that ends a passage's pulses [s]",
                value_range=(0.1, 60.0), read_only=True),
            'poll_period_s': declare(
                self, 'poll_period_s', 0.05, 'Period of the result collection [s]',
                value_range=(0.001, 10.0), read_only=True),
            'prediction_batch': declare(
                self, 'prediction_batch', 50,
                'Predicted samples published per poll at most (bounded work per callback) [-]',
                value_range=(1, 10000), read_only=True),
            'publish_budget_s': declare(
                self, 'publish_budget_s', 0.002,
                'Wall time a poll may spend publishing predicted samples at most [s]',
                value_range=(0.0001, 1.0), read_only=True),
            'max_gap_periods': declare(
                self, 'max_gap_periods', MAX_GAP_PERIODS,
                "Longest gap between a passage's valid samples, in sample periods (the "
                'median interval of its stamps); a longer one makes it incomplete [-]',
                value_range=(1.0, 1000.0), read_only=True),
            'min_valid_fraction': declare(
                self, 'min_valid_fraction', MIN_VALID_FRACTION,
                'Valid samples of a passage against its duration times the rate, at least; '
                'fewer make it incomplete [-]', value_range=(0.0, 1.0), read_only=True),
            'status_period_s': declare(
                self, 'status_period_s', 1.0,
                'Period of the damper health status on /diagnostics (and after each '
                'passage) [s]', value_range=(0.05, 60.0), read_only=True),
        }
        if self._p['acceleration_axis'] not in layouts.AXES:
            raise ValueError(f'acceleration_axis must be one of {layouts.AXES}, got '
                             f'{self._p["acceleration_axis"]!r}')

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.type_ == Parameter.Type.DOUBLE and not math.isfinite(p.value):
                return reject(f'{p.name} must be finite, got {p.value!r}')
        return accept()

    # ------------------------------------------------------------------------ callbacks

    @staticmethod
    def _now() -> tuple[float, float]:
        """(wall, this thread's CPU) time [s]: a callback's duration is both."""
        return time.perf_counter(), time.thread_time()

    def _timed(self, started: tuple[float, float], name: str) -> None:
        duration_s = time.perf_counter() - started[0]
        cpu_s = time.thread_time() - started[1]
        self.longest_callback_s = max(self.longest_callback_s, duration_s)
        self.longest_callback_cpu_s = max(self.longest_callback_cpu_s, cpu_s)
        wall, cpu = self.longest_by_callback_s.get(name, (0.0, 0.0))
        self.longest_by_callback_s[name] = (max(wall, duration_s), max(cpu, cpu_s))

    def _on_sample(self, msg: Imu, info: Any) -> None:
        started = self._now()
        # the pulses already queued first: a sample must never run ahead of the pulses sent
        # before it (the stream cutter closes a passage on the samples' quiet time)
        self._take_queued_pulses()
        self._take_sample(msg, info)
        if self._batch_take:
            # the samples already queued too (bounded): one executor wait for many messages
            try:
                for queued, queued_info in take_queued(self._sample_sub, SAMPLE_BATCH):
                    self._take_sample(queued, queued_info)
            except BatchTakeUnavailable:
                self._batch_take = False
        self._timed(started, 'sample')

    def _take_sample(self, msg: Imu, info: Any) -> None:
        # from the publish (the sender's system clock, this host) to here: DDS and the wait
        # in the queue
        source_ns = info.get('source_timestamp', 0) if isinstance(info, dict) else 0
        if source_ns > 0:
            lag_s = (time.time_ns() - source_ns) / c.NS_PER_S
            self.largest_sample_lag_s = max(self.largest_sample_lag_s, lag_s)
        self.samples_received += 1
        before = self.assembler.samples_rejected
        sample_ns, value = layouts.read_acceleration(msg, self._axis)
        self.assembler.add_sample(ns_to_s(sample_ns), value)
        if self.assembler.samples_rejected > before:
            self.get_logger().warning(
                'measured sample(s) rejected (not finite, duplicate or backward stamp, or a '
                'stamp far ahead of the stream): ' + ', '.join(
                    f'{rule} {n}' for rule, n in self.assembler.rejected.items()
                    if rule.startswith('sample')), throttle_duration_sec=1.0)

    def _on_displacement(self, msg: PointStamped) -> None:
        sample_ns, value = layouts.read_displacement(msg)
        if not self.assembler.add_displacement(ns_to_s(sample_ns), value):
            self.get_logger().warning('measured displacement rejected (not finite or out of '
                                      'order)', throttle_duration_sec=1.0)

    def _on_pulse(self, msg: TimeReference) -> None:
        started = self._now()
        self._take_pulse(msg)
        self._take_queued_pulses()
        self._timed(started, 'pulse')

    def _take_queued_pulses(self) -> None:
        if not self._batch_take:
            return
        try:
            for queued, _ in take_queued(self._pulse_sub):
                self._take_pulse(queued)
        except BatchTakeUnavailable:
            self._batch_take = False

    def _take_pulse(self, msg: TimeReference) -> None:
        self.pulses_received += 1
        name, pulse_ns = layouts.read_pulse(msg)
        pulse_s = ns_to_s(pulse_ns)
        if not self.assembler.add_pulse(name, pulse_s):
            self.get_logger().warning(
                f'wheel-detector pulse from {name[:40]!r} at {pulse_s:.4f} s rejected '
                f"(unknown detector, or its passage's pulses were already final: "
                f'{dict(self.assembler.rejected)})', throttle_duration_sec=1.0)

    def _on_poll(self) -> None:
        started = self._now()
        self._take_queued_pulses()      # before a passage is closed on the samples
        self._collect()
        self._timed(started, 'collect')
        started = self._now()
        self._send()
        self._timed(started, 'send')

    def _collect(self) -> None:
        if self._identifying is None and self._processing is None:
            pulses = self.assembler.closed_pulses()
            if pulses is not None:
                self._identifying = self._worker.submit(worker.identify, pulses)
        if self._identifying is not None and self._identifying.done():
            error = self._identifying.exception()
            exit_s = math.nan if error else self._identifying.result().last_exit_time_s
            self._identifying = None
            if error:
                self._job_failed('the train identification', error)
            self.assembler.set_exit(exit_s)     # nan: the passage ends at its last pulse
        if self._processing is None:
            passage = self.assembler.take_ready()
            if passage is not None:
                if not passage.complete:
                    self.incomplete_passages += 1
                    self.get_logger().warning('passage incomplete, not fitted: '
                                              + '; '.join(passage.faults)[:400])
                self._processed = passage
                self._processing = self._worker.submit(worker.process, passage)
        if self._processing is not None and self._processing.done():
            error = self._processing.exception()
            if error:
                self._job_failed('the passage', error)
            else:
                self._outbox.append(_Outgoing(*self._processing.result(), self._processed))
            self._processing = None
            self._processed = None
            self._prefetch()
        elif self._prefetching is not None and self._prefetching.done():
            error = self._prefetching.exception()
            more = not error and self._prefetching.result() > 0
            self.prefetched_nodes += int(more)
            self._prefetching = None
            if error:
                self._job_failed('the prefetch of the compliance nodes', error)
            elif more:
                self._prefetch()

    def _prefetch(self) -> None:
        """Between passages, one grid node the next one may need (queued behind any work)."""
        if self._prefetching is None and self._identifying is None:
            self._prefetching = self._worker.submit(worker.prefetch)

    def _job_failed(self, what: str, error: BaseException) -> None:
        """Say that a worker job raised (counted in the health status); the node stays up."""
        self.failed_jobs += 1
        self.get_logger().error(f'{what} failed in the worker process and is skipped: '
                                f'{type(error).__name__}: {str(error)[:300]}')

    def _send(self) -> None:
        """
        Predicted samples of the oldest processed passage, then its status.

        At most ``prediction_batch`` samples and ``publish_budget_s`` of wall time a call, so
        the executor is back for the measured stream within about that budget.

        """
        budget = self._p['prediction_batch']
        deadline = time.perf_counter() + self._p['publish_budget_s']
        while self._outbox and budget > 0:
            head = self._outbox[0]
            while head.pending and budget > 0:
                k = head.sent
                self._predicted_pub.publish(conv.acceleration_msg(
                    s_to_ns(float(head.time_s[k])), float(head.value[k]),
                    c.ACCELEROMETER_FRAME, self._axis))
                head.sent += 1
                budget -= 1
                self.predicted_published += 1
                if time.perf_counter() > deadline:
                    budget = 0
            if head.pending:
                return
            self._outbox.popleft()
            self.results.append(head.result)
            self.compliance_sentence = head.sentence
            self._publish(head.result, head.passage)

    def _publish(self, result: PassageResult, passage: AssembledPassage) -> None:
        now = self.get_clock().now().nanoseconds
        train, fit, pred, health = result.train, result.fit, result.prediction, result.health
        # the model check (does the model explain the passage) and whether it is informative
        checks = list(result.assessment.reasons) if result.assessment else []
        model_passed = result.assessment is None or result.assessment.model.passed
        values = {
            c.TWIN_PASSAGE_KEY: str(result.index), c.TRAIN_KEY: train.matched or (
                train.train.name if train.train else 'none'),
            c.TWIN_TRAIN_STATUS_KEY: train.status, c.SPEED_KEY: train.speed_m_per_s * 3.6,
            c.FIRST_FREQUENCY_KEY: fit.first_frequency_hz,
            c.FIRST_FREQUENCY_SIGMA_KEY: fit.first_frequency_sigma_hz,
            c.DAMPING_RATIO_KEY: fit.total_damping_ratio,
            c.DAMPING_RATIO_SIGMA_KEY: fit.total_damping_sigma,
            c.FIT_STATUS_KEY: fit.status,
            c.RESIDUAL_RMS_KEY: pred.residual_rms_m_per_s2 if pred else math.nan,
            c.MEASURED_PEAK_KEY: pred.measured_peak_m_per_s2 if pred else math.nan,
            c.PREDICTED_PEAK_KEY: pred.predicted_peak_m_per_s2 if pred else math.nan,
            c.PEAK_RATIO_KEY: pred.peak_ratio if pred else math.nan,
            c.TIMING_OFFSET_KEY: pred.timing_offset_s if pred else math.nan,
            c.PREDICTED_SAMPLES_KEY: str(pred.time_s.size if pred else 0),
            'Model-form bias of xi_T (-)': fit.model_form_bias,
            'Bias treatment': fit.bias_treatment,
            'Displacement residual RMS (m)': (
                result.displacement.residual_rms_m if result.displacement else math.nan),
            'Measured peak displacement (m)': (
                result.displacement.measured_peak_m if result.displacement else math.nan),
            'Predicted peak displacement (m)': (
                result.displacement.predicted_peak_m if result.displacement else math.nan),
            'Displacement limit L/600 (m)': (
                result.displacement.limit_m if result.displacement else math.nan),
            'Complete': 'true' if passage.complete else 'false',
            'Incomplete reason': '; '.join(passage.faults),
            'Rejected samples': str(passage.rejected_samples),
            'Late pulses': str(passage.late_pulses),
            'Model check': 'passed' if model_passed else 'failed',
            c.REASONS_KEY: ' | '.join(
                list(train.reasons) + ([fit.reason] if fit.reason else []) + checks
                + ([passage.rejected_summary()] if passage.rejected_samples else [])),
        }
        if self.twin.tmd_health is not None:
            tmd = result.tmd
            values.update({
                TMD_FREQUENCY_RATIO_KEY: tmd.frequency_ratio if tmd else math.nan,
                TMD_FREQUENCY_RATIO_SIGMA_KEY: tmd.frequency_ratio_sigma if tmd else math.nan,
                TMD_DAMPING_RATIO_KEY: tmd.tmd_damping_ratio if tmd else math.nan,
                TMD_DAMPING_RATIO_SIGMA_KEY: tmd.tmd_damping_sigma if tmd else math.nan})
        level = ('OK' if fit.status == 'identified' and passage.complete and model_passed
                 else 'WARN')
        message = train.summary() if passage.complete else (
            'incomplete, not fitted: ' + '; '.join(passage.faults))
        self._passage_pub.publish(conv.status_msg([layouts.status_report(
            PASSAGE_STATUS_NAME, level, message[:200], values, c.MIDSPAN_FRAME)], now))
        self._publish_health(health, result.tmd_health)

    @property
    def passages_pending(self) -> int:
        """Passages whose pulses came but whose status is not out yet."""
        return (self.assembler.passages_open + (self._processing is not None)
                + len(self._outbox))

    def _on_status_timer(self) -> None:
        started = self._now()
        last = self.results[-1] if self.results else None
        self._publish_health(last.health if last else None, last.tmd_health if last else None)
        self._timed(started, 'status')

    def _publish_health(self, health: Optional[Any], tmd: Optional[Any] = None) -> None:
        """
        Publish the damper health (STALE before the first passage) with the input counters.

        A deck with a TMD: the TMD's tracked ratio, damping and detuning too (``tmd``, its
        :class:`~ved_bridge_sim.twin.health.TmdHealthState`; NaN before the first passage).

        """
        now = self.get_clock().now().nanoseconds
        nan = math.nan
        values = {
            c.FIRST_FREQUENCY_KEY: health.first_frequency_hz if health else nan,
            c.FIRST_FREQUENCY_SIGMA_KEY: health.first_frequency_sigma_hz if health else nan,
            c.DAMPING_RATIO_KEY: health.total_damping_ratio if health else nan,
            c.DAMPING_RATIO_SIGMA_KEY: health.total_damping_sigma if health else nan,
            c.DESIGN_FREQUENCY_KEY: self.twin.design_frequency_hz,
            c.DESIGN_DAMPING_RATIO_KEY: self.twin.design_damping_ratio,
            c.ADDED_DAMPING_LOSS_KEY: health.added_damping_loss if health else nan,
            c.REJECTED_ESTIMATES_KEY: str(health.rejected_total if health else 0),
            c.PREDICTED_COMPLIANCE_KEY: self.compliance_sentence,
            c.PASSAGES_PROCESSED_KEY: str(len(self.results)),
            c.SAMPLES_RECEIVED_KEY: str(self.samples_received),
            c.PULSES_RECEIVED_KEY: str(self.pulses_received),
            c.SAMPLES_REJECTED_KEY: str(self.assembler.samples_rejected),
            'Incomplete passages': str(self.incomplete_passages),
            PASSAGES_PENDING_KEY: str(self.passages_pending),
            'Late pulses': str(self.assembler.late_pulses),
            c.FAILED_JOBS_KEY: str(self.failed_jobs),
            'Compliance nodes prefetched': str(self.prefetched_nodes),
            c.LONGEST_CALLBACK_KEY: self.longest_callback_s,
            c.LONGEST_CALLBACK_CPU_KEY: self.longest_callback_cpu_s,
            c.LARGEST_SAMPLE_LAG_KEY: self.largest_sample_lag_s,
        }
        if self.twin.tmd_health is not None:
            values.update({
                TMD_FREQUENCY_RATIO_KEY: tmd.frequency_ratio if tmd else nan,
                TMD_FREQUENCY_RATIO_SIGMA_KEY: tmd.frequency_ratio_sigma if tmd else nan,
                TMD_DAMPING_RATIO_KEY: tmd.tmd_damping_ratio if tmd else nan,
                TMD_DAMPING_RATIO_SIGMA_KEY: tmd.tmd_damping_sigma if tmd else nan,
                TMD_DETUNING_KEY: tmd.detuning if tmd else nan})
        level = health.level if health else 'STALE'
        message = (health.message[:300] if health else
                   f'no passage processed yet ({self.samples_received} samples, '
                   f'{self.pulses_received} pulses received)')
        self._status_pub.publish(conv.status_msg([layouts.status_report(
            STATUS_NAME, level, message, values, 'dampers')], now))

    def destroy_node(self) -> None:
        """Stop the worker (bounded: a running job is given 2 s, then ended) and the node."""
        self.get_logger().info(
            f'{self.samples_received} samples, {self.pulses_received} pulses received; longest '
            'callbacks (wall / CPU) ' + ', '.join(
                f'{k} {1e3 * wall:.2f} / {1e3 * cpu:.2f} ms'
                for k, (wall, cpu) in sorted(self.longest_by_callback_s.items())))
        if worker.stop(self._worker):
            self.get_logger().info(f'the worker process did not stop within '
                                   f'{worker.JOIN_TIMEOUT_S:g} s (a job running): terminated')
        super().destroy_node()


def main(args=None) -> None:
    """Console script ``twin``."""
    from .params import exit_with, run_node

    exit_with(run_node(lambda: TwinNode(), NODE_NAME, args))


if __name__ == '__main__':
    main()
