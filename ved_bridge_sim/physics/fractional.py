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
The fractional VED model solved in the time domain, without the Eq 8 linearisation.

    M q'' + C q' + (K + P^T K_D P) q + P^T c D^alpha[P q] = F(t)          (Eq 4, 6)

with c = G_C A / h per damper (Eq 1, 5e) and D^alpha the Riemann-Liouville derivative of Eq 2,
the deck at rest before the first axle arrives (so D^alpha[q] has the Laplace transform
s^alpha Q(s)). Algorithm: the kernel of Eq 2 is replaced by a diffusive (sum-of-exponentials)
representation with corrections for the slow and fast tails,

    s^alpha ~ kappa + eta s + sum_j w_j s / (s + r_j),    w_j, kappa, eta >= 0,

i.e. D^alpha[x] ~ kappa x + eta x' + sum_j w_j phi_j with phi_j' = x' - r_j phi_j (a spring,
a dashpot and Maxwell cells: passive by construction). Nodes r_j are log-spaced over the band
the response lives in, weights come from a non-negative least-squares fit of the relative
error on the imaginary axis. The augmented system is linear with constant coefficients, so the
core's exact moving-load solver (:mod:`.solver`) applies unchanged: no time step, cost per
event independent of the history, batched over speeds and trains.

The exact references the tests and benchmarks compare with are in
:mod:`.fractional_reference`; the Eq 3 state-dependent model (G_E, G_C following the dissipated
energy and the temperature) in :mod:`.fractional_eq3`. Both build on this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import nnls

from .bridge import Bridge
from .dampers import participation_matrix, VedRetrofit
from .kernels import resolve_backend
from .modal import build_modal_system, Eigen, Linearisation, ModalModel, state_space_eigen
from .solver import batch_peaks, Peaks, time_history, TimeHistory
from .trains import Train
from .units import KMH_PER_M_PER_S

# Default band of the kernel fit: from 1 / HORIZON_S to BAND_HIGH_FACTOR x the highest modal
# frequency. 60 s covers any HSLM-A passage above 100 km/h with its free vibration.
HORIZON_S = 60.0
BAND_HIGH_FACTOR = 10.0
NODES_PER_DECADE = 3.0
NODE_PAD_DECADES = 1.0
FIT_SAMPLES_PER_DECADE = 60
SPEED_CHUNK = 16


@dataclass(frozen=True, eq=False)
class KernelApproximation:
    """
    Diffusive representation of the Riemann-Liouville derivative D^alpha (Eq 2).

    s^alpha ~ spring + dashpot s + sum_j weights_j s / (s + rates_j); in time,
    t^-alpha / Gamma(1 - alpha) ~ dashpot delta(t) + spring + sum_j weights_j exp(-rates_j t)
    acting on x'.

    Attributes
    ----------
    fractional_order : float
        alpha.
    rates_per_s : ndarray (J,)
        r_j [1/s].
    weights : ndarray (J,)
        w_j [s^-alpha].
    spring : float
        kappa [s^-alpha], the slow tail (r below the nodes) as a spring.
    dashpot : float
        eta [s^(1 - alpha)], the fast tail (r above the nodes) as a dashpot.
    band_rad_per_s : tuple of float
        Circular-frequency band of the fit [rad/s].
    max_relative_error : float
        max |approximation / (i omega)^alpha - 1| over the band.

    """

    fractional_order: float
    rates_per_s: NDArray[np.float64]
    weights: NDArray[np.float64]
    spring: float
    dashpot: float
    band_rad_per_s: tuple[float, float]
    max_relative_error: float

    def operator(self, s: ArrayLike) -> NDArray[np.complex128]:
        """Evaluate the approximation of s^alpha at complex s."""
        s = np.asarray(s, dtype=complex)
        terms = s[..., None] / (s[..., None] + self.rates_per_s)
        return self.spring + self.dashpot * s + terms @ self.weights


