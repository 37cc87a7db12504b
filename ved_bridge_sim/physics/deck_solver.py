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
Exact response of any deck given by its modes (:class:`.deck_modes.DeckModes`) to moving axles.

Algorithm (as :mod:`.solver`, no time step). Every axle crosses every break x_p of the shapes
(P + 1 events per axle, kind p), in the same order at every speed. On piece p an axle entering
it at t_e loads mode i with

    phi_i(v (t - t_e)) = a sin(beta v tau) + b cos(beta v tau) + c exp(-beta v tau)
                         + d exp(-beta h) exp(+beta v tau),       tau = t - t_e,

a sum of g exp(nu tau) with nu in {+i beta v, -i beta v, -beta v, +beta v}. At break p the
axle's force switches from piece p - 1 (its terms re-referenced at that piece's end, where
the two hyperbolic coefficients are c exp(-beta h) and d: all bounded) to piece p. In the
eigenbasis of x' = A x + B F (M, C, K of the deck diagonal) a term g exp(nu tau) of mode i
switched on at tau = 0 gives the output residues sum_j h_j G_ji g / (nu - lambda_j) at nu and
-h_j G_ji g / (nu - lambda_j) at lambda_j (h the output row, the shapes at the sensor times V;
G = V^-1 B). Between events the output is Re sum_j S_j exp(mu_j (t - t_e)).

Stability. exp(+beta v tau) grows. The coefficients of the forced exponents are memoryless
(the current forcing times a transfer factor), so they are 0 after the last event; the
forward recursion S <- S exp(mu dt) + P r would leave rounding residues that then grow like
exp(beta v t) over the whole passage. The coefficients of every exponent with Re mu > 0 are
therefore computed backwards from exactly 0 after the last event,
S_e = (S_{e+1} - P_{e+1} r_{e+1}) exp(-mu dt), which only decays; all others forwards.
Peaks: :func:`.extrema.segment_extrema` with its bounds for growing terms (the numpy
reference); the compiled path (:func:`.kernels.deck_kernel`) runs both recursions and every
sensor's searches case by case with the same bounds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import kernels
from .deck_modes import DeckModes
from .extrema import segment_extrema
from .modal import Eigen, state_space_eigen
from .solver import FREE_VIBRATION_PERIODS, Peaks
from .trains import Train

BATCH_STATE_ELEMENTS = 4_000_000      # complex elements of one batch's state array (64 MB)
FORCED_TERMS = 4                      # +i beta v, -i beta v, -beta v, +beta v per mode


@dataclass(frozen=True, eq=False)
class DeckSystem:
    """
    M q'' + C q' + K q = F of a deck's modes, x = [q, q'] (M, C, K diagonal).

    M_i the modal masses, K_i = omega_i^2 M_i, C_i = 2 xi_i omega_i M_i.

    """

    deck: DeckModes
    _eigen: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_modes(self) -> int:
        """Return the number of modes N."""
        return self.deck.n_modes

    def state_matrices(self) -> tuple[NDArray, NDArray]:
        """Return A (2N x 2N) and B (2N x N) of x' = A x + B F."""
        n = self.deck.n_modes
        omega = self.deck.circular_frequencies_rad_per_s
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -np.diag(omega ** 2)
        a[n:, n:] = -np.diag(2.0 * self.deck.damping_ratios * omega)
        b = np.zeros((2 * n, n))
        b[n:, :] = np.diag(1.0 / self.deck.modal_masses_kg)
        return a, b

    def eigen(self) -> Eigen:
        """
        Eigenvalues lambda (2N,), right eigenvectors V and V^-1 B, cached.

        Mode by mode (the 2 x 2 block of q_i, q_i' of :func:`.modal.state_space_eigen`),
        assembled so that V is exactly block-structured: lambda_i with Im > 0 at i, its
        conjugate at N + i. An output's residues are then a sum over modes of phi_i times
        one set of modal residues (:func:`unit_residues`), so the event states are shared
        by every sensor.
        """
        if 'lam' not in self._eigen:
            n = self.deck.n_modes
            a, b = self.state_matrices()
            lam = np.empty(2 * n, complex)
            vec = np.zeros((2 * n, 2 * n), complex)
            inv_b = np.zeros((2 * n, n), complex)
            for i in range(n):
                block = [i, n + i]
                cache: dict = {}
                values, vectors, g = state_space_eigen(
                    lambda: (a[np.ix_(block, block)], b[block][:, [i]]), cache)
                order = np.argsort(-values.imag, kind='stable')   # Im > 0 first
                lam[block] = values[order]
                vec[np.ix_(block, block)] = vectors[:, order]
                inv_b[block, i] = g[order, 0]
            self._eigen.update(lam=lam, vec=vec, inv_b=inv_b)
        return self._eigen['lam'], self._eigen['vec'], self._eigen['inv_b']


