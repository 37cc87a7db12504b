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
First natural frequency and total damping ratio from the free vibration after a passage.

Model. Once the last axle has left the span, the first mode of the linearised deck (Eq 4 with
Eq 8) is free: q(t) = Re S exp(lambda t), lambda = -xi omega + i omega sqrt(1 - xi^2), and its
mid-span acceleration has the same exponent. The fitted form is that exactly, plus a constant
(accelerometer bias):

    a(t) = exp(-xi omega t) (A cos(omega_d t) + B sin(omega_d t)) + c,
    omega = 2 pi n0, omega_d = omega sqrt(1 - xi^2).

Fit. ``scipy.optimize.least_squares`` (trust-region reflective, bounded xi in (0, 0.5)) on
the samples actually received (dropouts and irregular stamps need no resampling), started from
the design n0 refined by the peak of the window's zero-padded periodogram and A, B, c from a
linear least-squares fit at the design xi. Uncertainty: the Gauss-Newton covariance
s^2 (J^T J)^-1 with s^2 the residual variance. For white Gaussian noise this is the
Cramer-Rao bound of the model at the optimum, which is why it is used rather than a
periodogram or logarithmic-decrement estimate (those have no such interval and bias xi at low
amplitude); it does not see what the model leaves out.

Bias. With one mode the form is exact and the benchmark (bench/bench_identification.py,
docs/TWIN.md) finds no bias above its spread. Higher modes decay faster: the window starts
``start_periods`` first-mode periods after the exit. Sampling jitter and a clock offset only
add noise (the fit is on the sample clock and t = 0 is the window's own start). The fractional
damper (Eq 6) is not exactly exponential: the fit returns the damping of the best exponential
over the window, not the Eq 8 value at the identified frequency. :func:`model_form_bias`
measures that difference on the twin's own model (its exact noise-free response to the
identified train, fitted over the same window at the same stamps) and
:func:`with_model_form_bias` corrects the estimate by it or widens the interval by it; the
result says which (``DecayFit.bias_treatment``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from .detectors import TrainIdentification
from .prediction import predict_acceleration

from ..physics.modal import ModalModel, ModalSystem
from ..physics.scenario import Scenario
from ..physics.solver import time_history

IDENTIFIED = 'identified'
NOT_IDENTIFIED = 'not identified'
MIN_SAMPLES = 40
MIN_PERIODS = 3.0
XI_MAX = 0.5
# What the twin does with the model-form bias of xi_T: DecayFit.bias_treatment
CORRECTED = 'corrected'
WIDENED = 'widened'
EXACT_FORM = 'none (exact form)'
BIAS_TREATMENTS = ('correct', 'widen', 'off')
ESTIMATORS = ('free decay', 'joint')


@dataclass(frozen=True)
class DecayOptions:
    """
    Settings of the free-decay fit.

    Parameters
    ----------
    start_periods : float
        The window starts this many design periods after the last axle leaves [-].
    time_constants : float
        Window length in design decay time constants 1 / (xi omega) [-].
    clock_offset_s : float
        Known accelerometer minus detector clock offset [s].

    """

    start_periods: float = 1.0
    time_constants: float = 6.0
    clock_offset_s: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start_periods) and self.start_periods >= 0.0):
            raise ValueError(f'start_periods must be >= 0, got {self.start_periods!r}')
        if not (math.isfinite(self.time_constants) and self.time_constants > 0.0):
            raise ValueError(f'time_constants must be positive, got {self.time_constants!r}')


