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
The report's plots.

Acceleration and displacement of each passage with the limits and the monitor's alarm state, and
the peaks of all passages (matplotlib, Agg, imported when called).
"""

from __future__ import annotations

import math
from pathlib import Path

from .decoding import RunData
from .summary import alarm_spans, alarm_states, PassageSummary

from ..contract import LEVEL_NAMES, NS_PER_S


def write_plots(run: RunData, rows: list[PassageSummary], folder: Path) -> list[Path]:
    """passage_<n>.png for every passage and peaks.png; returns the paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    colours = {1: '#f2c14e', 2: '#e4572e', 3: '#9e9e9e'}
    out = []
    for row in rows:
        fig, (ax_a, ax_w, ax_s) = plt.subplots(
            3, 1, sharex=True, figsize=(9, 7), gridspec_kw={'height_ratios': [3, 3, 1]})
        origin = row.first_entry_s
        for ax, stream, scale, limit, label in (
                (ax_a, run.acceleration, 1.0, row.acceleration_limit_m_per_s2,
                 'acceleration z (m/s$^2$)'),
                (ax_w, run.displacement, 1e3, row.displacement_limit_m * 1e3,
                 'displacement z (mm)')):
            t, v = stream.arrays()
            mask = (t >= row.start_ns) & (t < row.end_ns)
            ax.plot(t[mask] / NS_PER_S - origin, v[mask] * scale, lw=0.8, color='#1f4e79')
            if not math.isnan(limit):
                for sign in (1, -1):
                    ax.axhline(sign * limit, color='#e4572e', ls='--', lw=1.0)
                ax.text(0.995, 0.98, f'limit ±{limit:g}', transform=ax.transAxes,
                        ha='right', va='top', fontsize=8, color='#e4572e')
            for lo, hi, level in alarm_spans(run, row.start_ns, row.end_ns):
                ax.axvspan(lo / NS_PER_S - origin, hi / NS_PER_S - origin,
                           color=colours[level], alpha=0.2, lw=0)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        ax_a.set_title(f'passage {row.index}: {row.train} at {row.speed_kmh:.1f} km/h - '
                       f'monitor {row.monitor_verdict}, streams {row.stream_verdict} '
                       '(shaded: WARN / ERROR)', fontsize=10)
        states = alarm_states(run, row.start_ns, row.end_ns)
        if states:
            states.append((row.end_ns, states[-1][1]))
            ax_s.step([t / NS_PER_S - origin for t, _ in states], [lv for _, lv in states],
                      where='post', color='#e4572e')
        ax_s.set_yticks(list(LEVEL_NAMES), list(LEVEL_NAMES.values()), fontsize=7)
        ax_s.set_ylim(-0.5, 3.5)
        ax_s.set_ylabel('monitor', fontsize=8)
        ax_s.grid(alpha=0.3)
        ax_s.set_xlabel('time after first axle entry (s)')
        fig.tight_layout()
        path = folder / f'passage_{row.index}.png'
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    fig, (ax_a, ax_w) = plt.subplots(1, 2, figsize=(10, 4))
    index = [r.index for r in rows]
    ax_a.plot(index, [r.peak_acceleration_m_per_s2 for r in rows], 'o-', label='recorded')
    ax_a.plot(index, [r.exact_peak_acceleration_m_per_s2 for r in rows], 'x',
              label='exact (simulator)')
    ax_a.plot(index, [r.acceleration_limit_m_per_s2 for r in rows], 'r--', label='limit')
    ax_a.set_ylabel('peak |acceleration| (m/s$^2$)')
    ax_w.plot(index, [r.peak_displacement_m * 1e3 for r in rows], 'o-', label='recorded')
    ax_w.plot(index, [r.exact_peak_displacement_m * 1e3 for r in rows], 'x',
              label='exact (simulator)')
    ax_w.plot(index, [r.displacement_limit_m * 1e3 for r in rows], 'r--', label='limit')
    ax_w.set_ylabel('peak |displacement| (mm)')
    for ax in (ax_a, ax_w):
        ax.set_xlabel('passage')
        ax.set_xticks(index)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = folder / 'peaks.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    out.append(path)
    return out
