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
Benchmark: the deck twin's first mode on emulated passages of the two continuous decks.

config/deck_two_span.yaml and config/deck_three_span.yaml, the first mode's damping 0.5, 1,
2 % and its frequency shifted -5, 0, +5 % in the truth (the twin keeps the design), HSLM-A8 at
250 km/h, 200 Hz, 0.02 m/s^2 noise, 20 us jitter, 12 ms clock offset, 1 % dropouts; ``--seeds``
passages per case (default 3). Printed per case: the modes fitted, the mean estimate and its
mean reported 1-sigma relative to the truth, the largest |pull| (estimate - truth) / sigma
over the seeds, and the fit's cost per passage with the exact time history of the same
passage (the emulator's) as the baseline of the same run.

    python3 bench/bench_deck_twin.py [--seeds N]
"""

import argparse
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ved_bridge_sim.physics.continuous_beam import load_deck_file  # noqa: E402
from ved_bridge_sim.physics.trains import hslm_a  # noqa: E402
from ved_bridge_sim.twin.deck_identification import DeckTwin, DeckTwinSettings  # noqa: E402
from ved_bridge_sim.twin.emulator import (DEFAULT_DETECTORS, emulate_deck_campaign,  # noqa: E402
                                          SensorModel)
from ved_bridge_sim.twin.twin import split_passages  # noqa: E402

CONFIG = Path(__file__).resolve().parents[1] / 'config'
SENSOR = SensorModel(200.0, 0.02, sample_jitter_s=2e-5, clock_offset_s=0.012,
                     dropout_fraction=0.01)


def main() -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seeds', type=int, default=3)
    args = parser.parse_args()
    print(f'{"deck":<11} {"xi_1":>5} {"shift":>6} {"modes":>7} {"n1 err %":>9} '
          f'{"n1 sig %":>9} {"xi err %":>9} {"xi sig %":>9} {"max|pull|":>9} {"fit s":>6} '
          f'{"emul s":>6}')
    worst = 0.0
    for label, name in (('two-span', 'deck_two_span.yaml'),
                        ('three-span', 'deck_three_span.yaml')):
        deck = load_deck_file(CONFIG / name).deck_modes()
        design_hz = float(deck.frequencies_hz[0])
        for xi in (0.005, 0.01, 0.02):
            for shift in (-0.05, 0.0, 0.05):
                rows, fit_s, emul_s, modes = [], 0.0, 0.0, set()
                for seed in range(args.seeds):
                    started = time.perf_counter()
                    [passage] = emulate_deck_campaign(
                        deck, [hslm_a('A8')], [250 / 3.6], SENSOR, 100 + seed,
                        frequency_factors=[1 + shift], damping_ratios=[xi])
                    emul_s += time.perf_counter() - started
                    [data] = split_passages(passage.pulses_s, passage.time_s,
                                            passage.acceleration_m_per_s2)
                    twin = DeckTwin(deck, DeckTwinSettings(DEFAULT_DETECTORS,
                                                           clock_offset_s=0.012))
                    started = time.perf_counter()
                    fit = twin.process(data).fit
                    fit_s += time.perf_counter() - started
                    if fit.status != 'identified':
                        print(f'  seed {seed}: not identified: {fit.reason}')
                        continue
                    modes.add(','.join(map(str, fit.fitted_modes)))
                    truth_hz = design_hz * (1 + shift)
                    rows.append((fit.first_frequency_hz / truth_hz - 1,
                                 fit.first_frequency_sigma_hz / truth_hz,
                                 fit.damping_ratio / xi - 1, fit.damping_sigma / xi,
                                 (fit.first_frequency_hz - truth_hz)
                                 / fit.first_frequency_sigma_hz,
                                 (fit.damping_ratio - xi) / fit.damping_sigma))
                r = np.array(rows)
                pull = float(np.abs(r[:, 4:]).max()) if r.size else float('nan')
                worst = max(worst, pull)
                mean = r.mean(axis=0) if r.size else np.full(6, np.nan)
                print(f'{label:<11} {100 * xi:>4.1f}% {100 * shift:>+5.0f}% '
                      f'{"/".join(sorted(modes)):>7} {100 * mean[0]:>+9.4f} '
                      f'{100 * mean[1]:>9.4f} {100 * mean[2]:>+9.2f} {100 * mean[3]:>9.2f} '
                      f'{pull:>9.2f} {fit_s / args.seeds:>6.2f} {emul_s / args.seeds:>6.2f}')
    print(f'largest |pull| over every case and seed: {worst:.2f} (within 3 sigma: '
          f'{"yes" if worst < 3.0 else "NO"})')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
