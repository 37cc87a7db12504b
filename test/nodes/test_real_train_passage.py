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
A real train by name through the live graph, on a track that spreads its loads.

The published streams and exact peaks equal the offline library's for the received axles.
"""

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.nodes.bridge_simulator import BridgeSimulator
from ved_bridge_sim.nodes.probe import GraphProbe, spin_until
from ved_bridge_sim.nodes.train_publisher import TrainPublisher
from ved_bridge_sim.physics.scenario import load_scenario, paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks, time_history
from ved_bridge_sim.physics.trains import get_train, Train

RATE_HZ = 400.0
BUDGET_S = 0.3
SPEED_KMH = 250.0
SCENARIO = 'bridge_2_veds_ballasted.yaml'


def overrides(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


def test_ballasted_scenario_file_is_bridge_2_with_a_track():
    scenario = load_scenario(resolve_config_file(SCENARIO))
    paper = paper_scenario('paper_bridge_2', True, 'paper')
    assert scenario.track.kind == 'sleepers_ballast'
    assert scenario.track.patch_length_m == pytest.approx(0.2)
    assert scenario.modal_system().eigen()[0] == pytest.approx(paper.modal_system().eigen()[0],
                                                               rel=1e-12)


@pytest.mark.ros
@pytest.mark.slow
def test_ave_s103_on_a_ballasted_track_is_exact_in_the_graph():
    scenario = load_scenario(resolve_config_file(SCENARIO))
    system = scenario.modal_system()
    n_axles = get_train('AVE_S103').n_axles
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes = []
    try:
        simulator = BridgeSimulator(context=context, parameter_overrides=overrides(
            scenario_file=SCENARIO, output_rate_hz=RATE_HZ, latency_budget_s=BUDGET_S))
        probe = GraphProbe(context=context)
        publisher = TrainPublisher(context=context, parameter_overrides=overrides(
            train='AVE_S103', speed_kmh=SPEED_KMH, passages=1, start_delay_s=0.3,
            min_subscribers=2, real_time_factor=2.0))
        nodes = [simulator, probe, publisher]
        for node in nodes:
            executor.add_node(node)

        def complete():
            if not probe.peaks or len(probe.events) < n_axles or not probe.acceleration:
                return False
            end_ns = max(e.stamp_ns for e in probe.events) + 400_000_000
            return probe.acceleration[-1][0] > end_ns

        assert spin_until(executor, complete, 60.0)
        assert simulator.sim.rejected_events == 0
        events = sorted(probe.events, key=lambda e: e.stamp_ns)
        first_ns, speed = events[0].stamp_ns, events[0].speed_m_per_s
        axles = Train('AVE_S103', [(e.stamp_ns - first_ns) / 1e9 * speed for e in events],
                      [e.load_n for e in events])
        deck = scenario.deck_loads(axles)
        lead_s = scenario.track.reach_m / speed   # the library's t = 0: the first spread load
        stamps, acc = probe.stream('acceleration')
        window = stamps >= first_ns - 100_000_000
        times = (stamps[window] - first_ns) / 1e9 + lead_s
        reference = time_history(system, deck, speed, times_s=times)
        peak = np.max(np.abs(reference.acceleration_m_per_s2))
        assert np.max(np.abs(acc[window] - reference.acceleration_m_per_s2)) <= 1e-9 * peak
        exact = passage_peaks(system, deck, speed)
        got = probe.peaks[0]
        assert got.train == 'AVE_S103'
        assert got.peaks.peak_acceleration_m_per_s2 == pytest.approx(
            exact.peak_acceleration_m_per_s2, rel=1e-9)
        assert got.peaks.time_of_peak_acceleration_s == pytest.approx(
            first_ns / 1e9 - lead_s + exact.time_of_peak_acceleration_s, abs=1e-6)
        # the track matters here: the point-load answer differs by more than the tolerance
        point = passage_peaks(system, axles, speed).peak_acceleration_m_per_s2
        assert abs(point - exact.peak_acceleration_m_per_s2) > 1e-3 * point
    finally:
        for node in nodes:
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
