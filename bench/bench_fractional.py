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
Benchmark: the fractional VED envelope (10 HSLM-A trains x 321 speeds, bridge 1).

Times, in one run, the fractional envelope (diffusive kernel on the exact solver) against the
linearised envelope (Eq 8, ``solver.batch_peaks``), both on the numpy reference and on the
compiled path (the errors below are the compiled path's), and against full-memory
Grunwald-Letnikov (Lubich BDF2, O(n^2)) on a subset of cases scaled up to the 3210 cases,
and prints each one's error against the exact reference (Laplace/FFT transient with the
exact s^alpha).

    .venv/bin/python bench/bench_fractional.py [--repeat 3] [--reference-cases 6]
        [--gl-cases 2] [--gl-step-s 5e-4]
"""

import argparse
import time

import numpy as np
from timing import best_of  # bench/timing.py, next to this script

from ved_bridge_sim.physics import fractional, scenario, solver, trains
from ved_bridge_sim.physics import fractional_reference as fr_ref
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--repeat', type=int, default=3, help='timed repetitions (best of)')
    parser.add_argument('--reference-cases', type=int, default=6,
                        help='cases checked against the FFT reference')
    parser.add_argument('--gl-cases', type=int, default=2,
                        help='cases run with full-memory GL (time scaled to 3210)')
    parser.add_argument('--gl-step-s', type=float, default=5e-4, help='GL time step [s]')
    args = parser.parse_args()

    all_trains = trains.hslm_a_trains()
    speeds_kmh = np.arange(100.0, 420.5, 1.0)
    speeds = speeds_kmh / KMH_PER_M_PER_S
    n_cases = len(all_trains) * speeds.size
    case = scenario.paper_scenario('paper_bridge_1', convention='consistent')
    linear = case.modal_system()

    t_build, system = best_of(args.repeat, lambda: fractional.fractional_system(case))
    system.eigen()
    kernel = system.kernel
    print(f'bridge 1, {len(all_trains)} trains x {speeds.size} speeds = {n_cases} cases')
    print(f'kernel: {kernel.rates_per_s.size} exponentials + spring + dashpot over '
          f'{kernel.band_rad_per_s[0]:.3g}..{kernel.band_rad_per_s[1]:.3g} rad/s, '
          f'max relative error of s^alpha {kernel.max_relative_error:.1e}')
    print(f'fractional system build (fit + eigen): {1e3 * t_build:.1f} ms')

    for backend in ('numpy', 'numba'):
        solver.batch_peaks(linear, all_trains[:1], speeds[:4], backend)      # warm-up
        fractional.fractional_batch_peaks(system, all_trains[:1], speeds[:4], backend=backend)
        t_lin, p_lin = best_of(args.repeat, lambda: solver.batch_peaks(
            linear, all_trains, speeds, backend))
        t_frac, p_frac = best_of(args.repeat, lambda: fractional.fractional_batch_peaks(
            system, all_trains, speeds, backend=backend))
        print(f'{backend}: linearised envelope (Eq 8, batch_peaks): {1e3 * t_lin:8.1f} ms')
        print(f'{backend}: fractional envelope (diffusive, exact) : {1e3 * t_frac:8.1f} ms   '
              f'ratio {t_frac / t_lin:.1f}x the linearised (target <= 3x)')

    # subset: the envelope's worst case, HSLM-A8's worst speed, then random cases
    acc = p_frac.peak_acceleration_m_per_s2
    worst = np.unravel_index(np.argmax(acc), acc.shape)
    subset = [(int(worst[0]), int(worst[1])), (7, int(np.argmax(acc[7])))]
    rng = np.random.default_rng(5)
    subset += [(int(rng.integers(len(all_trains))), int(rng.integers(speeds.size)))
               for _ in range(args.reference_cases)]
    subset = subset[:args.reference_cases]

    errors = {'fractional': [], 'linearised': [], 'gl': []}
    t_ref = 0.0
    gl_times = []
    print(f'\n{"train":>9} {"km/h":>6} {"a_ref":>9} {"err frac":>9} {"err lin":>9} '
          f'{"d_ref mm":>9} {"err frac":>9} {"err lin":>9} {"err GL a":>9} {"err GL d":>9}')
    for count, (k, j) in enumerate(subset):
        train = all_trains[k]
        start = time.perf_counter()
        ref = fr_ref.fft_reference(system, train, speeds[j])
        acc_ref, disp_ref = ref.peaks()
        t_ref += time.perf_counter() - start
        e_fa = p_frac.peak_acceleration_m_per_s2[k, j] / acc_ref - 1.0
        e_fd = p_frac.peak_displacement_m[k, j] / disp_ref - 1.0
        e_la = p_lin.peak_acceleration_m_per_s2[k, j] / acc_ref - 1.0
        e_ld = p_lin.peak_displacement_m[k, j] / disp_ref - 1.0
        errors['fractional'] += [abs(e_fa), abs(e_fd)]
        errors['linearised'] += [abs(e_la), abs(e_ld)]
        gl_text = f'{"-":>9} {"-":>9}'
        if count < args.gl_cases:
            start = time.perf_counter()
            gl = fr_ref.grunwald_letnikov_history(system, train, speeds[j], args.gl_step_s)
            gl_times.append(time.perf_counter() - start)
            e_ga = np.abs(gl.acceleration_m_per_s2).max() / acc_ref - 1.0
            e_gd = np.abs(gl.displacement_m).max() / disp_ref - 1.0
            errors['gl'] += [abs(e_ga), abs(e_gd)]
            gl_text = f'{e_ga:9.1e} {e_gd:9.1e}'
        print(f'{train.name:>9} {speeds_kmh[j]:6.0f} {acc_ref:9.4f} {e_fa:9.1e} {e_la:9.1e} '
              f'{1e3 * disp_ref:9.4f} {e_fd:9.1e} {e_ld:9.1e} {gl_text}')

    print(f'\nFFT reference: {t_ref / len(subset):.2f} s per case')
    print(f'max |error| of peaks vs the exact reference over {len(subset)} cases:')
    print(f'  fractional (diffusive, exact solver): {max(errors["fractional"]):.1e} '
          f'(target 1e-3)')
    print(f'  linearised Eq 8 (model difference)  : {max(errors["linearised"]):.1e}')
    if gl_times:
        per_case = float(np.mean(gl_times))
        steps = int(np.ceil(solver.passage_duration_s(system, all_trains[subset[0][0]],
                                                      speeds[subset[0][1]]) / args.gl_step_s))
        print(f'  full-memory GL, h = {args.gl_step_s:g} s (~{steps} steps): '
              f'{max(errors["gl"]):.1e}')
        print(f'full-memory GL: {per_case:.2f} s per case, scaled to {n_cases} cases '
              f'{per_case * n_cases:.0f} s = {per_case * n_cases / t_frac:.0f}x the fractional '
              f'envelope')


if __name__ == '__main__':
    main()
