"""
The model's prediction beside the measurement: the exact solver driven by the identified train.

The prediction is :func:`ved_bridge_sim.physics.solver.time_history` of the twin's system (the
scenario's ``solver_system()``: linearised or fractional) for the identified train and speed,
at the measured stamps moved onto the detector clock (stamp - clock offset - entry time). The
residual per passage: RMS of measured - predicted, the ratio of the peaks (measured /
predicted) and the timing offset, the shift tau that minimises sum (a_meas(t) -
a_pred(t - tau))^2 (a bounded Brent search around the best of a grid), which measures the
accelerometer's clock offset against the detectors.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from ..physics.modal import ModalModel
from ..physics.solver import time_history
from .detectors import TrainIdentification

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


def predict_acceleration(system: ModalModel, identification: TrainIdentification,
                         time_s: ArrayLike, clock_offset_s: float = 0.0) -> NDArray[np.float64]:
    """The exact mid-span acceleration at accelerometer stamps ``time_s`` [m/s^2]."""
    if identification.train is None:
        raise ValueError(f'no train to predict with: {identification.summary()}')
    t = np.asarray(time_s, dtype=float) - clock_offset_s - identification.entry_time_s
    history = time_history(system, identification.train, identification.speed_m_per_s, t)
    return history.acceleration_m_per_s2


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
