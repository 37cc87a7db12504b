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
Differential check of the compiled deck path.

deck_solver.deck_batch_peaks on the compiled kernel (kernels.deck_kernel: both recursions and
every sensor's searches per case) against the numpy reference on randomised inputs, many more
than the tests run.

Each round draws, with its own seed, a random continuous deck (2 or 3 unequal spans of
10-35 m, 2-9 modes, three sensors anywhere: the generator of test/physics/test_deck_kernels.py)
with two random trains (HSLM-A, HSLM-B or random axle tables) at 60 random speeds of
20-117 m/s, and every third round also the FE export of config/fe_export_example (40 pieces)
with two HSLM-A trains. Prints the sensor cases, the worst relative difference of the compiled
peaks against the reference each way, the cases lower by more than 1e-12, the cases the
compiled proof handed to the numpy reference (a case with an interval left open), the largest
growth exp(Re mu dt) of a growing term met, and the time.

    .venv/bin/python bench/bench_deck_kernels_random.py [--rounds 10] [--seed 1]
"""

import argparse
from pathlib import Path
import sys
import time

import numpy as np

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.physics import deck_solver, kernels
from ved_bridge_sim.physics.fe_modes import load_fe_modes
from ved_bridge_sim.physics.trains import hslm_a

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test' / 'physics'))
from test_deck_kernels import random_continuous_deck  # noqa: E402,I100 (the tests' generators)
from test_deck_solver import random_train  # noqa: E402

PEAKS = ('peak_acceleration_m_per_s2', 'peak_displacement_m')


def largest_growth(deck, trains, speeds) -> float:
    """Return the largest exp(Re mu dt) of a growing term over the events' gaps."""
    exponents, _, _ = deck_solver.unit_residues(deck_solver.DeckSystem(deck), speeds)
    gap = max(np.diff(deck_solver.deck_events(deck, t).positions_m).max() for t in trains)
    return float(np.exp((exponents.real / speeds[:, None]).max() * gap))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--rounds', type=int, default=10, help='rounds (seeds)')
    parser.add_argument('--seed', type=int, default=1, help='first seed')
    args = parser.parse_args()
    started = time.perf_counter()
    fe_deck = load_fe_modes(resolve_config_file('fe_export_example/deck.yaml')).deck_modes
    before = kernels.fallbacks()
    relative = []
    growth = 1.0
    for seed in range(args.seed, args.seed + args.rounds):
        rng = np.random.default_rng(seed)
        cases = [(random_continuous_deck(rng), [random_train(rng), random_train(rng)],
                  rng.uniform(20.0, 117.0, 60))]
        if seed % 3 == 0:
            cases.append((fe_deck, [hslm_a(int(rng.integers(1, 11))) for _ in range(2)],
                          rng.uniform(20.0, 117.0, 20)))
        for deck, trains, speeds in cases:
            compiled = deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numba')
            reference = deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numpy')
            for name in PEAKS:
                a, b = getattr(compiled, name).ravel(), getattr(reference, name).ravel()
                relative.append((a - b) / b)
            growth = max(growth, largest_growth(deck, trains, speeds))
    relative = np.concatenate(relative)
    handed = kernels.fallbacks() - before
    print(f'{relative.size} peaks ({relative.size // 2} sensor cases, {args.rounds} rounds from '
          f'seed {args.seed}) in {time.perf_counter() - started:.0f} s: compiled - numpy, '
          f'relative: worst [{relative.min():+.1e}, {relative.max():+.1e}]; lower by more '
          f'than 1e-12: {int(np.sum(relative < -1e-12))}; cases handed to the numpy reference '
          f'(an interval left open): {handed}; largest growth of a growing term over a gap: '
          f'{growth:.3g}')
    if np.sum(np.abs(relative) > 1e-12) or handed:
        raise SystemExit(1)


if __name__ == '__main__':
    main()
