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
The TMD's own frequency and damping from the two-mode free vibration of deck + TMD.

Model. After the last axle has left, the deck's first mode and a TMD tuned to it ring as two
close damped modes lambda_k = -s_k + i w_k (k = 1, 2) of the coupled system
(:class:`ved_bridge_sim.physics.tmd.TmdModalSystem`); the mid-span acceleration is exactly

    a(t) = sum_k exp(-s_k t) (A_k cos w_k t + B_k sin w_k t) + c

(one deck mode; higher modes decay in the ``start_periods`` before the window). Fit:
``scipy.optimize.least_squares`` with its analytic Jacobian, started from the design's coupled
eigenvalues (amplitudes and bias by linear least squares there); 1-sigma from the Gauss-Newton
covariance s^2 (J^T J)^-1, as :func:`.identification.fit_free_decay`.

Inference (the 2-DOF system). Deck mode 1 seen at the TMD's station is a mass M = M_1 / phi^2
with omega_s^2 = K / M and 2 xi_s omega_s = C / M; the TMD has omega_t^2 = k_t / m_t and
2 zeta omega_t = c_t / m_t; mu = m_t phi^2 / M_1 (the design's). The characteristic equation of
M q'' + C q' + K q - phi (k_t z + c_t z') = 0, m_t u'' + k_t z + c_t z' = 0 (z = u - phi q),
divided by M m_t, is

    (s^2 + p s + x) (s^2 + r s + y) + mu (r s + y) s^2 = 0,                         (T1)
    x = omega_s^2, p = 2 xi_s omega_s, y = omega_t^2, r = 2 zeta omega_t,

and its roots are the two identified pairs, whose product (s^2 + 2 s_1 s + |lambda_1|^2)
(s^2 + 2 s_2 s + |lambda_2|^2) gives the quartic's coefficients a_3..a_0. Matching them:

    a_3 = p + (1 + mu) r,   a_2 = x + (1 + mu) y + p r,   a_1 = p y + r x,   a_0 = x y.   (T2)

x = a_0 / y (T2d), r = y (a_1 - a_3 y) / (a_0 - (1 + mu) y^2) (T2a, T2c) and
p = a_3 - (1 + mu) r leave T2b a polynomial of degree 6 in y,

    (a_2 y - a_0 - (1 + mu) y^2) D^2 - y (a_3 D - (1 + mu) N) N = 0,                 (T3)
    D = a_0 - (1 + mu) y^2, N = y (a_1 - a_3 y),

whose real root with x, y > 0 and p, r >= 0 nearest the design is the answer: the TMD's
omega_t and zeta and the deck's own omega_s and xi_s, all four from the two modes and mu alone.
The 1-sigma is propagated by the implicit-function theorem: d theta / d lambda =
(d a / d theta)^-1 d a / d lambda with theta = (x, y, p, r), then to (omega, ratio).

Refusals (never a confident number blind): a window shorter than ``MIN_BEATS`` beat periods
1 / |f_2 - f_1| of the design's modes (the two modes are not separable), a fit that does not
converge or puts a decay at its bound, two modes whose frequencies are not ``RESOLVED_SIGMAS``
sigma apart or whose decay rates are not known to 50 %, no admissible root of T3, or a
frequency-ratio sigma above ``MAX_RATIO_SIGMA``: each says why.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from .identification import (DecayOptions, IDENTIFIED, MIN_PERIODS, MIN_SAMPLES,
                             NOT_IDENTIFIED)

from ..physics.tmd import TmdModalSystem

MIN_BEATS = 1.0             # window at least this many beat periods of the design's modes
RESOLVED_SIGMAS = 3.0       # the two identified frequencies this many sigma apart
MAX_RATIO_SIGMA = 0.02      # a frequency-ratio 1-sigma above this says nothing of detuning


