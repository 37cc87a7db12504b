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
Whether the model explains the passage, and the passage is informative enough to move the health.

Model check. The fit's residual (measured minus the fitted model over the fitted samples: the
free decay's window, or the whole passage for the joint fit) is white noise when the model's
form is the deck's. A mode the model lacks leaves a damped sinusoid in it. The test is the
periodogram of the residual (:func:`residual_power`: by FFT on the DAQ's grid, holes for
the dropouts; ``scipy.signal.lombscargle`` for stamps off a grid), normalised by the residual
variance, so that under white Gaussian noise each
ordinate is exponential with mean 1 (``scipy.stats.expon``), searched over the band from
``min_frequency_ratio`` x n0 to 0.95 x the Nyquist frequency. The largest ordinate's
false-alarm probability over the M = bandwidth x duration independent frequencies of the
band (Sidak: 1 - (1 - p)^M) is compared with ``false_alarm_probability``; below it, the
passage fails the check, with the frequency that shows the unexplained energy, the statistic
and its threshold. For the free decay the bands of +-``mode_band`` around the higher modes
the twin's scenario has are left out (their ringing is the model-form bias the twin measures
and corrects on its own model); the joint fit integrates those modes, so its residual is
tested over the whole band.

Where the energy is: the nearest odd mode (even modes have a node at mid-span) of the
scenario's beam, omega_k = k^2 omega_1 (aliased when above the Nyquist frequency, up to the
sampling rate); within
``mode_band`` of it the passage says which ``--modes`` gives the twin that mode, otherwise
that no mode of the beam is there and the joint estimator (which would fit the forced
response with the wrong form) is refused for this deck.

Informative. The documented accuracy targets (n0 within 0.05 %, xi_T within 2 %, 1 sigma)
are the thresholds: a passage whose 1-sigma exceeds either is "not informative". The health
filter (:mod:`.health`) already weights each passage by its own sigma, so an uninformative
passage still updates it, with the Kalman gain P / (P + sigma^2) that the check reports (how
far it moves the tracked xi_T towards its value). A passage that fails the model check does
not move the health.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import lombscargle
from scipy.stats import expon

from .detectors import TrainIdentification
from .identification import (DecayFit, DecayOptions, first_mode_changed, joint_window,
                             JointFit)

from ..physics.bridge import Bridge
from ..physics.modal import ModalSystem
from ..physics.scenario import Scenario
from ..physics.solver import time_history

FREE_DECAY = 'free decay'
JOINT = 'joint'


@dataclass(frozen=True)
class CheckOptions:
    """
    Thresholds of the model check and of an informative passage.

    Parameters
    ----------
    false_alarm_probability : float
        Probability that white noise alone fails the check (per passage) [-].
    min_frequency_ratio : float
        The searched band starts at this multiple of the identified n0 [-].
    mode_band : float
        Half width of a band around a mode, relative to its frequency [-].
    oversampling : int
        Periodogram frequencies per independent frequency 1 / duration [-].
    max_frequency_sigma_fraction, max_damping_sigma_fraction : float
        1-sigma of n0 and of xi_T, relative to the value, above which a passage is not
        informative (the documented targets: 0.05 % and 2 %) [-].

    """

    false_alarm_probability: float = 0.001
    min_frequency_ratio: float = 1.5
    mode_band: float = 0.1
    oversampling: int = 5
    max_frequency_sigma_fraction: float = 5e-4
    max_damping_sigma_fraction: float = 0.02

    def __post_init__(self) -> None:
        if not 0.0 < self.false_alarm_probability < 1.0:
            raise ValueError(f'false_alarm_probability must be in (0, 1), got '
                             f'{self.false_alarm_probability!r}')
        if not 1.0 < self.min_frequency_ratio < 100.0:
            raise ValueError(f'min_frequency_ratio must be in (1, 100), got '
                             f'{self.min_frequency_ratio!r}')
        if not 0.0 < self.mode_band < 0.5 or self.oversampling < 1:
            raise ValueError('mode_band must be in (0, 0.5) and oversampling >= 1')
        if not (self.max_frequency_sigma_fraction > 0.0 and self.max_damping_sigma_fraction > 0):
            raise ValueError('the informative thresholds must be positive')


