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
``ved-bridge optimise``: the damper layout maximising xi_T (Fig 3, Table 3), then the sizing.

The layout search moves the scenario's dampers over x in [0, --position-max-m] and theta in
[pi/4, pi/2]; ``--size`` then finds the smallest N_d (multiple of 4) and shear area A meeting the
acceleration limit over the HSLM trains of the span (all HSLM-A for L >= 7 m, the HSLM-B family
below, EN 1991-2 Table 6.4; loads spread by the scenario's track) up to
``--max-design-speed-kmh``, with the layout fixed
at the scenario's (the paper's Table 3 for a preset) and the scenario's damper model
(``--model fractional`` sizes with the fractional damper of Eq 6). The layout map itself is
Eq 10's: both models' damper terms grow with sum(phi_1^2) (Eq 9), so the same x, theta maximise
either. ``--compare-retrofits`` compares the retrofit families on a paper preset instead: the
bare deck, its VEDs, a Den Hartog TMD and linear fluid viscous dampers on the VEDs' mounts,
one row each (:func:`...physics.retrofit_comparison.compare_retrofits`), a CSV and a plot.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from .common import (add_out_argument, add_scenario_arguments, file_part, note, Outputs,
                     positive_speed_kmh, progress_printer, scenario_from_args, write_csv,
                     write_json)

from ...physics import eurocode
from ...physics.dampers import symmetric_retrofit
from ...physics.optimise import damping_map, POSITION_MAX_M, size_dampers
from ...physics.plausibility import (arg_type, check_sweep_work, DAMPER_COUNT,
                                     DAMPER_POSITION_M, GRID_NODES, SHEAR_AREA_M2)
from ...physics.retrofit_comparison import (compare_retrofits,
                                            DEFAULT_FLUID_COEFFICIENT_N_S_PER_M,
                                            DEFAULT_TMD_MASS_RATIO)
from ...physics.trains import standard_trains