def fit_kernel(fractional_order: float, band_low_rad_per_s: float, band_high_rad_per_s: float,
               nodes_per_decade: float = NODES_PER_DECADE,
               pad_decades: float = NODE_PAD_DECADES) -> KernelApproximation:
    """
    Fit the diffusive representation of D^alpha over a frequency band.

    Parameters
    ----------
    fractional_order : float
        alpha in (0, 1).
    band_low_rad_per_s, band_high_rad_per_s : float
        Band where s = i omega is fitted [rad/s].
    nodes_per_decade : float
        Density of the log-spaced rates r_j.
    pad_decades : float
        The nodes extend this far beyond the band on both sides.

    Notes
    -----
    Quadrature of s^alpha = (sin(alpha pi) / pi) int_0^inf r^(alpha - 1) s / (s + r) dr
    (Eq 2 in the Laplace domain) on log-spaced nodes; the tails below and above the nodes
    become a spring and a dashpot; all weights are then refitted by non-negative least
    squares on the relative error, which keeps the damper passive.

    """
    alpha = float(fractional_order)
    if not 0.0 < alpha < 1.0:
        raise ValueError(f'fractional_order must be in (0, 1), got {fractional_order!r}')
    if not 0.0 < band_low_rad_per_s < band_high_rad_per_s:
        raise ValueError(f'need 0 < band_low_rad_per_s < band_high_rad_per_s, got '
                         f'{band_low_rad_per_s!r}, {band_high_rad_per_s!r}')
    lo, hi = math.log10(band_low_rad_per_s), math.log10(band_high_rad_per_s)
    n_nodes = max(2, int(math.ceil((hi - lo + 2.0 * pad_decades) * nodes_per_decade)) + 1)
    rates = np.logspace(lo - pad_decades, hi + pad_decades, n_nodes)
    omega = np.logspace(lo, hi, max(50, int((hi - lo) * FIT_SAMPLES_PER_DECADE)))
    s = 1j * omega
    target = s ** alpha
    basis = np.column_stack([np.ones_like(s), s, s[:, None] / (s[:, None] + rates)])
    scale = 1.0 / np.abs(target)
    a = basis * scale[:, None]
    b = target * scale
    a_real = np.vstack([a.real, a.imag])
    b_real = np.concatenate([b.real, b.imag])
    norms = np.linalg.norm(a_real, axis=0)
    x = nnls(a_real / norms, b_real, maxiter=50 * a_real.shape[1])[0] / norms
    kernel = KernelApproximation(alpha, rates, x[2:], float(x[0]), float(x[1]),
                                 (float(band_low_rad_per_s), float(band_high_rad_per_s)), 0.0)
    check = 1j * np.logspace(lo, hi, 4 * omega.size)
    error = float(np.max(np.abs(kernel.operator(check) / check ** alpha - 1.0)))
    keep = kernel.weights > 0.0
    return replace(kernel, rates_per_s=rates[keep], weights=kernel.weights[keep],
                   max_relative_error=error)


