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
Modal equations of the retrofitted deck (paper Eq 4-7, linearised with Eq 8-10).

    M q'' + (C + s P^T C_eq P) q' + (K + P^T K_D P [+ P^T K_st P]) q = F(t)

M, C, K diagonal (Eq 5b), P the damper participation matrix (Eq 5c/5d), K_D = G_E A / h per
damper (Eq 5e), C_eq the equivalent dashpot of G_C A / h D^alpha (Eq 8), K_st its storage part
(dropped by the paper, optional here) and s a calibration scale (1 unless the user imposes a
total damping ratio).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Callable, Optional, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from .bridge import Bridge
from .dampers import (equivalent_storage_stiffness, equivalent_viscous_coefficient,
                      participation_matrix, VedRetrofit)

READINGS = ('consistent', 'printed')
Eigen = tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.complex128]]


@runtime_checkable
class ModalModel(Protocol):
    """
    What the exact solver (:mod:`.solver`) needs of a modal model of a deck.

    A linear system x' = A x + B F whose first ``n_modes`` states are the modal displacements
    q and the next ``n_modes`` the velocities q' of ``bridge``'s modes (more states may follow).
    :class:`ModalSystem` (Eq 7), :class:`.fractional.FractionalModalSystem` (Eq 4, 6 with
    the diffusive kernel) and :class:`.tmd.TmdModalSystem` (a tuned mass damper's two
    states after them) implement it; all share :func:`state_space_eigen`.
    :class:`.outputs.OutputView` reads another linear output of any of them.

    """

    @property
    def bridge(self) -> Bridge:
        """Return the deck."""

    @property
    def n_modes(self) -> int:
        """Return the number of modes N."""

    @property
    def first_circular_frequency_rad_per_s(self) -> float:
        """omega_1 of the model [rad/s]."""

    @property
    def first_frequency_hz(self) -> float:
        """omega_1 / (2 pi) [Hz]."""

    @property
    def total_damping_ratio(self) -> float:
        """xi_T of the first mode."""

    @property
    def added_damping_ratio(self) -> float:
        """Return the dampers' share of xi_T."""

    def state_matrices(self) -> tuple[NDArray, NDArray]:
        """Return A and B of x' = A x + B F."""

    def eigen(self) -> Eigen:
        """Eigenvalues lambda, right eigenvectors V and V^-1 B, cached."""


def state_space_eigen(state_matrices: Callable[[], tuple[NDArray, NDArray]],
                      cache: dict) -> Eigen:
    """
    Eigenvalues lambda, right eigenvectors V and V^-1 B of x' = A x + B F, kept in ``cache``.

    The diagonalisation behind the exact solution x(t) = V exp(Lambda t) V^-1 (x0 + ...).

    """
    if 'lam' not in cache:
        a, b = state_matrices()
        lam, vec = np.linalg.eig(a)
        cache['lam'] = lam.astype(complex)
        cache['vec'] = vec.astype(complex)
        cache['inv_b'] = np.linalg.solve(vec, b.astype(complex))
    return cache['lam'], cache['vec'], cache['inv_b']


