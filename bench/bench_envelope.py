#!/usr/bin/env python3
"""
Benchmark: the full HSLM-A envelope (10 trains x 321 speeds, exact peaks) for both paper bridges.

Times, in one run, the batched envelope against the natural unbatched implementation (the same
exact closed-form solution, one train and speed at a time in a Python loop), checks that both
give the same peaks, and prints both times and the ratio; also the batch with the sampling
method alone, one passage and the multi-mode (EN 1990 A2 cut-off) envelope. The loop runs
passage_peaks, which takes the sampling method (the faster one for a single case).

    .venv/bin/python bench/bench_envelope.py [--repeat 5] [--baseline-cases 3210]
"""

import argparse
import time

import numpy as np

from ved_bridge_sim.physics import extrema, scenario, solver, sweep, trains
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S

from timing import best_of  # bench/timing.py, next to this script


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--repeat', type=int, default=5, help='timed repetitions (best of)')
    parser.add_argument('--baseline-cases', type=int, default=3210,
                        help='cases timed with the unbatched loop (scaled to 3210)')
    args = parser.parse_args()

    all_trains = trains.hslm_a_trains()
    speeds_kmh = sweep.default_speeds_kmh()
    speeds = speeds_kmh / KMH_PER_M_PER_S
    n_cases = len(all_trains) * speeds.size
    print(f'envelope: {len(all_trains)} HSLM-A trains x {speeds.size} speeds = {n_cases} cases, '
          'exact peaks of acceleration and displacement\n')
    header = (f'{"case":<26} {"batched [ms]":>12} {"sampling [ms]":>13} {"loop [ms]":>10} '
              f'{"ratio":>7} {"max rel diff":>13}')
    print(header)
    print('-' * len(header))
    rng = np.random.default_rng(1)
    for name in ('paper_bridge_1', 'paper_bridge_2'):
        for with_dampers in (False, True):
            system = scenario.paper_scenario(name, with_dampers).modal_system()
            solver.batch_peaks(system, all_trains[:1], speeds[:2])     # warm-up
            batched_s, peaks = best_of(
                args.repeat, lambda: solver.batch_peaks(system, all_trains, speeds))
            # the same batch with the sampling method only (what batches of other systems use)
            lobe_min = extrema.LOBE_MIN_CASES
            extrema.LOBE_MIN_CASES = n_cases + 1
            sampled_s, _ = best_of(
                args.repeat, lambda: solver.batch_peaks(system, all_trains, speeds))
            extrema.LOBE_MIN_CASES = lobe_min
            picks = [(i, j) for i in range(len(all_trains)) for j in range(speeds.size)]
            if args.baseline_cases < n_cases:
                chosen = rng.choice(len(picks), args.baseline_cases, replace=False)
                picks = [picks[k] for k in chosen]
            start = time.perf_counter()
            worst = 0.0
            for i, j in picks:
                one = solver.passage_peaks(system, all_trains[i], speeds[j])
                for field, value in ((one.peak_acceleration_m_per_s2,
                                      peaks.peak_acceleration_m_per_s2[i, j]),
                                     (one.peak_displacement_m, peaks.peak_displacement_m[i, j])):
                    worst = max(worst, abs(field - value) / abs(field))
            loop_s = (time.perf_counter() - start) * n_cases / len(picks)
            label = f'{name} {"with VEDs" if with_dampers else "bare"}'
            print(f'{label:<26} {batched_s * 1e3:12.1f} {sampled_s * 1e3:13.1f} '
                  f'{loop_s * 1e3:10.0f} {loop_s / batched_s:7.1f} {worst:13.1e}')

    print()
    system = scenario.paper_scenario('paper_bridge_1', True).modal_system()
    a8 = trains.hslm_a('A8')
    one_s, _ = best_of(args.repeat * 4,
                       lambda: solver.passage_peaks(system, a8, 286.5 / KMH_PER_M_PER_S))
    th_s, _ = best_of(args.repeat, lambda: solver.time_history(
        system, a8, 286.5 / KMH_PER_M_PER_S, sample_rate_hz=1000.0))
    print(f'one passage (bridge 1, A8, 286.5 km/h): exact peaks {one_s * 1e3:.2f} ms, '
          f'time history at 1 kHz {th_s * 1e3:.2f} ms')
    for name in ('paper_bridge_1', 'paper_bridge_2'):
        base = scenario.paper_scenario(name, True)
        n_modes = base.bridge.eurocode_mode_count()
        multi = scenario.paper_scenario(name, True, n_modes=n_modes).modal_system()
        multi_s, _ = best_of(max(1, args.repeat // 2),
                             lambda: solver.batch_peaks(multi, all_trains, speeds))
        print(f'multi-mode envelope {name} ({n_modes} modes, cut-off '
              f'{base.bridge.eurocode_cutoff_frequency_hz():.1f} Hz): {multi_s * 1e3:.0f} ms')
    full_s, _ = best_of(max(1, args.repeat // 2), lambda: sweep.envelope(
        scenario.paper_scenario('paper_bridge_1', True).modal_system()))
    print(f'sweep.envelope bridge 1 with 0.1 km/h refinement of every maximum: '
          f'{full_s * 1e3:.0f} ms')


if __name__ == '__main__':
    main()
