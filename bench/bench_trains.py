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
Benchmark: what HSLM-B, the track's load distribution and the coverage check cost per envelope.

In one run, with the same deck and speeds (100..420 km/h at 1 km/h, maxima refined to
0.1 km/h, as ``ved-bridge sweep``): the HSLM-A envelope of the paper's bridge 2 (9.7 m) with
point loads (the baseline), with the loads over three sleepers and with the sleepers' loads
spread through 0.4 m of ballast; the HSLM-B family (121 trains) on a 5 m slab; the coverage
check of the real trains. Prints best and worst of the repeats, the ratio of each best time to
the baseline's and, for bridge 2, the envelope maxima (the effect of the distribution).

    nice -n 19 .venv/bin/python bench/bench_trains.py [--repeat 3] [--backend numba]
"""

import argparse
import time

from ved_bridge_sim.physics.bridge import Bridge
from ved_bridge_sim.physics.scenario import paper_scenario, Scenario
from ved_bridge_sim.physics.sweep import default_speeds_kmh, envelope, hslm_coverage
from ved_bridge_sim.physics.track import LoadDistribution
from ved_bridge_sim.physics.trains import (hslm_a_trains, hslm_b_trains, real_train,
                                           real_train_names)


def timed(repeat, function):
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return min(times), max(times), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()
    speeds = default_speeds_kmh()
    system = paper_scenario('paper_bridge_2', with_dampers=False).modal_system()
    tracks = {'point loads': LoadDistribution(),
              'sleepers a = 0.6 m': LoadDistribution('sleepers', 0.6),
              'sleepers + ballast 0.4 m': LoadDistribution('sleepers_ballast', 0.6, 0.4)}
    envelope(system, hslm_a_trains()[:1], speeds[:3])           # compile / warm the caches
    print(f'bridge 2 (9.7 m, first mode), HSLM-A1..A10 x {speeds.size} speeds, refined')
    print(f'{"loads":26s} {"best s":>7s} {"worst s":>7s} {"ratio":>6s} {"a_max m/s^2":>11s} '
          f'{"w_max mm":>8s}  worst train')
    base = None
    for label, track in tracks.items():
        trains = [track.apply(t) for t in hslm_a_trains()]
        best, worst, result = timed(args.repeat, lambda: envelope(system, trains, speeds))
        base = base or best
        top, disp = result.worst('acceleration'), result.worst('displacement')
        print(f'{label:26s} {best:7.3f} {worst:7.3f} {best / base:6.2f} {top.value:11.3f} '
              f'{1e3 * disp.value:8.3f}  {top.train} at {top.speed_kmh:.1f} km/h')
    slab = Scenario(Bridge(span_m=5.0, bending_stiffness_n_m2=1.2e9,
                           mass_per_length_kg_per_m=12000.0, damping_ratio=0.02,
                           name='slab_5m')).modal_system()
    family = hslm_b_trains()
    best, worst, _ = timed(args.repeat, lambda: envelope(slab, family, speeds))
    print(f'HSLM-B family ({len(family)} trains), 5 m slab: best {best:.3f} s, worst '
          f'{worst:.3f} s, ratio to the HSLM-A baseline {best / base:.2f}')
    reals = [real_train(name) for name in real_train_names()]
    best, worst, _ = timed(args.repeat, lambda: hslm_coverage(system, reals, speeds))
    print(f'coverage of {", ".join(real_train_names())} (HSLM-A envelope included), bridge '
          f'2: best {best:.3f} s, worst {worst:.3f} s, ratio {best / base:.2f}')


if __name__ == '__main__':
    main()