def forcing_coefficients(deck: DeckModes) -> NDArray[np.complex128]:
    """
    Return g (N, P + 1, 4): the change of each mode's unit force at each break's crossing.

    Per exponent +i beta v, -i beta v, -beta v, +beta v, about the crossing's time: the
    piece entered, minus the piece left re-referenced at its end (sin x = (e^ix - e^-ix) / 2i,
    cos x = (e^ix + e^-ix) / 2).
    """
    n_pieces = deck.shapes[0].n_pieces
    out = np.zeros((deck.n_modes, n_pieces + 1, FORCED_TERMS), complex)
    lengths = np.diff(deck.breaks_m)
    for i, shape in enumerate(deck.shapes):
        beta = shape.wavenumber_per_m
        for p in range(n_pieces):
            a, b, c, d = shape.coefficients[p]
            h = lengths[p]
            plus, minus = a / 2j + b / 2.0, -a / 2j + b / 2.0
            far = math.exp(-beta * h)
            out[i, p] += [plus, minus, c, d * far]                         # entering piece p
            turn = np.exp(1j * beta * h)
            out[i, p + 1] -= [plus * turn, minus / turn, c * far, d]       # leaving it
    return out


def forced_exponents(deck: DeckModes, speeds_m_per_s: NDArray) -> NDArray[np.complex128]:
    """Return nu (S, N, 4) = (+i beta v, -i beta v, -beta v, +beta v) [1/s]."""
    beta_v = np.array([s.wavenumber_per_m for s in deck.shapes])[None, :] * speeds_m_per_s[:, None]
    return np.stack([1j * beta_v, -1j * beta_v, -beta_v + 0j, beta_v + 0j], axis=2)


