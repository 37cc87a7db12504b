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
Damper health: n0 and xi_T tracked over passages, a level with hysteresis, predicted compliance.

Filter (per parameter, scalar Kalman): the state is the parameter, a random walk between
passages, x_k = x_{k-1} + w_k, w ~ N(0, q) (q = (``drift_per_passage`` x design value)^2); the
measurement is the passage's fit, z_k = x_k + v_k, v ~ N(0, sigma_k^2) with sigma_k the fit's
own 1-sigma. A measurement whose innovation exceeds ``outlier_sigmas`` x sqrt(P + sigma_k^2)
is rejected (counted); after ``reset_after`` rejections in a row the filter restarts from the
latest measurement (a real step, not an outlier).

Level, from the loss of the added damping L = 1 - (xi_T - xi_b) / (xi_T,design - xi_b) and
the frequency shift |n0 / n0,design - 1|: WARN when L exceeds ``warn_loss`` (or the shift
``warn_frequency_shift``), ERROR when L exceeds ``error_loss`` (``error_frequency_shift``);
a level is left downwards only when the value falls ``hysteresis`` below its threshold.
While the latest estimate is held back as an outlier the level is at least WARN (the
measurement disagrees with the tracked value, and the message says so). Before the first
accepted estimate the level is STALE.

TMD health (:class:`TmdHealth`): the TMD's frequency ratio f_tmd / f_design and its damping
ratio zeta_t, each with the same scalar Kalman filter, from the two-mode fit
(:mod:`.tmd_identification`); the level from the detuning |f_tmd / f_design - 1| against
``TmdHealthOptions`` thresholds, which are the detunings at which the envelope's worst peak
acceleration rises by 10 % (WARN) and 25 % (ERROR) above the tuned TMD's
(:func:`detuning_envelope`, :func:`detuning_at_rise`; figures in docs/TWIN.md).

