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
Exact response of the modal model to moving axle loads, and exact peaks.

Algorithm (no time step anywhere). An axle of load P entering a span L at speed v loads mode i
with P sin(i Omega tau) for 0 < tau < L / v, Omega = pi v / L. Because sin(i pi) = 0 this
equals P [s_i(tau) + (-1)^(i+1) s_i(tau - L / v)] with s_i(tau) = sin(i Omega tau) H(tau): every
entry and every exit adds the same transient. In the eigenbasis of the state matrix the
response to s_i is a sum of exponentials exp(mu tau), mu in {lambda_j} U {+-i i Omega}, so
between two consecutive events the mid-span displacement is exactly

    w(t) = Re sum_j S_j exp(mu_j (t - t_k)),

with S updated at each event by S <- S exp(mu dt) + P r_j (r the residues of one entry or
exit). Velocity and acceleration follow by multiplying with mu and mu^2. The order of events
(positions x_k and x_k + L) is the same at every speed, so whole speed sweeps are one
vectorised recursion. Peaks: exact values at every event (q'' has a kink there), a rigorous
bound sum |c_j| max(1, exp(Re mu_j dt)) to skip segments, sampling at 16 points per period of
the fastest exponential in the remaining segments (or the lobes of the faster exponential, for
first-mode sweeps), and Newton on w' = 0 (or w''' = 0) from the best samples; every interval
left out is then proven unable to hold a higher peak (:mod:`.extrema`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import kernels
from .extrema import segment_extrema
from .kernels import resolve_backend
from .modal import ModalSystem
from .trains import Train

BATCH_STATE_ELEMENTS = 4_000_000      # complex elements of one batch's state array (64 MB)
# cases x events of one batch: its per-segment arrays (about 1.3 MB each) then stay in a core's
# L2 cache here (2 MB), which bench/bench_envelope.py measures as 15-25 % faster than one
# batch of all 321 speeds
BATCH_SEGMENTS = 160_000
FREE_VIBRATION_PERIODS = 2.0


@dataclass(frozen=True, eq=False)
class UnitResponse:
    """
    Mid-span displacement of a 1 N axle entering (or leaving) the span, as exponentials.

    Attributes
    ----------
    exponents : ndarray (S, J) complex
        mu_j [1/s] for each of S speeds.
    entry : ndarray (S, J) complex
        Residues [m/N] of one entry: w(tau) = Re sum_j entry_j exp(mu_j tau), tau > 0.
    exit : ndarray (S, J) complex
        Residues [m/N] of one exit (mode i weighted (-1)^(i+1)).

    """

    exponents: NDArray[np.complex128]
    entry: NDArray[np.complex128]
    exit: NDArray[np.complex128]  # noqa: A003 (a field: the residues of one exit)


def mode_shapes_at(n_modes: int, position_m: float, span_m: float) -> NDArray[np.float64]:
    """sin(i pi x / L), i = 1..N (the Phi_i of Eq 5f)."""
    return np.sin(np.arange(1, n_modes + 1) * math.pi * position_m / span_m)


def unit_response(system: ModalSystem, speeds_m_per_s: ArrayLike,
                  output_position_m: Optional[float] = None) -> UnitResponse:
    """
    Exponents and residues of one entering / leaving unit axle, for each speed.

    Parameters
    ----------
    system : ModalSystem
        The modal model of the deck.
    speeds_m_per_s : array_like (S,)
        Train speeds [m/s], positive.
    output_position_m : float, optional
        Where the displacement is read; default mid-span L / 2.

    """
    speeds = np.atleast_1d(np.asarray(speeds_m_per_s, dtype=float))
    if not np.all(np.isfinite(speeds) & (speeds > 0.0)):
        raise ValueError(f'speeds must be positive and finite, got {speeds}')
    span = system.bridge.span_m
    n = system.n_modes
    x_out = 0.5 * span if output_position_m is None else output_position_m
    lam, vec, inv_b = system.eigen()
    shapes = mode_shapes_at(n, x_out, span)
    h = shapes @ vec[:n, :]                                  # output row in the eigenbasis (2N,)
    hg = h[:, None] * inv_b                                  # (2N, N)
    modes = np.arange(1, n + 1)
    omega = modes[None, :] * math.pi * speeds[:, None] / span     # (S, N) forcing frequencies
    d_plus = 1.0 / (1j * omega[:, None, :] - lam[None, :, None])  # (S, 2N, N)
    d_minus = 1.0 / (-1j * omega[:, None, :] - lam[None, :, None])
    exit_sign = np.where(modes % 2 == 1, 1.0, -1.0)

    def residues(weights: NDArray) -> NDArray[np.complex128]:
        w = hg[None, :, :] * weights[None, None, :]           # (1, 2N, N)
        at_lambda = (w * (d_minus - d_plus)).sum(axis=2) / 2j          # (S, 2N)
        at_plus = (w * d_plus).sum(axis=1) / 2j                        # (S, N)
        at_minus = -(w * d_minus).sum(axis=1) / 2j                     # (S, N)
        return np.concatenate([at_lambda, at_plus, at_minus], axis=1)

    exponents = np.concatenate(
        [np.broadcast_to(lam, (speeds.size, lam.size)), 1j * omega, -1j * omega], axis=1)
    return UnitResponse(exponents, residues(np.ones(n)), residues(exit_sign))


def conjugate_half(unit: UnitResponse) -> UnitResponse:
    """
    Keep one exponent of each complex-conjugate pair, its residues doubled.

    The response is real, so the terms of mu and conj(mu) are conjugate:
    Re sum_j c_j exp(mu_j t) is unchanged and every later step does half the work.
    """
    mu = unit.exponents[0]
    keep, weight = [], []
    used = np.zeros(mu.size, bool)
    for j in range(mu.size):
        if used[j]:
            continue
        if mu[j].imag == 0.0:
            keep.append(j)
            weight.append(1.0)
            used[j] = True
            continue
        partner = [i for i in range(mu.size) if not used[i] and i != j
                   and abs(mu[i] - np.conj(mu[j])) <= 1e-12 * abs(mu[j])]
        if not partner:
            return unit                       # not a conjugate-closed set: keep everything
        used[j] = used[partner[0]] = True
        keep.append(j if mu[j].imag > 0.0 else partner[0])
        weight.append(2.0)
    idx = np.array(keep)
    w = np.array(weight)
    return UnitResponse(unit.exponents[:, idx], unit.entry[:, idx] * w, unit.exit[:, idx] * w)


# event kinds: a point load's entry and exit; a patch's entry starts / ends, exit starts / ends
POINT_KINDS = 2
PATCH_KINDS = 4


@dataclass(frozen=True, eq=False)
class EventSequence:
    """
    Entries and exits of a train, ordered by position (the same order at every speed).

    ``kinds``: 0 entry, 1 exit of a point load; for a patch (``patch_length_m`` > 0) 0 and 1
    its entry starting and ending, 2 and 3 its exit starting and ending.

    """

    positions_m: NDArray[np.float64]     # x_k for entries, x_k + L for exits [m]
    loads_n: NDArray[np.float64]
    is_exit: NDArray[np.bool_]
    kinds: NDArray[np.int64]
    patch_length_m: float = 0.0

    @property
    def n_events(self) -> int:
        """Return the number of events (twice the number of axles; four times for patches)."""
        return int(self.positions_m.size)


def event_sequence(train: Train, span_m: float) -> EventSequence:
    """
    Entry at x_k and exit at x_k + L for every axle, sorted by position (Eq 5f).

    A train of patches (``train.patch_length_m`` = b > 0) has four events per load: its
    entry smeared over [x_k, x_k + b] and its exit over [x_k + L, x_k + L + b]
    (:func:`patch_residues`).
    """
    x = train.axle_offsets_m
    n = train.n_axles
    b = train.patch_length_m
    if b > 0.0:
        positions = np.concatenate([x, x + b, x + span_m, x + span_m + b])
        kinds = np.repeat(np.arange(PATCH_KINDS), n)
        loads = np.tile(train.axle_loads_n, PATCH_KINDS)
    else:
        positions = np.concatenate([x, x + span_m])
        kinds = np.repeat(np.arange(POINT_KINDS), n)
        loads = np.concatenate([train.axle_loads_n, train.axle_loads_n])
    order = np.argsort(positions, kind='stable')
    kinds = kinds[order]
    is_exit = kinds >= (2 if b > 0.0 else 1)
    return EventSequence(positions[order], loads[order], is_exit, kinds, float(b))


def patch_residues(unit: UnitResponse, speeds_m_per_s: ArrayLike,
                   patch_length_m: float) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """
    Exponents and residues of a uniform patch of unit total load, b long, for each speed.

    Returns
    -------
    exponents : ndarray (S, J + 1) complex
        The point load's mu_j and 0 (the constant of a partly entered patch).
    residues : ndarray (S, 4, J + 1) complex
        Of the four events of :func:`event_sequence`: entry starts, entry ends, exit starts,
        exit ends.

    Notes
    -----
    A patch of total load P spread uniformly over b is the mean of point loads P entering at
    every instant s of [t_a, t_b], t_b - t_a = dt = b / v (EN 1991-2 6.3.6.2 spreading). With
    one point entry w(t) = Re sum_j r_j exp(mu_j (t - s)), the mean is exactly

        t_a < t < t_b:  Re sum_j r_j / (mu_j dt) (exp(mu_j (t - t_a)) - 1)
        t > t_b:        Re sum_j r_j / (mu_j dt) (exp(mu_j (t - t_a)) - exp(mu_j (t - t_b)))

    i.e. residues r_j / (mu_j dt) at t_a, -r_j / (mu_j dt) at t_b and a constant
    (exponent 0) -Re sum_j r_j / (mu_j dt) from t_a to t_b; the same for the exit. Every mu_j
    is non-zero (damped poles, forcing frequencies i Omega > 0). ``unit`` may be its
    :func:`conjugate_half`: Re sum over the kept terms is the same real constant.

    """
    speeds = np.atleast_1d(np.asarray(speeds_m_per_s, dtype=float))
    mu = unit.exponents
    dt = patch_length_m / speeds[:, None]                                  # (S, 1) [s]
    zero = np.zeros((speeds.size, 1), complex)
    kinds = []
    for point in (unit.entry, unit.exit):
        spread = point / (mu * dt)
        constant = -spread.sum(axis=1, keepdims=True).real + 0j
        kinds += [np.concatenate([spread, constant], axis=1),
                  np.concatenate([-spread, -constant], axis=1)]
    return np.concatenate([mu, zero], axis=1), np.stack(kinds, axis=1)


def _event_residues(unit: UnitResponse, speeds: NDArray, patch_length_m: float
                    ) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """Exponents (S, J') and residues (S, K, J') of the events of one kind of train."""
    if patch_length_m > 0.0:
        return patch_residues(unit, speeds, patch_length_m)
    return unit.exponents, np.stack([unit.entry, unit.exit], axis=1)


def _stack_events(sequences: Sequence[EventSequence]) -> tuple[NDArray, NDArray, NDArray]:
    """Pad point-load event sequences to one length: zero-load events at the last position."""
    positions, loads, kinds = _stack_kinds(sequences)
    exit_w = np.where(kinds == 1, loads, 0.0)
    return positions, loads - exit_w, exit_w


def _stack_kinds(sequences: Sequence[EventSequence]) -> tuple[NDArray, NDArray, NDArray]:
    """Positions, loads and kinds (T, E), padded with zero-load events at the last position."""
    count = max(s.n_events for s in sequences)
    positions = np.empty((len(sequences), count))
    loads = np.zeros((len(sequences), count))
    kinds = np.zeros((len(sequences), count), np.int64)
    for k, s in enumerate(sequences):
        positions[k, :s.n_events] = s.positions_m
        positions[k, s.n_events:] = s.positions_m[-1]
        loads[k, :s.n_events] = s.loads_n
        kinds[k, :s.n_events] = s.kinds
    return positions, loads, kinds


def event_states(unit: UnitResponse, positions_m: NDArray, entry_loads_n: NDArray,
                 exit_loads_n: NDArray, speeds_m_per_s: NDArray) -> tuple[NDArray, NDArray]:
    """
    Exponential states S just after every event, for T trains x S speeds (point loads).

    Returns
    -------
    times_s : ndarray (T, S, E)
        Event times, the first axle entering at t = 0.
    states : ndarray (J, T, S, E) complex
        S_j after event e; w(t) = Re sum_j S_j exp(mu_j (t - t_e)) until the next event.

    Notes
    -----
    Each event is an entry or an exit: one of its two loads is zero (:func:`_event_states`).

    """
    kinds = (exit_loads_n > 0.0).astype(np.intp)
    residues = np.stack([unit.entry, unit.exit], axis=1)
    return _event_states(unit.exponents, residues, positions_m, entry_loads_n + exit_loads_n,
                         kinds, speeds_m_per_s)


def _event_states(exponents: NDArray, residues: NDArray, positions_m: NDArray,
                  loads_n: NDArray, kinds: NDArray,
                  speeds_m_per_s: NDArray) -> tuple[NDArray, NDArray]:
    """
    :func:`event_states` for events of any kinds: exponents (S, J), residues (S, K, J).

    The recursion S <- S exp(mu dt) + P r runs over events, vectorised over exponents, trains
    and speeds. Its decay factors exp(mu dx / v) only depend on the gap dx between consecutive
    events, and a train has few distinct gaps, so the complex exponentials are computed once
    per (distinct gap, speed) rather than once per event.
    """
    speeds = np.asarray(speeds_m_per_s, dtype=float)
    times = positions_m[:, None, :] / speeds[None, :, None]
    n_t, n_s, n_e = times.shape
    gaps = np.diff(positions_m, axis=1, prepend=positions_m[:, :1])        # (T, E) [m]
    distinct, which = np.unique(gaps, return_inverse=True)
    which = which.reshape(gaps.shape)
    per_metre = (exponents / speeds[:, None]).T                             # (J, S) [1/m]
    decay = np.exp(distinct[None, :, None] * per_metre[:, None, :])        # (J, G, S)
    by_kind = np.moveaxis(residues, 2, 0)                                  # (J, S, K)
    loads = loads_n[None, :, :, None]                                      # (1, T, E, 1) [N]
    states = np.empty((n_e, per_metre.shape[0], n_t, n_s), dtype=complex)
    current = np.zeros(states.shape[1:], dtype=complex)
    for e in range(n_e):
        current *= decay[:, which[:, e]]
        current += loads[:, :, e] * np.moveaxis(by_kind[:, :, kinds[:, e]], 1, 2)
        states[e] = current
    return times, np.ascontiguousarray(np.moveaxis(states, 0, 3))


@dataclass(frozen=True)
class PassagePeaks:
    """
    Exact extremes of one passage (absolute values, with the signed companions).

    Displacements are positive downwards (the load direction) [m]; accelerations [m/s^2].

    """

    peak_acceleration_m_per_s2: float
    time_of_peak_acceleration_s: float
    displacement_at_peak_acceleration_m: float
    peak_displacement_m: float
    time_of_peak_displacement_s: float
    acceleration_at_peak_displacement_m_per_s2: float


@dataclass(frozen=True, eq=False)
class Peaks:
    """Arrays of extremes over a batch of cases (same fields as PassagePeaks, arrays)."""

    peak_acceleration_m_per_s2: NDArray[np.float64]
    time_of_peak_acceleration_s: NDArray[np.float64]
    displacement_at_peak_acceleration_m: NDArray[np.float64]
    peak_displacement_m: NDArray[np.float64]
    time_of_peak_displacement_s: NDArray[np.float64]
    acceleration_at_peak_displacement_m_per_s2: NDArray[np.float64]

    def case(self, index: tuple | int) -> PassagePeaks:
        """Return the peaks of one case."""
        names = PassagePeaks.__annotations__
        return PassagePeaks(*(float(getattr(self, name)[index]) for name in names))


def free_vibration_duration_s(system: ModalSystem) -> float:
    """How long after the last axle leaves the response is followed: 2 first-mode periods [s]."""
    return FREE_VIBRATION_PERIODS * 2.0 * math.pi / system.first_circular_frequency_rad_per_s


def _value_at(times: NDArray, states: NDArray, mu: NDArray, t: NDArray,
              derivative: int) -> NDArray:
    """y^(d)(t) for flat cases: times (K, E), states (J, K, E), mu (J, K), t (K,)."""
    seg = np.maximum((times <= t[:, None]).sum(axis=1) - 1, 0)
    k = np.arange(t.size)
    tau = t - times[k, seg]
    value = (states[:, k, seg] * mu**derivative * np.exp(mu * tau)).sum(axis=0).real
    return np.where(t < times[:, 0], 0.0, value)


def batch_peaks(system: ModalSystem, trains: Sequence[Train],
                speeds_m_per_s: ArrayLike, backend: Optional[str] = None) -> Peaks:
    """
    Exact mid-span extremes for every train x speed (arrays of shape (T, S)).

    The free vibration after the last axle leaves is followed for
    :func:`free_vibration_duration_s`. ``backend`` 'numba' runs the event recursion and the
    certified peak search compiled, case by case in parallel (:mod:`.kernels`); 'numpy' the
    array reference below; default :data:`.kernels.DEFAULT_BACKEND`. Trains of patches
    (``patch_length_m`` > 0, :mod:`.track`) are solved as exactly, in groups of one patch
    length.

    """
    speeds = np.atleast_1d(np.asarray(speeds_m_per_s, dtype=float))
    patches = sorted({t.patch_length_m for t in trains})
    if len(patches) > 1:
        rows = {b: [k for k, t in enumerate(trains) if t.patch_length_m == b] for b in patches}
        parts = {b: batch_peaks(system, [trains[k] for k in rows[b]], speeds, backend)
                 for b in patches}
        fields = []
        for name in Peaks.__annotations__:
            out = np.empty((len(trains), speeds.size))
            for b in patches:
                out[rows[b]] = getattr(parts[b], name)
            fields.append(out)
        return Peaks(*fields)
    patch = patches[0]
    if resolve_backend(backend) == 'numba':
        return _compiled_batch_peaks(system, trains, speeds, patch)
    per_axle = PATCH_KINDS if patch > 0.0 else POINT_KINDS
    n_events = per_axle * max(t.n_axles for t in trains)
    per_speed = len(trains) * n_events * (system.eigen()[0].size + 2 * system.n_modes + 1)
    chunk = max(1, min(BATCH_STATE_ELEMENTS // per_speed,
                       BATCH_SEGMENTS // (len(trains) * n_events)))
    if speeds.size > chunk:
        # speeds in near-equal chunks: bounded memory of the (J, T, S, E) states, and arrays
        # that stay in cache
        parts = [batch_peaks(system, trains, part, 'numpy')
                 for part in np.array_split(speeds, -(-speeds.size // chunk))]
        return Peaks(*(np.concatenate([getattr(p, name) for p in parts], axis=1)
                       for name in Peaks.__annotations__))
    unit = conjugate_half(unit_response(system, speeds))
    exponents, residues = _event_residues(unit, speeds, patch)
    sequences = [event_sequence(t, system.bridge.span_m) for t in trains]
    positions, loads, kinds = _stack_kinds(sequences)
    times, states = _event_states(exponents, residues, positions, loads, kinds, speeds)
    n_j, n_t, n_s, n_e = states.shape
    tail = free_vibration_duration_s(system)
    durations = np.diff(times, axis=2, append=times[:, :, -1:] + tail)
    mu = np.broadcast_to(exponents.T[:, None, :], (n_j, n_t, n_s)).reshape(n_j, -1)
    flat_states = states.reshape(n_j, -1, n_e)
    flat_times = times.reshape(-1, n_e)
    flat_dur = durations.reshape(-1, n_e)
    results = {}
    for name, order in (('acceleration', 2), ('displacement', 0)):
        coef = flat_states * (mu**order)[:, :, None] if order else flat_states
        results[name] = segment_extrema(coef, mu, flat_times, flat_dur, 'numpy')
    acc, t_acc = results['acceleration']
    disp, t_disp = results['displacement']
    disp_at_acc = _value_at(flat_times, flat_states, mu, t_acc, 0)
    acc_at_disp = _value_at(flat_times, flat_states, mu, t_disp, 2)
    shape = (n_t, n_s)
    return Peaks(acc.reshape(shape), t_acc.reshape(shape), disp_at_acc.reshape(shape),
                 disp.reshape(shape), t_disp.reshape(shape), acc_at_disp.reshape(shape))


def _compiled_batch_peaks(system: ModalSystem, trains: Sequence[Train],
                          speeds: NDArray, patch_length_m: float = 0.0) -> Peaks:
    """
    :func:`batch_peaks` through :func:`.kernels.batch_kernel`.

    The same unit responses, events and decay factors per distinct gap, the recursion and the
    search compiled. A case whose proof left an interval open is recomputed by the numpy path.
    """
    shape = (len(trains), speeds.size)
    fields = _compiled_cases(system, trains, speeds, patch_length_m, None, None)
    return Peaks(*(field.reshape(shape) for field in fields))


def _compiled_cases(system: ModalSystem, trains: Sequence[Train], speeds: NDArray,
                    patch_length_m: float, case_train: Optional[NDArray],
                    case_speed: Optional[NDArray]) -> list[NDArray]:
    """
    Return the six peak fields, flat, of every train x speed (``case_train`` None) or of cases.

    Case c of a list is train ``case_train[c]`` at ``speeds[case_speed[c]]``, all on the
    calling thread (:func:`.kernels.pairs_kernel_serial`); a grid is case train * S + speed,
    in parallel when large (:func:`.kernels.parallel`). A case whose proof left an interval
    open is recomputed by the numpy path.
    """
    unit = conjugate_half(unit_response(system, speeds))
    exponents, residues = _event_residues(unit, speeds, patch_length_m)
    sequences = [event_sequence(t, system.bridge.span_m) for t in trains]
    positions, loads, kinds = _stack_kinds(sequences)
    gaps = np.diff(positions, axis=1, prepend=positions[:, :1])            # (T, E) [m]
    distinct, which = np.unique(gaps, return_inverse=True)
    per_metre = np.ascontiguousarray(exponents / speeds[:, None])          # (S, J) [1/m]
    n_cases = len(trains) * speeds.size if case_train is None else case_train.size
    in_parallel = case_train is None and kernels.parallel(n_cases)
    # (S, G, J): the forced terms' once, the diffusive ones' real; on numba's threads only when
    # they are many (fewer wait for the threads longer than they take: 4-26 ms at load 4)
    many = distinct.size * per_metre.size >= kernels.PARALLEL_MIN_DECAY_FACTORS
    decay = (kernels.decay_factors if in_parallel and many else kernels.decay_factors_serial)(
        distinct, per_metre)
    arguments = (positions, loads, kinds, which.reshape(gaps.shape).astype(np.int64), decay,
                 np.ascontiguousarray(residues), np.ascontiguousarray(exponents), speeds,
                 free_vibration_duration_s(system))
    if case_train is None:
        out = (kernels.batch_kernel if in_parallel else kernels.batch_kernel_serial)(*arguments)
        case_train, case_speed = np.divmod(np.arange(n_cases), speeds.size)
    else:
        out = kernels.pairs_kernel_serial(*arguments, case_train, case_speed)
    fields = [out[:, i].copy() for i in range(6)]
    again = np.flatnonzero(out[:, 6])
    kernels.count_fallbacks(again.size)
    for c in again:
        i, s = int(case_train[c]), int(case_speed[c])
        again = batch_peaks(system, [trains[i]], speeds[s:s + 1], 'numpy')
        for field, name in zip(fields, Peaks.__annotations__):
            field[c] = getattr(again, name)[0, 0]
    return fields


def case_peaks(system: ModalSystem, trains: Sequence[Train], train_index: ArrayLike,
               speeds_m_per_s: ArrayLike, backend: Optional[str] = None) -> Peaks:
    """
    Exact mid-span extremes of a list of cases, train ``trains[train_index[c]]`` at speed c.

    Each case's peaks are those of :func:`batch_peaks` for it (arrays of shape (C,)). On the
    compiled path every case in one call on the calling thread, with no Python between them
    (each train's own speeds: the refinement of an envelope's maxima); 'numpy' runs
    :func:`batch_peaks` train by train.

    Parameters
    ----------
    system : ModalSystem
        The modal model of the deck.
    trains : sequence of Train
        The trains the cases index.
    train_index : array_like of int (C,)
        Each case's train.
    speeds_m_per_s : array_like (C,)
        Each case's speed [m/s].
    backend : {'numba', 'numpy'}, optional
        As :func:`batch_peaks`.

    """
    index = np.atleast_1d(np.asarray(train_index, dtype=np.int64))
    speeds = np.atleast_1d(np.asarray(speeds_m_per_s, dtype=float))
    if index.shape != speeds.shape or index.ndim != 1:
        raise ValueError(f'train_index and speeds_m_per_s must be two 1-d arrays of one '
                         f'length, got shapes {index.shape} and {speeds.shape}')
    if index.size and (index.min() < 0 or index.max() >= len(trains)):
        raise ValueError(f'train_index must be in [0, {len(trains)}), got {index}')
    patches = {trains[i].patch_length_m for i in set(index.tolist())}
    if resolve_backend(backend) == 'numba' and len(patches) == 1:
        distinct, case_speed = np.unique(speeds, return_inverse=True)
        return Peaks(*_compiled_cases(system, trains, distinct, patches.pop(), index,
                                      case_speed.astype(np.int64)))
    fields = [np.empty(index.size) for _ in Peaks.__annotations__]
    for i in sorted(set(index.tolist())):
        cases = np.flatnonzero(index == i)
        part = batch_peaks(system, [trains[i]], speeds[cases], backend)
        for field, name in zip(fields, Peaks.__annotations__):
            field[cases] = getattr(part, name)[0]
    return Peaks(*fields)


def passage_peaks(system: ModalSystem, train: Train, speed_m_per_s: float,
                  backend: Optional[str] = None) -> PassagePeaks:
    """Exact mid-span extremes of one passage (``backend`` as :func:`batch_peaks`)."""
    return batch_peaks(system, [train], [speed_m_per_s], backend).case((0, 0))


@dataclass(frozen=True, eq=False)
class TimeHistory:
    """Mid-span response sampled at given instants (displacement positive downwards)."""

    time_s: NDArray[np.float64]
    displacement_m: NDArray[np.float64]
    velocity_m_per_s: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    last_exit_time_s: float


def passage_duration_s(system: ModalSystem, train: Train, speed_m_per_s: float) -> float:
    """Time from the first axle's entry to the end of the followed free vibration [s]."""
    return ((train.length_m + system.bridge.span_m + train.patch_length_m) / speed_m_per_s
            + free_vibration_duration_s(system))


@dataclass(frozen=True, eq=False)
class PassageResponse:
    """
    Exact mid-span response of one passage, ready to be read at any instants.

    Between consecutive events the displacement is Re sum_j S_ej exp(mu_j (t - t_e)) (the
    first axle entering at t = 0); velocity and acceleration multiply by mu and mu^2. The
    states are computed once (:func:`passage_response`), so reading the response at many
    sets of instants (a search over a time shift) costs only the exponentials of each read.

    Attributes
    ----------
    event_times_s : ndarray (E,)
        Event instants [s].
    states : ndarray (E, J) complex
        S_ej just after each event [m].
    exponents : ndarray (J,) complex
        mu_j [1/s].
    last_exit_time_s : float
        The last event [s].

    """

    event_times_s: NDArray[np.float64]
    states: NDArray[np.complex128]
    exponents: NDArray[np.complex128]
    last_exit_time_s: float

    def evaluate(self, times_s: ArrayLike, derivative: int = 0) -> NDArray[np.float64]:
        """Return the response's ``derivative``-th time derivative at ``times_s``."""
        t = np.asarray(times_s, dtype=float)
        seg = np.searchsorted(self.event_times_s, t, side='right') - 1
        valid = seg >= 0
        seg_c = np.maximum(seg, 0)
        tau = np.where(valid, t - self.event_times_s[seg_c], 0.0)
        mu = self.exponents
        coef = self.states * mu ** derivative if derivative else self.states
        value = (coef[seg_c] * np.exp(mu * tau[..., None])).sum(axis=-1).real
        return np.where(valid, value, 0.0)


def passage_response(system: ModalSystem, train: Train,
                     speed_m_per_s: float) -> PassageResponse:
    """Return the exact mid-span response of one passage (:class:`PassageResponse`)."""
    if not (math.isfinite(speed_m_per_s) and speed_m_per_s > 0.0):
        raise ValueError(f'speed_m_per_s must be positive and finite, got {speed_m_per_s!r}')
    speed = np.array([speed_m_per_s])
    exponents, residues = _event_residues(conjugate_half(unit_response(system, speed)), speed,
                                          train.patch_length_m)
    positions, loads, kinds = _stack_kinds([event_sequence(train, system.bridge.span_m)])
    times, states = _event_states(exponents, residues, positions, loads, kinds, speed)
    event_t = times[0, 0]
    return PassageResponse(event_t, np.ascontiguousarray(states[:, 0, 0, :].T), exponents[0],
                           float(event_t[-1]))


def time_history(system: ModalSystem, train: Train, speed_m_per_s: float,
                 times_s: Optional[ArrayLike] = None,
                 sample_rate_hz: float = 1000.0) -> TimeHistory:
    """
    Exact mid-span response at the given instants (first axle entering at t = 0).

    Parameters
    ----------
    system : ModalSystem
        The modal model of the deck.
    train : Train
        The axle offsets and loads of the passage.
    speed_m_per_s : float
        Train speed v [m/s], positive and finite.
    times_s : array_like, optional
        Instants [s]; default from 0 to :func:`passage_duration_s` at ``sample_rate_hz``.
    sample_rate_hz : float
        Rate of the default instants [Hz].

    """
    if not (math.isfinite(speed_m_per_s) and speed_m_per_s > 0.0):
        raise ValueError(f'speed_m_per_s must be positive and finite, got {speed_m_per_s!r}')
    if times_s is None:
        end = passage_duration_s(system, train, speed_m_per_s)
        times_s = np.arange(0.0, end, 1.0 / sample_rate_hz)
    t = np.asarray(times_s, dtype=float)
    response = passage_response(system, train, speed_m_per_s)
    out = [response.evaluate(t, d) for d in (0, 1, 2)]
    return TimeHistory(t, out[0], out[1], out[2], response.last_exit_time_s)
