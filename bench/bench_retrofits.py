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
Benchmark: VEDs, a Den Hartog TMD and linear fluid dampers on one paper bridge, one table.

Prints the load average, the comparison table of
:func:`ved_bridge_sim.physics.retrofit_comparison.compare_retrofits` (HSLM-A1..A10, 100..420
km/h at 1 km/h, maxima refined at 0.1 km/h), then the envelope time of each family's model
(``solver.batch_peaks``, 10 trains x 321 speeds, compiled path, best of ``--repeat``) against
the VEDs' in the same run, and the nonlinear fluid integration of the fluid family's critical
passage at alpha = 1 against its exact peaks. ``--plot`` writes the envelopes as a PNG.

    .venv/bin/python bench/bench_retrofits.py [--bridge paper_bridge_1] [--tmd-mass-ratio 0.02]
        [--fluid-c 2e6] [--repeat 5] [--plot retrofits.png] [--optimise-tmd]
"""

import argparse
import os
import time

import numpy as np
from timing import best_of  # bench/timing.py, next to this script

from ved_bridge_sim.physics import solver, trains
from ved_bridge_sim.physics.bridge import bridge_preset
from ved_bridge_sim.physics.fluid_dampers import nonlinear_fluid_passage, symmetric_fluid_dampers
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.retrofit_comparison import (compare_retrofits,
                                                        DEFAULT_FLUID_COEFFICIENT_N_S_PER_M,
                                                        DEFAULT_TMD_MASS_RATIO)
from ved_bridge_sim.physics.scenario import PAPER_DAMPERS
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S


def _load():
    one, five, fifteen = os.getloadavg()
    return f'load average {one:.2f} {five:.2f} {fifteen:.2f} ({os.cpu_count()} cores)'


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--bridge', default='paper_bridge_1', choices=sorted(PAPER_DAMPERS))
    parser.add_argument('--tmd-mass-ratio', type=float, default=DEFAULT_TMD_MASS_RATIO)
    parser.add_argument('--fluid-c', type=float, default=DEFAULT_FLUID_COEFFICIENT_N_S_PER_M,
                        help='linear fluid damper coefficient per damper [N s/m]')
    parser.add_argument('--repeat', type=int, default=5, help='timed repetitions (best of)')
    parser.add_argument('--plot', default=None, help='write the envelopes to this PNG')
    parser.add_argument('--optimise-tmd', action='store_true',
                        help='add the TMD with optimised tuning (a row TMD-opt)')
    args = parser.parse_args()

    print(_load())
    all_trains = trains.hslm_a_trains()
    speeds_kmh = np.arange(100.0, 420.5, 1.0)
    speeds = speeds_kmh / KMH_PER_M_PER_S
    bare = build_modal_system(bridge_preset(args.bridge))
    solver.batch_peaks(bare, all_trains[:1], speeds[:4])                    # warm-up (numba)
    start = time.perf_counter()
    result = compare_retrofits(args.bridge, tmd_mass_ratio=args.tmd_mass_ratio,
                               fluid_damping_coefficient_n_s_per_m=args.fluid_c,
                               trains=all_trains, speeds_kmh=speeds_kmh,
                               optimise_tmd=args.optimise_tmd)
    print(f'{args.bridge}: comparison in {time.perf_counter() - start:.1f} s '
          f'(limit {result.acceleration_limit_m_per_s2:g} m/s^2, '
          f'{len(all_trains)} HSLM-A x {speeds_kmh.size} speeds, refined at 0.1 km/h)')
    for row in result.rows:
        print(f'  {row.family}: {row.description}')
    print('\n'.join(result.table_lines()))
    print('cost kJ = n_devices x peak force x peak stroke of one device (its rated work); '
          "mass: the TMD's; force and stroke at the critical passage")

    print(f'\nenvelope ({len(all_trains)} x {speeds.size} cases, batch_peaks, compiled, '
          f'best of {args.repeat}):')
    times = {}
    for family, system in result.systems.items():
        solver.batch_peaks(system, all_trains[:1], speeds[:4])              # warm-up
        times[family], _ = best_of(args.repeat, lambda s=system: solver.batch_peaks(
            s, all_trains, speeds))
    for family, seconds in times.items():
        states = result.systems[family].eigen()[0].size
        print(f'  {family:<7} {states:>2} states  {seconds:7.3f} s  '
              f'{seconds / times["VED"]:5.2f} x VED')

    case = PAPER_DAMPERS[args.bridge]
    fluid = result.row('fluid')
    dampers = symmetric_fluid_dampers(args.fluid_c, case.n_dampers, case.position_m,
                                      case.inclination_rad, case.eccentricity_m,
                                      bare.bridge.span_m)
    train = trains.get_train(fluid.critical_train)
    speed = fluid.critical_speed_kmh / KMH_PER_M_PER_S
    exact = solver.passage_peaks(result.systems['fluid'], train, speed)
    t_int, integrated = best_of(1, lambda: nonlinear_fluid_passage(bare, dampers, train, speed))
    t_exact, _ = best_of(args.repeat, lambda: solver.passage_peaks(
        result.systems['fluid'], train, speed))
    ours = integrated.peaks.peak_acceleration_m_per_s2
    theirs = exact.peak_acceleration_m_per_s2
    print(f'\nnonlinear fluid integration at alpha = 1, {train.name} at '
          f'{fluid.critical_speed_kmh:.1f} km/h: peak {ours:.9f} vs exact {theirs:.9f} m/s^2 '
          f'(relative {ours / theirs - 1:.1e}), {t_int:.2f} s ({integrated.steps} steps) vs '
          f'{1e3 * t_exact:.1f} ms exact')
    print(_load())

    if args.plot:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 4.5))
        for family, curve in result.envelope_acceleration_m_per_s2.items():
            ax.plot(result.speeds_kmh, curve, label=f'{family} '
                    f'({result.row(family).peak_acceleration_m_per_s2:.2f} m/s^2)')
        ax.axhline(result.acceleration_limit_m_per_s2, color='k', ls='--', lw=1,
                   label='EN 1990 A2 limit')
        ax.set_xlabel('speed [km/h]')
        ax.set_ylabel('HSLM-A envelope, peak acceleration [m/s^2]')
        ax.set_title(f'{args.bridge}: retrofit families')
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f'plot: {args.plot}')


if __name__ == '__main__':
    main()