@dataclass(frozen=True)
class DecayFit:
    """
    Result of one free-decay fit (``status`` says whether the values mean anything).

    Attributes
    ----------
    first_frequency_hz, first_frequency_sigma_hz : float
        n0 and its 1-sigma [Hz].
    total_damping_ratio, total_damping_sigma : float
        xi_T and its 1-sigma [-].
    residual_rms_m_per_s2 : float
        RMS of the fit residual (the noise estimate) [m/s^2].
    window_start_s, window_end_s : float
        The fitted window on the accelerometer clock [s].
    n_samples : int
    reason : str
        Why not identified, else ''.
    model_form_bias : float
        Relative bias of the free-decay xi_T against Eq 8 at the identified frequency, from the
        twin's model (:func:`model_form_bias`); 0 where the form is exact [-].
    bias_treatment : str
        ``'corrected'`` (``total_damping_ratio`` = fitted / (1 + bias)), ``'widened'``
        (``total_damping_sigma`` = sqrt(sigma^2 + (bias xi)^2)), ``'none (exact form)'`` or
        ``'not corrected (...)'`` with the reason.
    fitted_damping_ratio, fitted_damping_sigma : float
        xi_T and its 1-sigma of the fit itself, before the treatment [-].
    method : str
        ``'free decay'`` (:func:`fit_free_decay`) or ``'joint'`` (:func:`fit_passage_joint`,
        its values in the n0 and xi_T fields; the window fields are the free decay's).

    """

    status: str
    first_frequency_hz: float = math.nan
    first_frequency_sigma_hz: float = math.nan
    total_damping_ratio: float = math.nan
    total_damping_sigma: float = math.nan
    residual_rms_m_per_s2: float = math.nan
    window_start_s: float = math.nan
    window_end_s: float = math.nan
    n_samples: int = 0
    reason: str = ''
    model_form_bias: float = 0.0
    bias_treatment: str = EXACT_FORM
    fitted_damping_ratio: float = math.nan
    fitted_damping_sigma: float = math.nan
    method: str = 'free decay'


def decay_model(params: NDArray, t: NDArray) -> NDArray:
    """a(t) = exp(-xi omega t) (A cos omega_d t + B sin omega_d t) + c; (A, B, n0, xi, c)."""
    amp_a, amp_b, n0, xi, bias = params
    omega = 2.0 * math.pi * n0
    omega_d = omega * math.sqrt(max(1.0 - xi * xi, 0.0))
    decay = np.exp(-xi * omega * t)
    return decay * (amp_a * np.cos(omega_d * t) + amp_b * np.sin(omega_d * t)) + bias


def _jacobian(params: NDArray, t: NDArray) -> NDArray:
    amp_a, amp_b, n0, xi, _ = params
    omega = 2.0 * math.pi * n0
    root = math.sqrt(1.0 - xi * xi)
    omega_d = omega * root
    decay = np.exp(-xi * omega * t)
    cos, sin = np.cos(omega_d * t), np.sin(omega_d * t)
    osc = amp_a * cos + amp_b * sin
    dosc = -amp_a * sin + amp_b * cos                      # d osc / d(omega_d t)
    d_omega = decay * (-xi * t * osc + root * t * dosc)
    d_xi = decay * (-omega * t * osc - omega * xi / root * t * dosc)
    return np.column_stack([decay * cos, decay * sin, 2.0 * math.pi * d_omega, d_xi,
                            np.ones_like(t)])


def _linear_start(t: NDArray, y: NDArray, n0: float, xi: float) -> NDArray:
    basis = _jacobian(np.array([1.0, 0.0, n0, xi, 0.0]), t)[:, [0, 1, 4]]
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return np.array([coef[0], coef[1], n0, xi, coef[2]])


PERIODOGRAM_FREQUENCIES = 401       # over +-20 % of n0
PERIODOGRAM_COARSE_PER_LOBE = 4     # coarse frequencies within 1 / (the window's length)
PERIODOGRAM_REFINE_ABOVE = 0.8      # coarse points refined: power above this x the largest


