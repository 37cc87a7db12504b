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
The twin's passages of a recording (or of ``ved-bridge identify``): rows, table, trend plot.

One row per passage in :data:`COLUMNS` order: from the ``/twin/passage`` status (the fit and
the residuals), the damper health status that followed it on ``/diagnostics`` (the tracked
estimates, the level, the predicted compliance) and the truth where the run configuration of
the recording gives it (an emulated campaign: ``{"truth": [{"passage": 1, "n0_hz": ...,
"xi_total": ...}, ...]}``). ``ved-bridge identify`` writes the same columns. No rclpy;
matplotlib only inside :func:`plot_trend`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Optional

from .decoding import float_or_nan, RunData

from .. import contract as c

COLUMNS = ('passage', 'train', 'train_status', 'speed_kmh', 'n0_hz', 'n0_sigma_hz',
           'xi_total', 'xi_total_sigma', 'fit_status', 'residual_rms_m_per_s2', 'peak_ratio',
           'timing_offset_s', 'health', 'tracked_n0_hz', 'tracked_xi_total',
           'added_damping_loss', 'truth_n0_hz', 'truth_xi_total', 'reasons')
# a recording's rows add what the live twin published after each passage
REPORT_COLUMNS = COLUMNS + ('predicted_samples', 'predicted_compliance')


def recorded_truth(metadata: dict[str, dict[str, str]]) -> dict[int, tuple[float, float]]:
    """Passage -> (n0 [Hz], xi_T [-]) from a recording's run configuration, if any."""
    from .suite import PROVENANCE_RECORD

    text = metadata.get(PROVENANCE_RECORD, {}).get('run_config', '')
    try:
        entries = json.loads(text).get(c.TRUTH_CONFIG_KEY, []) if text else []
        return {int(e['passage']): (float(e['n0_hz']), float(e['xi_total'])) for e in entries}
    except (ValueError, TypeError, KeyError, AttributeError):
        return {}


def twin_health(run: RunData) -> list[dict[str, Any]]:
    """Return the twin's damper health statuses on /diagnostics, in order."""
    return [d for d in run.diagnostics if d['name'] == c.TWIN_HEALTH_STATUS_NAME]


def design_values(run: RunData) -> tuple[float, float]:
    """(design n0 [Hz], design xi_T [-]) as the twin published them (nan if never)."""
    for status in twin_health(run):
        values = status['values']
        return (float_or_nan(values.get(c.DESIGN_FREQUENCY_KEY)),
                float_or_nan(values.get(c.DESIGN_DAMPING_RATIO_KEY)))
    return math.nan, math.nan


def twin_rows(run: RunData) -> list[tuple]:
    """One row per recorded passage (:data:`REPORT_COLUMNS`), in passage order."""
    truth = recorded_truth(run.metadata)
    health = twin_health(run)
    level_names = c.LEVEL_NAMES
    seen: dict[int, dict[str, Any]] = {}
    for entry in run.twin_passages:  # a latched status can be recorded twice
        try:
            index = int(entry.get(c.TWIN_PASSAGE_KEY, ''))
        except ValueError:
            continue
        seen.setdefault(index, entry)
    rows = []
    for index in sorted(seen):
        p = seen[index]
        after = next((h for h in health if h['values'].get(c.PASSAGES_PROCESSED_KEY)
                      == str(index)), None)
        hv = after['values'] if after else {}
        n = float_or_nan
        rows.append((
            index, p.get(c.TRAIN_KEY, '?'), p.get(c.TWIN_TRAIN_STATUS_KEY, '?'),
            n(p.get(c.SPEED_KEY)), n(p.get(c.FIRST_FREQUENCY_KEY)),
            n(p.get(c.FIRST_FREQUENCY_SIGMA_KEY)), n(p.get(c.DAMPING_RATIO_KEY)),
            n(p.get(c.DAMPING_RATIO_SIGMA_KEY)), p.get(c.FIT_STATUS_KEY, '?'),
            n(p.get(c.RESIDUAL_RMS_KEY)), n(p.get(c.PEAK_RATIO_KEY)),
            n(p.get(c.TIMING_OFFSET_KEY)),
            level_names.get(after['level'], '?') if after else 'not recorded',
            n(hv.get(c.FIRST_FREQUENCY_KEY)), n(hv.get(c.DAMPING_RATIO_KEY)),
            n(hv.get(c.ADDED_DAMPING_LOSS_KEY)),
            *truth.get(index, (math.nan, math.nan)), p.get(c.REASONS_KEY, ''),
            int(n(p.get(c.PREDICTED_SAMPLES_KEY)) if math.isfinite(
                n(p.get(c.PREDICTED_SAMPLES_KEY))) else 0),
            hv.get(c.PREDICTED_COMPLIANCE_KEY, '')))
    return rows


def _num(value: float, fmt: str) -> str:
    return format(value, fmt) if isinstance(value, float) and math.isfinite(value) else '-'


def format_twin_table(rows: list[tuple]) -> str:
    """Format the twin's passages as a Markdown table (percentages for xi_T and the loss)."""
    headers = ('#', 'train', 'km/h', 'n0 (Hz)', 'xi_T (%)', 'xi_T true (%)', 'tracked (%)',
               'loss (%)', 'health', 'RMS (m/s^2)', 'peak ratio', 'dt (ms)',
               'predicted compliance')
    lines = ['| ' + ' | '.join(headers) + ' |', '|' + '---|' * len(headers)]
    for r in rows:
        identified = r[8] == 'identified'
        n0 = f'{r[4]:.4f} +- {r[5]:.4f}' if identified else 'not identified'
        xi = f'{100 * r[6]:.2f} +- {100 * r[7]:.2f}' if identified else '-'
        cells = (str(r[0]), str(r[1]), _num(r[3], '.0f'), n0, xi, _num(100 * r[17], '.2f'),
                 _num(100 * r[14], '.2f'), _num(100 * r[15], '.0f'), str(r[12]),
                 _num(r[9], '.3g'), _num(r[10], '.3g'), _num(1e3 * r[11], '.3g'),
                 str(r[20]).replace('|', '/'))
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def plot_trend(rows: list[tuple], design_frequency_hz: float, design_damping_ratio: float,
               path: Path, title: Optional[str] = None) -> Path:
    """n0 and xi_T per passage (1-sigma bars), the tracked estimate, design and truth."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    index = [r[0] for r in rows]
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for ax, (value, sigma, tracked, truth, design, scale, label) in zip(axes, (
            (4, 5, 13, 16, design_frequency_hz, 1.0, 'n0 (Hz)'),
            (6, 7, 14, 17, design_damping_ratio, 100.0, 'xi_T (%)'))):
        ax.errorbar(index, [scale * r[value] for r in rows],
                    yerr=[scale * r[sigma] for r in rows], fmt='o', capsize=3,
                    label='identified (1 sigma)')
        ax.plot(index, [scale * r[tracked] for r in rows], '-', label='tracked (Kalman)')
        if math.isfinite(design):
            ax.axhline(scale * design, color='k', linestyle='--', label='design')
        if any(math.isfinite(r[truth]) for r in rows):
            ax.plot(index, [scale * r[truth] for r in rows], 'x', color='r',
                    label='truth (emulator)')
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    if title:
        axes[0].set_title(title, fontsize=10)
    axes[-1].set_xlabel('passage')
    axes[-1].xaxis.set_major_locator(MaxNLocator(integer=True))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
