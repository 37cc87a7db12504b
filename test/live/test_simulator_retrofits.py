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

"""The live simulator on a TMD and on fluid dampers: the offline exact solution, or refused."""

from pathlib import Path

import numpy as np
import pytest

from ved_bridge_sim.contract.records import AxleEvent as Axle, PassageDescription
from ved_bridge_sim.live.simulator import LiveSimulator, SimulatorSettings
from ved_bridge_sim.physics.scenario import load_scenario, scenario_from_mapping
from ved_bridge_sim.physics.solver import passage_peaks, time_history
from ved_bridge_sim.physics.tmd import TmdModalSystem
from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.physics.units import kmh_to_m_per_s

ROOT = Path(__file__).resolve().parents[2]
S = 1_000_000_000
SPEED = kmh_to_m_per_s(286.5)
FIRST_NS = 10 * S


def _simulator(scenario):
    now = {'ns': 0}
    sim = LiveSimulator(scenario, SimulatorSettings(output_rate_hz=200.0), None,
                        lambda: now['ns'])
    return sim, now


def _axles(train):
    return [Axle(train.name, k, FIRST_NS + int(round(train.axle_offsets_m[k - 1] / SPEED * S)),
                 float(train.axle_loads_n[k - 1]), SPEED) for k in range(1, train.n_axles + 1)]


@pytest.mark.parametrize('name', ['bridge_1_tmd.yaml', 'bridge_1_fluid.yaml'])
def test_samples_and_peaks_are_the_offline_solution(name):
    scenario = load_scenario(ROOT / 'config' / name)
    sim, wall = _simulator(scenario)
    if 'tmd' in name:
        assert isinstance(sim.system, TmdModalSystem)
    train = hslm_a('A8')
    sim.take_description(PassageDescription(train, FIRST_NS, SPEED), FIRST_NS - S)
    pending = _axles(train)
    samples, reports = [], []
    now = FIRST_NS - S
    while now <= FIRST_NS + 12 * S:
        due = [a for a in pending if a.stamp_ns <= now]
        pending = [a for a in pending if a not in due]
        if due:
            sim.take_axles(due, now)
        wall['ns'] = now
        tick = sim.tick(now)
        samples += tick.samples
        reports += tick.reports
        now += 10_000_000
    stamps = np.array([s.stamp_ns for s in samples])
    inside = stamps >= FIRST_NS
    stamped = Train(train.name, np.array([(a.stamp_ns - FIRST_NS) / S for a in _axles(train)])
                    * SPEED, train.axle_loads_n)
    exact = time_history(scenario.solver_system(), stamped, SPEED,
                         (stamps[inside] - FIRST_NS) / S)
    got = np.array([s.acceleration_m_per_s2 for s in samples])[inside]
    assert np.max(np.abs(got - exact.acceleration_m_per_s2)) <= 1e-9 * np.max(np.abs(got))
    (report,) = reports
    assert report.complete
    offline = passage_peaks(scenario.solver_system(), stamped, SPEED)
    assert report.peaks.peak_acceleration_m_per_s2 == pytest.approx(
        offline.peak_acceleration_m_per_s2, rel=1e-9)


def test_nonlinear_fluid_dampers_are_refused_by_the_live_simulator():
    scenario = scenario_from_mapping({'bridge': 'paper_bridge_1', 'fluid_dampers': {
        'n_dampers': 4, 'position_m': 2.4, 'inclination_rad': 1.05, 'eccentricity_m': 1.5,
        'damping_coefficient_n_s_per_m': 3.0e5, 'velocity_exponent': 0.5}}, 'my.yaml')
    with pytest.raises(ValueError, match='velocity_exponent 0.5 < 1 is nonlinear'):
        _simulator(scenario)
