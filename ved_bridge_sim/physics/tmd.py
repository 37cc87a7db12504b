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
A tuned mass damper (TMD) on the deck, coupled to its modes: an exact linear modal model.

A mass m_t at the station x_t hangs from the deck on a spring k_t and a dashpot c_t. With
u its absolute displacement (positive downwards, as the deck's), w_t = phi^T q the deck's at
x_t (phi_i = sin(i pi x_t / L), the Phi_i of Eq 5f) and z = u - w_t the stroke:

    M q'' + C q' + K q - phi (k_t z + c_t z') = F(t)        (Eq 7 of the host + the TMD)
    m_t u'' + k_t z + c_t z' = 0

M, C, K are the host's (the bare deck, or the deck with its linearised VEDs, Eq 4). The state
x = [q, q', u, u'] keeps the ModalModel layout (the mid-span output reads q only), so the exact
solver (:mod:`.solver`), the sweeps and the streaming engine run on it unchanged. The TMD's
weight is a static load and is left out, as the deck's own weight is.

Tuning. f = omega_t / omega_1 (omega_t = sqrt(k_t / m_t), omega_1 the host's first circular
frequency) and zeta_t = c_t / (2 m_t omega_t). Den Hartog's optimum for a harmonic force on an
undamped primary (Den Hartog, Mechanical Vibrations, 4th ed., 1956, ch. 3, the damped absorber):

    f_opt = 1 / (1 + mu),   zeta_opt = sqrt(3 mu / (8 (1 + mu)^3)),

with mu the mass ratio to the primary's effective mass at the station: mode 1 seen at x_t is a
mass M_1 / phi_1(x_t)^2, so mu_eff = m_t phi_1(x_t)^2 / M_1 (= m_t / M_1 at mid-span). Then
the fixed points of the frequency response are at sqrt(1 + 2 / mu) times the static response.
:func:`optimised_tmd_tuning` instead minimises the worst HSLM-A peak acceleration over (f,
zeta_t), starting from Den Hartog.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize

from .bridge import Bridge
from .modal import Eigen, ModalModel, ModalSystem, state_space_eigen
from .outputs import output_history, output_peak, OutputPeak, state_row
from .solver import mode_shapes_at
from .trains import Train

TUNINGS = ('den_hartog', 'given')
MASS_RATIO_MAX = 0.5
FREQUENCY_RATIO_MAX = 10.0


def den_hartog_tuning(mass_ratio: float) -> tuple[float, float]:
    """
    Den Hartog's optimal frequency ratio and damping ratio of a TMD.

    Parameters
    ----------
    mass_ratio : float
        mu = m_t / M, to the primary's (effective) mass, in (0, 0.5].

    Returns
    -------
    (frequency_ratio, damping_ratio) : (float, float)

    Notes
    -----
    f_opt = 1 / (1 + mu), zeta_opt = sqrt(3 mu / (8 (1 + mu)^3)) for a harmonic force on an
    undamped primary (Den Hartog 1956, ch. 3).

    """
    mu = mass_ratio
    if not (_is_number(mu) and 0.0 < mu <= MASS_RATIO_MAX):
        raise ValueError(f'mass_ratio must be in (0, {MASS_RATIO_MAX}], got {mu!r}')
    return 1.0 / (1.0 + mu), math.sqrt(3.0 * mu / (8.0 * (1.0 + mu) ** 3))   # Den Hartog 1956