SIZING_MIN_SPEED_KMH = 100.0     # the sizing sweep: 100 km/h up, 1 km/h apart
# Table 3, for the picture.
PAPER_OPTIMUM = {'paper_bridge_1': (2.4, 1.05), 'paper_bridge_2': (0.776, 1.13)}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``optimise``."""
    add_scenario_arguments(parser)
    parser.add_argument('--position-max-m', type=arg_type(DAMPER_POSITION_M, 'position_max_m'),
                        default=POSITION_MAX_M,
                        help='largest distance x of a damper from its support [m] (default 2.5; '
                             "the paper's Table 3 is the optimum of x <= 0.08 L)")
    parser.add_argument('--grid', type=arg_type(GRID_NODES), default=101,
                        help='grid nodes along x and theta for the map (default 101)')
    parser.add_argument('--size', action='store_true',
                        help='also find the smallest N_d and A meeting the acceleration limit')
    parser.add_argument('--max-design-speed-kmh', type=positive_speed_kmh, default=420.0,
                        help='highest speed of the sizing sweep [km/h] (default 420)')
    parser.add_argument('--track-form', choices=eurocode.TRACK_FORMS, default='ballasted',
                        help='acceleration limit 3.5 (ballasted) or 5 m/s^2 (direct fastening)')
    parser.add_argument('--max-dampers', type=arg_type(DAMPER_COUNT, 'max_dampers'), default=16,
                        help='largest N_d tried by the sizing (default 16)')
    parser.add_argument('--max-shear-area-m2',
                        type=arg_type(SHEAR_AREA_M2, 'max_shear_area_m2'), default=0.2,
                        help='largest shear area of one damper [m^2] (default 0.2)')
    parser.add_argument('--compare-retrofits', action='store_true',
                        help='compare VEDs, a Den Hartog TMD and linear fluid dampers on a paper '
                             'preset (one row each, a CSV and an envelope plot) instead of the '
                             'layout map')
    parser.add_argument('--tmd-mass-ratio', type=_mass_ratio, default=DEFAULT_TMD_MASS_RATIO,
                        help='TMD mass over the first modal mass m L / 2 for '
                             f'--compare-retrofits (default {DEFAULT_TMD_MASS_RATIO:g}) [-]')
    parser.add_argument('--fluid-damping-n-s-per-m', type=_fluid_coefficient,
                        default=DEFAULT_FLUID_COEFFICIENT_N_S_PER_M,
                        help='damping coefficient of each fluid damper for --compare-retrofits '
                             f'(default {DEFAULT_FLUID_COEFFICIENT_N_S_PER_M:g}) [N s/m]')
    parser.add_argument('--optimise-tmd', action='store_true',
                        help='with --compare-retrofits, add the TMD tuned to the trains '
                             "(TMD-opt) beside Den Hartog's")
    parser.add_argument('--quiet', action='store_true', help='no progress on stderr')
    add_out_argument(parser, 'results/optimise')


def _mass_ratio(text: str) -> float:
    value = float(text)
    if not (0.0 < value <= 0.2):
        raise argparse.ArgumentTypeError(f'tmd_mass_ratio must be in (0, 0.2], got {text!r}')
    return value


def _fluid_coefficient(text: str) -> float:
    value = float(text)
    if not (0.0 < value <= 1e9):
        raise argparse.ArgumentTypeError(f'fluid_damping_n_s_per_m must be in (0, 1e9] N s/m, '
                                         f'got {text!r}')
    return value


def compare(args: argparse.Namespace) -> int:
    """``--compare-retrofits``: the table on stdout, a CSV and the envelopes' plot."""
    if args.bridge not in ('paper_bridge_1', 'paper_bridge_2'):
        raise ValueError('--compare-retrofits compares on a paper preset (paper_bridge_1, '
                         f'paper_bridge_2), got --bridge {args.bridge!r}')
    limit = eurocode.acceleration_limit_m_per_s2(args.track_form)
    n_modes = scenario_from_args(args).scenario.n_modes       # --modes (default 1)
    result = compare_retrofits(args.bridge, args.convention or 'paper', args.tmd_mass_ratio,
                               fluid_damping_coefficient_n_s_per_m=args.fluid_damping_n_s_per_m,
                               n_modes=n_modes, acceleration_limit_m_per_s2=limit,
                               optimise_tmd=args.optimise_tmd)
    print(f'# {args.bridge}: retrofit families, HSLM-A1..A10 at '
          f'{result.speeds_kmh[0]:g}..{result.speeds_kmh[-1]:g} km/h (maxima refined), '
          f'limit {limit:g} m/s^2; cost proxy = devices x peak force x peak stroke; '
          f'{n_modes} mode(s), the critical passage with {result.rows[0].more_modes} beside')
    for line in result.table_lines():
        print(line)
    header = ['family', 'description', 'n_devices', 'added_mass_kg', 'peak_device_force_n',
              'peak_device_stroke_m', 'cost_proxy_j', 'total_damping_ratio',
              'peak_acceleration_m_per_s2', 'critical_train', 'critical_speed_kmh',
              'highest_compliant_speed_kmh', 'more_modes',
              'more_modes_peak_acceleration_m_per_s2', 'mode_convergence_acceleration_change']
    rows = [[getattr(r, name) for name in header] for r in result.rows]
    stem = f'retrofits_{file_part(args.bridge)}'
    outputs = Outputs(args.out)
    with outputs:
        outputs.write(f'{stem}.csv', lambda path: write_csv(path, header, rows))
        if not args.no_plots:
            from ..plots import plot_envelope

            outputs.write(f'{stem}.png', lambda path: plot_envelope(
                result.speeds_kmh, result.envelope_acceleration_m_per_s2, path,
                'peak acceleration over HSLM-A [m/s^2]',
                title=f'{args.bridge}: retrofit families', limit=limit))
        for path in outputs.commit():
            note(f'wrote {path}')
    return 0


