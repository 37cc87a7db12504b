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
Fluid viscous dampers between abutment and deck soffit, mounted as the VEDs are.

Each damper j, at x_j leaning theta_j, elongates by e_j = sum_i phi_i(x_j, theta_j) q_i
(Eq 5c/5d, the VEDs' P) and pushes back with

    f_j = c |e_j'|^alpha sign(e_j'),        0 < alpha <= 1,

so the deck's modal equations become M q'' + C q' + K q + P^T f(P q') = F(t) (Eq 4 with the
fluid damper's law in place of the VED's). Linear (alpha = 1): f = c P q', a dashpot without
stiffness, C + c P^T P exactly as the VED's C_eq enters Eq 4; :func:`add_fluid_dampers` returns
the :class:`.modal.ModalSystem`, and every exact solver applies. Nonlinear (alpha < 1): no
modal superposition holds; :func:`nonlinear_fluid_passage` integrates one passage (DOP853
between axle events, tight tolerances), the same equations at alpha = 1 matching the exact
solution (test/physics/test_fluid_dampers.py).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Optional

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from .dampers import check_inclination, check_mounting, DamperMount, modal_participation
from .modal import ModalSystem
from .outputs import largest_output_peak, OutputPeak, state_row
from .solver import free_vibration_duration_s, mode_shapes_at, PassagePeaks
from .trains import Train

DEFAULT_RTOL = 1e-10
SAMPLES_PER_PERIOD = 40


@dataclass(frozen=True)
class FluidViscousDampers:
    """
    A set of identical fluid viscous dampers: f = c |v|^alpha sign(v) each.

    Parameters
    ----------
    damping_coefficient_n_s_per_m : float
        c per damper [N s/m at alpha = 1; N (s/m)^alpha otherwise].
    eccentricity_m : float
        e between the neutral axis and the fixing point on the soffit [m] (Eq 5d).
    mounts : tuple of DamperMount
        Position from the left support [m] and inclination [rad] of each damper.
    velocity_exponent : float
        alpha in (0, 1]; 1 is the linear damper.

    """

    damping_coefficient_n_s_per_m: float
    eccentricity_m: float
    mounts: tuple[DamperMount, ...]
    velocity_exponent: float = 1.0

    def __post_init__(self) -> None:
        c = self.damping_coefficient_n_s_per_m
        if not (_is_number(c) and math.isfinite(c) and c > 0.0):
            raise ValueError(f'damping_coefficient_n_s_per_m must be positive and finite, '
                             f'got {c!r}')
        alpha = self.velocity_exponent
        if not (_is_number(alpha) and 0.0 < alpha <= 1.0):
            raise ValueError(f'velocity_exponent must be in (0, 1], got {alpha!r}')
        object.__setattr__(self, 'mounts', check_mounting(self.eccentricity_m, self.mounts,
                                                          'fluid dampers need at least one '
                                                          'mount'))

    @property
    def n_dampers(self) -> int:
        """N_d."""
        return len(self.mounts)

    @property
    def is_linear(self) -> bool:
        """Linear dampers: alpha = 1."""
        return self.velocity_exponent == 1.0

    def participation_matrix(self, span_m: float, n_modes: int) -> NDArray[np.float64]:
        """P (N_d x N), P[j, i] = phi_{i+1}(x_j, theta_j) (Eq 5c/5d); mounts checked."""
        for k, mount in enumerate(self.mounts):
            if not (_is_number(mount.position_m) and 0.0 <= mount.position_m <= span_m):
                raise ValueError(f'mounts[{k}].position_m must be in [0, {span_m:g}] m, got '
                                 f'{mount.position_m!r}')
        return np.array([[modal_participation(i, m.position_m, m.inclination_rad,
                                              self.eccentricity_m, span_m)
                          for i in range(1, n_modes + 1)] for m in self.mounts])  # Eq 5c


