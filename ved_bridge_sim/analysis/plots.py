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
PNG figures.

Time histories with limit lines, envelopes per train, the damper map (Fig 3), the shear-area
curves (Tables 7/8). The only module of the package that imports matplotlib.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike


def _pyplot():
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def plot_time_histories(histories: Mapping[str, object], path: str | Path, title: str = '',
                        acceleration_limit_m_per_s2: Optional[float] = None,
                        displacement_limit_m: Optional[float] = None) -> Path:
    """
    Mid-span acceleration and displacement against time, with the Eurocode limits.

    Parameters
    ----------
    histories : mapping of label to solver.TimeHistory
        One or more histories drawn on the same axes.
    path : str or Path
        PNG file to write.
    title : str, optional
        Title of the figure (above the acceleration axes).
    acceleration_limit_m_per_s2, displacement_limit_m : float, optional
        Drawn as dashed lines at +- the limit.

    """
    plt = _pyplot()
    fig, (ax_a, ax_d) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for label, hist in histories.items():
        ax_a.plot(hist.time_s, hist.acceleration_m_per_s2, lw=0.8, label=label)
        ax_d.plot(hist.time_s, 1e3 * hist.displacement_m, lw=0.8, label=label)
    if acceleration_limit_m_per_s2 is not None:
        for sign in (1, -1):
            ax_a.axhline(sign * acceleration_limit_m_per_s2, color='r', ls='--', lw=0.8,
                         label='EN 1990 A2 limit' if sign > 0 else None)
    if displacement_limit_m is not None:
        ax_d.axhline(1e3 * displacement_limit_m, color='r', ls='--', lw=0.8, label='L/600')
    ax_a.set_ylabel('acceleration [m/s$^2$] (down +)')
    ax_d.set_ylabel('displacement [mm] (down +)')
    ax_d.set_xlabel('time from first axle entry [s]')
    ax_a.set_title(title)
    for ax in (ax_a, ax_d):
        ax.grid(alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    return _save(fig, path)


def plot_envelope(speeds_kmh: ArrayLike, values: Mapping[str, ArrayLike], path: str | Path,
                  ylabel: str, title: str = '', limit: Optional[float] = None,
                  resonance_speeds_kmh: Optional[Mapping[str, Sequence[float]]] = None,
                  xlim_kmh: Optional[tuple[float, float]] = None) -> Path:
    """
    Peak response against speed, one line per train, resonance speeds v = n0 D / i marked.

    Parameters
    ----------
    speeds_kmh : array_like (S,)
        Speeds [km/h].
    values : mapping of train name to array (S,)
        The peak quantity per speed (units as ``ylabel`` says).
    path : str or Path
        PNG file to write.
    ylabel : str
        Label of the y axis (the quantity and its unit).
    title : str, optional
        Title of the figure.
    limit : float, optional
        Drawn as a dashed horizontal line (in the units of ``values``).
    resonance_speeds_kmh : mapping of train name to speeds [km/h], optional
        Marked with a dotted vertical line in the train's colour.
    xlim_kmh : (low, high) [km/h], optional
        Speed range shown; the range of ``speeds_kmh`` when None.

    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 5.5))
    speeds = np.asarray(speeds_kmh, dtype=float)
    lo, hi = (speeds.min(), speeds.max()) if xlim_kmh is None else xlim_kmh
    for label, series in values.items():
        (line,) = ax.plot(speeds, np.asarray(series, dtype=float), lw=0.9, label=label)
        for v in (resonance_speeds_kmh or {}).get(label, ()):
            if lo <= v <= hi:
                ax.axvline(v, color=line.get_color(), ls=':', lw=0.7)
    if limit is not None:
        ax.axhline(limit, color='r', ls='--', lw=1.0, label=f'limit {limit:g}')
    ax.set_xlim(lo, hi)
    ax.set_xlabel('speed [km/h] (dotted: resonance speeds n0 D / i)')
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def plot_damping_map(positions_m: ArrayLike, inclinations_rad: ArrayLike,
                     total_damping_ratio: ArrayLike, path: str | Path, title: str = '',
                     optimum: Optional[tuple[float, float]] = None,
                     paper_optimum: Optional[tuple[float, float]] = None) -> Path:
    """
    Total damping ratio over the mount position and inclination (the paper's Fig 3).

    Parameters
    ----------
    positions_m : array_like (X,)
        Damper fixing positions x [m].
    inclinations_rad : array_like (Q,)
        Damper inclinations theta [rad].
    total_damping_ratio : array_like (Q, X)
        xi_T, fraction of critical (drawn in %).
    path : str or Path
        PNG file to write.
    title : str, optional
        Title of the figure.
    optimum, paper_optimum : (x [m], theta [rad]), optional
        Ours (star) and the paper's Table 3 (cross).

    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5))
    grid = 100.0 * np.asarray(total_damping_ratio, dtype=float)
    mesh = ax.contourf(np.asarray(positions_m), np.asarray(inclinations_rad), grid, levels=30,
                       cmap='viridis')
    fig.colorbar(mesh, ax=ax, label='total damping ratio $\\xi_T$ [%]')
    if optimum is not None:
        ax.plot(*optimum, 'w*', ms=14, mec='k', clip_on=False,
                label=f'optimum ({optimum[0]:.3f} m, {optimum[1]:.3f} rad)')
    if paper_optimum is not None:
        ax.plot(*paper_optimum, 'rx', ms=10, mew=2, clip_on=False,
                label=f'paper Table 3 ({paper_optimum[0]:g} m, {paper_optimum[1]:g} rad)')
    ax.set_xlabel('damper fixing position x [m]')
    ax.set_ylabel('inclination $\\theta$ [rad]')
    ax.set_title(title)
    ax.legend(fontsize=8, loc='lower left')
    return _save(fig, path)


