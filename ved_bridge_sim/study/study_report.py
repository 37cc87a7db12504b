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
Summary of a study dataset: pass/fail map, the worst bridges, the smallest passing design.

A design passes a bridge when every case of it (every temperature of the range) passes both
checks. The smallest passing design of a bridge is ``none needed`` when the bare deck passes,
else the passing design of the grid with the smallest N_d x A (then fewer dampers, then the
lower worst peak over the temperatures, then the name), else ``none in the grid``; a bridge
whose cases are not all in the dataset is ``incomplete`` (k of n cases), never a verdict.
matplotlib is imported only by the plots.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
import json
import math
from pathlib import Path
from typing import Any, Optional

from .runner import MANIFEST, PARTITION, read_dataset, REJECTED, WORKERS_LOST

NONE_NEEDED = 'none needed'
NONE_IN_GRID = 'none in the grid'
INCOMPLETE = 'incomplete'


@dataclass(frozen=True)
class BridgeSummary:
    """
    One bridge over the grid.

    ``utilisation`` is the bare deck's peak acceleration over its limit (NaN without a bare
    case); ``design_verdicts`` maps a design id to ``pass`` / ``fail`` (some temperature fails)
    / ``invalid`` / ``incomplete``; ``smallest_design`` is a design id, :data:`NONE_NEEDED`,
    :data:`NONE_IN_GRID` or :data:`INCOMPLETE`.

    """

    bridge_id: str
    n_expected: int
    n_found: int
    bare_verdict: str
    bare_peak_acceleration_m_per_s2: float
    acceleration_limit_m_per_s2: float
    bare_critical_train: str
    bare_critical_speed_kmh: float
    utilisation: float
    design_verdicts: dict[str, str]
    smallest_design: str
    smallest_design_worst_peak_m_per_s2: float
    smallest_design_worst_temperature_c: float
    # the lightest passing TMD (smallest mass ratio) and the smallest passing fluid design
    # (smallest N x c), or NONE_IN_GRID / '' (no design of the family in the study)
    smallest_by_family: dict[str, str] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """All the bridge's cases are in the dataset."""
        return self.n_found == self.n_expected


@dataclass(frozen=True)
class StudySummary:
    """The whole dataset: its study, the bridges, the designs, the rows set aside."""

    description: str
    n_cases: int
    n_found: int
    designs: tuple[str, ...]
    bridges: tuple[BridgeSummary, ...]
    rejected: tuple[dict[str, Any], ...]
    # workers lost while they held cases (runner.WORKERS_LOST): worker, name, lost_at_utc,
    # expected, cases, keys, and in_dataset: how many of those cases the dataset holds now
    workers_lost: tuple[dict[str, Any], ...] = ()
    # each design's damper family (bare, ved, tmd, fluid), as its rows give it (a dataset of
    # an earlier version holds no family column: bare for N_d = 0, else ved)
    design_families: dict[str, str] = field(default_factory=dict)
    # the case whose worst peak moves most with max(2 N, N + 2) modes: (change, bridge,
    # design, more modes), None when no row holds the check
    largest_mode_change: Optional[tuple[float, str, str, int]] = None
    # the passing cases whose worst passage with more modes exceeds the acceleration limit:
    # (bridge, design, temperature, peak, peak with more modes, more modes)
    mode_flips: tuple[tuple[str, str, float, float, float, int], ...] = ()

    def worst(self, count: int = 10) -> list[BridgeSummary]:
        """Return the bridges with the highest bare-deck utilisation (peak / limit)."""
        ranked = [b for b in self.bridges if math.isfinite(b.utilisation)]
        return sorted(ranked, key=lambda b: -b.utilisation)[:count]

    def lines(self) -> list[str]:
        """Return a text summary."""
        out = [f'study {self.description!r}: {self.n_found} of {self.n_cases} cases, '
               f'{len(self.bridges)} bridges, {len(self.rejected)} rows rejected']
        for b in self.bridges:
            state = '' if b.complete else f' [{b.n_found} of {b.n_expected} cases]'
            peak = _fmt(b.bare_peak_acceleration_m_per_s2)
            out.append(f'  {b.bridge_id}: bare {b.bare_verdict} ({peak} m/s^2, '
                       f'{b.bare_critical_train} at {_fmt(b.bare_critical_speed_kmh, 1)} km/h), '
                       f'smallest passing design: {b.smallest_design}{state}'
                       + ''.join(f', smallest passing {family}: {design}'
                                 for family, design in b.smallest_by_family.items()))
        if self.largest_mode_change is not None:
            change, bridge, design, more = self.largest_mode_change
            out.append(f'  mode convergence: a worst peak moves by at most {100 * change:+.2f} '
                       f'% with {more} modes ({bridge} / {design}); {len(self.mode_flips)} '
                       f'passing case(s) above the limit with more modes')
        for item in self.rejected:
            out.append(f'  rejected row {item["row"]} ({item["bridge_id"]}): {item["reason"]}')
        out += [f'  {_lost_worker(item)}' for item in self.workers_lost]
        return out


