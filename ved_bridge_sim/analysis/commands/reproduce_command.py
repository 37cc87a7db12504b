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
``ved-bridge reproduce``: the paper's Tables 3-8, critical speeds, xi_T and J1/J2 beside ours.

Prints every cell with the convention and its relative error, writes ``cells.csv``,
``cells.json`` and the figures into ``--out``; ``--validation FILE`` also writes the
docs/VALIDATION.md document (figures into ``--images``).
"""

from __future__ import annotations

import argparse
from contextlib import ExitStack
import math
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .common import add_out_argument, note, Outputs, write_csv, write_json

from .. import paper, reproduce

from ...physics import eurocode
from ...physics.bridge import bridge_preset
from ...physics.optimise import damping_map
from ...physics.scenario import CONVENTIONS, paper_retrofit, paper_scenario
from ...physics.solver import passage_peaks, time_history
from ...physics.sweep import envelope
from ...physics.trains import hslm_a
from ...physics.units import KMH_PER_M_PER_S


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``reproduce``."""
    parser.add_argument('--convention', choices=CONVENTIONS, default='paper',
                        help="damper reading for the tables: paper (the paper's xi_T imposed, "
                             'default), consistent, printed')
    parser.add_argument('--validation', default=None, metavar='FILE',
                        help='also write the validation document (e.g. docs/VALIDATION.md)')
    parser.add_argument('--images', default=None, metavar='DIR',
                        help='figure directory for --validation (default <FILE dir>/img)')
    parser.add_argument('--quiet', action='store_true', help='no progress on stderr')
    add_out_argument(parser, 'results/reproduce')


def _print_cells(title: str, cells) -> None:
    print(f'\n== {title}')
    width = max(len(c.row) for c in cells)
    qwidth = max(len(f'{c.quantity} [{c.unit}]') for c in cells)
    print(f'{"case":{width}s}  {"quantity":{qwidth}s} {"paper":>9s} {"ours":>9s} '
          f'{"error":>9s}  convention')
    for c in cells:
        err = '-' if not math.isfinite(c.relative_error) else f'{100 * c.relative_error:+.2f}%'
        print(f'{c.row:{width}s}  {c.quantity + " [" + c.unit + "]":{qwidth}s} {c.paper:9.4g} '
              f'{c.ours:9.4g} {err:>9s}  {c.convention}')


def _figures(outputs: Outputs, convention: str) -> dict[str, Path]:
    from .. import plots

    def save(name: str, draw: Callable[..., Any], *args: Any, **kwargs: Any) -> Path:
        """``draw(*args, path=<temporary file>, **kwargs)`` through ``outputs``."""
        return outputs.write(name, lambda path: draw(*args, path=path, **kwargs))

    files: dict[str, Path] = {}
    limit = eurocode.acceleration_limit_m_per_s2('ballasted')
    for name in paper.BRIDGES:
        bridge = bridge_preset(name)
        label = name.replace('paper_bridge_', 'bridge ')
        train = hslm_a(paper.DESIGN_TRAIN[name])
        speed_kmh = paper.CRITICAL_SPEED_KMH[name].value
        bare = paper_scenario(name, False).modal_system()
        veds = paper_scenario(name, True, convention).modal_system()
        # Fig 3
        result = damping_map(bridge, paper_retrofit(name), veds.linearisation)
        t3 = paper.TABLE_3[name]
        files[f'map_{name}'] = save(
            f'fig3_{name}.png', plots.plot_damping_map,
            result.positions_m, result.inclinations_rad, result.total_damping_ratio,
            title=f'{label}: total damping ratio (Fig 3, {convention})',
            optimum=(result.optimum_position_m, result.optimum_inclination_rad),
            paper_optimum=(t3['position_m'], t3['inclination_rad']))
        # Fig 4 / 5
        speed = speed_kmh / KMH_PER_M_PER_S
        files[f'history_{name}'] = save(
            f'history_{name}.png', plots.plot_time_histories,
            {'without VEDs': time_history(bare, train, speed),
             f'with 4 VEDs ({convention})': time_history(veds, train, speed)},
            title=f'{label}, {train.name} at {speed_kmh:g} km/h (Fig {4 if "1" in name else 5})',
            acceleration_limit_m_per_s2=limit,
            displacement_limit_m=eurocode.displacement_limit_m(bridge.span_m))
        # Fig 6 / 7 and Table 6
        env_bare = envelope(bare)
        env_veds = envelope(veds)
        k = env_bare.train_names.index(train.name)
        files[f'design_{name}'] = save(
            f'envelope_{name}_{train.name}.png', plots.plot_envelope,
            env_bare.speeds_kmh, {'without VEDs': env_bare.peak_acceleration_m_per_s2[k],
                                  'with 4 VEDs': env_veds.peak_acceleration_m_per_s2[k]},
            ylabel='peak acceleration [m/s$^2$]',
            title=f'{label}, {train.name} (Fig {6 if "1" in name else 7})', limit=limit,
            resonance_speeds_kmh={'without VEDs': env_bare.resonance_speeds_kmh[train.name]})
        files[f'table6_{name}'] = save(
            f'envelope_{name}_all_veds.png', plots.plot_envelope,
            env_veds.speeds_kmh, {n: env_veds.peak_acceleration_m_per_s2[j]
                                  for j, n in enumerate(env_veds.train_names)},
            ylabel='peak acceleration [m/s$^2$]',
            title=f'{label} with 4 VEDs ({convention}), all HSLM-A (Table 6)', limit=limit,
            resonance_speeds_kmh=env_veds.resonance_speeds_kmh)
        # Tables 7 / 8
        areas = np.arange(0.01, 0.1401, 0.005)
        curves = {}
        for n_dampers in (4, 8):
            curves[f'N_d = {n_dampers} (ours)'] = [
                passage_peaks(paper_scenario(name, True, convention, n_dampers=n_dampers,
                                             shear_area_m2=float(a)).modal_system(),
                              train, speed).peak_acceleration_m_per_s2 for a in areas]
        files[f'area_{name}'] = save(
            f'area_{name}.png', plots.plot_area_curves, areas, curves,
            title=f'{label}, {train.name} at {speed_kmh:g} km/h ({paper.TABLE_7_8_NAME[name]})',
            limit=limit, paper_shear_areas_m2=paper.SHEAR_AREAS_M2[1:],
            paper_curves={f'N_d = {n} (paper)': row[1:]
                          for n, row in paper.TABLE_7_8[name].items()})
    return files