def unit_residues(system: DeckSystem, speeds_m_per_s: ArrayLike,
                  sensor_position_m: Optional[float] = None
                  ) -> tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.int64]]:
    """
    Exponents (S, J), residues (S, P + 1, J) [m/N] of a unit axle crossing each break, modes (J,).

    Displacement at ``sensor_position_m``; None: every mode's own q_i (phi_i = 1 for all
    modes), from which a sensor's residues are phi_{mode_j}(x) times these (V is block-
    structured, :meth:`DeckSystem.eigen`). Conjugate pairs are halved: of (lambda_i,
    conj lambda_i) and (+i beta_i v, -i beta_i v) one is kept with its residue doubled (the
    output is Re sum_j); J = 4 N: per mode lambda_i, +i beta_i v, -beta_i v, +beta_i v.
    """
    speeds = np.atleast_1d(np.asarray(speeds_m_per_s, dtype=float))
    if not np.all(np.isfinite(speeds) & (speeds > 0.0)):
        raise ValueError(f'speeds must be positive and finite, got {speeds}')
    deck = system.deck
    n = deck.n_modes
    lam, vec, inv_b = system.eigen()
    shapes = (np.ones(n) if sensor_position_m is None
              else deck.shape_matrix([sensor_position_m])[0])
    h = shapes @ vec[:n, :]                                             # (2N,)
    hg = h[:, None] * inv_b                                             # (2N, N)
    nu = forced_exponents(deck, speeds)                                 # (S, N, 4)
    g = forcing_coefficients(deck)                                      # (N, K, 4)
    transfer = hg[None, :, :, None] / (nu[:, None, :, :] - lam[None, :, None, None])
    at_nu = transfer.sum(axis=1)[:, None, :, :] * g[None, :, :, :].transpose(0, 2, 1, 3)
    at_lambda = -np.einsum('sjiq,ikq->skj', transfer, g)
    # halve the conjugate pairs: lambda_i (Im > 0, at i) and +i beta_i v, weights 2
    if not np.all(lam[:n].imag > 0.0):
        raise ValueError('every mode must be underdamped (damping ratio below 1)')
    exponents = np.concatenate(
        [np.broadcast_to(lam[:n], (speeds.size, n))[:, :, None], nu[:, :, [0, 2, 3]]],
        axis=2).reshape(speeds.size, 4 * n)
    residues = np.concatenate(
        [2.0 * at_lambda[:, :, :n, None], at_nu[:, :, :, [0, 2, 3]] * [2.0, 1.0, 1.0]],
        axis=3).reshape(speeds.size, g.shape[1], 4 * n)
    return exponents, residues, np.repeat(np.arange(n), 4)


@dataclass(frozen=True, eq=False)
class DeckEvents:
    """Every axle's crossing of every break, by position (the same order at every speed)."""

    positions_m: NDArray[np.float64]      # x_k + (x_p - x_0) [m], t = position / v
    loads_n: NDArray[np.float64]
    kinds: NDArray[np.int64]              # p: the break crossed


def deck_events(deck: DeckModes, train: Train) -> DeckEvents:
    """Return the events of ``train``: axle k crosses break p at position x_k + x_p - x_0."""
    if train.patch_length_m > 0.0:
        raise ValueError(f'train {train.name!r}: load patches are not modelled on a DeckModes '
                         'deck (point loads only)')
    breaks = deck.breaks_m - deck.breaks_m[0]
    positions = (train.axle_offsets_m[None, :] + breaks[:, None]).ravel()
    kinds = np.repeat(np.arange(breaks.size), train.n_axles)
    loads = np.tile(train.axle_loads_n, breaks.size)
    order = np.argsort(positions, kind='stable')
    return DeckEvents(positions[order], loads[order], kinds[order])


def _stack(events: Sequence[DeckEvents]) -> tuple[NDArray, NDArray, NDArray]:
    """Positions, loads, kinds (T, E), padded with zero-load events at the last position."""
    count = max(e.positions_m.size for e in events)
    positions = np.empty((len(events), count))
    loads = np.zeros((len(events), count))
    kinds = np.zeros((len(events), count), np.int64)
    for k, e in enumerate(events):
        size = e.positions_m.size
        positions[k, :size] = e.positions_m
        positions[k, size:] = e.positions_m[-1]
        loads[k, :size] = e.loads_n
        kinds[k, :size] = e.kinds
    return positions, loads, kinds


