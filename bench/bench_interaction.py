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

Prints, as Markdown tables for docs/INTERACTION.md and docs/VALIDATION.md: the convergence of
the peaks as rtol shrinks (bridge 1 HSLM-A8 286.5 km/h, bridge 2 HSLM-A2 219.2 km/h), on the
compiled backend beside scipy's DOP853 (the reference) at each rtol; on both paper bridges at
resonance the interaction peak beside the moving-force peak and the moving force with EN
1991-2's zeta + Delta zeta; one passage compiled against scipy in the same run (best and worst
of several repeats, with the load average); and the time of the full HSLM-A interaction
envelope compiled, and of one train's envelope on both backends and the exact moving-force
solver, measured in the same run.

    nice -n 19 .venv/bin/python bench/bench_interaction.py [--step-kmh 5] [--full-step-kmh 1]
        [--repeats 5] [--skip-envelope] [--skip-reference-envelope]
"""

import argparse
import os
import time

from ved_bridge_sim.analysis.interaction_comparison import (comparison_table,
                                                            resonance_comparison, RESONANCES)
from ved_bridge_sim.physics import interaction, interaction_kernels, scenario, sweep, trains
from ved_bridge_sim.physics.interaction import ICE3_COACH, interaction_passage

KMH = 3.6
RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
QUANTITIES = (('deck a_max [m/s^2]', 'peak_acceleration_m_per_s2'),
              ('car body b_v [m/s^2]', 'peak_body_acceleration_m_per_s2'),
              ('deck w_max [m]', 'peak_displacement_m'))


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f'load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores'


def _timed(function, repeats: int) -> tuple[float, float, object]:
    """Return (best, worst) wall time [s] of ``repeats`` calls and the last result."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - started)
    return min(times), max(times), result


