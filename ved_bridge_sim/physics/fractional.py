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

References (exact, for the tests and benchmarks): the frequency-domain steady state with the
complex stiffness c (i omega)^alpha, a Laplace/FFT transient over a long padded record, and a
full-memory Grunwald-Letnikov (Lubich BDF2) time stepping. The Eq 3 state dependence (G_E, G_C
following the dissipated energy and the temperature) is a time-stepping engine of the same
diffusive representation per damper.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import nnls

from .bridge import Bridge
from .dampers import Eq3Coefficients, participation_matrix, VedMaterial, VedRetrofit
from .modal import build_modal_system, Linearisation, ModalSystem
from .solver import (batch_peaks, event_sequence, free_vibration_duration_s, mode_shapes_at,
                     passage_duration_s, Peaks, time_history, TimeHistory)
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
        """The approximation of s^alpha at complex s."""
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

    M q'' + C q' + K q + F_c D^alpha[q] = F, with F_c = c P^T P (all dampers alike). It offers
    the interface of :class:`.modal.ModalSystem` the exact solver needs (``eigen``,
    ``bridge``, ``n_modes``, ``first_circular_frequency_rad_per_s``), for the augmented
    state [q, q', phi] of the diffusive representation.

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
        A and B of x' = A x + B F for x = [q, q', phi_1, ..., phi_J].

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

    def eigen(self) -> tuple[NDArray[np.complex128], NDArray[np.complex128],
                             NDArray[np.complex128]]:
        """Eigenvalues, right eigenvectors V and V^-1 B of the augmented system, cached."""
        if 'lam' not in self._cache:
            a, b = self.state_matrices()
            lam, vec = np.linalg.eig(a)
            self._cache['lam'] = lam.astype(complex)
            self._cache['vec'] = vec.astype(complex)
            self._cache['inv_b'] = np.linalg.solve(vec, b.astype(complex))
        return self._cache['lam'], self._cache['vec'], self._cache['inv_b']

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
        """The dampers' share of :attr:`total_damping_ratio` (the loss part of F_c s^alpha)."""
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
    retrofit : VedRetrofit
        The dampers: c = G_C A / h per damper (Eq 5e), P from Eq 5c/5d.
    linearisation : Linearisation, optional
        Only its options that do not concern Eq 8 are used: ``include_damper_stiffness``
        (P^T K_D P), the reading (``printed`` divides c by omega_b as Eq 5e prints it) and the
        dashpot scale (``damping_scale`` or ``imposed_total_damping_ratio``, applied to c so
        that the paper calibration carries over). ``include_fractional_storage`` is ignored:
        the storage part is in the model itself.
    n_modes : int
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


def fractional_system(scenario, kernel: Optional[KernelApproximation] = None,
                      ) -> FractionalModalSystem | ModalSystem:
    """
    The fractional model of a :class:`.scenario.Scenario` (its dampers and options).

    A deck without dampers has no fractional term: its (exact) :class:`.modal.ModalSystem` is
    returned, which every function here accepts as well.

    """
    if scenario.retrofit is None:
        return scenario.modal_system()
    return build_fractional_system(scenario.bridge, scenario.retrofit, scenario.linearisation,
                                   scenario.n_modes, kernel)


