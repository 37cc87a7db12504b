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
Compliance monitor: watches a mid-span acceleration and displacement stream against EN 1990.

The rules are ``live.monitor.LiveMonitor`` (sample admission, staleness, the level, passage
windows and their completeness) over ``physics.compliance`` (limits, low-pass, hysteresis,
verdicts); this node turns parameters and messages into its calls and its answers into
messages. It works on the simulator's streams or on a real deck sensor of the same types
(topic names are parameters).

- ``/diagnostics``: OK / WARN / ERROR from the hysteresis state machine on the utilisation
  max(|a| / a_lim, |w| / w_lim), STALE when a stream had no admitted sample for
  ``stale_timeout_s`` (a data fault when its samples came but were refused); counters of
  refused samples by stream and by rule; published on every level change and every
  ``diagnostic_period_s``.
- ``/compliance/verdict`` (latched): one verdict per passage described on ``/train/passage``:
  pass, fail or incomplete (pass only on positive evidence that the whole train crossed).
  With ``use_exact_peaks`` (the default) the peaks are the exact ones of
  ``/bridge/passage_peaks`` for that passage (same first-axle stamp), and a passage whose
  peaks do not come within ``peaks_wait_s`` (wall time) is incomplete; without, the peaks of
  the (optionally low-passed) streams inside the passage window, from the first axle's entry
  to the last axle's exit plus two first-mode periods, with an axle event of every axle
  (``axle_events_topic``, required then). ``Peak source`` says which.
- A viaduct (``scenario_file`` with a ``viaduct:`` section): a monitor per span on its
  streams and peaks (``/bridge/span_<k>/...``), each span's verdict on
  ``/compliance/span_<k>/verdict`` and the passage's over every span on ``/compliance/verdict``
  (``live.spans``; docs/TOPICS.md, "A viaduct of spans"). A scenario with a ``deck:`` (a
  continuous deck or an FE export) is judged the same way, sensor k as span k: span k's
  L/600, the deck's n0 and n3, the whole deck's window (docs/DECKS.md).
"""

from __future__ import annotations

from functools import partial
import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.logging import LoggingSeverity
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState

from . import conversions as conv
from . import topics
from .params import accept, declare, reject, resolve_config_file

from .. import contract
from ..contract import admission, layouts
from ..contract.records import StatusReport, VerdictReport
from ..live.monitor import LiveMonitor, MonitorSettings
from ..live.spans import Judged, span_count, span_decks, ViaductMonitor
from ..physics.eurocode import TRACK_FORMS
from ..physics.plausibility import FUTURE_STAMP_S, MIN_PEAKS_WAIT_S
from ..physics.scenario import load_scenario

NODE_NAME = 'compliance_monitor'
STATUS_NAME = contract.MONITOR_STATUS_NAME
LIVE = ('track_form', 'acceleration_limit_m_per_s2', 'displacement_limit_m', 'warn_fraction',
        'clear_fraction', 'hold_time_s', 'stale_timeout_s', 'lowpass', 'use_exact_peaks',
        'peaks_wait_s', 'future_bound_s', 'max_gap_periods')
# the deck: (name, default, description, unit, range); from the scenario's bridge when given
DECK = (('span_m', 30.0, 'Span of the deck (for L/600 and the passage window)', 'm',
         (0.5, 1000.0)),
        ('first_frequency_hz', 3.183, 'First natural frequency n0', 'Hz', (0.01, 1000.0)),
        ('third_frequency_hz', 28.65, 'Third natural frequency n3', 'Hz', (0.01, 10000.0)))
SETTINGS = ('span_m', 'first_frequency_hz', 'third_frequency_hz', 'track_form',
            'acceleration_limit_m_per_s2', 'displacement_limit_m', 'warn_fraction',
            'clear_fraction', 'hold_time_s', 'stale_timeout_s', 'future_bound_s', 'lowpass',
            'lowpass_order', 'use_exact_peaks', 'peaks_wait_s', 'max_gap_periods',
            'max_open_windows')


def settings_of(values: dict) -> MonitorSettings:
    """Return the monitor settings of the node's parameter values (ValueError naming a bad one)."""
    return MonitorSettings(**{name: values[name] for name in SETTINGS})


