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
Viscoelastic dampers (VEDs): material law, geometry and the equivalent viscous linearisation.

Every equation of the paper about the dampers lives here: Eq 1-3 (fractional material law),
Eq 5c/5d (damper elongation per modal coordinate), Eq 5e (damper stiffness and coefficient),
Eq 8-11 (equivalent viscous damper and damping ratio).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

# The paper's design space for the mounts (Section 2.3): x in [0, 2.5] m, theta in [pi/4, pi/2].
INCLINATION_MIN_RAD = math.pi / 4.0
INCLINATION_MAX_RAD = math.pi / 2.0


@dataclass(frozen=True)
class VedMaterial:
    """
    Fractional-derivative viscoelastic material, Eq 1: tau = G_E eps + G_C D^alpha[eps].

    Parameters
    ----------
    storage_modulus_pa : float
        G_E [Pa].
    loss_factor : float
        eta [-]; G_C = eta G_E (Eq 3).
    fractional_order : float
        alpha, strictly between 0 and 1.
    loss_modulus_pa : float, optional
        G_C [Pa] given directly (the paper states 2.444 MPa where eta G_E gives 2.453 and
        2.561 MPa); when omitted, G_C = eta G_E. Its unit is Pa s^alpha.

    """

    storage_modulus_pa: float
    loss_factor: float
    fractional_order: float
    loss_modulus_pa: Optional[float] = None

    def __post_init__(self) -> None:
        _positive('storage_modulus_pa', self.storage_modulus_pa)
        _positive('loss_factor', self.loss_factor)
        alpha = self.fractional_order
        if not (_is_number(alpha) and 0.0 < alpha < 1.0):
            raise ValueError(f'fractional_order (alpha) must be in (0, 1), got {alpha!r}')
        if self.loss_modulus_pa is not None:
            _positive('loss_modulus_pa', self.loss_modulus_pa)

    @property
    def loss_modulus(self) -> float:
        """G_C [Pa s^alpha]: the given value, else eta G_E (Eq 3)."""
        if self.loss_modulus_pa is not None:
            return self.loss_modulus_pa
        return self.loss_factor * self.storage_modulus_pa

    def complex_modulus_pa(self, circular_frequency_rad_per_s: float) -> complex:
        """G*(omega) = G_E + G_C (i omega)^alpha [Pa], the harmonic form of Eq 1."""
        return self.storage_modulus_pa + self.loss_modulus * (
            1j * circular_frequency_rad_per_s) ** self.fractional_order


@dataclass(frozen=True)
class Eq3Coefficients:
    """
    Coefficients of the temperature and energy law of Eq 3.

    G_E = A0 {1 + mu exp(-beta [W + nu (T - T0)])}, G_C = eta G_E, where W = integral of
    tau d(eps) is the dissipated energy per unit volume [J/m^3]. The paper takes them from its
    Ref [16]/[17] without printing them, so there are no defaults: give values you can cite.

    Parameters
    ----------
    a0_pa : float
        A0 [Pa].
    mu : float
        mu [-].
    beta_m3_per_j : float
        beta [m^3/J].
    nu_j_per_m3_k : float
        nu [J/(m^3 K)].
    reference_temperature_c : float
        T0 [deg C].

    """

    a0_pa: float
    mu: float
    beta_m3_per_j: float
    nu_j_per_m3_k: float
    reference_temperature_c: float

    def __post_init__(self) -> None:
        _positive('a0_pa', self.a0_pa)
        for name in ('mu', 'beta_m3_per_j', 'nu_j_per_m3_k', 'reference_temperature_c'):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value)):
                raise ValueError(f'{name} must be a finite number, got {value!r}')

    def storage_modulus_pa(self, dissipated_energy_j_per_m3: ArrayLike,
                           temperature_c: ArrayLike) -> NDArray[np.float64] | float:
        """G_E(W, T) [Pa] (Eq 3), elementwise for arrays of W [J/m^3] and T [deg C]."""
        exponent = -self.beta_m3_per_j * (
            np.asarray(dissipated_energy_j_per_m3, dtype=float)
            + self.nu_j_per_m3_k * (np.asarray(temperature_c, dtype=float)
                                    - self.reference_temperature_c))
        modulus = self.a0_pa * (1.0 + self.mu * np.exp(exponent))            # Eq 3
        return float(modulus) if modulus.ndim == 0 else modulus

    def material(self, loss_factor: float, fractional_order: float,
                 dissipated_energy_j_per_m3: float = 0.0,
                 temperature_c: Optional[float] = None) -> VedMaterial:
        """Return the material at a state (W, T), with G_C = eta G_E (Eq 3)."""
        temperature = self.reference_temperature_c if temperature_c is None else temperature_c
        return VedMaterial(self.storage_modulus_pa(dissipated_energy_j_per_m3, temperature),
                           loss_factor, fractional_order)


