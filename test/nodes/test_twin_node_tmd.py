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
The twin node on a deck with a TMD (config/bridge_1_tmd.yaml), fed through a real rclpy graph.

Passages over a truth whose TMD is detuned (f_tmd / f_design = 0.93, twin.emulator) cross the
graph as Imu samples and TimeReference pulses; the TMD's tracked frequency ratio and level are
read back from ``/diagnostics`` and each passage's two-mode fit from ``/twin/passage``, and
checked against the truth and against the offline twin on the same data.
"""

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
from ved_bridge_sim.nodes.twin_node import (PASSAGE_STATUS_NAME, STATUS_NAME,
                                            TMD_DETUNING_KEY, TMD_FREQUENCY_RATIO_KEY,
                                            TMD_FREQUENCY_RATIO_SIGMA_KEY, TwinNode)
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS, emulate_tmd_campaign, SensorModel
from ved_bridge_sim.twin.health import TmdHealthOptions
from ved_bridge_sim.twin.twin import split_passages, Twin, TwinSettings

pytestmark = [pytest.mark.processes, pytest.mark.slow, pytest.mark.ros]

TRUE_FREQUENCY_RATIO = 0.93     # the truth's f_tmd / f_design: 7 % too soft (mass gained)
LEVELS = {'OK': b'\x00', 'WARN': b'\x01', 'ERROR': b'\x02', 'STALE': b'\x03'}


def _round_ns(values):
    return np.round(np.asarray(values) * 1e9) / 1e9


def _after_passage(statuses, count):
    """Return the first health status after ``count`` passages, else None."""
    return next((s for s in statuses if any(kv.key == 'Passages processed'
                                            and kv.value == str(count) for kv in s.values)),
                None)


def test_twin_node_tracks_a_detuned_tmd_from_messages(context):
    scenario = load_scenario(resolve_config_file('bridge_1_tmd.yaml'))
    passages = emulate_tmd_campaign(scenario, [hslm_a('A8'), hslm_a('A3')],
                                    [270 / 3.6, 250 / 3.6], [TRUE_FREQUENCY_RATIO] * 2,
                                    SensorModel(200.0, 0.02), seed=7, gap_s=5.0)
    executor = SingleThreadedExecutor(context=context)
    twin = TwinNode(context=context, parameter_overrides=[
        Parameter('scenario_file', value='bridge_1_tmd.yaml'),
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
        events = []
        for p in passages:
            events += [(t, 'acc', a) for t, a in zip(_round_ns(p.time_s),
                                                     p.acceleration_m_per_s2)]
            for d, times in zip(DEFAULT_DETECTORS, p.pulses_s):
                events += [(t, d.name, 0.0) for t in _round_ns(times)]
        events.sort(key=lambda e: e[0])
        for t, source, value in events:
            if source == 'acc':
                acc_pub.publish(conv.acceleration_msg(s_to_ns(t), value, ACCELEROMETER_FRAME))
            else:
                pulse_pub.publish(conv.pulse_msg(source, s_to_ns(t), 0))
            executor.spin_once(timeout_sec=0.01)
        assert spin_until(executor, lambda: len(received['passage']) >= 2
                          and _after_passage(received['health'], 2), 120.0), (
            len(received['passage']), twin.failed_jobs, twin.assembler.rejected)
    finally:
        twin.destroy_node()
        feeder.destroy_node()
    assert twin.failed_jobs == 0
    values = [{kv.key: kv.value for kv in s.values} for s in received['passage']]
    offline = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    rows = []
    for p in passages:
        data = split_passages(tuple(_round_ns(x) for x in p.pulses_s), _round_ns(p.time_s),
                              p.acceleration_m_per_s2)[0]
        rows.append(offline.process(data))
    for live, off, truth in zip(values, rows, passages):
        assert live['Train'] == truth.train.name and live['Fit status'] == 'identified'
        assert live['Complete'] == 'true'
        # this passage's two-mode fit: the truth's ratio within 3 sigma, as the offline twin
        ratio, sigma = (float(live[TMD_FREQUENCY_RATIO_KEY]),
                        float(live[TMD_FREQUENCY_RATIO_SIGMA_KEY]))
        assert 0.0 < sigma < 0.02
        assert abs(ratio - TRUE_FREQUENCY_RATIO) < 3.0 * sigma, (ratio, sigma)
        assert ratio == pytest.approx(off.tmd.frequency_ratio, rel=1e-6)
    last = _after_passage(received['health'], 2)
    health = {kv.key: kv.value for kv in last.values}
    ratio, sigma = (float(health[TMD_FREQUENCY_RATIO_KEY]),
                    float(health[TMD_FREQUENCY_RATIO_SIGMA_KEY]))
    # the tracked detuning: the truth within 3 sigma, as the offline filter over the passages
    assert abs(ratio - TRUE_FREQUENCY_RATIO) < 3.0 * sigma, (ratio, sigma)
    final = offline.tmd_health.state()
    assert ratio == pytest.approx(final.frequency_ratio, rel=1e-6)
    assert float(health[TMD_DETUNING_KEY]) == pytest.approx(abs(ratio - 1.0), rel=1e-7)
    # 7 % detuned, the ERROR threshold 3.3 % (config/bridge_1_tmd.yaml's envelope), and the
    # estimate clear of it by more than 3 sigma: ERROR, as the offline twin says
    options = TmdHealthOptions()
    assert abs(ratio - 1.0) - 3.0 * sigma > options.error_detuning
    assert last.level == LEVELS['ERROR'] == LEVELS[final.level]
    assert 'at the identified' in health['Predicted compliance']
