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
Exact modes of a continuous Euler-Bernoulli beam of equal or unequal spans.

Uniform EI and m, spans L_1..L_n pinned at every support: zero deflection at every support,
zero moment at the two ends, slope and moment continuous over the interior supports. On span
p, xi in [0, L_p],

    phi = a_p sin(beta xi) + b_p cos(beta xi) + c_p exp(-beta xi) + d_p exp(-beta (L_p - xi))

(:class:`.deck_modes.PiecewiseShape`), beta^4 = omega^2 m / EI. The 4 n conditions are a
4 n x 4 n matrix D(beta) with entries of order 1 (each row divided by beta^k, k the order of
the derivative; the two exponentials decay away from their own end, so nothing overflows),
and det D(beta) = 0 is the frequency equation. Its roots are bracketed by the sign changes of
det D on a grid of ROOT_GRID_PER_PI points per pi / L_max of beta and refined by brentq;
every root is kept. The shape is the null vector of D (the last right singular vector),
scaled to max |phi| = 1 (positive there: the grid of NORMALISE_POINTS points per span, refined
by a bounded scalar search around its best point), and
M_i = m integral phi_i^2 by Gauss-Legendre on pieces of at most pi / beta.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, minimize_scalar

from . import eurocode
from .deck_modes import DeckModes, PiecewiseShape
from .yamlio import check_keys, load_yaml

ROOT_GRID_PER_PI = 400          # grid points per pi / L_max of beta for the sign scan
NORMALISE_POINTS = 2001         # points per span where max |phi| = 1 is taken
GAUSS_POINTS = 24               # Gauss-Legendre points per piece of the modal mass integral
SOURCE = 'closed form, continuous'


def _check_spans(span_lengths_m: ArrayLike) -> NDArray[np.float64]:
    spans = np.atleast_1d(np.asarray(span_lengths_m, dtype=float))
    if spans.ndim != 1 or spans.size == 0 or not np.all(np.isfinite(spans) & (spans > 0.0)):
        raise ValueError(f'span_lengths_m must be positive and finite, got {span_lengths_m!r}')
    return spans


def _rows(beta: NDArray, xi_at_end: bool, h: NDArray, derivative: int) -> NDArray:
    """(4, B) scaled phi^(k) / beta^k of the four basis functions at xi = 0 or xi = h."""
    s = np.sin(beta * h) if xi_at_end else np.zeros_like(beta)
    c = np.cos(beta * h) if xi_at_end else np.ones_like(beta)
    far = np.exp(-beta * h)
    e_minus, e_plus = (far, np.ones_like(beta)) if xi_at_end else (np.ones_like(beta), far)
    if derivative == 0:
        return np.stack([s, c, e_minus, e_plus])
    if derivative == 1:
        return np.stack([c, -s, -e_minus, e_plus])
    return np.stack([-s, -c, e_minus, e_plus])


def frequency_matrix(wavenumbers_per_m: ArrayLike, span_lengths_m: ArrayLike) -> NDArray:
    """
    Return D(beta), shape (B, 4 n, 4 n): the support and continuity conditions.

    Rows: phi = 0 and phi'' = 0 at the left end; at each interior support phi_p(L_p) = 0,
    phi_{p+1}(0) = 0, phi_p'(L_p) = phi_{p+1}'(0), phi_p''(L_p) = phi_{p+1}''(0); phi = 0 and
    phi'' = 0 at the right end. Columns (a_p, b_p, c_p, d_p) of every span.
    """
    spans = _check_spans(span_lengths_m)
    beta = np.atleast_1d(np.asarray(wavenumbers_per_m, dtype=float))
    n = spans.size
    out = np.zeros((beta.size, 4 * n, 4 * n))
    row = 0

    def put(span: int, at_end: bool, derivative: int, sign: float = 1.0) -> None:
        out[:, row, 4 * span:4 * span + 4] += sign * _rows(beta, at_end, spans[span],
                                                           derivative).T

    for k in (0, 2):
        put(0, False, k)
        row += 1
    for p in range(n - 1):
        put(p, True, 0)
        row += 1
        put(p + 1, False, 0)
        row += 1
        for k in (1, 2):
            put(p, True, k)
            put(p + 1, False, k, -1.0)
            row += 1
    for k in (0, 2):
        put(n - 1, True, k)
        row += 1
    return out


