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
    system = updated.modal_system()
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
