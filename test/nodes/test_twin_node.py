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
The twin node in one process with a private context.

Emulated measurements (Imu, and TimeReference pulses) cross a real rclpy graph; the results are
compared with the truth and with the offline twin on the same data.
"""

import math

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import TimeReference

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.contract import ACCELEROMETER_FRAME, s_to_ns, TWIN_PASSAGE, WHEEL_DETECTORS
from ved_bridge_sim.nodes import conversions as conv
from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.probe import spin_until
from ved_bridge_sim.nodes.twin_node import PASSAGE_STATUS_NAME, STATUS_NAME, TwinNode
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS, emulate_campaign, SensorModel
from ved_bridge_sim.twin.twin import split_passages, Twin, TwinSettings

pytestmark = [pytest.mark.processes, pytest.mark.slow]


def _round_ns(values):
    return np.round(np.asarray(values) * 1e9) / 1e9


def _after_passage(statuses, count):
    """Return the first health status after ``count`` passages, else None."""
    return next((s for s in statuses if any(kv.key == 'Passages processed'
                                            and kv.value == str(count) for kv in s.values)),
                None)


@pytest.mark.ros
def test_twin_node_identifies_passages_from_messages(context):
    scenario = load_scenario(resolve_config_file('bridge_2_veds.yaml'))
    passages = emulate_campaign(scenario, [hslm_a('A8'), hslm_a('A4')],
                                [300 / 3.6, 280 / 3.6], [1.0, 0.7],
                                SensorModel(200.0, 0.01), seed=3, gap_s=5.0)
    executor = SingleThreadedExecutor(context=context)
    twin = TwinNode(context=context, parameter_overrides=[
        Parameter('scenario_file', value='bridge_2_veds.yaml'),
        Parameter('acceleration_topic', value='/measured/acceleration')])
    feeder = Node('feeder', context=context)
    acc_pub = feeder.create_publisher(topics.ACCELERATION.msg_type, '/measured/acceleration',
                                      topics.STREAM_QOS)
    pulse_pub = feeder.create_publisher(TimeReference, WHEEL_DETECTORS.name,
                                        topics.STREAM_QOS)
    received = {'passage': [], 'health': []}
    feeder.create_subscription(
        topics.DIAGNOSTICS.msg_type, TWIN_PASSAGE.name,
        lambda m: received['passage'].extend(s for s in m.status
                                             if s.name == PASSAGE_STATUS_NAME),
        topics.LATCHED_QOS)
    feeder.create_subscription(
        topics.DIAGNOSTICS.msg_type, '/diagnostics',
        lambda m: received['health'].extend(s for s in m.status if s.name == STATUS_NAME),
        topics.DIAGNOSTICS_QOS)
    for node in (twin, feeder):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: acc_pub.get_subscription_count() > 0
                          and pulse_pub.get_subscription_count() > 0, 10.0)
        # one time-ordered stream of samples and pulses, as a DAQ delivers them
        events = []
        for p in passages:
            events += [(t, 'acc', a) for t, a in zip(_round_ns(p.time_s),
                                                     p.acceleration_m_per_s2)]
            for d, times in zip(DEFAULT_DETECTORS, p.pulses_s):
                events += [(t, d.name, 0.0) for t in _round_ns(times)]
        events.sort(key=lambda e: e[0])
        # each message handled before the next is sent: the two topics stay in step, as two
        # real-time streams do (fed at many times real time, one topic's queue would run
        # ahead of the other's by more than quiet_s)
        for t, source, value in events:
            if source == 'acc':
                acc_pub.publish(conv.acceleration_msg(s_to_ns(t), value, ACCELEROMETER_FRAME))
            else:
                pulse_pub.publish(conv.pulse_msg(source, s_to_ns(t), 0))
            executor.spin_once(timeout_sec=0.01)
        # the health status comes after each passage and every second (STALE before any)
        assert spin_until(executor, lambda: len(received['passage']) >= 2
                          and _after_passage(received['health'], 2), 60.0), received
    finally:
        twin.destroy_node()
        feeder.destroy_node()
    values = [{kv.key: kv.value for kv in s.values} for s in received['passage']]
    # offline: the same data through the library twin
    offline = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    rows = []
    for p in passages:
        data = split_passages(tuple(_round_ns(x) for x in p.pulses_s), _round_ns(p.time_s),
                              p.acceleration_m_per_s2)[0]
        rows.append(offline.process(data))
    for live, off, truth in zip(values, rows, passages):
        assert live['Train'] == truth.train.name and live['Fit status'] == 'identified'
        n0, sigma = float(live['First frequency (Hz)']), float(live['First frequency sigma (Hz)'])
        xi, xi_sigma = (float(live['Total damping ratio (-)']),
                        float(live['Total damping ratio sigma (-)']))
        assert abs(n0 - truth.first_frequency_hz) < 4 * sigma
        assert abs(xi - truth.total_damping_ratio) < 4 * xi_sigma
        # the live twin and the offline twin: the same fit of the same samples
        assert n0 == pytest.approx(off.fit.first_frequency_hz, rel=1e-6)
        assert xi == pytest.approx(off.fit.total_damping_ratio, rel=1e-6)
        # the model check and the informativeness line, as the offline twin says them
        assert live['Model check'] == ('passed' if off.assessment.model.passed else 'failed')
        for reason in off.assessment.reasons:
            assert reason in live['Reasons']
    last = _after_passage(received['health'], 2)
    health = {kv.key: kv.value for kv in last.values}
    assert math.isfinite(float(health['Total damping ratio (-)']))
    assert 'at the identified damping' in health['Predicted compliance']
    # the same filter over the same passages as the offline twin
    levels = {'OK': b'\x00', 'WARN': b'\x01', 'ERROR': b'\x02', 'STALE': b'\x03'}
    final = offline.health.state()
    assert last.level == levels[final.level]
    assert float(health['Total damping ratio (-)']) == pytest.approx(
        final.total_damping_ratio, rel=1e-6)
    assert float(health['Added damping loss (-)']) == pytest.approx(
        final.added_damping_loss, rel=1e-5, abs=1e-7)


def test_bad_parameter_stops_the_executable_with_one_line():
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, '-m', 'ved_bridge_sim.nodes.twin_node', '--ros-args', '-p',
         'acceleration_axis:=w'], capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    lines = [line for line in result.stderr.splitlines() if 'cannot start' in line]
    assert len(lines) == 1 and "acceleration_axis must be one of ('x', 'y', 'z')" in lines[0]


@pytest.mark.ros
def test_sensor_emulator_drives_the_twin(context):
    from ved_bridge_sim.nodes.sensor_emulator import SensorEmulator

    executor = SingleThreadedExecutor(context=context)
    twin = TwinNode(context=context, parameter_overrides=[
        Parameter('scenario_file', value='bridge_2_veds.yaml')])
    emulator = SensorEmulator(context=context, parameter_overrides=[
        Parameter('scenario_file', value='bridge_2_veds.yaml'),
        Parameter('trains', value=['HSLM-A8', 'HSLM-A4']),
        Parameter('speeds_kmh', value=[300.0, 280.0]),
        Parameter('shear_area_factors', value=[1.0, 0.7]),
        Parameter('noise_rms_m_per_s2', value=0.01),
        Parameter('clock_offset_s', value=0.02),
        Parameter('real_time_factor', value=5.0), Parameter('seed', value=7)])
    for node in (twin, emulator):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: len(twin.results) >= 2, 120.0), (
            emulator.published, len(emulator.events), twin.assembler.rejected)
        # between passages the worker computes the grid nodes around the new estimate
        assert spin_until(executor, lambda: twin.prefetched_nodes >= 1, 60.0)
    finally:
        emulator.destroy_node()
        twin.destroy_node()
    assert twin.failed_jobs == 0
    assert emulator.done
    assert not twin.assembler.rejected and twin.assembler.dropped_samples == 0
    for result, (train, n0, xi) in zip(twin.results, emulator.truth):
        assert result.train.matched == train
        assert abs(result.fit.first_frequency_hz - n0) < 4 * result.fit.first_frequency_sigma_hz
        assert abs(result.fit.total_damping_ratio - xi) < 4 * result.fit.total_damping_sigma
        # the 20 ms clock offset, measured from the messages
        assert result.prediction.timing_offset_s == pytest.approx(0.02, abs=3e-3)
