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
accelerometer's clock offset against the detectors (the passage's response is solved once,
:func:`.solver.passage_response`, and the sum is split so that a shift costs little: see
:class:`ShiftedResidual`). Where a mid-span displacement is measured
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
from ..physics.kernels import cached_njit
from ..physics.modal import ModalModel
from ..physics.solver import passage_response, PassageResponse, time_history, TimeHistory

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


class ShiftedResidual:
    """
    Sum of squares r(s) = sum_n (a_n - a_pred(t_n - s))^2 over shifts s in [low, high], exact.

    ``time_s`` are the samples' instants on the model's clock (first axle entering at 0).
    A sample whose instant t_n - s stays in one segment of the response for every s of the
    range (most of them: the whole free vibration, and the passage between its events) reads
    a_pred(t_n - s) = Re sum_j A_nj exp(-mu_j s), A_nj = mu_j^2 S_ej exp(mu_j (t_n - t_e)),
    so its part of r(s) is

        sum a^2 - 2 Re sum_j w_j sum_n a_n A_nj + (Re w^T G w + Re w^T H conj(w)) / 2,

    w_j = exp(-mu_j s), G = sum_n A_n A_n^T, H = sum_n A_n A_n^H ((Re x)^2 = (x^2 + |x|^2) / 2),
    with the sums formed once. A sample with events between t_n - high and t_n - low keeps
    one such A_n for each segment it can fall in (a few), and a shift picks the segment. The
    same r(s) as summing the samples one by one, to rounding, without an exponential per
    sample and shift.
    """

    def __init__(self, response: PassageResponse, time_s: NDArray, measured: NDArray,
                 low_s: float, high_s: float) -> None:
        if not low_s <= high_s:
            raise ValueError(f'need low_s <= high_s, got {low_s!r}, {high_s!r}')
        events = response.event_times_s
        mu = response.exponents
        earliest = np.searchsorted(events, time_s - high_s, side='right') - 1
        latest = np.searchsorted(events, time_s - low_s, side='right') - 1
        width = int((latest - earliest).max(initial=0)) + 1
        # the sums of the samples that stay in one segment, and every segment's amplitude of
        # those that cross events (compiled: one pass over the samples)
        (self._cross, self._gram, self._hermitian, moving, self._moving_amplitude,
         self._crossings) = _residual_sums(
            np.ascontiguousarray(time_s, dtype=float), np.ascontiguousarray(measured, float),
            events, np.ascontiguousarray(response.states * mu ** 2), mu,
            earliest, latest, width)
        self._low_s, self._high_s = float(low_s), float(high_s)
        self._mu = mu
        self._squares = float(measured @ measured)
        self._moving_t, self._moving_a = time_s[moving], measured[moving]

    def __call__(self, shifts_s: ArrayLike) -> NDArray[np.float64]:
        """Return r(s) at each shift of [low_s, high_s] [m^2/s^4]."""
        s = np.atleast_1d(np.asarray(shifts_s, dtype=float))
        if np.any((s < self._low_s) | (s > self._high_s)):
            raise ValueError(f'shifts must lie in [{self._low_s}, {self._high_s}] s')
        w = np.exp(-self._mu[None, :] * s[:, None])                        # (S, J)
        fixed = (-2.0 * (w @ self._cross).real
                 + 0.5 * (np.einsum('sj,jk,sk->s', w, self._gram, w).real
                          + np.einsum('sj,jk,sk->s', w, self._hermitian, np.conj(w)).real))
        if not self._moving_t.size:
            return self._squares + fixed
        moving = _moving_residual(self._moving_t, self._moving_a, self._crossings,
                                  self._moving_amplitude, w, s)
        return self._squares + fixed + moving