def run(args: argparse.Namespace) -> int:
    """Map, optimum, optional sizing; print, write CSV, JSON and PNG."""
    if args.compare_retrofits:
        return compare(args)
    choice = scenario_from_args(args)
    outputs = Outputs(args.out)
    scenario = choice.scenario
    if scenario.retrofit is None:
        raise ValueError('optimise needs dampers: use a preset with --dampers or a scenario '
                         'file with a dampers section')
    # EN 1991-2 Table 6.4: HSLM-A for L >= 7 m, the HSLM-B family below; through the track
    design_trains = [scenario.deck_loads(t) for t in standard_trains(scenario.bridge.span_m)]
    if args.size:
        check_sweep_work(max(round(args.max_design_speed_kmh - SIZING_MIN_SPEED_KMH) + 1, 1),
                         scenario.n_modes,
                         max(t.n_axles * (2 if t.patch_length_m else 1) for t in design_trains),
                         'sizing sweep')
    bridge = scenario.bridge
    template = scenario.retrofit
    position_max = min(args.position_max_m, 0.5 * bridge.span_m)
    result = damping_map(bridge, template, scenario.linearisation, position_max, args.grid,
                         args.grid, progress=progress_printer('map', not args.quiet))
    print(f'# {choice.summary}')
    print(f'# x in [0, {position_max:g}] m, theta in [pi/4, pi/2]; N_d = {template.n_dampers}, '
          f'A = {template.shear_area_m2:g} m^2, e = {template.eccentricity_m:g} m')
    print(f'optimum (scipy L-BFGS-B): x = {result.optimum_position_m:.4f} m, theta = '
          f'{result.optimum_inclination_rad:.4f} rad, xi_T = '
          f'{100 * result.optimum_total_damping_ratio:.3f} %')
    print(f'best grid node: x = {result.grid_best_position_m:.4f} m, theta = '
          f'{result.grid_best_inclination_rad:.4f} rad, xi_T = '
          f'{100 * result.grid_best_total_damping_ratio:.3f} %')
    paper_point = PAPER_OPTIMUM.get(bridge.name)
    if paper_point is not None:
        print(f"paper's Table 3: x = {paper_point[0]:g} m, theta = {paper_point[1]:g} rad")
    data = {'scenario': choice.summary, 'convention': choice.convention,
            'optimum_position_m': result.optimum_position_m,
            'optimum_inclination_rad': result.optimum_inclination_rad,
            'optimum_total_damping_ratio': result.optimum_total_damping_ratio,
            'grid_best_position_m': result.grid_best_position_m,
            'grid_best_inclination_rad': result.grid_best_inclination_rad,
            'grid_best_total_damping_ratio': result.grid_best_total_damping_ratio}
    if args.size:
        if scenario.linearisation.imposed_total_damping_ratio is not None:
            raise ValueError('sizing needs a damper model whose damping follows N_d and A; '
                             'the scenario imposes a total damping ratio')
        mount = template.mounts[0]

        def system_for(n_dampers: int, shear_area_m2: float):
            retrofit = symmetric_retrofit(
                template.material, n_dampers, mount.position_m, mount.inclination_rad,
                shear_area_m2, template.shear_thickness_m, template.eccentricity_m,
                bridge.span_m)
            return replace(scenario, retrofit=retrofit).solver_system()   # --model too

        limit = eurocode.acceleration_limit_m_per_s2(args.track_form)
        sizing = size_dampers(system_for, args.max_design_speed_kmh, limit,
                              trains=design_trains, min_speed_kmh=SIZING_MIN_SPEED_KMH,
                              shear_area_range_m2=(0.005, args.max_shear_area_m2),
                              max_dampers=args.max_dampers,
                              progress=progress_printer('sizing', not args.quiet))
        for step in sizing.steps:
            area = ('none up to the maximum' if step.shear_area_m2 is None
                    else f'A = {step.shear_area_m2:.4f} m^2')
            print(f'sizing N_d = {step.n_dampers:2d}: {area}; worst {step.worst_train} '
                  f'{step.worst_peak_acceleration_m_per_s2:.3f} m/s^2 at '
                  f'{step.worst_speed_kmh:.1f} km/h')
        if sizing.feasible:
            print(f'sizing result: N_d = {sizing.n_dampers}, A = {sizing.shear_area_m2:.4f} m^2 '
                  f'(limit {limit:g} m/s^2 up to {args.max_design_speed_kmh:g} km/h)')
        else:
            print(f'sizing result: no N_d <= {args.max_dampers} with A <= '
                  f'{args.max_shear_area_m2:g} m^2 meets {limit:g} m/s^2 up to '
                  f'{args.max_design_speed_kmh:g} km/h')
        data['sizing'] = {'n_dampers': sizing.n_dampers, 'shear_area_m2': sizing.shear_area_m2,
                          'acceleration_limit_m_per_s2': limit,
                          'max_design_speed_kmh': args.max_design_speed_kmh,
                          'steps': [s.__dict__ for s in sizing.steps]}
    stem = f'optimise_{file_part(bridge.name)}'
    rows = [(float(theta), float(x), float(result.total_damping_ratio[q, k]))
            for q, theta in enumerate(result.inclinations_rad)
            for k, x in enumerate(result.positions_m)]
    with outputs:
        outputs.write(f'{stem}_map.csv', lambda path: write_csv(
            path, ['inclination_rad', 'position_m', 'total_damping_ratio'], rows))
        outputs.write(f'{stem}.json', lambda path: write_json(path, data))
        if not args.no_plots:
            from ..plots import plot_damping_map

            outputs.write(f'{stem}_map.png', lambda path: plot_damping_map(
                result.positions_m, result.inclinations_rad, result.total_damping_ratio,
                path, title=f'{bridge.name}: xi_T ({choice.convention})',
                optimum=(result.optimum_position_m, result.optimum_inclination_rad),
                paper_optimum=paper_point if paper_point and paper_point[0] <= position_max
                else None))
        for path in outputs.commit():
            note(f'wrote {path}')
    return 0
