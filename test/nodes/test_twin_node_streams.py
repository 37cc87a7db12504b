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
The twin node on bad streams, over a real rclpy graph in one process.

The messages come in bursts (a loaded machine), one sample is stamped 2^31 - 1 s, and one
passage has 30 % of its samples NaN.

Independent values: the emulated campaign (its trains and counts), and the offline twin on
the same samples for the passages that are whole.
"""

import math

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import TimeReference

from ved_bridge_sim import contract as c
from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.contract import ACCELEROMETER_FRAME, s_to_ns, TWIN_PASSAGE, WHEEL_DETECTORS
from ved_bridge_sim.nodes import conversions as conv
from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.probe import spin_until
from ved_bridge_sim.nodes.twin_node import PASSAGE_STATUS_NAME, STATUS_NAME, TwinNode
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS, emulate_campaign, SensorModel

pytestmark = pytest.mark.ros

BURST = 300         # messages published between two turns of the executor


def _values(status):
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.processes
@pytest.mark.slow
def test_bursts_an_absurd_stamp_and_nan_samples(context):
    scenario = load_scenario(resolve_config_file('bridge_2_veds.yaml'))
    passages = emulate_campaign(scenario, [hslm_a('A8'), hslm_a('A4'), hslm_a('A2')],
                                [300 / 3.6, 280 / 3.6, 260 / 3.6], [1.0, 0.95, 0.95],
                                SensorModel(200.0, 0.01), seed=3, gap_s=5.0)
    rng = np.random.default_rng(5)
    events = []
    for k, p in enumerate(passages):
        times = np.round(p.time_s * 1e9) / 1e9
        values = np.array(p.acceleration_m_per_s2)
        if k == 1:
            values[rng.random(values.size) < 0.3] = np.nan     # passage 2: 30 % NaN
        events += [(t, 'acc', a) for t, a in zip(times, values)]
        for d, pulse_times in zip(DEFAULT_DETECTORS, p.pulses_s):
            events += [(t, d.name, 0.0) for t in np.round(pulse_times * 1e9) / 1e9]
    events.sort(key=lambda e: e[0])
    # one sample stamped 2^31 - 1 s between passages 1 and 2
    between = next(i for i, e in enumerate(events) if e[0] > passages[0].time_s[-1])
    events.insert(between, (2.0 ** 31 - 1, 'acc', 0.5))
    executor = SingleThreadedExecutor(context=context)
    twin = TwinNode(context=context, parameter_overrides=[
        Parameter('scenario_file', value='bridge_2_veds.yaml')])
    feeder = Node('feeder', context=context)
    acc_pub = feeder.create_publisher(topics.ACCELERATION.msg_type,
                                      topics.MEASURED_ACCELERATION.name, topics.STREAM_QOS)
    pulse_pub = feeder.create_publisher(TimeReference, WHEEL_DETECTORS.name,
                                        topics.STREAM_QOS)
    received = {'passage': [], 'health': []}
    feeder.create_subscription(
        topics.DIAGNOSTICS.msg_type, TWIN_PASSAGE.name,
        lambda m: received['passage'].extend(s for s in m.status
                                             if s.name == PASSAGE_STATUS_NAME),
        topics.rclpy_profile(c.QosProfile(depth=100, durability='transient_local')))
    feeder.create_subscription(
        topics.DIAGNOSTICS.msg_type, '/diagnostics',
        lambda m: received['health'].extend(s for s in m.status if s.name == STATUS_NAME),
        topics.DIAGNOSTICS_QOS)
    for node in (twin, feeder):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: acc_pub.get_subscription_count() > 0
                          and pulse_pub.get_subscription_count() > 0, 10.0)
        # in bursts: the executor then finds both queues full, as on a loaded machine
        for start in range(0, len(events), BURST):
            for t, source, value in events[start:start + BURST]:
                if source == 'acc':
                    acc_pub.publish(conv.acceleration_msg(s_to_ns(t), value, ACCELEROMETER_FRAME))
                else:
                    pulse_pub.publish(conv.pulse_msg(source, s_to_ns(t), 0))
            for _ in range(30):     # (the queues, 1000 deep, are not overrun)
                executor.spin_once(timeout_sec=0.01)
        assert spin_until(executor, lambda: len(twin.results) >= 3
                          and len(received['passage']) >= 3, 120.0), (
            len(twin.results), dict(twin.assembler.rejected))
        spin_until(executor, lambda: False, 1.0)       # anything more would come now
    finally:
        twin.destroy_node()
        feeder.destroy_node()
    statuses = received['passage']
    values = [_values(s) for s in statuses]
    # the bursts neither split nor merged a passage: three trains, three passages
    assert [v['Train'] for v in values] == ['HSLM-A8', 'HSLM-A4', 'HSLM-A2'], values
    assert len(twin.results) == 3
    # passages 1 and 3 whole and identified; passage 2 incomplete, named, not fitted
    assert [s.level for s in statuses] == [b'\x00', b'\x01', b'\x00']
    assert twin.assembler.late_pulses == 0
    sent_pulses = sum(x.size for p in passages for x in p.pulses_s)
    assert twin.pulses_received == sent_pulses
    assert twin.samples_received == sum(1 for e in events if e[1] == 'acc')
    # the absurd stamp refused and counted; the stream not blinded by it
    assert twin.assembler.rejected['sample stamp far ahead of the stream'] == 1
    assert twin.assembler.samples_rejected == 1 + sum(
        1 for e in events if e[1] == 'acc' and math.isnan(e[2]))
    assert values[0]['Complete'] == values[2]['Complete'] == 'true'
    assert values[1]['Complete'] == 'false'
    assert 'too few valid samples: ' in values[1]['Incomplete reason'], values[1]
    assert 'too few valid samples' in values[1]['Reasons']
    assert int(values[1]['Rejected samples']) > 0.25 * passages[1].time_s.size
    assert values[1]['Fit status'] == 'not identified'
    for v, truth in zip([values[0], values[2]], [passages[0], passages[2]]):
        xi, sigma = float(v['Total damping ratio (-)']), float(v['Total damping ratio sigma (-)'])
        assert abs(xi - truth.total_damping_ratio) < 4 * sigma
    # the health did not move on passage 2
    first, second = twin.results[0].health, twin.results[1].health
    assert second.total_damping_ratio == first.total_damping_ratio
    assert second.total_damping_sigma == first.total_damping_sigma
    assert second.first_frequency_hz == first.first_frequency_hz
    # and moved on passage 3 (accepted: 5 % of the area lost is within 4 sigma)
    third = twin.results[2].health
    assert third.accepted and math.isfinite(third.total_damping_ratio)
    assert third.total_damping_ratio != first.total_damping_ratio


def test_the_emulator_holds_its_data_clock_back_after_a_stall(context, monkeypatch):
    # before: after a stall the emulator published everything that fell due meanwhile, up to
    # max_per_tick (200) messages a 10 ms tick, into the twin's 1000-deep queues
    from ved_bridge_sim.nodes import sensor_emulator

    emulator = sensor_emulator.SensorEmulator(context=context, parameter_overrides=[
        Parameter('scenario_file', value='bridge_2_veds.yaml'),
        Parameter('trains', value=['HSLM-A8']), Parameter('speeds_kmh', value=[300.0]),
        Parameter('shear_area_factors', value=[1.0]),
        Parameter('real_time_factor', value=8.0)])
    try:
        wall = [1000.0]
        monkeypatch.setattr(sensor_emulator.time, 'monotonic', lambda: wall[0])
        emulator._on_tick()                     # the data clock starts
        first = emulator.events[0][0]
        wall[0] += 2.0                          # the emulator stalled 2 s (16 s of data)
        emulator._on_tick()
        assert emulator.published < 200
        sent = emulator.events[emulator.published - 1][0]
        # at most one catch-up step of data went out, the rest of the stall held back
        assert sent - first <= sensor_emulator.CATCH_UP_S * 8.0 + 1e-9   # (rounding)
        assert emulator.held_back_s == pytest.approx(
            (2.0 - sensor_emulator.CATCH_UP_S) * 8.0, rel=1e-9)
        wall[0] += 0.01                         # then at the real-time factor again
        emulator._on_tick()
        assert emulator.events[emulator.published - 1][0] <= first + (
            sensor_emulator.CATCH_UP_S + 0.01) * 8.0 + 1e-9
    finally:
        emulator.destroy_node()