def plot_area_curves(shear_areas_m2: ArrayLike, curves: Mapping[str, ArrayLike], path: str | Path,
                     title: str = '', limit: Optional[float] = None,
                     ylabel: str = 'peak acceleration [m/s$^2$]',
                     paper_shear_areas_m2: Optional[ArrayLike] = None,
                     paper_curves: Optional[Mapping[str, ArrayLike]] = None) -> Path:
    """
    Peak acceleration against the shear area A (the paper's Tables 7 and 8, Fig 8b/9b).

    Parameters
    ----------
    shear_areas_m2 : array_like (A,)
        Shear area of one damper [m^2].
    curves : mapping of label to array (A,)
        Our curves, e.g. ``{'N_d = 4 (ours)': ...}``.
    path : str or Path
        PNG file to write.
    title : str, optional
        Title of the figure.
    limit : float, optional
        Drawn as a dashed horizontal line (in the units of the curves).
    ylabel : str, optional
        Label of the y axis (the quantity and its unit).
    paper_shear_areas_m2, paper_curves : optional
        The published points, drawn as open markers in the colour of the curve of the same
        position.

    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    areas = np.asarray(shear_areas_m2, dtype=float)
    colours = [f'C{k}' for k in range(10)]
    for (label, series), colour in zip(curves.items(), colours):
        ax.plot(areas, np.asarray(series, dtype=float), '-', color=colour, label=label)
    if paper_curves:
        points = np.asarray(paper_shear_areas_m2, dtype=float)
        for (label, series), colour in zip(paper_curves.items(), colours):
            ax.plot(points, np.asarray(series, dtype=float), 'o', color=colour, mfc='none',
                    label=label)
    if limit is not None:
        ax.axhline(limit, color='r', ls='--', lw=1.0, label=f'limit {limit:g}')
    ax.set_xlabel('shear area A of one damper [m$^2$]')
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def _save(fig, path: str | Path) -> Path:
    file = Path(path)
    file.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    _pyplot().close(fig)
    return file
