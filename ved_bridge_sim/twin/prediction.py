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
The model's prediction beside the measurement: the exact solver driven by the identified train.

The prediction is :func:`ved_bridge_sim.physics.solver.time_history` of the twin's system (the
scenario's ``solver_system()``: linearised or fractional) for the identified train and speed,
at the measured stamps moved onto the detector clock (stamp - clock offset - entry time). The
residual per passage: RMS of measured - predicted, the ratio of the peaks (measured /
predicted) and the timing offset, the shift tau that minimises sum (a_meas(t) -
a_pred(t - tau))^2 (a bounded Brent search around the best of a grid), which measures the
accelerometer's clock offset against the detectors. Where a mid-span displacement is measured
as well (same DAQ clock), :func:`check_displacement` sets the predicted displacement beside it
at the same offset: residual RMS, measured and predicted peaks and the measured peak against
L/600 (EN 1990 A2.4.4.2.3(1), as the paper uses it).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from .detectors import TrainIdentification

from ..physics.eurocode import displacement_limit_m
from ..physics.modal import ModalModel
from ..physics.solver import time_history, TimeHistory

OFFSET_SEARCH_S = 0.1
OFFSET_GRID = 41


@dataclass(frozen=True, eq=False)
class Prediction:
    """
    Predicted mid-span acceleration at the measured stamps, and the residual.

    Attributes
    ----------
    time_s : ndarray
        The measured stamps (accelerometer clock) [s].
    predicted_m_per_s2 : ndarray
        Prediction, positive downwards [m/s^2].
    residual_rms_m_per_s2 : float
    measured_peak_m_per_s2, predicted_peak_m_per_s2 : float
    peak_ratio : float
        measured / predicted peak [-].
    timing_offset_s : float
        Shift of the measurement against the prediction that fits best [s] (positive: the
        measurement is late).

    """

    time_s: NDArray[np.float64]
    predicted_m_per_s2: NDArray[np.float64]
    residual_rms_m_per_s2: float
    measured_peak_m_per_s2: float
    predicted_peak_m_per_s2: float
    peak_ratio: float
    timing_offset_s: float


@dataclass(frozen=True, eq=False)
class DisplacementCheck:
    """
    Measured mid-span displacement beside the prediction, and the L/600 check of its peak.

    Attributes
    ----------
    n_samples : int
    residual_rms_m : float
        RMS of measured - predicted [m].
    measured_peak_m, predicted_peak_m : float
        Largest |displacement| [m].
    peak_ratio : float
        measured / predicted peak [-].
    limit_m : float
        L / 600 [m] (EN 1990 A2.4.4.2.3(1)).
    within_limit : bool
        The measured peak is at most the limit.

    """

    n_samples: int
    residual_rms_m: float
    measured_peak_m: float
    predicted_peak_m: float
    peak_ratio: float
    limit_m: float
    within_limit: bool


def _history(system: ModalModel, identification: TrainIdentification, time_s: ArrayLike,
             clock_offset_s: float) -> TimeHistory:
    if identification.train is None:
        raise ValueError(f'no train to predict with: {identification.summary()}')
    t = np.asarray(time_s, dtype=float) - clock_offset_s - identification.entry_time_s
    return time_history(system, identification.train, identification.speed_m_per_s, t)


def predict_acceleration(system: ModalModel, identification: TrainIdentification,
                         time_s: ArrayLike, clock_offset_s: float = 0.0) -> NDArray[np.float64]:
    """Predict the exact mid-span acceleration at accelerometer stamps ``time_s`` [m/s^2]."""
    return _history(system, identification, time_s, clock_offset_s).acceleration_m_per_s2


def predict_displacement(system: ModalModel, identification: TrainIdentification,
                         time_s: ArrayLike, clock_offset_s: float = 0.0) -> NDArray[np.float64]:
    """Predict the exact mid-span displacement (positive downwards) at stamps ``time_s`` [m]."""
    return _history(system, identification, time_s, clock_offset_s).displacement_m


def check_displacement(system: ModalModel, identification: TrainIdentification,
                       time_s: ArrayLike, measured_m: ArrayLike,
                       clock_offset_s: float = 0.0) -> DisplacementCheck:
    """Check the displacement residual and peaks of a passage, the measured peak against L/600."""
    t = np.asarray(time_s, dtype=float)
    measured = np.asarray(measured_m, dtype=float)
    if t.shape != measured.shape or t.size == 0:
        raise ValueError(f'displacement needs as many stamps as samples, at least one; got '
                         f'{t.size} and {measured.size}')
    predicted = predict_displacement(system, identification, t, clock_offset_s)
    measured_peak = float(np.max(np.abs(measured)))
    predicted_peak = float(np.max(np.abs(predicted)))
    limit = displacement_limit_m(system.bridge.span_m)
    return DisplacementCheck(
        int(t.size), float(np.sqrt(np.mean((measured - predicted) ** 2))), measured_peak,
        predicted_peak, measured_peak / predicted_peak if predicted_peak > 0 else math.nan,
        limit, measured_peak <= limit)


def predict_passage(system: ModalModel, identification: TrainIdentification,
                    time_s: ArrayLike, measured_m_per_s2: ArrayLike,
                    clock_offset_s: float = 0.0, measure_offset: bool = True) -> Prediction:
    """Prediction and residual of one passage (stamps and samples of that passage)."""
    t = np.asarray(time_s, dtype=float)
    measured = np.asarray(measured_m_per_s2, dtype=float)
    predicted = predict_acceleration(system, identification, t, clock_offset_s)
    offset = 0.0
    if measure_offset:
        def cost(shift: float) -> float:
            shifted = predict_acceleration(system, identification, t - shift, clock_offset_s)
            return float(((measured - shifted) ** 2).sum())

        grid = np.linspace(-OFFSET_SEARCH_S, OFFSET_SEARCH_S, OFFSET_GRID)
        costs = [cost(s) for s in grid]
        k = int(np.argmin(costs))
        step = grid[1] - grid[0]
        best = minimize_scalar(cost, bounds=(grid[k] - step, grid[k] + step), method='bounded',
                               options={'xatol': 1e-6})
        offset = float(best.x)
    measured_peak = float(np.max(np.abs(measured))) if measured.size else math.nan
    predicted_peak = float(np.max(np.abs(predicted))) if predicted.size else math.nan
    rms = float(np.sqrt(np.mean((measured - predicted) ** 2))) if measured.size else math.nan
    return Prediction(t, predicted, rms, measured_peak, predicted_peak,
                      measured_peak / predicted_peak if predicted_peak > 0 else math.nan, offset)
