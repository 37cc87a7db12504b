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
The twin on a deck given by its modes (continuous or FE): its first mode from the free decay.

Model. Once the last axle has left the deck, every mode of the deck (:class:`DeckModes`) is
free, and the acceleration at a sensor x_s is exactly a sum of damped sinusoids, one per mode
whose shape is not zero at x_s:

    a(t) = sum_k exp(-xi_k omega_k t) (A_k cos(omega_dk t) + B_k sin(omega_dk t)) + c,
    omega_k = 2 pi n_k, omega_dk = omega_k sqrt(1 - xi_k^2),

plus a constant (accelerometer bias). On a continuous deck the modes after the first are
close (two spans: n_2 / n_1 = 1.56) and decay only a little faster, so they are still in the
window: the first mode is fitted with the next modes beside it, as many as the data need.

Which modes. The candidates are the design deck's modes that the sensor sees (|phi_k(x_s)|
at least ``PRESENT_SHAPE_FRACTION`` of the shape's largest value along the deck: a sensor at
a node does not see that mode) and that the sampling resolves (n_k below ``NYQUIST_FRACTION``
of the sample rate), at most ``MAX_FITTED_MODES``. The fit with the first m candidates, m =
1, 2, ..., is made for every m and the one with the least Bayesian information criterion
n ln(RSS / n) + p ln n is kept (p = 4 m + 1 parameters): the result says how many modes it
fitted (``DeckDecayFit.fitted_modes``), i.e. whether the higher modes had decayed (m = 1) or
were fitted beside the first.