def event_states(exponents: NDArray, residues: NDArray, positions_m: NDArray,
                 loads_n: NDArray, kinds: NDArray, speeds_m_per_s: NDArray,
                 backward_growing: bool = True) -> tuple[NDArray, NDArray]:
    """
    Return event times (T, S, E) [s] and states S (J, T, S, E) just after every event.

    Exponents with Re mu <= 0: S_e = S_{e-1} exp(mu dt_e) + P_e r_e from 0 before the first
    event. Re mu > 0 (``backward_growing``, the default): S_e = (S_{e+1} - P_{e+1} r_{e+1})
    exp(-mu dt_{e+1}) from S = 0 after the last event, which decays. ``backward_growing``
    False runs everything forwards (unstable: kept to show why).
    """
    speeds = np.asarray(speeds_m_per_s, dtype=float)
    times = positions_m[:, None, :] / speeds[None, :, None]
    n_t, n_s, n_e = times.shape
    gaps = np.diff(positions_m, axis=1, prepend=positions_m[:, :1])        # (T, E) [m]
    distinct, which = np.unique(gaps, return_inverse=True)
    which = which.reshape(gaps.shape)
    per_metre = (exponents / speeds[:, None]).T                             # (J, S) [1/m]
    growing = (exponents.real > 0.0).any(axis=0) if backward_growing else np.zeros(
        exponents.shape[1], bool)
    by_kind = np.moveaxis(residues, 2, 0)                                  # (J, S, K)
    loads = loads_n[None, :, :, None]                                      # (1, T, E, 1)
    states = np.empty((n_e, per_metre.shape[0], n_t, n_s), dtype=complex)
    ahead = np.flatnonzero(~growing)
    if ahead.size:
        decay = np.exp(distinct[None, :, None] * per_metre[ahead][:, None, :])   # (J, G, S)
        kind_ahead = by_kind[ahead]
        current = np.zeros((ahead.size, n_t, n_s), complex)
        for e in range(n_e):
            current *= decay[:, which[:, e]]
            current += loads[:, :, e] * np.moveaxis(kind_ahead[:, :, kinds[:, e]], 1, 2)
            states[e, ahead] = current
    back = np.flatnonzero(growing)
    if back.size:
        decay = np.exp(-distinct[None, :, None] * per_metre[back][:, None, :])
        kind_back = by_kind[back]
        current = np.zeros((back.size, n_t, n_s), complex)
        states[n_e - 1, back] = current
        for e in range(n_e - 2, -1, -1):
            current -= loads[:, :, e + 1] * np.moveaxis(kind_back[:, :, kinds[:, e + 1]], 1, 2)
            current *= decay[:, which[:, e + 1]]
            states[e, back] = current
    return times, np.ascontiguousarray(np.moveaxis(states, 0, 3))


def free_vibration_duration_s(deck: DeckModes) -> float:
    """How long after the last event the response is followed: 2 first-mode periods [s]."""
    return FREE_VIBRATION_PERIODS / float(deck.frequencies_hz[0])


def _value_at(times: NDArray, states: NDArray, mu: NDArray, t: NDArray,
              derivative: int) -> NDArray:
    """y^(d)(t) for flat cases: times (K, E), states (J, K, E), mu (J, K), t (K,)."""
    seg = np.maximum((times <= t[:, None]).sum(axis=1) - 1, 0)
    k = np.arange(t.size)
    tau = t - times[k, seg]
    value = (states[:, k, seg] * mu**derivative * np.exp(mu * tau)).sum(axis=0).real
    return np.where(t < times[:, 0], 0.0, value)