@dataclass(frozen=True)
class TwoDofParameters:
    """
    The 2-DOF system (deck mode 1 at the station + TMD) behind two complex modes.

    Attributes
    ----------
    deck_circular_frequency_rad_per_s, deck_damping_ratio : float
        omega_s and xi_s of the deck mode alone [rad/s], [-].
    tmd_circular_frequency_rad_per_s, tmd_damping_ratio : float
        omega_t = sqrt(k_t / m_t) and zeta = c_t / (2 m_t omega_t) [rad/s], [-].
    covariance : ndarray (4, 4)
        Of (omega_s, xi_s, omega_t, zeta), propagated from the modes' (zeros when exact).

    """

    deck_circular_frequency_rad_per_s: float
    deck_damping_ratio: float
    tmd_circular_frequency_rad_per_s: float
    tmd_damping_ratio: float
    covariance: NDArray[np.float64]


def coupled_modes(system: TmdModalSystem) -> NDArray[np.complex128]:
    """Return the two eigenvalues (upper half-plane) nearest the host's omega_1, by frequency."""
    lam = system.eigen()[0]
    upper = lam[lam.imag > 0.0]
    if upper.size < 2:
        raise ValueError('the coupled system has fewer than two oscillating modes')
    near = upper[np.argsort(np.abs(np.abs(upper) - system.first_circular_frequency_rad_per_s))
                 [:2]]
    return near[np.argsort(near.imag)]


def _quartic(decays: NDArray, frequencies: NDArray) -> NDArray:
    """Coefficients (a_3, a_2, a_1, a_0) of prod_k (s^2 + 2 s_k s + s_k^2 + w_k^2)."""
    s1, s2 = decays
    m1, m2 = decays ** 2 + frequencies ** 2
    return np.array([2.0 * (s1 + s2), m1 + m2 + 4.0 * s1 * s2, 2.0 * (s1 * m2 + s2 * m1),
                     m1 * m2])


def infer_two_dof(modes: ArrayLike, mass_ratio: float, design: TwoDofParameters,
                  modes_covariance: Optional[ArrayLike] = None) -> TwoDofParameters:
    """
    Deck and TMD frequency and damping from two complex modes and the mass ratio (T1-T3).

    Parameters
    ----------
    modes : array_like of 2 complex
        lambda_k = -s_k + i w_k [rad/s] (upper half-plane).
    mass_ratio : float
        mu = m_t phi(x_t)^2 / M_1, the design's effective mass ratio [-].
    design : TwoDofParameters
        The design's (:func:`design_two_dof`): of several admissible roots of T3 (the deck's
        and the TMD's roles swapped is one), the nearest in log x, y, p, r is taken.
    modes_covariance : array_like (4, 4), optional
        Covariance of (s_1, w_1, s_2, w_2); default zero.

    Raises
    ------
    ValueError
        When T3 has no admissible root (x, y > 0, p, r >= 0), with the reason.

    """
    lam = np.asarray(modes, dtype=complex)
    if lam.shape != (2,) or not np.all(lam.imag > 0.0):
        raise ValueError(f'need two modes in the upper half-plane, got {lam!r}')
    mu = float(mass_ratio)
    if not mu > 0.0:
        raise ValueError(f'mass_ratio must be positive, got {mass_ratio!r}')
    decays, freqs = -lam.real, lam.imag
    a3, a2, a1, a0 = _quartic(decays, freqs)
    g = 1.0 + mu
    yy = Polynomial([0.0, 1.0])
    d = a0 - g * yy ** 2
    n = yy * (a1 - a3 * yy)
    t3 = (a2 * yy - a0 - g * yy ** 2) * d ** 2 - yy * (a3 * d - g * n) * n      # T3
    candidates = []
    for root in t3.roots():
        if abs(root.imag) > 1e-8 * abs(root) or root.real <= 0.0:
            continue
        y = float(root.real)
        x = a0 / y                                                              # T2d
        r = y * (a1 - a3 * y) / (a0 - g * y * y)                                # T2a, T2c
        p = a3 - g * r
        tol = 1e-9 * a3
        if x > 0.0 and p > -tol and r > -tol:
            candidates.append((x, y, max(p, 0.0), max(r, 0.0)))
    if not candidates:
        raise ValueError('no admissible 2-DOF system has these two modes (T3 has no root with '
                         'positive stiffnesses and dampings): not a deck + TMD pair')
    w_s, w_t = design.deck_circular_frequency_rad_per_s, design.tmd_circular_frequency_rad_per_s
    reference = np.array([w_s ** 2, w_t ** 2, 2.0 * design.deck_damping_ratio * w_s,
                          2.0 * design.tmd_damping_ratio * w_t])
    floor = 1e-6 * reference

    def distance(c: tuple) -> float:
        return float(np.sum(np.abs(np.log(np.maximum(np.array(c), floor) / reference))))

    x, y, p, r = min(candidates, key=distance)
    # implicit function theorem: d theta / d lambda = (da/dtheta)^-1 da/dlambda
    da_dtheta = np.array([[0.0, 0.0, 1.0, g],
                          [1.0, g, r, p],
                          [r, p, y, x],
                          [y, x, 0.0, 0.0]])
    s1, s2 = decays
    w1, w2 = freqs
    m1, m2 = s1 * s1 + w1 * w1, s2 * s2 + w2 * w2
    da_dlam = np.array([[2.0, 0.0, 2.0, 0.0],
                        [2.0 * s1 + 4.0 * s2, 2.0 * w1, 2.0 * s2 + 4.0 * s1, 2.0 * w2],
                        [2.0 * m2 + 4.0 * s1 * s2, 4.0 * s2 * w1, 2.0 * m1 + 4.0 * s1 * s2,
                         4.0 * s1 * w2],
                        [2.0 * s1 * m2, 2.0 * w1 * m2, 2.0 * s2 * m1, 2.0 * w2 * m1]])
    omega_s, omega_t = math.sqrt(x), math.sqrt(y)
    # (omega_s, xi_s, omega_t, zeta) from (x, y, p, r): omega = sqrt(x), ratio = p / (2 omega)
    d_out = np.array([[0.5 / omega_s, 0.0, 0.0, 0.0],
                      [-p / (4.0 * x * omega_s), 0.0, 0.5 / omega_s, 0.0],
                      [0.0, 0.5 / omega_t, 0.0, 0.0],
                      [0.0, -r / (4.0 * y * omega_t), 0.0, 0.5 / omega_t]])
    cov_lam = (np.zeros((4, 4)) if modes_covariance is None
               else np.asarray(modes_covariance, dtype=float))
    try:
        jac = d_out @ np.linalg.solve(da_dtheta, da_dlam)
    except np.linalg.LinAlgError:
        raise ValueError('the 2-DOF inference is singular at these modes') from None
    return TwoDofParameters(omega_s, p / (2.0 * omega_s), omega_t, r / (2.0 * omega_t),
                            jac @ cov_lam @ jac.T)