Refusals. A window shorter than ``SEPARATION_BEATS`` / (n_next - n_1) (n_next the next
candidate's design frequency) cannot separate the first mode from the next: refused with
that reason before any fit, as is a window under ``MIN_PERIODS`` first-mode periods or
``MIN_SAMPLES`` samples; after the fit, a first mode whose parameters correlate with the next
mode's beyond ``MAX_CORRELATION`` is refused too (the data do not tell them apart), and a
damping ratio at its bound or with sigma above half its value (buried in the noise).

Fit and sigma as :func:`.identification.fit_free_decay`: ``scipy.optimize.least_squares``
(trust-region reflective, each mode's frequency bounded to its band, +-20 % of its design
value and no further than the midpoints to the neighbouring candidates', xi in (1e-5, 0.5)),
started from each band's periodogram peak and the amplitudes of a linear fit at the design
damping; the 1-sigma is the Gauss-Newton
s^2 (J^T J)^-1, the Cramer-Rao bound of the model for white noise.

Health: :class:`.health.DamperHealth` of the first mode against the deck's design (the same
Kalman filter, WARN/ERROR rule and :class:`.health.HealthState`), with the structural
damping xi_b taken as 0: a bare deck has no added damping, so the whole first-mode damping is
tracked and the "loss" is 1 - xi / xi_design. Predicted compliance: the exact envelope
(:func:`.deck_solver.deck_batch_peaks`) of the design deck with its first mode at the
identified frequency and damping, at every sensor of the deck.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from .detectors import Detector, DetectorOptions, FAILED, identify_train, TrainIdentification
from .health import DamperHealth, HealthOptions, HealthState, PredictedCompliance
from .identification import DecayOptions, IDENTIFIED, MIN_PERIODS, MIN_SAMPLES, NOT_IDENTIFIED
from .identification import XI_MAX
from .twin import PASSAGE_TAIL_TIME_CONSTANTS, PassageData

from ..physics import eurocode
from ..physics.continuous_beam import load_deck_file
from ..physics.deck_modes import DeckModes
from ..physics.deck_solver import deck_batch_peaks, deck_time_history
from ..physics.fe_modes import load_fe_modes
from ..physics.stamps import check_stamps, faults_text
from ..physics.trains import hslm_a_trains, Train
from ..physics.units import KMH_PER_M_PER_S
from ..physics.yamlio import load_yaml

PRESENT_SHAPE_FRACTION = 0.05   # |phi_k(x_s)| / max |phi_k| below this: the sensor sees no mode k
NYQUIST_FRACTION = 0.4          # modes above this fraction of the sample rate are not fitted
MAX_FITTED_MODES = 4
SEPARATION_BEATS = 3.0          # window >= this many beat periods 1 / (n_next - n_1)
MAX_CORRELATION = 0.95          # |corr| of mode 1's (n, xi) with the next mode's beyond: refused
SHAPE_GRID_POINTS = 2001
COMPLIANCE_STEP_KMH = 5.0


def load_deck_modes(path: Union[str, Path]) -> DeckModes:
    """
    Return the DeckModes of a deck file (:func:`.continuous_beam.load_deck_file`) or an FE export.

    A YAML mapping with ``format`` (docs/FE_EXPORT.md) is an FE export
    (:func:`.fe_modes.load_fe_modes`, its shapes fitted); any other a continuous deck file.
    """
    data = load_yaml(path, 'deck file')
    if isinstance(data, dict) and 'format' in data:
        return load_fe_modes(path).deck_modes
    return load_deck_file(path).deck_modes()


def default_sensor_m(deck: DeckModes) -> float:
    """Return the mid-span of the deck's longest span [m along the track] (the first of equals)."""
    spans = np.asarray(deck.span_lengths_m, dtype=float)
    longest = int(np.argmax(spans))
    start = float(deck.breaks_m[0]) + float(spans[:longest].sum())
    return start + 0.5 * float(spans[longest])


def deck_with_first_mode(deck: DeckModes, frequency_hz: Optional[float] = None,
                         damping_ratio: Optional[float] = None,
                         sensor_positions_m: Optional[ArrayLike] = None) -> DeckModes:
    """
    Return the deck with its first mode's frequency [Hz] and damping ratio [-] replaced.

    The shapes, modal masses and the other modes are kept (a change of the first mode's
    stiffness or damping that leaves its shape). ``sensor_positions_m``: new sensors [m],
    default the deck's. ValueError if the frequency is not below the second mode's.
    """
    frequencies = deck.frequencies_hz.copy()
    damping = deck.damping_ratios.copy()
    if frequency_hz is not None:
        if not (math.isfinite(frequency_hz) and frequency_hz > 0.0):
            raise ValueError(f'frequency_hz must be positive, got {frequency_hz!r}')
        if deck.n_modes > 1 and frequency_hz >= frequencies[1]:
            raise ValueError(f'the first mode at {frequency_hz:.4g} Hz would not be below the '
                             f'second ({frequencies[1]:.4g} Hz)')
        frequencies[0] = frequency_hz
    if damping_ratio is not None:
        if not (math.isfinite(damping_ratio) and 0.0 < damping_ratio < 1.0):
            raise ValueError(f'damping_ratio must be in (0, 1), got {damping_ratio!r}')
        damping[0] = damping_ratio
    sensors = deck.sensor_positions_m if sensor_positions_m is None else sensor_positions_m
    return DeckModes(deck.name, frequencies, deck.modal_masses_kg, damping, deck.shapes,
                     np.atleast_1d(np.asarray(sensors, dtype=float)), deck.span_lengths_m,
                     deck.source)


def deck_sensor_response(deck: DeckModes, train: Train, speed_m_per_s: float,
                         times_s: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Return the exact acceleration [m/s^2] and displacement [m] at the deck's first sensor."""
    history = deck_time_history(deck, train, speed_m_per_s, np.asarray(times_s, dtype=float))
    return history.acceleration_m_per_s2[:, 0], history.displacement_m[:, 0]


def present_modes(deck: DeckModes, sensor_m: float, sample_rate_hz: float) -> tuple[int, ...]:
    """
    Return the indices (from 0) of the modes the sensor sees and the sampling resolves.

    |phi_k(x_s)| >= ``PRESENT_SHAPE_FRACTION`` max_x |phi_k(x)| and n_k <= ``NYQUIST_FRACTION``
    x the sample rate [Hz]; at most ``MAX_FITTED_MODES``, ascending.
    """
    grid = np.linspace(deck.breaks_m[0], deck.breaks_m[-1], SHAPE_GRID_POINTS)
    largest = np.abs(deck.shape_matrix(grid)).max(axis=0)
    at = np.abs(deck.shape_matrix([sensor_m])[0])
    seen = (at >= PRESENT_SHAPE_FRACTION * largest) & (
        deck.frequencies_hz <= NYQUIST_FRACTION * sample_rate_hz)
    return tuple(int(k) for k in np.flatnonzero(seen)[:MAX_FITTED_MODES])


@dataclass(frozen=True)
class DeckDecayFit:
    """
    The first mode of a deck from one passage's free decay (``status``: identified or not).

    Attributes
    ----------
    first_frequency_hz, first_frequency_sigma_hz : float
        n_1 and its 1-sigma [Hz].
    damping_ratio, damping_sigma : float
        xi_1 of the first mode and its 1-sigma [-].
    residual_rms_m_per_s2 : float
        RMS of the fit residual (the noise estimate) [m/s^2].
    window_start_s, window_end_s : float
        The fitted window on the accelerometer clock [s].
    n_samples : int
    reason : str
        Why not identified, else ''.
    candidate_modes : tuple of int
        The design modes (numbered from 1) the sensor sees and the sampling resolves.
    fitted_modes : tuple of int
        The modes fitted (the first m candidates the information criterion chose).
    frequencies_hz, damping_ratios : tuple of float
        Every fitted mode's n_k [Hz] and xi_k [-], in the order of ``fitted_modes``.

    """

    status: str
    first_frequency_hz: float = math.nan
    first_frequency_sigma_hz: float = math.nan
    damping_ratio: float = math.nan
    damping_sigma: float = math.nan
    residual_rms_m_per_s2: float = math.nan
    window_start_s: float = math.nan
    window_end_s: float = math.nan
    n_samples: int = 0
    reason: str = ''
    candidate_modes: tuple[int, ...] = ()
    fitted_modes: tuple[int, ...] = ()
    frequencies_hz: tuple[float, ...] = ()
    damping_ratios: tuple[float, ...] = ()

    def method(self) -> str:
        """Say which form was fitted: the first mode alone or with the next ones beside it."""
        if not self.fitted_modes:
            return 'not fitted'
        if len(self.fitted_modes) == 1:
            later = [k for k in self.candidate_modes if k != 1]
            return ('first mode alone' + (f' (modes {", ".join(map(str, later))} decayed below '
                                          'the noise)' if later else ' (no other mode seen)'))
        return (f'first mode with mode(s) {", ".join(map(str, self.fitted_modes[1:]))} '
                'fitted beside it')


def _modal_terms(t: NDArray, amp_a: float, amp_b: float, n: float,
                 xi: float) -> tuple[NDArray, NDArray]:
    """One mode's exp(-xi w t)(A cos w_d t + B sin w_d t) and its columns d/d(A, B, n, xi)."""
    omega = 2.0 * math.pi * n
    root = math.sqrt(1.0 - xi * xi)
    decay = np.exp(-xi * omega * t)
    cos, sin = np.cos(omega * root * t), np.sin(omega * root * t)
    osc = amp_a * cos + amp_b * sin
    dosc = -amp_a * sin + amp_b * cos
    d_omega = decay * (-xi * t * osc + root * t * dosc)
    d_xi = decay * (-omega * t * osc - omega * xi / root * t * dosc)
    return decay * osc, np.column_stack([decay * cos, decay * sin, 2.0 * math.pi * d_omega, d_xi])


def multi_decay(params: NDArray, t: NDArray) -> tuple[NDArray, NDArray]:
    """Return a(t) of the sum of damped sinusoids and its Jacobian; params (A, B, n, xi)_k, c."""
    count = (params.size - 1) // 4
    value = np.full(t.size, params[-1])
    columns = []
    for k in range(count):
        v, jac = _modal_terms(t, *params[4 * k:4 * k + 4])
        value += v
        columns.append(jac)
    columns.append(np.ones((t.size, 1)))
    return value, np.hstack(columns)


def _bands(frequencies_hz: NDArray) -> list[tuple[float, float]]:
    """Each mode's frequency band: +-20 % of its design value, no further than the midpoints."""
    out = []
    for k, f in enumerate(frequencies_hz):
        low = 0.8 * f if k == 0 else max(0.8 * f, 0.5 * (frequencies_hz[k - 1] + f))
        high = (1.2 * f if k + 1 == frequencies_hz.size
                else min(1.2 * f, 0.5 * (f + frequencies_hz[k + 1])))
        out.append((low, high))
    return out


def _band_peak(t: NDArray, y: NDArray, low_hz: float, high_hz: float) -> float:
    """Frequency of the largest periodogram value in [low, high] (non-uniform stamps) [Hz]."""
    freqs = np.linspace(low_hz, high_hz, 201)
    centred = y - y.mean()
    power = np.abs(np.exp(-2j * math.pi * freqs[:, None] * t[None, :]) @ centred) ** 2
    return float(freqs[int(np.argmax(power))])


def _fit(t: NDArray, y: NDArray, bands: Sequence[tuple[float, float]],
         starts: Sequence[float], design_xi: NDArray):
    """Least-squares fit of len(starts) modes; (result, covariance, s2) or None if singular."""
    basis = multi_decay(np.concatenate([np.ravel([[1.0, 0.0, f, x] for f, x in
                                                  zip(starts, design_xi)]), [0.0]]), t)[1]
    linear = np.concatenate([np.arange(4 * len(starts)).reshape(-1, 4)[:, :2].ravel(),
                             [4 * len(starts)]])
    coef, *_ = np.linalg.lstsq(basis[:, linear], y, rcond=None)
    x0, lower, upper = [], [], []
    for k, (f, x) in enumerate(zip(starts, design_xi)):
        low, high = bands[k]
        x0 += [coef[2 * k], coef[2 * k + 1], f, min(max(x, 2e-5), 0.9 * XI_MAX)]
        lower += [-np.inf, -np.inf, low, 1e-5]
        upper += [np.inf, np.inf, high, XI_MAX]
    x0.append(coef[-1])
    lower.append(-np.inf)
    upper.append(np.inf)
    result = least_squares(lambda p: multi_decay(p, t)[0] - y, np.array(x0),
                           jac=lambda p: multi_decay(p, t)[1], bounds=(lower, upper),
                           x_scale='jac', xtol=1e-12, ftol=1e-12)
    s2 = float(result.fun @ result.fun) / (t.size - result.x.size)
    try:
        cov = s2 * np.linalg.inv(result.jac.T @ result.jac)
    except np.linalg.LinAlgError:
        return None
    return result, cov, s2


def fit_deck_decay(time_s: ArrayLike, acceleration_m_per_s2: ArrayLike,
                   last_exit_time_s: float, deck: DeckModes, sensor_m: float,
                   options: DecayOptions = DecayOptions(),
                   end_time_s: Optional[float] = None) -> DeckDecayFit:
    """
    Fit the first mode (with the next modes the data need) to the free decay after the exit.

    Parameters
    ----------
    time_s, acceleration_m_per_s2 : array_like
        Accelerometer stamps [s] (its clock) and samples at the sensor [m/s^2].
    last_exit_time_s : float
        Last axle leaving the deck, detector clock [s].
    deck : DeckModes
        The design deck: its first mode places the window (``options``: start after
        ``start_periods`` periods, ``time_constants`` decay time constants long), its modes
        are the candidates and start the fit.
    sensor_m : float
        Where the accelerometer is [m along the track].
    options : DecayOptions
        The window (``start_periods``, ``time_constants``) and the known clock offset.
    end_time_s : float, optional
        End of the passage's data (the next passage's first pulse), default: all.

    """
    t_all = np.asarray(time_s, dtype=float)
    y_all = np.asarray(acceleration_m_per_s2, dtype=float)
    n1, xi1 = float(deck.frequencies_hz[0]), float(deck.damping_ratios[0])
    if not xi1 > 0.0:
        raise ValueError('the design first mode needs a positive damping ratio to place the '
                         'window')
    period = 1.0 / n1
    start = last_exit_time_s + options.clock_offset_s + options.start_periods * period
    end = start + options.time_constants / (xi1 * 2.0 * math.pi * n1)
    if end_time_s is not None:
        end = min(end, end_time_s)
    inside = (t_all >= start) & (t_all <= end) & np.isfinite(y_all)
    t, y = t_all[inside] - start, y_all[inside]
    covered = float(t[-1]) if t.size else 0.0
    window = {'window_start_s': start, 'window_end_s': end, 'n_samples': int(t.size)}
    if t.size < MIN_SAMPLES or covered < MIN_PERIODS * period:
        return DeckDecayFit(NOT_IDENTIFIED, **window, reason=(
            f'free vibration too short: {t.size} samples over {covered:.3g} s after the exit '
            f'(need {MIN_SAMPLES} samples over {MIN_PERIODS:g} periods, '
            f'{MIN_PERIODS * period:.3g} s)'))
    rate_hz = 1.0 / float(np.median(np.diff(t)))
    candidates = present_modes(deck, sensor_m, rate_hz)
    numbered = tuple(k + 1 for k in candidates)
    window['candidate_modes'] = numbered
    if not candidates or candidates[0] != 0:
        return DeckDecayFit(NOT_IDENTIFIED, **window, reason=(
            f'the sensor at {sensor_m:g} m is at a node of the first mode (or it is above '
            f'{NYQUIST_FRACTION:g} x the {rate_hz:.4g} Hz sample rate): it cannot be identified '
            'there'))
    if len(candidates) > 1:
        gap_hz = float(deck.frequencies_hz[candidates[1]]) - n1
        needed_s = SEPARATION_BEATS / gap_hz
        if covered < needed_s:
            return DeckDecayFit(NOT_IDENTIFIED, **window, reason=(
                f'window of {covered:.3g} s cannot separate the first mode ({n1:.4g} Hz) from '
                f'mode {candidates[1] + 1} ({n1 + gap_hz:.4g} Hz) at the sensor: it needs '
                f'{SEPARATION_BEATS:g} / {gap_hz:.3g} Hz = {needed_s:.3g} s'))
    # every candidate's band (to the midpoints between the candidates) and periodogram peak
    bands = _bands(deck.frequencies_hz[list(candidates)])
    starts = [_band_peak(t, y, low, high) for low, high in bands]
    best = None
    for m in range(1, len(candidates) + 1):
        chosen = list(candidates[:m])
        fitted = _fit(t, y, bands[:m], starts[:m], deck.damping_ratios[chosen])
        if fitted is None:
            continue
        result = fitted[0]
        rss = float(result.fun @ result.fun)
        bic = t.size * math.log(rss / t.size) + result.x.size * math.log(t.size)
        if best is None or bic < best[0]:
            best = (bic, chosen, fitted)
    if best is None:
        return DeckDecayFit(NOT_IDENTIFIED, **window, reason='singular fit (no free vibration)')
    _, chosen, (result, cov, s2) = best
    sigma = np.sqrt(np.abs(np.diag(cov)))
    n_fit, xi_fit = float(result.x[2]), float(result.x[3])
    frequencies = tuple(float(result.x[4 * k + 2]) for k in range(len(chosen)))
    dampings = tuple(float(result.x[4 * k + 3]) for k in range(len(chosen)))
    reason = ''
    if len(chosen) > 1:
        scale = np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
        corr = np.abs(cov / np.where(scale > 0.0, scale, np.inf))
        worst = float(corr[np.ix_([2, 3], [6, 7])].max())
        if worst > MAX_CORRELATION:
            reason = (f'the first mode and mode {chosen[1] + 1} are not told apart by the '
                      f'window (their parameters correlate at {worst:.3f})')
    if not reason and not result.success:
        reason = f'fit did not converge: {result.message}'
    elif not reason and (xi_fit >= XI_MAX * 0.999 or xi_fit <= 1.001e-5):
        reason = (f'damping ratio at its bound ({xi_fit:.3g}): no decaying first mode in the '
                  'window')
    elif not reason and sigma[3] > 0.5 * xi_fit:
        reason = (f'damping ratio {xi_fit:.3g} +- {sigma[3]:.2g}: the free vibration is buried '
                  f'in the noise ({math.sqrt(s2):.3g} m/s^2 RMS)')
    return DeckDecayFit(NOT_IDENTIFIED if reason else IDENTIFIED, n_fit, float(sigma[2]),
                        xi_fit, float(sigma[3]), math.sqrt(s2), **window, reason=reason,
                        fitted_modes=tuple(k + 1 for k in chosen), frequencies_hz=frequencies,
                        damping_ratios=dampings)


@dataclass(frozen=True)
class DeckCompliance:
    """
    The deck's envelope at the identified first mode, per sensor (worst train and speed).

    ``sensors``: (sensor position [m], its :class:`.health.PredictedCompliance`) for every
    sensor of the deck; ``speeds_kmh``: (lowest, highest, step) of the grid [km/h].
    """

    sensors: tuple[tuple[float, PredictedCompliance], ...]
    speeds_kmh: tuple[float, float, float]

    def sentence(self) -> str:
        """Say, per sensor, whether an HSLM-A train exceeds the limit at the identified mode."""
        head = self.sensors[0][1]
        lines = [f'predicted compliance at the identified first mode (n1 '
                 f'{head.first_frequency_hz:.3f} Hz, xi_1 {100 * head.total_damping_ratio:.2f} '
                 f'%; the deck envelope, HSLM-A, {self.speeds_kmh[0]:g}-{self.speeds_kmh[1]:g} '
                 f'km/h at {self.speeds_kmh[2]:g} km/h):']
        for x, c in self.sensors:
            if c.exceeding:
                train, speed = min(c.exceeding, key=lambda e: e[1])
                verdict = (f'{train} exceeds {c.limit_m_per_s2:g} m/s^2 above {speed:.0f} km/h '
                           f'({len(c.exceeding)} train(s) exceed)')
            else:
                verdict = f'every train stays below {c.limit_m_per_s2:g} m/s^2'
            lines.append(f'  sensor {x:g} m: {verdict}; worst {c.worst_train} '
                         f'{c.worst_peak_m_per_s2:.2f} m/s^2 at {c.worst_speed_kmh:.0f} km/h')
        return '\n'.join(lines)


def deck_compliance(deck: DeckModes, first_frequency_hz: float, damping_ratio: float,
                    trains: Optional[Sequence[Train]] = None,
                    speeds_kmh: Optional[Sequence[float]] = None,
                    track_form: str = 'ballasted') -> DeckCompliance:
    """
    Return the exact envelope of the deck with its first mode at the identified n_1, xi_1.

    ``trains``: default the ten HSLM-A; ``speeds_kmh``: default 100-420 km/h at
    ``COMPLIANCE_STEP_KMH`` (the grid's maxima, not refined); every sensor of ``deck``.
    The limit: EN 1990 A2.4.4.2.1(4)P, 3.5 m/s^2 ballasted (5 direct fastening).
    """
    trains = list(hslm_a_trains() if trains is None else trains)
    speeds = (np.arange(100.0, 420.0 + 1e-9, COMPLIANCE_STEP_KMH) if speeds_kmh is None
              else np.asarray(speeds_kmh, dtype=float))
    updated = deck_with_first_mode(deck, first_frequency_hz, damping_ratio)
    peaks = deck_batch_peaks(updated, trains, speeds / KMH_PER_M_PER_S).peak_acceleration_m_per_s2
    limit = eurocode.acceleration_limit_m_per_s2(track_form)
    out = []
    for r, x in enumerate(updated.sensor_positions_m):
        at = peaks[:, :, r]
        k, j = np.unravel_index(int(np.argmax(at)), at.shape)
        exceeding = tuple((trains[i].name, float(speeds[np.flatnonzero(at[i] > limit)[0]]))
                          for i in range(len(trains)) if np.any(at[i] > limit))
        out.append((float(x), PredictedCompliance(
            damping_ratio, first_frequency_hz, limit, trains[k].name, float(at[k, j]),
            float(speeds[j]), exceeding)))
    step = float(speeds[1] - speeds[0]) if speeds.size > 1 else 0.0
    return DeckCompliance(tuple(out), (float(speeds[0]), float(speeds[-1]), step))


@dataclass(frozen=True)
class DeckTwinSettings:
    """
    What the deck twin is configured with besides the deck.

    ``sensor_m``: the accelerometer's position [m along the track], default
    :func:`default_sensor_m`; ``clock_offset_s``: the known accelerometer minus detector
    clock offset [s] (not measured here: it only moves the window's start, which lies a
    first-mode period after the exit).
    """

    detectors: tuple[Detector, ...]
    sensor_m: Optional[float] = None
    detector_options: DetectorOptions = DetectorOptions()
    decay_options: DecayOptions = DecayOptions()
    health_options: HealthOptions = HealthOptions()
    clock_offset_s: float = 0.0
    library: tuple[Train, ...] = field(default_factory=lambda: tuple(hslm_a_trains()))


@dataclass(frozen=True)
class DeckPrediction:
    """
    The design deck's exact response to the identified train, against the measured samples.

    ``residual_rms_m_per_s2``: RMS of measured - predicted over the passage [m/s^2];
    ``peak_ratio``: the measured peak |a| over the predicted [-] (1: the design explains it).
    """

    residual_rms_m_per_s2: float
    peak_ratio: float


@dataclass(frozen=True, eq=False)
class DeckPassageResult:
    """One passage through the deck twin (``prediction`` None when the passage has no train)."""

    index: int
    train: TrainIdentification
    fit: DeckDecayFit
    health: HealthState
    prediction: Optional[DeckPrediction] = None


class DeckTwin:
    """
    The twin of a deck given by its modes: the first mode per passage, its health, compliance.

    Parameters
    ----------
    deck : DeckModes
        The design (a continuous beam, an FE export, a simply supported span as DeckModes).
    settings : DeckTwinSettings

    """

    def __init__(self, deck: DeckModes, settings: DeckTwinSettings) -> None:
        sensor = default_sensor_m(deck) if settings.sensor_m is None else settings.sensor_m
        if not (math.isfinite(sensor) and deck.breaks_m[0] <= sensor <= deck.breaks_m[-1]):
            raise ValueError(f'sensor_m must lie on the deck ({deck.breaks_m[0]:g} to '
                             f'{deck.breaks_m[-1]:g} m), got {sensor!r}')
        self.deck = deck
        self.sensor_m = float(sensor)
        self._at_sensor = deck_with_first_mode(deck, sensor_positions_m=[self.sensor_m])
        self.settings = settings
        self.design_frequency_hz = float(deck.frequencies_hz[0])
        self.design_damping_ratio = float(deck.damping_ratios[0])
        # a bare deck: no added damping, the whole first-mode damping is tracked (xi_b = 0)
        self.health = DamperHealth(self.design_frequency_hz, self.design_damping_ratio, 0.0,
                                   settings.health_options)
        self.count = 0

    def health_state(self) -> HealthState:
        """Return the health after the passages so far."""
        return self.health.state()

    def process(self, data: PassageData) -> DeckPassageResult:
        """Identify the train, predict with the design deck, fit the first mode, update health."""
        self.count += 1
        s = self.settings
        train = identify_train(s.detectors, data.pulses_s, self.deck.length_m, s.library,
                               s.detector_options)
        if train.status == FAILED:
            fit = DeckDecayFit(NOT_IDENTIFIED, reason=f'no train: {train.summary()}')
            return DeckPassageResult(self.count, train, fit, self.health_state())
        tail = PASSAGE_TAIL_TIME_CONSTANTS / (self.design_damping_ratio * 2.0 * math.pi
                                              * self.design_frequency_hz)
        stop = train.last_exit_time_s + s.clock_offset_s + tail
        keep = data.time_s <= stop
        time_s, acceleration = data.time_s[keep], data.acceleration_m_per_s2[keep]
        faults = tuple(f for f in data.stamp_faults) or check_stamps(time_s)
        if faults:
            fit = DeckDecayFit(NOT_IDENTIFIED, reason=f'{faults_text(faults)}: the passage is '
                                                      'not fitted across it')
            return DeckPassageResult(self.count, train, fit, self.health_state())
        prediction = None
        if time_s.size:
            predicted, _ = deck_sensor_response(
                self._at_sensor, train.train, train.speed_m_per_s,
                time_s - s.clock_offset_s - train.entry_time_s)
            residual = acceleration - predicted
            peak = float(np.abs(predicted).max())
            prediction = DeckPrediction(float(np.sqrt(np.mean(residual ** 2))),
                                        float(np.abs(acceleration).max()) / peak
                                        if peak > 0.0 else math.nan)
        options = replace(s.decay_options, clock_offset_s=s.clock_offset_s)
        fit = fit_deck_decay(time_s, acceleration, train.last_exit_time_s, self.deck,
                             self.sensor_m, options, min(data.end_time_s, stop))
        if fit.status != IDENTIFIED:
            return DeckPassageResult(self.count, train, fit, self.health_state(), prediction)
        health = self.health.update(fit.first_frequency_hz, fit.first_frequency_sigma_hz,
                                    fit.damping_ratio, fit.damping_sigma)
        return DeckPassageResult(self.count, train, fit, health, prediction)

    def compliance(self, speeds_kmh: Optional[Sequence[float]] = None,
                   track_form: str = 'ballasted') -> Optional[DeckCompliance]:
        """Return the envelope at the tracked first mode (None before an identified passage)."""
        state = self.health.state()
        if not math.isfinite(state.total_damping_ratio):
            return None
        return deck_compliance(self.deck, state.first_frequency_hz, state.total_damping_ratio,
                               None, speeds_kmh, track_form)