@dataclass(frozen=True, eq=False)
class FractionalModalSystem:
    """
    Modal model of Eq 4 / Eq 6 with the fractional damper term kept.

    M q'' + C q' + K q + F_c D^alpha[q] = F, with F_c = c P^T P (all dampers alike). A
    :class:`.modal.ModalModel` (what the exact solver needs) for the augmented state
    [q, q', phi] of the diffusive representation.

    Attributes
    ----------
    mass_kg : ndarray (N,)
    damping_n_s_per_m : ndarray (N, N)
        Structural damping only (Eq 5b).
    stiffness_n_per_m : ndarray (N, N)
        K, plus P^T K_D P when the linearisation options include the damper stiffness.
    fractional_n_per_m : ndarray (N, N)
        F_c = (G_C A / h) P^T P [N s^alpha / m] (Eq 4, 5e), times the scenario's dashpot scale.
    fractional_order : float
    kernel : KernelApproximation

    """

    bridge: Bridge
    n_modes: int
    mass_kg: NDArray[np.float64]
    damping_n_s_per_m: NDArray[np.float64]
    stiffness_n_per_m: NDArray[np.float64]
    fractional_n_per_m: NDArray[np.float64]
    fractional_order: float
    kernel: KernelApproximation
    retrofit: Optional[VedRetrofit] = None
    linearisation: Optional[Linearisation] = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def dynamic_stiffness(self, s: complex) -> NDArray[np.complex128]:
        """Z(s) = M s^2 + C s + K + F_c s^alpha, exact (principal branch of s^alpha)."""
        return (np.diag(self.mass_kg) * s * s + self.damping_n_s_per_m * s
                + self.stiffness_n_per_m + self.fractional_n_per_m * s ** self.fractional_order)

    def approximate_dynamic_stiffness(self, s: complex) -> NDArray[np.complex128]:
        """Z(s) with the diffusive representation of s^alpha (what the solver integrates)."""
        return (np.diag(self.mass_kg) * s * s + self.damping_n_s_per_m * s
                + self.stiffness_n_per_m + self.fractional_n_per_m * self.kernel.operator(s))

    @property
    def _factor(self) -> NDArray[np.float64]:
        """U with F_c = U U^T (rank-revealing), so phi lives in the damper space."""
        if 'u' not in self._cache:
            vals, vecs = np.linalg.eigh(self.fractional_n_per_m)
            keep = vals > 1e-12 * max(1.0, float(np.abs(vals).max()))
            self._cache['u'] = vecs[:, keep] * np.sqrt(vals[keep])
        return self._cache['u']

    def state_matrices(self) -> tuple[NDArray, NDArray]:
        """
        Return A and B of x' = A x + B F for x = [q, q', phi_1, ..., phi_J].

        phi_j = U^T int exp(-r_j (t - s)) q'(s) ds in the damper space (F_c = U U^T), so
        F_c D^alpha[q] ~ F_c (kappa q + eta q') + U sum_j w_j phi_j (Eq 2, diffusive).

        """
        n = self.n_modes
        u = self._factor
        rank = u.shape[1]
        rates, weights = self.kernel.rates_per_s, self.kernel.weights
        n_j = rates.size
        size = 2 * n + rank * n_j
        inv_m = np.diag(1.0 / self.mass_kg)
        k_tot = self.stiffness_n_per_m + self.kernel.spring * self.fractional_n_per_m
        c_tot = self.damping_n_s_per_m + self.kernel.dashpot * self.fractional_n_per_m
        a = np.zeros((size, size))
        a[:n, n:2 * n] = np.eye(n)
        a[n:2 * n, :n] = -inv_m @ k_tot
        a[n:2 * n, n:2 * n] = -inv_m @ c_tot
        for j in range(n_j):
            rows = slice(2 * n + j * rank, 2 * n + (j + 1) * rank)
            a[n:2 * n, rows] = -inv_m @ u * weights[j]
            a[rows, n:2 * n] = u.T
            a[rows, rows] = -rates[j] * np.eye(rank)
        b = np.zeros((size, n))
        b[n:2 * n, :] = inv_m
        return a, b

    def eigen(self) -> Eigen:
        """Eigenvalues, right eigenvectors V and V^-1 B of the augmented system, cached."""
        return state_space_eigen(self.state_matrices, self._cache)

    @property
    def first_circular_frequency_rad_per_s(self) -> float:
        """
        omega_1 [rad/s] with the storage part of the fractional term (the undamped resonance).

        Solves M omega^2 = K_11 + F_c,11 omega^alpha cos(alpha pi / 2): the real part of
        F_c (i omega)^alpha, the stiffness that Eq 8 drops.

        """
        if 'omega1' not in self._cache:
            m, k, f = self.mass_kg[0], self.stiffness_n_per_m[0, 0], self.fractional_n_per_m[0, 0]
            storage = math.cos(self.fractional_order * math.pi / 2.0)
            omega = math.sqrt(k / m)
            for _ in range(100):
                new = math.sqrt((k + f * omega ** self.fractional_order * storage) / m)
                if abs(new - omega) <= 1e-14 * omega:
                    break
                omega = new
            self._cache['omega1'] = new
        return self._cache['omega1']

    @property
    def first_frequency_hz(self) -> float:
        """First natural frequency with the fractional storage stiffness [Hz]."""
        return self.first_circular_frequency_rad_per_s / (2.0 * math.pi)

    @property
    def total_damping_ratio(self) -> float:
        """xi_T of the first mode at its resonance (as in :class:`.modal.ModalSystem`)."""
        return self.first_mode_damping_ratio()

    @property
    def added_damping_ratio(self) -> float:
        """Return the dampers' share of :attr:`total_damping_ratio` (loss part of F_c s^alpha)."""
        omega1 = self.first_circular_frequency_rad_per_s
        return self.total_damping_ratio - self.damping_n_s_per_m[0, 0] / (
            2.0 * self.mass_kg[0] * omega1)

    def first_mode_damping_ratio(self, circular_frequency_rad_per_s: Optional[float] = None,
                                 ) -> float:
        """
        xi_b + F_c,11 Omega^(alpha - 1) sin(alpha pi / 2) / (2 M omega_1) at Omega.

        The loss part of F_c (i Omega)^alpha as a damping ratio (Eq 8, 10 consistent reading);
        default Omega = the resonance of :attr:`first_circular_frequency_rad_per_s`.

        """
        omega1 = self.first_circular_frequency_rad_per_s
        big = omega1 if circular_frequency_rad_per_s is None else circular_frequency_rad_per_s
        alpha = self.fractional_order
        loss = self.fractional_n_per_m[0, 0] * big ** alpha * math.sin(alpha * math.pi / 2.0)
        return (self.damping_n_s_per_m[0, 0] * omega1 + loss) / (
            2.0 * self.mass_kg[0] * omega1 * omega1)