def fractional_batch_peaks(system: FractionalModalSystem, trains: Sequence[Train],
                           speeds_m_per_s: ArrayLike, chunk: int = SPEED_CHUNK) -> Peaks:
    """
    Mid-span extremes for every train x speed of the fractional model (arrays (T, S)).

    The core's exact solver on the augmented system, ``chunk`` speeds at a time to bound the
    memory of the (trains, speeds, events, exponents) state arrays.

    """
    speeds = np.atleast_1d(np.asarray(speeds_m_per_s, dtype=float))
    parts = [batch_peaks(system, trains, speeds[i:i + chunk])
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


# ------------------------------------------------------------------- exact references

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
    """The same amplitude from the time-domain model (diffusive kernel) [m]."""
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


def _modal_forces(system, train: Train, speed_m_per_s: float, t: NDArray) -> NDArray:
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


def fft_reference(system: FractionalModalSystem, train: Train, speed_m_per_s: float,
                  duration_s: Optional[float] = None, step_s: Optional[float] = None,
                  pad_factor: float = 16.0, output_position_m: Optional[float] = None,
                  ) -> ReferenceHistory:
    """
    Exact transient of Eq 4 / Eq 6 under a moving train by a damped (Laplace) FFT.

    Parameters
    ----------
    duration_s : float, optional
        Record kept; default :func:`.solver.passage_duration_s`.
    step_s : float, optional
        Grid step [s]; default 1/200 of the first period.
    pad_factor : float
        Transform length / record length (zero padding against wrap-around).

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
    f_t = _modal_forces(system, train, speed_m_per_s, t)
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
            ff = _modal_forces(system, train, speed_m_per_s, tt)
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
    forces = _modal_forces(system, train, speed_m_per_s, t)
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


# --------------------------------------------------------- Eq 3: energy and temperature

def loss_modulus_pa(storage_modulus_pa: float, loss_factor: float, fractional_order: float,
                    circular_frequency_rad_per_s: float) -> float:
    """
    G''(omega) = G_C omega^alpha sin(alpha pi / 2) [Pa], G_C = eta G_E (Eq 1, 3).

    The energy dissipated per unit volume in one cycle of strain amplitude e0 is
    pi G'' e0^2.

    """
    material = VedMaterial(storage_modulus_pa, loss_factor, fractional_order)
    return material.complex_modulus_pa(circular_frequency_rad_per_s).imag


@dataclass(frozen=True, eq=False)
class MaterialHistory:
    """
    Shear stress, dissipated energy and moduli of one damper material under a strain history.

    Attributes
    ----------
    time_s, strain, stress_pa : ndarray
    energy_j_per_m3 : ndarray
        W(t) = int tau d(eps) (Eq 3) [J/m^3].
    storage_modulus_pa : ndarray
        G_E(W, T) (Eq 3); G_C = eta G_E.

    """

    time_s: NDArray[np.float64]
    strain: NDArray[np.float64]
    stress_pa: NDArray[np.float64]
    energy_j_per_m3: NDArray[np.float64]
    storage_modulus_pa: NDArray[np.float64]


class _DiffusiveOperator:
    """D^alpha by the diffusive representation, stepped exactly for piecewise-linear input."""

    def __init__(self, kernel: KernelApproximation, step_s: float, shape: tuple) -> None:
        r = kernel.rates_per_s
        self.kernel = kernel
        self.decay = np.exp(-r * step_s)
        self.gain = -np.expm1(-r * step_s) / (r * step_s)     # (1 - e^{-rh}) / (r h)
        self.phi = np.zeros(shape + (r.size,))

    def preview(self, increment: NDArray) -> NDArray:
        """sum_j w_j phi_j after an input increment dx over the step (not committed)."""
        return (self.phi * self.decay + increment[..., None] * self.gain) @ self.kernel.weights

    def commit(self, increment: NDArray) -> None:
        self.phi = self.phi * self.decay + increment[..., None] * self.gain


def material_history(coefficients: Eq3Coefficients, loss_factor: float,
                     fractional_order: float, strain: ArrayLike, step_s: float,
                     temperature_c: float,
                     kernel: Optional[KernelApproximation] = None) -> MaterialHistory:
    """
    Integrate Eq 1 with the Eq 3 moduli under a prescribed shear-strain history.

    tau = G_E(W, T) eps + eta G_E(W, T) D^alpha[eps], W = int tau d(eps), the moduli updated
    from W at the start of every step (Eq 1-3).

    """
    eps = np.asarray(strain, dtype=float)
    if kernel is None:
        kernel = fit_kernel(fractional_order, 0.1 / (eps.size * step_s), 20.0 / step_s)
    op = _DiffusiveOperator(kernel, step_s, ())
    stress = np.zeros(eps.size)
    energy = np.zeros(eps.size)
    modulus = np.zeros(eps.size)
    modulus[0] = coefficients.storage_modulus_pa(0.0, temperature_c)
    for i in range(1, eps.size):
        g_e = float(coefficients.storage_modulus_pa(energy[i - 1], temperature_c))  # Eq 3
        d_eps = np.asarray(eps[i] - eps[i - 1])
        frac = (kernel.spring * eps[i] + kernel.dashpot * d_eps / step_s
                + float(op.preview(d_eps)))
        op.commit(d_eps)
        stress[i] = g_e * eps[i] + loss_factor * g_e * frac                           # Eq 1
        energy[i] = energy[i - 1] + 0.5 * (stress[i] + stress[i - 1]) * d_eps         # Eq 3
        modulus[i] = g_e
    return MaterialHistory(np.arange(eps.size) * step_s, eps, stress, energy, modulus)


@dataclass(frozen=True, eq=False)
class StateDependentHistory:
    """
    Response of the deck with Eq 3 dampers (moduli following energy and temperature).

    Arrays have shape (S, n_steps) for S speeds; ``storage_modulus_pa`` and
    ``energy_j_per_m3`` are per damper, shape (S, n_steps, N_d).

    """

    time_s: NDArray[np.float64]
    speeds_m_per_s: NDArray[np.float64]
    displacement_m: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    energy_j_per_m3: NDArray[np.float64]
    storage_modulus_pa: NDArray[np.float64]

    @property
    def peak_acceleration_m_per_s2(self) -> NDArray[np.float64]:
        """max |acceleration| per speed on the step grid [m/s^2]."""
        return np.abs(self.acceleration_m_per_s2).max(axis=1)

    @property
    def peak_displacement_m(self) -> NDArray[np.float64]:
        """max |displacement| per speed on the step grid [m]."""
        return np.abs(self.displacement_m).max(axis=1)


def state_dependent_history(system: FractionalModalSystem, coefficients: Eq3Coefficients,
                            temperature_c: float, train: Train, speeds_m_per_s: ArrayLike,
                            step_s: Optional[float] = None, duration_s: Optional[float] = None,
                            initial_energy_j_per_m3: float = 0.0,
                            output_position_m: Optional[float] = None,
                            ) -> StateDependentHistory:
    """
    Time-step Eq 4 with each damper's G_E, G_C = eta G_E following Eq 3.

    Parameters
    ----------
    system : FractionalModalSystem
        Deck, dampers (geometry, eta, alpha) and kernel; its constant c is not used.
    coefficients : Eq3Coefficients
        A0, mu, beta, nu, T0 of Eq 3 (no defaults: give values you can cite).
    temperature_c : float
        Ambient temperature T [deg C].
    train : Train
    speeds_m_per_s : array_like (S,)
        The speeds run side by side (vectorised).
    step_s : float, optional
        Default 1/100 of the first period.
    duration_s : float, optional
        Default the passage of the slowest speed plus the free vibration.
    initial_energy_j_per_m3 : float
        W at the first axle (energy dissipated by earlier trains).

    Notes
    -----
    Per damper d, shear strain eps_d = (P q)_d / h and stress
    tau_d = G_E,d eps_d + eta G_E,d D^alpha[eps_d] (Eq 1), G_E,d = A0 {1 + mu exp(-beta
    [W_d + nu (T - T0)])} (Eq 3), W_d = int tau_d d(eps_d); damper force A tau_d, modal force
    P^T A tau (Eq 4, 5c). Newmark average acceleration for q, the diffusive cells stepped
    exactly for piecewise-linear strain, the moduli taken from W at the start of each step.
    The structural stiffness includes P^T K_D P only through G_E here (the system's
    ``stiffness_n_per_m`` minus its damper part is the bare deck K).

    """
    retrofit = system.retrofit
    if retrofit is None:
        raise ValueError('state_dependent_history needs a system with dampers')
    speeds = np.atleast_1d(np.asarray(speeds_m_per_s, dtype=float))
    span = system.bridge.span_m
    n = system.n_modes
    if step_s is None:
        step_s = 2.0 * math.pi / system.first_circular_frequency_rad_per_s / 100.0
    if duration_s is None:
        duration_s = (train.length_m + span) / speeds.min() + free_vibration_duration_s(system)
    n_steps = int(math.ceil(duration_s / step_s)) + 1
    h = step_s
    t = np.arange(n_steps) * h
    p = participation_matrix(retrofit, span, n)                                 # Eq 5c
    thickness = retrofit.shear_thickness_m
    area = retrofit.shear_area_m2
    eta = retrofit.material.loss_factor
    kernel = system.kernel
    ptp = p.T @ p
    # dashpot scale and reading of the system (F_c / ((G_C A / h) P^T P)), applied to eta G_E
    scale = system.fractional_n_per_m[0, 0] / (retrofit.fractional_coefficient_per_damper
                                               * ptp[0, 0])
    bare = build_modal_system(system.bridge, None, None, n)
    m = np.diag(bare.mass_kg)
    c = bare.damping_n_s_per_m
    k = bare.stiffness_n_per_m
    include_kd = system.linearisation is None or system.linearisation.include_damper_stiffness
    n_s, n_d = speeds.size, retrofit.n_dampers
    q = np.zeros((n_s, n))
    qd = np.zeros((n_s, n))
    qa = np.zeros((n_s, n))
    op = _DiffusiveOperator(kernel, h, (n_s, n_d))
    energy = np.full((n_s, n_d), float(initial_energy_j_per_m3))
    stress = np.zeros((n_s, n_d))
    strain = np.zeros((n_s, n_d))
    x_out = 0.5 * span if output_position_m is None else output_position_m
    shapes = mode_shapes_at(n, x_out, span)
    disp_out = np.zeros((n_s, n_steps))
    acc_out = np.zeros((n_s, n_steps))
    w_out = np.zeros((n_s, n_steps, n_d))
    g_out = np.zeros((n_s, n_steps, n_d))
    modal_force = np.stack([_modal_forces(system, train, v, t) for v in speeds])   # (S, n, N)
    w_out[:, 0] = energy
    g_out[:, 0] = coefficients.storage_modulus_pa(energy, temperature_c)
    # Newmark average acceleration: q_new = q + h qd + h^2/4 (qa + qa_new)
    a0, a1 = 4.0 / h ** 2, 2.0 / h
    for i in range(1, n_steps):
        g_e = coefficients.storage_modulus_pa(energy, temperature_c)              # Eq 3
        g_c = scale * eta * g_e                                                      # Eq 3
        g_stiff = g_e if include_kd else np.zeros_like(g_e)
        # damper stress is linear in the strain increment de:
        # tau = g_stiff (eps + de) + g_c [kappa (eps + de) + eta_k (eps' new) + hist + gain.w de]
        # with eps' new = a1 de - eps' old (Newmark velocity, in strain)
        hist = (op.phi * op.decay) @ kernel.weights
        gain = float(op.gain @ kernel.weights)
        eps_rate = (qd @ p.T) / thickness
        tau_const = (g_stiff * strain + g_c * (kernel.spring * strain + hist
                                               - kernel.dashpot * eps_rate))
        tau_slope = g_stiff + g_c * (kernel.spring + kernel.dashpot * a1 + gain)     # d tau / d de
        # modal equation for dq: (a0 M + a1 C + K + P^T (A tau_slope / h_VED) P) dq = rhs
        lhs = (a0 * m + a1 * c + k)[None] + np.einsum(
            'di,sd,dj->sij', p, area * tau_slope / thickness, p)
        # M qa_new + C qd_new + K q_new + P^T A tau_new = F_new (Eq 4), Newmark in dq
        rhs = (modal_force[:, i] - q @ k.T + qd @ c.T + (a0 * h * qd + qa) @ m.T
               - (area * tau_const) @ p)
        dq = np.linalg.solve(lhs, rhs[..., None])[..., 0]
        d_eps = (dq @ p.T) / thickness
        new_stress = tau_const + tau_slope * d_eps
        op.commit(d_eps)
        energy = energy + 0.5 * (stress + new_stress) * d_eps                        # Eq 3
        stress = new_stress
        strain = strain + d_eps
        qa_new = a0 * dq - a0 * h * qd - qa
        qd = a1 * dq - qd
        qa = qa_new
        q = q + dq
        disp_out[:, i] = q @ shapes
        acc_out[:, i] = qa @ shapes
        w_out[:, i] = energy
        g_out[:, i] = g_e
    return StateDependentHistory(t, speeds, disp_out, acc_out, w_out, g_out)


__all__ = ['FractionalModalSystem', 'KernelApproximation',
           'MaterialHistory', 'ReferenceHistory', 'StateDependentHistory',
           'approximate_steady_state_amplitude', 'build_fractional_system',
           'fft_reference',
           'fit_kernel', 'fractional_batch_peaks', 'fractional_bdf2_weights',
           'fractional_envelope', 'fractional_system', 'fractional_time_history',
           'grunwald_letnikov_history', 'loss_modulus_pa', 'material_history',
           'state_dependent_history', 'steady_state_amplitude']
