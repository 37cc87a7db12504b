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

"""``ved-bridge passage``: the mid-span time history of one train passage, with exact peaks."""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from .common import (add_interaction_arguments, add_out_argument, add_scenario_arguments,
                     file_part, note, Outputs, positive_speed_kmh, scenario_from_args,
                     trains_from_args, vehicle_from_args, write_csv, write_json)

from ...physics import eurocode
from ...physics.comfort import comfort_level, deflection_comfort
from ...physics.convergence import mode_convergence
from ...physics.interaction import compile_notice, interaction_passage
from ...physics.plausibility import arg_type, HISTORY_SAMPLES, SAMPLE_RATE_HZ
from ...physics.solver import passage_duration_s, passage_peaks, time_history, TimeHistory
from ...physics.units import kmh_to_m_per_s


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``passage``."""
    add_scenario_arguments(parser)
    parser.add_argument('--train', default='HSLM-A8',
                        help='train name (HSLM-A1..A10, HSLM-B<N>-<d> e.g. HSLM-B15-3.00, '
                             'AVE_S103) or train file .yaml/.csv (default HSLM-A8)')
    parser.add_argument('--speed-kmh', type=positive_speed_kmh, required=True,
                        help='train speed [km/h]')
    parser.add_argument('--sample-rate-hz', type=arg_type(SAMPLE_RATE_HZ), default=1000.0,
                        help='sampling rate of the written history [Hz] (default 1000)')
    parser.add_argument('--with-without', action='store_true',
                        help='also compute the deck without VEDs and draw both')
    add_interaction_arguments(parser)
    add_out_argument(parser, 'results/passage')


def run(args: argparse.Namespace) -> int:
    """Compute, print the peaks, write CSV, JSON and PNG."""
    choice = scenario_from_args(args)
    vehicle = vehicle_from_args(args, choice.scenario)
    train = choice.scenario.deck_loads(trains_from_args([args.train])[0])
    speed = kmh_to_m_per_s(args.speed_kmh)
    outputs = Outputs(args.out)
    system = choice.scenario.solver_system()
    duration_s = passage_duration_s(system, train, speed)
    if duration_s * args.sample_rate_hz + 1 > HISTORY_SAMPLES.high:
        raise ValueError(
            f'{duration_s:.4g} s of history at {args.sample_rate_hz:g} Hz is '
            f'{duration_s * args.sample_rate_hz:.4g} samples; the limit is '
            f'{HISTORY_SAMPLES.high:g}: lower --sample-rate-hz or raise --speed-kmh')
    history = time_history(system, train, speed, sample_rate_hz=args.sample_rate_hz)
    peaks = passage_peaks(system, train, speed)
    span = system.bridge.span_m
    limits = {'acceleration_limit_m_per_s2': eurocode.acceleration_limit_m_per_s2('ballasted'),
              'displacement_limit_m': eurocode.displacement_limit_m(span)}
    print(f'# {choice.summary}')
    print(f'# {train.name} at {args.speed_kmh:g} km/h')
    print(f'peak acceleration {peaks.peak_acceleration_m_per_s2:.4f} m/s^2 at '
          f'{peaks.time_of_peak_acceleration_s:.4f} s (limit '
          f'{limits["acceleration_limit_m_per_s2"]:g} m/s^2)')
    print(f'peak displacement {1e3 * peaks.peak_displacement_m:.4f} mm at '
          f'{peaks.time_of_peak_displacement_s:.4f} s (limit '
          f'{1e3 * limits["displacement_limit_m"]:.2f} mm = L/600)')
    convergence = mode_convergence(choice.scenario, train, speed, peaks)
    print(convergence.summary())
    stem = (f'passage_{file_part(system.bridge.name)}_{file_part(train.name)}_'
            f'{args.speed_kmh:g}kmh')
    coupled = None
    if vehicle is not None:
        if compile_notice():
            note(compile_notice())
        started = time.perf_counter()
        coupled = interaction_passage(system, train, speed, vehicle)
        seconds = time.perf_counter() - started
        body = coupled.peak_body_acceleration_m_per_s2
        deflection = deflection_comfort(span, args.speed_kmh, coupled.peak_displacement_m,
                                        args.comfort_level)
        print(f'interaction ({vehicle.name}: {vehicle.source}; DOP853, rtol {coupled.rtol:g}, '
              f'{coupled.steps} steps, {seconds:.2f} s):')
        change = coupled.peak_acceleration_m_per_s2 / peaks.peak_acceleration_m_per_s2 - 1.0
        print(f'  peak acceleration {coupled.peak_acceleration_m_per_s2:.4f} m/s^2 at '
              f'{coupled.time_of_peak_acceleration_s:.4f} s ({100 * change:+.1f} % against '
              f'moving forces)')
        print(f'  peak displacement {1e3 * coupled.peak_displacement_m:.4f} mm at '
              f'{coupled.time_of_peak_displacement_s:.4f} s')
        if vehicle.sprung:
            print(f'  car-body acceleration {body:.4f} m/s^2 (axle '
                  f'{coupled.axle_of_peak_body_acceleration} at '
                  f'{coupled.time_of_peak_body_acceleration_s:.4f} s): comfort '
                  f'{comfort_level(body)} (EN 1990 Table A2.9: 1.0 / 1.3 / 2.0 m/s^2)')
        else:
            print('  car-body acceleration: not computed (moving-force vehicle has no body)')
        limit = ('' if not deflection.available else
                 f' <= {1e3 * deflection.deflection_limit_m:.2f} mm '
                 f'(L/{deflection.required_span_to_deflection:.0f})')
        print(f'  deflection comfort ({args.comfort_level}, Figure A2.3): '
              f'{deflection.verdict()}{limit}')
    with outputs:
        outputs.write(f'{stem}.csv', lambda path: write_csv(
            path, ['time_s', 'displacement_m', 'velocity_m_per_s', 'acceleration_m_per_s2'],
            zip(history.time_s.tolist(), history.displacement_m.tolist(),
                history.velocity_m_per_s.tolist(), history.acceleration_m_per_s2.tolist())))
        outputs.write(f'{stem}.json', lambda path: write_json(path, {
            'scenario': choice.summary, 'convention': choice.convention, 'train': train.name,
            'speed_kmh': args.speed_kmh, 'n_modes': system.n_modes,
            'total_damping_ratio': system.total_damping_ratio,
            'first_frequency_hz': system.first_frequency_hz,
            'peaks': peaks.__dict__, **limits,
            'mode_convergence': {
                'more_modes': convergence.more_modes,
                'more_modes_peaks': convergence.more_peaks.__dict__,
                'acceleration_change': convergence.acceleration_change,
                'displacement_change': convergence.displacement_change},
            **({} if coupled is None else {'interaction': _interaction_json(
                coupled, vehicle, span, args)})}))
        if coupled is not None:
            outputs.write(f'{stem}_interaction.csv', lambda path: write_csv(
                path, ['time_s', 'displacement_m', 'acceleration_m_per_s2',
                       'max_body_acceleration_m_per_s2'],
                zip(coupled.samples_time_s.tolist(), coupled.samples_displacement_m.tolist(),
                    coupled.samples_acceleration_m_per_s2.tolist(),
                    coupled.samples_body_acceleration_m_per_s2.tolist())))
        if not args.no_plots:
            from ..plots import plot_time_histories

            histories = {choice.scenario.description or 'deck': history}
            if args.with_without and choice.scenario.retrofit is not None:
                bare = choice.scenario.without_dampers().solver_system()
                histories = {'without VEDs': time_history(bare, train, speed,
                                                          sample_rate_hz=args.sample_rate_hz),
                             'with VEDs': history}
            if coupled is not None:
                histories[f'interaction ({vehicle.name})'] = TimeHistory(
                    coupled.samples_time_s, coupled.samples_displacement_m,
                    np.full(coupled.samples_time_s.size, np.nan),
                    coupled.samples_acceleration_m_per_s2, math.nan)
            outputs.write(f'{stem}.png', lambda path: plot_time_histories(
                histories, path,
                title=f'{system.bridge.name}, {train.name} at {args.speed_kmh:g} km/h',
                acceleration_limit_m_per_s2=limits['acceleration_limit_m_per_s2'],
                displacement_limit_m=limits['displacement_limit_m']))
        for path in outputs.commit():
            note(f'wrote {path}')
    return 0


def _interaction_json(coupled, vehicle, span_m: float, args: argparse.Namespace) -> dict:
    deflection = deflection_comfort(span_m, args.speed_kmh, coupled.peak_displacement_m,
                                    args.comfort_level)
    return {
        'vehicle': vehicle.__dict__, 'method': 'DOP853', 'rtol': coupled.rtol,
        'steps': coupled.steps,
        'peak_acceleration_m_per_s2': coupled.peak_acceleration_m_per_s2,
        'time_of_peak_acceleration_s': coupled.time_of_peak_acceleration_s,
        'peak_displacement_m': coupled.peak_displacement_m,
        'time_of_peak_displacement_s': coupled.time_of_peak_displacement_s,
        'peak_body_acceleration_m_per_s2': coupled.peak_body_acceleration_m_per_s2,
        'comfort_level': comfort_level(coupled.peak_body_acceleration_m_per_s2),
        'deflection_comfort': dict(deflection.__dict__, passes=deflection.passes),
    }
