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
The published time history equals the offline library's for the same passage, to 1e-9 of its peak.

On wall time and on sim time, in one process and across processes.

"The same passage" is the axles as they were emitted: their entry instants are integer ns
stamps, so the reference train is built from the received stamps (offset = (t_k - t_1) v).
Rounding the instants to the ns alone would change a 12.8 Hz response by ~1e-7 of its peak.
"""

import os
import signal
import subprocess
import sys

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from test_stop import stopped_cleanly

from ved_bridge_sim.nodes.bridge_simulator import BridgeSimulator
from ved_bridge_sim.nodes.probe import GraphProbe, spin_until
from ved_bridge_sim.nodes.train_publisher import TrainPublisher
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks, time_history
from ved_bridge_sim.physics.trains import Train

RATE_HZ = 400.0
BUDGET_S = 0.3      # generous: the machine is shared, a stalled publisher would make axles late
SPEED_KMH = 200.0
TRAIN_YAML = """name: short_train
axles:
  - {offset_m: 0.0, load_n: 170000.0}
  - {offset_m: 2.5, load_n: 170000.0}
  - {offset_m: 15.0, load_n: 190000.0}
  - {offset_m: 17.5, load_n: 190000.0}
  - {offset_m: 24.0, load_n: 120000.0}
"""


def overrides(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


def passage_complete(probe):
    """Tell whether the exact peaks arrived and both streams reached the end of that passage."""
    if not probe.peaks or not probe.acceleration or not probe.displacement:
        return False
    end_ns = max(e.stamp_ns for e in probe.events) + 400_000_000
    return min(probe.acceleration[-1][0], probe.displacement[-1][0]) > end_ns


def reference_check(probe, system):
    """Compare the received streams with time_history for the received axles."""
    events = sorted(probe.events, key=lambda e: e.stamp_ns)
    assert len(events) == 5
    first_ns = events[0].stamp_ns
    speed = events[0].speed_m_per_s
    offsets = [(e.stamp_ns - first_ns) / 1e9 * speed for e in events]
    train = Train('short_train', offsets, [e.load_n for e in events])
    stamps, acc = probe.stream('acceleration')
    d_stamps, disp = probe.stream('displacement')
    # no lost or repeated sample on either stream: a regular grid at 1 / RATE_HZ (the probe
    # may start hearing the two topics a few samples apart: compare them where both are)
    for grid in (stamps, d_stamps):
        assert np.all(np.diff(grid) == int(1e9 / RATE_HZ))
    shorter = min(stamps.size, d_stamps.size)
    stamps, in_a, in_d = np.intersect1d(stamps, d_stamps, assume_unique=True,
                                        return_indices=True)
    assert stamps.size > 0.9 * shorter
    acc, disp = acc[in_a], disp[in_d]
    window = (stamps >= first_ns - 100_000_000)
    times = (stamps[window] - first_ns) / 1e9
    assert times[-1] > (train.length_m + system.bridge.span_m) / speed
    ref = time_history(system, train, speed, times_s=times)
    peak_a = np.max(np.abs(ref.acceleration_m_per_s2))
    peak_w = np.max(np.abs(ref.displacement_m))
    assert np.max(np.abs(acc[window] - ref.acceleration_m_per_s2)) <= 1e-9 * peak_a
    assert np.max(np.abs(disp[window] - ref.displacement_m)) <= 1e-9 * peak_w
    # the exact peaks: the library's, on ROS time
    exact = passage_peaks(system, train, speed)
    got = probe.peaks[0]
    assert got.first_entry_ns == first_ns and got.train == 'short_train'
    assert got.peaks.peak_acceleration_m_per_s2 == pytest.approx(
        exact.peak_acceleration_m_per_s2, rel=1e-12)
    assert got.peaks.time_of_peak_acceleration_s == pytest.approx(
        first_ns / 1e9 + exact.time_of_peak_acceleration_s, abs=1e-6)
    assert got.peaks.peak_displacement_m == pytest.approx(exact.peak_displacement_m, rel=1e-12)
    return exact


@pytest.fixture
def train_file(tmp_path):
    path = tmp_path / 'short_train.yaml'
    path.write_text(TRAIN_YAML)
    return str(path)


def one_passage_in_one_process(train_file, scenario_file, sim_time, check):
    """Run publisher, simulator and probe on one executor, then ``check(simulator, probe)``."""
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes = []
    try:
        simulator = BridgeSimulator(context=context, parameter_overrides=overrides(
            scenario_file=scenario_file, output_rate_hz=RATE_HZ, use_sim_time=sim_time,
            latency_budget_s=BUDGET_S))
        probe = GraphProbe(context=context)
        publisher = TrainPublisher(context=context, parameter_overrides=overrides(
            train=train_file, speed_kmh=SPEED_KMH, passages=1, start_delay_s=0.3,
            min_subscribers=2, publish_clock=sim_time, real_time_factor=2.0))
        nodes = [simulator, probe, publisher]
        for node in nodes:
            executor.add_node(node)
        assert spin_until(executor, lambda: passage_complete(probe), 30.0)
        check(simulator, probe)
    finally:
        for node in nodes:
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize('sim_time', [False, True], ids=['wall_time', 'sim_time'])
def test_exact_in_one_process(train_file, sim_time):
    def check(simulator, probe):
        assert simulator.sim.late_axles == 0 and simulator.sim.rejected_events == 0
        reference_check(probe, paper_scenario('paper_bridge_2', True, 'paper').modal_system())

    one_passage_in_one_process(train_file, 'bridge_2_veds.yaml', sim_time, check)


@pytest.mark.parametrize('bridge, train, speed_kmh', [
    ('paper_bridge_1', 'A8', 286.5), ('paper_bridge_2', 'A2', 218.867)])
@pytest.mark.parametrize('with_dampers', [False, True])
def test_400_hz_samples_the_peak_within_half_a_percent(bridge, train, speed_kmh,
                                                       with_dampers):
    # 400 Hz: 12.8 Hz is sampled 31 times per period, 1 - cos(pi / 31) = 0.5 %; at the
    # default 200 Hz the stream alone may be 2 % low, hence the exact peaks topic
    from ved_bridge_sim.physics.trains import hslm_a
    from ved_bridge_sim.physics.units import kmh_to_m_per_s
    system = paper_scenario(bridge, with_dampers, 'paper').modal_system()
    speed = kmh_to_m_per_s(speed_kmh)
    exact = passage_peaks(system, hslm_a(train), speed)
    for phase in np.linspace(0.0, 1.0, 7, endpoint=False):
        times = (phase + np.arange(0, int(8.0 * RATE_HZ))) / RATE_HZ
        sampled = time_history(system, hslm_a(train), speed, times_s=times)
        assert np.max(np.abs(sampled.acceleration_m_per_s2)) >= (
            1 - 0.005) * exact.peak_acceleration_m_per_s2


def _script(name):
    return os.path.join(os.path.dirname(sys.executable), name)


@pytest.mark.ros
@pytest.mark.processes
@pytest.mark.slow
@pytest.mark.parametrize('sim_time', [False, True], ids=['wall_time', 'sim_time'])
def test_exact_across_processes(train_file, sim_time):
    env = dict(os.environ)
    flag = 'true' if sim_time else 'false'
    simulator = subprocess.Popen(
        [_script('bridge_simulator'), '--ros-args', '-p', 'scenario_file:=bridge_2_veds.yaml',
         '-p', f'output_rate_hz:={RATE_HZ}', '-p', f'use_sim_time:={flag}',
         '-p', f'latency_budget_s:={BUDGET_S}'],
        env=env, stderr=subprocess.PIPE, text=True)
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    probe = GraphProbe(context=context)
    executor.add_node(probe)
    publisher = None
    try:
        # the probe hears the simulator before any axle runs
        assert spin_until(executor, lambda: probe.acceleration or (
            sim_time and probe.count_publishers('/bridge/midspan/acceleration')), 30.0)
        publisher = subprocess.Popen(
            [_script('train_publisher'), '--ros-args', '-p', f'train:={train_file}',
             '-p', f'speed_kmh:={SPEED_KMH}', '-p', 'passages:=1', '-p', 'start_delay_s:=0.5',
             '-p', 'min_subscribers:=2', '-p', f'publish_clock:={flag}',
             '-p', 'real_time_factor:=2.0'], env=env, stderr=subprocess.PIPE, text=True)
        assert spin_until(executor, lambda: passage_complete(probe), 60.0)
        system = paper_scenario('paper_bridge_2', True, 'paper').modal_system()
        reference_check(probe, system)
    finally:
        probe.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
        processes = [p for p in (publisher, simulator) if p is not None]
        for process in processes:
            process.send_signal(signal.SIGINT)
        try:
            outputs = [p.communicate(timeout=20)[1] for p in processes]
        finally:        # never left running to be heard by a later test on this domain
            for process in processes:
                if process.poll() is None:
                    process.kill()
                    process.communicate()
    # both stopped; a clean-up stuck in Fast DDS ends by itself (test_stop)
    assert stopped_cleanly(publisher.returncode, outputs[0]), outputs[0]
    assert stopped_cleanly(simulator.returncode, outputs[1]), outputs[1]
    assert 'late' not in outputs[1] and 'rejected' not in outputs[1]


@pytest.mark.ros
def test_fractional_model_is_exact_in_the_node(train_file, tmp_path):
    # the simulator runs the time-domain fractional damper (solver.model: fractional)
    # with the same exactness against the offline fractional solver
    import yaml

    from ved_bridge_sim.physics.fractional import FractionalModalSystem
    from ved_bridge_sim.physics.scenario import load_scenario

    scenario_file = tmp_path / 'bridge_2_fractional.yaml'
    scenario_file.write_text(yaml.safe_dump({
        'bridge': 'paper_bridge_2', 'dampers': 'paper',
        'solver': {'convention': 'paper', 'model': 'fractional',
                   'include_damper_stiffness': False}}))

    def check(simulator, probe):
        assert isinstance(simulator.system, FractionalModalSystem)
        reference_check(probe, load_scenario(scenario_file).solver_system())
        # and it is not the linearised answer
        linear = paper_scenario('paper_bridge_2', True, 'paper').modal_system()
        events = sorted(probe.events, key=lambda e: e.stamp_ns)
        speed = events[0].speed_m_per_s
        offsets = [(e.stamp_ns - events[0].stamp_ns) / 1e9 * speed for e in events]
        train = Train('short_train', offsets, [e.load_n for e in events])
        assert abs(probe.peaks[0].peaks.peak_acceleration_m_per_s2
                   / passage_peaks(linear, train, speed).peak_acceleration_m_per_s2 - 1) > 0.01

    one_passage_in_one_process(train_file, str(scenario_file), True, check)