Predicted compliance: the envelope (:func:`ved_bridge_sim.physics.sweep.envelope`, all HSLM-A,
the line's speed range) of the twin's model with xi_T imposed at the estimate (Linearisation
``imposed_total_damping_ratio``) and the deck frequency moved to the estimated n0.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Optional, Sequence

import numpy as np

from ..contract import LEVEL_NAMES
from ..physics import eurocode
from ..physics.modal import ModalModel
from ..physics.scenario import Scenario
from ..physics.sweep import envelope
from ..physics.trains import Train

OK, WARN, ERROR, STALE = (LEVEL_NAMES[k] for k in range(4))


@dataclass(frozen=True)
class HealthOptions:
    """Filter and thresholds (fractions, see the module docstring)."""

    drift_per_passage: float = 0.01
    outlier_sigmas: float = 4.0
    reset_after: int = 3
    warn_loss: float = 0.15
    error_loss: float = 0.30
    warn_frequency_shift: float = 0.03
    error_frequency_shift: float = 0.06
    hysteresis: float = 0.05

    def __post_init__(self) -> None:
        if not 0.0 < self.warn_loss < self.error_loss < 1.0:
            raise ValueError(f'need 0 < warn_loss < error_loss < 1, got {self.warn_loss!r}, '
                             f'{self.error_loss!r}')
        if not 0.0 < self.warn_frequency_shift < self.error_frequency_shift:
            raise ValueError('need 0 < warn_frequency_shift < error_frequency_shift')
        if not 0.0 <= self.hysteresis < self.warn_loss:
            raise ValueError(f'hysteresis must be in [0, warn_loss), got {self.hysteresis!r}')
        if self.reset_after < 1 or self.outlier_sigmas <= 0 or self.drift_per_passage < 0:
            raise ValueError('reset_after >= 1, outlier_sigmas > 0, drift_per_passage >= 0')


class ScalarKalman:
    """Random-walk Kalman filter of one parameter with innovation-gated outlier rejection."""

    def __init__(self, process_variance: float, outlier_sigmas: float, reset_after: int) -> None:
        self.process_variance = process_variance
        self.outlier_sigmas = outlier_sigmas
        self.reset_after = reset_after
        self.estimate = math.nan
        self.variance = math.inf
        self.rejected = 0
        self.rejected_in_a_row = 0

    @property
    def sigma(self) -> float:
        """1-sigma of the estimate."""
        return math.sqrt(self.variance)

    def update(self, value: float, sigma: float) -> bool:
        """Fold in one measurement; False if rejected as an outlier."""
        if not (math.isfinite(value) and math.isfinite(sigma) and sigma > 0.0):
            return False
        if not math.isfinite(self.estimate):
            self.estimate, self.variance = value, sigma ** 2
            return True
        prior = self.variance + self.process_variance
        innovation = value - self.estimate
        if abs(innovation) > self.outlier_sigmas * math.sqrt(prior + sigma ** 2):
            self.rejected += 1
            self.rejected_in_a_row += 1
            if self.rejected_in_a_row >= self.reset_after:
                self.estimate, self.variance = value, sigma ** 2
                self.rejected_in_a_row = 0
                return True
            self.variance = prior
            return False
        gain = prior / (prior + sigma ** 2)
        self.estimate += gain * innovation
        self.variance = (1.0 - gain) * prior
        self.rejected_in_a_row = 0
        return True


def _rank(level: str) -> int:
    return {OK: 0, WARN: 1, ERROR: 2, STALE: -1}[level]


def hysteresis_level(current: str, value: float, warn: float, error: float,
                     band: float) -> str:
    """
    OK / WARN / ERROR of ``value`` against two thresholds, left downwards only ``band`` below.

    Up: value > warn -> WARN, value > error -> ERROR. Down: from ERROR to WARN only below
    error - band, from WARN to OK only below warn - band.

    """
    if value > error:
        return ERROR
    if current == ERROR and value > error - band:
        return ERROR
    if value > warn:
        return WARN
    if current in (WARN, ERROR) and value > warn - band:
        return WARN
    return OK


@dataclass(frozen=True)
class HealthState:
    """The tracked estimates and the level after a passage."""

    level: str
    first_frequency_hz: float
    first_frequency_sigma_hz: float
    total_damping_ratio: float
    total_damping_sigma: float
    added_damping_loss: float
    frequency_shift: float
    accepted: bool
    rejected_total: int
    message: str


class DamperHealth:
    """
    n0 and xi_T over passages against the design, with a hysteresis level.

    Parameters
    ----------
    design_frequency_hz, design_damping_ratio, structural_damping_ratio : float
        The scenario's n0, xi_T and xi_b (the design values).

    """

    def __init__(self, design_frequency_hz: float, design_damping_ratio: float,
                 structural_damping_ratio: float,
                 options: HealthOptions = HealthOptions()) -> None:
        if not design_damping_ratio > structural_damping_ratio:
            raise ValueError(f'design xi_T {design_damping_ratio!r} must exceed the structural '
                             f'xi_b {structural_damping_ratio!r} (no added damping to track)')
        self.design_frequency_hz = design_frequency_hz
        self.design_damping_ratio = design_damping_ratio
        self.structural_damping_ratio = structural_damping_ratio
        self.options = options
        q = options.drift_per_passage
        self.frequency = ScalarKalman((q * design_frequency_hz) ** 2, options.outlier_sigmas,
                                      options.reset_after)
        self.damping = ScalarKalman((q * design_damping_ratio) ** 2, options.outlier_sigmas,
                                    options.reset_after)
        self.loss_level = STALE
        self.frequency_level = STALE

    def update(self, frequency_hz: float, frequency_sigma_hz: float, damping_ratio: float,
               damping_sigma: float) -> HealthState:
        """Fold in one passage's identification and return the new state."""
        accepted_f = self.frequency.update(frequency_hz, frequency_sigma_hz)
        accepted_d = self.damping.update(damping_ratio, damping_sigma)
        return self.state(accepted_f and accepted_d)

    def state(self, accepted: bool = False) -> HealthState:
        """Return the current state, its levels recomputed from the estimates."""
        opt = self.options
        if not math.isfinite(self.damping.estimate):
            return HealthState(STALE, math.nan, math.nan, math.nan, math.nan, math.nan,
                               math.nan, False, 0, 'no identified passage yet')
        added_design = self.design_damping_ratio - self.structural_damping_ratio
        loss = 1.0 - (self.damping.estimate - self.structural_damping_ratio) / added_design
        shift = abs(self.frequency.estimate / self.design_frequency_hz - 1.0)
        self.loss_level = hysteresis_level(self.loss_level, loss, opt.warn_loss,
                                           opt.error_loss, opt.hysteresis)
        self.frequency_level = hysteresis_level(
            self.frequency_level, shift, opt.warn_frequency_shift, opt.error_frequency_shift,
            opt.hysteresis * opt.warn_frequency_shift / opt.warn_loss)
        level = max(self.loss_level, self.frequency_level, key=_rank)
        pending = max(self.damping.rejected_in_a_row, self.frequency.rejected_in_a_row)
        message = (f'added damping lost {100 * loss:.0f} % (xi_T {100 * self.damping.estimate:.2f}'
                   f' +- {100 * self.damping.sigma:.2f} %, design '
                   f'{100 * self.design_damping_ratio:.2f} %); n0 {self.frequency.estimate:.4f} '
                   f'Hz ({100 * shift:.2f} % from design)')
        if pending:
            # an estimate the filter rejected disagrees with the tracked value: say so
            level = max(level, WARN, key=_rank)
            message += (f'; the last {pending} estimate(s) rejected as outliers (a change is '
                        f'accepted after {opt.reset_after} in a row)')
        return HealthState(level, self.frequency.estimate, self.frequency.sigma,
                           self.damping.estimate, self.damping.sigma, loss, shift, accepted,
                           self.frequency.rejected + self.damping.rejected, message)


@dataclass(frozen=True)
class TmdHealthOptions:
    """
    Filter and thresholds of the TMD's health.

    Parameters
    ----------
    drift_per_passage : float
        Random walk of the frequency ratio per passage (and of zeta_t, relative) [-].
    outlier_sigmas, reset_after : float, int
        As :class:`HealthOptions`.
    warn_detuning, error_detuning : float
        |f_tmd / f_design - 1| above which the level is WARN / ERROR [-]. The defaults are
        config/bridge_1_tmd.yaml's: the envelope's worst peak (all HSLM-A, 100-420 km/h)
        rises by 10 % at a detuning of -1.36 % and by 25 % at -3.27 % (the nearer side, the
        TMD too soft; +3.4 % and +5.4 % too stiff; :func:`detuning_at_rise`, docs/TWIN.md),
        rounded to 1.4 % and 3.3 %.
    hysteresis : float
        A level is left downwards only this far below its threshold [-].

    """

    drift_per_passage: float = 0.005
    outlier_sigmas: float = 4.0
    reset_after: int = 3
    warn_detuning: float = 0.014
    error_detuning: float = 0.033
    hysteresis: float = 0.005

    def __post_init__(self) -> None:
        if not 0.0 < self.warn_detuning < self.error_detuning < 1.0:
            raise ValueError(f'need 0 < warn_detuning < error_detuning < 1, got '
                             f'{self.warn_detuning!r}, {self.error_detuning!r}')
        if not 0.0 <= self.hysteresis < self.warn_detuning:
            raise ValueError(f'hysteresis must be in [0, warn_detuning), got '
                             f'{self.hysteresis!r}')
        if self.reset_after < 1 or self.outlier_sigmas <= 0 or self.drift_per_passage < 0:
            raise ValueError('reset_after >= 1, outlier_sigmas > 0, drift_per_passage >= 0')


@dataclass(frozen=True)
class TmdHealthState:
    """The tracked TMD estimates and the level after a passage."""

    level: str
    frequency_ratio: float
    frequency_ratio_sigma: float
    tmd_damping_ratio: float
    tmd_damping_sigma: float
    detuning: float
    accepted: bool
    rejected_total: int
    message: str


class TmdHealth:
    """
    The TMD's frequency ratio f_tmd / f_design and damping ratio over passages, with a level.

    Parameters
    ----------
    design_damping_ratio : float
        zeta_t of the design [-] (the ratio's design value is 1).
    options : TmdHealthOptions

    """

    def __init__(self, design_damping_ratio: float,
                 options: TmdHealthOptions = TmdHealthOptions()) -> None:
        if not (math.isfinite(design_damping_ratio) and design_damping_ratio > 0.0):
            raise ValueError(f'design_damping_ratio must be positive, got '
                             f'{design_damping_ratio!r}')
        self.design_damping_ratio = design_damping_ratio
        self.options = options
        q = options.drift_per_passage
        self.ratio = ScalarKalman(q * q, options.outlier_sigmas, options.reset_after)
        self.damping = ScalarKalman((q * design_damping_ratio) ** 2, options.outlier_sigmas,
                                    options.reset_after)
        self.level = STALE

    def update(self, frequency_ratio: float, frequency_ratio_sigma: float,
               damping_ratio: float, damping_sigma: float) -> TmdHealthState:
        """Fold in one passage's TMD identification and return the new state."""
        accepted_f = self.ratio.update(frequency_ratio, frequency_ratio_sigma)
        accepted_d = self.damping.update(damping_ratio, damping_sigma)
        return self.state(accepted_f and accepted_d)

    def state(self, accepted: bool = False) -> TmdHealthState:
        """Return the current state, its level recomputed from the estimates."""
        opt = self.options
        if not math.isfinite(self.ratio.estimate):
            return TmdHealthState(STALE, math.nan, math.nan, math.nan, math.nan, math.nan,
                                  False, 0, 'no identified TMD yet')
        detuning = abs(self.ratio.estimate - 1.0)
        self.level = hysteresis_level(self.level, detuning, opt.warn_detuning,
                                      opt.error_detuning, opt.hysteresis)
        level = self.level
        message = (f'TMD detuned {100 * (self.ratio.estimate - 1.0):+.1f} % (f_tmd/f_design '
                   f'{self.ratio.estimate:.4f} +- {self.ratio.sigma:.4f}; WARN above '
                   f'{100 * opt.warn_detuning:g} %, ERROR above {100 * opt.error_detuning:g} %)'
                   f', zeta_t {100 * self.damping.estimate:.2f} +- '
                   f'{100 * self.damping.sigma:.2f} % (design '
                   f'{100 * self.design_damping_ratio:.2f} %)')
        pending = max(self.ratio.rejected_in_a_row, self.damping.rejected_in_a_row)
        if pending:
            level = max(level, WARN, key=_rank)
            message += (f'; the last {pending} estimate(s) rejected as outliers (a change is '
                        f'accepted after {opt.reset_after} in a row)')
        return TmdHealthState(level, self.ratio.estimate, self.ratio.sigma,
                              self.damping.estimate, self.damping.sigma, detuning, accepted,
                              self.ratio.rejected + self.damping.rejected, message)


def detuned_tmd_scenario(scenario: Scenario, frequency_ratio: float,
                         damping_ratio: Optional[float] = None) -> Scenario:
    """
    Return ``scenario`` with its TMD at f_tmd / f_design = ``frequency_ratio`` (and zeta_t).

    ``damping_ratio``: the TMD's zeta_t [-], default the design's.

    """
    if scenario.tmd is None:
        raise ValueError('the scenario has no tmd')
    f, zeta = scenario.tmd.ratios(scenario.bridge)
    return replace(scenario, tmd=scenario.tmd.with_tuning(
        f * frequency_ratio, zeta if damping_ratio is None else damping_ratio))


def detuning_envelope(scenario: Scenario, detunings: Sequence[float],
                      speeds_kmh: Optional[Sequence[float]] = None,
                      trains: Optional[Sequence[Train]] = None) -> np.ndarray:
    """
    Return the envelope's worst peak acceleration [m/s^2] with the TMD detuned by each value.

    Detuning d: f_tmd = (1 + d) f_design, zeta_t the design's; the envelope of all HSLM-A
    (or ``trains``) over ``speeds_kmh`` (default 100-420 km/h at 1 km/h), on the grid.

    """
    speeds = None if speeds_kmh is None else np.asarray(speeds_kmh, dtype=float)
    return np.array([envelope(detuned_tmd_scenario(scenario, 1.0 + d).modal_system(), trains,
                              speeds, refine_step_kmh=None).worst('acceleration').value
                     for d in detunings])


def detuning_at_rise(detunings: Sequence[float], peaks_m_per_s2: Sequence[float],
                     rise: float) -> float:
    """
    Return the smallest |d| at which the peak has risen by ``rise`` over the peak at d = 0.

    Linear interpolation between grid points on each side of 0; the nearer side counts.
    ``detunings`` must contain 0; nan if the rise is not reached on either side.

    """
    d = np.asarray(detunings, dtype=float)
    peaks = np.asarray(peaks_m_per_s2, dtype=float)
    order = np.argsort(d)
    d, peaks = d[order], peaks[order]
    zero = np.flatnonzero(d == 0.0)
    if zero.size != 1:
        raise ValueError('detunings must contain 0 once')
    target = (1.0 + rise) * peaks[zero[0]]
    found = []
    for side in (slice(zero[0], None), slice(zero[0], None, -1) if zero[0] else slice(0, 1)):
        ds, ps = d[side], peaks[side]
        above = np.flatnonzero(ps >= target)
        if above.size and above[0] > 0:
            k = above[0]
            frac = (target - ps[k - 1]) / (ps[k] - ps[k - 1])
            found.append(abs(ds[k - 1] + frac * (ds[k] - ds[k - 1])))
    return min(found) if found else math.nan


@dataclass(frozen=True)
class PredictedCompliance:
    """The envelope at the identified parameters: the worst train and its critical speed."""

    total_damping_ratio: float
    first_frequency_hz: float
    limit_m_per_s2: float
    worst_train: str
    worst_peak_m_per_s2: float
    worst_speed_kmh: float
    exceeding: tuple[tuple[str, float], ...]     # (train, lowest speed above the limit [km/h])

    def sentence(self) -> str:
        """'at the identified damping, HSLM-Ax exceeds 3.5 m/s^2 above V km/h' (or passes)."""
        head = (f'at the identified damping (xi_T {100 * self.total_damping_ratio:.2f} %, n0 '
                f'{self.first_frequency_hz:.3f} Hz)')
        if not self.exceeding:
            return (f'{head}, every HSLM-A train stays below {self.limit_m_per_s2:g} m/s^2 '
                    f'(worst {self.worst_train}: {self.worst_peak_m_per_s2:.2f} m/s^2 at '
                    f'{self.worst_speed_kmh:.0f} km/h)')
        train, speed = min(self.exceeding, key=lambda e: e[1])
        return (f'{head}, {train} exceeds {self.limit_m_per_s2:g} m/s^2 above {speed:.0f} km/h'
                f' ({len(self.exceeding)} train(s) exceed; worst {self.worst_train}: '
                f'{self.worst_peak_m_per_s2:.2f} m/s^2 at {self.worst_speed_kmh:.0f} km/h)')


def updated_scenario(scenario: Scenario, total_damping_ratio: float,
                     first_frequency_hz: Optional[float] = None) -> Scenario:
    """Return the twin's scenario with xi_T imposed and the first frequency moved to n0 [Hz]."""
    bridge = scenario.bridge
    if first_frequency_hz is not None:
        model = scenario.modal_system()
        added_k_per_m = (model.first_circular_frequency_rad_per_s ** 2
                         - bridge.circular_frequency_rad_per_s(1) ** 2)   # P^T K_D P / M
        omega = math.sqrt((2.0 * math.pi * first_frequency_hz) ** 2 - added_k_per_m)
        bridge = replace(bridge, first_circular_frequency_rad_per_s=omega)
    if scenario.retrofit is None:
        return replace(scenario, bridge=bridge.with_damping_ratio(total_damping_ratio))
    lin = replace(scenario.linearisation, imposed_total_damping_ratio=total_damping_ratio)
    return replace(scenario, bridge=bridge, linearisation=lin)


def predicted_tmd_compliance(scenario: Scenario, frequency_ratio: float,
                             damping_ratio: float,
                             speeds_kmh: Optional[Sequence[float]] = None,
                             track_form: str = 'ballasted') -> PredictedCompliance:
    """
    Re-run the envelope with the TMD at the tracked frequency ratio and damping ratio.

    The fields ``total_damping_ratio`` and ``first_frequency_hz`` are the coupled system's
    (the lighter damped of its two modes near the deck's, the host's n0).

    """
    system = detuned_tmd_scenario(scenario, frequency_ratio, damping_ratio).modal_system()
    return _compliance_of(system, speeds_kmh, None, track_form)


def predicted_compliance(scenario: Scenario, total_damping_ratio: float,
                         first_frequency_hz: Optional[float] = None,
                         speeds_kmh: Optional[Sequence[float]] = None,
                         trains: Optional[Sequence[Train]] = None,
                         track_form: str = 'ballasted') -> PredictedCompliance:
    """
    Re-run the envelope at the identified parameters (linearised model, Eq 8).

    ``speeds_kmh``: the line's speed range (default 100-420 km/h at 1 km/h).

    """
    updated = updated_scenario(scenario, total_damping_ratio, first_frequency_hz)
    return _compliance_of(updated.modal_system(), speeds_kmh, trains, track_form)


def _compliance_of(system: ModalModel, speeds_kmh: Optional[Sequence[float]],
                   trains: Optional[Sequence[Train]], track_form: str) -> PredictedCompliance:
    result = envelope(system, trains, None if speeds_kmh is None else np.asarray(speeds_kmh),
                      refine_step_kmh=None)
    limit = eurocode.acceleration_limit_m_per_s2(track_form)
    peaks = result.peaks.peak_acceleration_m_per_s2
    exceeding = []
    for k, name in enumerate(result.train_names):
        above = np.flatnonzero(peaks[k] > limit)
        if above.size:
            exceeding.append((name, float(result.speeds_kmh[above[0]])))
    worst = result.worst('acceleration')
    return PredictedCompliance(system.total_damping_ratio, system.first_frequency_hz, limit,
                               worst.train, worst.value, worst.speed_kmh, tuple(exceeding))