@dataclass(frozen=True)
class TmdFit:
    """
    One passage's two-mode fit and the TMD inferred from it (``status`` as a DecayFit's).

    Attributes
    ----------
    modes : tuple of complex
        The two identified lambda_k = -s_k + i w_k [rad/s], by frequency (empty if none).
    frequency_ratio, frequency_ratio_sigma : float
        f_tmd / f_design: the TMD's own identified frequency over the design's, 1-sigma [-].
    tmd_damping_ratio, tmd_damping_sigma : float
        zeta of the TMD and its 1-sigma [-].
    deck_frequency_hz, deck_frequency_sigma_hz : float
        The deck mode's own frequency omega_s / 2 pi (without the TMD) [Hz].
    deck_damping_ratio, deck_damping_sigma : float
        xi_s of the deck mode alone [-].
    residual_rms_m_per_s2 : float
    window_start_s, window_end_s : float
        The fitted window (accelerometer clock) [s].
    n_samples : int
    reason : str
        Why not identified, else ''.

    """

    status: str
    modes: tuple[complex, ...] = ()
    frequency_ratio: float = math.nan
    frequency_ratio_sigma: float = math.nan
    tmd_damping_ratio: float = math.nan
    tmd_damping_sigma: float = math.nan
    deck_frequency_hz: float = math.nan
    deck_frequency_sigma_hz: float = math.nan
    deck_damping_ratio: float = math.nan
    deck_damping_sigma: float = math.nan
    residual_rms_m_per_s2: float = math.nan
    window_start_s: float = math.nan
    window_end_s: float = math.nan
    n_samples: int = 0
    reason: str = ''

    def summary(self) -> str:
        """One line: the TMD's ratio and damping with their sigmas, or why not identified."""
        if self.status != IDENTIFIED:
            return f'TMD not identified: {self.reason}'
        return (f'TMD f/f_design {self.frequency_ratio:.4f} +- {self.frequency_ratio_sigma:.4f}'
                f', zeta {100 * self.tmd_damping_ratio:.2f} +- '
                f'{100 * self.tmd_damping_sigma:.2f} %; deck alone '
                f'{self.deck_frequency_hz:.4f} +- {self.deck_frequency_sigma_hz:.4f} Hz, xi '
                f'{100 * self.deck_damping_ratio:.2f} +- {100 * self.deck_damping_sigma:.2f} %')


