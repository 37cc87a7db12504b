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
A deck described by its modes along the track line: any deck, one record.

Every mode shape is piecewise in the Euler-Bernoulli beam's own functions: on piece p,
xi = x - x_p in [0, h_p] (h_p = x_{p+1} - x_p),

    phi(x) = a_p sin(beta xi) + b_p cos(beta xi) + c_p exp(-beta xi) + d_p exp(-beta (h_p - xi))

with one wavenumber beta [1/m] per mode (beta^4 = omega^2 m / EI on a uniform beam). The
hyperbolic part is written as two exponentials that decay away from the piece's ends, so no
term is large where the shape is small (no cancellation however long the piece). A load
moving at v gives a modal force that is a sum of exponentials in time with exponents
+-i beta v, -beta v and +beta v between two piece crossings: the response stays exact with
the solver's event recursion.

* a simply supported span: one piece, (a, b, c, d) = (1, 0, 0, 0), beta = n pi / L for
  mode n (:func:`simply_supported_modes`);
* a continuous beam: one piece per span (the exact shapes, :mod:`.continuous_beam`);
* an FE export: one piece per interval between stations, fitted in the same basis
  (:mod:`.fe_modes`, the fit error stated).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bridge import Bridge


@dataclass(frozen=True, eq=False)
class PiecewiseShape:
    """
    One mode shape along the track, piecewise in sin, cos and two decaying exponentials.

    Attributes
    ----------
    breaks_m : ndarray (P + 1,)
        Piece ends x_p along the track [m], strictly increasing; the first is where a load
        first reaches the deck, the last where it leaves.
    wavenumber_per_m : float
        beta [1/m], positive.
    coefficients : ndarray (P, 4)
        (a_p, b_p, c_p, d_p) of every piece [dimensionless: the shape's scale].

    """

    breaks_m: NDArray[np.float64]
    wavenumber_per_m: float
    coefficients: NDArray[np.float64]

    def __post_init__(self) -> None:
        breaks = np.asarray(self.breaks_m, dtype=float)
        coefficients = np.asarray(self.coefficients, dtype=float)
        if breaks.ndim != 1 or breaks.size < 2 or not np.all(np.isfinite(breaks)):
            raise ValueError('breaks_m must be at least two finite positions')
        if not np.all(np.diff(breaks) > 0.0):
            raise ValueError('breaks_m must be strictly increasing')
        beta = self.wavenumber_per_m
        if not (math.isfinite(beta) and beta > 0.0):
            raise ValueError(f'wavenumber_per_m must be positive and finite, got {beta!r}')
        if coefficients.shape != (breaks.size - 1, 4) or not np.all(np.isfinite(coefficients)):
            raise ValueError(f'coefficients must be finite, of shape ({breaks.size - 1}, 4), '
                             f'got {coefficients.shape}')
        object.__setattr__(self, 'breaks_m', breaks)
        object.__setattr__(self, 'coefficients', coefficients)

    @property
    def n_pieces(self) -> int:
        """Return the number of pieces P."""
        return int(self.coefficients.shape[0])

    def values(self, positions_m: ArrayLike, derivative: int = 0) -> NDArray[np.float64]:
        """
        Return phi^(derivative)(x) at the positions [1/m^derivative], 0 off the deck.

        At a break the piece to its right is used (the last break: the last piece).
        """
        x = np.asarray(positions_m, dtype=float)
        breaks = self.breaks_m
        piece = np.clip(np.searchsorted(breaks, x, side='right') - 1, 0, self.n_pieces - 1)
        xi = x - breaks[piece]
        h = breaks[piece + 1] - breaks[piece]
        beta = self.wavenumber_per_m
        a, b, c, d = (self.coefficients[piece, k] for k in range(4))
        k = derivative
        # d^k/dxi^k of sin, cos: beta^k sin(. + k pi / 2), cos(. + k pi / 2)
        value = beta ** k * (a * np.sin(beta * xi + k * math.pi / 2)
                             + b * np.cos(beta * xi + k * math.pi / 2)
                             + c * (-1.0) ** k * np.exp(-beta * xi)
                             + d * np.exp(-beta * (h - xi)))
        on_deck = (x >= breaks[0]) & (x <= breaks[-1])
        return np.where(on_deck, value, 0.0)