@dataclass(frozen=True)
class TunedMassDamper:
    """
    One TMD: its mass, where it hangs and how it is tuned.

    Parameters
    ----------
    station_m : float
        x_t from the left support [m], strictly inside the span (checked when built).
    mass_ratio : float, optional
        m_t / M_1 with M_1 = m L / 2 the first modal mass (Eq 5b), in (0, 0.5]. Give this or
        ``mass_kg``.
    mass_kg : float, optional
        m_t [kg].
    tuning : str
        ``'den_hartog'`` (default): f and zeta_t from :func:`den_hartog_tuning` of the
        effective mass ratio m_t phi_1(x_t)^2 / M_1; ``'given'``: ``frequency_ratio`` and
        ``damping_ratio`` as given (e.g. from :func:`optimised_tmd_tuning`).
    frequency_ratio : float, optional
        f = omega_t / omega_1 of the host model, in (0, 10].
    damping_ratio : float, optional
        zeta_t = c_t / (2 m_t omega_t), in [0, 1).

    """

    station_m: float
    mass_ratio: Optional[float] = None
    mass_kg: Optional[float] = None
    tuning: str = 'den_hartog'
    frequency_ratio: Optional[float] = None
    damping_ratio: Optional[float] = None

    def __post_init__(self) -> None:
        if not (_is_number(self.station_m) and math.isfinite(self.station_m)
                and self.station_m > 0.0):
            raise ValueError(f'station_m must be positive (inside the span), '
                             f'got {self.station_m!r}')
        if (self.mass_ratio is None) == (self.mass_kg is None):
            raise ValueError(f'give one of mass_ratio and mass_kg, got mass_ratio='
                             f'{self.mass_ratio!r}, mass_kg={self.mass_kg!r}')
        if self.mass_ratio is not None and not (
                _is_number(self.mass_ratio) and 0.0 < self.mass_ratio <= MASS_RATIO_MAX):
            raise ValueError(f'mass_ratio must be in (0, {MASS_RATIO_MAX}], '
                             f'got {self.mass_ratio!r}')
        if self.mass_kg is not None and not (
                _is_number(self.mass_kg) and math.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise ValueError(f'mass_kg must be positive and finite, got {self.mass_kg!r}')
        if self.tuning not in TUNINGS:
            raise ValueError(f'tuning must be one of {TUNINGS}, got {self.tuning!r}')
        given = (self.frequency_ratio is not None, self.damping_ratio is not None)
        if self.tuning == 'den_hartog' and any(given):
            raise ValueError('tuning den_hartog computes frequency_ratio and damping_ratio: '
                             'give neither, or tuning given with both')
        if self.tuning == 'given':
            if not all(given):
                raise ValueError(f'tuning given needs frequency_ratio and damping_ratio, got '
                                 f'{self.frequency_ratio!r}, {self.damping_ratio!r}')
            f = self.frequency_ratio
            if not (_is_number(f) and 0.0 < f <= FREQUENCY_RATIO_MAX):
                raise ValueError(f'frequency_ratio must be in (0, {FREQUENCY_RATIO_MAX}], '
                                 f'got {f!r}')
            z = self.damping_ratio
            if not (_is_number(z) and 0.0 <= z < 1.0):
                raise ValueError(f'damping_ratio must be in [0, 1), got {z!r}')

    def tmd_mass_kg(self, bridge: Bridge) -> float:
        """m_t [kg] on ``bridge`` (mass_ratio x m L / 2, or mass_kg)."""
        if self.mass_kg is not None:
            return float(self.mass_kg)
        return float(self.mass_ratio) * bridge.modal_mass_kg

    def effective_mass_ratio(self, bridge: Bridge) -> float:
        """mu_eff = m_t phi_1(x_t)^2 / M_1: the mass ratio mode 1 sees at the station."""
        check_station(self.station_m, bridge.span_m)
        phi = math.sin(math.pi * self.station_m / bridge.span_m)
        return self.tmd_mass_kg(bridge) * phi * phi / bridge.modal_mass_kg

    def ratios(self, bridge: Bridge) -> tuple[float, float]:
        """(f, zeta_t): the given ones, or Den Hartog's for :meth:`effective_mass_ratio`."""
        if self.tuning == 'given':
            return float(self.frequency_ratio), float(self.damping_ratio)
        return den_hartog_tuning(self.effective_mass_ratio(bridge))

    def with_tuning(self, frequency_ratio: float, damping_ratio: float) -> 'TunedMassDamper':
        """Return the same TMD with a given tuning."""
        return replace(self, tuning='given', frequency_ratio=float(frequency_ratio),
                       damping_ratio=float(damping_ratio))


def check_station(station_m: float, span_m: float) -> None:
    """Raise ValueError unless 0 < x_t < L (at a support a TMD moves nothing)."""
    if not (_is_number(station_m) and 0.0 < station_m < span_m):
        raise ValueError(f'station_m must be inside the span (0, {span_m:g}) m, '
                         f'got {station_m!r}')


@dataclass(frozen=True, eq=False)
class TmdModalSystem:
    """
    The host deck's modes coupled to one TMD: a :class:`.modal.ModalModel`.

    State x = [q (N), q' (N), u, u'] (u the TMD's absolute displacement, positive
    downwards); the mid-span output reads q only.

    Attributes
    ----------
    host : ModalSystem
        The deck (with its VEDs or fluid dampers, if any): M, C, K (Eq 4, 7).
    tmd : TunedMassDamper
    tmd_mass_kg : float
        m_t [kg].
    tmd_stiffness_n_per_m : float
        k_t = m_t (f omega_1)^2 [N/m].
    tmd_damping_n_s_per_m : float
        c_t = 2 zeta_t m_t f omega_1 [N s/m].
    station_shapes : ndarray (N,)
        phi_i = sin(i pi x_t / L).

    """

    host: ModalSystem
    tmd: TunedMassDamper
    tmd_mass_kg: float
    tmd_stiffness_n_per_m: float
    tmd_damping_n_s_per_m: float
    station_shapes: NDArray[np.float64]
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def bridge(self) -> Bridge:
        """Return the deck."""
        return self.host.bridge

    @property
    def n_modes(self) -> int:
        """Return the number of deck modes N."""
        return self.host.n_modes

    @property
    def n_states(self) -> int:
        """2 N + 2."""
        return 2 * self.n_modes + 2

    @property
    def first_circular_frequency_rad_per_s(self) -> float:
        """Return the host's omega_1 [rad/s] (the TMD's tuning; resonance speeds from it)."""
        return self.host.first_circular_frequency_rad_per_s

    @property
    def first_frequency_hz(self) -> float:
        """Return the host's first frequency [Hz]."""
        return self.host.first_frequency_hz

    @property
    def frequency_ratio(self) -> float:
        """Frequency ratio f = omega_t / omega_1."""
        return math.sqrt(self.tmd_stiffness_n_per_m / self.tmd_mass_kg) / \
            self.first_circular_frequency_rad_per_s

    @property
    def tmd_damping_ratio(self) -> float:
        """zeta_t = c_t / (2 sqrt(k_t m_t))."""
        return self.tmd_damping_n_s_per_m / (
            2.0 * math.sqrt(self.tmd_stiffness_n_per_m * self.tmd_mass_kg))

    @property
    def coupled_damping_ratios(self) -> tuple[float, float]:
        """
        Damping ratios -Re(lambda) / |lambda| of the two coupled modes nearest omega_1.

        The host's first mode and the TMD split into two modes; the lighter damped of the two
        governs the resonant build-up.

        """
        lam = self.eigen()[0]
        upper = lam[lam.imag > 0.0]
        if upper.size < 2:
            return (math.nan, math.nan)
        near = upper[np.argsort(np.abs(np.abs(upper)
                                       - self.first_circular_frequency_rad_per_s))[:2]]
        ratios = sorted(float(-z.real / abs(z)) for z in near)
        return ratios[0], ratios[1]

    @property
    def total_damping_ratio(self) -> float:
        """Return the smaller :attr:`coupled_damping_ratios` (the first mode's xi_T, coupled)."""
        return self.coupled_damping_ratios[0]

    @property
    def added_damping_ratio(self) -> float:
        """:attr:`total_damping_ratio` less the structural damping ratio of the deck."""
        return self.total_damping_ratio - self.bridge.damping_ratio

    def state_matrices(self) -> tuple[NDArray, NDArray]:
        """Return A (2N+2 square) and B (2N+2 x N) of x' = A x + B F, x = [q, q', u, u']."""
        n = self.n_modes
        phi = self.station_shapes
        k, c, m = self.tmd_stiffness_n_per_m, self.tmd_damping_n_s_per_m, self.tmd_mass_kg
        inv_m = np.diag(1.0 / self.host.mass_kg)
        a = np.zeros((2 * n + 2, 2 * n + 2))
        a[:n, n:2 * n] = np.eye(n)
        # M q'' = F - C q' - K q + phi (k (u - phi q) + c (u' - phi q'))
        a[n:2 * n, :n] = -inv_m @ (self.host.stiffness_n_per_m + k * np.outer(phi, phi))
        a[n:2 * n, n:2 * n] = -inv_m @ (self.host.damping_n_s_per_m + c * np.outer(phi, phi))
        a[n:2 * n, 2 * n] = inv_m @ phi * k
        a[n:2 * n, 2 * n + 1] = inv_m @ phi * c
        # m_t u'' = -k (u - phi q) - c (u' - phi q')
        a[2 * n, 2 * n + 1] = 1.0
        a[2 * n + 1, :n] = k * phi / m
        a[2 * n + 1, n:2 * n] = c * phi / m
        a[2 * n + 1, 2 * n] = -k / m
        a[2 * n + 1, 2 * n + 1] = -c / m
        b = np.zeros((2 * n + 2, n))
        b[n:2 * n, :] = inv_m
        return a, b

    def eigen(self) -> Eigen:
        """Eigenvalues, right eigenvectors V and V^-1 B of the coupled system, cached."""
        return state_space_eigen(self.state_matrices, self._cache)

    def stroke_row(self) -> NDArray[np.float64]:
        """Return c with c^T x = z = u - phi^T q, the TMD's stroke [m]."""
        n = self.n_modes
        return state_row(n, self.n_states, displacement=-self.station_shapes,
                         extra={2 * n: 1.0})

    def force_row(self) -> NDArray[np.float64]:
        """Return c with c^T x = k_t z + c_t z', the force between TMD and deck [N]."""
        n = self.n_modes
        k, c = self.tmd_stiffness_n_per_m, self.tmd_damping_n_s_per_m
        return state_row(n, self.n_states, displacement=-k * self.station_shapes,
                         velocity=-c * self.station_shapes,
                         extra={2 * n: k, 2 * n + 1: c})


def build_tmd_system(host: ModalSystem, tmd: TunedMassDamper) -> TmdModalSystem:
    """
    Couple ``tmd`` to the modes of ``host`` (the deck, with VEDs or fluid dampers or not).

    The TMD is tuned to the host's omega_1 (:meth:`TunedMassDamper.ratios`).

    """
    if not isinstance(host, ModalSystem):
        raise ValueError(f'a TMD couples to the linear modal model (ModalSystem), got '
                         f'{type(host).__name__}')
    bridge = host.bridge
    check_station(tmd.station_m, bridge.span_m)
    mass = tmd.tmd_mass_kg(bridge)
    f, zeta = tmd.ratios(bridge)
    omega_t = f * host.first_circular_frequency_rad_per_s
    return TmdModalSystem(host, tmd, mass, mass * omega_t * omega_t, 2.0 * zeta * mass * omega_t,
                          mode_shapes_at(host.n_modes, tmd.station_m, bridge.span_m))


def midspan_receptance_m_per_n(system: ModalModel, circular_frequencies_rad_per_s: ArrayLike,
                               mode: int = 1) -> NDArray[np.complex128]:
    """
    Mid-span displacement per unit harmonic modal force on ``mode``, H(i Omega) [m/N].

    H = h (i Omega I - A)^-1 B e_mode with h the mid-span row (sin(i pi / 2) on q).

    """
    a, b = system.state_matrices()
    n = system.n_modes
    if not 1 <= mode <= n:
        raise ValueError(f'mode must be in 1..{n}, got {mode!r}')
    h = np.zeros(a.shape[0])
    h[:n] = mode_shapes_at(n, 0.5 * system.bridge.span_m, system.bridge.span_m)
    omegas = np.atleast_1d(np.asarray(circular_frequencies_rad_per_s, dtype=float))
    eye = np.eye(a.shape[0])
    return np.array([h @ np.linalg.solve(1j * w * eye - a, b[:, mode - 1]) for w in omegas])


def tmd_peaks(system: TmdModalSystem, train: Train, speed_m_per_s: float,
              backend: Optional[str] = None) -> tuple[OutputPeak, OutputPeak]:
    """Exact peak stroke [m] and peak force [N] of the TMD over one passage."""
    return (output_peak(system, system.stroke_row(), train, speed_m_per_s, backend),
            output_peak(system, system.force_row(), train, speed_m_per_s, backend))


@dataclass(frozen=True, eq=False)
class TmdHistory:
    """The TMD over one passage, exact: stroke z [m], its rate z' [m/s], force k z + c z' [N]."""

    time_s: NDArray[np.float64]
    stroke_m: NDArray[np.float64]
    stroke_rate_m_per_s: NDArray[np.float64]
    force_n: NDArray[np.float64]


def tmd_time_history(system: TmdModalSystem, train: Train, speed_m_per_s: float,
                     times_s: Optional[ArrayLike] = None,
                     sample_rate_hz: float = 1000.0) -> TmdHistory:
    """
    Compute the TMD's stroke, stroke rate and force at the instants.

    Arguments as :func:`.solver.time_history`.
    """
    t, stroke, rate = output_history(system, system.stroke_row(), train, speed_m_per_s,
                                     times_s, sample_rate_hz)
    return TmdHistory(t, stroke, rate, system.tmd_stiffness_n_per_m * stroke
                      + system.tmd_damping_n_s_per_m * rate)


@dataclass(frozen=True)
class TuningOptimum:
    """
    The tuning :func:`optimised_tmd_tuning` found, beside Den Hartog's.

    Accelerations are the worst HSLM-A peak over the speeds searched [m/s^2].

    """

    frequency_ratio: float
    damping_ratio: float
    worst_peak_acceleration_m_per_s2: float
    den_hartog_frequency_ratio: float
    den_hartog_damping_ratio: float
    den_hartog_worst_peak_acceleration_m_per_s2: float
    evaluations: int

    def tmd(self, template: TunedMassDamper) -> TunedMassDamper:
        """``template`` with the optimised tuning."""
        return template.with_tuning(self.frequency_ratio, self.damping_ratio)


def optimised_tmd_tuning(host: ModalSystem, tmd: TunedMassDamper,
                         trains: Optional[Sequence[Train]] = None,
                         speeds_kmh: Optional[ArrayLike] = None,
                         frequency_bounds: tuple[float, float] = (0.8, 1.1),
                         damping_bounds: tuple[float, float] = (0.01, 0.3),
                         max_evaluations: int = 80) -> TuningOptimum:
    """
    Find the (f, zeta_t) minimising the worst peak deck acceleration over trains x speeds.

    Nelder-Mead (bounded, scipy.optimize.minimize) from Den Hartog's tuning; the objective
    is the maximum of the exact peaks of :func:`.solver.batch_peaks` over the grid (not
    smooth, hence a simplex). The result is kept only if it beats Den Hartog's.

    Parameters
    ----------
    host : ModalSystem
        The deck the TMD is added to.
    tmd : TunedMassDamper
        Its mass and station (its tuning is replaced).
    trains : sequence of Train, optional
        Default all HSLM-A.
    speeds_kmh : array_like, optional
        Default 100..420 km/h at 2 km/h.
    frequency_bounds, damping_bounds : (float, float)
        Box of (f, zeta_t) searched.
    max_evaluations : int
        Envelopes computed at most.

    """
    from .sweep import default_speeds_kmh
    from .solver import batch_peaks
    from .trains import hslm_a_trains
    from .units import KMH_PER_M_PER_S

    train_list = list(trains) if trains is not None else hslm_a_trains()
    speeds = (default_speeds_kmh(100.0, 420.0, 2.0) if speeds_kmh is None
              else np.atleast_1d(np.asarray(speeds_kmh, dtype=float))) / KMH_PER_M_PER_S
    f0, z0 = den_hartog_tuning(tmd.effective_mass_ratio(host.bridge))
    count = 0

    def worst(point: NDArray) -> float:
        nonlocal count
        count += 1
        system = build_tmd_system(host, tmd.with_tuning(point[0], point[1]))
        return float(batch_peaks(system, train_list, speeds).peak_acceleration_m_per_s2.max())

    start = np.array([min(max(f0, frequency_bounds[0]), frequency_bounds[1]),
                      min(max(z0, damping_bounds[0]), damping_bounds[1])])
    reference = worst(np.array([f0, z0]))
    found = optimize.minimize(worst, start, method='Nelder-Mead',
                              bounds=[frequency_bounds, damping_bounds],
                              options={'maxfev': max_evaluations, 'xatol': 1e-4,
                                       'fatol': 1e-6 * reference})
    f, z, value = float(found.x[0]), float(found.x[1]), float(found.fun)
    if value > reference:
        f, z, value = f0, z0, reference
    return TuningOptimum(f, z, value, f0, z0, reference, count)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)


__all__ = ['TUNINGS', 'TmdHistory', 'TmdModalSystem', 'TunedMassDamper', 'TuningOptimum',
           'build_tmd_system', 'check_station', 'den_hartog_tuning',
           'midspan_receptance_m_per_n', 'optimised_tmd_tuning', 'tmd_peaks', 'tmd_time_history']
