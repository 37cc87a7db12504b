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
Damper optimisation.

The layout (x, theta) maximising the added damping (paper Fig 3, Table 3, Eq 10), then the
smallest N_d and shear area A meeting the acceleration limit (Tables 7/8).

Layout. For the symmetric layout (N_d / 2 dampers at x leaning theta, N_d / 2 mirrored at L - x),
Eq 10 gives xi_VED proportional to N_d phi_1(x, theta)^2 (Eq 5d), whatever the reading of
Eq 8-10, so the optimum (x, theta) does not depend on N_d, A or the convention; the value of
xi_T does. With a = pi e / L < 1,

    phi_1(x, theta) = a cos(theta) cos(pi x / L) + sin(theta) sin(pi x / L)        (Eq 5d)

is maximised over theta at tan(theta*) = tan(pi x / L) / a, where
phi_1^2 = a^2 cos^2(pi x / L) + sin^2(pi x / L) grows with x up to mid-span: over the paper's
domain x in [0, 2.5] m the optimum sits on the boundary x = 2.5 m. The map is computed through
the modal assembly at every grid point and its maximum found with ``scipy.optimize.minimize``
(L-BFGS-B, bounded); the closed form above is a check, not the method.

Sizing. For N_d = 4, 8, ... the smallest A with the worst peak acceleration over all trains and
speeds up to the maximum design speed below the limit, by bisection on A (the envelope is
computed by :func:`ved_bridge_sim.physics.sweep.envelope`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable, Optional, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from .bridge import Bridge
from .dampers import INCLINATION_MAX_RAD, INCLINATION_MIN_RAD, symmetric_retrofit, VedRetrofit
from .eurocode import ACCELERATION_LIMIT_M_PER_S2
from .modal import build_modal_system, Linearisation, ModalSystem
from .trains import Train

# The paper's design space (Section 2.3 / 3.2).
POSITION_MAX_M = 2.5
# EN 1990 A2.4.4.2.1(4)P, ballasted track (the paper's decks).
BALLASTED_LIMIT_M_PER_S2 = ACCELERATION_LIMIT_M_PER_S2['ballasted']

Progress = Optional[Callable[[int, int], None]]


@dataclass(frozen=True, eq=False)
class DampingMap:
    """
    Total damping ratio of the first mode over the mount position and inclination (Fig 3).

    Attributes
    ----------
    positions_m : ndarray (X,)
        Mount positions x from the support [m].
    inclinations_rad : ndarray (Q,)
        Inclinations theta from the horizontal [rad].
    total_damping_ratio : ndarray (Q, X)
        xi_T = xi_b + xi_VED (fraction of critical) at each (theta, x).
    optimum_position_m, optimum_inclination_rad : float
        The maximiser found by scipy.optimize (bounded), not the best grid node.
    optimum_total_damping_ratio : float
        xi_T at the optimum.
    grid_best_position_m, grid_best_inclination_rad, grid_best_total_damping_ratio : float
        The best grid node, for comparison.

    """

    positions_m: NDArray[np.float64]
    inclinations_rad: NDArray[np.float64]
    total_damping_ratio: NDArray[np.float64]
    optimum_position_m: float
    optimum_inclination_rad: float
    optimum_total_damping_ratio: float
    grid_best_position_m: float
    grid_best_inclination_rad: float
    grid_best_total_damping_ratio: float

    def total_damping_ratio_at(self, position_m: float, inclination_rad: float) -> float:
        """xi_T at a point, bilinear in the grid (for reading the map, e.g. at Table 3)."""
        from scipy.interpolate import RegularGridInterpolator

        interp = RegularGridInterpolator((self.inclinations_rad, self.positions_m),
                                         self.total_damping_ratio)
        return float(interp([[inclination_rad, position_m]])[0])


def total_damping_ratio(bridge: Bridge, template: VedRetrofit, position_m: float,
                        inclination_rad: float, linearisation: Optional[Linearisation] = None,
                        n_dampers: Optional[int] = None) -> float:
    """
    xi_T of the first mode with the template's dampers moved to (x, theta) (Eq 10).

    Parameters
    ----------
    bridge : Bridge
        The deck.
    template : VedRetrofit
        Material, shear area, thickness and eccentricity of the dampers (mounts are replaced).
    position_m : float
        x [m], in [0, L/2].
    inclination_rad : float
        theta [rad], in [pi/4, pi/2].
    linearisation : Linearisation, optional
        Reading of Eq 8-10 (e.g. with a calibration ``damping_scale``).
    n_dampers : int, optional
        N_d (multiple of 4); default the template's.

    """
    retrofit = symmetric_retrofit(
        template.material, template.n_dampers if n_dampers is None else n_dampers,
        float(position_m), float(inclination_rad), template.shear_area_m2,
        template.shear_thickness_m, template.eccentricity_m, bridge.span_m)
    return build_modal_system(bridge, retrofit, linearisation, 1).total_damping_ratio


def best_inclination_rad(position_m: float, eccentricity_m: float, span_m: float) -> float:
    """
    Return theta maximising phi_1 at x, clipped to [pi/4, pi/2] (closed form of Eq 5d).

    Notes
    -----
    d phi_1 / d theta = 0 gives tan(theta*) = tan(pi x / L) / (pi e / L).

    """
    a = math.pi * eccentricity_m / span_m
    k = math.pi * position_m / span_m
    theta = math.atan2(math.sin(k), a * math.cos(k))
    return min(max(theta, INCLINATION_MIN_RAD), INCLINATION_MAX_RAD)


def damping_map(bridge: Bridge, template: VedRetrofit,
                linearisation: Optional[Linearisation] = None,
                position_max_m: float = POSITION_MAX_M, n_positions: int = 101,
                n_inclinations: int = 91, progress: Progress = None) -> DampingMap:
    """
    Fig 3: xi_T over x in [0, position_max_m], theta in [pi/4, pi/2], and its maximum.

    Parameters
    ----------
    bridge : Bridge
        The deck.
    template : VedRetrofit
        The dampers (N_d, A, h, e, material); their mounts are moved over the grid.
    linearisation : Linearisation, optional
        Reading of Eq 8-10; the optimum (x, theta) does not depend on it (module notes).
    position_max_m : float
        Upper bound of x [m] (the paper: 2.5 m), at most L/2.
    n_positions, n_inclinations : int
        Grid size (the grid is for the picture; the optimum comes from scipy.optimize).
    progress : callable (done, total), optional
        Called after each grid row.

    Returns
    -------
    DampingMap

    """
    if not (math.isfinite(position_max_m) and 0.0 < position_max_m <= 0.5 * bridge.span_m):
        raise ValueError(f'position_max_m must be in (0, L/2 = {0.5 * bridge.span_m}] m, '
                         f'got {position_max_m!r}')
    if n_positions < 2 or n_inclinations < 2:
        raise ValueError(f'the grid needs at least 2 x 2 nodes, got {n_positions} x '
                         f'{n_inclinations}')
    positions = np.linspace(0.0, position_max_m, n_positions)
    inclinations = np.linspace(INCLINATION_MIN_RAD, INCLINATION_MAX_RAD, n_inclinations)
    grid = np.empty((n_inclinations, n_positions))
    for q, theta in enumerate(inclinations):
        for k, x in enumerate(positions):
            grid[q, k] = total_damping_ratio(bridge, template, x, theta, linearisation)
        if progress is not None:
            progress(q + 1, n_inclinations)
    q_best, k_best = np.unravel_index(int(np.argmax(grid)), grid.shape)

    def negative(point: NDArray[np.float64]) -> float:
        return -total_damping_ratio(bridge, template, point[0], point[1], linearisation)

    start = np.array([positions[k_best], inclinations[q_best]])
    bounds = [(0.0, position_max_m), (INCLINATION_MIN_RAD, INCLINATION_MAX_RAD)]
    found = optimize.minimize(negative, start, method='L-BFGS-B', bounds=bounds,
                              options={'ftol': 1e-14, 'gtol': 1e-12})
    x_opt, theta_opt = (float(v) for v in found.x)
    xi_opt = -float(found.fun)
    if xi_opt < grid[q_best, k_best]:
        x_opt, theta_opt, xi_opt = (float(positions[k_best]), float(inclinations[q_best]),
                                    float(grid[q_best, k_best]))
    return DampingMap(positions, inclinations, grid, x_opt, theta_opt, xi_opt,
                      float(positions[k_best]), float(inclinations[q_best]),
                      float(grid[q_best, k_best]))


# ---------------------------------------------------------------------------------- sizing

@dataclass(frozen=True)
class SizingStep:
    """One N_d tried: the smallest A meeting the limit (None if none up to the maximum)."""

    n_dampers: int
    shear_area_m2: Optional[float]
    worst_peak_acceleration_m_per_s2: float
    worst_train: str
    worst_speed_kmh: float


@dataclass(frozen=True)
class Sizing:
    """
    The smallest N_d (multiple of 4) and the smallest shear area A meeting the limit.

    Attributes
    ----------
    n_dampers : int or None
        None when no N_d up to the maximum tried suffices.
    shear_area_m2 : float or None
        A of one damper [m^2], rounded up to ``area_tolerance_m2``.
    worst_peak_acceleration_m_per_s2 : float
        Worst peak over trains and speeds at (N_d, A) [m/s^2].
    acceleration_limit_m_per_s2, max_design_speed_kmh : float
        The criterion.
    steps : tuple of SizingStep
        Every N_d tried.

    """

    n_dampers: Optional[int]
    shear_area_m2: Optional[float]
    worst_peak_acceleration_m_per_s2: float
    worst_train: str
    worst_speed_kmh: float
    acceleration_limit_m_per_s2: float
    max_design_speed_kmh: float
    steps: tuple[SizingStep, ...]

    @property
    def feasible(self) -> bool:
        """Tell whether a layout meeting the limit was found."""
        return self.n_dampers is not None


SystemFactory = Callable[[int, float], ModalSystem]


def size_dampers(system_for: SystemFactory, max_design_speed_kmh: float,
                 acceleration_limit_m_per_s2: float = BALLASTED_LIMIT_M_PER_S2,
                 trains: Optional[Sequence[Train]] = None, min_speed_kmh: float = 100.0,
                 speed_step_kmh: float = 1.0, shear_area_range_m2: tuple[float, float] = (
                     0.01, 0.2), max_dampers: int = 16, area_tolerance_m2: float = 1e-3,
                 progress: Progress = None) -> Sizing:
    """
    Smallest N_d, then smallest A, with every train's peak acceleration below the limit.

    Parameters
    ----------
    system_for : callable (n_dampers, shear_area_m2) -> ModalSystem
        Builds the retrofitted deck, e.g.
        ``lambda n, a: paper_scenario('paper_bridge_1', True, 'paper', n_dampers=n,
        shear_area_m2=a).modal_system()``.
    max_design_speed_kmh : float
        Highest speed checked [km/h] (EN 1991-2 6.4.6.2: 1.2 x maximum line speed).
    acceleration_limit_m_per_s2 : float
        3.5 m/s^2 ballasted, 5 m/s^2 direct fastening (EN 1990 A2.4.4.2.1(4)P).
    trains : sequence of Train, optional
        Default all HSLM-A.
    min_speed_kmh, speed_step_kmh : float
        Speed grid [km/h] (the envelope refines near peaks).
    shear_area_range_m2 : (float, float)
        Smallest and largest A of one damper considered [m^2].
    max_dampers : int
        Largest N_d tried.
    area_tolerance_m2 : float
        Bisection stops when the bracket is this narrow; the returned A is its upper end.
    progress : callable (done, total), optional
        Called after each envelope.

    Notes
    -----
    Assumes the worst peak decreases with A at fixed N_d (more damping), which holds for the
    paper's bridges; the returned A is checked by a final envelope.

    """
    from .sweep import default_speeds_kmh, envelope

    if not (math.isfinite(max_design_speed_kmh) and max_design_speed_kmh > min_speed_kmh > 0.0):
        raise ValueError(f'max_design_speed_kmh must exceed min_speed_kmh = {min_speed_kmh}, '
                         f'got {max_design_speed_kmh!r}')
    if not acceleration_limit_m_per_s2 > 0.0:
        raise ValueError(f'acceleration_limit_m_per_s2 must be positive, got '
                         f'{acceleration_limit_m_per_s2!r}')
    a_lo, a_hi = (float(v) for v in shear_area_range_m2)
    if not (0.0 < a_lo < a_hi and math.isfinite(a_hi)):
        raise ValueError(f'shear_area_range_m2 must be (min, max) with 0 < min < max, got '
                         f'{shear_area_range_m2!r}')
    if max_dampers < 4:
        raise ValueError(f'max_dampers must be at least 4, got {max_dampers!r}')
    speeds = default_speeds_kmh(min_speed_kmh, max_design_speed_kmh, speed_step_kmh)
    n_bisections = max(1, math.ceil(math.log2((a_hi - a_lo) / area_tolerance_m2)))
    counts = list(range(4, max_dampers + 1, 4))
    total = len(counts) * (n_bisections + 2)
    done = 0

    def worst(n: int, area: float):
        nonlocal done
        result = envelope(system_for(n, area), trains, speeds).worst('acceleration')
        done += 1
        if progress is not None:
            progress(min(done, total), total)
        return result

    steps = []
    for n in counts:
        top = worst(n, a_hi)
        if top.value > acceleration_limit_m_per_s2:
            steps.append(SizingStep(n, None, top.value, top.train, top.speed_kmh))
            continue
        bottom = worst(n, a_lo)
        if bottom.value <= acceleration_limit_m_per_s2:
            lo, hi, best = a_lo, a_lo, bottom
        else:
            lo, hi, best = a_lo, a_hi, top
            while hi - lo > area_tolerance_m2:
                mid = 0.5 * (lo + hi)
                value = worst(n, mid)
                if value.value <= acceleration_limit_m_per_s2:
                    hi, best = mid, value
                else:
                    lo = mid
        steps.append(SizingStep(n, hi, best.value, best.train, best.speed_kmh))
        if progress is not None:
            progress(total, total)
        return Sizing(n, hi, best.value, best.train, best.speed_kmh,
                      acceleration_limit_m_per_s2, max_design_speed_kmh, tuple(steps))
    last = steps[-1]
    if progress is not None:
        progress(total, total)
    return Sizing(None, None, last.worst_peak_acceleration_m_per_s2, last.worst_train,
                  last.worst_speed_kmh, acceleration_limit_m_per_s2, max_design_speed_kmh,
                  tuple(steps))


__all__ = ['DampingMap', 'POSITION_MAX_M', 'Sizing', 'SizingStep', 'best_inclination_rad',
           'damping_map', 'size_dampers', 'total_damping_ratio']