def build_fractional_system(bridge: Bridge, retrofit: VedRetrofit,
                            linearisation: Optional[Linearisation] = None, n_modes: int = 1,
                            kernel: Optional[KernelApproximation] = None,
                            nodes_per_decade: float = NODES_PER_DECADE) -> FractionalModalSystem:
    """
    Assemble Eq 4 / Eq 6 with the fractional damper term (no Eq 8).

    Parameters
    ----------
    bridge : Bridge
        The deck.
    retrofit : VedRetrofit
        The dampers: c = G_C A / h per damper (Eq 5e), P from Eq 5c/5d.
    linearisation : Linearisation, optional
        Only its options that do not concern Eq 8 are used: ``include_damper_stiffness``
        (P^T K_D P), the reading (``printed`` divides c by omega_b as Eq 5e prints it) and the
        dashpot scale (``damping_scale`` or ``imposed_total_damping_ratio``, applied to c so
        that the paper calibration carries over). ``include_fractional_storage`` is ignored:
        the storage part is in the model itself.
    n_modes : int
        Number of bending modes N.
    kernel : KernelApproximation, optional
        Default: :func:`fit_kernel` over [1 / 60 s, 10 omega_N].
    nodes_per_decade : float
        Density of the default kernel.

    """
    if retrofit is None:
        raise ValueError('the fractional model needs dampers (retrofit is None)')
    lin = replace(linearisation or Linearisation(), include_fractional_storage=False)
    linear = build_modal_system(bridge, retrofit, lin, n_modes)           # for K_eq and scale
    bare = build_modal_system(bridge, None, None, n_modes)
    p = participation_matrix(retrofit, bridge.span_m, n_modes)           # Eq 5c
    c_frac = retrofit.fractional_coefficient_per_damper                   # Eq 5e: G_C A / h
    if lin.reading == 'printed':
        c_frac = c_frac / bridge.circular_frequency_rad_per_s(1)          # Eq 5e as printed
    alpha = retrofit.material.fractional_order
    if kernel is None:
        kernel = fit_kernel(alpha, 1.0 / HORIZON_S,
                            BAND_HIGH_FACTOR * bridge.circular_frequency_rad_per_s(n_modes),
                            nodes_per_decade)
    elif abs(kernel.fractional_order - alpha) > 1e-12:
        raise ValueError(f'kernel is for alpha = {kernel.fractional_order}, dampers have {alpha}')
    return FractionalModalSystem(
        bridge, n_modes, bare.mass_kg, bare.damping_n_s_per_m, linear.stiffness_n_per_m,
        linear.damping_scale * c_frac * (p.T @ p), alpha, kernel, retrofit, lin)  # Eq 4, 6


