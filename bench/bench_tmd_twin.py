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
Benchmark: the TMD's frequency ratio from the two-mode free decay, against a detuned truth.

config/bridge_1_tmd.yaml (mu = 0.02, Den Hartog) with its TMD detuned by -10..+10 %
(ved_bridge_sim.twin.emulator.detuned_scenario), HSLM-A8 at 270 km/h and A3 at 300 km/h,
200 Hz, white noise 0.01 / 0.02 / 0.05 m/s^2, over seeds; the train taken as known (the twin's
detectors are benchmarked elsewhere). Printed per case: passages identified, the bias and
spread of f_tmd / f_design against the truth, the mean reported 1-sigma and the pull spread
(1 = honest interval), the share within 1 / 3 sigma; then the cost of one fit against one exact
time history of the same passage (the baseline of the same run).

    PYTHONPATH=. python bench/bench_tmd_twin.py [--seeds 10]
"""

import argparse
import time

import numpy as np

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.solver import time_history
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import emulate_tmd_campaign, SensorModel
from ved_bridge_sim.twin.identification import IDENTIFIED
from ved_bridge_sim.twin.tmd_identification import fit_tmd_decay


def main() -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--seeds', type=int, default=10)
    args = parser.parse_args()
    scenario = load_scenario(resolve_config_file('bridge_1_tmd.yaml', 'scenario'))
    design = scenario.modal_system()
    span = scenario.bridge.span_m
    print(f'{"train":<10} {"noise":>6} {"detuning %":>10} {"ident.":>7} {"bias":>8} '
          f'{"spread":>7} {"sigma":>7} {"pull sd":>7} {"<1 sd":>6} {"<3 sd":>6}')
    fit_s, solve_s = [], []
    for name, speed_kmh in (('A8', 270.0), ('A3', 300.0)):
        for noise in (0.01, 0.02, 0.05):
            for detuning in (-0.10, -0.05, 0.0, 0.05, 0.10):
                factor = 1.0 + detuning
                passages = emulate_tmd_campaign(
                    scenario, [hslm_a(name)] * args.seeds, [speed_kmh / 3.6] * args.seeds,
                    [factor] * args.seeds, SensorModel(200.0, noise), seed=11)
                values, sigmas = [], []
                for p in passages:
                    exit_s = p.entry_time_s + (p.train.length_m + span) / p.speed_m_per_s
                    start = time.perf_counter()
                    fit = fit_tmd_decay(p.time_s, p.acceleration_m_per_s2, exit_s, design)
                    fit_s.append(time.perf_counter() - start)
                    if fit.status == IDENTIFIED:
                        values.append(fit.frequency_ratio)
                        sigmas.append(fit.frequency_ratio_sigma)
                start = time.perf_counter()
                time_history(design, passages[0].train,
                             passages[0].speed_m_per_s, passages[0].time_s - 10.0)
                solve_s.append(time.perf_counter() - start)
                if not values:
                    print(f'HSLM-{name:<5} {noise:>6.2f} {100 * detuning:>+10.0f} '
                          f'{0:>3}/{args.seeds:<3}')
                    continue
                v, s = np.array(values), np.array(sigmas)
                pull = (v - factor) / s
                print(f'HSLM-{name:<5} {noise:>6.2f} {100 * detuning:>+10.0f} '
                      f'{v.size:>3}/{args.seeds:<3} {np.mean(v) - factor:>+8.4f} '
                      f'{np.std(v):>7.4f} {np.mean(s):>7.4f} {np.std(pull):>7.2f} '
                      f'{np.mean(np.abs(pull) < 1):>6.2f} {np.mean(np.abs(pull) < 3):>6.2f}')
    print(f'cost: one two-mode fit {1e3 * np.median(fit_s):.0f} ms (median), one exact time '
          f'history of the passage {1e3 * np.median(solve_s):.0f} ms: ratio '
          f'{np.median(fit_s) / np.median(solve_s):.1f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
