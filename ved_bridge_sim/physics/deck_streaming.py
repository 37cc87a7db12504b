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
The live engine of any deck given by its modes (:class:`.deck_modes.DeckModes`), exact.

:class:`DeckStreamingResponse` is fed one axle at a time as :class:`.streaming.StreamingResponse`
is (the same calls: ``add_axle`` with a late axle superposed exactly, ``advance``,
``evaluate``, ``snapshot``, ``reset``); :func:`deck_window_peaks` gives the exact extremes of
a window from a snapshot (:func:`.streaming.window_peaks` for a deck).

Algorithm (no time step). Mode i obeys q'' + 2 xi omega q' + omega^2 q = sum_a P_a
phi_i(x_a(t)) / M_i. On piece p an axle at xi = x - x_p loads it with a sin(beta xi) +
b cos(beta xi) + c exp(-beta xi) + d exp(-beta (h - xi)); with xi = xi_e + v tau its
particular solution is, D(s) = s^2 + 2 xi omega s + omega^2,

    q_a = (P / M) [Re((b - i a) e^{i beta xi} / D(i beta v)) + c e^{-beta xi} / D(-beta v)
                   + d e^{-beta (h - xi)} / D(beta v)],

evaluated directly as a function of the axle's position, never propagated: every term is
bounded on its piece. The rest of q is free vibration, Re(C e^{lambda t}) with lambda =
-xi omega + i omega sqrt(1 - xi^2), propagated forwards (it only decays). When an axle
crosses a break (entry, interior support or station, exit), its particular solution jumps
from the old piece's at xi = h (0 before entry) to the new piece's at xi = 0 (0 after exit);
the jump is taken off the free part so that q and q' stay continuous:
C += q0 - i (v0 + xi omega q0) / omega_d with (q0, v0) = -(jump of q, q'). A forward
exp(+beta v t) state, whose rounding grows without bound on a long train, never appears.
Peaks of a window: :func:`.extrema.segment_extrema` (which takes growing terms) on the
window's crossings, each segment's coefficients those of the engine at its start.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import heapq
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .deck_modes import DeckModes
from .deck_solver import deck_batch_peaks, DeckSystem, free_vibration_duration_s
from .extrema import segment_extrema
from .solver import _value_at, PassagePeaks
from .trains import Train

# distinct speeds whose transfer factors are kept (beyond it, those of no open axle are dropped)
SPEED_MEMORY = 256


@dataclass(frozen=True, eq=False)
class _Transfer:
    """1 / D(i beta v), 1 / D(-beta v), 1 / D(beta v) of every mode (N,) at one speed."""

    oscillating: NDArray[np.complex128]
    decaying: NDArray[np.float64]
    growing: NDArray[np.float64]


@dataclass(frozen=True)
class DeckAxle:
    """One axle on (or bound for) the deck: entry at x_0 [s], load [N], speed [m/s], piece."""

    entry_time_s: float
    load_n: float
    speed_m_per_s: float
    piece: int          # -1 before its entry, P after its exit; crossings piece + 1..P pending


@dataclass(frozen=True, eq=False)
class DeckEngineSnapshot:
    """
    A copy of a :class:`DeckStreamingResponse` at ``time_s``.

    ``free``: the complex free-vibration amplitudes C_i (N,) [m]; ``axles``: the axles whose
    crossings are not all applied (their pending crossings follow from ``piece``).

    """

    time_s: float
    free: NDArray[np.complex128]
    axles: tuple[DeckAxle, ...]


class DeckStreamingResponse:
    """
    The exact response of a DeckModes deck at one sensor, fed one axle at a time.

    Parameters
    ----------
    deck : DeckModes
        Every mode underdamped with 0 < damping ratio < 1.
    sensor_position_m : float, optional
        Where the response is read [m along the track]; default the deck's first sensor.

    """

    def __init__(self, deck: DeckModes, sensor_position_m: Optional[float] = None) -> None:
        xi = deck.damping_ratios
        if not np.all((xi > 0.0) & (xi < 1.0)):
            raise ValueError('the live deck engine needs every damping ratio in (0, 1), got '
                             f'{xi.tolist()}')
        self.deck = deck
        self.system = DeckSystem(deck)
        sensor = (float(deck.sensor_positions_m[0]) if sensor_position_m is None
                  else float(sensor_position_m))
        breaks = deck.breaks_m
        if not (math.isfinite(sensor) and breaks[0] <= sensor <= breaks[-1]):
            raise ValueError(f'sensor_position_m must lie on the deck ({breaks[0]:g} to '
                             f'{breaks[-1]:g} m), got {sensor_position_m!r}')
        self.sensor_position_m = sensor
        self._offsets_m = breaks - breaks[0]                     # (P + 1,)
        self._lengths_m = np.diff(breaks)                        # (P,)
        self._n_pieces = self._lengths_m.size
        self._beta = np.array([s.wavenumber_per_m for s in deck.shapes])       # (N,)
        self._coef = np.stack([s.coefficients for s in deck.shapes], axis=1)   # (P, N, 4)
        omega = deck.circular_frequencies_rad_per_s
        self._omega = omega
        self._xi = xi
        self._omega_d = omega * np.sqrt(1.0 - xi ** 2)
        self._lam = -xi * omega + 1j * self._omega_d
        self._inv_mass = 1.0 / deck.modal_masses_kg
        self._phi = deck.shape_matrix([sensor])[0]               # (N,)
        self._transfers: dict[float, _Transfer] = {}
        self.reset()

    # ------------------------------------------------------------------------------- state

    def reset(self, time_s: float = 0.0) -> None:
        """Forget every axle; the deck is at rest at ``time_s``."""
        self._time_s = float(time_s)
        self._free = np.zeros(self._lam.size, complex)
        self._axles: dict[int, DeckAxle] = {}
        self._pending: list[tuple[float, int, int, int]] = []   # (when, sequence, axle, break)
        self._sequence = 0
        self._next_id = 0
        self._arrays: Optional[tuple] = None

    @property
    def time_s(self) -> float:
        """Return the instant the state refers to [s]."""
        return self._time_s

    @property
    def axles_pending(self) -> int:
        """Break crossings (entries, interior breaks, exits) scheduled after :attr:`time_s`."""
        return len(self._pending)

    @property
    def speeds_on_deck(self) -> frozenset:
        """Return the distinct speeds [m/s] of the axles whose crossings are still open."""
        return frozenset(a.speed_m_per_s for a in self._axles.values())

    @property
    def cached_speeds(self) -> int:
        """How many transfer factors (one set per distinct speed) are kept."""
        return len(self._transfers)

    def _transfer(self, speed_m_per_s: float) -> _Transfer:
        if speed_m_per_s not in self._transfers:
            if len(self._transfers) >= SPEED_MEMORY:
                for v in [v for v in self._transfers if v not in self.speeds_on_deck]:
                    del self._transfers[v]
            omega, xi, bv = self._omega, self._xi, self._beta * speed_m_per_s

            def inverse(s):
                return 1.0 / (s * s + 2.0 * xi * omega * s + omega ** 2)

            self._transfers[speed_m_per_s] = _Transfer(inverse(1j * bv), inverse(-bv),
                                                       inverse(bv))
        return self._transfers[speed_m_per_s]

    # --------------------------------------------------------------------------- particulars

    def _particular(self, piece: int, xi_m: float, load_n: float, speed_m_per_s: float
                    ) -> tuple[NDArray, NDArray]:
        """Return the particular q, q' (N,) of one axle on ``piece`` at xi_m (0 off the deck)."""
        if not 0 <= piece < self._n_pieces:
            zero = np.zeros(self._lam.size)
            return zero, zero
        fixed = self._fixed(np.array([piece]), np.array([load_n]), np.array([speed_m_per_s]),
                            [self._transfer(speed_m_per_s)])
        terms = self._terms(fixed, np.array([xi_m]))
        return (self._sum_terms(terms, 0)[0], self._sum_terms(terms, 1)[0])

    def _fixed(self, pieces: NDArray, loads_n: NDArray, speeds: NDArray,
               transfers: Sequence[_Transfer]) -> tuple[NDArray, ...]:
        """Return what the particular terms of axles (K,) on their pieces keep (K, N) arrays."""
        a, b, c, d = np.moveaxis(self._coef[pieces], 2, 0)          # each (K, N)
        scale = loads_n[:, None] * self._inv_mass[None, :]
        bv = self._beta[None, :] * speeds[:, None]
        return (scale * (b - 1j * a) * np.stack([t.oscillating for t in transfers]),
                scale * c * np.stack([t.decaying for t in transfers]),
                scale * d * np.stack([t.growing for t in transfers]),
                self._lengths_m[pieces][:, None], 1j * bv, -bv, bv)

    def _terms(self, fixed: tuple[NDArray, ...], xi_m: NDArray) -> tuple[NDArray, ...]:
        """Return the coefficients (K, N) and exponents (K, N) of the three particular terms."""
        osc_0, dec_0, gro_0, h, nu_osc, nu_dec, nu_gro = fixed
        beta = self._beta[None, :]
        xi = xi_m[:, None]
        return (osc_0 * np.exp(1j * beta * xi), nu_osc, dec_0 * np.exp(-beta * xi), nu_dec,
                gro_0 * np.exp(-beta * (h - xi)), nu_gro)

    @staticmethod
    def _sum_terms(terms: tuple[NDArray, ...], derivative: int) -> NDArray:
        """Return the particular q^(derivative) (K, N) from :meth:`_terms`."""
        osc, nu_osc, dec, nu_dec, gro, nu_gro = terms
        k = derivative
        return (osc * nu_osc ** k).real + dec * nu_dec ** k + gro * nu_gro ** k

    def _jump(self, axle: DeckAxle, crossed: int) -> NDArray[np.complex128]:
        """Return the change of C (N,) at ``axle``'s crossing of break ``crossed``, then."""
        p = crossed
        old_q, old_v = self._particular(p - 1, float(self._lengths_m[p - 1]) if p >= 1 else 0.0,
                                        axle.load_n, axle.speed_m_per_s)
        new_q, new_v = self._particular(p, 0.0, axle.load_n, axle.speed_m_per_s)
        q0, v0 = old_q - new_q, old_v - new_v            # what keeps q and q' continuous
        return q0 - 1j * (v0 + self._xi * self._omega * q0) / self._omega_d

    def _cross(self, axle_id: int, crossed: int, when_s: float) -> None:
        """Apply a crossing at ``when_s`` <= time_s onto the free part at time_s."""
        axle = self._axles[axle_id]
        self._free += self._jump(axle, crossed) * np.exp(self._lam * (self._time_s - when_s))
        if crossed >= self._n_pieces:
            del self._axles[axle_id]
        else:
            self._axles[axle_id] = replace(axle, piece=crossed)
        self._arrays = None

    # --------------------------------------------------------------------------------- feed

    def add_axle(self, entry_time_s: float, load_n: float, speed_m_per_s: float) -> bool:
        """
        Schedule one axle reaching the deck's first break at ``entry_time_s`` [s].

        It crosses break p at entry + (x_p - x_0) / v; crossings before :attr:`time_s` are
        superposed exactly at once.

        Returns
        -------
        bool
            True when its entry lies before :attr:`time_s` (a late axle).

        """
        for name, value in (('entry_time_s', entry_time_s), ('load_n', load_n),
                            ('speed_m_per_s', speed_m_per_s)):
            if not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
        if load_n <= 0.0:
            raise ValueError(f'load_n must be positive, got {load_n!r}')
        if speed_m_per_s <= 0.0:
            raise ValueError(f'speed_m_per_s must be positive, got {speed_m_per_s!r}')
        speed = float(speed_m_per_s)
        self._transfer(speed)
        axle_id = self._next_id
        self._next_id += 1
        self._axles[axle_id] = DeckAxle(float(entry_time_s), float(load_n), speed, -1)
        self._schedule(axle_id, 0)
        return float(entry_time_s) < self._time_s

    def _schedule(self, axle_id: int, first: int) -> None:
        """Apply the crossings from ``first`` already passed, queue the rest."""
        axle = self._axles[axle_id]
        for p in range(first, self._n_pieces + 1):
            when = axle.entry_time_s + self._offsets_m[p] / axle.speed_m_per_s
            if when < self._time_s:
                self._cross(axle_id, p, when)
            else:
                heapq.heappush(self._pending, (when, self._sequence, axle_id, p))
                self._sequence += 1
        self._arrays = None

    def _propagate(self, time_s: float) -> None:
        dt = time_s - self._time_s
        if dt:
            self._free *= np.exp(self._lam * dt)
        self._time_s = time_s

    def advance(self, time_s: float) -> None:
        """Move the state to ``time_s`` (not earlier than :attr:`time_s`), applying crossings."""
        if time_s < self._time_s:
            raise ValueError(
                f'cannot go back in time: state at {self._time_s!r} s, asked {time_s!r} s')
        while self._pending and self._pending[0][0] <= time_s:
            when, _, axle_id, p = heapq.heappop(self._pending)
            self._propagate(when)
            self._cross(axle_id, p, when)
        self._propagate(time_s)

    @property
    def next_crossing_s(self) -> Optional[float]:
        """Return the instant of the next pending crossing [s], None when there is none."""
        return self._pending[0][0] if self._pending else None

    # ------------------------------------------------------------------------------ output

    def _on_deck(self) -> tuple:
        """Arrays of the axles on the deck now: pieces, entries, speeds, their fixed terms."""
        if self._arrays is None:
            on = [a for a in self._axles.values() if 0 <= a.piece < self._n_pieces]
            pieces = np.array([a.piece for a in on], np.int64)
            speeds = np.array([a.speed_m_per_s for a in on])
            fixed = self._fixed(pieces, np.array([a.load_n for a in on]), speeds,
                                [self._transfer(a.speed_m_per_s) for a in on]) if on else None
            self._arrays = (pieces, np.array([a.entry_time_s for a in on]), speeds,
                            self._offsets_m[pieces], fixed)
        return self._arrays

    def _particular_terms(self) -> Optional[tuple[NDArray, ...]]:
        """Return the particular terms (K, N) of the axles on the deck at time_s, or None."""
        pieces, entries, speeds, offsets, fixed = self._on_deck()
        if not pieces.size:
            return None
        return self._terms(fixed, speeds * (self._time_s - entries) - offsets)

    def evaluate(self, time_s: float) -> tuple[float, float, float]:
        """Displacement [m] (down positive), velocity [m/s], acceleration [m/s^2] at time_s."""
        self.advance(time_s)
        terms = self._particular_terms()
        free = self._free
        if terms is not None:
            osc, nu_osc, dec, nu_dec, gro, nu_gro = terms
            # per mode: sum over axles of each term times nu^k (k = 0, 1, 2)
            osc_k = [osc.sum(axis=0), (osc * nu_osc).sum(axis=0),
                     (osc * nu_osc ** 2).sum(axis=0)]
            real_k = [dec + gro, dec * nu_dec + gro * nu_gro,
                      (dec + gro) * nu_gro ** 2]
        out = []
        for k in (0, 1, 2):
            q = (free * self._lam ** k).real
            if terms is not None:
                q = q + osc_k[k].real + real_k[k].sum(axis=0)
            out.append(float(self._phi @ q))
        return out[0], out[1], out[2]

    def snapshot(self) -> DeckEngineSnapshot:
        """Copy the state at :attr:`time_s` and the axles still open."""
        return DeckEngineSnapshot(self._time_s, self._free.copy(), tuple(self._axles.values()))

    @classmethod
    def from_snapshot(cls, deck: DeckModes, snapshot: DeckEngineSnapshot,
                      sensor_position_m: Optional[float] = None) -> 'DeckStreamingResponse':
        """Return an engine in the state of ``snapshot`` (its pending crossings queued)."""
        engine = cls(deck, sensor_position_m)
        engine.reset(snapshot.time_s)
        engine._free = snapshot.free.copy()
        for axle in snapshot.axles:
            axle_id = engine._next_id
            engine._next_id += 1
            engine._axles[axle_id] = axle
            engine._transfer(axle.speed_m_per_s)
            engine._schedule(axle_id, axle.piece + 1)
        return engine

    def segment_coefficients(self, speeds_m_per_s: Sequence[float]
                             ) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
        """
        Return the output as Re sum_j coef_j exp(mu_j (t - time_s)) until the next crossing.

        J = N + 3 N len(speeds): the free part (lambda_i), then per speed the oscillating,
        decaying and growing particular terms of every mode; ``speeds_m_per_s`` must hold
        every speed of an axle on the deck.

        """
        n = self._lam.size
        block = {v: n + 3 * n * k for k, v in enumerate(speeds_m_per_s)}
        mu = np.empty(n + 3 * n * len(block), complex)
        mu[:n] = self._lam
        for v, start in block.items():
            bv = self._beta * v
            mu[start:start + 3 * n] = np.concatenate([1j * bv, -bv, bv])
        coef = np.zeros(mu.size, complex)
        coef[:n] = self._phi * self._free
        terms = self._particular_terms()
        if terms is not None:
            _, _, speeds, _, _ = self._on_deck()
            osc, _, dec, _, gro, _ = terms
            columns = np.array([block[v] for v in speeds])[:, None] + np.arange(n)[None, :]
            for part, shift in ((osc, 0), (dec, n), (gro, 2 * n)):
                np.add.at(coef, columns + shift, part * self._phi[None, :])
        return coef, mu


def deck_window_peaks(deck: DeckModes, start: DeckEngineSnapshot,
                      axles: Sequence[tuple[float, float, float]], end_time_s: float,
                      from_time_s: Optional[float] = None,
                      sensor_position_m: Optional[float] = None) -> PassagePeaks:
    """
    Exact extremes at one sensor of the total response over [from_time_s, end_time_s].

    The deck starts in the state of ``start`` (earlier passages still ringing, their pending
    crossings); the ``axles`` (entry time [s], load [N], speed [m/s]) are added, whatever
    happens before the window (default: from the snapshot's instant) superposed exactly into
    its initial state. Times in the result are the engine's [s].

    """
    engine = DeckStreamingResponse.from_snapshot(deck, start, sensor_position_m)
    for entry, load, speed in axles:
        engine.add_axle(entry, load, speed)
    t0 = start.time_s if from_time_s is None else max(from_time_s, start.time_s)
    engine.advance(t0)
    speeds = sorted(engine.speeds_on_deck) or [1.0]
    times, states = [t0], []
    coef, mu = engine.segment_coefficients(speeds)
    states.append(coef)
    while engine.next_crossing_s is not None and engine.next_crossing_s <= end_time_s:
        engine.advance(engine.next_crossing_s)
        times.append(engine.time_s)
        states.append(engine.segment_coefficients(speeds)[0])
    t = np.array(times)
    st = np.array(states).T[:, None, :]                            # (J, 1, E)
    durations = np.diff(np.append(t, max(end_time_s, t[-1])))[None]
    mu_k = mu[:, None]
    acc, t_acc = segment_extrema(st * (mu_k ** 2)[:, :, None], mu_k, t[None], durations)
    disp, t_disp = segment_extrema(st, mu_k, t[None], durations)
    disp_at_acc = _value_at(t[None], st, mu_k, t_acc, 0)
    acc_at_disp = _value_at(t[None], st, mu_k, t_disp, 2)
    return PassagePeaks(float(acc[0]), float(t_acc[0]), float(disp_at_acc[0]), float(disp[0]),
                        float(t_disp[0]), float(acc_at_disp[0]))


def deck_passage_duration_s(deck: DeckModes, train: Train, speed_m_per_s: float) -> float:
    """Time from the first axle's entry to the end of the followed free vibration [s]."""
    return (train.length_m + deck.length_m) / speed_m_per_s + free_vibration_duration_s(deck)


def deck_passage_peaks(deck: DeckModes, train: Train, speed_m_per_s: float,
                       sensor_position_m: Optional[float] = None) -> PassagePeaks:
    """
    Exact extremes of one passage at one sensor, the deck at rest before it.

    :func:`.deck_solver.deck_batch_peaks` at that sensor (t = 0: the first axle at x_0).

    """
    sensor = deck.sensor_positions_m[0] if sensor_position_m is None else sensor_position_m
    one = replace(deck, sensor_positions_m=np.array([float(sensor)]))
    p = deck_batch_peaks(one, [train], [speed_m_per_s])
    return PassagePeaks(*(float(getattr(p, f)[0, 0, 0]) for f in (
        'peak_acceleration_m_per_s2', 'time_of_peak_acceleration_s',
        'displacement_at_peak_acceleration_m', 'peak_displacement_m',
        'time_of_peak_displacement_s', 'acceleration_at_peak_displacement_m_per_s2')))


__all__ = ['deck_passage_duration_s', 'deck_passage_peaks', 'deck_window_peaks', 'DeckAxle',
           'DeckEngineSnapshot', 'DeckStreamingResponse', 'free_vibration_duration_s',
           'SPEED_MEMORY']
