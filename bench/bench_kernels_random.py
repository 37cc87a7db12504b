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
Differential check.

The compiled peaks (physics/kernels.py) against the numpy reference on randomised inputs, many
more than the tests run.

Each round draws, with its own seed, random first-mode decks with irregular trains (the
generators of test/physics/test_extrema_random.py; 2 trains x 90 speeds a deck, where the
numpy reference uses its lobe method) and random continuous multi-exponential responses (2 to
8 exponents, one of them real, as test/physics/test_kernels.py draws them; there the numpy
reference uses its sampling method). Prints the cases, the worst relative difference of the
compiled peak against the reference each way, the cases where the compiled peak is lower than
the reference by more than 1e-12 (a bound that pruned what it should not have would show
there), the cases the compiled proof handed to the numpy reference, and the time.

    .venv/bin/python bench/bench_kernels_random.py [--rounds 10] [--seed 1]
"""

import argparse
from pathlib import Path
import sys
import time

import numpy as np

from ved_bridge_sim.physics import extrema, kernels, solver

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test' / 'physics'))
from test_extrema_random import (  # noqa: E402,I100 (the tests' generators)
    random_deck, random_speeds_m_per_s, random_train)
from test_kernels import random_responses  # noqa: E402

PEAKS = ('peak_acceleration_m_per_s2', 'peak_displacement_m')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--rounds', type=int, default=10, help='rounds (seeds)')
    parser.add_argument('--seed', type=int, default=1, help='first seed')
    args = parser.parse_args()
    started = time.perf_counter()
    relative = []
    for seed in range(args.seed, args.seed + args.rounds):
        rng = np.random.default_rng(seed)
        for _ in range(6):                          # decks x trains x speeds
            system = random_deck(rng)
            trains = [random_train(rng), random_train(rng)]
            speeds = random_speeds_m_per_s(rng, 90)
            compiled = solver.batch_peaks(system, trains, speeds, backend='numba')
            reference = solver.batch_peaks(system, trains, speeds, backend='numpy')
            for name in PEAKS:
                a, b = getattr(compiled, name).ravel(), getattr(reference, name).ravel()
                relative.append((a - b) / b)
        for n_j in range(2, 9):                     # multi-exponential responses
            coef, mu, starts, durations = random_responses(rng, n_j, 200, 12)
            peak, _ = extrema.segment_extrema(coef, mu, starts, durations, backend='numba')
            ref, _ = extrema.segment_extrema(coef, mu, starts, durations, backend='numpy')
            relative.append((peak - ref) / ref)
    relative = np.concatenate(relative)
    print(f'{relative.size} peaks ({args.rounds} rounds from seed {args.seed}) in '
          f'{time.perf_counter() - started:.0f} s: compiled - numpy, relative: worst '
          f'[{relative.min():+.1e}, {relative.max():+.1e}]; lower by more than 1e-12: '
          f'{int(np.sum(relative < -1e-12))}; cases handed to the numpy reference: '
          f'{kernels.fallbacks()}')
    if np.sum(relative < -1e-12) or np.sum(relative > 1e-12):
        raise SystemExit(1)


if __name__ == '__main__':
    main()