@dataclass(frozen=True)
class ModelCheck:
    """
    The residual's whiteness test of one passage's fit.

    Attributes
    ----------
    passed : bool
        True: no unexplained energy above the threshold (or nothing to test: ``tested`` False).
    estimator : str
        The fit whose residual was tested: ``'free decay'`` or ``'joint'``.
    tested : bool
        False when the residual could not be tested (too few samples or no band).
    peak_frequency_hz : float
        Frequency of the periodogram's largest ordinate in the band [Hz].
    peak_statistic : float
        That ordinate over the residual variance (exponential, mean 1, under white noise) [-].
    threshold : float
        The statistic at which white noise fails with ``false_alarm_probability`` [-].
    false_alarm_probability : float
        Probability that white noise gives a peak this large anywhere in the band [-].
    n_independent_frequencies : int
        M, bandwidth x duration [-].
    band_hz : tuple of float
        The searched band [Hz].
    reason : str
        '' when passed, else what is unexplained, where, the statistic and its threshold,
        and what the twin can do about it.

    """

    passed: bool
    estimator: str
    tested: bool
    peak_frequency_hz: float = math.nan
    peak_statistic: float = math.nan
    threshold: float = math.nan
    false_alarm_probability: float = math.nan
    n_independent_frequencies: int = 0
    band_hz: tuple[float, float] = (math.nan, math.nan)
    reason: str = ''


@dataclass(frozen=True)
class Informativeness:
    """
    Whether one passage's estimate meets the accuracy targets, and its weight in the health.

    Attributes
    ----------
    informative : bool
    frequency_sigma_fraction, damping_sigma_fraction : float
        1-sigma of n0 and xi_T relative to the value [-].
    health_gain : float
        The Kalman gain the health filter gives this passage's xi_T: P / (P + sigma^2), P
        its prior variance (1: the first estimate), the share of the way the tracked xi_T
        moves to this value unless the filter rejects it as an outlier [-].
    reason : str
        'informative: ...' or 'not informative: ...'.

    """

    informative: bool
    frequency_sigma_fraction: float
    damping_sigma_fraction: float
    health_gain: float
    reason: str


@dataclass(frozen=True)
class PassageAssessment:
    """The model check and the informativeness of a passage; whether it moves the health."""

    model: ModelCheck
    information: Optional[Informativeness]
    moves_health: bool

    @property
    def reasons(self) -> tuple[str, ...]:
        """Return the lines a passage's output carries (model check first)."""
        out = [] if self.model.passed else [self.model.reason]
        if self.information is not None:
            out.append(self.information.reason)
        return tuple(out)


GRID_TOLERANCE = 0.1        # stamps within this many periods of a grid: the FFT path


