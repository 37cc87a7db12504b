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
``sensor_emulator``.

measured-like accelerometer and wheel-detector streams (wires ved_bridge_sim.twin.emulator).

At start it emulates a campaign (:func:`~ved_bridge_sim.twin.emulator.emulate_campaign`):
one passage per entry of ``trains`` / ``speeds_kmh`` / ``shear_area_factors`` over the
ground truth (``scenario_file`` with its damper area scaled), with the sensor model of the
parameters, seeded. A timer then publishes every sample (``sensor_msgs/Imu``; with
``publish_displacement`` the displacement as ``geometry_msgs/PointStamped`` too) and pulse
(``sensor_msgs/TimeReference``) whose data time is due, ``real_time_factor`` times as fast as
the data clock, in time order; its stamps are the sensors' clocks (data time), not ROS time.
Each tick publishes at most ``max_per_tick`` messages (bounded work per callback), and the data
clock never runs more than ``CATCH_UP_S`` of wall time ahead of the previous tick: after a stall
of the emulator (a loaded machine) the data clock is held back instead of bursting what fell
due meanwhile into the subscribers' queues (the total held back is in the status). With
``wait_for_nodes`` (``node`` or ``node:/topic`` as the train publisher's) the data clock
starts only once those nodes have subscribed, so no sample is published into an unready
graph. A status on ``/diagnostics`` (1 Hz) counts what was published.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu, TimeReference

from . import conversions as conv
from . import topics
from .params import declare, resolve_config_file

from .. import contract as c
from ..contract import layouts, s_to_ns
from ..live.readiness import missing, parse_wait_for
from ..physics.plausibility import REAL_TIME_FACTOR, SPEED_KMH
from ..physics.scenario import load_scenario
from ..physics.trains import get_train
from ..twin.emulator import DEFAULT_DETECTORS, emulate_campaign, SensorModel

NODE_NAME = c.EMULATOR_NODE
TICK_S = 0.01               # the publishing timer's period [s]
CATCH_UP_S = 0.05           # wall time the data clock may advance in one tick at most [s]
HELD_BACK_KEY = 'Data clock held back (s)'
DISPLACEMENT_EVENT = ('displacement',)     # an event tag no detector name can equal


class SensorEmulator(Node):
    """Publishes an emulated campaign as measured streams."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        p = {
            'scenario_file': declare(self, 'scenario_file', 'bridge_1_veds.yaml',
                                     'Ground-truth scenario before the damper change [path]',
                                     read_only=True),
            'trains': declare(self, 'trains', ['HSLM-A8', 'HSLM-A3'],
                              'Train of each passage (HSLM-A name or train file) [-]',
                              read_only=True),
            'speeds_kmh': declare(self, 'speeds_kmh', [250.0, 300.0],
                                  'Speed of each passage [km/h]', read_only=True),
            'shear_area_factors': declare(self, 'shear_area_factors', [1.0, 0.7],
                                          'Remaining damper shear area of each passage [-]',
                                          read_only=True),
            'sample_rate_hz': declare(self, 'sample_rate_hz', 200.0, 'DAQ rate [Hz]',
                                      value_range=(10.0, 2000.0), read_only=True),
            'noise_rms_m_per_s2': declare(self, 'noise_rms_m_per_s2', 0.02,
                                          'Accelerometer noise [m/s^2 RMS]',
                                          value_range=(0.0, 1.0), read_only=True),
            'sample_jitter_s': declare(self, 'sample_jitter_s', 0.0,
                                       'RMS of the true sampling instant about its stamp [s]',
                                       value_range=(0.0, 0.01), read_only=True),
            'dropout_fraction': declare(self, 'dropout_fraction', 0.0,
                                        'Fraction of samples lost, in bursts of 5 [-]',
                                        value_range=(0.0, 0.5), read_only=True),
            'missed_pulse_probability': declare(
                self, 'missed_pulse_probability', 0.0,
                'Probability that a detector misses one axle of a passage [-]',
                value_range=(0.0, 0.99), read_only=True),
            'bounce_probability': declare(
                self, 'bounce_probability', 0.0,
                'Probability of a contact bounce (a second pulse 1 ms later) [-]',
                value_range=(0.0, 0.99), read_only=True),
            'clock_offset_s': declare(self, 'clock_offset_s', 0.0,
                                      'Accelerometer minus detector clock [s]',
                                      value_range=(-10.0, 10.0), read_only=True),
            'seed': declare(self, 'seed', 0, 'Random seed [-]', value_range=(0, 2 ** 31 - 1),
                            read_only=True),
            'real_time_factor': declare(
                self, 'real_time_factor', 1.0, 'Data seconds per wall-clock second [-]',
                value_range=(REAL_TIME_FACTOR.low, REAL_TIME_FACTOR.high), read_only=True),
            'acceleration_topic': declare(self, 'acceleration_topic',
                                          topics.MEASURED_ACCELERATION.name,
                                          'Measured acceleration topic [-]', read_only=True),
            'publish_displacement': declare(
                self, 'publish_displacement', False,
                f'Also publish the mid-span displacement (PointStamped on '
                f'{c.MEASURED_DISPLACEMENT.name}) [-]', read_only=True),
            'displacement_noise_rms_m': declare(
                self, 'displacement_noise_rms_m', 2.0e-5,
                'Displacement sensor noise, with publish_displacement [m RMS]',
                value_range=(0.0, 0.01), read_only=True),
            'max_per_tick': declare(self, 'max_per_tick', 200,
                                    'Messages published per timer tick at most [-]',
                                    value_range=(1, 100000), read_only=True),
            'gap_s': declare(self, 'gap_s', 30.0,
                             "Time from the end of one passage's samples to the next "
                             "passage's first pulse [s]", value_range=(1.0, 3600.0),
                             read_only=True),
            'wait_for_nodes': declare(self, 'wait_for_nodes', [''],
                                      'Nodes (node or node:/topic) that must subscribe before '
                                      'the data clock starts [-]', read_only=True),
        }
        n = len(p['trains'])
        if not (n == len(p['speeds_kmh']) == len(p['shear_area_factors'])) or n == 0:
            raise ValueError(f'trains ({n}), speeds_kmh ({len(p["speeds_kmh"])}) and '
                             f'shear_area_factors ({len(p["shear_area_factors"])}) need one '
                             'entry a passage, at least one')
        for v in p['speeds_kmh']:
            SPEED_KMH.check(v, 'speeds_kmh')
        topics.check_topic_name(p['acceleration_topic'], 'acceleration_topic')
        scenario = load_scenario(resolve_config_file(p['scenario_file']))
        trains = [get_train(resolve_config_file(t) if t.lower().endswith(('.yaml', '.csv'))
                            else t) for t in p['trains']]
        passages = emulate_campaign(
            scenario, trains, [v / 3.6 for v in p['speeds_kmh']], p['shear_area_factors'],
            SensorModel(p['sample_rate_hz'], p['noise_rms_m_per_s2'],
                        sample_jitter_s=p['sample_jitter_s'], clock_offset_s=p['clock_offset_s'],
                        dropout_fraction=p['dropout_fraction'],
                        missed_pulse_probability=p['missed_pulse_probability'],
                        bounce_probability=p['bounce_probability'],
                        displacement_noise_rms_m=(p['displacement_noise_rms_m']
                                                  if p['publish_displacement'] else None)),
            p['seed'], gap_s=p['gap_s'])
        events = []
        for passage in passages:
            events += [(float(t), '', float(a)) for t, a in
                       zip(passage.time_s, passage.acceleration_m_per_s2)]
            events += [(float(t), DISPLACEMENT_EVENT, float(x)) for t, x in
                       zip(passage.displacement_time_s, passage.displacement_m)]
            for d, times in zip(DEFAULT_DETECTORS, passage.pulses_s):
                events += [(float(t), d.name, 0.0) for t in times]
        events.sort(key=lambda e: e[0])
        self.events = events
        self.truth = [(x.train.name, x.first_frequency_hz, x.total_damping_ratio)
                      for x in passages]
        self.published = 0
        self._rtf = p['real_time_factor']
        self._max = p['max_per_tick']
        self.samples_published = 0
        self.pulses_published = 0
        self._start_wall = None
        self._start_data = events[0][0]
        self._due_s = events[0][0]          # data time published up to [s]
        self.held_back_s = 0.0              # data time the clock was held back by stalls [s]
        self._acc_pub = self.create_publisher(Imu, p['acceleration_topic'], topics.STREAM_QOS)
        self._pulse_pub = self.create_publisher(TimeReference, topics.WHEEL_DETECTORS.name,
                                                topics.WHEEL_DETECTORS.qos)
        self._displacement_pub = (self.create_publisher(
            PointStamped, c.MEASURED_DISPLACEMENT.name, topics.STREAM_QOS)
            if p['publish_displacement'] else None)
        self._status_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS.name,
                                                 topics.DIAGNOSTICS_QOS)
        entries = [e for e in p['wait_for_nodes'] if e]
        requirements = parse_wait_for(entries, p['acceleration_topic'])
        for r in requirements:
            topics.check_topic_name(r.topic, f'wait_for_nodes entry {r.node}:{r.topic}')
        self._requirements = tuple(type(r)(r.node, self.resolve_topic_name(r.topic))
                                   for r in requirements)
        self.create_timer(TICK_S, self._on_tick)
        self.create_timer(1.0, self._on_status)
        self.get_logger().info(
            f'{n} passages, {len(events)} messages over {events[-1][0] - events[0][0]:.1f} s '
            f'of data at {self._rtf:g}x; truth: ' + ', '.join(
                f'{name} n0 {f:.4f} Hz xi_T {100 * xi:.2f} %' for name, f, xi in self.truth))

    @property
    def done(self) -> bool:
        """Every message published."""
        return self.published >= len(self.events)

    def _ready(self) -> bool:
        """Every awaited node has subscribed (and is matched to our publishers)."""
        if not self._requirements:
            return True
        subscribers = {topic: [(i.node_name, i.node_namespace)
                               for i in self.get_subscriptions_info_by_topic(topic)]
                       for topic in {r.topic for r in self._requirements}}
        if missing(self._requirements, subscribers):
            return False
        wanted = {pub: sum(r.topic == pub.topic_name for r in self._requirements)
                  for pub in (self._acc_pub, self._pulse_pub)}
        return all(pub.get_subscription_count() >= n for pub, n in wanted.items())

    def _on_status(self) -> None:
        now = self.get_clock().now().nanoseconds
        state = ('done' if self.done else 'publishing' if self._start_wall is not None
                 else 'waiting for ' + ', '.join(str(r) for r in self._requirements))
        self._status_pub.publish(conv.status_msg([layouts.status_report(
            c.EMULATOR_STATUS_NAME, 'OK', state[:300], {
                c.SAMPLES_PUBLISHED_KEY: str(self.samples_published),
                c.PULSES_PUBLISHED_KEY: str(self.pulses_published),
                c.MESSAGES_TOTAL_KEY: str(len(self.events)),
                HELD_BACK_KEY: f'{self.held_back_s:.3f}'}, 'emulator')], now))

    def _on_tick(self) -> None:
        if self._start_wall is None:
            if not self._ready():
                return
            self._start_wall = time.monotonic()
        due = self._start_data + (time.monotonic() - self._start_wall) * self._rtf
        limit = self._due_s + CATCH_UP_S * self._rtf
        if due > limit:
            self._hold_back(due - limit)
            due = limit
        self._due_s = due
        for _ in range(self._max):
            if self.done or self.events[self.published][0] > due:
                return
            t, source, value = self.events[self.published]
            if source is DISPLACEMENT_EVENT:
                self._displacement_pub.publish(conv.displacement_msg(
                    s_to_ns(t), value, c.DISPLACEMENT_SENSOR_FRAME))
            elif source:
                self._pulse_pub.publish(conv.pulse_msg(source, s_to_ns(t),
                                                       self.get_clock().now().nanoseconds))
                self.pulses_published += 1
            else:
                self._acc_pub.publish(conv.acceleration_msg(s_to_ns(t), value,
                                                            c.ACCELEROMETER_FRAME))
                self.samples_published += 1
            self.published += 1
        if not self.done and self.events[self.published][0] <= due:
            # max_per_tick reached: the clock waits at what went out
            self._hold_back(due - self.events[self.published - 1][0])
            self._due_s = self.events[self.published - 1][0]

    def _hold_back(self, data_s: float) -> None:
        """Hold the data clock back by ``data_s`` [s] (a stall: nothing bursts after it)."""
        self.held_back_s += data_s
        self._start_wall += data_s / self._rtf


def main(args=None) -> None:
    """Console script ``sensor_emulator``."""
    from .params import exit_with, run_node

    exit_with(run_node(lambda: SensorEmulator(), NODE_NAME, args))


if __name__ == '__main__':
    main()


__all__ = ['SensorEmulator', 'main']