@dataclass(frozen=True)
class Linearisation:
    """
    How the fractional damper term is replaced by a viscous one (Eq 8-10).

    Parameters
    ----------
    reading : str
        ``'consistent'`` (default): C_eq = (G_C A / h) sum(phi_1^2) Omega^(alpha - 1)
        sin(alpha pi / 2), the energy-equivalent dashpot of Eq 1 (Omega in rad/s).
        ``'printed'``: Eq 5e/9 as printed, c_D = G_C A / (h omega_b), then Eq 8; not
        dimensionally consistent, kept to show what the printed formula gives.
    include_damper_stiffness : bool
        Add P^T K_D P with k_D = G_E A / h (Eq 4, 6). The paper's Tables 4, 6-8 leave it out
        ("determined without taking into account the stiffness of dampers").
    include_fractional_storage : bool
        Add the storage part (G_C A / h) Omega^alpha cos(alpha pi / 2) that Eq 8 drops.
    excitation_frequency_rad_per_s : float, optional
        Omega of Eq 8; default the first circular frequency of the bare deck, omega_b.
    damping_scale : float
        Factor on the damper's equivalent dashpot (1 = as the reading gives).
    imposed_total_damping_ratio : float, optional
        The paper calibration: choose the scale so that the first mode's total damping ratio
        xi_b + xi_VED equals this (e.g. 0.0386 for bridge 1). Overrides ``damping_scale``.

    """

    reading: str = 'consistent'
    include_damper_stiffness: bool = True
    include_fractional_storage: bool = False
    excitation_frequency_rad_per_s: Optional[float] = None
    damping_scale: float = 1.0
    imposed_total_damping_ratio: Optional[float] = None

    def __post_init__(self) -> None:
        if self.reading not in READINGS:
            raise ValueError(f'reading must be one of {READINGS}, got {self.reading!r}')
        if not (math.isfinite(self.damping_scale) and self.damping_scale >= 0.0):
            raise ValueError(f'damping_scale must be >= 0, got {self.damping_scale!r}')
        omega = self.excitation_frequency_rad_per_s
        if omega is not None and not (math.isfinite(omega) and omega > 0.0):
            raise ValueError(f'excitation_frequency_rad_per_s must be positive, got {omega!r}')
        xi = self.imposed_total_damping_ratio
        if xi is not None and not (math.isfinite(xi) and 0.0 < xi < 1.0):
            raise ValueError(f'imposed_total_damping_ratio must be in (0, 1), got {xi!r}')


# The one rule for include_damper_stiffness: a scenario a user describes (Linearisation(),
# a scenario YAML) includes k_D, as Eq 4 does; the paper's presets (paper_scenario,
# paper_linearisation, the reproduction of its tables) leave it out, as its Tables 4, 6-8 do.
PAPER_TABLE_LINEARISATION = Linearisation(include_damper_stiffness=False)
PAPER_INCLUDES_DAMPER_STIFFNESS = PAPER_TABLE_LINEARISATION.include_damper_stiffness


@dataclass(frozen=True, eq=False)
class ModalSystem:
    """
    Linear modal model M q'' + C q' + K q = F of a deck (with or without VEDs): Eq 7.

    A :class:`ModalModel` with the state x = [q, q'].

    Attributes
    ----------
    bridge : Bridge
    n_modes : int
    mass_kg : ndarray (N,)
        Diagonal modal masses m L / 2 [kg].
    damping_n_s_per_m : ndarray (N, N)
    stiffness_n_per_m : ndarray (N, N)
    added_damping_ratio : float
        xi_VED of the first mode, C_eq,11 / (2 M omega_b) (Eq 10 with the reading's C_eq).
    damping_scale : float
        Scale actually applied to the damper dashpot.

    """

    bridge: Bridge
    n_modes: int
    mass_kg: NDArray[np.float64]
    damping_n_s_per_m: NDArray[np.float64]
    stiffness_n_per_m: NDArray[np.float64]
    added_damping_ratio: float = 0.0
    damping_scale: float = 1.0
    retrofit: Optional[VedRetrofit] = None
    linearisation: Optional[Linearisation] = None
    _eigen: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def total_damping_ratio(self) -> float:
        """xi_T = xi_b + xi_VED of the first mode (Eq 10)."""
        return self.bridge.damping_ratio + self.added_damping_ratio

    @property
    def first_circular_frequency_rad_per_s(self) -> float:
        """sqrt(K_11 / M_11) [rad/s], omega_b shifted by the damper stiffness if included."""
        return math.sqrt(self.stiffness_n_per_m[0, 0] / self.mass_kg[0])

    @property
    def first_frequency_hz(self) -> float:
        """First natural frequency of the modal model [Hz]."""
        return self.first_circular_frequency_rad_per_s / (2.0 * math.pi)

    def state_matrices(self) -> tuple[NDArray, NDArray]:
        """Return A (2N x 2N) and B (2N x N) of x' = A x + B F, x = [q, q']."""
        n = self.n_modes
        inv_m = np.diag(1.0 / self.mass_kg)
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -inv_m @ self.stiffness_n_per_m
        a[n:, n:] = -inv_m @ self.damping_n_s_per_m
        b = np.zeros((2 * n, n))
        b[n:, :] = inv_m
        return a, b

    def eigen(self) -> Eigen:
        """Eigenvalues lambda (2N,), right eigenvectors V and V^-1 B, cached."""
        return state_space_eigen(self.state_matrices, self._eigen)