def two_mode_model(params: NDArray, t: NDArray) -> NDArray:
    """a(t) = sum_k exp(-s_k t) (A_k cos w_k t + B_k sin w_k t) + c; (A1, B1, s1, w1, ..., c)."""
    out = np.full_like(t, params[8])
    for k in (0, 4):
        amp_a, amp_b, s, w = params[k:k + 4]
        out += np.exp(-s * t) * (amp_a * np.cos(w * t) + amp_b * np.sin(w * t))
    return out


def _two_mode_jacobian(params: NDArray, t: NDArray) -> NDArray:
    cols = []
    for k in (0, 4):
        amp_a, amp_b, s, w = params[k:k + 4]
        decay, cos, sin = np.exp(-s * t), np.cos(w * t), np.sin(w * t)
        cols += [decay * cos, decay * sin, -t * decay * (amp_a * cos + amp_b * sin),
                 t * decay * (-amp_a * sin + amp_b * cos)]
    return np.column_stack(cols + [np.ones_like(t)])


def design_two_dof(system: TmdModalSystem) -> TwoDofParameters:
    """
    Return the 2-DOF parameters of a deck + TMD model: its host's mode 1 and its TMD.

    omega_s^2 = K_11 / M_11, xi_s = C_11 / (2 omega_s M_11) (mode 1 of the host; exact for one
    mode, a mode-1 reading with several), omega_t = sqrt(k_t / m_t), zeta = c_t / (2 m_t omega_t).

    """
    host = system.host
    mass = float(host.mass_kg[0])
    omega_s = math.sqrt(float(host.stiffness_n_per_m[0, 0]) / mass)
    xi_s = float(host.damping_n_s_per_m[0, 0]) / (2.0 * omega_s * mass)
    omega_t = math.sqrt(system.tmd_stiffness_n_per_m / system.tmd_mass_kg)
    return TwoDofParameters(omega_s, xi_s, omega_t, system.tmd_damping_ratio, np.zeros((4, 4)))


def effective_mass_ratio(system: TmdModalSystem) -> float:
    """Return mu = m_t phi_1(x_t)^2 / M_1 of the design (what mode 1 sees at the station) [-]."""
    phi = float(system.station_shapes[0])
    return system.tmd_mass_kg * phi * phi / float(system.host.mass_kg[0])


