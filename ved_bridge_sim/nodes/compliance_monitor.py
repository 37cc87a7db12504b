"""
Compliance monitor: watches a mid-span acceleration and displacement stream against EN 1990.

The checks are ``physics.compliance`` (limits, low-pass, hysteresis, verdicts); this node
wires them to topics. It works on the simulator's streams or on a real deck sensor of the same
types (topic names are parameters).

- ``/diagnostics``: OK / WARN / ERROR from the hysteresis state machine on the utilisation
  max(|a| / a_lim, |w| / w_lim), STALE when no sample arrived for ``stale_timeout_s``;
  published on every level change and every ``diagnostic_period_s``.
- ``/compliance/verdict`` (latched): one verdict per passage described on ``/train/passage``.
  The peaks are the exact ones of ``/bridge/passage_peaks`` for that passage (same first-axle
  stamp) when they arrive in time (``use_exact_peaks``), else the peaks of the (optionally
  low-passed) streams inside the passage window, from the first axle's entry to the last
  axle's exit plus two first-mode periods. ``Peak source`` says which.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Optional

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState

from ..physics import compliance
from ..physics.compliance import Level
from ..physics.eurocode import TRACK_FORMS
from ..physics.scenario import load_scenario
from . import conversions as conv
from . import topics
from .params import accept, declare, reject, resolve_config_file

NODE_NAME = 'compliance_monitor'
STATUS_NAME = 'compliance_monitor: deck compliance'
EXACT_PEAKS_MEMORY = 64
LIVE = ('track_form', 'acceleration_limit_m_per_s2', 'displacement_limit_m', 'warn_fraction',
        'clear_fraction', 'hold_time_s', 'stale_timeout_s', 'lowpass', 'use_exact_peaks',
        'peaks_wait_s')


@dataclass
class _Window:
    """One passage being watched."""

    passage: conv.PassageDescription
    end_ns: int
    acceleration: compliance.PeakTracker = field(default_factory=compliance.PeakTracker)
    displacement: compliance.PeakTracker = field(default_factory=compliance.PeakTracker)


class ComplianceMonitor(Node):
    """EN 1990 A2 deck checks on live streams, with diagnostics and per-passage verdicts."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._p: dict = {}
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._declare_parameters()
        self._bridge_from_parameters()
        self._limits = self._make_limits(self._p)
        self._hysteresis = compliance.HysteresisLevel(
            self._p['warn_fraction'], self._p['clear_fraction'], self._p['hold_time_s'])
        self.level = Level.STALE
        self._message = 'no data yet'
        self._filter: Optional[compliance.LowPassFilter] = None
        self._last_acc_ns: Optional[int] = None
        self._last_rx_ns: Optional[int] = None
        self._last_stamp_ns = {'acceleration': -1, 'displacement': -1}
        self._ratio_a = 0.0
        self._ratio_w = 0.0
        self._report_acc = compliance.PeakTracker()
        self._report_disp = compliance.PeakTracker()
        self.samples_received = 0
        self.verdicts_published = 0
        self._windows: list[_Window] = []
        self._exact: dict[int, conv.PassagePeaksReport] = {}

        self._verdict_pub = self.create_publisher(DiagnosticArray, self._p['verdict_topic'],
                                                  topics.LATCHED_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS.name,
                                               topics.DIAGNOSTICS_QOS)
        self.create_subscription(Imu, self._p['acceleration_topic'], self._on_acceleration,
                                 topics.STREAM_QOS)
        self.create_subscription(PointStamped, self._p['displacement_topic'],
                                 self._on_displacement, topics.STREAM_QOS)
        self.create_subscription(JointState, self._p['passage_topic'], self._on_passage,
                                 topics.LATCHED_QOS)
        self.create_subscription(DiagnosticArray, self._p['passage_peaks_topic'],
                                 self._on_exact_peaks, topics.LATCHED_QOS)
        self.create_timer(self._p['diagnostic_period_s'], self._on_diagnostic_period)
        self.create_timer(self._p['check_period_s'], self._on_check)
        self.get_logger().info(
            f'{self._p["track_form"]} track, limits {self._limits.acceleration_limit_m_per_s2:g}'
            f' m/s^2 and {1e3 * self._limits.displacement_limit_m:.2f} mm (span '
            f'{self._span_m:g} m); low-pass '
            + (f'at {self._cutoff_hz:.1f} Hz' if self._p['lowpass'] else 'off'))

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
        p['passage_peaks_topic'] = d(self, 'passage_peaks_topic', topics.PASSAGE_PEAKS.name,
                                     'Exact per-passage peaks [topic]', read_only=True)
        p['verdict_topic'] = d(self, 'verdict_topic', topics.VERDICT.name,
                               'Per-passage verdicts (latched) [topic]', read_only=True)
        p['scenario_file'] = d(self, 'scenario_file', '',
                               'Scenario YAML whose bridge sets span_m, first_frequency_hz and '
                               'third_frequency_hz; empty to use those parameters [path]',
                               read_only=True)
        p['span_m'] = d(self, 'span_m', 30.0, 'Span of the deck (for L/600) [m]',
                        value_range=(0.5, 1000.0), read_only=True)
        p['first_frequency_hz'] = d(self, 'first_frequency_hz', 3.183,
                                    'First natural frequency n0 [Hz]',
                                    value_range=(0.01, 1000.0), read_only=True)
        p['third_frequency_hz'] = d(self, 'third_frequency_hz', 28.65,
                                    'Third natural frequency n3 [Hz]',
                                    value_range=(0.01, 10000.0), read_only=True)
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
                                 'STALE after this long without a sample [s]',
                                 value_range=(0.01, 3600.0))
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
                                 'Verdicts from /bridge/passage_peaks when available [bool]')
        p['peaks_wait_s'] = d(self, 'peaks_wait_s', 1.0,
                              'After a passage window ends, how long to wait for its exact '
                              'peaks before judging the streams [s]', value_range=(0.0, 600.0))

    def _bridge_from_parameters(self) -> None:
        if self._p['scenario_file']:
            bridge = load_scenario(resolve_config_file(self._p['scenario_file'])).bridge
            self._span_m = bridge.span_m
            self._n0_hz = bridge.natural_frequency_hz(1)
            self._n3_hz = bridge.natural_frequency_hz(3)
        else:
            self._span_m = self._p['span_m']
            self._n0_hz = self._p['first_frequency_hz']
            self._n3_hz = self._p['third_frequency_hz']
        self._cutoff_hz = compliance.lowpass_cutoff_hz(self._n0_hz, self._n3_hz)
        self._tail_ns = conv.s_to_ns(2.0 / self._n0_hz)

    def _make_limits(self, values: dict) -> compliance.ComplianceLimits:
        return compliance.deck_limits(values['track_form'], self._span_m,
                                      values['acceleration_limit_m_per_s2'],
                                      values['displacement_limit_m'])

    def _on_set_parameters(self, parameters: list[Parameter]):
        new = dict(self._p)
        for p in parameters:
            if p.type_ == Parameter.Type.DOUBLE and not math.isfinite(p.value):
                return reject(f'{p.name} must be finite, got {p.value!r}')
            new[p.name] = p.value
        if 'track_form' in new and new['track_form'] not in TRACK_FORMS:
            return reject(f'track_form must be one of {TRACK_FORMS}, got {new["track_form"]!r}')
        try:
            if all(k in new for k in ('warn_fraction', 'clear_fraction', 'hold_time_s')):
                compliance.check_hysteresis(new['warn_fraction'], new['clear_fraction'],
                                            new['hold_time_s'])
        except ValueError as error:
            return reject(str(error))
        if not hasattr(self, '_limits'):
            return accept()
        try:
            limits = self._make_limits(new)
        except ValueError as error:
            return reject(str(error))
        changed = [p.name for p in parameters if p.name in LIVE]
        self._p.update(new)
        self._limits = limits
        self._hysteresis.configure(new['warn_fraction'], new['clear_fraction'],
                                   new['hold_time_s'])
        if 'lowpass' in changed:
            self._filter = None
        if changed:
            self.get_logger().info(
                f'parameters changed ({", ".join(changed)}): limits '
                f'{limits.acceleration_limit_m_per_s2:g} m/s^2, '
                f'{1e3 * limits.displacement_limit_m:.2f} mm')
        return accept()

    # -------------------------------------------------------------------------------- input

    def _received(self) -> None:
        self.samples_received += 1
        self._last_rx_ns = self.get_clock().now().nanoseconds

    def _filtered(self, sample_ns: int, value: float) -> float:
        if not self._p['lowpass']:
            return value
        previous = self._last_acc_ns
        self._last_acc_ns = sample_ns
        if previous is None or sample_ns <= previous:
            if previous is not None and self._filter is not None:
                self._filter.reset()
            return value if self._filter is None else float(self._filter(value)[0])
        rate = conv.NS_PER_S / (sample_ns - previous)
        if self._filter is None or abs(rate / self._filter.sample_rate_hz - 1.0) > 0.05:
            try:
                self._filter = compliance.LowPassFilter(self._cutoff_hz, rate,
                                                        self._p['lowpass_order'])
                self.get_logger().info(f'low-pass at {self._cutoff_hz:.1f} Hz for samples at '
                                       f'{rate:.1f} Hz')
            except ValueError as error:
                self.get_logger().warning(f'low-pass not applied: {error}',
                                          throttle_duration_sec=10.0)
                return value
        return float(self._filter(value)[0])

    def _on_acceleration(self, msg: Imu) -> None:
        sample_ns, value = conv.acceleration_from_msg(msg)
        value = self._filtered(sample_ns, value)
        self._received()
        self._last_stamp_ns['acceleration'] = max(self._last_stamp_ns['acceleration'], sample_ns)
        self._ratio_a = abs(value) / self._limits.acceleration_limit_m_per_s2
        self._report_acc.update(value, conv.ns_to_s(sample_ns))
        for window in self._windows:
            if window.passage.first_entry_ns <= sample_ns <= window.end_ns:
                window.acceleration.update(value, conv.ns_to_s(sample_ns))
        self._update_level(sample_ns)

    def _on_displacement(self, msg: PointStamped) -> None:
        sample_ns, value = conv.displacement_from_msg(msg)
        self._received()
        self._last_stamp_ns['displacement'] = max(self._last_stamp_ns['displacement'], sample_ns)
        self._ratio_w = abs(value) / self._limits.displacement_limit_m
        self._report_disp.update(value, conv.ns_to_s(sample_ns))
        for window in self._windows:
            if window.passage.first_entry_ns <= sample_ns <= window.end_ns:
                window.displacement.update(value, conv.ns_to_s(sample_ns))
        self._update_level(sample_ns)

    def _update_level(self, sample_ns: int) -> None:
        if self.level == Level.STALE:
            self._hysteresis.reset()
        ratio = max(self._ratio_a, self._ratio_w)
        level = self._hysteresis.update(ratio, conv.ns_to_s(sample_ns))
        if level != self.level:
            self._set_level(level, f'utilisation {100 * ratio:.1f} % of the governing limit')

    def _set_level(self, level: Level, message: str) -> None:
        self.get_logger().info(f'level {self.level.name} -> {level.name}: {message}')
        self.level = level
        self._message = message
        self._publish_status()

    # ------------------------------------------------------------------------------ periodic

    def _on_check(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if self.level != Level.STALE:
            age = None if self._last_rx_ns is None else (now_ns - self._last_rx_ns) / 1e9
            if age is None or age > self._p['stale_timeout_s'] or age < 0.0:
                self._set_level(Level.STALE, f'no sample for {self._p["stale_timeout_s"]:g} s')
        wait_ns = conv.s_to_ns(self._p['peaks_wait_s'])
        streams_done = min(self._last_stamp_ns.values())
        for window in list(self._windows):
            # judge from the streams only once both have delivered past the window (samples
            # lag the clock) or have gone stale; the exact peaks may still come meanwhile
            if now_ns >= window.end_ns + wait_ns and (
                    streams_done >= window.end_ns or self.level == Level.STALE):
                self._close_window(window, None)

    def _on_diagnostic_period(self) -> None:
        self._publish_status()
        self._report_acc = compliance.PeakTracker()
        self._report_disp = compliance.PeakTracker()

    def _publish_status(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        age = ('nan' if self._last_rx_ns is None
               else conv.number((now_ns - self._last_rx_ns) / conv.NS_PER_S))
        limits = self._limits
        values = (
            ('Peak acceleration since last report (m/s^2)', conv.number(self._report_acc.peak)),
            ('Peak displacement since last report (m)', conv.number(self._report_disp.peak)),
            ('Acceleration limit (m/s^2)', conv.number(limits.acceleration_limit_m_per_s2)),
            ('Displacement limit (m)', conv.number(limits.displacement_limit_m)),
            ('Utilisation (% of limit)',
             conv.number(100.0 * max(self._ratio_a, self._ratio_w))),
            ('Warn fraction (-)', conv.number(self._p['warn_fraction'])),
            ('Track form', self._p['track_form']),
            ('Low-pass cutoff (Hz)',
             conv.number(self._cutoff_hz) if self._p['lowpass'] else 'off'),
            ('Time since last sample (s)', age),
            ('Samples received', str(self.samples_received)),
            ('Verdicts', str(self.verdicts_published)),
        )
        report = conv.StatusReport(STATUS_NAME, self.level, self._message, values)
        self._diag_pub.publish(conv.status_msg([report], now_ns))

    # ----------------------------------------------------------------------------- passages

    def _on_passage(self, msg: JointState) -> None:
        try:
            passage = conv.passage_from_msg(msg)
        except ValueError as error:
            self.get_logger().warning(f'passage description ignored: {error}')
            return
        if any(w.passage.first_entry_ns == passage.first_entry_ns for w in self._windows):
            return
        duration_s = (passage.train.length_m + self._span_m) / passage.speed_m_per_s
        window = _Window(passage, passage.first_entry_ns + conv.s_to_ns(duration_s)
                         + self._tail_ns)
        self._windows.append(window)
        exact = self._exact.get(passage.first_entry_ns)
        if exact is not None and self._p['use_exact_peaks']:
            self._close_window(window, exact)

    def _on_exact_peaks(self, msg: DiagnosticArray) -> None:
        try:
            report = conv.passage_peaks_from_msg(msg)
        except ValueError as error:
            self.get_logger().warning(f'passage peaks ignored: {error}')
            return
        self._exact[report.first_entry_ns] = report
        while len(self._exact) > EXACT_PEAKS_MEMORY:
            self._exact.pop(next(iter(self._exact)))
        if not self._p['use_exact_peaks']:
            return
        for window in list(self._windows):
            if window.passage.first_entry_ns == report.first_entry_ns:
                self._close_window(window, report)

    def _close_window(self, window: _Window, exact: Optional[conv.PassagePeaksReport]) -> None:
        self._windows.remove(window)
        passage = window.passage
        if exact is None and self._p['use_exact_peaks']:
            exact = self._exact.get(passage.first_entry_ns)
        if exact is not None:
            p = exact.peaks
            verdict = compliance.passage_verdict(
                passage.train.name, passage.speed_kmh, p.peak_acceleration_m_per_s2,
                p.time_of_peak_acceleration_s, p.peak_displacement_m, self._limits, 'exact')
        elif window.acceleration.count and window.displacement.count:
            verdict = compliance.passage_verdict(
                passage.train.name, passage.speed_kmh, window.acceleration.peak,
                window.acceleration.time_s, window.displacement.peak, self._limits,
                'stream (low-passed)' if self._p['lowpass'] else 'stream')
        else:
            self.get_logger().warning(
                f'no samples and no exact peaks for the passage of {passage.train.name} at '
                f'{conv.ns_to_s(passage.first_entry_ns):.3f} s: no verdict')
            return
        self._verdict_pub.publish(conv.verdict_msg(verdict, passage.first_entry_ns))
        self.verdicts_published += 1
        self.get_logger().info(
            f'verdict {"pass" if verdict.passed else "fail"}: {verdict.train} at '
            f'{verdict.speed_kmh:.1f} km/h, peak acceleration '
            f'{verdict.peak_acceleration_m_per_s2:.3f} m/s^2 (limit '
            f'{verdict.acceleration_limit_m_per_s2:g}), peak displacement '
            f'{1e3 * verdict.peak_displacement_m:.2f} mm ({verdict.peak_source})')


def main(args=None) -> None:
    """Console script ``compliance_monitor``."""
    from .params import exit_with, run_node

    exit_with(run_node(lambda: ComplianceMonitor(), NODE_NAME, args))


if __name__ == '__main__':
    main()

__all__ = ['ComplianceMonitor', 'main']