def summarise(out_dir: str | Path) -> StudySummary:
    """
    Read a study dataset and summarise it.

    Raises
    ------
    ValueError
        ``out_dir`` is not a study dataset (no ``_study.json``).

    """
    out = Path(out_dir)
    manifest_path = out / MANIFEST
    if not manifest_path.is_file():
        raise ValueError(f'{out} is not a study dataset (no {MANIFEST}): run ved-bridge study '
                         f'first')
    manifest = json.loads(manifest_path.read_text())
    rejected_path = out / REJECTED
    rejected = tuple(json.loads(rejected_path.read_text())) if rejected_path.is_file() else ()
    rows = read_dataset(out).to_pylist()
    by_bridge: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        by_bridge.setdefault(row[PARTITION], []).append(row)
    designs = tuple(manifest['designs'])
    families = {row['design_id']: row_family(row) for row in rows}
    changes = [(row['mode_convergence_acceleration_change'], row[PARTITION], row['design_id'],
                row['more_modes']) for row in rows
               if row.get('mode_convergence_acceleration_change') is not None
               and math.isfinite(row['mode_convergence_acceleration_change'])]
    largest = max(changes, key=lambda c: abs(c[0])) if changes else None
    flips = tuple(
        (row[PARTITION], row['design_id'], row['temperature_c'],
         row['peak_acceleration_m_per_s2'], row['more_modes_peak_acceleration_m_per_s2'],
         row['more_modes']) for row in rows
        if row['verdict'] == 'pass' and row.get('more_modes_peak_acceleration_m_per_s2')
        is not None and row['more_modes_peak_acceleration_m_per_s2']
        > row['acceleration_limit_m_per_s2'])
    bridges = []
    for bridge_id, expected in manifest['cases_per_bridge'].items():
        bridges.append(_bridge(bridge_id, expected, by_bridge.get(bridge_id, []), designs))
    lost_path = out / WORKERS_LOST
    found = {row['key'] for row in rows}
    lost = tuple(dict(item, in_dataset=sum(key in found for key in item['keys']))
                 for item in (json.loads(lost_path.read_text()) if lost_path.is_file() else ()))
    return StudySummary(manifest['description'], manifest['n_cases'], len(rows), designs,
                        tuple(bridges), rejected, lost,
                        {d: families.get(d, '') for d in designs}, largest, flips)


def row_family(row: dict[str, Any]) -> str:
    """Return a row's damper family; ``bare`` or ``ved`` for a row of an earlier version."""
    family = row.get('damper_family')
    if family:
        return family
    return 'bare' if not row.get('n_dampers') else 'ved'


def _lost_worker(item: dict[str, Any]) -> str:
    """One lost worker for people: who, when, which cases were computed again."""
    name = f' ({item["name"]})' if item.get('name') else ''
    how = 'retired' if item.get('expected') else 'lost'
    return (f'worker {item["worker"]}{name} {how} at {item["lost_at_utc"]}: '
            f'{len(item["cases"])} case(s) recomputed on another worker '
            f'({item["in_dataset"]} of them in the dataset): ' + ', '.join(item['cases']))