def fit_tmd_decay(time_s: ArrayLike, acceleration_m_per_s2: ArrayLike,
                  last_exit_time_s: float, design: TmdModalSystem,
                  options: DecayOptions = DecayOptions(),
                  end_time_s: Optional[float] = None) -> TmdFit:
    """
    Fit the two-mode free decay after the last axle leaves and infer the TMD (T1-T3).

    Parameters
    ----------
    time_s, acceleration_m_per_s2 : array_like
        Accelerometer stamps [s] and samples [m/s^2].
    last_exit_time_s : float
        Last axle leaving the span, detector clock [s].
    design : TmdModalSystem
        The twin's design: its coupled modes start the fit and place the window, its mu and
        omega_t give the inference and the ratio's reference.
    options : DecayOptions
        ``start_periods`` (of the host's first period) and ``time_constants`` (of the lighter
        damped coupled mode) place the window; ``clock_offset_s``.
    end_time_s : float, optional
        End of the passage's data [s].

    """
    t_all = np.asarray(time_s, dtype=float)
    y_all = np.asarray(acceleration_m_per_s2, dtype=float)
    lam = coupled_modes(design)
    period = 2.0 * math.pi / design.first_circular_frequency_rad_per_s
    beat = 2.0 * math.pi / abs(lam[1].imag - lam[0].imag)
    start = last_exit_time_s + options.clock_offset_s + options.start_periods * period
    length = options.time_constants / float(np.min(-lam.real))
    end = start + length if end_time_s is None else min(start + length, end_time_s)
    inside = (t_all >= start) & (t_all <= end) & np.isfinite(y_all)
    t, y = t_all[inside] - start, y_all[inside]
    covered = float(t[-1]) if t.size else 0.0
    need = max(MIN_PERIODS * period, MIN_BEATS * beat)
    if t.size < 2 * MIN_SAMPLES or covered < need:
        return TmdFit(NOT_IDENTIFIED, window_start_s=start, window_end_s=end,
                      n_samples=int(t.size),
                      reason=f'free vibration too short to separate the deck and TMD modes: '
                             f'{t.size} samples over {covered:.3g} s after the exit (need '
                             f'{2 * MIN_SAMPLES} samples over {need:.3g} s: {MIN_BEATS:g} beat '
                             f'period(s) of the design modes {lam[0].imag / (2 * math.pi):.3f}'
                             f' and {lam[1].imag / (2 * math.pi):.3f} Hz)')
    x0 = np.zeros(9)
    for k, mode in zip((0, 4), lam):
        x0[k + 2], x0[k + 3] = -mode.real, mode.imag
    basis = _two_mode_jacobian(x0, t)[:, [0, 1, 4, 5, 8]]
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    x0[[0, 1, 4, 5, 8]] = coef
    w_lo, w_hi = 0.5 * lam[0].imag, 2.0 * lam[1].imag
    s_hi = 0.5 * lam[1].imag
    lower = [-np.inf, -np.inf, 1e-4, w_lo] * 2 + [-np.inf]
    upper = [np.inf, np.inf, s_hi, w_hi] * 2 + [np.inf]
    result = least_squares(lambda q: two_mode_model(q, t) - y, x0,
                           jac=lambda q: _two_mode_jacobian(q, t), bounds=(lower, upper),
                           x_scale='jac', xtol=1e-12, ftol=1e-12)
    s2 = float(result.fun @ result.fun) / (t.size - result.x.size)
    rms = math.sqrt(s2)
    common = {'residual_rms_m_per_s2': rms, 'window_start_s': start, 'window_end_s': end,
              'n_samples': int(t.size)}
    try:
        cov = s2 * np.linalg.inv(result.jac.T @ result.jac)
    except np.linalg.LinAlgError:
        return TmdFit(NOT_IDENTIFIED, reason='singular two-mode fit (no free vibration)',
                      **common)
    order = [2, 3, 6, 7]
    par, cov_l = result.x[order], cov[np.ix_(order, order)]
    if par[3] < par[1]:                         # by frequency
        swap = [2, 3, 0, 1]
        par, cov_l = par[swap], cov_l[np.ix_(swap, swap)]
    sig = np.sqrt(np.abs(np.diag(cov_l)))
    modes = (complex(-par[0], par[1]), complex(-par[2], par[3]))
    reason = ''
    if not result.success:
        reason = f'two-mode fit did not converge: {result.message}'
    elif any(abs(v - b) < 1e-6 * max(abs(b), 1.0) for v, b in
             ((par[0], 1e-4), (par[2], 1e-4), (par[0], s_hi), (par[2], s_hi),
              (par[1], w_lo), (par[3], w_hi))):
        reason = 'a decay rate or frequency at its bound: no two decaying modes in the window'
    elif par[3] - par[1] < RESOLVED_SIGMAS * math.hypot(sig[1], sig[3]):
        reason = (f'the two modes are not resolved: {par[1] / (2 * math.pi):.3f} and '
                  f'{par[3] / (2 * math.pi):.3f} Hz, {(par[3] - par[1]) / (2 * math.pi):.3g} '
                  f'Hz apart with 1-sigma {math.hypot(sig[1], sig[3]) / (2 * math.pi):.2g} Hz '
                  f'(noise {rms:.3g} m/s^2 RMS)')
    elif sig[0] > 0.5 * par[0] or sig[2] > 0.5 * par[2]:
        reason = (f'a decay rate is buried in the noise ({par[0]:.3g} +- {sig[0]:.2g}, '
                  f'{par[2]:.3g} +- {sig[2]:.2g} 1/s; noise {rms:.3g} m/s^2 RMS)')
    if reason:
        return TmdFit(NOT_IDENTIFIED, modes, reason=reason, **common)
    reference = design_two_dof(design)
    omega_design = reference.tmd_circular_frequency_rad_per_s
    try:
        inferred = infer_two_dof(modes, effective_mass_ratio(design), reference, cov_l)
    except ValueError as error:
        return TmdFit(NOT_IDENTIFIED, modes, reason=str(error), **common)
    sd = np.sqrt(np.abs(np.diag(inferred.covariance)))
    ratio = inferred.tmd_circular_frequency_rad_per_s / omega_design
    ratio_sigma = float(sd[2]) / omega_design
    status, reason = IDENTIFIED, ''
    if ratio_sigma > MAX_RATIO_SIGMA:
        status = NOT_IDENTIFIED
        reason = (f'TMD frequency ratio {ratio:.3f} +- {ratio_sigma:.3f}: its 1-sigma is above '
                  f'{MAX_RATIO_SIGMA:g}, too wide to say anything of the detuning (noise '
                  f'{rms:.3g} m/s^2 RMS)')
    return TmdFit(status, modes, ratio, ratio_sigma, inferred.tmd_damping_ratio, float(sd[3]),
                  inferred.deck_circular_frequency_rad_per_s / (2.0 * math.pi),
                  float(sd[0]) / (2.0 * math.pi), inferred.deck_damping_ratio, float(sd[1]),
                  reason=reason, **common)


