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
The twin node's optional displacement input.

PointStamped samples beside the Imu samples cross a real rclpy graph; the passage status carries
the displacement residual and peaks, equal to the offline twin's on the same samples.
"""

import math

from geometry_msgs.msg import PointStamped
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import TimeReference

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.contract import (ACCELEROMETER_FRAME, DISPLACEMENT_SENSOR_FRAME,
                                     MEASURED_DISPLACEMENT, s_to_ns, TWIN_PASSAGE,
                                     WHEEL_DETECTORS)
from ved_bridge_sim.contract import layouts
from ved_bridge_sim.nodes import conversions as conv
from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.probe import spin_until
from ved_bridge_sim.nodes.twin_node import PASSAGE_STATUS_NAME, TwinNode
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS, emulate_campaign, SensorModel
from ved_bridge_sim.twin.twin import split_passages, Twin, TwinSettings


def _round_ns(values):
    return np.round(np.asarray(values) * 1e9) / 1e9


def test_displacement_conversion_round_trip():
    msg = conv.displacement_msg(s_to_ns(12.5), 0.0042, DISPLACEMENT_SENSOR_FRAME)
    assert msg.point.z == -0.0042                 # z up on the wire, positive down inside
    assert layouts.read_displacement(msg) == (12_500_000_000, 0.0042)


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_twin_node_reads_the_displacement_topic(context):
    scenario = load_scenario(resolve_config_file('bridge_2_veds.yaml'))
    passages = emulate_campaign(scenario, [hslm_a('A8')], [300 / 3.6], [0.8],
                                SensorModel(200.0, 0.01, displacement_noise_rms_m=2e-5),
                                seed=4)
    executor = SingleThreadedExecutor(context=context)
    twin = TwinNode(context=context, parameter_overrides=[
        Parameter('scenario_file', value='bridge_2_veds.yaml'),
        Parameter('displacement_topic', value=MEASURED_DISPLACEMENT.name)])
    feeder = Node('feeder', context=context)
    acc_pub = feeder.create_publisher(topics.MEASURED_ACCELERATION.msg_type,
                                      topics.MEASURED_ACCELERATION.name,
                                      topics.STREAM_QOS)
    disp_pub = feeder.create_publisher(PointStamped, MEASURED_DISPLACEMENT.name,
                                       topics.STREAM_QOS)
    pulse_pub = feeder.create_publisher(TimeReference, WHEEL_DETECTORS.name,
                                        topics.STREAM_QOS)
    received = []
    feeder.create_subscription(
        topics.DIAGNOSTICS.msg_type, TWIN_PASSAGE.name,
        lambda m: received.extend(s for s in m.status if s.name == PASSAGE_STATUS_NAME),
        topics.LATCHED_QOS)
    for node in (twin, feeder):
        executor.add_node(node)
    p = passages[0]
    try:
        assert spin_until(executor, lambda: all(
            pub.get_subscription_count() > 0 for pub in (acc_pub, disp_pub, pulse_pub)), 10.0)
        events = [(t, 'acc', a) for t, a in zip(_round_ns(p.time_s), p.acceleration_m_per_s2)]
        events += [(t, 'disp', x) for t, x in zip(_round_ns(p.displacement_time_s),
                                                  p.displacement_m)]
        for d, times in zip(DEFAULT_DETECTORS, p.pulses_s):
            events += [(t, d.name, 0.0) for t in _round_ns(times)]
        events.sort(key=lambda e: e[0])
        for t, source, value in events:
            if source == 'acc':
                acc_pub.publish(conv.acceleration_msg(s_to_ns(t), value, ACCELEROMETER_FRAME))
            elif source == 'disp':
                disp_pub.publish(conv.displacement_msg(s_to_ns(t), value,
                                                       DISPLACEMENT_SENSOR_FRAME))
            else:
                pulse_pub.publish(conv.pulse_msg(source, s_to_ns(t), 0))
            executor.spin_once(timeout_sec=0.01)
        # the samples after the tail: the passage is ready once the samples pass exit + tail
        assert spin_until(executor, lambda: len(received) >= 1, 60.0)
    finally:
        twin.destroy_node()
        feeder.destroy_node()
    live = {kv.key: kv.value for kv in received[0].values}
    offline = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    data = split_passages(tuple(_round_ns(x) for x in p.pulses_s), _round_ns(p.time_s),
                          p.acceleration_m_per_s2,
                          displacement_time_s=_round_ns(p.displacement_time_s),
                          displacement_m=p.displacement_m)[0]
    check = offline.process(data).displacement
    assert check is not None and check.n_samples > 100
    measured_peak = float(live['Measured peak displacement (m)'])
    # the largest |sample| that crossed the graph, and the offline twin's check
    assert measured_peak == pytest.approx(np.abs(p.displacement_m).max(), rel=1e-9)
    assert measured_peak == pytest.approx(check.measured_peak_m, rel=1e-9)
    assert float(live['Predicted peak displacement (m)']) == pytest.approx(
        check.predicted_peak_m, rel=1e-6)
    # the live passage ends at exit + tail, the offline one at the end of the record: the
    # same residual over slightly different samples (noise 2e-5 m, 20 % of the area lost)
    assert float(live['Displacement residual RMS (m)']) == pytest.approx(
        check.residual_rms_m, rel=0.05)
    assert 1.5e-5 < float(live['Displacement residual RMS (m)']) < 3e-5
    assert float(live['Displacement limit L/600 (m)']) == pytest.approx(
        scenario.bridge.span_m / 600.0)
    assert math.isfinite(float(live['Total damping ratio (-)']))


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
def test_sensor_emulator_publishes_the_displacement_the_twin_reads(context):
    from ved_bridge_sim.nodes.sensor_emulator import DISPLACEMENT_EVENT, SensorEmulator

    executor = SingleThreadedExecutor(context=context)
    twin = TwinNode(context=context, parameter_overrides=[
        Parameter('scenario_file', value='bridge_2_veds.yaml'),
        Parameter('displacement_topic', value=MEASURED_DISPLACEMENT.name)])
    emulator = SensorEmulator(context=context, parameter_overrides=[
        Parameter('scenario_file', value='bridge_2_veds.yaml'),
        Parameter('trains', value=['HSLM-A8']), Parameter('speeds_kmh', value=[300.0]),
        Parameter('shear_area_factors', value=[1.0]),
        Parameter('noise_rms_m_per_s2', value=0.01),
        Parameter('publish_displacement', value=True),
        Parameter('displacement_noise_rms_m', value=1e-5),
        Parameter('real_time_factor', value=5.0), Parameter('seed', value=3)])
    for node in (twin, emulator):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: len(twin.results) >= 1, 120.0), (
            emulator.published, len(emulator.events), twin.assembler.rejected)
    finally:
        emulator.destroy_node()
        twin.destroy_node()
    displacements = [e for e in emulator.events if e[1] is DISPLACEMENT_EVENT]
    assert displacements and not twin.assembler.rejected
    check = twin.results[0].displacement
    assert check is not None and check.n_samples > 100
    # the truth is the design (area 100 %): the residual is the sensor's noise
    assert check.residual_rms_m == pytest.approx(1e-5, rel=0.2)
    assert check.measured_peak_m == pytest.approx(
        max(abs(e[2]) for e in displacements), rel=1e-9)