def symmetric_fluid_dampers(damping_coefficient_n_s_per_m: float, n_dampers: int,
                            position_m: float, inclination_rad: float, eccentricity_m: float,
                            span_m: float, velocity_exponent: float = 1.0
                            ) -> FluidViscousDampers:
    """
    N_d dampers in the VEDs' symmetric layout.

    N_d / 2 at (x, theta), N_d / 2 at (L - x, pi - theta); N_d a positive multiple of 4, x in
    [0, L/2], theta in [pi/4, pi/2] (Section 2.3).
    """
    if isinstance(n_dampers, bool) or not isinstance(n_dampers, (int, np.integer)) or \
            n_dampers <= 0 or n_dampers % 4:
        raise ValueError(f'n_dampers must be a positive multiple of 4, got {n_dampers!r}')
    if not (_is_number(position_m) and 0.0 <= position_m <= 0.5 * span_m):
        raise ValueError(f'position_m must be in [0, L/2 = {0.5 * span_m}] m, got {position_m!r}')
    check_inclination(inclination_rad)
    half = int(n_dampers) // 2
    mounts = ([DamperMount(float(position_m), float(inclination_rad))] * half
              + [DamperMount(float(span_m - position_m), float(math.pi - inclination_rad))]
              * half)
    return FluidViscousDampers(float(damping_coefficient_n_s_per_m), float(eccentricity_m),
                               tuple(mounts), float(velocity_exponent))


def fluid_added_damping_ratio(bridge_modal_mass_kg: float, first_circular_frequency_rad_per_s:
                              float, dampers: FluidViscousDampers, p: NDArray) -> float:
    """
    Compute xi of mode 1 from linear dampers.

    xi = c (P^T P)_11 / (2 M omega_b) (Eq 10 with C_eq = c).
    """
    return dampers.damping_coefficient_n_s_per_m * float((p.T @ p)[0, 0]) / (
        2.0 * bridge_modal_mass_kg * first_circular_frequency_rad_per_s)


def require_linear(dampers: FluidViscousDampers) -> None:
    """Raise ValueError, saying what to do instead, unless the dampers are linear."""
    if not dampers.is_linear:
        raise ValueError(f'fluid_dampers.velocity_exponent {dampers.velocity_exponent:g} < 1 '
                         'is nonlinear: no modal model is exact for it; integrate one passage '
                         'with fluid_dampers.nonlinear_fluid_passage (the exact solvers, '
                         'sweeps and the live engine need velocity_exponent 1)')


def add_fluid_dampers(system: ModalSystem, dampers: FluidViscousDampers) -> ModalSystem:
    """
    Build the modal model with linear fluid dampers: C + c P^T P (Eq 4, no stiffness term).

    ``system`` is the deck (bare or with linearised VEDs); its added damping ratio grows by
    c (P^T P)_11 / (2 M omega_b) (Eq 10).

    Raises
    ------
    ValueError
        For a nonlinear damper (alpha < 1): use :func:`nonlinear_fluid_passage`.

    """
    require_linear(dampers)
    bridge = system.bridge
    p = dampers.participation_matrix(bridge.span_m, system.n_modes)
    added = fluid_added_damping_ratio(bridge.modal_mass_kg, bridge.circular_frequency_rad_per_s(1),
                                      dampers, p)
    damping = system.damping_n_s_per_m + dampers.damping_coefficient_n_s_per_m * (p.T @ p)  # Eq 4
    return replace(system, damping_n_s_per_m=damping,
                   added_damping_ratio=system.added_damping_ratio + added, _eigen={})


def fluid_damper_rows(system: ModalSystem, dampers: FluidViscousDampers
                      ) -> tuple[NDArray, NDArray]:
    """Rows (N_d, 2N) of each damper's stroke e_j = P_j q [m] and linear force c P_j q' [N]."""
    p = dampers.participation_matrix(system.bridge.span_m, system.n_modes)
    size = 2 * system.n_modes
    strokes = np.array([state_row(system.n_modes, size, displacement=row) for row in p])
    forces = np.array([state_row(system.n_modes, size,
                                 velocity=dampers.damping_coefficient_n_s_per_m * row)
                       for row in p])
    return strokes, forces


def fluid_damper_peaks(system: ModalSystem, dampers: FluidViscousDampers, train: Train,
                       speed_m_per_s: float, backend: Optional[str] = None
                       ) -> tuple[OutputPeak, OutputPeak]:
    """
    Exact largest stroke [m] and force [N] of any one linear damper over a passage.

    ``system`` includes the dampers (:func:`add_fluid_dampers`). Dampers with the same
    participation row share one solve.

    """
    strokes, forces = fluid_damper_rows(system, dampers)
    return (largest_output_peak(system, strokes, train, speed_m_per_s, backend),
            largest_output_peak(system, forces, train, speed_m_per_s, backend))


