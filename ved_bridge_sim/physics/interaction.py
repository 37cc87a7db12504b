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
Vehicle-bridge interaction.

Each axle a wheel, a bogie share and a car-body share on two suspension stages, coupled to the
deck modes.

Model (displacements positive downwards, from static equilibrium; no track irregularity). Axle
a at x_a = v t - d_a carries its static load P_a; on the span its wheel (unsprung mass m_w)
follows the deck, z_w = phi(x_a)^T q; the bogie share m_b hangs on the primary suspension
(k_1, c_1), the car-body share m_c on the secondary (k_2, c_2):

    m_b z_b'' = f_2 - f_1,   m_c z_c'' = -f_2,
    f_1 = k_1 (z_b - z_w) + c_1 (z_b' - z_w'),   f_2 = k_2 (z_c - z_b) + c_2 (z_c' - z_b'),
    contact force F_a = P_a + f_1 - m_w z_w'',
    z_w'' = phi^T q'' + 2 v phi'^T q' + v^2 phi''^T q,
    (M + sum_a m_w phi phi^T) q'' + C q' + K q = sum_a phi (P_a + f_1 - m_w (2 v phi'^T q'
                                                                  + v^2 phi''^T q)),

the sums over the axles on the span (phi_n(x) = sin(n pi x / L)); off the span z_w = 0. This is
the per-axle "simplified interaction model" of ERRI D214 (one sprung mass per axle), extended to
both suspension stages, so car-body (and bogie) bounce is followed; car-body pitch and the
sharing of articulated bogies are not modelled (every axle carries its own share).