class ComplianceMonitor(Node):
    """EN 1990 A2 deck checks on live streams, with diagnostics and per-passage verdicts."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._p: dict = {}
        self._scenario = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._declare_parameters()
        # a viaduct (scenario_file with several spans): a monitor per span, span 1 is _monitor
        self._viaduct = None
        if self._scenario is not None and span_count(self._scenario) > 1:
            self._viaduct = ViaductMonitor(self._scenario, settings_of(self._p))
            self._monitor = self._viaduct.monitors[0]
        else:
            self._monitor = LiveMonitor(settings_of(self._p))

        self._verdict_pub = self.create_publisher(DiagnosticArray, self._p['verdict_topic'],
                                                  topics.LATCHED_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS.name,
                                               topics.DIAGNOSTICS_QOS)
        self.create_subscription(Imu, self._p['acceleration_topic'], self._on_acceleration,
                                 topics.STREAM_RECEIVE_QOS)
        self.create_subscription(PointStamped, self._p['displacement_topic'],
                                 self._on_displacement, topics.STREAM_RECEIVE_QOS)
        self.create_subscription(JointState, self._p['passage_topic'], self._on_passage,
                                 topics.LATCHED_QOS)
        if self._p['axle_events_topic']:
            # opt-in: a subscriber here would count towards the train publisher's
            # min_subscribers, which waits for the simulator
            self.create_subscription(JointState, self._p['axle_events_topic'],
                                     self._on_axle_event, topics.STREAM_RECEIVE_QOS)
        self.create_subscription(DiagnosticArray, self._p['passage_peaks_topic'],
                                 self._on_exact_peaks, topics.LATCHED_QOS)
        if self._viaduct is not None:
            self._create_span_interfaces()
        self.create_timer(self._p['diagnostic_period_s'], self._on_diagnostic_period)
        # wall time: windows are still judged when a simulated clock stops (its source died)
        self.create_timer(self._p['check_period_s'], self._on_check,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        limits = self._monitor.limits
        settings = self._monitor.settings
        self.get_logger().info(
            f'{self._p["track_form"]} track, limits {limits.acceleration_limit_m_per_s2:g}'
            f' m/s^2 and {1e3 * limits.displacement_limit_m:.2f} mm (span '
            f'{self._p["span_m"]:g} m'
            + (f' from {self._p["scenario_file"]}' if self._p['scenario_file'] else '')
            + '); low-pass '
            + (f'at {settings.cutoff_hz:.1f} Hz' if self._p['lowpass'] else 'off'))

    @property
    def level(self):
        """Return the level published on /diagnostics."""
        return self._monitor.level

    def _create_span_interfaces(self) -> None:
        """Span k's streams and peaks (/bridge/span_<k>/...), every span's verdict topic."""
        n = self._viaduct.n_spans
        name = contract.span_topic_name
        for k in range(2, n + 1):
            self.create_subscription(Imu, name(self._p['acceleration_topic'], k),
                                     partial(self._on_span_acceleration, k),
                                     topics.STREAM_RECEIVE_QOS)
            self.create_subscription(PointStamped, name(self._p['displacement_topic'], k),
                                     partial(self._on_span_displacement, k),
                                     topics.STREAM_RECEIVE_QOS)
            self.create_subscription(DiagnosticArray, name(self._p['passage_peaks_topic'], k),
                                     partial(self._on_span_peaks, k), topics.LATCHED_QOS)
        self._span_verdict_pubs = tuple(
            self.create_publisher(DiagnosticArray, name(self._p['verdict_topic'], k,
                                                        keep_first=False), topics.LATCHED_QOS)
            for k in range(1, n + 1))
        for k, monitor in enumerate(self._viaduct.monitors, start=1):
            limits = monitor.limits
            s = monitor.settings
            self.get_logger().info(
                f'span {k} of {n}: {s.span_m:g} m, its passage watched from '
                f'{s.span_start_m:g} m over {s.window_length_m or s.span_m:g} m, limits '
                f'{limits.acceleration_limit_m_per_s2:g} m/s^2 and '
                f'{1e3 * limits.displacement_limit_m:.2f} mm')

    # ---------------------------------------------------------------------------- parameters

    def _declare_parameters(self) -> None:
        d = declare
        p = self._p
        p['acceleration_topic'] = d(self, 'acceleration_topic', topics.ACCELERATION.name,
                                    'Acceleration stream (sensor_msgs/Imu, z up) [topic]',
                                    read_only=True)
        p['displacement_topic'] = d(self, 'displacement_topic', topics.DISPLACEMENT.name,
                                    'Displacement stream (geometry_msgs/PointStamped, z up) '
                                    '[topic]', read_only=True)
        p['passage_topic'] = d(self, 'passage_topic', topics.PASSAGE.name,
                               'Passage descriptions [topic]', read_only=True)
        p['axle_events_topic'] = d(self, 'axle_events_topic', '',
                                   'Axle events counted per passage, the evidence a stream '
                                   f'verdict needs, e.g. {topics.AXLE_EVENTS.name}; required '
                                   'when use_exact_peaks is false [topic]', read_only=True)
        p['passage_peaks_topic'] = d(self, 'passage_peaks_topic', topics.PASSAGE_PEAKS.name,
                                     'Exact per-passage peaks [topic]', read_only=True)
        p['verdict_topic'] = d(self, 'verdict_topic', topics.VERDICT.name,
                               'Per-passage verdicts (latched) [topic]', read_only=True)
        p['scenario_file'] = d(self, 'scenario_file', '',
                               'Scenario YAML whose bridge sets span_m, first_frequency_hz and '
                               'third_frequency_hz (a viaduct: one monitor per span); empty to '
                               'use those parameters [path]',
                               read_only=True)
        self._declare_deck()
        p['track_form'] = d(self, 'track_form', 'ballasted',
                            f'Track form, one of {", ".join(TRACK_FORMS)} [-]',
                            constraints=f'one of {", ".join(TRACK_FORMS)}')
        p['acceleration_limit_m_per_s2'] = d(
            self, 'acceleration_limit_m_per_s2', 0.0,
            'Peak deck acceleration limit, 0 for the EN 1990 A2.4.4.2.1(4)P value of the '
            'track form (3.5 ballasted, 5 direct fastening) [m/s^2]', value_range=(0.0, 100.0))
        p['displacement_limit_m'] = d(
            self, 'displacement_limit_m', 0.0,
            'Peak mid-span displacement limit, 0 for span_m / 600 [m]', value_range=(0.0, 10.0))
        p['warn_fraction'] = d(self, 'warn_fraction', 0.8,
                               'WARN when the utilisation reaches this fraction of a limit [-]',
                               value_range=(0.01, 0.99))
        p['clear_fraction'] = d(self, 'clear_fraction', 0.9,
                                'A level clears below this fraction of its trigger [-]',
                                value_range=(0.01, 1.0))
        p['hold_time_s'] = d(self, 'hold_time_s', 1.0,
                             'Minimum time below the clear level before a level drops [s]',
                             value_range=(0.0, 3600.0))
        p['stale_timeout_s'] = d(self, 'stale_timeout_s', 2.0,
                                 'STALE after this long without an admitted sample on a '
                                 'stream [s]', value_range=(0.01, 3600.0))
        p['future_bound_s'] = d(self, 'future_bound_s', 2.0,
                                'Samples stamped more than this ahead of the clock are '
                                'refused [s]',
                                value_range=(FUTURE_STAMP_S.low, FUTURE_STAMP_S.high))
        p['diagnostic_period_s'] = d(self, 'diagnostic_period_s', 1.0,
                                     'Period of /diagnostics without level change [s]',
                                     value_range=(0.05, 60.0), read_only=True)
        p['check_period_s'] = d(self, 'check_period_s', 0.05,
                                'How often staleness and passage windows are checked [s]',
                                value_range=(0.005, 10.0), read_only=True)
        p['lowpass'] = d(self, 'lowpass', False,
                         'Low-pass the acceleration at max(30 Hz, 1.5 n0, n3) first [bool]')
        p['lowpass_order'] = d(self, 'lowpass_order', 4, 'Butterworth order of the low-pass [-]',
                               value_range=(1, 10), read_only=True)
        p['use_exact_peaks'] = d(self, 'use_exact_peaks', True,
                                 'Verdicts from /bridge/passage_peaks (false: from the streams '
                                 'and axle_events_topic) [bool]')
        p['peaks_wait_s'] = d(self, 'peaks_wait_s', 10.0,
                              'Wall time after a passage window ends to wait for its exact '
                              'peaks before the verdict is incomplete (longer than the '
                              "simulator's max_axle_wait_s can be) [s]",
                              value_range=(MIN_PEAKS_WAIT_S, 600.0))
        p['max_gap_periods'] = d(self, 'max_gap_periods', 3.0,
                                 'A stream verdict is incomplete when its window has a gap '
                                 'between samples longer than this many sample periods [-]',
                                 value_range=(1.0, 1.0e6))
        p['max_open_windows'] = d(self, 'max_open_windows', 32,
                                  'Passages watched at once; a new one sheds the oldest with '
                                  'an incomplete verdict [-]', value_range=(1, 10000),
                                  read_only=True)

    def _declare_deck(self) -> None:
        """span_m, n0, n3: the parameters, or the scenario's bridge (shown as the parameters)."""
        scenario = self._p['scenario_file']
        if not scenario:
            for name, default, description, unit, value_range in DECK:
                self._p[name] = declare(self, name, default, f'{description} [{unit}]',
                                        value_range=value_range, read_only=True)
            return
        self._scenario = load_scenario(resolve_config_file(scenario))
        first = span_decks(self._scenario)[0]           # span 1's (a deck's: its first span)
        used = {'span_m': first.span_m, 'first_frequency_hz': first.first_frequency_hz,
                'third_frequency_hz': first.third_frequency_hz}
        for name, _, description, unit, (low, high) in DECK:
            # the scenario's value whatever a parameters file says, so that the parameter
            # (ros2 param get, the recorder's provenance) is the value in use
            descriptor = ParameterDescriptor(
                name=name, description=f'{description}, from the bridge of scenario_file '
                f'[{unit}]', read_only=True,
                floating_point_range=[FloatingPointRange(from_value=low, to_value=high,
                                                         step=0.0)])
            self._p[name] = self.declare_parameter(name, float(used[name]), descriptor,
                                                   ignore_override=True).value

    def _on_set_parameters(self, parameters: list[Parameter]):
        new = dict(self._p)
        for p in parameters:
            if p.type_ == Parameter.Type.DOUBLE and not math.isfinite(p.value):
                return reject(f'{p.name} must be finite, got {p.value!r}')
            new[p.name] = p.value
        if 'track_form' in new and new['track_form'] not in TRACK_FORMS:
            return reject(f'track_form must be one of {TRACK_FORMS}, got {new["track_form"]!r}')
        if not new.get('use_exact_peaks', True) and not new.get('axle_events_topic'):
            return reject('use_exact_peaks false needs axle_events_topic (the evidence that '
                          "the whole train crossed), got ''")
        if not hasattr(self, '_monitor'):
            return accept()
        try:
            settings = settings_of(new)
        except ValueError as error:
            return reject(str(error))
        changed = [p.name for p in parameters if p.name in LIVE]
        self._p.update(new)
        if self._viaduct is not None:
            self._viaduct.configure(settings)
        else:
            self._monitor.configure(settings)
        if changed:
            limits = settings.limits
            self.get_logger().info(
                f'parameters changed ({", ".join(changed)}): limits '
                f'{limits.acceleration_limit_m_per_s2:g} m/s^2, '
                f'{1e3 * limits.displacement_limit_m:.2f} mm')
        return accept()

    # -------------------------------------------------------------------------------- input

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_span_acceleration(self, index: int, msg: Imu) -> None:
        sample_ns, value = layouts.read_acceleration(msg)
        before = self._states()
        reason = self._viaduct.on_acceleration(index, sample_ns, value, self._now_ns())
        if reason is not None:
            self.get_logger().warning(f'span {index}: {reason}', throttle_duration_sec=1.0)
        self._after_input(before)

    def _on_span_displacement(self, index: int, msg: PointStamped) -> None:
        sample_ns, value = layouts.read_displacement(msg)
        before = self._states()
        reason = self._viaduct.on_displacement(index, sample_ns, value, self._now_ns())
        if reason is not None:
            self.get_logger().warning(f'span {index}: {reason}', throttle_duration_sec=1.0)
        self._after_input(before)

    def _on_span_peaks(self, index: int, msg: DiagnosticArray) -> None:
        monitor = self._viaduct.monitors[index - 1]
        try:
            peaks = layouts.read_peaks(msg)
        except ValueError as error:
            monitor.rejected_peaks += 1
            self.get_logger().warning(f'span {index}: passage peaks rejected: {error}')
            return
        before = self._states()
        self._publish_judged(self._viaduct.on_exact_peaks(index, peaks, self._now_ns()))
        self._after_input(before)

    def _on_acceleration(self, msg: Imu) -> None:
        sample_ns, value = layouts.read_acceleration(msg)
        before = self._states()
        reason = self._monitor.on_acceleration(sample_ns, value, self._now_ns())
        if reason is not None:
            self.get_logger().warning(reason, throttle_duration_sec=1.0)
        self._after_input(before)

    def _on_displacement(self, msg: PointStamped) -> None:
        sample_ns, value = layouts.read_displacement(msg)
        before = self._states()
        reason = self._monitor.on_displacement(sample_ns, value, self._now_ns())
        if reason is not None:
            self.get_logger().warning(reason, throttle_duration_sec=1.0)
        self._after_input(before)

    def _monitors(self) -> tuple:
        return (self._monitor,) if self._viaduct is None else self._viaduct.monitors

    def _states(self) -> tuple:
        """Return each span's (level, status changes): what _after_input compares with."""
        return tuple((m.level, m.status_changes) for m in self._monitors())

    def _after_input(self, before) -> None:
        # every span's notices and level changes, published at once (not only span 1's)
        monitors = self._monitors()
        changed = False
        for k, (monitor, (level, changes)) in enumerate(zip(monitors, before), start=1):
            span = f'span {k}: ' if len(monitors) > 1 else ''
            for notice in monitor.notices:
                self.get_logger().info(span + notice)
            monitor.notices.clear()
            if monitor.status_changes != changes:
                now = monitor.level
                change = f'level {level.name} -> {now.name}' if now != level else f'{now.name}'
                self.get_logger().info(f'{span}{change}: {monitor.message}')
                changed = True
        if changed:
            self._publish_status()

    # ------------------------------------------------------------------------------ periodic

    def _on_check(self) -> None:
        before = self._states()
        if self._viaduct is not None:
            self._publish_judged(self._viaduct.check(self._now_ns()))
        else:
            self._publish_verdicts(self._monitor.check(self._now_ns()))
        self._after_input(before)

    def _on_diagnostic_period(self) -> None:
        self._publish_status()
        self._monitor.reset_report()
        if self._viaduct is None:
            self._warn_of_unjudged_spans()

    def _warn_of_unjudged_spans(self) -> None:
        """Warn (once) when a viaduct's span 2 is published but only one deck is judged."""
        span_2 = contract.span_topic_name(self._p['passage_peaks_topic'], 2)
        if self.count_publishers(span_2) > 0:
            self.get_logger().warning(
                f'{span_2} is published (a viaduct) but this monitor judges one deck (span 1): '
                f"its verdicts leave the other spans out; give it the viaduct's scenario_file",
                once=True)

    def _publish_status(self) -> None:
        now_ns = self._now_ns()
        monitors = (self._monitor,) if self._viaduct is None else self._viaduct.monitors
        reports = [StatusReport(STATUS_NAME if k == 1 else f'{STATUS_NAME} (span {k})',
                                m.level, m.message, m.status_values(now_ns),
                                contract.span_frame(k))
                   for k, m in enumerate(monitors, start=1)]
        self._diag_pub.publish(conv.status_msg(reports, now_ns))

    # ----------------------------------------------------------------------------- passages

    def _on_passage(self, msg: JointState) -> None:
        before = self._states()
        refused = self._monitor.admit_description_size(len(msg.name))
        if refused is not None:
            self.get_logger().warning(refused)
            return
        try:
            description = layouts.read_passage(msg)
        except ValueError as error:
            self._monitor.reject_passage()
            self.get_logger().warning(f'passage description rejected: {error}')
            return
        try:
            if self._viaduct is not None:
                self._publish_judged(self._viaduct.on_passage(description, self._now_ns()))
                verdicts = []
            else:
                verdicts = self._monitor.on_passage(description, self._now_ns())
        except admission.Rejection as error:
            self.get_logger().warning(f'passage description rejected: {error}')
            return
        self._publish_verdicts(verdicts)
        self._after_input(before)

    def _on_axle_event(self, msg: JointState) -> None:
        try:
            events = layouts.read_axle_events(msg)
        except ValueError as error:
            self._monitor.reject_axle_event()
            self.get_logger().warning(f'axle event not counted: {error}',
                                      throttle_duration_sec=1.0)
            return
        target = self._monitor if self._viaduct is None else self._viaduct
        for event in events:
            reason = target.on_axle_event(event)
            if reason is not None:
                self.get_logger().warning(reason, throttle_duration_sec=1.0)

    def _on_exact_peaks(self, msg: DiagnosticArray) -> None:
        before = self._states()
        try:
            peaks = layouts.read_peaks(msg)
        except ValueError as error:
            self._monitor.rejected_peaks += 1
            self.get_logger().warning(f'passage peaks rejected: {error}')
            return
        if self._viaduct is not None:
            self._publish_judged(self._viaduct.on_exact_peaks(1, peaks, self._now_ns()))
        else:
            self._publish_verdicts(self._monitor.on_exact_peaks(peaks, self._now_ns()))
        self._after_input(before)

    def _publish_judged(self, judged: Judged) -> None:
        """Publish a viaduct's span verdicts on their topics, its passage verdicts on ours."""
        for index, report in judged.spans:
            self._span_verdict_pubs[index - 1].publish(
                conv.verdict_msg(report, contract.span_frame(index)))
            v = report.verdict
            self.get_logger().info(
                f'span {index} verdict {v.outcome}: {v.train} at {v.speed_kmh:.1f} km/h, '
                f'{v.peak_acceleration_m_per_s2:.3f} m/s^2, '
                f'{1e3 * v.peak_displacement_m:.2f} mm'
                + (f'; {v.incomplete_reason}' if not v.complete else ''))
        for index, report in judged.passages:
            self._publish_verdicts([report], f' (span {index} of {self._viaduct.n_spans} '
                                             f'governs)', contract.span_frame(index))

    def _publish_verdicts(self, reports: list[VerdictReport], governing: str = '',
                          hardware_id: str = contract.MIDSPAN_FRAME) -> None:
        for report in reports:
            verdict = report.verdict
            self._verdict_pub.publish(conv.verdict_msg(report, hardware_id))
            text = (f'verdict {verdict.outcome}{governing}: {verdict.train} at '
                    f'{verdict.speed_kmh:.1f} km/h, peak acceleration '
                    f'{verdict.peak_acceleration_m_per_s2:.3f} m/s^2 (limit '
                    f'{verdict.acceleration_limit_m_per_s2:g}), peak displacement '
                    f'{1e3 * verdict.peak_displacement_m:.2f} mm (limit '
                    f'{1e3 * verdict.displacement_limit_m:.2f}) ({verdict.peak_source})')
            if not verdict.complete:
                text += f'; {verdict.incomplete_reason}'
            # one call site per level: rclpy refuses a call site whose severity changes
            level = verdict_log_level(verdict)
            if level == LoggingSeverity.ERROR:
                if not verdict.complete:
                    text += ' (a limit is exceeded on the data seen)'
                self.get_logger().error(text)
            elif level == LoggingSeverity.WARN:
                self.get_logger().warning(text)
            else:
                self.get_logger().info(text)
        if reports:
            self._publish_status()          # the outcome counts and the last verdict


def verdict_log_level(verdict) -> LoggingSeverity:
    """
    ERROR for a limit exceeded, WARN for an incomplete verdict, INFO for a pass.

    An incomplete verdict whose peaks as seen already exceed a limit is an ERROR too: the
    missing data can only raise the peaks, so the limit is exceeded whatever it held.

    """
    if not verdict.within_limits:
        return LoggingSeverity.ERROR
    return LoggingSeverity.INFO if verdict.complete else LoggingSeverity.WARN


def main(args=None) -> None:
    """Console script ``compliance_monitor``."""
    from .params import exit_with, run_node

    exit_with(run_node(lambda: ComplianceMonitor(), NODE_NAME, args))


if __name__ == '__main__':
    main()

__all__ = ['ComplianceMonitor', 'main', 'verdict_log_level']