@dataclass(frozen=True)
class DamperMount:
    """Where one damper is fixed to the deck soffit: position x [m] and inclination [rad]."""

    position_m: float
    inclination_rad: float


@dataclass(frozen=True)
class VedRetrofit:
    """
    A set of identical VEDs between the abutments and the deck soffit.

    Parameters
    ----------
    material : VedMaterial
        The viscoelastic material.
    shear_area_m2 : float
        Shear area A of one damper [m^2].
    shear_thickness_m : float
        Shear thickness h_VED [m].
    eccentricity_m : float
        Distance e between the neutral axis and the fixing point on the soffit [m].
    mounts : tuple of DamperMount
        One entry a damper: position from the left support [m], inclination from the
        horizontal [rad].

    """

    material: VedMaterial
    shear_area_m2: float
    shear_thickness_m: float
    eccentricity_m: float
    mounts: tuple[DamperMount, ...]

    def __post_init__(self) -> None:
        _positive('shear_area_m2', self.shear_area_m2)
        _positive('shear_thickness_m', self.shear_thickness_m)
        object.__setattr__(self, 'mounts', check_mounting(self.eccentricity_m, self.mounts,
                                                          'a retrofit needs at least one '
                                                          'damper mount'))

    @property
    def n_dampers(self) -> int:
        """N_d, the number of dampers."""
        return len(self.mounts)

    @property
    def stiffness_per_damper_n_per_m(self) -> float:
        """k_D = G_E A / h_VED [N/m] (Eq 5e)."""
        return self.material.storage_modulus_pa * self.shear_area_m2 / self.shear_thickness_m

    @property
    def fractional_coefficient_per_damper(self) -> float:
        """G_C A / h_VED [N s^alpha / m]: damper force = k_D x + this * D^alpha[x] (Eq 1, 5e)."""
        return self.material.loss_modulus * self.shear_area_m2 / self.shear_thickness_m


def symmetric_retrofit(
        material: VedMaterial, n_dampers: int, position_m: float, inclination_rad: float,
        shear_area_m2: float, shear_thickness_m: float, eccentricity_m: float,
        span_m: float) -> VedRetrofit:
    """
    N_d dampers in the paper's symmetric layout: N_d / 2 at x, N_d / 2 mirrored at L - x.

    The mirrored dampers lean the other way (inclination pi - theta), so by Eq 5d they have the
    same phi_1. N_d must be a positive multiple of 4 (symmetric about mid-span and about the
    track axis, Section 3.2), x in [0, L/2], theta in [pi/4, pi/2].

    """
    if isinstance(n_dampers, bool) or not isinstance(n_dampers, (int, np.integer)) or \
            n_dampers <= 0 or n_dampers % 4:
        raise ValueError(f'n_dampers must be a positive multiple of 4, got {n_dampers!r}')
    if not (_is_number(position_m) and 0.0 <= position_m <= 0.5 * span_m):
        raise ValueError(f'position_m must be in [0, L/2 = {0.5 * span_m}] m, got {position_m!r}')
    check_inclination(inclination_rad)
    half = int(n_dampers) // 2
    mounts = ([DamperMount(float(position_m), float(inclination_rad))] * half
              + [DamperMount(float(span_m - position_m), float(math.pi - inclination_rad))] * half)
    return VedRetrofit(material, shear_area_m2, shear_thickness_m, eccentricity_m, tuple(mounts))


def check_mounting(eccentricity_m: float, mounts, no_mount: str) -> tuple[DamperMount, ...]:
    """
    Check the fixing of dampers between abutment and soffit; return the mounts as a tuple.

    Parameters
    ----------
    eccentricity_m : float
        e between the neutral axis and the fixing point on the soffit [m] (Eq 5d), >= 0.
    mounts : sequence of DamperMount
        At least one.
    no_mount : str
        The message when there is no mount.

    """
    if not (_is_number(eccentricity_m) and math.isfinite(eccentricity_m)
            and eccentricity_m >= 0.0):
        raise ValueError(f'eccentricity_m must be >= 0, got {eccentricity_m!r}')
    if not mounts:
        raise ValueError(no_mount)
    return tuple(mounts)


