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
Exact references for the fractional model (Eq 4, 6), used by the tests and the benchmarks.

The frequency-domain steady state with the complex stiffness c (i omega)^alpha, a Laplace/FFT
transient over a long padded record, and a full-memory Grunwald-Letnikov (Lubich BDF2) time
stepping. None of them approximates the kernel of Eq 2, so they check
:mod:`.fractional`'s diffusive representation; they are slow and not used by the solvers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .fractional import FractionalModalSystem, modal_forces
from .solver import event_sequence, mode_shapes_at, passage_duration_s
from .trains import Train


def steady_state_amplitude(system: FractionalModalSystem, circular_frequency_rad_per_s: float,
                           modal_force_n: ArrayLike,
                           output_position_m: Optional[float] = None) -> complex:
    """
    Exact complex amplitude [m] of the mid-span displacement under modal forces Re(f e^(i w t)).

    Notes
    -----
    Eq 4 with the complex stiffness: w = Phi^T Z(i omega)^-1 f,
    Z = -omega^2 M + i omega C + K + F_c (i omega)^alpha. |w| is the amplitude, arg w the
    phase of the response relative to the force.

    """
    x_out = 0.5 * system.bridge.span_m if output_position_m is None else output_position_m
    shapes = mode_shapes_at(system.n_modes, x_out, system.bridge.span_m)
    f = np.asarray(modal_force_n, dtype=complex).reshape(system.n_modes)
    s = 1j * circular_frequency_rad_per_s
    return complex(shapes @ np.linalg.solve(system.dynamic_stiffness(s), f))


def approximate_steady_state_amplitude(system: FractionalModalSystem,
                                       circular_frequency_rad_per_s: float,
                                       modal_force_n: ArrayLike,
                                       output_position_m: Optional[float] = None) -> complex:
    """Compute the same amplitude from the time-domain model (diffusive kernel) [m]."""
    x_out = 0.5 * system.bridge.span_m if output_position_m is None else output_position_m
    shapes = mode_shapes_at(system.n_modes, x_out, system.bridge.span_m)
    f = np.asarray(modal_force_n, dtype=complex).reshape(system.n_modes)
    s = 1j * circular_frequency_rad_per_s
    return complex(shapes @ np.linalg.solve(system.approximate_dynamic_stiffness(s), f))


@dataclass(frozen=True, eq=False)
class ReferenceHistory:
    """
    A reference time history on a uniform grid, with an exact evaluator for extra instants.

    Attributes
    ----------
    time_s, displacement_m, acceleration_m_per_s2 : ndarray
        Mid-span response on the grid (displacement positive downwards).
    event_times_s : ndarray
        Entries and exits of the axles.

    """

    time_s: NDArray[np.float64]
    displacement_m: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    event_times_s: NDArray[np.float64]
    _evaluate: object = field(repr=False, default=None)

    def evaluate(self, times_s: ArrayLike) -> tuple[NDArray, NDArray]:
        """Displacement [m] and acceleration [m/s^2] at any instants (direct inverse sums)."""
        return self._evaluate(np.atleast_1d(np.asarray(times_s, dtype=float)))

    def peaks(self) -> tuple[float, float]:
        """Peak |acceleration| [m/s^2] and |displacement| [m], refined off the grid."""
        out = []
        for k in (1, 0):
            series = (self.displacement_m, self.acceleration_m_per_s2)[k]
            step = self.time_s[1] - self.time_s[0]
            top = np.argsort(np.abs(series))[-8:]
            # candidates: the best samples, a fine local grid around each, and every event
            fine = (self.time_s[top][:, None] + np.linspace(-step, step, 41)[None, :]).ravel()
            cand = np.concatenate([fine, self.event_times_s])
            cand = cand[(cand >= 0.0) & (cand <= self.time_s[-1])]
            vals = np.abs(self.evaluate(cand)[k])
            i = int(np.argmax(vals))
            # golden-section polish around the best candidate
            lo, hi = cand[i] - step / 20.0, cand[i] + step / 20.0
            best = vals[i]
            for _ in range(40):
                a, b = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
                va, vb = np.abs(self.evaluate([a, b])[k])
                best = max(best, va, vb)
                if va > vb:
                    hi = b
                else:
                    lo = a
            out.append(float(best))
        return out[0], out[1]