def residual_power(time_s: np.ndarray, centred: np.ndarray, variance: float, step_s: float,
                   duration_s: float, low_hz: float, high_hz: float,
                   oversampling: int) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the residual's periodogram in [low_hz, high_hz], in units of its variance.

    A DAQ's stamps lie on a grid (lost samples leave holes): then the classical periodogram
    |sum r_k exp(-i w t_k)|^2 / (n var) on the grid, zero-padded ``oversampling`` times, by
    FFT (the Lomb-Scargle periodogram of evenly spaced data, to O(1/n); exponential with mean
    1 for white noise). Off a grid, ``scipy.signal.lombscargle`` at the same frequency
    spacing (O(n x frequencies): seconds for a long passage, hence the FFT path).

    """
    offsets = (time_s - time_s[0]) / step_s
    index = np.rint(offsets).astype(np.int64)
    on_grid = (np.max(np.abs(offsets - index)) <= GRID_TOLERANCE
               and np.all(np.diff(index) > 0))
    if on_grid:
        length = 1 << int(math.ceil(math.log2(oversampling * (index[-1] + 1))))
        padded = np.zeros(length)
        padded[index] = centred
        freqs = np.fft.rfftfreq(length, step_s)
        keep = (freqs >= low_hz) & (freqs <= high_hz)
        power = np.abs(np.fft.rfft(padded)[keep]) ** 2 / (centred.size * variance)
        return freqs[keep], power
    freqs = np.linspace(low_hz, high_hz,
                        int(math.ceil(oversampling * (high_hz - low_hz) * duration_s)) + 1)
    return freqs, lombscargle(time_s - time_s[0], centred, 2.0 * math.pi * freqs) / variance


def residual_periodogram_check(time_s: ArrayLike, residual_m_per_s2: ArrayLike,
                               first_frequency_hz: float, estimator: str,
                               excluded_frequencies_hz: Sequence[float] = (),
                               options: CheckOptions = CheckOptions()) -> ModelCheck:
    """
    Test a fit residual for a spectral peak above ``min_frequency_ratio`` x n0.

    Parameters
    ----------
    time_s, residual_m_per_s2 : array_like
        The fitted samples' stamps [s] and measured minus fitted [m/s^2].
    first_frequency_hz : float
        The identified n0 [Hz] (places the band).
    estimator : str
        Name of the fit (reported).
    excluded_frequencies_hz : sequence of float
        Apparent frequencies [Hz] whose +-``mode_band`` bands are not searched.
    options : CheckOptions
        Thresholds of the model check.

    """
    t = np.asarray(time_s, dtype=float)
    r = np.asarray(residual_m_per_s2, dtype=float)
    keep = np.isfinite(t) & np.isfinite(r)
    t, r = t[keep], r[keep]
    if t.size < 40:
        return ModelCheck(True, estimator, False, reason='')
    duration = float(t[-1] - t[0])
    step = float(np.median(np.diff(t)))
    low = options.min_frequency_ratio * first_frequency_hz
    high = 0.95 * 0.5 / step
    if not (duration > 0.0 and high > low):
        return ModelCheck(True, estimator, False, band_hz=(low, high))
    centred = r - r.mean()
    variance = float(centred @ centred) / (centred.size - 1)
    if not variance > 0.0:
        return ModelCheck(True, estimator, False, band_hz=(low, high))
    freqs, power = residual_power(t, centred, variance, step, duration, low, high,
                                  options.oversampling)
    inside = np.ones(freqs.size, bool)
    for f in excluded_frequencies_hz:
        inside &= np.abs(freqs - f) > options.mode_band * f
    freqs, power = freqs[inside], power[inside]
    n_independent = max(int(round(freqs.size / options.oversampling)), 1)
    if freqs.size == 0:
        return ModelCheck(True, estimator, False, band_hz=(low, high))
    k = int(np.argmax(power))
    statistic = float(power[k])
    single = float(expon.sf(statistic))
    family = -math.expm1(n_independent * math.log1p(-single)) if single < 1.0 else 1.0
    alpha = options.false_alarm_probability
    threshold = float(expon.isf(-math.expm1(math.log1p(-alpha) / n_independent)))
    passed = family >= alpha
    reason = ''
    if not passed:
        reason = (f'model check failed ({estimator}): the fit residual has unexplained energy '
                  f'at {freqs[k]:.4g} Hz ({freqs[k] / first_frequency_hz:.2f} n0): periodogram '
                  f'peak {statistic:.1f} x its noise level, above the {threshold:.1f} that white '
                  f'noise exceeds with probability {alpha:g} over {n_independent} frequencies '
                  f'in {low:.3g}-{high:.3g} Hz (p = {family:.2g})')
    return ModelCheck(passed, estimator, True, float(freqs[k]), statistic, threshold, family,
                      n_independent, (low, high), reason)


def apparent_frequency_hz(frequency_hz: float, sample_rate_hz: float) -> float:
    """Return the frequency a sampled sinusoid shows in [0, rate / 2] (aliasing) [Hz]."""
    folded = math.fmod(frequency_hz, sample_rate_hz)
    return min(folded, sample_rate_hz - folded)


def beam_mode_frequencies_hz(bridge: Bridge, first_frequency_hz: float,
                             highest_mode: int = 30) -> dict[int, float]:
    """Odd modes k >= 3 of the beam, k^2 x the identified n0 (the mid-span sees odd ones)."""
    ratio = first_frequency_hz / bridge.natural_frequency_hz(1)
    return {k: ratio * bridge.natural_frequency_hz(k) for k in range(3, highest_mode + 1, 2)}


def explain_peak(check: ModelCheck, bridge: Bridge, model_modes: int, estimator: str,
                 first_frequency_hz: float, sample_rate_hz: float,
                 options: CheckOptions = CheckOptions()) -> str:
    """
    Say what a failed check means for the twin.

    Which ``--modes`` would give it the mode, or that the joint estimator cannot represent the
    deck (one line).
    """
    modes = beam_mode_frequencies_hz(bridge, first_frequency_hz)
    f = check.peak_frequency_hz
    for k, fk in modes.items():
        if fk > sample_rate_hz:
            break                     # folded more than once: any peak would match one
        seen = apparent_frequency_hz(fk, sample_rate_hz)
        if abs(f - seen) <= options.mode_band * fk:
            alias = '' if seen == fk else f', seen aliased at {seen:.4g} Hz'
            if k > model_modes:
                return (f'the deck shows mode {k} (the beam has it at {fk:.4g} Hz{alias}), which '
                        f"the twin's {model_modes}-mode model lacks: --modes {k} gives the model "
                        f'that mode (the free decay then corrects its bias; --estimator joint '
                        f"fits the deck only as far as the design's mode {k} is the deck's, "
                        f'which this check then tests); this estimate does not move the health')
            return (f"the model's mode {k} ({fk:.4g} Hz{alias}) does not explain the energy "
                    f"there (its frequency or damping differ from the deck's); this estimate "
                    'does not move the health')
    refused = ('the joint estimator is refused for this deck' if estimator == JOINT
               else 'the joint estimator cannot represent this deck either')
    return (f"no mode of the scenario's beam is near {f:.4g} Hz (odd modes k^2 n0): {refused}; "
            'this estimate does not move the health')


def decay_residual(time_s: ArrayLike, acceleration_m_per_s2: ArrayLike,
                   fit: DecayFit) -> tuple[NDArray, NDArray]:
    """
    Stamps [s] and residual [m/s^2] of a free-decay fit over its window.

    The amplitudes and the bias are linear in the model: at the fit's optimum they are the
    linear least-squares solution at its n0 and (fitted, uncorrected) xi.

    """
    t_all = np.asarray(time_s, dtype=float)
    y_all = np.asarray(acceleration_m_per_s2, dtype=float)
    inside = ((t_all >= fit.window_start_s) & (t_all <= fit.window_end_s)
              & np.isfinite(y_all))
    t, y = t_all[inside] - fit.window_start_s, y_all[inside]
    omega = 2.0 * math.pi * fit.first_frequency_hz
    xi = fit.fitted_damping_ratio
    omega_d = omega * math.sqrt(max(1.0 - xi * xi, 0.0))
    decay = np.exp(-xi * omega * t)
    basis = np.column_stack([decay * np.cos(omega_d * t), decay * np.sin(omega_d * t),
                             np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return t + fit.window_start_s, y - basis @ coef


def joint_residual(system: ModalSystem, identification: TrainIdentification,
                   time_s: ArrayLike, acceleration_m_per_s2: ArrayLike, joint: JointFit,
                   design_frequency_hz: float, design_damping_ratio: float,
                   options: DecayOptions = DecayOptions(),
                   end_time_s: Optional[float] = None) -> tuple[NDArray, NDArray]:
    """
    Stamps [s] and residual [m/s^2] of a joint fit over the samples it fitted.

    The window and the model are :func:`.identification.fit_passage_joint`'s; the sensor bias
    (linear) is the residual's mean at the fitted other parameters.

    """
    t, y = joint_window(identification, time_s, acceleration_m_per_s2, design_frequency_hz,
                        design_damping_ratio, options, end_time_s)
    entry = identification.entry_time_s + options.clock_offset_s
    changed = first_mode_changed(system, joint.first_frequency_hz, joint.total_damping_ratio)
    history = time_history(changed, identification.train,
                           identification.speed_m_per_s * joint.speed_factor,
                           t - joint.time_shift_s)
    modelled = joint.load_scale * history.acceleration_m_per_s2
    residual = y - modelled
    return t + entry, residual - residual.mean()


def informativeness(fit: DecayFit, prior_damping_variance: float,
                    damping_process_variance: float,
                    options: CheckOptions = CheckOptions()) -> Informativeness:
    """
    Compare the passage's sigmas against the targets and the gain the health filter gives it.

    Parameters
    ----------
    fit : DecayFit
        An identified fit.
    prior_damping_variance : float
        The health filter's current variance of xi_T (inf before its first estimate) [-].
    damping_process_variance : float
        Its random-walk variance per passage [-].
    options : CheckOptions
        Thresholds of an informative passage.

    """
    f_frac = fit.first_frequency_sigma_hz / fit.first_frequency_hz
    x_frac = fit.total_damping_sigma / fit.total_damping_ratio
    prior = prior_damping_variance + damping_process_variance
    gain = 1.0 if not math.isfinite(prior) else prior / (prior + fit.total_damping_sigma ** 2)
    weight = (f'the health filter weights it by its sigma: Kalman gain {gain:.2f} on xi_T, '
              'unless held back as an outlier')
    over = []
    if x_frac > options.max_damping_sigma_fraction:
        over.append(f'sigma of xi_T {100 * x_frac:.2g} % of the value, above the '
                    f'{100 * options.max_damping_sigma_fraction:g} % a passage needs')
    if f_frac > options.max_frequency_sigma_fraction:
        over.append(f'sigma of n0 {100 * f_frac:.2g} % of the value, above the '
                    f'{100 * options.max_frequency_sigma_fraction:g} % a passage needs')
    if over:
        reason = f'not informative: {"; ".join(over)} ({weight})'
    else:
        reason = (f'informative: sigma of xi_T {100 * x_frac:.2g} %, of n0 {100 * f_frac:.2g} % '
                  f'of the value ({weight})')
    return Informativeness(not over, f_frac, x_frac, gain, reason)


def assess_passage(scenario: Scenario, identification: TrainIdentification,
                   time_s: ArrayLike, acceleration_m_per_s2: ArrayLike, fit: DecayFit,
                   joint: Optional[JointFit], design_frequency_hz: float,
                   design_damping_ratio: float, prior_damping_variance: float,
                   damping_process_variance: float, options: DecayOptions = DecayOptions(),
                   end_time_s: Optional[float] = None,
                   check_options: CheckOptions = CheckOptions()) -> PassageAssessment:
    """
    Check an identified passage's fit and its informativeness (what the twin runs).

    ``joint``: the joint fit when it is the estimator (its residual over the whole passage is
    tested), else None (the free decay's residual, the bands of the scenario's higher modes
    left out). A passage that fails the check does not move the health.

    """
    t = np.asarray(time_s, dtype=float)
    if joint is None:
        estimator = FREE_DECAY
        t_res, residual = decay_residual(t, acceleration_m_per_s2, fit)
        excluded = [f for k, f in beam_mode_frequencies_hz(
            scenario.bridge, fit.first_frequency_hz, scenario.n_modes).items()]
    else:
        estimator = JOINT
        t_res, residual = joint_residual(scenario.modal_system(), identification, t,
                                         acceleration_m_per_s2, joint, design_frequency_hz,
                                         design_damping_ratio, options, end_time_s)
        excluded = []
    rate = 1.0 / float(np.median(np.diff(t_res))) if t_res.size > 1 else math.nan
    excluded = [apparent_frequency_hz(f, rate) for f in excluded]
    check = residual_periodogram_check(t_res, residual, fit.first_frequency_hz, estimator,
                                       excluded, check_options)
    if not check.passed:
        why = explain_peak(check, scenario.bridge, scenario.n_modes, estimator,
                           fit.first_frequency_hz, rate, check_options)
        check = replace(check, reason=f'{check.reason}; {why}')
        return PassageAssessment(check, None, False)
    return PassageAssessment(check, informativeness(fit, prior_damping_variance,
                                                    damping_process_variance, check_options),
                             True)
