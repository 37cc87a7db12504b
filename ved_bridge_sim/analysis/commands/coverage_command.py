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

"""``ved-bridge coverage``: whether the HSLM-A trains envelope the real trains on this deck."""

from __future__ import annotations

import argparse

from .common import (add_out_argument, add_scenario_arguments, add_speed_arguments, file_part,
                     note, Outputs, scenario_from_args, trains_from_args, write_csv)

from ...physics.plausibility import check_sweep_work
from ...physics.sweep import default_speeds_kmh, hslm_coverage
from ...physics.trains import hslm_a_trains, real_train_names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``coverage``."""
    add_scenario_arguments(parser)
    parser.add_argument('--train', action='append', default=None,
                        help='train name or file to compare; repeat for several (default: the '
                             f'shipped real trains, {", ".join(real_train_names())})')
    add_speed_arguments(parser, refine=False)
    add_out_argument(parser, 'results/coverage')


def run(args: argparse.Namespace) -> int:
    """Print the coverage table (train / HSLM-A envelope, speed by speed) and write a CSV."""
    if args.max_kmh < args.min_kmh:
        raise ValueError(f'--max-kmh {args.max_kmh:g} is below --min-kmh {args.min_kmh:g}')
    choice = scenario_from_args(args)
    scenario = choice.scenario
    trains = [scenario.deck_loads(t) for t in trains_from_args(args.train or real_train_names())]
    reference = [scenario.deck_loads(t) for t in hslm_a_trains()]
    speeds = default_speeds_kmh(args.min_kmh, args.max_kmh, args.step_kmh)
    check_sweep_work(speeds.size, scenario.n_modes,
                     max(t.n_axles * (2 if t.patch_length_m else 1) for t in trains + reference))
    system = scenario.solver_system()
    rows = hslm_coverage(system, trains, speeds, reference)
    print(f'# {choice.summary}')
    print(f'# speeds {args.min_kmh:g}..{args.max_kmh:g} km/h at {args.step_kmh:g} km/h; '
          f'ratios train / HSLM-A envelope (A1..A10) at the same speed')
    print('# a, w: maxima over the speeds [m/s^2, mm]; max/max: train maximum / envelope '
          'maximum; at v: the largest ratio train / envelope at one speed, and that speed')
    print(f'{"train":13s} {"a_max":>7s} {"at km/h":>7s} {"env a":>7s} {"a max/max":>9s} '
          f'{"a at v":>7s} {"km/h":>6s} {"w_max":>6s} {"env w":>6s} {"w max/max":>9s} '
          f'{"w at v":>7s} {"km/h":>6s}  verdict')
    for r in rows:
        verdict = ('covered' if r.covered else 'NOT covered') + (
            ', at every speed' if r.covered_at_every_speed else ', not at every speed')
        print(f'{r.train:13s} {r.peak_acceleration_m_per_s2:7.3f} '
              f'{r.speed_of_peak_acceleration_kmh:7.1f} {r.envelope_acceleration_m_per_s2:7.3f} '
              f'{r.acceleration_ratio_of_maxima:9.3f} {r.acceleration_ratio_at_speed:7.3f} '
              f'{r.speed_of_acceleration_ratio_kmh:6.1f} {1e3 * r.peak_displacement_m:6.3f} '
              f'{1e3 * r.envelope_displacement_m:6.3f} {r.displacement_ratio_of_maxima:9.3f} '
              f'{r.displacement_ratio_at_speed:7.3f} {r.speed_of_displacement_ratio_kmh:6.1f}  '
              f'{verdict}')
    outputs = Outputs(args.out)
    stem = f'coverage_{file_part(system.bridge.name)}'
    fields = list(rows[0].__dict__)
    with outputs:
        outputs.write(f'{stem}.csv', lambda path: write_csv(
            path, fields + ['covered', 'covered_at_every_speed'],
            [tuple(getattr(r, f) for f in fields) + (r.covered, r.covered_at_every_speed)
             for r in rows]))
        for path in outputs.commit():
            note(f'wrote {path}')
    return 0