def deck_batch_peaks(deck: DeckModes, trains: Sequence[Train], speeds_m_per_s: ArrayLike,
                     system: Optional[DeckSystem] = None,
                     backend: Optional[str] = None) -> Peaks:
    """
    Exact extremes at every sensor for every train x speed: arrays of shape (T, S, R).

    R = the deck's sensors. Displacements positive downwards [m], accelerations [m/s^2]; the
    free vibration after the last event is followed for :func:`free_vibration_duration_s`.
    Peaks by the sampling method of :mod:`.extrema` (certified, growing terms bounded):
    ``backend`` 'numba': the event recursion (both directions, once for every sensor) and
    the searches compiled case by case, in parallel over speeds (:func:`.kernels.deck_kernel`;
    a case whose proof left an interval open is recomputed here); 'numpy' the reference;
    default :data:`.kernels.DEFAULT_BACKEND`.
    """
    speeds = np.atleast_1d(np.asarray(speeds_m_per_s, dtype=float))
    system = system or DeckSystem(deck)
    events = [deck_events(deck, t) for t in trains]
    positions, loads, kinds = _stack(events)
    if kernels.resolve_backend(backend) == 'numba':
        return _compiled_deck_peaks(deck, system, trains, speeds, positions, loads, kinds)
    n_e = positions.shape[1]
    n_j = 4 * deck.n_modes
    chunk = max(1, BATCH_STATE_ELEMENTS // (len(trains) * n_e * n_j))
    sensors = deck.sensor_positions_m
    out = np.empty((6, len(trains), speeds.size, sensors.size))
    for part in np.array_split(np.arange(speeds.size), -(-speeds.size // chunk)):
        exponents, residues, modes = unit_residues(system, speeds[part])
        times, states = event_states(exponents, residues, positions, loads, kinds,
                                     speeds[part])
        weights = deck.shape_matrix(sensors)[:, modes]                  # (R, J)
        for r in range(sensors.size):
            fields = _peaks(exponents, states * weights[r][:, None, None, None], times,
                            free_vibration_duration_s(deck), backend)
            for f, value in enumerate(fields):
                out[f, :, part, r] = value.T
    return Peaks(*out)


def kernel_arguments(deck: DeckModes, system: DeckSystem, speeds_m_per_s: NDArray,
                     positions_m: NDArray, loads_n: NDArray, kinds: NDArray) -> tuple:
    """
    Return the arguments of :func:`.kernels.deck_kernel` for stacked events (:func:`_stack`).

    The unit residues of every speed, the distinct gaps, mu / v per exponent (negated for
    those with Re mu > 0, run backwards as in :func:`event_states`) and the sensors' weights.
    """
    speeds = np.ascontiguousarray(speeds_m_per_s, dtype=float)
    exponents, residues, modes = unit_residues(system, speeds)
    gaps = np.diff(positions_m, axis=1, prepend=positions_m[:, :1])        # (T, E) [m]
    distinct, which = np.unique(gaps, return_inverse=True)
    backward = (exponents.real > 0.0).any(axis=0)                           # as event_states
    per_metre = np.where(backward, -1.0, 1.0) * exponents / speeds[:, None]   # (S, J) [1/m]
    weights = deck.shape_matrix(deck.sensor_positions_m)[:, modes]        # (R, J)
    return (np.ascontiguousarray(positions_m, dtype=float),
            np.ascontiguousarray(loads_n, dtype=float), np.ascontiguousarray(kinds, np.int64),
            np.ascontiguousarray(which.reshape(gaps.shape), np.int64), distinct,
            np.ascontiguousarray(per_metre), np.ascontiguousarray(residues),
            np.ascontiguousarray(exponents), np.ascontiguousarray(backward), speeds,
            float(free_vibration_duration_s(deck)), np.ascontiguousarray(weights, dtype=float))


def _compiled_deck_peaks(deck: DeckModes, system: DeckSystem, trains: Sequence[Train],
                         speeds: NDArray, positions: NDArray, loads: NDArray, kinds: NDArray
                         ) -> Peaks:
    """
    Return :func:`deck_batch_peaks` through :func:`.kernels.deck_kernel`.

    The same unit residues, events and recursions (growing exponents backwards), the decay
    factors per distinct gap, recursion and searches compiled per case. A case whose proof
    left an interval open is recomputed by the numpy path (:func:`.kernels.fallbacks`).
    """
    arguments = kernel_arguments(deck, system, speeds, positions, loads, kinds)
    n_cases = len(trains) * speeds.size
    kernel = (kernels.deck_kernel if kernels.parallel(n_cases * deck.sensor_positions_m.size)
              else kernels.deck_kernel_serial)
    out = kernel(*arguments)
    fields = np.moveaxis(out[:, :, :6], 2, 0).reshape(6, len(trains), speeds.size, -1).copy()
    again = np.flatnonzero(out[:, :, 6].any(axis=1))
    kernels.count_fallbacks(again.size)
    for c in again:
        i, s = divmod(int(c), speeds.size)
        redone = deck_batch_peaks(deck, [trains[i]], speeds[s:s + 1], system, 'numpy')
        for f, name in enumerate(Peaks.__annotations__):
            fields[f, i, s] = getattr(redone, name)[0, 0]
    return Peaks(*fields)


def _peaks(exponents: NDArray, states: NDArray, times: NDArray, tail_s: float,
           backend: Optional[str]) -> list[NDArray]:
    """Return the six fields of Peaks, each (T, S), of one output's states (J, T, S, E)."""
    n_j, n_t, n_s, n_e = states.shape
    durations = np.diff(times, axis=2, append=times[:, :, -1:] + tail_s)
    mu = np.broadcast_to(exponents.T[:, None, :], (n_j, n_t, n_s)).reshape(n_j, -1)
    flat_states = states.reshape(n_j, -1, n_e)
    flat_times = times.reshape(-1, n_e)
    flat_dur = durations.reshape(-1, n_e)
    acc, t_acc = segment_extrema(flat_states * (mu ** 2)[:, :, None], mu, flat_times,
                                 flat_dur, backend)
    disp, t_disp = segment_extrema(flat_states, mu, flat_times, flat_dur, backend)
    shape = (n_t, n_s)
    return [acc.reshape(shape), t_acc.reshape(shape),
            _value_at(flat_times, flat_states, mu, t_acc, 0).reshape(shape),
            disp.reshape(shape), t_disp.reshape(shape),
            _value_at(flat_times, flat_states, mu, t_disp, 2).reshape(shape)]


@dataclass(frozen=True, eq=False)
class DeckTimeHistory:
    """Response at every sensor at given instants, arrays (times, R); downwards positive."""

    time_s: NDArray[np.float64]
    displacement_m: NDArray[np.float64]
    velocity_m_per_s: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    last_event_time_s: float


def deck_time_history(deck: DeckModes, train: Train, speed_m_per_s: float,
                      times_s: ArrayLike, backward_growing: bool = True,
                      system: Optional[DeckSystem] = None) -> DeckTimeHistory:
    """
    Exact response at the deck's sensors at the given instants (first axle at x_0 at t = 0).

    ``backward_growing`` as :func:`event_states` (False only to show the instability).
    """
    if not (math.isfinite(speed_m_per_s) and speed_m_per_s > 0.0):
        raise ValueError(f'speed_m_per_s must be positive and finite, got {speed_m_per_s!r}')
    system = system or DeckSystem(deck)
    t = np.asarray(times_s, dtype=float)
    speed = np.array([float(speed_m_per_s)])
    positions, loads, kinds = _stack([deck_events(deck, train)])
    exponents, residues, modes = unit_residues(system, speed)
    times, states = event_states(exponents, residues, positions, loads, kinds, speed,
                                 backward_growing)
    event_t = times[0, 0]
    st = states[:, 0, 0, :].T                                           # (E, J)
    mu = exponents[0]
    seg = np.searchsorted(event_t, t, side='right') - 1
    valid = seg >= 0
    seg_c = np.clip(seg, 0, None)
    tau = np.where(valid, t - event_t[seg_c], 0.0)
    # a growing term's state is exactly 0 once no axle drives it (after the last event): its
    # exp(+beta v tau) overflows there, and inf x 0 gave nan; 0 it is
    state = st[seg_c]                                                   # (times, J)
    with np.errstate(over='ignore', invalid='ignore'):
        phase = np.where(state == 0.0, 0.0, np.exp(mu[None, :] * tau[:, None]) * state)
    weights = deck.shape_matrix(deck.sensor_positions_m)[:, modes]      # (R, J)
    out = [np.where(valid[:, None], ((phase * mu[None, :] ** d) @ weights.T).real, 0.0)
           for d in range(3)]
    return DeckTimeHistory(t, out[0], out[1], out[2], float(event_t[-1]))