def build_modal_system(bridge: Bridge, retrofit: Optional[VedRetrofit] = None,
                       linearisation: Optional[Linearisation] = None,
                       n_modes: int = 1) -> ModalSystem:
    """
    Assemble the linearised Eq 4 for a deck with (or without) VEDs.

    Parameters
    ----------
    bridge : Bridge
        The deck.
    retrofit : VedRetrofit, optional
        None for the bare deck.
    linearisation : Linearisation, optional
        Default ``Linearisation()`` (consistent reading, damper stiffness included).
    n_modes : int
        Number of bending modes N (mode shapes sin(i pi x / L)).

    """
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ValueError(f'n_modes must be a positive integer, got {n_modes!r}')
    lin = linearisation or Linearisation()
    modes = np.arange(1, n_modes + 1)
    omega = np.array([bridge.circular_frequency_rad_per_s(int(i)) for i in modes])
    mass = np.full(n_modes, bridge.modal_mass_kg)                     # Eq 5b
    stiffness = np.diag(omega**2 * mass)                               # Eq 5b
    damping = np.diag(2.0 * bridge.damping_ratio * omega * mass)       # Eq 5b: xi_i omega_i m L
    if retrofit is None:
        return ModalSystem(bridge, n_modes, mass, damping, stiffness, linearisation=lin)

    p = participation_matrix(retrofit, bridge.span_m, n_modes)        # Eq 5c
    ptp = p.T @ p
    big_omega = lin.excitation_frequency_rad_per_s or bridge.circular_frequency_rad_per_s(1)
    alpha = retrofit.material.fractional_order
    c_frac = retrofit.fractional_coefficient_per_damper
    if lin.reading == 'printed':
        c_frac = c_frac / bridge.circular_frequency_rad_per_s(1)       # Eq 5e as printed
    c_eq = equivalent_viscous_coefficient(c_frac, alpha, big_omega)   # Eq 8
    # Eq 9: C = c sum_i phi_1(x_i, theta_i)^2 = c (P^T P)_11; Eq 10: xi_VED = C_eq / (2 M omega_b)
    unit_added = c_eq * ptp[0, 0] / (2.0 * mass[0] * omega[0])
    scale = lin.damping_scale
    if lin.imposed_total_damping_ratio is not None:
        needed = lin.imposed_total_damping_ratio - bridge.damping_ratio
        if needed < 0.0:
            raise ValueError(
                f'imposed_total_damping_ratio {lin.imposed_total_damping_ratio} is below the '
                f'structural damping ratio {bridge.damping_ratio}')
        scale = needed / unit_added
    damping = damping + scale * c_eq * ptp                             # Eq 4: P^T C_D P
    if lin.include_damper_stiffness:
        stiffness = stiffness + retrofit.stiffness_per_damper_n_per_m * ptp   # Eq 4/6: P^T K_D P
    if lin.include_fractional_storage:
        stiffness = stiffness + equivalent_storage_stiffness(
            retrofit.fractional_coefficient_per_damper, alpha, big_omega) * ptp
    return ModalSystem(bridge, n_modes, mass, damping, stiffness,
                       added_damping_ratio=scale * unit_added, damping_scale=scale,
                       retrofit=retrofit, linearisation=lin)


def calibration_scale(bridge: Bridge, retrofit: VedRetrofit, total_damping_ratio: float,
                      linearisation: Optional[Linearisation] = None) -> float:
    """
    Scale on the damper dashpot that gives the first mode ``total_damping_ratio``.

    Applied to other layouts (other A, N_d) this carries the paper's reported xi_T over to its
    Tables 7 and 8 ("paper calibration").

    """
    lin = linearisation or Linearisation()
    reference = build_modal_system(
        bridge, retrofit, Linearisation(lin.reading, lin.include_damper_stiffness,
                                        lin.include_fractional_storage,
                                        lin.excitation_frequency_rad_per_s, 1.0, None))
    return (total_damping_ratio - bridge.damping_ratio) / reference.added_damping_ratio
