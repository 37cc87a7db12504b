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
Monitor verdicts on the paper's cases, through the whole graph in one process on sim time.

Bridge 1 under HSLM-A8 at 286.5 km/h and bridge 2 under HSLM-A2 at the i = 4 resonance (n0 D / 4
= 218.9 km/h) fail without VEDs and pass with the paper-calibrated VEDs.
"""

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from ved_bridge_sim.nodes.bridge_simulator import BridgeSimulator
from ved_bridge_sim.nodes.compliance_monitor import ComplianceMonitor
from ved_bridge_sim.nodes.probe import GraphProbe, spin_until
from ved_bridge_sim.nodes.train_publisher import TrainPublisher
from ved_bridge_sim.physics.bridge import bridge_preset
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.physics.units import kmh_to_m_per_s

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# bridge 2 at v_4 = n0 D / 4, D = 19 m for HSLM-A2 (EN 1991-2 6.4.4)
V4_BRIDGE_2_KMH = bridge_preset('paper_bridge_2').natural_frequency_hz(1) * 19.0 / 4 * 3.6
CASES = [('paper_bridge_1', 'bridge_1', 'HSLM-A8', 286.5),
         ('paper_bridge_2', 'bridge_2', 'HSLM-A2', V4_BRIDGE_2_KMH)]


def run(scenario_file, train, speed_kmh, rate_hz=100.0, rtf=10.0, **monitor):
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes = []

    def add(factory, **params):
        node = factory(context=context,
                       parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        nodes.append(node)
        executor.add_node(node)
        return node

    try:
        add(ComplianceMonitor, scenario_file=scenario_file, use_sim_time=True, **monitor)
        add(BridgeSimulator, scenario_file=scenario_file, use_sim_time=True,
            output_rate_hz=rate_hz, latency_budget_s=0.02 * rtf)
        probe = add(GraphProbe, streams=False)
        add(TrainPublisher, train=train, speed_kmh=speed_kmh, passages=1, start_delay_s=0.2,
            publish_clock=True, real_time_factor=rtf, min_subscribers=2)
        assert spin_until(executor, lambda: probe.verdicts, 60.0)
        return probe
    finally:
        for node in nodes:
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('bridge, config, train, speed_kmh', CASES)
@pytest.mark.parametrize('with_dampers', [False, True], ids=['no_veds', 'veds'])
def test_paper_cases_fail_without_and_pass_with_veds(bridge, config, train, speed_kmh,
                                                     with_dampers):
    scenario_file = f'{config}_veds.yaml' if with_dampers else f'{config}.yaml'
    probe = run(scenario_file, train, speed_kmh)
    report, = probe.verdicts
    verdict, first_ns = report.verdict, report.first_entry_ns
    system = paper_scenario(bridge, with_dampers, 'paper').modal_system()
    exact = passage_peaks(system, hslm_a(train), kmh_to_m_per_s(speed_kmh))
    assert verdict.passed == with_dampers
    assert verdict.train == train and verdict.speed_kmh == pytest.approx(speed_kmh, rel=1e-12)
    assert verdict.peak_source == 'exact'
    # axle instants are rounded to the ns: peaks agree to ~1e-9
    assert verdict.peak_acceleration_m_per_s2 == pytest.approx(
        exact.peak_acceleration_m_per_s2, rel=1e-6)
    assert verdict.peak_displacement_m == pytest.approx(exact.peak_displacement_m, rel=1e-6)
    assert verdict.time_of_peak_acceleration_s == pytest.approx(
        first_ns / 1e9 + exact.time_of_peak_acceleration_s, abs=1e-6)
    assert verdict.acceleration_limit_m_per_s2 == 3.5        # ballasted, EN 1990 A2
    span = system.bridge.span_m
    assert verdict.displacement_limit_m == pytest.approx(span / 600.0, rel=1e-12)
    assert verdict.acceleration_margin_m_per_s2 == pytest.approx(
        3.5 - exact.peak_acceleration_m_per_s2, rel=1e-5)
    assert probe.passages[0].first_entry_ns == first_ns


def test_stream_verdict_agrees_with_the_exact_one():
    # without the exact peaks the monitor judges the 400 Hz stream: within 0.5 %
    probe = run('bridge_1.yaml', 'HSLM-A8', 286.5, rate_hz=400.0, rtf=2.0,
                use_exact_peaks=False, lowpass=True,
                axle_events_topic='/train/axle_events')
    verdict, = (r.verdict for r in probe.verdicts)
    system = paper_scenario('paper_bridge_1', False).modal_system()
    exact = passage_peaks(system, hslm_a('A8'), kmh_to_m_per_s(286.5))
    assert verdict.peak_source == 'stream (low-passed)' and not verdict.passed
    assert verdict.peak_acceleration_m_per_s2 == pytest.approx(
        exact.peak_acceleration_m_per_s2, rel=0.01)
    assert verdict.peak_displacement_m == pytest.approx(exact.peak_displacement_m, rel=0.005)