Integrator: DOP853, the explicit embedded Runge-Kutta of order 8 (error estimators of orders 5
and 3) with adaptive step control on rtol and atol (atol = rtol x the heaviest axle's static
deflection on mode 1, times omega_1 for velocities). The system changes form when an axle enters
or leaves the span, so it is integrated segment by segment between those instants (the
integrator never steps across one); 8th-order dense output gives the response between steps.
Peaks: dense output sampled at 24 points per period of the fastest deck or vehicle frequency,
then refined by bounded Brent search around the largest sample. Two backends run it: 'numba'
(default), the same method compiled in :mod:`.interaction_kernels` (step for step scipy's, the
right-hand side from arrays, the coupled mass matrix by Cholesky, the axles not yet on the
bridge left out: their states are exactly 0), and 'scipy', scipy.integrate.solve_ivp with the
Python right-hand side below, the reference (docs/INTERACTION.md: the same steps and peaks to
1e-12 relative on the tests' cases, 40-55x slower).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
import os
from typing import Optional

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from . import interaction_kernels
from .modal import ModalSystem
from .plausibility import (short, VEHICLE_DAMPING_N_S_PER_M, VEHICLE_MASS_KG,
                           VEHICLE_STIFFNESS_N_PER_M)
from .solver import free_vibration_duration_s, mode_shapes_at
from .trains import Train

GRAVITY_M_PER_S2 = 9.81
METHOD = 'DOP853'
DEFAULT_RTOL = 1e-7
SAMPLES_PER_PERIOD = 24
MAX_TRAIN_AXLES = 200
# 'numba': the compiled DOP853 of :mod:`.interaction_kernels`; 'scipy': solve_ivp's, the
# reference. The default follows VED_BRIDGE_BACKEND (its 'numpy' selects the reference).
BACKENDS = ('numba', 'scipy')
DEFAULT_BACKEND = 'scipy' if os.environ.get('VED_BRIDGE_BACKEND') == 'numpy' else 'numba'


@dataclass(frozen=True)
class AxleVehicle:
    """
    One axle's share of a vehicle: wheel, bogie and car body on primary and secondary stages.

    Parameters
    ----------
    name : str
    wheel_mass_kg : float
        Unsprung mass m_w (wheelset) [kg], >= 0.
    bogie_mass_kg : float
        Bogie share m_b (half a two-axle bogie) [kg]; 0 together with ``body_mass_kg`` for the
        massless vehicle (a moving force).
    body_mass_kg : float
        Car-body share m_c (a quarter of a four-axle coach's body) [kg].
    primary_stiffness_n_per_m, primary_damping_n_s_per_m : float
        k_1 [N/m], c_1 [N s/m] of the primary suspension of this axle (both wheels).
    secondary_stiffness_n_per_m, secondary_damping_n_s_per_m : float
        k_2 [N/m], c_2 [N s/m], the secondary suspension's share of this axle.
    source : str
        Where the values come from.

    """

    name: str
    wheel_mass_kg: float
    bogie_mass_kg: float
    body_mass_kg: float
    primary_stiffness_n_per_m: float
    primary_damping_n_s_per_m: float
    secondary_stiffness_n_per_m: float
    secondary_damping_n_s_per_m: float
    source: str = ''

    def __post_init__(self) -> None:
        for names, bound in (
                (('wheel_mass_kg', 'bogie_mass_kg', 'body_mass_kg'), VEHICLE_MASS_KG),
                (('primary_stiffness_n_per_m', 'secondary_stiffness_n_per_m'),
                 VEHICLE_STIFFNESS_N_PER_M),
                (('primary_damping_n_s_per_m', 'secondary_damping_n_s_per_m'),
                 VEHICLE_DAMPING_N_S_PER_M)):
            for name in names:
                bound.check(getattr(self, name), f'vehicle {self.name!r}: {name}')
        if (self.bogie_mass_kg > 0.0) != (self.body_mass_kg > 0.0):
            raise ValueError(
                f'vehicle {self.name!r}: bogie_mass_kg and body_mass_kg must be both positive '
                f'(sprung vehicle) or both 0 (moving force), got {self.bogie_mass_kg!r} and '
                f'{self.body_mass_kg!r}')
        if self.sprung:
            for name in ('primary_stiffness_n_per_m', 'secondary_stiffness_n_per_m'):
                if not getattr(self, name) > 0.0:
                    raise ValueError(f'vehicle {self.name!r}: {name} must be positive for a '
                                     f'sprung vehicle, got {getattr(self, name)!r}')

    @property
    def sprung(self) -> bool:
        """Tell whether the bogie and car body are followed (False: a moving force)."""
        return self.body_mass_kg > 0.0

    @property
    def total_mass_kg(self) -> float:
        """m_w + m_b + m_c [kg]."""
        return self.wheel_mass_kg + self.bogie_mass_kg + self.body_mass_kg

    def scaled_to(self, axle_load_n: float) -> 'AxleVehicle':
        """
        Return the vehicle scaled to carry ``axle_load_n``.

        masses, stiffnesses and dampings by the same factor P / (g m_total), so its frequencies
        and damping ratios are unchanged.
        """
        if not self.total_mass_kg > 0.0:
            return self
        factor = axle_load_n / (GRAVITY_M_PER_S2 * self.total_mass_kg)
        return replace(self, wheel_mass_kg=self.wheel_mass_kg * factor,
                       bogie_mass_kg=self.bogie_mass_kg * factor,
                       body_mass_kg=self.body_mass_kg * factor,
                       primary_stiffness_n_per_m=self.primary_stiffness_n_per_m * factor,
                       primary_damping_n_s_per_m=self.primary_damping_n_s_per_m * factor,
                       secondary_stiffness_n_per_m=self.secondary_stiffness_n_per_m * factor,
                       secondary_damping_n_s_per_m=self.secondary_damping_n_s_per_m * factor)

    def natural_frequencies_hz(self) -> tuple[float, float]:
        """
        Car-body and bogie bounce frequencies on a rigid track, undamped [Hz] (body first).

        Notes
        -----
        Two-mass chain: omega^2 are the roots of m_b m_c w^4 - (m_c (k_1 + k_2) + m_b k_2) w^2
        + k_1 k_2 = 0.

        """
        if not self.sprung:
            return math.nan, math.nan
        k1, k2 = self.primary_stiffness_n_per_m, self.secondary_stiffness_n_per_m
        mb, mc = self.bogie_mass_kg, self.body_mass_kg
        b = mc * (k1 + k2) + mb * k2
        root = math.sqrt(b * b - 4.0 * mb * mc * k1 * k2)
        low, high = (b - root) / (2.0 * mb * mc), (b + root) / (2.0 * mb * mc)
        return math.sqrt(low) / (2.0 * math.pi), math.sqrt(high) / (2.0 * math.pi)


# AVE S-103 / ICE 3 Velaro E intermediate coach (coaches 2, 3, 6, 7), J. M. Goicolea (2014),
# "Simplified mechanical description of AVE S-103 - ICE3 Velaro E high speed train", UPM,
# https://oa.upm.es/43946/1/aves103_ice3.pdf, as taken to a plane model by TTB-2D
# (DanielCanteroNTNU/TTB-2D, TrainProp_AVE_S103_ICE3_Velaro_E_C2367.m): body 47 800 kg, bogie
# 3 500 kg, wheelset 1 800 kg, primary 2 x 1 200 kN/m and 2 x 10 kN s/m per wheelset,
# secondary 2 x 350 kN/m and 2 x 20 kN s/m per bogie. Per axle: a quarter of the body, half a
# bogie, one wheelset, one primary stage and half a secondary stage.
ICE3_COACH = AxleVehicle(
    name='ice3', wheel_mass_kg=1800.0, bogie_mass_kg=3500.0 / 2.0, body_mass_kg=47800.0 / 4.0,
    primary_stiffness_n_per_m=2.0 * 1200e3, primary_damping_n_s_per_m=2.0 * 10e3,
    secondary_stiffness_n_per_m=2.0 * 350e3 / 2.0, secondary_damping_n_s_per_m=2.0 * 20e3 / 2.0,
    source='AVE S-103 / ICE 3 intermediate coach, Goicolea (2014), per axle')
MOVING_FORCE = AxleVehicle(name='moving_force', wheel_mass_kg=0.0, bogie_mass_kg=0.0,
                           body_mass_kg=0.0, primary_stiffness_n_per_m=0.0,
                           primary_damping_n_s_per_m=0.0, secondary_stiffness_n_per_m=0.0,
                           secondary_damping_n_s_per_m=0.0,
                           source='massless vehicle: the moving-force model')
VEHICLES: dict[str, AxleVehicle] = {v.name: v for v in (ICE3_COACH, MOVING_FORCE)}


def vehicle_preset(name: str) -> AxleVehicle:
    """Return a named vehicle model (``ice3``, ``moving_force``)."""
    if name not in VEHICLES:
        raise ValueError(f'vehicle.model must be one of {", ".join(VEHICLES)}, got {short(name)}')
    return VEHICLES[name]


@dataclass(frozen=True, eq=False)
class InteractionPassage:
    """
    One passage with vehicle-bridge interaction: peaks and the sampled response.

    Deck values at mid-span, positive downwards [m, m/s^2]; car-body accelerations of the
    axles' body shares [m/s^2] (NaN for a moving force). ``samples_time_s`` with the deck and
    the largest car-body acceleration at each sample.

    """

    peak_acceleration_m_per_s2: float
    time_of_peak_acceleration_s: float
    peak_displacement_m: float
    time_of_peak_displacement_s: float
    peak_body_acceleration_m_per_s2: float
    time_of_peak_body_acceleration_s: float
    axle_of_peak_body_acceleration: int
    samples_time_s: NDArray[np.float64]
    samples_displacement_m: NDArray[np.float64]
    samples_acceleration_m_per_s2: NDArray[np.float64]
    samples_body_acceleration_m_per_s2: NDArray[np.float64]
    steps: int
    rhs_evaluations: int
    rtol: float


class _Coupled:
    """The coupled equations of one passage (deck modes + vehicles of every axle)."""

    def __init__(self, system: ModalSystem, train: Train, speed_m_per_s: float,
                 vehicle: AxleVehicle) -> None:
        self.n = system.n_modes
        self.span = system.bridge.span_m
        self.speed = speed_m_per_s
        self.offsets = np.asarray(train.axle_offsets_m, dtype=float)
        self.loads = np.asarray(train.axle_loads_n, dtype=float)
        self.n_axles = self.offsets.size
        self.mass = np.diag(system.mass_kg)
        self.damping = np.asarray(system.damping_n_s_per_m, dtype=float)
        self.stiffness = np.asarray(system.stiffness_n_per_m, dtype=float)
        # AxleVehicle.scaled_to for every axle at once (the same products); the lightest and
        # the heaviest axle's vehicles are built, so an implausible one is refused as before
        for load in (self.loads.min(), self.loads.max()):
            vehicle.scaled_to(float(load))
        if vehicle.total_mass_kg > 0.0:
            factor = self.loads / (GRAVITY_M_PER_S2 * vehicle.total_mass_kg)
        else:
            factor = np.ones(self.n_axles)
        self.sprung = vehicle.sprung
        self.mw = vehicle.wheel_mass_kg * factor
        self.mb = vehicle.bogie_mass_kg * factor
        self.mc = vehicle.body_mass_kg * factor
        self.k1 = vehicle.primary_stiffness_n_per_m * factor
        self.c1 = vehicle.primary_damping_n_s_per_m * factor
        self.k2 = vehicle.secondary_stiffness_n_per_m * factor
        self.c2 = vehicle.secondary_damping_n_s_per_m * factor
        self.wave = np.arange(1, self.n + 1) * math.pi / self.span
        self.n_vehicle = 2 * self.n_axles if self.sprung else 0
        self.on = np.zeros(self.n_axles, dtype=bool)
        self._empty = np.zeros(0)
        self.midspan = mode_shapes_at(self.n, 0.5 * self.span, self.span)

    @property
    def size(self) -> int:
        return 2 * self.n + 2 * self.n_vehicle

    def split(self, y: NDArray) -> tuple[NDArray, ...]:
        n, a = self.n, self.n_axles
        q, qd = y[:n], y[n:2 * n]
        if not self.sprung:
            return q, qd, None, None, None, None
        base = 2 * n
        return (q, qd, y[base:base + a], y[base + a:base + 2 * a],
                y[base + 2 * a:base + 3 * a], y[base + 3 * a:base + 4 * a])

    @property
    def on(self) -> NDArray:
        """Which axles are on the span in the current segment (bool (A,))."""
        return self._on

    @on.setter
    def on(self, value: NDArray) -> None:
        self._on = np.asarray(value, dtype=bool)
        self._index = np.flatnonzero(self._on)

    def derivative(self, t: float, y: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """
        Compute q'' (N,) and z_b'', z_c'' (A,) at time t.

        By the equations of the module notes, with the axles of :attr:`on` on the span.
        """
        n, a, v = self.n, self.n_axles, self.speed
        q, qd = y[:n], y[n:2 * n]
        idx = self._index
        arg = np.outer(v * t - self.offsets[idx], self.wave)               # (K, N)
        phi = np.sin(arg)
        dphi = np.cos(arg) * self.wave
        force = self.loads[idx]
        if self.sprung:
            base = 2 * n
            zb, zc = y[base:base + a], y[base + a:base + 2 * a]
            zbd, zcd = y[base + 2 * a:base + 3 * a], y[base + 3 * a:base + 4 * a]
            zw = phi @ q
            zwd = phi @ qd + v * (dphi @ q)
            f1 = self.k1 * zb + self.c1 * zbd                                 # z_w = 0 off span
            f1[idx] -= self.k1[idx] * zw + self.c1[idx] * zwd
            f2 = self.k2 * (zc - zb) + self.c2 * (zcd - zbd)
            # z_w'' = phi q'' + 2 v phi' q' + v^2 phi'' q, phi'' = -(n pi / L)^2 phi
            convective = 2.0 * v * (dphi @ qd) - v * v * (phi * self.wave**2) @ q
            mw = self.mw[idx]
            force = force + f1[idx] - mw * convective
            rhs = phi.T @ force - self.damping @ qd - self.stiffness @ q
            mass = self.mass + (phi.T * mw) @ phi
            qdd = rhs / mass[0, 0] if n == 1 else np.linalg.solve(mass, rhs)
            return qdd, (f2 - f1) / self.mb, -f2 / self.mc
        rhs = phi.T @ force - self.damping @ qd - self.stiffness @ q
        qdd = rhs / self.mass[0, 0] if n == 1 else np.linalg.solve(self.mass, rhs)
        return qdd, self._empty, self._empty

    def accelerations(self, t: NDArray, y: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """:meth:`derivative` at times t (T,) for states y (size, T): (N, T), (A, T), (A, T)."""
        parts = [self.derivative(float(ti), y[:, i]) for i, ti in enumerate(t)]
        return tuple(np.stack([p[k] for p in parts], axis=1) for k in range(3))

    def rhs(self, t: float, y: NDArray) -> NDArray:
        qdd, zbdd, zcdd = self.derivative(t, y)
        n, a = self.n, self.n_axles
        out = np.empty_like(y)
        out[:n] = y[n:2 * n]
        out[n:2 * n] = qdd
        if self.sprung:
            base = 2 * n
            out[base:base + 2 * a] = y[base + 2 * a:base + 4 * a]
            out[base + 2 * a:base + 3 * a] = zbdd
            out[base + 3 * a:base + 4 * a] = zcdd
        return out

    def tolerances(self, rtol: float, system: ModalSystem) -> NDArray:
        """
        Compute atol per state.

        atol = rtol x the heaviest axle's static deflection on mode 1 (x omega_1).
        """
        static_m = float(self.loads.max()) / float(self.stiffness[0, 0])
        omega = max(system.first_circular_frequency_rad_per_s, 1e-3)
        scale = np.full(self.size, static_m)
        n = self.n
        scale[n:2 * n] *= omega
        if self.sprung:
            scale[2 * n + 2 * self.n_axles:] *= omega
        return rtol * scale

    def fastest_frequency_hz(self) -> float:
        omega = np.sqrt(np.abs(np.linalg.eigvals(np.linalg.solve(self.mass, self.stiffness))))
        fastest = float(omega.max()) / (2.0 * math.pi)
        if self.sprung:
            fastest = max(fastest, max(v for v in _vehicle_frequencies(self)))
        return fastest


def _vehicle_frequencies(model: _Coupled) -> tuple[float, float]:
    sample = AxleVehicle('axle', float(model.mw[0]), float(model.mb[0]), float(model.mc[0]),
                         float(model.k1[0]), float(model.c1[0]), float(model.k2[0]),
                         float(model.c2[0]))
    return sample.natural_frequencies_hz()


def compile_notice(backend: Optional[str] = None) -> Optional[str]:
    """
    Return the line an offline command shows before its first compiled passage, or None.

    None when ``backend`` (default :data:`DEFAULT_BACKEND`) is the reference or the compiled
    integrator starts at once (:func:`.interaction_kernels.ready`); else a line saying that it
    is compiled now (numba's disk cache keeps it for the next runs).
    """
    chosen = DEFAULT_BACKEND if backend is None else backend
    if chosen != 'numba' or interaction_kernels.ready():
        return None
    return ('interaction: compiling the numba integrator on first use (about 30-60 s, kept in '
            "numba's cache for the next runs; VED_BRIDGE_BACKEND=numpy runs scipy's instead)")


def event_times_s(train: Train, span_m: float, speed_m_per_s: float) -> NDArray[np.float64]:
    """Instants at which an axle enters or leaves the span [s], sorted, unique."""
    offsets = np.asarray(train.axle_offsets_m, dtype=float)
    times = np.concatenate([offsets, offsets + span_m]) / speed_m_per_s
    return np.unique(times)


def interaction_passage(system: ModalSystem, train: Train, speed_m_per_s: float,
                        vehicle: AxleVehicle = ICE3_COACH, rtol: float = DEFAULT_RTOL,
                        samples_per_period: int = SAMPLES_PER_PERIOD,
                        tail_s: Optional[float] = None,
                        backend: Optional[str] = None) -> InteractionPassage:
    """
    Integrate one passage with interaction between axle events (DOP853, rtol, atol).

    Parameters
    ----------
    system : ModalSystem
        The deck (with or without linearised VEDs); the fractional model is refused.
    train : Train
        Axle offsets and static loads; each axle carries ``vehicle`` scaled to its load.
    speed_m_per_s : float
        Train speed v [m/s].
    vehicle : AxleVehicle
        :data:`ICE3_COACH` (default) or :data:`MOVING_FORCE` (massless: the moving-force
        model, which the exact solver of :mod:`.solver` gives without a time step).
    rtol : float
        Relative tolerance of the integrator (atol from it, see the module notes).
    samples_per_period : int
        Samples per period of the coupled model's fastest frequency (the output step).
    tail_s : float, optional
        How long the response is followed after the last axle leaves [s]; default the
        solver's two first-mode periods, or one car-body period when that is longer.
    backend : str, optional
        'numba' (default, :data:`DEFAULT_BACKEND`): the compiled DOP853 of
        :mod:`.interaction_kernels`, the same method, steps and peak search; 'scipy': solve_ivp,
        the reference (docs/INTERACTION.md: equal to 1e-6 relative at rtol 1e-9).

    """
    if not isinstance(system, ModalSystem):
        raise ValueError('interaction needs the linearised modal model (solver.model '
                         f'linearised), got {type(system).__name__}')
    if not (math.isfinite(speed_m_per_s) and speed_m_per_s > 0.0):
        raise ValueError(f'speed_m_per_s must be positive and finite, got {speed_m_per_s!r}')
    if not (1e-13 <= rtol <= 1e-3):
        raise ValueError(f'rtol must be in [1e-13, 1e-3], got {rtol!r}')
    if train.n_axles > MAX_TRAIN_AXLES:
        raise ValueError(f'interaction: train {train.name!r} has {train.n_axles} axles; the '
                         f'limit is {MAX_TRAIN_AXLES} (the state grows with every axle)')
    chosen = DEFAULT_BACKEND if backend is None else backend
    if chosen not in BACKENDS:
        raise ValueError(f'backend must be one of {BACKENDS}, got {short(chosen)}')
    model = _Coupled(system, train, speed_m_per_s, vehicle)
    if tail_s is None:
        tail_s = free_vibration_duration_s(system)
        if vehicle.sprung:
            tail_s = max(tail_s, 1.0 / _vehicle_frequencies(model)[0])
    events = event_times_s(train, system.bridge.span_m, speed_m_per_s)
    bounds = np.concatenate([events, [events[-1] + tail_s]])
    atol = model.tolerances(rtol, system)
    dt_sample = 1.0 / (samples_per_period * model.fastest_frequency_hz())
    if chosen == 'numba':
        return _compiled_passage(model, system, bounds, dt_sample, rtol, atol)
    y = np.zeros(model.size)
    pieces = []
    steps = evaluations = 0
    for start, stop in zip(bounds[:-1], bounds[1:]):
        if stop <= start:
            continue
        mid = 0.5 * (start + stop)
        x_mid = speed_m_per_s * mid - model.offsets
        model.on = (x_mid > 0.0) & (x_mid < model.span)
        solution = solve_ivp(model.rhs, (start, stop), y, method=METHOD, rtol=rtol, atol=atol,
                             dense_output=True)
        if not solution.success:
            raise RuntimeError(f'interaction: integration failed at t = {start:.6g} s: '
                               f'{solution.message}')
        steps += solution.t.size - 1
        evaluations += solution.nfev
        count = max(2, int(math.ceil((stop - start) / dt_sample)) + 1)
        times = np.linspace(start, stop, count)
        pieces.append(_Piece(start, stop, model.on.copy(), solution.sol, times))
        y = solution.y[:, -1]
    return _peaks(model, pieces, steps, evaluations, rtol)


@dataclass(frozen=True, eq=False)
class _Piece:
    start_s: float
    stop_s: float
    on: NDArray
    dense: object
    times_s: NDArray


def _responses(model: _Coupled, piece: _Piece, times: NDArray) -> tuple[NDArray, ...]:
    """Mid-span w, w'' and the car-body accelerations (A, T) on one piece."""
    model.on = piece.on
    states = piece.dense(times)
    qdd, _, zcdd = model.accelerations(times, states)
    return model.midspan @ states[:model.n], model.midspan @ qdd, zcdd


def _peaks(model: _Coupled, pieces: list[_Piece], steps: int, evaluations: int,
           rtol: float) -> InteractionPassage:
    all_t, all_w, all_a, all_b = [], [], [], []
    best = {'w': (-1.0, 0, 0.0), 'a': (-1.0, 0, 0.0), 'b': (-1.0, 0, 0.0, 0)}
    for k, piece in enumerate(pieces):
        w, a, body = _responses(model, piece, piece.times_s)
        all_t.append(piece.times_s)
        all_w.append(w)
        all_a.append(a)
        body_max = np.abs(body).max(axis=0) if body.size else np.full(w.size, np.nan)
        all_b.append(body_max)
        for key, values in (('w', w), ('a', a)):
            i = int(np.argmax(np.abs(values)))
            if abs(values[i]) > best[key][0]:
                best[key] = (abs(values[i]), k, float(piece.times_s[i]))
        if body.size:
            axle, i = np.unravel_index(int(np.argmax(np.abs(body))), body.shape)
            if abs(body[axle, i]) > best['b'][0]:
                best['b'] = (abs(body[axle, i]), k, float(piece.times_s[i]), int(axle))

    def refine(key: str, index: int, axle: int = 0) -> tuple[float, float]:
        value, k, t0 = best[key][:3]
        piece = pieces[k]
        step = (piece.times_s[1] - piece.times_s[0]) if piece.times_s.size > 1 else 0.0
        low, high = max(piece.start_s, t0 - step), min(piece.stop_s, t0 + step)
        if not high > low:
            return value, t0

        def negative(t: float) -> float:
            out = _responses(model, piece, np.array([t]))[index]
            return -abs(float(out[axle, 0] if index == 2 else out[0]))

        found = minimize_scalar(negative, bounds=(low, high), method='bounded',
                                options={'xatol': 1e-12 * max(1.0, high)})
        if -found.fun > value:
            return -found.fun, float(found.x)
        return value, t0

    peak_w, t_w = refine('w', 0)
    peak_a, t_a = refine('a', 1)
    if model.sprung:
        peak_b, t_b = refine('b', 2, best['b'][3])
        axle_b = best['b'][3] + 1
    else:
        peak_b, t_b, axle_b = math.nan, math.nan, 0
    return InteractionPassage(
        peak_a, t_a, peak_w, t_w, peak_b, t_b, axle_b,
        np.concatenate(all_t), np.concatenate(all_w), np.concatenate(all_a),
        np.concatenate(all_b), steps, evaluations, rtol)


def _compiled_passage(model: _Coupled, system: ModalSystem, bounds: NDArray, dt_sample: float,
                      rtol: float, atol: NDArray) -> InteractionPassage:
    """Integrate the passage and find its peaks like the reference, compiled."""
    starts, stops = bounds[:-1], bounds[1:]
    counts = np.where(stops > starts, np.maximum(
        2, np.ceil((stops - starts) / dt_sample).astype(np.int64) + 1), 0).astype(np.int64)
    order = np.argsort(model.offsets, kind='stable')
    axles = np.ascontiguousarray(np.stack([model.offsets, model.loads, model.mw, model.mb,
                                           model.mc, model.k1, model.c1, model.k2,
                                           model.c2])[:, order])
    layout = np.arange(2 * model.n)
    if model.sprung:
        base, count = 2 * model.n, model.n_axles
        layout = np.concatenate([layout, (base + order[:, None]
                                          + count * np.arange(4)[None, :]).ravel()])
    deck = (np.ascontiguousarray(np.asarray(system.mass_kg, dtype=float)),
            np.ascontiguousarray(model.damping), np.ascontiguousarray(model.stiffness),
            np.ascontiguousarray(model.wave), np.ascontiguousarray(model.midspan, dtype=float))
    speed, span = float(model.speed), float(model.span)
    segment_starts = np.zeros((starts.size, model.size))
    segment_steps = np.zeros(starts.size, np.int64)
    total = int(counts.sum())
    sample_t, sample_w, sample_a, sample_b = (np.empty(total) for _ in range(4))
    sample_axle = np.zeros(total, np.int64)
    atol = np.ascontiguousarray(np.asarray(atol, dtype=float)[layout])
    status, failed, evaluations = interaction_kernels.passage_kernel(
        np.ascontiguousarray(bounds, dtype=float), counts, *deck, speed, span, axles,
        model.sprung, float(rtol), atol, segment_starts, segment_steps, sample_t, sample_w,
        sample_a, sample_b, sample_axle)
    if status != 0:
        raise RuntimeError(f'interaction: integration failed at t = {starts[failed]:.6g} s: '
                           'required step size is less than spacing between numbers')
    piece = np.repeat(np.arange(starts.size), counts)

    def peak(which: int, values: NDArray, axle: int = 0) -> tuple[float, float]:
        i = int(np.argmax(values))
        value, t0, k = float(values[i]), float(sample_t[i]), int(piece[i])
        step = (stops[k] - starts[k]) / (counts[k] - 1)
        low, high = max(starts[k], t0 - step), min(stops[k], t0 + step)
        if not high > low:
            return value, t0
        status, found, at = interaction_kernels.refine_kernel(
            which, axle, float(starts[k]), float(stops[k]), float(low), float(high),
            1e-12 * max(1.0, high), segment_starts[k], max(1, int(segment_steps[k])), *deck,
            speed, span, axles, model.sprung, float(rtol), atol)
        if status != 0:
            raise RuntimeError(f'interaction: integration failed at t = {starts[k]:.6g} s')
        return (found, at) if found > value else (value, t0)

    peak_w, t_w = peak(interaction_kernels.DISPLACEMENT, np.abs(sample_w))
    peak_a, t_a = peak(interaction_kernels.ACCELERATION, np.abs(sample_a))
    if model.sprung:
        i = int(np.argmax(sample_b))
        peak_b, t_b = peak(interaction_kernels.BODY, sample_b, int(sample_axle[i]))
        axle_b = int(order[sample_axle[i]]) + 1
    else:
        peak_b, t_b, axle_b = math.nan, math.nan, 0
    return InteractionPassage(peak_a, t_a, peak_w, t_w, peak_b, t_b, axle_b, sample_t,
                              sample_w, sample_a, sample_b, int(segment_steps.sum()),
                              int(evaluations), rtol)