@dataclass(frozen=True, eq=False)
class DeckModes:
    """
    A deck by its modes: what the exact solver of any deck needs.

    Attributes
    ----------
    name : str
        Display name.
    frequencies_hz : ndarray (N,)
        Natural frequencies n_i [Hz], positive, ascending.
    modal_masses_kg : ndarray (N,)
        M_i = integral of m phi_i^2 over the deck [kg] for the shapes as given.
    damping_ratios : ndarray (N,)
        xi_i of every mode, in [0, 1).
    shapes : tuple of PiecewiseShape
        phi_i along the track line, all with the same breaks.
    sensor_positions_m : ndarray (S,)
        Where the outputs are read (e.g. each span's mid-span) [m along the track].
    span_lengths_m : ndarray (n_spans,)
        The spans between supports [m], for the Eurocode rules that depend on a span
        (damping, limits); pieces of an FE export need not be spans.
    source : str
        Where the modes came from ('closed form, simply supported', 'closed form,
        continuous', or the FE export's file and its fit error).

    """

    name: str
    frequencies_hz: NDArray[np.float64]
    modal_masses_kg: NDArray[np.float64]
    damping_ratios: NDArray[np.float64]
    shapes: tuple[PiecewiseShape, ...]
    sensor_positions_m: NDArray[np.float64]
    span_lengths_m: NDArray[np.float64]
    source: str = ''

    def __post_init__(self) -> None:
        arrays = {}
        for name in ('frequencies_hz', 'modal_masses_kg', 'damping_ratios',
                     'sensor_positions_m', 'span_lengths_m'):
            value = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            if value.ndim != 1 or value.size == 0 or not np.all(np.isfinite(value)):
                raise ValueError(f'{name} must be a non-empty list of finite numbers')
            arrays[name] = value
            object.__setattr__(self, name, value)
        n = arrays['frequencies_hz'].size
        if not np.all(arrays['frequencies_hz'] > 0.0) or np.any(
                np.diff(arrays['frequencies_hz']) < 0.0):
            raise ValueError('frequencies_hz must be positive and ascending')
        if not np.all(arrays['modal_masses_kg'] > 0.0):
            raise ValueError('modal_masses_kg must be positive')
        if not np.all((arrays['damping_ratios'] >= 0.0) & (arrays['damping_ratios'] < 1.0)):
            raise ValueError('damping_ratios must be in [0, 1)')
        if not np.all(arrays['span_lengths_m'] > 0.0):
            raise ValueError('span_lengths_m must be positive')
        if arrays['modal_masses_kg'].size != n or arrays['damping_ratios'].size != n \
                or len(self.shapes) != n:
            raise ValueError(f'{n} frequencies need {n} modal masses, damping ratios and '
                             'shapes')
        breaks = self.shapes[0].breaks_m
        if any(s.breaks_m.shape != breaks.shape or not np.array_equal(s.breaks_m, breaks)
               for s in self.shapes):
            raise ValueError('every shape must have the same breaks')
        sensors = arrays['sensor_positions_m']
        if np.any((sensors < breaks[0]) | (sensors > breaks[-1])):
            raise ValueError('sensor_positions_m must lie on the deck')
        object.__setattr__(self, 'shapes', tuple(self.shapes))

    @property
    def n_modes(self) -> int:
        """Return the number of modes N."""
        return int(self.frequencies_hz.size)

    @property
    def breaks_m(self) -> NDArray[np.float64]:
        """Return the piece ends along the track [m] (the same for every mode)."""
        return self.shapes[0].breaks_m

    @property
    def length_m(self) -> float:
        """Return the deck's length along the track [m]."""
        return float(self.breaks_m[-1] - self.breaks_m[0])

    @property
    def circular_frequencies_rad_per_s(self) -> NDArray[np.float64]:
        """omega_i = 2 pi n_i [rad/s]."""
        return 2.0 * math.pi * self.frequencies_hz

    def shape_matrix(self, positions_m: ArrayLike, derivative: int = 0) -> NDArray[np.float64]:
        """Return phi_i^(derivative)(x_s), shape (S, N)."""
        x = np.atleast_1d(np.asarray(positions_m, dtype=float))
        return np.stack([s.values(x, derivative) for s in self.shapes], axis=1)

    def truncated(self, n_modes: int) -> 'DeckModes':
        """Return the first ``n_modes`` modes."""
        if not 1 <= n_modes <= self.n_modes:
            raise ValueError(f'n_modes must be in 1..{self.n_modes}, got {n_modes!r}')
        return DeckModes(self.name, self.frequencies_hz[:n_modes],
                         self.modal_masses_kg[:n_modes], self.damping_ratios[:n_modes],
                         self.shapes[:n_modes], self.sensor_positions_m, self.span_lengths_m,
                         self.source)


def simply_supported_modes(bridge: Bridge, n_modes: int,
                           sensor_positions_m: Optional[ArrayLike] = None) -> DeckModes:
    """
    Return the simply supported span of ``bridge`` as DeckModes (Eq 5b).

    phi_i = sin(i pi x / L) on one piece [0, L], M_i = m L / 2, the bridge's frequencies and
    damping ratio; sensors default to mid-span. The same deck as :mod:`.solver` solves, so
    the two paths can be held to each other.
    """
    if n_modes < 1:
        raise ValueError(f'n_modes must be >= 1, got {n_modes!r}')
    span = bridge.span_m
    breaks = np.array([0.0, span])
    shapes = tuple(PiecewiseShape(breaks, i * math.pi / span, np.array([[1.0, 0.0, 0.0, 0.0]]))
                   for i in range(1, n_modes + 1))
    sensors = np.array([0.5 * span]) if sensor_positions_m is None else sensor_positions_m
    return DeckModes(
        name=bridge.name,
        frequencies_hz=np.array([bridge.natural_frequency_hz(i) for i in range(1, n_modes + 1)]),
        modal_masses_kg=np.full(n_modes, bridge.modal_mass_kg),
        damping_ratios=np.full(n_modes, bridge.damping_ratio),
        shapes=shapes, sensor_positions_m=np.atleast_1d(np.asarray(sensors, dtype=float)),
        span_lengths_m=np.array([span]), source='closed form, simply supported')