def run(args: argparse.Namespace) -> int:
    """Compute every cell, print, write CSV/JSON/PNG (and VALIDATION.md on request)."""
    progress = None if args.quiet else note
    result = reproduce.reproduce(args.convention, progress)
    print(f'# paper vs ours; convention for the retrofitted decks: {args.convention}; '
          'first mode, damper stiffness off (as in the paper) unless stated; '
          'error = ours / paper - 1')
    for title, cells in result.sections.items():
        _print_cells(title, cells)
    readings = reproduce.xi_t_readings()
    print('\n== readings of Eq 8-10 tried against xi_T = 3.86 % / 3.89 % (best 3)')
    for r in readings[:3]:
        v = r.total_damping_ratio
        print(f'{r.label}: {100 * v["paper_bridge_1"]:.2f} % / {100 * v["paper_bridge_2"]:.2f} %'
              f' (worst error {100 * r.worst_relative_error:.0f} %)')
    print('\n== largest errors')
    for c in result.largest_errors(5):
        print(f'{c.table}: {c.row}, {c.quantity}: paper {c.paper:g}, ours {c.ours:.4g} '
              f'({100 * c.relative_error:+.1f} %)')
    header = ['table', 'case', 'quantity', 'unit', 'paper', 'ours', 'relative_error',
              'convention', 'note']
    rows = [(c.table, c.row, c.quantity, c.unit, c.paper, c.ours, c.relative_error,
             c.convention, c.note) for c in result.cells]
    with ExitStack() as stack:
        outputs = stack.enter_context(Outputs(args.out))
        outputs.write('cells.csv', lambda path: write_csv(path, header, rows))
        outputs.write('cells.json', lambda path: write_json(path, {
            'convention': result.convention,
            'cells': [dict(zip(header, row)) for row in rows],
            'xi_t_readings': [{'reading': r.label, 'total_damping_ratio': r.total_damping_ratio}
                              for r in readings]}))
        every = [outputs]
        if not args.no_plots or args.validation:
            images = outputs
            if args.validation:
                image_dir = (Path(args.images) if args.images
                             else Path(args.validation).parent / 'img')
                images = stack.enter_context(Outputs(image_dir))
                every.append(images)
            files = _figures(images, args.convention)
            if args.validation:
                from ..validation import sizing_rows, validation_markdown

                doc = Path(args.validation)
                document = stack.enter_context(Outputs(doc.parent))
                every.append(document)
                relative = {k: os.path.relpath(v, doc.parent) for k, v in files.items()}
                others = {c: reproduce.table_4(c) for c in CONVENTIONS if c != args.convention}
                text = validation_markdown(result, relative, others, readings,
                                           sizing_rows(progress), _interaction_sections())
                document.write(doc.name, lambda path: path.write_text(text))
        for group in every:
            for path in group.commit():
                note(f'wrote {path}')
    return 0


def _interaction_sections() -> str:
    """
    Compute the interaction and comfort sections of VALIDATION.md.

    About 2 min: integrated passages.
    """
    from ..interaction_comparison import (convergence, interaction_markdown, RESONANCES,
                                          resonance_comparison)

    return interaction_markdown(
        {f'{b}, HSLM-{t} at {v} km/h': convergence(b, t, v) for b, t, v in RESONANCES},
        [resonance_comparison(*case) for case in RESONANCES])
