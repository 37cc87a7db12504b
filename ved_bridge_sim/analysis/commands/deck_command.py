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

"""``ved-bridge deck``: envelope of exact peaks on a continuous deck, at every sensor."""

from __future__ import annotations

import argparse
import time

import numpy as np

from .common import (add_out_argument, add_speed_arguments, file_part, note, Outputs,
                     trains_from_args, write_csv, write_json)

from ...config_files import resolve_config_file
from ...physics import eurocode
from ...physics.continuous_beam import load_deck_file
from ...physics.deck_solver import deck_batch_peaks
from ...physics.plausibility import check_sweep_work
from ...physics.sweep import default_speeds_kmh
from ...physics.trains import STANDARD_SETS, standard_trains
from ...physics.units import KMH_PER_M_PER_S


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``deck``."""
    parser.add_argument('--deck', required=True,
                        help='deck file (YAML: spans_m, bending_stiffness_n_m2, '
                             'mass_per_length_kg_per_m, ...; a path or a name in config/, '
                             'e.g. deck_two_span.yaml)')
    parser.add_argument('--train', action='append', default=None,
                        help='train name (HSLM-A8, HSLM-B15-3.00, AVE_S103) or train file; '
                             'repeat for several (default: the --trains set)')
    parser.add_argument('--trains', choices=STANDARD_SETS, default=None,
                        help='HSLM set as for sweep (auto: EN 1991-2 Table 6.4 on the shortest '
                             'span; default auto, or none with --train)')
    add_speed_arguments(parser)
    parser.add_argument('--track-form', choices=eurocode.TRACK_FORMS, default='ballasted',
                        help='acceleration limit 3.5 (ballasted) or 5 m/s^2 (direct fastening)')
    parser.add_argument('--quiet', action='store_true', help='no progress on stderr')
    add_out_argument(parser, 'results/deck')


def run(args: argparse.Namespace) -> int:
    """Compute the envelope per sensor, print maxima, convergence and verdicts, write CSV/JSON."""
    if args.max_kmh < args.min_kmh:
        raise ValueError(f'--max-kmh {args.max_kmh:g} is below --min-kmh {args.min_kmh:g}')
    spec = load_deck_file(resolve_config_file(args.deck, 'deck file'))
    deck = spec.deck_modes()
    named = trains_from_args(args.train) if args.train else []
    standard = (standard_trains(min(spec.spans_m), args.trains or 'auto')
                if args.trains or not args.train else [])
    trains = standard + named
    speeds_kmh = default_speeds_kmh(args.min_kmh, args.max_kmh, args.step_kmh)
    # the work of the sweep's bound, each axle counted once per break it crosses
    check_sweep_work(speeds_kmh.size, deck.n_modes,
                     max(t.n_axles for t in trains) * deck.breaks_m.size, 'deck')
    if not args.quiet:
        note(f'deck: {len(trains)} trains x {speeds_kmh.size} speeds x '
             f'{deck.sensor_positions_m.size} sensors, {deck.n_modes} modes')
    started = time.perf_counter()
    peaks = deck_batch_peaks(deck, trains, speeds_kmh / KMH_PER_M_PER_S)
    n_more = max(2 * deck.n_modes, deck.n_modes + 2)
    more = spec.deck_modes(n_more)
    acc = peaks.peak_acceleration_m_per_s2                      # (T, S, R)
    disp = peaks.peak_displacement_m
    maxima = []
    for r, sensor in enumerate(deck.sensor_positions_m):
        k, j = np.unravel_index(np.argmax(acc[:, :, r]), acc.shape[:2])
        train, speed_kmh, value = trains[k], float(speeds_kmh[j]), float(acc[k, j, r])
        fine = np.arange(max(speed_kmh - args.step_kmh, 1e-3),
                         speed_kmh + args.step_kmh + 0.5 * args.refine_step_kmh,
                         args.refine_step_kmh)
        refined = deck_batch_peaks(deck, [train], fine / KMH_PER_M_PER_S)
        at = int(np.argmax(refined.peak_acceleration_m_per_s2[0, :, r]))
        if refined.peak_acceleration_m_per_s2[0, at, r] > value:
            speed_kmh = float(fine[at])
            value = float(refined.peak_acceleration_m_per_s2[0, at, r])
        converged = deck_batch_peaks(more, [train], [speed_kmh / KMH_PER_M_PER_S])
        kd, jd = np.unravel_index(np.argmax(disp[:, :, r]), disp.shape[:2])
        maxima.append({
            'sensor_m': float(sensor), 'train': train.name, 'speed_kmh': speed_kmh,
            'peak_acceleration_m_per_s2': value,
            'more_modes': n_more,
            'peak_acceleration_more_modes_m_per_s2':
                float(converged.peak_acceleration_m_per_s2[0, 0, r]),
            'peak_displacement_m': float(disp[kd, jd, r]),
            'displacement_train': trains[kd].name,
            'displacement_speed_kmh': float(speeds_kmh[jd])})
    elapsed_s = time.perf_counter() - started
    limit = eurocode.acceleration_limit_m_per_s2(args.track_form)
    breaks = deck.breaks_m
    spans = []
    for p, length in enumerate(deck.span_lengths_m):
        inside = [m for m in maxima
                  if min(int(np.searchsorted(breaks, m['sensor_m'], side='right')) - 1,
                         len(deck.span_lengths_m) - 1) == p]
        worst = max((m['peak_acceleration_m_per_s2'] for m in inside), default=None)
        spans.append({'span': p + 1, 'length_m': float(length),
                      'peak_acceleration_m_per_s2': worst,
                      'acceleration_limit_m_per_s2': limit,
                      'verdict': ('no sensor' if worst is None
                                  else 'pass' if worst <= limit else 'FAIL (acceleration)')})
    print(f'# {deck.name}: spans {" + ".join(f"{s:g}" for s in deck.span_lengths_m)} m, '
          f'{deck.n_modes} modes ({args_modes(spec.modes)}), frequencies '
          f'{", ".join(f"{f:.2f}" for f in deck.frequencies_hz)} Hz, damping '
          f'{100 * deck.damping_ratios[0]:.2f} % ({deck.source})')
    print(f'# {len(trains)} trains, speeds {args.min_kmh:g}..{args.max_kmh:g} km/h at '
          f'{args.step_kmh:g} km/h, maxima refined to {args.refine_step_kmh:g} km/h; '
          f'{elapsed_s:.1f} s')
    print(f'{"sensor m":>8s} {"train":13s} {"at km/h":>8s} {"a_max m/s^2":>12s} '
          f'{f"with {n_more} modes":>14s} {"w_max mm":>9s}')
    for m in maxima:
        print(f'{m["sensor_m"]:8.2f} {m["train"]:13s} {m["speed_kmh"]:8.1f} '
              f'{m["peak_acceleration_m_per_s2"]:12.3f} '
              f'{m["peak_acceleration_more_modes_m_per_s2"]:14.3f} '
              f'{1e3 * m["peak_displacement_m"]:9.3f}')
    for s in spans:
        value = ('-' if s['peak_acceleration_m_per_s2'] is None
                 else f'{s["peak_acceleration_m_per_s2"]:.3f}')
        print(f'span {s["span"]} ({s["length_m"]:g} m): a_max {value} m/s^2, limit '
              f'{limit:g} m/s^2 ({args.track_form}, EN 1990 A2.4.4.2.1(4)P): {s["verdict"]}')
    rows = [(trains[k].name, float(speeds_kmh[j]), float(x),
             float(acc[k, j, r]), float(peaks.time_of_peak_acceleration_s[k, j, r]),
             float(disp[k, j, r]), float(peaks.time_of_peak_displacement_s[k, j, r]))
            for k in range(len(trains)) for j in range(speeds_kmh.size)
            for r, x in enumerate(deck.sensor_positions_m)]
    stem = f'deck_{file_part(deck.name)}'
    with Outputs(args.out) as outputs:
        outputs.write(f'{stem}.csv', lambda path: write_csv(
            path, ['train', 'speed_kmh', 'sensor_m', 'peak_acceleration_m_per_s2',
                   'time_of_peak_acceleration_s', 'peak_displacement_m',
                   'time_of_peak_displacement_s'], rows))
        outputs.write(f'{stem}.json', lambda path: write_json(path, {
            'deck': deck.name, 'source': deck.source,
            'span_lengths_m': deck.span_lengths_m, 'frequencies_hz': deck.frequencies_hz,
            'modal_masses_kg': deck.modal_masses_kg, 'damping_ratios': deck.damping_ratios,
            'sensor_positions_m': deck.sensor_positions_m, 'n_modes': deck.n_modes,
            'convergence_modes': n_more, 'track_form': args.track_form,
            'speeds_kmh': [args.min_kmh, args.max_kmh, args.step_kmh],
            'trains': [t.name for t in trains], 'maxima': maxima, 'spans': spans}))
        for path in outputs.commit():
            print(f'wrote {path}')
    return 0


def args_modes(modes: object) -> str:
    """Describe the file's mode choice."""
    return ('up to max(30 Hz, 1.5 n0, n3), EN 1990 A2.4.4.2.1(4)P' if modes == 'eurocode'
            else f'{modes} asked')
