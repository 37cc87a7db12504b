#!/usr/bin/env python3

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
Benchmark and validation figures of vehicle-bridge interaction (physics/interaction.py).

Prints, as Markdown tables for docs/VALIDATION.md: the convergence of the DOP853 peaks as rtol
shrinks (bridge 1 HSLM-A8 286.5 km/h, bridge 2 HSLM-A2 219.2 km/h); on both paper bridges at
resonance the interaction peak beside the moving-force peak and the moving force with EN
1991-2's zeta + Delta zeta; and the time of one train's envelope (100..420 km/h) with
interaction against the exact moving-force solver, measured in the same run.

    nice -n 19 .venv/bin/python bench/bench_interaction.py [--step-kmh 5] [--skip-envelope]
"""

import argparse
import time

from ved_bridge_sim.analysis.interaction_comparison import (comparison_table, convergence,
                                                            convergence_table,
                                                            resonance_comparison, RESONANCES)
from ved_bridge_sim.physics import scenario, sweep, trains
from ved_bridge_sim.physics.interaction import ICE3_COACH


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--step-kmh', type=float, default=5.0,
                        help='speed step of the timed envelope (default 5 km/h)')
    parser.add_argument('--skip-envelope', action='store_true')
    args = parser.parse_args()

    for bridge, train, speed in RESONANCES:
        print(f'\n### Convergence: {bridge}, HSLM-{train} at {speed} km/h, {ICE3_COACH.name}\n')
        print('\n'.join(convergence_table(convergence(bridge, train, speed))))

    print('\n### At resonance (+-3 % of the speed; 0.1 km/h around each maximum)\n')
    rows = [resonance_comparison(*case) for case in RESONANCES]
    print('\n'.join(comparison_table(rows)))
    for r in rows:
        print(f'{r.bridge}: deck displacement moving force '
              f'{1e3 * r.moving_force_displacement_m:.3f} mm, interaction '
              f'{1e3 * r.interaction_displacement_m:.3f} mm ({r.seconds:.1f} s)')

    if args.skip_envelope:
        return
    system = scenario.paper_scenario('paper_bridge_1', with_dampers=False).modal_system()
    train = [trains.hslm_a('A8')]
    speeds = sweep.default_speeds_kmh(100.0, 420.0, args.step_kmh)
    sweep.envelope(system, train, speeds, 0.1)          # warm: numba compiled or cached
    start = time.perf_counter()
    sweep.envelope(system, train, speeds, 0.1)
    moving = time.perf_counter() - start
    coupled = sweep.interaction_envelope(system, train, speeds, ICE3_COACH, 0.1)
    seconds = coupled.seconds_per_train[0]
    print(f'\n### Time per envelope (bridge 1, HSLM-A8, 100..420 km/h at {args.step_kmh:g} km/h'
          f', maxima refined to 0.1 km/h)\n')
    print(f'moving force (exact solver, warm): {moving:.3f} s')
    print(f'interaction ({coupled.passages} passages): {seconds:.1f} s, '
          f'{seconds / coupled.passages:.3f} s per passage, ratio {seconds / moving:.0f}')
    print(f'extrapolated: 10 HSLM-A trains at 1 km/h (321 speeds + 21 refinement each): '
          f'{10 * 342 * seconds / coupled.passages / 60:.0f} min')


if __name__ == '__main__':
    main()