def convergence_rows(bridge: str, train: str, speed_kmh: float) -> list[str]:
    """Markdown lines: the compiled peaks per rtol, against the tightest and against scipy."""
    system = scenario.paper_scenario(bridge, with_dampers=False).modal_system()
    speed = speed_kmh / KMH
    runs = {}
    for rtol in RTOLS:
        for backend in ('numba', 'scipy'):
            started = time.perf_counter()
            result = interaction_passage(system, trains.hslm_a(train), speed, ICE3_COACH,
                                         rtol=rtol, backend=backend)
            runs[rtol, backend] = (result, time.perf_counter() - started)
    best = runs[RTOLS[-1], 'numba'][0]
    lines = ['| rtol | deck a_max [m/s^2] | vs tightest | car body b_v [m/s^2] | vs tightest '
             '| compiled vs scipy (a, b_v, w) | steps (compiled, scipy) | s (compiled, '
             'scipy) |', '|---:|---:|---:|---:|---:|---:|---:|---:|']
    for rtol in RTOLS:
        ours, ours_s = runs[rtol, 'numba']
        theirs, theirs_s = runs[rtol, 'scipy']
        a, b = ours.peak_acceleration_m_per_s2, ours.peak_body_acceleration_m_per_s2
        same = ', '.join(f'{getattr(ours, key) / getattr(theirs, key) - 1:+.1e}'
                         for _, key in QUANTITIES)
        lines.append(
            f'| {rtol:.0e} | {a:.9f} | {a / best.peak_acceleration_m_per_s2 - 1:+.1e} | '
            f'{b:.9f} | {b / best.peak_body_acceleration_m_per_s2 - 1:+.1e} | {same} | '
            f'{ours.steps}, {theirs.steps} | {ours_s:.3f}, {theirs_s:.2f} |')
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--step-kmh', type=float, default=5.0,
                        help='speed step of the timed envelopes (default 5 km/h)')
    parser.add_argument('--repeats', type=int, default=5,
                        help='repeats of the timed passage (scipy: at most 3)')
    parser.add_argument('--full-step-kmh', type=float, default=1.0,
                        help='speed step of the timed full HSLM-A envelope besides --step-kmh '
                             "(default 1 km/h, the sweep command's default)")
    parser.add_argument('--skip-envelope', action='store_true')
    parser.add_argument('--skip-reference-envelope', action='store_true',
                        help='no scipy envelope of one train (about 45 s idle)')
    args = parser.parse_args()

    print(f'{time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, {_load()}')
    started = time.perf_counter()
    ready = interaction_kernels.ready()
    interaction_kernels.warm_up()
    print(f'compiled kernels {"loaded" if ready else "compiled"} in '
          f'{time.perf_counter() - started:.1f} s')

    for bridge, train, speed in RESONANCES:
        print(f'\n### Convergence: {bridge}, HSLM-{train} at {speed} km/h, {ICE3_COACH.name}\n')
        print('\n'.join(convergence_rows(bridge, train, speed)))
    print(f'({_load()})')

    print('\n### At resonance (+-3 % of the speed; 0.1 km/h around each maximum)\n')
    rows = [resonance_comparison(*case) for case in RESONANCES]
    print('\n'.join(comparison_table(rows)))
    for r in rows:
        print(f'{r.bridge}: deck displacement moving force '
              f'{1e3 * r.moving_force_displacement_m:.3f} mm, interaction '
              f'{1e3 * r.interaction_displacement_m:.3f} mm ({r.seconds:.1f} s)')

    print('\n### One passage, rtol 1e-7, compiled against scipy DOP853 (same run)\n')
    print('| passage | compiled best-worst [ms] | scipy best-worst [s] | ratio best (worst) |')
    print('|---|---:|---:|---:|')
    for bridge, train, speed in RESONANCES:
        system = scenario.paper_scenario(bridge, with_dampers=False).modal_system()

        def passage(backend: str):
            return lambda: interaction_passage(system, trains.hslm_a(train), speed / KMH,
                                               ICE3_COACH, backend=backend)
        fast, fast_worst, _ = _timed(passage('numba'), args.repeats)
        slow, slow_worst, _ = _timed(passage('scipy'), min(3, args.repeats))
        print(f'| {bridge}, HSLM-{train} {speed} km/h | {1e3 * fast:.1f}-{1e3 * fast_worst:.1f}'
              f' | {slow:.3f}-{slow_worst:.3f} | {slow / fast:.0f} ({slow_worst / fast_worst:.0f})'
              f' |')
    print(f'({_load()})')

    if args.skip_envelope:
        return
    system = scenario.paper_scenario('paper_bridge_1', with_dampers=False).modal_system()
    speeds = sweep.default_speeds_kmh(100.0, 420.0, args.step_kmh)
    print(f'\n### Time per envelope (bridge 1, 100..420 km/h at {args.step_kmh:g} km/h, maxima '
          'refined to 0.1 km/h)\n')
    one = [trains.hslm_a('A8')]
    sweep.envelope(system, one, speeds, 0.1)          # warm: numba compiled or cached
    started = time.perf_counter()
    sweep.envelope(system, one, speeds, 0.1)
    moving = time.perf_counter() - started
    print(f'moving force, HSLM-A8 (exact solver, warm): {moving:.3f} s')
    coupled = sweep.interaction_envelope(system, one, speeds, ICE3_COACH, 0.1)
    seconds = coupled.seconds_per_train[0]
    print(f'interaction compiled, HSLM-A8 ({coupled.passages} passages): {seconds:.2f} s, '
          f'{1e3 * seconds / coupled.passages:.1f} ms per passage, ratio to the exact solver '
          f'{seconds / moving:.0f}')
    if not args.skip_reference_envelope:
        # the sweep on the reference backend: the default that interaction_passage reads
        interaction.DEFAULT_BACKEND = 'scipy'
        try:
            reference = sweep.interaction_envelope(system, one, speeds, ICE3_COACH, 0.1)
        finally:
            interaction.DEFAULT_BACKEND = 'numba'
        slow = reference.seconds_per_train[0]
        same = max(abs(r.value / c.value - 1) for r, c in zip(reference.maxima, coupled.maxima)
                   if r.value == r.value)
        print(f'interaction scipy DOP853, HSLM-A8 ({reference.passages} passages): {slow:.1f} s;'
              f' compiled {slow / seconds:.0f}x faster, maxima equal to {same:.1e}')
    print(f'({_load()})')
    everything = trains.hslm_a_trains()
    for step in sorted({args.step_kmh, args.full_step_kmh}, reverse=True):
        grid = sweep.default_speeds_kmh(100.0, 420.0, step)
        full = sweep.interaction_envelope(system, everything, grid, ICE3_COACH, 0.1)
        total = sum(full.seconds_per_train)
        per_passage_ms = 1e3 * total / full.passages
        print(f'full HSLM-A interaction envelope compiled, 100..420 km/h at {step:g} km/h (10 '
              f'trains, {full.passages} passages): {total:.1f} s ({per_passage_ms:.1f} ms per '
              f'passage; target < 30 s), {_load()}')


if __name__ == '__main__':
    main()