def _periodogram_power(t: NDArray, centred: NDArray, first_hz: float, step_hz: float,
                       count: int) -> NDArray:
    """|sum_n centred_n exp(-2 pi i f_k t_n)|^2 at f_k = first_hz + k step_hz, k < count."""
    # the phase row advanced by the product with exp(-2 pi i step t_n): a rounding drift of a
    # few 1e-16 per frequency (at most a few hundred), a complex product instead of an
    # exponential per frequency and stamp
    row = np.exp(-2j * math.pi * first_hz * t)
    advance = np.exp(-2j * math.pi * step_hz * t)
    power = np.empty(count)
    for k in range(count):
        power[k] = abs(np.dot(row, centred)) ** 2
        np.multiply(row, advance, out=row)
    return power


def _periodogram_peak(t: NDArray, y: NDArray, n0: float) -> float:
    """
    Frequency of the largest periodogram value within +-20 % of n0 (non-uniform stamps).

    The grid: PERIODOGRAM_FREQUENCIES frequencies f_k over 0.8-1.2 n0. The power is formed on
    every stride-th of them, a stride of at most 1 / (PERIODOGRAM_COARSE_PER_LOBE T) in
    frequency (T the window's length: the main lobe of a peak is 2 / T wide, so a coarse
    point lies within an eighth of a lobe of the largest one), then on every grid frequency
    within one stride of a coarse point near the coarse maximum: the grid's maximum, at a
    fraction of the products (a 7.8 s window of bridge 1: about 62 frequencies of the 401).
    """
    freqs = np.linspace(0.8 * n0, 1.2 * n0, PERIODOGRAM_FREQUENCIES)
    step_hz = freqs[1] - freqs[0]
    centred = (y - y.mean()).astype(complex)
    length_s = float(np.ptp(t))
    stride = 1
    if length_s > 0.0:
        stride = max(1, int(1.0 / (PERIODOGRAM_COARSE_PER_LOBE * length_s * step_hz)))
    if stride == 1:
        power = _periodogram_power(t, centred, freqs[0], step_hz, freqs.size)
        return float(freqs[int(np.argmax(power))])
    coarse = _periodogram_power(t, centred, freqs[0], stride * step_hz,
                                (freqs.size - 1) // stride + 1)
    # every coarse point within PERIODOGRAM_REFINE_ABOVE of the coarse maximum is refined:
    # the largest peak's nearest coarse point has at least sinc^2(pi / 8) = 0.95 of it
    near = np.zeros(freqs.size + 1, dtype=bool)
    for centre in stride * np.flatnonzero(coarse >= PERIODOGRAM_REFINE_ABOVE * coarse.max()):
        near[max(centre - stride, 0):min(centre + stride, freqs.size - 1) + 1] = True
    best_power, best = -1.0, 0
    edges = np.flatnonzero(np.diff(np.concatenate(([False], near))))
    for low, end in zip(edges[::2], edges[1::2]):
        fine = _periodogram_power(t, centred, freqs[low], step_hz, end - low)
        if fine.max() > best_power:
            best_power, best = float(fine.max()), int(low + np.argmax(fine))
    return float(freqs[best])


def fit_free_decay(time_s: ArrayLike, acceleration_m_per_s2: ArrayLike,
                   last_exit_time_s: float, design_frequency_hz: float,
                   design_damping_ratio: float,
                   options: DecayOptions = DecayOptions(),
                   end_time_s: Optional[float] = None) -> DecayFit:
    """
    Fit the exact free-decay form to the samples after the last axle leaves.

    Parameters
    ----------
    time_s, acceleration_m_per_s2 : array_like
        Accelerometer stamps [s] (its clock) and samples [m/s^2].
    last_exit_time_s : float
        Last axle leaving the span, detector clock [s] (from the detectors).
    design_frequency_hz, design_damping_ratio : float
        The twin's model values: they place the window and start the fit.
    options : DecayOptions
        Settings of the free-decay fit.
    end_time_s : float, optional
        End of the passage's data (the next passage's first pulse), default: all.

    """
    t_all = np.asarray(time_s, dtype=float)
    y_all = np.asarray(acceleration_m_per_s2, dtype=float)
    period = 1.0 / design_frequency_hz
    start = last_exit_time_s + options.clock_offset_s + options.start_periods * period
    length = options.time_constants / (design_damping_ratio * 2.0 * math.pi
                                       * design_frequency_hz)
    end = start + length if end_time_s is None else min(start + length, end_time_s)
    inside = (t_all >= start) & (t_all <= end) & np.isfinite(y_all)
    t, y = t_all[inside] - start, y_all[inside]
    if t.size < MIN_SAMPLES or (t[-1] if t.size else 0.0) < MIN_PERIODS * period:
        covered = t[-1] if t.size else 0.0
        return DecayFit(NOT_IDENTIFIED, window_start_s=start, window_end_s=end,
                        n_samples=int(t.size),
                        reason=f'free vibration too short: {t.size} samples over '
                               f'{covered:.3g} s after the exit (need {MIN_SAMPLES} samples '
                               f'over {MIN_PERIODS:g} periods, {MIN_PERIODS * period:.3g} s)')
    n0_start = _periodogram_peak(t, y, design_frequency_hz)
    x0 = _linear_start(t, y, n0_start, design_damping_ratio)
    lower = [-np.inf, -np.inf, 0.5 * design_frequency_hz, 1e-5, -np.inf]
    upper = [np.inf, np.inf, 2.0 * design_frequency_hz, XI_MAX, np.inf]
    result = least_squares(lambda p: decay_model(p, t) - y, x0,
                           jac=lambda p: _jacobian(p, t), bounds=(lower, upper),
                           x_scale='jac', xtol=1e-12, ftol=1e-12)
    dof = t.size - result.x.size
    s2 = float(result.fun @ result.fun) / dof
    jac = result.jac
    try:
        cov = s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return DecayFit(NOT_IDENTIFIED, window_start_s=start, window_end_s=end,
                        n_samples=int(t.size), reason='singular fit (no free vibration)')
    sigma = np.sqrt(np.abs(np.diag(cov)))
    n0, xi = float(result.x[2]), float(result.x[3])
    reason = ''
    if not result.success:
        reason = f'fit did not converge: {result.message}'
    elif xi >= XI_MAX * 0.999 or xi <= 1.001e-5:
        reason = f'damping ratio at its bound ({xi:.3g}): no decaying first mode in the window'
    elif sigma[3] > 0.5 * xi:
        reason = (f'damping ratio {xi:.3g} +- {sigma[3]:.2g}: the free vibration is buried in '
                  f'the noise ({math.sqrt(s2):.3g} m/s^2 RMS)')
    return DecayFit(NOT_IDENTIFIED if reason else IDENTIFIED, n0, float(sigma[2]), xi,
                    float(sigma[3]), math.sqrt(s2), start, end, int(t.size), reason,
                    fitted_damping_ratio=xi, fitted_damping_sigma=float(sigma[3]))


def eq8_total_damping_ratio(scenario: Scenario, frequency_hz: float) -> float:
    """
    xi_T of the first mode with Eq 8 evaluated at ``frequency_hz`` (Eq 8-10) [-].

    The scenario's linearised model with Omega = 2 pi ``frequency_hz`` and its dashpot scale
    kept (a paper calibration is not recomputed at the new Omega): the reference the free-decay
    xi_T of the fractional damper is compared with (docs/TWIN.md, benchmark table 4).

    """
    if not (math.isfinite(frequency_hz) and frequency_hz > 0.0):
        raise ValueError(f'frequency_hz must be positive, got {frequency_hz!r}')
    scale = scenario.modal_system().damping_scale
    linearisation = replace(scenario.linearisation,
                            excitation_frequency_rad_per_s=2.0 * math.pi * frequency_hz,
                            damping_scale=scale, imposed_total_damping_ratio=None)
    return replace(scenario, linearisation=linearisation).modal_system().total_damping_ratio


def form_is_exact(scenario: Scenario) -> bool:
    """Tell whether the free decay of the scenario's solver model is the fitted form exactly."""
    return scenario.model != 'fractional' and scenario.n_modes == 1


def model_form_bias(scenario: Scenario, system: ModalModel,
                    identification: TrainIdentification, time_s: ArrayLike,
                    design_frequency_hz: float, design_damping_ratio: float,
                    options: DecayOptions = DecayOptions(),
                    end_time_s: Optional[float] = None) -> tuple[float, str]:
    """
    Relative bias of the free-decay xi_T against Eq 8, measured on the twin's own model.

    The model's exact noise-free response (``system``, the scenario's solver model) to the
    identified train at the measured stamps is fitted exactly as the measurement is (same
    window, same stamps, same start); the bias is xi_fit / xi_Eq8(n0_fit) - 1 with
    :func:`eq8_total_damping_ratio` of the scenario at the model fit's own frequency for the
    fractional model, xi_fit / xi_T - 1 for a linearised one (several modes: the first mode's
    xi_T the model integrates). It depends on the model, the train, the speed and the window,
    never on the measurement.

    Returns
    -------
    (bias, reason) : (float, str)
        The bias [-] and '' or, when the model's decay cannot be fitted, nan and why.

    """
    modelled = predict_acceleration(system, identification, time_s, options.clock_offset_s)
    fit = fit_free_decay(time_s, modelled, identification.last_exit_time_s,
                         design_frequency_hz, design_damping_ratio, options, end_time_s)
    if fit.status != IDENTIFIED:
        return math.nan, f"the model's own free decay could not be fitted: {fit.reason}"
    reference = (eq8_total_damping_ratio(scenario, fit.first_frequency_hz)
                 if scenario.model == 'fractional'
                 else scenario.modal_system().total_damping_ratio)   # the xi_T it integrates
    return fit.total_damping_ratio / reference - 1.0, ''


def with_model_form_bias(fit: DecayFit, bias: float, treatment: str,
                         reason: str = '') -> DecayFit:
    """
    Return the fit with its xi_T corrected by the model-form bias, or its interval widened by it.

    ``treatment``: ``'correct'``: xi = xi_fit / (1 + bias), sigma = sigma_fit / (1 + bias);
    ``'widen'``: xi = xi_fit, sigma = sqrt(sigma_fit^2 + (bias xi_fit)^2); ``'off'``: unchanged,
    the bias still stated. A fit that is not identified is returned as it is.

    """
    if treatment not in BIAS_TREATMENTS:
        raise ValueError(f'bias treatment must be one of {BIAS_TREATMENTS}, got {treatment!r}')
    if fit.status != IDENTIFIED:
        return fit
    raw = replace(fit, fitted_damping_ratio=fit.total_damping_ratio,
                  fitted_damping_sigma=fit.total_damping_sigma)
    xi, sigma = fit.total_damping_ratio, fit.total_damping_sigma
    if not math.isfinite(bias):
        return replace(raw, model_form_bias=bias, bias_treatment=f'not corrected ({reason})')
    if treatment == 'correct':
        return replace(raw, total_damping_ratio=xi / (1.0 + bias),
                       total_damping_sigma=sigma / (1.0 + bias), model_form_bias=bias,
                       bias_treatment=CORRECTED)
    if treatment == 'widen':
        return replace(raw, total_damping_sigma=math.hypot(sigma, bias * xi),
                       model_form_bias=bias, bias_treatment=WIDENED)
    return replace(raw, model_form_bias=bias, bias_treatment='not corrected (off)')


@dataclass(frozen=True)
class JointFit:
    """
    Result of :func:`fit_passage_joint` (``status`` says whether the values mean anything).

    Attributes
    ----------
    first_frequency_hz, first_frequency_sigma_hz : float
        n0 and its 1-sigma [Hz].
    total_damping_ratio, total_damping_sigma : float
        xi_T of the first mode and its 1-sigma [-].
    load_scale : float
        Factor on the identified train's axle loads [-].
    time_shift_s : float
        Shift of the measurement against the model beyond the given clock offset [s].
    speed_factor : float
        Factor on the identified speed [-].
    residual_rms_m_per_s2 : float
    n_samples : int
    reason : str

    """

    status: str
    first_frequency_hz: float = math.nan
    first_frequency_sigma_hz: float = math.nan
    total_damping_ratio: float = math.nan
    total_damping_sigma: float = math.nan
    load_scale: float = math.nan
    time_shift_s: float = math.nan
    speed_factor: float = math.nan
    residual_rms_m_per_s2: float = math.nan
    n_samples: int = 0
    reason: str = ''


def first_mode_changed(system: ModalSystem, frequency_hz: float,
                       damping_ratio: float) -> ModalSystem:
    """Get the modal model with mode 1's K_11 = omega^2 M and C_11 = 2 xi omega M (Eq 5b, 10)."""
    omega = 2.0 * math.pi * frequency_hz
    mass = float(system.mass_kg[0])
    stiffness = system.stiffness_n_per_m.copy()
    damping = system.damping_n_s_per_m.copy()
    stiffness[0, 0] = omega * omega * mass
    damping[0, 0] = 2.0 * damping_ratio * omega * mass
    return ModalSystem(system.bridge, system.n_modes, system.mass_kg, damping, stiffness)


def joint_window(identification: TrainIdentification, time_s: ArrayLike,
                 acceleration_m_per_s2: ArrayLike, design_frequency_hz: float,
                 design_damping_ratio: float, options: DecayOptions = DecayOptions(),
                 end_time_s: Optional[float] = None) -> tuple[NDArray, NDArray]:
    """
    Return the samples the joint fit takes: times [s] from the first axle's entry, acceleration.

    From 1 s before the first entry to the end of the free-decay window (``start_periods``
    periods and ``time_constants`` design decay time constants after the last exit), finite
    samples only, no later than ``end_time_s``.

    """
    t_all = np.asarray(time_s, dtype=float)
    y_all = np.asarray(acceleration_m_per_s2, dtype=float)
    period = 1.0 / design_frequency_hz
    entry = identification.entry_time_s + options.clock_offset_s
    end = (identification.last_exit_time_s + options.clock_offset_s
           + options.start_periods * period
           + options.time_constants / (design_damping_ratio * 2.0 * math.pi
                                       * design_frequency_hz))
    if end_time_s is not None:
        end = min(end, end_time_s)
    inside = (t_all >= entry - 1.0) & (t_all <= end) & np.isfinite(y_all)
    return t_all[inside] - entry, y_all[inside]


def fit_passage_joint(system: ModalSystem, identification: TrainIdentification,
                      time_s: ArrayLike, acceleration_m_per_s2: ArrayLike,
                      design_frequency_hz: float, design_damping_ratio: float,
                      options: DecayOptions = DecayOptions(),
                      end_time_s: Optional[float] = None,
                      start: Optional[DecayFit] = None) -> JointFit:
    """
    n0 and xi_T from the whole passage (forced and free) through the exact solver.

    The model is the twin's linear modal model with its first mode's frequency and damping
    the unknowns (:func:`first_mode_changed`), driven by the identified train with a common
    load factor, a speed factor and a time shift free, plus a sensor bias: six parameters,
    fitted by ``scipy.optimize.least_squares`` (trust-region reflective, bounded, finite-
    difference Jacobian) to every received sample from 1 s before the first axle enters to
    the end of the free-decay window; the 1-sigma is s^2 (J^T J)^-1 as for the free decay.

    It uses the forced response, which the free decay leaves out, and so it depends on what
    the model gets right there: the loads (one factor for all axles), the constant speed and
    the modes. The benchmark (table 5) finds it meets the targets where the model's form is
    the truth's and biased (xi_T by up to 10 %) when the deck has modes the model has not;
    it is an option beside the free decay, not its replacement. ``start``: the free-decay fit
    to start from (default the design).

    """
    if identification.train is None:
        return JointFit(NOT_IDENTIFIED, reason=f'no train: {identification.summary()}')
    t, y = joint_window(identification, time_s, acceleration_m_per_s2, design_frequency_hz,
                        design_damping_ratio, options, end_time_s)
    if t.size < 10 * MIN_SAMPLES:
        return JointFit(NOT_IDENTIFIED, n_samples=int(t.size),
                        reason=f'passage too short for the joint fit: {t.size} samples')
    train, speed = identification.train, identification.speed_m_per_s
    n0_start, xi_start = design_frequency_hz, design_damping_ratio
    if start is not None and start.status == IDENTIFIED:
        n0_start, xi_start = start.first_frequency_hz, start.total_damping_ratio

    def model(p: NDArray) -> NDArray:
        n0, xi, scale, bias, shift, factor = p
        history = time_history(first_mode_changed(system, n0, xi), train, speed * factor,
                               t - shift)
        return scale * history.acceleration_m_per_s2 + bias

    x0 = np.array([n0_start, xi_start, 1.0, 0.0, 0.0, 1.0])
    lower = [0.5 * design_frequency_hz, 1e-5, 0.5, -np.inf, -0.05, 0.9]
    upper = [2.0 * design_frequency_hz, XI_MAX, 2.0, np.inf, 0.05, 1.1]
    result = least_squares(lambda p: model(p) - y, x0, bounds=(lower, upper),
                           x_scale=[1e-3 * n0_start, 1e-3, 1e-2, 1e-3, 1e-4, 1e-4],
                           diff_step=1e-7, xtol=1e-10, ftol=1e-10)
    dof = t.size - result.x.size
    s2 = float(result.fun @ result.fun) / dof
    try:
        cov = s2 * np.linalg.inv(result.jac.T @ result.jac)
    except np.linalg.LinAlgError:
        return JointFit(NOT_IDENTIFIED, n_samples=int(t.size), reason='singular joint fit')
    sigma = np.sqrt(np.abs(np.diag(cov)))
    n0, xi, scale, _, shift, factor = (float(v) for v in result.x)
    reason = ''
    if not result.success:
        reason = f'joint fit did not converge: {result.message}'
    elif xi >= XI_MAX * 0.999 or xi <= 1.001e-5:
        reason = f'damping ratio at its bound ({xi:.3g})'
    elif any(abs(result.x[k] - bound[k]) < 1e-6 for k in (2, 4, 5) for bound in (lower, upper)):
        reason = (f'load factor {scale:.3g}, time shift {shift:.3g} s or speed factor '
                  f'{factor:.4g} at its bound: the model does not fit this passage')
    return JointFit(NOT_IDENTIFIED if reason else IDENTIFIED, n0, float(sigma[0]), xi,
                    float(sigma[1]), scale, shift, factor, math.sqrt(s2), int(t.size), reason)


def joint_as_decay_fit(free: DecayFit, joint: JointFit) -> DecayFit:
    """Return the joint fit's n0 and xi_T in a :class:`DecayFit` (what the health takes)."""
    if joint.status != IDENTIFIED:
        return replace(free, status=NOT_IDENTIFIED, method='joint',
                       reason=f'joint fit: {joint.reason}')
    return replace(free, first_frequency_hz=joint.first_frequency_hz,
                   first_frequency_sigma_hz=joint.first_frequency_sigma_hz,
                   total_damping_ratio=joint.total_damping_ratio,
                   total_damping_sigma=joint.total_damping_sigma,
                   residual_rms_m_per_s2=joint.residual_rms_m_per_s2,
                   fitted_damping_ratio=joint.total_damping_ratio,
                   fitted_damping_sigma=joint.total_damping_sigma, model_form_bias=math.nan,
                   bias_treatment="not corrected (joint fit: the model's form is assumed)",
                   method='joint')