@cached_njit()
def _residual_sums(time_s, measured, events, coef, mu, earliest, latest, width):
    """
    Return ShiftedResidual's sums: cross, G, H, the moving samples, their A and crossings.

    A_nj = coef_ej exp(mu_j (t_n - t_e)), coef = mu^2 S (the solver's segment states); a
    sample in one segment e >= 0 for every shift adds a_n A_n to cross, A_n A_n^T to G and
    A_n A_n^H to H (before the entry it adds nothing); one whose segments run from its earliest
    to its latest keeps A of each of them (zero before the entry) and the events between them
    in order (inf past its latest).

    """
    n, n_exp = time_s.size, mu.size
    cross = np.zeros(n_exp, np.complex128)
    gram = np.zeros((n_exp, n_exp), np.complex128)
    hermitian = np.zeros((n_exp, n_exp), np.complex128)
    n_moving = 0
    for i in range(n):
        if earliest[i] != latest[i]:
            n_moving += 1
    moving = np.empty(n_moving, np.int64)
    amplitude = np.zeros((n_moving, width, n_exp), np.complex128)
    crossings = np.full((n_moving, max(width - 1, 0)), np.inf)
    a = np.empty(n_exp, np.complex128)
    m = 0
    for i in range(n):
        first, last = earliest[i], latest[i]
        if first == last:
            if first < 0:
                continue
            for j in range(n_exp):
                a[j] = coef[first, j] * np.exp(mu[j] * (time_s[i] - events[first]))
            for j in range(n_exp):
                cross[j] += measured[i] * a[j]
                for k in range(n_exp):
                    gram[j, k] += a[j] * a[k]
                    hermitian[j, k] += a[j] * np.conj(a[k])
            continue
        moving[m] = i
        for w in range(last - first + 1):
            e = first + w
            if e < 0:
                continue
            for j in range(n_exp):
                amplitude[m, w, j] = coef[e, j] * np.exp(mu[j] * (time_s[i] - events[e]))
            if w >= 1:
                crossings[m, w - 1] = events[e]
        m += 1
    return cross, gram, hermitian, moving, amplitude, crossings


@cached_njit()
def _moving_residual(time_s, measured, crossings, amplitude, w, shifts_s):
    """
    Return sum_m a_pred (a_pred - 2 a_m) over the moving samples at each shift.

    a_pred = Re sum_j A_m,o,j w_s,j with o the segment sample m falls in at shift s: the
    crossings (its events in order, inf past its latest segment) at or before t_m - s.

    """
    n_shifts, n_moving = shifts_s.size, time_s.size
    width, n_exp = amplitude.shape[1], amplitude.shape[2]
    out = np.zeros(n_shifts)
    for k in range(n_shifts):
        total = 0.0
        for m in range(n_moving):
            instant = time_s[m] - shifts_s[k]
            segment = 0
            while segment < width - 1 and crossings[m, segment] <= instant:
                segment += 1
            predicted = 0.0
            for j in range(n_exp):
                predicted += (amplitude[m, segment, j] * w[k, j]).real
            total += predicted * (predicted - 2.0 * measured[m])
        out[k] = total
    return out


def search_offset(residual: ShiftedResidual) -> float:
    """
    Return the shift that minimises ``residual`` over [-OFFSET_SEARCH_S, OFFSET_SEARCH_S] [s].

    The best of a grid of OFFSET_GRID shifts, then a bounded Brent search (to 1 us) between
    its neighbours, both on the one residual (its moving samples compiled: a shift costs tens
    of microseconds).

    """
    grid = np.linspace(-OFFSET_SEARCH_S, OFFSET_SEARCH_S, OFFSET_GRID)
    k = int(np.argmin(residual(grid)))
    step = grid[1] - grid[0]
    bounds = (max(grid[k] - step, grid[0]), min(grid[k] + step, grid[-1]))
    best = minimize_scalar(lambda shift: float(residual(shift)[0]), bounds=bounds,
                           method='bounded', options={'xatol': 1e-6})
    return float(best.x)


def predict_passage(system: ModalModel, identification: TrainIdentification,
                    time_s: ArrayLike, measured_m_per_s2: ArrayLike,
                    clock_offset_s: float = 0.0, measure_offset: bool = True) -> Prediction:
    """Prediction and residual of one passage (stamps and samples of that passage)."""
    t = np.asarray(time_s, dtype=float)
    measured = np.asarray(measured_m_per_s2, dtype=float)
    if identification.train is None:
        raise ValueError(f'no train to predict with: {identification.summary()}')
    response = passage_response(system, identification.train, identification.speed_m_per_s)
    model_t = t - clock_offset_s - identification.entry_time_s
    predicted = response.evaluate(model_t, 2)
    offset = 0.0
    if measure_offset and t.size:
        offset = search_offset(ShiftedResidual(response, model_t, measured, -OFFSET_SEARCH_S,
                                               OFFSET_SEARCH_S))
    measured_peak = float(np.max(np.abs(measured))) if measured.size else math.nan
    predicted_peak = float(np.max(np.abs(predicted))) if predicted.size else math.nan
    rms = float(np.sqrt(np.mean((measured - predicted) ** 2))) if measured.size else math.nan
    return Prediction(t, predicted, rms, measured_peak, predicted_peak,
                      measured_peak / predicted_peak if predicted_peak > 0 else math.nan, offset)