def _modal_force_spectrum(system, train: Train, speed_m_per_s: float,
                          s: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Laplace transform of the modal forces of Eq 5f at s, shape (S, N)."""
    span = system.bridge.span_m
    modes = np.arange(1, system.n_modes + 1)
    omega = modes * math.pi * speed_m_per_s / span
    entry_times = train.axle_offsets_m / speed_m_per_s
    crossing = span / speed_m_per_s
    arrival = np.zeros(s.size, dtype=complex)
    for t_k, p_k in zip(entry_times, train.axle_loads_n):
        arrival += p_k * np.exp(-s * t_k)
    # int_0^{L/v} sin(i Omega tau) exp(-s tau) d tau = w_i (1 - (-1)^i e^{-s L/v}) / (s^2 + w_i^2)
    sign = np.where(modes % 2 == 0, 1.0, -1.0)
    pulse = omega[None, :] * (1.0 - sign[None, :] * np.exp(-s[:, None] * crossing)) / (
        s[:, None] ** 2 + omega[None, :] ** 2)
    return arrival[:, None] * pulse


def fft_reference(system: FractionalModalSystem, train: Train, speed_m_per_s: float,
                  duration_s: Optional[float] = None, step_s: Optional[float] = None,
                  pad_factor: float = 16.0, output_position_m: Optional[float] = None,
                  ) -> ReferenceHistory:
    """
    Exact transient of Eq 4 / Eq 6 under a moving train by a damped (Laplace) FFT.

    Parameters
    ----------
    system : FractionalModalSystem
        The deck with its fractional dampers (Eq 4 / Eq 6).
    train : Train
        The axle offsets and loads of the moving train.
    speed_m_per_s : float
        Train speed v [m/s].
    duration_s : float, optional
        Record kept; default :func:`.solver.passage_duration_s`.
    step_s : float, optional
        Grid step [s]; default 1/200 of the first period.
    pad_factor : float
        Transform length / record length (zero padding against wrap-around).
    output_position_m : float, optional
        Where the response is read [m]; default mid-span L / 2.

    Notes
    -----
    The modal forces of Eq 5f have the closed-form transform
    F_i(s) = sum_k P_k exp(-s t_k) w_i (1 - (-1)^i exp(-s L / v)) / (s^2 + w_i^2),
    w_i = i pi v / L. With s = sigma + i omega_k (sigma = 8 / record length of the transform,
    suppressing the wrap-around by exp(-8)), Q = Z(s)^-1 F with the exact s^alpha of Eq 2
    (principal branch, zero history), inverted by FFT and multiplied by exp(sigma t).
    Acceleration from Eq 4 itself: M q'' = F - C q' - K q - F_c D^alpha[q], the terms
    computed as s Q and s^alpha Q (no spectral differentiation of kinks).

    """
    if duration_s is None:
        duration_s = passage_duration_s(system, train, speed_m_per_s)
    if step_s is None:
        step_s = 2.0 * math.pi / system.first_circular_frequency_rad_per_s / 200.0
    n = int(2 ** math.ceil(math.log2(pad_factor * duration_s / step_s)))
    total = n * step_s
    sigma = 8.0 / total
    omega = 2.0 * math.pi * np.fft.rfftfreq(n, step_s)
    s = sigma + 1j * omega
    forces = _modal_force_spectrum(system, train, speed_m_per_s, s)            # (K, N)
    alpha = system.fractional_order
    m = np.diag(system.mass_kg)
    z = (m[None] * (s ** 2)[:, None, None] + system.damping_n_s_per_m[None] * s[:, None, None]
         + system.stiffness_n_per_m[None]
         + system.fractional_n_per_m[None] * (s ** alpha)[:, None, None])      # Eq 4 exact
    q_hat = np.linalg.solve(z, forces[..., None])[..., 0]                      # (K, N)
    x_out = 0.5 * system.bridge.span_m if output_position_m is None else output_position_m
    shapes = mode_shapes_at(system.n_modes, x_out, system.bridge.span_m)
    keep = int(math.ceil(duration_s / step_s)) + 1
    t = np.arange(keep) * step_s
    grow = np.exp(sigma * t)

    def invert(spectrum: NDArray) -> NDArray:
        return np.fft.irfft(spectrum, n, axis=0)[:keep] * (n / total) * grow[:, None]

    q = invert(q_hat)
    qd = invert(q_hat * s[:, None])
    qa = invert(q_hat * (s ** alpha)[:, None])
    f_t = modal_forces(system, train, speed_m_per_s, t)
    acc_modal = (f_t - qd @ system.damping_n_s_per_m.T - q @ system.stiffness_n_per_m.T
                 - qa @ system.fractional_n_per_m.T) / system.mass_kg              # Eq 4
    weights = np.full(omega.size, 2.0)
    weights[0] = 1.0
    if n % 2 == 0:
        weights[-1] = 1.0

    def direct(times: NDArray) -> tuple[NDArray, NDArray]:
        out_d = np.empty(times.size)
        out_a = np.empty(times.size)
        for start in range(0, times.size, 64):
            tt = times[start:start + 64]
            phase = np.exp(1j * omega[None, :] * tt[:, None]) * weights / total
            g = np.exp(sigma * tt)[:, None]
            qq = (phase @ q_hat).real * g
            qqd = (phase @ (q_hat * s[:, None])).real * g
            qqa = (phase @ (q_hat * (s ** alpha)[:, None])).real * g
            ff = modal_forces(system, train, speed_m_per_s, tt)
            aa = (ff - qqd @ system.damping_n_s_per_m.T - qq @ system.stiffness_n_per_m.T
                  - qqa @ system.fractional_n_per_m.T) / system.mass_kg
            out_d[start:start + 64] = qq @ shapes
            out_a[start:start + 64] = aa @ shapes
        return out_d, out_a

    seq = event_sequence(train, system.bridge.span_m)
    return ReferenceHistory(t, q @ shapes, acc_modal @ shapes,
                            seq.positions_m / speed_m_per_s, direct)


def fractional_bdf2_weights(fractional_order: float, count: int) -> NDArray[np.float64]:
    """
    First ``count`` coefficients of (3/2 - 2 z + z^2 / 2)^alpha (Lubich's BDF2 convolution).

    J.C.P. Miller's recurrence for a power of a polynomial p: c_0 = p_0^alpha,
    c_n = sum_{j=1}^{2} ((alpha + 1) j - n) p_j c_{n-j} / (n p_0).

    """
    p = (1.5, -2.0, 0.5)
    c = np.zeros(count)
    c[0] = p[0] ** fractional_order
    for k in range(1, count):
        acc = 0.0
        for j in (1, 2):
            if k - j >= 0:
                acc += ((fractional_order + 1.0) * j - k) * p[j] * c[k - j]
        c[k] = acc / (k * p[0])
    return c


def grunwald_letnikov_history(system: FractionalModalSystem, train: Train,
                              speed_m_per_s: float, step_s: float,
                              duration_s: Optional[float] = None,
                              output_position_m: Optional[float] = None) -> ReferenceHistory:
    """
    Full-memory Grunwald-Letnikov-type integration of Eq 4 / Eq 6 (O(n^2), a check only).

    Notes
    -----
    Every derivative is the convolution quadrature of the BDF2 generating function
    delta(z) = 3/2 - 2 z + z^2 / 2: q' ~ delta q / h, q'' ~ delta^2 q / h^2 and
    D^alpha q ~ delta^alpha q / h^alpha (Lubich; second order for the smooth start of a moving
    load, q ~ t^3). The whole history enters every step, hence O(n^2).

    """
    if duration_s is None:
        duration_s = passage_duration_s(system, train, speed_m_per_s)
    n_steps = int(math.ceil(duration_s / step_s)) + 1
    t = np.arange(n_steps) * step_s
    n = system.n_modes
    h = step_s
    d1 = np.array([1.5, -2.0, 0.5]) / h
    d2 = np.convolve(d1, d1)
    da = fractional_bdf2_weights(system.fractional_order, n_steps) / h ** system.fractional_order
    m = np.diag(system.mass_kg)
    c, k, fc = system.damping_n_s_per_m, system.stiffness_n_per_m, system.fractional_n_per_m
    lead = m * d2[0] + c * d1[0] + k + fc * da[0]
    lead_inv = np.linalg.inv(lead)
    forces = modal_forces(system, train, speed_m_per_s, t)
    q = np.zeros((n_steps, n))
    frac = np.zeros((n_steps, n))
    vel = np.zeros((n_steps, n))
    for i in range(1, n_steps):
        past = q[i - 1::-1]                       # q_{i-1}, q_{i-2}, ..., q_0
        hist2 = d2[1:1 + min(i, 4)] @ past[:4]
        hist1 = d1[1:1 + min(i, 2)] @ past[:2]
        hista = da[1:i + 1] @ past                # the whole history: O(n) per step
        rhs = forces[i] - m @ hist2 - c @ hist1 - fc @ hista
        q[i] = lead_inv @ rhs
        vel[i] = d1[0] * q[i] + hist1
        frac[i] = da[0] * q[i] + hista
    acc = (forces - vel @ c.T - q @ k.T - frac @ fc.T) / system.mass_kg           # Eq 4
    x_out = 0.5 * system.bridge.span_m if output_position_m is None else output_position_m
    shapes = mode_shapes_at(n, x_out, system.bridge.span_m)
    disp = q @ shapes
    accel = acc @ shapes

    def interpolate(times: NDArray) -> tuple[NDArray, NDArray]:
        return np.interp(times, t, disp), np.interp(times, t, accel)

    seq = event_sequence(train, system.bridge.span_m)
    return ReferenceHistory(t, disp, accel, seq.positions_m / speed_m_per_s, interpolate)


__all__ = ['ReferenceHistory', 'approximate_steady_state_amplitude', 'fft_reference',
           'fractional_bdf2_weights', 'grunwald_letnikov_history', 'steady_state_amplitude']
