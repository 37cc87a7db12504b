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
Benchmark: the lobe method against the sampling method on randomised decks and trains.

Random first-mode decks (damping 0.5-20 %, first frequency 1.5-30 Hz, span 5-50 m) and
irregular trains (1-30 axles, spacings 0-25 m, 20-250 kN), generated as in
test/physics/test_extrema_random.py, in batches of --trains trains x --speeds speeds
(60-420 km/h) per deck. The exact event states of each batch are computed once; both methods
then find the peaks of displacement and acceleration of every case from the same states.
Prints the worst relative difference (lobe - sampling) / sampling each way, the cases where
the lobe method is lower than the sampling method by more than 1e-9, the pieces the lobe
certificate could not settle (handed to the sampling method), the intervals between samples the
sampling method proved and any it left open, and the time per case of both.

    .venv/bin/python bench/bench_extrema_random.py [--cases 1000000] [--seed 1]
"""

import argparse
from pathlib import Path
import sys
import time

import numpy as np

from ved_bridge_sim.physics import extrema, solver

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test' / 'physics'))
from test_extrema_random import (  # noqa: E402,I100 (the test's generators)
    random_deck, random_speeds_m_per_s, random_train)


def segment_arrays(system, trains, speeds):
    """(coef of displacement, coef of acceleration, mu, starts, durations) of a batch."""
    unit = solver.conjugate_half(solver.unit_response(system, speeds))
    positions, entry, leave = solver._stack_events(
        [solver.event_sequence(t, system.bridge.span_m) for t in trains])
    times, states = solver.event_states(unit, positions, entry, leave, speeds)
    n_j, n_t, n_s, n_e = states.shape
    durations = np.diff(times, axis=2, append=times[:, :, -1:]
                        + solver.free_vibration_duration_s(system)).reshape(-1, n_e)
    mu = np.broadcast_to(unit.exponents.T[:, None, :], (n_j, n_t, n_s)).reshape(n_j, -1)
    coef = states.reshape(n_j, -1, n_e)
    return coef, coef * (mu**2)[:, :, None], mu, times.reshape(-1, n_e), durations


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cases', type=float, default=1e6, help='cases (train x speed x deck)')
    parser.add_argument('--trains', type=int, default=2, help='trains per deck')
    parser.add_argument('--speeds', type=int, default=50, help='speeds per deck')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--report-every', type=float, default=1e5, help='progress lines')
    args = parser.parse_args()
    per_batch = args.trains * args.speeds
    if per_batch < extrema.LOBE_MIN_CASES:
        parser.error(f'batches of {per_batch} cases: the lobe method needs '
                     f'{extrema.LOBE_MIN_CASES}')
    n_batches = int(-(-int(args.cases) // per_batch))
    rng = np.random.default_rng(args.seed)
    tally = {}
    proofs = {}
    seen = {}
    low = {'displacement': -0.0, 'acceleration': -0.0}
    high = {'displacement': 0.0, 'acceleration': 0.0}
    lower_cases = 0
    worst_case = {}
    state_s = lobe_s = sampled_s = 0.0
    done = 0
    next_report = args.report_every
    start_all = time.perf_counter()
    for batch in range(n_batches):
        system = random_deck(rng)
        trains = [random_train(rng) for _ in range(args.trains)]
        speeds = random_speeds_m_per_s(rng, args.speeds)
        start = time.perf_counter()
        disp, acc, mu, starts, durations = segment_arrays(system, trains, speeds)
        state_s += time.perf_counter() - start
        lower = np.zeros(per_batch, bool)
        for name, coef in (('displacement', disp), ('acceleration', acc)):
            start = time.perf_counter()
            lobe, _ = extrema._lobe_extrema(coef, mu, starts, durations, tally)
            lobe_s += time.perf_counter() - start
            start = time.perf_counter()
            sampled, _ = extrema._sampled_extrema(coef, mu, starts, durations, proofs)
            sampled_s += time.perf_counter() - start
            rel = (lobe - sampled) / sampled
            for side, k in (('low', int(np.argmin(rel))), ('high', int(np.argmax(rel)))):
                key = (name, side)
                if key not in worst_case or abs(rel[k]) > abs(worst_case[key][0]):
                    worst_case[key] = (float(rel[k]), batch, system, trains[k // args.speeds],
                                       float(speeds[k % args.speeds]))
            low[name] = min(low[name], float(rel.min()))
            high[name] = max(high[name], float(rel.max()))
            lower |= rel < -1e-9
        lower_cases += int(lower.sum())
        for counts, key, what in ((tally, 'pieces sampled', 'lobe pieces sampled'),
                                  (proofs, 'intervals open', 'sampling intervals open')):
            if counts.get(key, 0) > seen.get(key, 0):
                print(f'    deck {batch}: {counts[key] - seen.get(key, 0)} {what}', flush=True)
                seen[key] = counts[key]
        done += per_batch
        if done >= next_report:
            next_report += args.report_every
            print(f'{done:>9d} cases, {time.perf_counter() - start_all:7.0f} s: worst '
                  f'{min(low.values()):.1e} / +{max(high.values()):.1e}, lower {lower_cases}, '
                  f'pieces sampled {tally.get("pieces sampled", 0)}', flush=True)

    print(f'\n{done} cases ({n_batches} random decks x {args.trains} trains x {args.speeds} '
          f'speeds, seed {args.seed}), peaks of displacement and acceleration')
    for name in low:
        print(f'  {name:<13} (lobe - sampling) / sampling in [{low[name]:.2e}, '
              f'{high[name]:.2e}]')
    for (name, side), (rel, batch, system, train, speed) in sorted(worst_case.items()):
        bridge = system.bridge
        print(f'    {name} {side}est {rel:.2e}: deck {batch} (span {bridge.span_m:.2f} m, '
              f'{system.first_frequency_hz:.2f} Hz, damping {bridge.damping_ratio:.4f}), '
              f'{train.n_axles} axles, {speed * 3.6:.1f} km/h')
    print(f'  cases where the lobe method is lower than sampling by > 1e-9: {lower_cases}')
    print(f'  lobes refined {tally.get("lobes refined", 0)}, pieces no proof settled '
          f'(sampled) {tally.get("pieces sampled", 0)} in {tally.get("cases sampled", 0)} '
          f'case-quantities of {2 * done}')
    print(f'  sampling method: {proofs.get("intervals proven", 0)} intervals between samples '
          f'proven, {proofs.get("intervals open", 0)} left open')
    print(f'  per case (both quantities): lobe {lobe_s / done * 1e6:.1f} us, sampling '
          f'{sampled_s / done * 1e6:.1f} us (ratio {sampled_s / lobe_s:.2f}); event states '
          f'{state_s / done * 1e6:.1f} us; total {time.perf_counter() - start_all:.0f} s')


if __name__ == '__main__':
    main()
