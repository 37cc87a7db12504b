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
The Eq 3 state-dependent fractional damper.

G_E and G_C following the dissipated energy and the temperature, time-stepped with the diffusive
representation of :mod:`.fractional` per damper.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .dampers import Eq3Coefficients, participation_matrix, VedMaterial
from .fractional import fit_kernel, FractionalModalSystem, KernelApproximation, modal_forces
from .modal import build_modal_system
from .solver import free_vibration_duration_s, mode_shapes_at
from .trains import Train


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
        """Maximum |acceleration| per speed on the step grid [m/s^2]."""
        return np.abs(self.acceleration_m_per_s2).max(axis=1)

    @property
    def peak_displacement_m(self) -> NDArray[np.float64]:
        """Maximum |displacement| per speed on the step grid [m]."""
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
        The axle offsets and loads of the passage.
    speeds_m_per_s : array_like (S,)
        The speeds run side by side (vectorised).
    step_s : float, optional
        Default 1/100 of the first period.
    duration_s : float, optional
        Default the passage of the slowest speed plus the free vibration.
    initial_energy_j_per_m3 : float
        W at the first axle (energy dissipated by earlier trains).
    output_position_m : float, optional
        Where the response is read [m]; default mid-span L / 2.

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
    modal_force = np.stack([modal_forces(system, train, v, t) for v in speeds])   # (S, n, N)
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


__all__ = ['MaterialHistory', 'StateDependentHistory', 'loss_modulus_pa', 'material_history',
           'state_dependent_history']
