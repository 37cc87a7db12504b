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

"""``ved-bridge sweep``: envelope of exact peaks over trains x speeds, with Eurocode checks."""

from __future__ import annotations

import argparse
import math
import time

from .common import (add_interaction_arguments, add_out_argument, add_scenario_arguments,
                     add_speed_arguments, file_part, note, Outputs, scenario_from_args,
                     trains_from_args, vehicle_from_args, write_csv, write_json)

from ...physics import eurocode
from ...physics.convergence import (converged_modes, CONVERGENCE_TOLERANCE,
                                    DEFAULT_CONVERGENCE_TOLERANCE, eurocode_cutoff_peaks,
                                    maxima_convergence)
from ...physics.interaction import compile_notice
from ...physics.plausibility import arg_type, check_sweep_work, INTERACTION_PASSAGES
from ...physics.sweep import (comfort_rows, compliance, default_speeds_kmh, envelope,
                              interaction_compliance, interaction_envelope, interaction_work)
from ...physics.trains import STANDARD_SETS, standard_trains
from ...physics.units import KMH_PER_M_PER_S


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``sweep``."""
    add_scenario_arguments(parser, converged=True)
    parser.add_argument('--convergence-tolerance',
                        type=arg_type(CONVERGENCE_TOLERANCE, '--convergence-tolerance'),
                        default=DEFAULT_CONVERGENCE_TOLERANCE,
                        help='with --modes converged: the relative change of the worst '
                             "passage's peak acceleration below which two more modes count "
                             f'as converged (default {DEFAULT_CONVERGENCE_TOLERANCE:g})')
    parser.add_argument('--train', action='append', default=None,
                        help='train name (HSLM-A8, HSLM-B15-3.00, AVE_S103) or train file; '
                             'repeat for several (default: the --trains set)')
    parser.add_argument('--trains', choices=STANDARD_SETS, default=None,
                        help='HSLM set: auto (EN 1991-2 Table 6.4: HSLM-A for L >= 7 m, the '
                             'HSLM-B family N = 10..20 x d = 2.5..3.5 m for L < 7 m), hslm-a, '
                             'hslm-b or both (default auto, or none with --train)')
    add_speed_arguments(parser)
    parser.add_argument('--track-form', choices=eurocode.TRACK_FORMS, default='ballasted',
                        help='acceleration limit 3.5 (ballasted) or 5 m/s^2 (direct fastening)')
    parser.add_argument('--quiet', action='store_true', help='no progress on stderr')
    add_interaction_arguments(parser)
    add_out_argument(parser, 'results/sweep')


def run(args: argparse.Namespace) -> int:
    """Compute the envelope, print maxima and verdicts, write CSV, JSON and PNG."""
    if args.max_kmh < args.min_kmh:
        raise ValueError(f'--max-kmh {args.max_kmh:g} is below --min-kmh {args.min_kmh:g}')
    choice = scenario_from_args(args)
    vehicle = vehicle_from_args(args, choice.scenario)
    span_m = choice.scenario.bridge.span_m
    named = trains_from_args(args.train) if args.train else []
    standard = (standard_trains(span_m, args.trains or 'auto')
                if args.trains or not args.train else [])
    trains = [choice.scenario.deck_loads(t) for t in standard + named]
    outputs = Outputs(args.out)
    speeds = default_speeds_kmh(args.min_kmh, args.max_kmh, args.step_kmh)
    check_sweep_work(speeds.size, choice.scenario.n_modes,
                     max(t.n_axles * (2 if t.patch_length_m else 1) for t in trains))
    if vehicle is not None:
        work = interaction_work(len(trains), speeds.size, args.refine_step_kmh, args.step_kmh)
        if work > INTERACTION_PASSAGES.high:
            raise ValueError(
                f'--interaction: {len(trains)} trains x {speeds.size} speeds (+ refinement) is '
                f'{work} passages (about 5 ms each compiled, 0.5 s on scipy); the limit is '
                f'{INTERACTION_PASSAGES.high:g}: raise --step-kmh, narrow --min-kmh/--max-kmh '
                f'or name fewer --train')
    system = choice.scenario.solver_system()
    started = time.perf_counter()
    result = envelope(system, trains, speeds, args.refine_step_kmh,
                      progress=None if args.quiet else note)
    moving_force_s = time.perf_counter() - started
    rows = compliance(result, system.bridge.span_m, args.track_form)
    print(f'# {choice.summary}')
    for line in system.bridge.deck_checks().lines():
        print(f'# {line}')
    print(f'# speeds {args.min_kmh:g}..{args.max_kmh:g} km/h at {args.step_kmh:g} km/h, maxima '
          f'refined to {args.refine_step_kmh:g} km/h; first frequency '
          f'{system.first_frequency_hz:.3f} Hz')
    # each train's maximum solved again with max(2 N, N + 2) modes: a passage per train
    started = time.perf_counter()
    by_name = {t.name: t for t in trains}
    checks = {c.train: c for c in maxima_convergence(choice.scenario, by_name, result.maxima)}
    worst = result.worst('acceleration')
    converged = None
    if args.modes == 'converged':
        converged = converged_modes(choice.scenario, by_name[worst.train],
                                    worst.speed_kmh / KMH_PER_M_PER_S,
                                    args.convergence_tolerance)
    cutoff = eurocode_cutoff_peaks(choice.scenario, by_name[worst.train],
                                   worst.speed_kmh / KMH_PER_M_PER_S)
    convergence_s = time.perf_counter() - started
    more_modes = next(iter(checks.values())).convergence.more_modes
    more_label = f'a {more_modes} modes'
    print(f'{"train":13s} {"a_max m/s^2":>12s} {"at km/h":>8s} {"w_max mm":>9s} {"at km/h":>8s}'
          f'  {more_label:>12s} {"change":>8s}  verdict')
    for row in rows:
        verdict = 'pass' if row.passes else (
            'FAIL (acceleration)' if not row.acceleration_ok else 'FAIL (displacement)')
        check = checks[row.train].convergence
        print(f'{row.train:13s} {row.peak_acceleration_m_per_s2:12.3f} '
              f'{row.speed_of_peak_acceleration_kmh:8.1f} {1e3 * row.peak_displacement_m:9.3f} '
              f'{row.speed_of_peak_displacement_kmh:8.1f}  '
              f'{check.more_peaks.peak_acceleration_m_per_s2:12.3f} '
              f'{_percent(check.acceleration_change):>8s}  {verdict}')
    worst_check = checks[worst.train].convergence
    print(f'worst: {worst.train} {worst.value:.3f} m/s^2 at {worst.speed_kmh:.1f} km/h '
          f'(limit {rows[0].acceleration_limit_m_per_s2:g} m/s^2); with {more_modes} modes '
          f'{worst_check.more_peaks.peak_acceleration_m_per_s2:.3f} m/s^2 '
          f'({_percent(worst_check.acceleration_change)})')
    if converged is not None:
        print(converged.summary())
    if cutoff is not None:
        beside = ''
        if converged is not None:
            below = cutoff.cutoff_peaks.peak_acceleration_m_per_s2 / converged.peak - 1.0
            beside = f'; {100 * below:+.2f} % from the converged {converged.n_modes} modes'
        print(cutoff.summary() + beside)
    print(f'# mode convergence: {_passages(checks, converged, cutoff)} passages in '
          f'{convergence_s:.3f} s beside the envelope of {moving_force_s:.3f} s')
    coupled = None
    if vehicle is not None:
        if compile_notice():
            note(compile_notice())
        coupled = interaction_envelope(system, trains, speeds, vehicle, args.refine_step_kmh,
                                       progress=None if args.quiet else note)
        _print_interaction(coupled, result, system.bridge.span_m, args, moving_force_s)
    stem = (f'sweep_{file_part(system.bridge.name)}_'
            f'{"veds" if choice.scenario.retrofit else "bare"}')
    grid_rows = []
    for k, name in enumerate(result.train_names):
        for j, speed in enumerate(result.speeds_kmh.tolist()):
            grid_rows.append((name, speed, float(result.peak_acceleration_m_per_s2[k, j]),
                              float(result.peaks.time_of_peak_acceleration_s[k, j]),
                              float(result.peak_displacement_m[k, j]),
                              float(result.peaks.time_of_peak_displacement_s[k, j])))
    with outputs:
        outputs.write(f'{stem}.csv', lambda path: write_csv(
            path, ['train', 'speed_kmh', 'peak_acceleration_m_per_s2',
                   'time_of_peak_acceleration_s', 'peak_displacement_m',
                   'time_of_peak_displacement_s'], grid_rows))
        outputs.write(f'{stem}.json', lambda path: write_json(path, {
            'scenario': choice.summary, 'convention': choice.convention,
            'first_frequency_hz': system.first_frequency_hz,
            'total_damping_ratio': system.total_damping_ratio,
            'maxima': [m.__dict__ for m in result.maxima],
            'resonance_speeds_kmh': result.resonance_speeds_kmh,
            'compliance': [dict(r.__dict__, passes=r.passes) for r in rows],
            'mode_convergence': _convergence_json(checks, worst.train, converged, cutoff,
                                                  convergence_s),
            **({} if coupled is None else {'interaction': _interaction_json(
                coupled, system.bridge.span_m, args)})}))
        convergence_rows = [list(c.as_dict().values()) for c in checks.values()]
        outputs.write(f'{stem}_maxima.csv', lambda path: write_csv(
            path, list(next(iter(checks.values())).as_dict()), convergence_rows))
        if coupled is not None:
            coupled_rows = [
                (name, speed, float(coupled.peak_acceleration_m_per_s2[k, j]),
                 float(coupled.peak_displacement_m[k, j]),
                 float(coupled.peak_body_acceleration_m_per_s2[k, j]))
                for k, name in enumerate(coupled.train_names)
                for j, speed in enumerate(coupled.speeds_kmh.tolist())]
            outputs.write(f'{stem}_interaction.csv', lambda path: write_csv(
                path, ['train', 'speed_kmh', 'peak_acceleration_m_per_s2', 'peak_displacement_m',
                       'peak_body_acceleration_m_per_s2'], coupled_rows))
        if not args.no_plots:
            from ..plots import plot_envelope

            names = list(result.train_names)
            for quantity, values, scale, label, limit in (
                    ('acceleration', result.peak_acceleration_m_per_s2, 1.0,
                     'peak acceleration [m/s$^2$]', rows[0].acceleration_limit_m_per_s2),
                    ('displacement', result.peak_displacement_m, 1e3, 'peak displacement [mm]',
                     1e3 * rows[0].displacement_limit_m)):
                curves = {n: scale * values[k] for k, n in enumerate(names)}
                if coupled is not None:        # the same grid, with interaction
                    vbi = (coupled.peak_acceleration_m_per_s2 if quantity == 'acceleration'
                           else coupled.peak_displacement_m)
                    curves.update({f'{n} (interaction)': scale * vbi[k]
                                   for k, n in enumerate(names)})
                outputs.write(f'{stem}_{quantity}.png', lambda path, curves=curves,
                              label=label, limit=limit: plot_envelope(
                                  result.speeds_kmh, curves, path, label,
                                  title=choice.summary, limit=limit,
                                  resonance_speeds_kmh=result.resonance_speeds_kmh))
        for path in outputs.commit():
            note(f'wrote {path}')
    return 0


def _percent(change: float) -> str:
    return 'n/a' if math.isnan(change) else f'{100 * change:+.2f} %'


def _passages(checks: dict, converged, cutoff) -> int:
    count = len(checks) + (0 if converged is None else len(converged.mode_counts))
    return count + (0 if cutoff is None else 2)


def _convergence_json(checks: dict, worst_train: str, converged, cutoff,
                      seconds: float) -> dict:
    """Return the maxima with more modes, the converged count and the Eurocode cut-off."""
    return {
        'maxima': [c.as_dict() for c in checks.values()],
        'worst': checks[worst_train].as_dict(),
        'converged': None if converged is None else {
            'n_modes': converged.n_modes, 'tolerance': converged.tolerance,
            'mode_counts': list(converged.mode_counts),
            'peak_acceleration_m_per_s2': list(converged.peak_acceleration_m_per_s2),
            'change': converged.change},
        'eurocode_cutoff': None if cutoff is None else {
            'cutoff_frequency_hz': cutoff.cutoff_frequency_hz,
            'n_modes': cutoff.cutoff_modes,
            'peak_acceleration_m_per_s2': cutoff.cutoff_peaks.peak_acceleration_m_per_s2,
            'peak_displacement_m': cutoff.cutoff_peaks.peak_displacement_m,
            'acceleration_change': cutoff.acceleration_change},
        'seconds': seconds,
    }


def _print_interaction(coupled, result, span_m: float, args: argparse.Namespace,
                       moving_force_s: float) -> None:
    """Print the interaction table: deck verdict beside car-body comfort and deflection comfort."""
    deck = interaction_compliance(coupled, span_m, args.track_form)
    comfort = comfort_rows(coupled, span_m, args.comfort_level)
    vehicle = coupled.vehicle
    print(f'# interaction: {vehicle.name} ({vehicle.source}); DOP853, rtol {coupled.rtol:g}, '
          f'{coupled.passages} passages')
    print(f'{"train":10s} {"a_max MF":>9s} {"a_max VBI":>10s} {"at km/h":>8s} {"w_max mm":>9s} '
          f'{"b_v m/s^2":>10s} {"at km/h":>8s}  {"deck":19s} {"car body":14s} deflection '
          f'({args.comfort_level})')
    for row, fit, moving in zip(deck, comfort, compliance(result, span_m, args.track_form)):
        verdict = 'pass' if row.passes else (
            'FAIL (acceleration)' if not row.acceleration_ok else 'FAIL (displacement)')
        print(f'{row.train:10s} {moving.peak_acceleration_m_per_s2:9.3f} '
              f'{row.peak_acceleration_m_per_s2:10.3f} {row.speed_of_peak_acceleration_kmh:8.1f} '
              f'{1e3 * row.peak_displacement_m:9.3f} {fit.peak_body_acceleration_m_per_s2:10.3f} '
              f'{fit.speed_of_peak_body_acceleration_kmh:8.1f}  {verdict:19s} {fit.level:14s} '
              f'{fit.deflection.verdict()}')
    per_train = sum(coupled.seconds_per_train) / len(coupled.seconds_per_train)
    print(f'time per envelope: {per_train:.1f} s per train with interaction '
          f'({per_train / max(1, coupled.passages / len(coupled.train_names)):.2f} s per '
          f'passage), {moving_force_s / len(coupled.train_names):.3f} s per train with moving '
          f'forces (exact solver), ratio '
          f'{per_train / max(moving_force_s / len(coupled.train_names), 1e-9):.0f}')


def _interaction_json(coupled, span_m: float, args: argparse.Namespace) -> dict:
    return {
        'vehicle': coupled.vehicle.__dict__, 'method': 'DOP853', 'rtol': coupled.rtol,
        'passages': coupled.passages, 'seconds_per_train': list(coupled.seconds_per_train),
        'maxima': [m.__dict__ for m in coupled.maxima],
        'compliance': [dict(r.__dict__, passes=r.passes)
                       for r in interaction_compliance(coupled, span_m, args.track_form)],
        'comfort': [{'train': r.train,
                     'peak_body_acceleration_m_per_s2': r.peak_body_acceleration_m_per_s2,
                     'speed_of_peak_body_acceleration_kmh': r.speed_of_peak_body_acceleration_kmh,
                     'level': r.level,
                     'deflection': dict(r.deflection.__dict__, passes=r.deflection.passes)}
                    for r in comfort_rows(coupled, span_m, args.comfort_level)],
    }
