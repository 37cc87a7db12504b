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
The live viaduct's cost and exactness: one span against three, in one run (no ROS).

Runs ``live.spans.ViaductSimulator`` through one HSLM-A8 passage at 286.5 km/h on
``bridge_1_veds.yaml`` (one deck) and on ``viaduct_three_spans.yaml`` (three spans), the clock
in 10 ms steps at 200 Hz, and prints per scenario the wall time of the ticks per simulated
second, the ratio of three spans to one, and the largest difference of each span's samples
from the offline viaduct (physics/viaduct.py) relative to its peak. Prints the load average.

    .venv/bin/python bench/bench_viaduct.py [--repeat 3]
"""

import argparse
import os
import time

import numpy as np

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.contract.records import PassageDescription
from ved_bridge_sim.live.simulator import SimulatorSettings
from ved_bridge_sim.live.spans import ViaductSimulator
from ved_bridge_sim.physics import kernels
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.physics.units import kmh_to_m_per_s
from ved_bridge_sim.physics.viaduct import Viaduct, viaduct_time_histories

S = 1_000_000_000
FIRST_NS = 10 * S
SPEED = kmh_to_m_per_s(286.5)
RUN_S = 12


def run(scenario, train):
    """Return (tick seconds, samples per span) of one passage."""
    sim = ViaductSimulator(scenario, SimulatorSettings(output_rate_hz=200.0))
    description = PassageDescription(train, FIRST_NS, SPEED)
    pending = description.axle_events()
    samples = [[] for _ in sim.spans]
    now = FIRST_NS - S
    sim.take_description(description, now)
    spent = 0.0
    while now <= FIRST_NS + RUN_S * S:
        due = [a for a in pending if a.stamp_ns <= now]
        pending = [a for a in pending if a.stamp_ns > now]
        start = time.perf_counter()
        if due:
            sim.take_axles(due, now)
        ticks = sim.tick(now)
        spent += time.perf_counter() - start
        for k, tick in enumerate(ticks):
            samples[k] += tick.samples
        now += 10_000_000
    return spent, samples


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()
    kernels.warm_up_in_background(lambda severity, text: None)
    time.sleep(2.0)
    train = hslm_a('A8')
    d = PassageDescription(train, FIRST_NS, SPEED)
    stamped = Train(train.name, np.array([(a.stamp_ns - FIRST_NS) / S
                                          for a in d.axle_events()]) * SPEED,
                    train.axle_loads_n)
    best = {}
    for name in ('bridge_1_veds.yaml', 'viaduct_three_spans.yaml'):
        scenario = load_scenario(resolve_config_file(name))
        times = []
        for _ in range(args.repeat):
            spent, samples = run(scenario, train)
            times.append(spent)
        best[name] = min(times)
        viaduct = scenario.viaduct or Viaduct((scenario,))
        worst = 0.0
        for k, span_samples in enumerate(samples):
            stamps = np.array([s.stamp_ns for s in span_samples])
            history = viaduct_time_histories(viaduct, stamped, SPEED,
                                             (stamps - FIRST_NS) / S)[k]
            got = np.array([s.acceleration_m_per_s2 for s in span_samples])
            worst = max(worst, float(np.max(np.abs(got - history.acceleration_m_per_s2))
                                     / np.max(np.abs(history.acceleration_m_per_s2))))
        print(f'{name}: {len(samples)} span(s), {sum(len(s) for s in samples)} samples, ticks '
              f'{1e3 * best[name] / (RUN_S + 1):.2f} ms per simulated second (best of '
              f'{args.repeat}); largest |live - offline| / peak acceleration {worst:.2e}')
    ratio = best['viaduct_three_spans.yaml'] / best['bridge_1_veds.yaml']
    print(f'three spans / one span: {ratio:.2f}; load average {os.getloadavg()[0]:.2f}')


if __name__ == '__main__':
    main()