def _determinant(beta: float, spans: NDArray) -> float:
    return float(np.linalg.det(frequency_matrix(beta, spans)[0]))


def wavenumbers_per_m(span_lengths_m: ArrayLike, max_wavenumber_per_m: float
                      ) -> NDArray[np.float64]:
    """
    Return every root beta of det D(beta) = 0 up to ``max_wavenumber_per_m`` [1/m], ascending.

    Notes
    -----
    A sign scan of det D on ROOT_GRID_PER_PI points per pi / L_max (from a quarter of
    pi / L_max: no root lies below pi / L_max, the longest span's own first mode, as the
    other spans only stiffen it), then brentq to 1e-14 relative.

    """
    spans = _check_spans(span_lengths_m)
    step = math.pi / spans.max() / ROOT_GRID_PER_PI
    grid = np.arange(0.25 * math.pi / spans.max(), max_wavenumber_per_m + step, step)
    det = np.linalg.det(frequency_matrix(grid, spans))
    roots = []
    exact = np.flatnonzero(det == 0.0)
    roots.extend(grid[exact].tolist())
    change = np.flatnonzero(det[:-1] * det[1:] < 0.0)
    for i in change:
        roots.append(brentq(_determinant, grid[i], grid[i + 1], args=(spans,),
                            xtol=1e-15, rtol=1e-14, maxiter=200))
    roots = np.sort(np.array(roots, dtype=float))
    return roots[roots <= max_wavenumber_per_m]


def mode_shape(wavenumber_per_m: float, span_lengths_m: ArrayLike) -> PiecewiseShape:
    """
    Return the shape at a root beta: the null vector of D, max |phi| = 1 (positive there).

    The breaks are the supports, from 0 at the left end.
    """
    spans = _check_spans(span_lengths_m)
    matrix = frequency_matrix(wavenumber_per_m, spans)[0]
    _, _, vt = np.linalg.svd(matrix)
    coefficients = vt[-1].reshape(spans.size, 4)
    breaks = np.concatenate([[0.0], np.cumsum(spans)])
    shape = PiecewiseShape(breaks, wavenumber_per_m, coefficients)
    grid = np.concatenate([np.linspace(breaks[p], breaks[p + 1], NORMALISE_POINTS)
                           for p in range(spans.size)])
    values = shape.values(grid)
    at = int(np.argmax(np.abs(values)))
    step = grid[1] - grid[0]
    best = minimize_scalar(lambda x: -abs(float(shape.values([x])[0])), method='bounded',
                           bounds=(max(grid[0], grid[at] - step), min(grid[-1], grid[at] + step)),
                           options={'xatol': 1e-10 * spans.sum()})
    peak = float(shape.values([best.x])[0])
    if abs(peak) < abs(values[at]):
        peak = float(values[at])
    return PiecewiseShape(breaks, wavenumber_per_m, coefficients / peak)


def shape_integral(shape: PiecewiseShape) -> float:
    """Return integral of phi^2 over the deck [m] (Gauss-Legendre, pieces <= pi / beta)."""
    nodes, weights = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    total = 0.0
    for lo, hi in zip(shape.breaks_m[:-1], shape.breaks_m[1:]):
        parts = max(1, math.ceil((hi - lo) * shape.wavenumber_per_m / math.pi))
        edges = np.linspace(lo, hi, parts + 1)
        half = 0.5 * np.diff(edges)
        x = (0.5 * (edges[:-1] + edges[1:]))[:, None] + half[:, None] * nodes[None, :]
        total += float((shape.values(x.ravel()).reshape(x.shape) ** 2 * weights
                        * half[:, None]).sum())
    return total


def _frequency_hz(beta: NDArray, bending_stiffness_n_m2: float,
                  mass_per_length_kg_per_m: float) -> NDArray:
    # omega = beta^2 sqrt(EI / m)
    return beta ** 2 * math.sqrt(bending_stiffness_n_m2 / mass_per_length_kg_per_m) / (
        2.0 * math.pi)


def _wavenumber(frequency_hz: float, bending_stiffness_n_m2: float,
                mass_per_length_kg_per_m: float) -> float:
    return math.sqrt(2.0 * math.pi * frequency_hz) * (
        mass_per_length_kg_per_m / bending_stiffness_n_m2) ** 0.25