def fractional_system(scenario, kernel: Optional[KernelApproximation] = None) -> ModalModel:
    """
    Build the fractional model of a :class:`.scenario.Scenario` (its dampers and options).

    A deck without dampers has no fractional term: its (exact) :class:`.modal.ModalSystem` is
    returned, which every function here accepts as well.

    """
    if scenario.retrofit is None:
        return scenario.modal_system()
    return build_fractional_system(scenario.bridge, scenario.retrofit, scenario.linearisation,
                                   scenario.n_modes, kernel)


def fractional_batch_peaks(system: FractionalModalSystem, trains: Sequence[Train],
                           speeds_m_per_s: ArrayLike, chunk: int = SPEED_CHUNK,
                           backend: Optional[str] = None) -> Peaks:
    """
    Mid-span extremes for every train x speed of the fractional model (arrays (T, S)).

    The core's exact solver on the augmented system, ``chunk`` speeds at a time to bound the
    memory of the (trains, speeds, events, exponents) state arrays; ``backend`` as
    :func:`.solver.batch_peaks` (the compiled path keeps no such arrays: one chunk).

    """
    speeds = np.atleast_1d(np.asarray(speeds_m_per_s, dtype=float))
    if resolve_backend(backend) == 'numba':
        return batch_peaks(system, trains, speeds, 'numba')
    parts = [batch_peaks(system, trains, speeds[i:i + chunk], 'numpy')
             for i in range(0, speeds.size, chunk)]
    if len(parts) == 1:
        return parts[0]
    return Peaks(*(np.concatenate([getattr(part, name) for part in parts], axis=1)
                   for name in Peaks.__annotations__))


def fractional_envelope(scenario, trains: Sequence[Train], speeds_kmh: ArrayLike) -> Peaks:
    """
    Peaks of the fractional model for trains x speeds [km/h] (what a CLI sweep calls).

    Returns :class:`.solver.Peaks` with arrays of shape (trains, speeds).

    """
    speeds = np.atleast_1d(np.asarray(speeds_kmh, dtype=float)) / KMH_PER_M_PER_S
    return fractional_batch_peaks(fractional_system(scenario), trains, speeds)


def fractional_time_history(system: FractionalModalSystem, train: Train, speed_m_per_s: float,
                            times_s: Optional[ArrayLike] = None,
                            sample_rate_hz: float = 1000.0) -> TimeHistory:
    """
    Exact mid-span response of the fractional model at given instants (first axle at t = 0).

    :func:`.solver.time_history` on the augmented system.

    """
    return time_history(system, train, speed_m_per_s, times_s, sample_rate_hz)


def modal_forces(system, train: Train, speed_m_per_s: float, t: NDArray) -> NDArray:
    """Modal forces of Eq 5f in the time domain, shape (len(t), N)."""
    span = system.bridge.span_m
    modes = np.arange(1, system.n_modes + 1)
    out = np.zeros((t.size, system.n_modes))
    for x_k, p_k in zip(train.axle_offsets_m, train.axle_loads_n):
        tau = t - x_k / speed_m_per_s
        on = (tau > 0.0) & (tau < span / speed_m_per_s)
        out += np.where(on[:, None], p_k * np.sin(modes[None, :] * math.pi * speed_m_per_s
                                                  * tau[:, None] / span), 0.0)   # Eq 5f
    return out


__all__ = ['FractionalModalSystem', 'KernelApproximation', 'build_fractional_system',
           'fit_kernel', 'fractional_batch_peaks', 'fractional_envelope', 'fractional_system',
           'fractional_time_history', 'modal_forces']