def check_inclination(inclination_rad: float) -> None:
    """Raise ValueError unless pi/4 <= theta <= pi/2 (Section 2.3)."""
    if not (_is_number(inclination_rad)
            and INCLINATION_MIN_RAD - 1e-12 <= inclination_rad <= INCLINATION_MAX_RAD + 1e-12):
        raise ValueError(
            f'inclination_rad must be in [pi/4, pi/2] = [{INCLINATION_MIN_RAD:.4f}, '
            f'{INCLINATION_MAX_RAD:.4f}] rad, got {inclination_rad!r}')


def modal_participation(mode: int, position_m: float, inclination_rad: float,
                        eccentricity_m: float, span_m: float) -> float:
    """
    Elongation of a damper per unit modal coordinate q_i.

    Notes
    -----
    Eq 5d: phi_i(x, theta) = (i pi e / L) cos(theta) cos(i pi x / L)
    + sin(theta) sin(i pi x / L): the axial (rotation times eccentricity) plus the vertical part.

    """
    k = mode * math.pi / span_m
    return (k * eccentricity_m * math.cos(inclination_rad) * math.cos(k * position_m)
            + math.sin(inclination_rad) * math.sin(k * position_m))  # Eq 5d


def participation_matrix(retrofit: VedRetrofit, span_m: float, n_modes: int) -> NDArray:
    """P, the N_d x N matrix of Eq 5c: P[j, i] = phi_{i+1}(x_j, theta_j)."""
    return np.array([[modal_participation(i, m.position_m, m.inclination_rad,
                                          retrofit.eccentricity_m, span_m)
                      for i in range(1, n_modes + 1)] for m in retrofit.mounts])  # Eq 5c


def equivalent_viscous_coefficient(fractional_coefficient: float, fractional_order: float,
                                   circular_frequency_rad_per_s: float) -> float:
    """
    Energy-equivalent dashpot of c D^alpha at the frequency Omega [N s/m].

    Notes
    -----
    Eq 8: C_eq = (C / 2) Omega^(alpha - 1) sin((1 - alpha) pi) / sin((1 - alpha) pi / 2)
    = C Omega^(alpha - 1) sin(alpha pi / 2). Over one cycle of x = X sin(Omega t) the
    fractional term dissipates pi c Omega^alpha sin(alpha pi / 2) X^2, the dashpot
    pi C_eq Omega X^2.

    """
    alpha = fractional_order
    return (fractional_coefficient * circular_frequency_rad_per_s ** (alpha - 1.0)
            * math.sin(alpha * math.pi / 2.0))  # Eq 8


def equivalent_storage_stiffness(fractional_coefficient: float, fractional_order: float,
                                 circular_frequency_rad_per_s: float) -> float:
    """
    Storage part of c D^alpha at Omega, c Omega^alpha cos(alpha pi / 2) [N/m].

    Eq 8 drops it: c (i Omega)^alpha = c Omega^alpha [cos(alpha pi / 2) + i sin(alpha pi / 2)];
    the imaginary part is the dashpot of Eq 8, the real part a spring.

    """
    alpha = fractional_order
    return (fractional_coefficient * circular_frequency_rad_per_s ** alpha
            * math.cos(alpha * math.pi / 2.0))


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)


def _positive(name: str, value: object) -> None:
    if not (_is_number(value) and math.isfinite(value) and value > 0.0):  # type: ignore[arg-type]
        raise ValueError(f'{name} must be positive and finite, got {value!r}')


# EXAMPLE ONLY, NOT A PUBLISHED MATERIAL (the paper takes its Eq 3 coefficients from Refs
# [16]/[17] without printing them; docs/FRACTIONAL.md "20 C vs 40 C"): A0 (1 + mu) = 2.152 MPa
# at T0 = 20 C and W = 0 (the paper's G_E), nu = 1.65e6 J/(m^3 K) (rho c_p of a polymer,
# 1100 kg/m^3 x 1500 J/(kg K), so that nu (T - T0) reads as heat), beta nu = 0.05 /K (G_E
# about halves from 20 to 40 C, the order reported for acrylic VE dampers). Never a default:
# callers pass it by this name, which says what it is.
EXAMPLE_EQ3_NOT_PUBLISHED = Eq3Coefficients(
    a0_pa=0.5e6, mu=2.152 / 0.5 - 1.0, beta_m3_per_j=0.05 / 1.65e6, nu_j_per_m3_k=1.65e6,
    reference_temperature_c=20.0)