def deck_damping_ratio(deck_type: str, span_lengths_m: ArrayLike) -> float:
    """
    Return the default damping ratio of a continuous deck: Table 6.6 at the mean span.

    EN 1991-2 6.4.6.3.1, Table 6.6 lower bound with L the mean of the spans (EUROCODE.md
    gives no rule of its own for continuous decks; the mean span is the choice here). The
    Figure 6.15 interaction damping (derived for simply supported spans) is not added.
    """
    spans = _check_spans(span_lengths_m)
    return eurocode.lower_bound_damping_ratio(deck_type, float(spans.mean()))


def continuous_beam_modes(span_lengths_m: ArrayLike, bending_stiffness_n_m2: float,
                          mass_per_length_kg_per_m: float,
                          n_modes: Union[int, str] = 'eurocode',
                          damping_ratio: Optional[float] = None,
                          deck_type: str = 'prestressed_concrete',
                          sensor_positions_m: Optional[ArrayLike] = None,
                          name: str = 'continuous beam') -> DeckModes:
    """
    Return the modes of a continuous beam pinned at every support as DeckModes.

    Parameters
    ----------
    span_lengths_m : array_like (n,)
        L_1..L_n [m], equal or unequal.
    bending_stiffness_n_m2 : float
        EI [N m^2], the same on every span.
    mass_per_length_kg_per_m : float
        m [kg/m].
    n_modes : int or 'eurocode'
        A count, or every mode up to max(30 Hz, 1.5 n0, n3) (EN 1990 A2.4.4.2.1(4)P,
        :func:`.eurocode.cutoff_frequency_hz`).
    damping_ratio : float, optional
        xi of every mode; default :func:`deck_damping_ratio`.
    deck_type : str
        For the default damping (:data:`.eurocode.DECK_TYPES`).
    sensor_positions_m : array_like, optional
        Default the mid-span of every span [m from the left end].
    name : str
        Display name.

    """
    spans = _check_spans(span_lengths_m)
    ei, m = bending_stiffness_n_m2, mass_per_length_kg_per_m
    for label, value in (('bending_stiffness_n_m2', ei), ('mass_per_length_kg_per_m', m)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
            raise ValueError(f'{label} must be positive and finite, got {value!r}')
    if n_modes == 'eurocode':
        reach = 4.0 * math.pi / spans.min()
        while True:
            beta = wavenumbers_per_m(spans, reach)
            if beta.size >= 3:
                freq = _frequency_hz(beta, ei, m)
                cutoff = eurocode.cutoff_frequency_hz(freq[0], freq[2])
                if _frequency_hz(np.array([reach]), ei, m)[0] > cutoff:
                    beta = beta[freq <= cutoff]
                    break
                reach = max(2.0 * reach, 1.01 * _wavenumber(cutoff, ei, m))
            else:
                reach *= 2.0
    elif isinstance(n_modes, (int, np.integer)) and not isinstance(n_modes, bool) \
            and n_modes >= 1:
        reach = (n_modes + 1) * math.pi / spans.min()
        beta = wavenumbers_per_m(spans, reach)
        while beta.size < n_modes:
            reach *= 1.5
            beta = wavenumbers_per_m(spans, reach)
        beta = beta[:n_modes]
    else:
        raise ValueError(f"n_modes must be a positive integer or 'eurocode', got {n_modes!r}")
    xi = deck_damping_ratio(deck_type, spans) if damping_ratio is None else damping_ratio
    if not (isinstance(xi, (int, float)) and 0.0 <= xi < 1.0):
        raise ValueError(f'damping_ratio must be in [0, 1), got {xi!r}')
    shapes = tuple(mode_shape(float(b), spans) for b in beta)
    breaks = shapes[0].breaks_m
    sensors = (0.5 * (breaks[:-1] + breaks[1:]) if sensor_positions_m is None
               else np.atleast_1d(np.asarray(sensor_positions_m, dtype=float)))
    return DeckModes(
        name=name, frequencies_hz=_frequency_hz(beta, ei, m),
        modal_masses_kg=np.array([m * shape_integral(s) for s in shapes]),
        damping_ratios=np.full(beta.size, float(xi)), shapes=shapes,
        sensor_positions_m=sensors, span_lengths_m=spans, source=SOURCE)


DECK_FILE_KEYS = ('name', 'spans_m', 'bending_stiffness_n_m2', 'mass_per_length_kg_per_m',
                  'damping_ratio', 'deck_type', 'modes', 'sensors_m')
MAX_SPANS = 20


@dataclass(frozen=True)
class DeckFile:
    """
    A continuous deck as a user describes it (a deck YAML file).

    Attributes
    ----------
    name : str
    spans_m : tuple of float
        L_1..L_n [m].
    bending_stiffness_n_m2 : float
        EI [N m^2].
    mass_per_length_kg_per_m : float
        m [kg/m].
    damping_ratio : float or None
        xi of every mode; None: :func:`deck_damping_ratio`.
    deck_type : str
        One of :data:`.eurocode.DECK_TYPES`.
    modes : int or 'eurocode'
        The mode count (:func:`continuous_beam_modes`).
    sensors_m : tuple of float or None
        Sensor positions [m from the left end]; None: every mid-span.

    """

    name: str
    spans_m: tuple[float, ...]
    bending_stiffness_n_m2: float
    mass_per_length_kg_per_m: float
    damping_ratio: Optional[float] = None
    deck_type: str = 'prestressed_concrete'
    modes: Union[int, str] = 'eurocode'
    sensors_m: Optional[tuple[float, ...]] = None

    def deck_modes(self, modes: Union[int, str, None] = None) -> DeckModes:
        """Return the DeckModes of this deck (``modes`` overrides the file's)."""
        return continuous_beam_modes(self.spans_m, self.bending_stiffness_n_m2,
                                     self.mass_per_length_kg_per_m,
                                     self.modes if modes is None else modes,
                                     self.damping_ratio, self.deck_type, self.sensors_m,
                                     self.name)


def _positive(value: Any, key: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value > 0.0):
        raise ValueError(f'{source}: {key} must be a positive number, got {value!r}')
    return float(value)


def load_deck_file(path: Union[str, Path]) -> DeckFile:
    """
    Read a deck YAML file (keys :data:`DECK_FILE_KEYS`; unknown keys are refused).

    ``spans_m``, ``bending_stiffness_n_m2`` and ``mass_per_length_kg_per_m`` are required;
    ``modes`` is a positive count or 'eurocode' (default); ``sensors_m`` must lie on the deck.
    """
    source = str(path)
    data = load_yaml(path, 'deck file')
    if not isinstance(data, dict):
        raise ValueError(f'{source}: a deck file is a mapping of {", ".join(DECK_FILE_KEYS)}')
    check_keys(data, DECK_FILE_KEYS, '', source)
    for key in ('spans_m', 'bending_stiffness_n_m2', 'mass_per_length_kg_per_m'):
        if key not in data:
            raise ValueError(f'{source}: {key} is required')
    spans = data['spans_m']
    if not isinstance(spans, list) or not 1 <= len(spans) <= MAX_SPANS:
        raise ValueError(f'{source}: spans_m must be a list of 1 to {MAX_SPANS} lengths [m]')
    spans_m = tuple(_positive(v, 'spans_m', source) for v in spans)
    deck_type = data.get('deck_type', 'prestressed_concrete')
    if deck_type not in eurocode.DECK_TYPES:
        raise ValueError(f'{source}: deck_type must be one of {eurocode.DECK_TYPES}, '
                         f'got {deck_type!r}')
    modes = data.get('modes', 'eurocode')
    if modes != 'eurocode' and (isinstance(modes, bool) or not isinstance(modes, int)
                                or not 1 <= modes <= 60):
        raise ValueError(f"{source}: modes must be 1..60 or 'eurocode', got {modes!r}")
    xi = data.get('damping_ratio')
    if xi is not None and (isinstance(xi, bool) or not isinstance(xi, (int, float))
                           or not 0.0 <= xi < 1.0):
        raise ValueError(f'{source}: damping_ratio must be in [0, 1), got {xi!r}')
    sensors = data.get('sensors_m')
    if sensors is not None:
        if not isinstance(sensors, list) or not sensors or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not
                0.0 <= v <= sum(spans_m) for v in sensors):
            raise ValueError(f'{source}: sensors_m must be a list of positions on the deck, '
                             f'0 to {sum(spans_m):g} m')
        sensors = tuple(float(v) for v in sensors)
    name = str(data.get('name', Path(path).stem))
    return DeckFile(name, spans_m, _positive(data['bending_stiffness_n_m2'],
                                             'bending_stiffness_n_m2', source),
                    _positive(data['mass_per_length_kg_per_m'], 'mass_per_length_kg_per_m',
                              source),
                    None if xi is None else float(xi), deck_type, modes, sensors)