def _bridge(bridge_id: str, expected: int, rows: list[dict[str, Any]],
            designs: tuple[str, ...]) -> BridgeSummary:
    complete = len(rows) == expected
    by_design: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        by_design.setdefault(row['design_id'], []).append(row)
    bare = by_design.get('none', [None])[0]
    verdicts = {}
    for design in designs:
        found = by_design.get(design, [])
        if not found:
            verdicts[design] = INCOMPLETE if not complete else 'invalid'
        elif any(r['verdict'] == 'invalid' for r in found):
            verdicts[design] = 'invalid'
        elif any(r['verdict'] == 'fail' for r in found):
            verdicts[design] = 'fail'
        else:
            verdicts[design] = 'pass' if complete else INCOMPLETE
    smallest, worst_peak, worst_t = INCOMPLETE, math.nan, math.nan
    if complete:
        if bare is not None and bare['verdict'] == 'pass':
            smallest = NONE_NEEDED
        else:
            passing = [by_design[d] for d in designs
                       if d != 'none' and verdicts.get(d) == 'pass'
                       and row_family(by_design[d][0]) == 'ved']
            if passing:
                best = min(passing, key=lambda rs: (
                    rs[0]['n_dampers'] * rs[0]['shear_area_m2'], rs[0]['n_dampers'],
                    max(r['peak_acceleration_m_per_s2'] for r in rs), rs[0]['design_id']))
                top = max(best, key=lambda r: r['peak_acceleration_m_per_s2'])
                smallest = best[0]['design_id']
                worst_peak, worst_t = top['peak_acceleration_m_per_s2'], top['temperature_c']
            else:
                smallest = NONE_IN_GRID
    nan = math.nan
    if bare is not None and bare['verdict'] != 'invalid':
        utilisation = bare['peak_acceleration_m_per_s2'] / bare['acceleration_limit_m_per_s2']
        bare_values = (bare['verdict'], bare['peak_acceleration_m_per_s2'],
                       bare['acceleration_limit_m_per_s2'], bare['critical_train'],
                       bare['critical_speed_kmh'], utilisation)
    else:
        bare_values = (bare['verdict'] if bare else 'not computed', nan, nan, '', nan, nan)
    by_family = {}
    for family, size in (('tmd', lambda r: (r['tmd_mass_ratio'], r['peak_acceleration_m_per_s2'])),
                         ('fluid', lambda r: (r['n_dampers']
                                              * r['fluid_damping_coefficient_n_s_per_m'],
                                              r['peak_acceleration_m_per_s2']))):
        found = [rs[0] for rs in by_design.values() if row_family(rs[0]) == family]
        if not found:
            continue
        passing = [r for r in found if verdicts.get(r['design_id']) == 'pass']
        by_family[family] = (INCOMPLETE if not complete else
                             min(passing, key=size)['design_id'] if passing else NONE_IN_GRID)
    return BridgeSummary(bridge_id, expected, len(rows), *bare_values, verdicts, smallest,
                         worst_peak, worst_t, by_family)


def write_report(summary: StudySummary, report_dir: str | Path,
                 plots: bool = True) -> list[Path]:
    """Write summary.csv, summary.md (and pass_fail_map.png, worst_bridges.png); the paths."""
    directory = Path(report_dir)
    directory.mkdir(parents=True, exist_ok=True)
    paths = [_write_csv(summary, directory / 'summary.csv'),
             _write_markdown(summary, directory / 'summary.md')]
    if plots:
        paths += _plots(summary, directory)
    return paths