@dataclass(frozen=True, eq=False)
class FluidPassage:
    """
    One passage with nonlinear fluid dampers, integrated (first axle enters at t = 0).

    Mid-span samples (displacement positive downwards) and each damper's stroke e_j [m] and
    force f_j [N] (arrays (T, N_d)); ``peaks`` the mid-span extremes, each refined on the
    integrator's dense output around its best sample; ``peak_damper_*`` the largest over
    dampers and samples.

    """

    time_s: NDArray[np.float64]
    displacement_m: NDArray[np.float64]
    velocity_m_per_s: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    damper_stroke_m: NDArray[np.float64]
    damper_force_n: NDArray[np.float64]
    peaks: PassagePeaks
    peak_damper_stroke_m: float
    peak_damper_force_n: float
    velocity_exponent: float
    rtol: float
    steps: int
    rhs_evaluations: int


def nonlinear_fluid_passage(host: ModalSystem, dampers: FluidViscousDampers, train: Train,
                            speed_m_per_s: float, rtol: float = DEFAULT_RTOL,
                            samples_per_period: int = SAMPLES_PER_PERIOD,
                            tail_s: Optional[float] = None) -> FluidPassage:
    """
    Integrate M q'' + C q' + K q + P^T f(P q') = F(t), f(v) = c |v|^alpha sign(v).

    Parameters
    ----------
    host : ModalSystem
        The deck without these dampers (bare or with linearised VEDs).
    dampers : FluidViscousDampers
        Any alpha in (0, 1].
    train : Train
        Point loads (a track load distribution is refused).
    speed_m_per_s : float
        Train speed v [m/s].
    rtol : float
        Relative tolerance of DOP853, in [1e-13, 1e-4]; atol from rtol and the static
        deflection of the heaviest axle (q) and its product with omega_N (q').
    samples_per_period : int
        Samples per period of the highest mode (the peaks are refined beyond them).
    tail_s : float, optional
        Free vibration followed after the last axle leaves; default the solver's.

    Notes
    -----
    Modal forces F_i = sum_k P_k sin(i pi (v t - x_k) / L) while axle k is on the span (Eq 5f);
    the integration restarts at every entry and exit, where F has a kink.

    """
    if train.patch_length_m > 0.0:
        raise ValueError('nonlinear_fluid_passage takes point loads (no load distribution)')
    if not (math.isfinite(speed_m_per_s) and speed_m_per_s > 0.0):
        raise ValueError(f'speed_m_per_s must be positive and finite, got {speed_m_per_s!r}')
    if not 1e-13 <= rtol <= 1e-4:
        raise ValueError(f'rtol must be in [1e-13, 1e-4], got {rtol!r}')
    bridge = host.bridge
    n = host.n_modes
    span = bridge.span_m
    p = dampers.participation_matrix(span, n)
    c, alpha = dampers.damping_coefficient_n_s_per_m, dampers.velocity_exponent
    inv_m = 1.0 / host.mass_kg
    k_mat, c_mat = host.stiffness_n_per_m, host.damping_n_s_per_m
    modes = np.arange(1, n + 1)
    offsets = np.asarray(train.axle_offsets_m, dtype=float)
    loads = np.asarray(train.axle_loads_n, dtype=float)
    shapes_mid = mode_shapes_at(n, 0.5 * span, span)

    def modal_force(t: float, on: NDArray) -> NDArray:
        x = speed_m_per_s * t - offsets[on]
        return (loads[on, None] * np.sin(modes[None, :] * math.pi * x[:, None] / span)
                ).sum(axis=0)                                               # Eq 5f

    def damper_forces(qdot: NDArray) -> NDArray:
        v = p @ qdot
        return c * np.abs(v) ** alpha * np.sign(v)

    def accel(t: float, y: NDArray, on: NDArray) -> NDArray:
        q, qd = y[:n], y[n:]
        return inv_m * (modal_force(t, on) - c_mat @ qd - k_mat @ q - p.T @ damper_forces(qd))

    events = np.unique(np.concatenate([offsets, offsets + span]) / speed_m_per_s)
    if tail_s is None:
        tail_s = free_vibration_duration_s(host)
    bounds = np.concatenate([events, [events[-1] + tail_s]])
    static = float(loads.max()) / float(k_mat[0, 0])
    omega_n = bridge.circular_frequency_rad_per_s(n)
    atol = np.concatenate([np.full(n, 1e-3 * rtol * static),
                           np.full(n, 1e-3 * rtol * static * omega_n)])
    dt = 2.0 * math.pi / (samples_per_period * omega_n)
    y = np.zeros(2 * n)
    pieces = []
    steps = evaluations = 0
    for start, stop in zip(bounds[:-1], bounds[1:]):
        if stop <= start:
            continue
        mid = 0.5 * (start + stop)
        x_mid = speed_m_per_s * mid - offsets
        on = (x_mid > 0.0) & (x_mid < span)

        def rhs(t, state, on=on):
            return np.concatenate([state[n:], accel(t, state, on)])

        solution = solve_ivp(rhs, (start, stop), y, method='DOP853', rtol=rtol, atol=atol,
                             dense_output=True)
        if not solution.success:
            raise RuntimeError(f'fluid dampers: integration failed at t = {start:.6g} s: '
                               f'{solution.message}')
        steps += solution.t.size - 1
        evaluations += solution.nfev
        count = max(2, int(math.ceil((stop - start) / dt)) + 1)
        t = np.linspace(start, stop, count)
        pieces.append((start, stop, on, solution.sol, t, solution.sol(t)))
        y = solution.y[:, -1]

    def outputs(t: NDArray, states: NDArray, on: NDArray) -> tuple:
        acc = np.array([accel(tk, states[:, k], on) for k, tk in enumerate(t)]).T
        return shapes_mid @ states[:n], shapes_mid @ states[n:], shapes_mid @ acc

    series = [outputs(t, states, on) for _, _, on, _, t, states in pieces]
    time = np.concatenate([piece[4] for piece in pieces])
    disp = np.concatenate([s[0] for s in series])
    vel = np.concatenate([s[1] for s in series])
    acc = np.concatenate([s[2] for s in series])
    states = np.concatenate([piece[5] for piece in pieces], axis=1)
    stroke = (p @ states[:n]).T
    force = np.array([damper_forces(states[n:, k]) for k in range(states.shape[1])])

    def refined(index: int, output) -> tuple[float, NDArray, NDArray]:
        """
        |output(t, state, on)| maximised on the dense output around sample ``index``.

        Returns its instant, the state and the modal acceleration there.
        """
        k, offset = 0, index
        while offset >= pieces[k][4].size:
            offset -= pieces[k][4].size
            k += 1
        _, _, on, sol, t, _ = pieces[k]
        lo, hi = t[max(offset - 1, 0)], t[min(offset + 1, t.size - 1)]

        def value(tk: float) -> float:
            return float(output(tk, sol(tk), on))

        sign = math.copysign(1.0, value(t[offset]))
        best = minimize_scalar(lambda tk: -sign * value(tk), bounds=(lo, hi), method='bounded',
                               options={'xatol': 1e-12 * max(1.0, hi)})
        when = float(best.x) if -best.fun >= abs(value(t[offset])) else float(t[offset])
        state = sol(when)
        return when, state, accel(when, state, on)

    def mid_disp(tk, state, on):
        return shapes_mid @ state[:n]

    def mid_acc(tk, state, on):
        return shapes_mid @ accel(tk, state, on)

    t_acc, x_acc, a_acc = refined(int(np.argmax(np.abs(acc))), mid_acc)
    t_disp, x_disp, a_disp = refined(int(np.argmax(np.abs(disp))), mid_disp)
    peaks = PassagePeaks(abs(float(shapes_mid @ a_acc)), t_acc, float(shapes_mid @ x_acc[:n]),
                         abs(float(shapes_mid @ x_disp[:n])), t_disp,
                         float(shapes_mid @ a_disp))
    i, js = np.unravel_index(int(np.argmax(np.abs(stroke))), stroke.shape)
    _, x_stroke, _ = refined(int(i), lambda tk, state, on: p[js] @ state[:n])
    i, jf = np.unravel_index(int(np.argmax(np.abs(force))), force.shape)
    _, x_force, _ = refined(int(i), lambda tk, state, on: damper_forces(state[n:])[jf])
    peak_stroke = max(float(np.abs(stroke).max()), abs(float(p[js] @ x_stroke[:n])))
    peak_force = max(float(np.abs(force).max()), abs(float(damper_forces(x_force[n:])[jf])))
    return FluidPassage(time, disp, vel, acc, stroke, force, peaks, peak_stroke, peak_force,
                        alpha, rtol, steps, evaluations)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)


__all__ = ['FluidPassage', 'FluidViscousDampers', 'add_fluid_dampers', 'fluid_damper_peaks',
           'fluid_damper_rows', 'fluid_added_damping_ratio', 'nonlinear_fluid_passage',
           'require_linear', 'symmetric_fluid_dampers']