def main(argv: Optional[list] = None) -> int:
    """
    Print the envelope's worst peak against the TMD's detuning and the 10 % / 25 % rise.

    ``python -m ved_bridge_sim.twin.tmd_identification [SCENARIO]`` (default
    config/bridge_1_tmd.yaml): all HSLM-A, 100-420 km/h at 1 km/h, detuning -10..+10 % at 0.5 %.

    """
    import argparse

    from .health import detuning_at_rise, detuning_envelope, TmdHealthOptions
    from ..config_files import resolve_config_file
    from ..physics.scenario import load_scenario
    from ..physics.sweep import envelope

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument('scenario', nargs='?', default='bridge_1_tmd.yaml')
    args = parser.parse_args(argv)
    scenario = load_scenario(resolve_config_file(args.scenario, 'scenario'))
    if scenario.tmd is None:
        raise SystemExit(f'{args.scenario}: no tmd')
    detunings = np.round(np.arange(-0.10, 0.10001, 0.005), 4)
    peaks = detuning_envelope(scenario, detunings)
    bare = envelope(scenario.without_dampers().modal_system(),
                    refine_step_kmh=None).worst('acceleration').value
    tuned = float(peaks[detunings == 0.0][0])
    print(f'# {args.scenario}: worst HSLM-A peak acceleration, 100-420 km/h; bare deck '
          f'{bare:.3f} m/s^2, tuned TMD {tuned:.3f} m/s^2')
    print(f'{"detuning %":>10} {"peak m/s^2":>10} {"rise %":>7} {"of TMD effect lost %":>20}')
    for d, peak in zip(detunings, peaks):
        lost = 100.0 * (peak - tuned) / (bare - tuned)
        print(f'{100 * d:>+10.1f} {peak:>10.3f} {100 * (peak / tuned - 1.0):>+7.1f} {lost:>20.0f}')
    options = TmdHealthOptions()
    for rise, used in ((0.10, options.warn_detuning), (0.25, options.error_detuning)):
        low = detuning_at_rise(detunings[detunings <= 0], peaks[detunings <= 0], rise)
        high = detuning_at_rise(detunings[detunings >= 0], peaks[detunings >= 0], rise)
        print(f'peak +{100 * rise:.0f} %: at detuning -{100 * low:.2f} % / +{100 * high:.2f} %'
              f' (threshold used: {100 * used:g} %)')
    return 0


__all__ = ['coupled_modes', 'design_two_dof', 'effective_mass_ratio',
           'fit_tmd_decay', 'infer_two_dof', 'MAX_RATIO_SIGMA', 'MIN_BEATS', 'RESOLVED_SIGMAS',
           'TmdFit', 'TwoDofParameters', 'two_mode_model']


if __name__ == '__main__':
    raise SystemExit(main())