def _write_csv(summary: StudySummary, path: Path) -> Path:
    header = ['bridge_id', 'cases_found', 'cases_expected', 'bare_verdict',
              'bare_peak_acceleration_m_per_s2', 'acceleration_limit_m_per_s2',
              'bare_critical_train', 'bare_critical_speed_kmh', 'utilisation',
              'smallest_passing_design', 'smallest_design_worst_peak_m_per_s2',
              'smallest_design_worst_temperature_c', 'smallest_passing_tmd',
              'smallest_passing_fluid'] + [f'design:{d}' for d in summary.designs]
    with path.open('w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        for b in summary.bridges:
            writer.writerow([b.bridge_id, b.n_found, b.n_expected, b.bare_verdict,
                             _fmt(b.bare_peak_acceleration_m_per_s2, 6),
                             _fmt(b.acceleration_limit_m_per_s2, 6), b.bare_critical_train,
                             _fmt(b.bare_critical_speed_kmh, 2), _fmt(b.utilisation, 4),
                             b.smallest_design, _fmt(b.smallest_design_worst_peak_m_per_s2, 6),
                             _fmt(b.smallest_design_worst_temperature_c, 1),
                             b.smallest_by_family.get('tmd', ''),
                             b.smallest_by_family.get('fluid', '')]
                            + [b.design_verdicts.get(d, '') for d in summary.designs])
    return path


def _write_markdown(summary: StudySummary, path: Path) -> Path:
    lines = [f'# Study: {summary.description}', '',
             f'{summary.n_found} of {summary.n_cases} cases, {len(summary.bridges)} bridges, '
             f'{len(summary.rejected)} rows rejected.', '',
             '## Smallest passing damper design', '',
             '| bridge | bare deck | peak acc. (m/s^2) | limit | critical train | at km/h | '
             'smallest passing design | its worst peak (m/s^2) | at deg C |',
             '|---|---|---|---|---|---|---|---|---|']
    for b in summary.bridges:
        state = '' if b.complete else f' ({b.n_found} of {b.n_expected} cases)'
        lines.append(f'| {b.bridge_id} | {b.bare_verdict} | '
                     f'{_fmt(b.bare_peak_acceleration_m_per_s2)} | '
                     f'{_fmt(b.acceleration_limit_m_per_s2, 1)} | {b.bare_critical_train} | '
                     f'{_fmt(b.bare_critical_speed_kmh, 1)} | {b.smallest_design}{state} | '
                     f'{_fmt(b.smallest_design_worst_peak_m_per_s2)} | '
                     f'{_fmt(b.smallest_design_worst_temperature_c, 0)} |')
    if any(b.smallest_by_family for b in summary.bridges):
        lines += ['', '## Smallest passing TMD and fluid-damper designs', '',
                  '| bridge | lightest passing TMD | smallest passing fluid dampers (N x c) |',
                  '|---|---|---|']
        lines += [f'| {b.bridge_id} | {b.smallest_by_family.get("tmd", "")} | '
                  f'{b.smallest_by_family.get("fluid", "")} |' for b in summary.bridges]
    lines += ['', '## Designs', '', '| design | damper family | passes on |', '|---|---|---|']
    for design in summary.designs:
        passes = sum(b.design_verdicts.get(design) == 'pass' for b in summary.bridges)
        lines.append(f'| {design} | {summary.design_families.get(design, "")} | {passes} of '
                     f'{len(summary.bridges)} bridges |')
    if summary.largest_mode_change is not None:
        change, bridge, design, more = summary.largest_mode_change
        lines += ['', f'Mode convergence: the worst peak of a case moves by at most '
                  f'{100 * change:+.2f} % with {more} modes ({bridge} / {design}).']
    if summary.mode_flips:
        lines += ['', 'Passing cases whose worst passage exceeds the limit with more modes '
                  '(the verdicts are those of the modes of the study):', '',
                  '| bridge | design | deg C | peak (m/s^2) | with more modes | modes |',
                  '|---|---|---|---|---|---|']
        lines += [f'| {b} | {d} | {_fmt(t, 0)} | {_fmt(p)} | {_fmt(q)} | {m} |'
                  for b, d, t, p, q, m in summary.mode_flips]
    lines += ['', '## Worst bridges (bare deck, peak / limit)', '']
    lines += [f'{k}. {b.bridge_id}: {b.utilisation:.2f} ({b.bare_critical_train} at '
              f'{b.bare_critical_speed_kmh:.1f} km/h)' for k, b in enumerate(summary.worst(), 1)]
    if summary.rejected:
        lines += ['', '## Rejected rows', '']
        lines += [f'- row {r["row"]} ({r["bridge_id"]}): {r["reason"]}' for r in summary.rejected]
    if summary.workers_lost:
        lines += ['', '## Workers lost during the study', '',
                  'Dask ran the cases each held again on another worker (the dataset holds '
                  'each case once).', '']
        lines += [f'- {_lost_worker(item)}' for item in summary.workers_lost]
    lines += ['', 'Figures: pass_fail_map.png (a design passes when it passes at every '
              'temperature), worst_bridges.png.', '']
    path.write_text('\n'.join(lines))
    return path


def _plots(summary: StudySummary, directory: Path) -> list[Path]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    codes = {'pass': 0, 'fail': 1, 'invalid': 2, INCOMPLETE: 3}
    names = [b.bridge_id for b in summary.bridges]
    grid = [[codes.get(b.design_verdicts.get(d, INCOMPLETE), 3) for d in summary.designs]
            for b in summary.bridges]
    height = 1.5 + 0.3 * len(names)
    fig, ax = plt.subplots(figsize=(2.0 + 0.5 * len(summary.designs), min(height, 60.0)))
    ax.imshow(grid, cmap=ListedColormap(['#2ca02c', '#d62728', '#7f7f7f', '#ffffff']),
              vmin=0, vmax=3, aspect='auto', interpolation='nearest')
    ax.set_xticks(range(len(summary.designs)), summary.designs, rotation=70, fontsize=7)
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set_title('pass (green) / fail (red) / invalid (grey) / incomplete (white)', fontsize=8)
    fig.tight_layout()
    paths = [directory / 'pass_fail_map.png']
    fig.savefig(paths[0], dpi=120)
    plt.close(fig)
    worst = summary.worst(30)
    fig, ax = plt.subplots(figsize=(7.0, 1.5 + 0.25 * max(len(worst), 1)))
    ax.barh([b.bridge_id for b in worst][::-1], [b.utilisation for b in worst][::-1],
            color=['#d62728' if b.utilisation > 1.0 else '#2ca02c' for b in worst][::-1])
    ax.axvline(1.0, color='k', linestyle='--', linewidth=1)
    ax.set_xlabel('bare deck peak acceleration / limit [-]')
    fig.tight_layout()
    paths.append(directory / 'worst_bridges.png')
    fig.savefig(paths[1], dpi=120)
    plt.close(fig)
    return paths


def _fmt(value: Optional[float], digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ''
    return f'{value:.{digits}f}'


__all__ = ['BridgeSummary', 'INCOMPLETE', 'NONE_IN_GRID', 'NONE_NEEDED', 'StudySummary',
           'summarise', 'write_report']
