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
Train identification from wheel-detector pulses ahead of the span.

Chainage: metres along the track, the span entrance at 0 and the deck from 0 to L; detectors
ahead of the span have negative chainages. Each detector gives one pulse per axle (times on the
DAQ clock [s]). From at least two live detectors:

1. pulses closer than ``debounce_s`` to the previous one are dropped (contact bounce);
2. a detector with no pulse is dead; fewer than two live detectors: no speed (failed);
3. the lag between the farthest detector and each other one: of the lag voted by all pulse
   pairs and those pairing the first and last pulses, the one whose matching (in order, the
   lag tracked axle by axle, so a train that brakes keeps matching) pairs the most; a train of
   equal coaches also fits lags shifted by a coach, which lose the end coaches); a negative
   lag is a train moving away from the bridge (failed);
4. axles seen by some detectors only: with three or more, majority (seen by one: extra pulse,
   dropped; by two or more: the others missed it); with two, the pulse is ambiguous and both
   readings (a missed axle, an extra pulse) are tried against the train library, a confident
   match decides, otherwise the identification fails and says which pulse;
5. speed of each axle from its times at the detectors (a straight line x(t) through them),
   the speed change along the train (a line through the axle speeds against time), axle
   offsets from the entry times extrapolated to chainage 0;
6. match against the library: the measured offsets (at the mean speed) against each train
   with the same axle count, d = c + d_lib (s + r d_lib) (c absorbs the first pulse's error,
   s a speed error, r a steady speed change): chi^2 = sum residual^2 / sigma^2 with sigma
   from the pulse timing scatter (at least ``offset_sigma_floor_m``), confidence = its
   p-value with N - 4 degrees of freedom (the F p-value when sigma is estimated). A match
   with p >= ``min_match_p`` gives the train (its loads, its offsets, the mean speed refined
   by s); otherwise the measured pattern with ``default_axle_load_n`` on every axle, and the
   status says so.

Status: ``ok`` (every pulse accounted for, a library match), ``degraded`` (usable; every
repair or assumption named in ``reasons``), ``failed`` (no train: ``reasons`` says why).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import itertools
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from ..physics.kernels import cached_njit
from ..physics.plausibility import AXLE_LOAD_N, SPEED_M_PER_S
from ..physics.trains import hslm_a_trains, Train

OK = 'ok'
DEGRADED = 'degraded'
FAILED = 'failed'
STATUSES = (OK, DEGRADED, FAILED)
LAG_SMOOTHING = 0.3        # weight of the latest pair in the tracked lag
ANCHOR_PULSES = 4         # first / last pulses paired to seed the lag candidates
MAX_AMBIGUOUS = 3          # ambiguous pulses whose readings are tried (2^3 hypotheses)
SPEED_RATIO_REVERSING = 0.5
SPEED_CHANGE_NOTED = 0.02  # a speed change along the train above 2 % is named in the reasons


@dataclass(frozen=True)
class Detector:
    """A wheel detector: its name and chainage [m] (negative: ahead of the span entrance)."""

    name: str
    chainage_m: float

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name):
            raise ValueError(f'detector name must be non-empty text, got {self.name!r}')
        if not (isinstance(self.chainage_m, (int, float)) and math.isfinite(self.chainage_m)
                and self.chainage_m < 0.0):
            raise ValueError(f'detector {self.name}: chainage_m must be negative (ahead of the '
                             f'span entrance at 0), got {self.chainage_m!r}')


@dataclass(frozen=True)
class DetectorOptions:
    """
    Settings of the identification.

    Parameters
    ----------
    debounce_s : float
        Pulses closer than this to the previous one at a detector are contact bounce [s].
    min_match_p : float
        Smallest chi^2 p-value of a library match that is accepted [-].
    offset_sigma_floor_m : float
        Lower bound of the axle-offset uncertainty [m].
    default_axle_load_n : float
        Load on every axle of an unmatched (measured-pattern) train [N].
    max_scale_deviation : float
        Largest |s - 1| of a library match (a speed error of that fraction) [-].

    """

    debounce_s: float = 0.004
    min_match_p: float = 1.0e-3
    offset_sigma_floor_m: float = 0.01
    default_axle_load_n: float = 170.0e3
    max_scale_deviation: float = 0.01

    def __post_init__(self) -> None:
        for name in ('debounce_s', 'offset_sigma_floor_m', 'max_scale_deviation'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be positive, got {value!r}')
        if not 0.0 < self.min_match_p < 1.0:
            raise ValueError(f'min_match_p must be in (0, 1), got {self.min_match_p!r}')
        AXLE_LOAD_N.check(self.default_axle_load_n, 'default_axle_load_n')


@dataclass(frozen=True)
class LibraryMatch:
    """The distance of the measured pattern to one library train."""

    train: str
    rms_distance_m: float
    p_value: float
    scale: float


@dataclass(frozen=True, eq=False)
class TrainIdentification:
    """
    What the detectors say about one passage.

    Attributes
    ----------
    status : str
        ``ok``, ``degraded`` or ``failed`` (:data:`STATUSES`).
    reasons : tuple of str
        Every repair, assumption or failure, one line each.
    train : Train or None
        The train to drive the model with (matched, or the measured pattern); None if failed.
    matched : str or None
        Library name of the match, None when the measured pattern is used.
    confidence : float
        p-value of the match (0 when unmatched).
    speed_m_per_s : float
        Speed at the span entrance for the model (constant along the train) [m/s].
    speed_change_m_per_s2 : float
        Slope of the axle speeds against time (negative: braking) [m/s^2].
    entry_time_s : float
        First axle at chainage 0 on the detector clock [s].
    last_exit_time_s : float
        Last axle leaving the span (chainage L) [s].
    axle_offsets_m, axle_speeds_m_per_s : ndarray
        Measured offsets behind the first axle [m] and the speed of each axle [m/s].
    candidates : tuple of LibraryMatch
        Every library train with the measured axle count, best first.

    """

    status: str
    reasons: tuple[str, ...]
    train: Optional[Train] = None
    matched: Optional[str] = None
    confidence: float = 0.0
    speed_m_per_s: float = math.nan
    speed_change_m_per_s2: float = math.nan
    entry_time_s: float = math.nan
    last_exit_time_s: float = math.nan
    axle_offsets_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    axle_speeds_m_per_s: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    candidates: tuple[LibraryMatch, ...] = ()

    @property
    def n_axles(self) -> int:
        """Axles identified (0 when failed)."""
        return int(self.axle_offsets_m.size)

    def summary(self) -> str:
        """One line: status, train, speed and the reasons."""
        if self.train is None:
            return f'{self.status}: ' + '; '.join(self.reasons)
        name = self.matched or f'measured pattern ({self.n_axles} axles)'
        text = (f'{self.status}: {name} at {self.speed_m_per_s * 3.6:.1f} km/h '
                f'(confidence {self.confidence:.3g})')
        return text + ('; ' + '; '.join(self.reasons) if self.reasons else '')


def _failed(*reasons: str) -> TrainIdentification:
    return TrainIdentification(FAILED, tuple(reasons))


def _debounce(times: NDArray, debounce_s: float) -> tuple[NDArray, int]:
    keep = [0] if times.size else []
    for k in range(1, times.size):
        if times[k] - times[keep[-1]] >= debounce_s:
            keep.append(k)
    return times[keep], times.size - len(keep)


def _vote_lag(ref: NDArray, other: NDArray, tolerance_s: float) -> tuple[float, int]:
    """Vote for the lag (other - ref) that pairs the most pulses within the tolerance."""
    diffs = (other[None, :] - ref[:, None]).ravel()
    if not diffs.size:
        return 0.0, -1
    # every lag's votes at once, the lags within the tolerance counted in the sorted lags
    # (the first lag with the most votes wins, as in a loop over them)
    ordered = np.sort(diffs)
    votes = (np.searchsorted(ordered, diffs + tolerance_s, side='left')
             - np.searchsorted(ordered, diffs - tolerance_s, side='right'))
    k = int(np.argmax(votes))
    return float(diffs[k]), int(votes[k])


def _best_lag(ref_sorted: NDArray, ref_times: NDArray, other: NDArray,
              tolerance_s: float) -> tuple[float, dict[int, int]]:
    """
    Return the lag whose tracked matching pairs the most pulses.

    A train of equal coaches also matches at lags shifted by a coach: candidates are the
    voted lag and the lags pairing the first (last) few pulses of both detectors; the one that
    tracks the most pairs wins (the shifted lags lose the coaches at the ends).

    """
    edge = ANCHOR_PULSES
    other_sorted = np.sort(other)
    candidates = {_vote_lag(ref_times, other, tolerance_s)[0]}
    for ends in (slice(None, edge), slice(-edge, None)):
        for r in ref_sorted[ends]:
            for o in other_sorted[ends]:
                candidates.add(float(o - r))
    ref = np.ascontiguousarray(ref_times, dtype=float)
    pulses = np.ascontiguousarray(other, dtype=float)
    if not (ref.size and pulses.size):
        return 0.0, {}
    order = np.argsort(ref)
    best_lag, best_walk = 0.0, None
    for lag in sorted(candidates, key=abs):
        # _track's walk, its pairs made a dict for the winner only
        walk = _track_kernel(ref, order, pulses, float(lag), float(tolerance_s), LAG_SMOOTHING)
        if walk[2] > (best_walk[2] if best_walk else 0):
            best_lag, best_walk = lag, walk
    if best_walk is None:
        return best_lag, {}
    axles, matched, count = best_walk
    return best_lag, {int(i): int(k) for i, k in zip(axles[:count], matched[:count])}


def _track(ref_times: NDArray, other: NDArray, lag_s: float,
           tolerance_s: float) -> dict[int, int]:
    """
    Match ``other`` pulses to reference-frame axles, the lag tracked axle by axle.

    Starts at the pair that fits the voted lag best and walks forward and backward from it,
    the lag an exponential average of the latest pairs (``LAG_SMOOTHING``), so a lag that
    drifts along the train (braking) keeps matching and one pulse's jitter does not throw
    the next prediction off; the voted lag is tried when the tracked one misses. The walk is
    compiled (:func:`_track_kernel`); test/twin/test_fast_paths.py holds it to the loop over
    numpy rows it replaces.

    """
    ref = np.ascontiguousarray(ref_times, dtype=float)
    pulses = np.ascontiguousarray(other, dtype=float)
    if not (ref.size and pulses.size):
        return {}
    order = np.argsort(ref)
    axles, matched, count = _track_kernel(ref, order, pulses, float(lag_s), float(tolerance_s),
                                          LAG_SMOOTHING)
    return {int(i): int(k) for i, k in zip(axles[:count], matched[:count])}


@cached_njit()
def _track_kernel(ref_times, order, other, lag_s, tolerance_s, smoothing):
    """Return the walk's pairs (axle, pulse) in walk order and their count (see _track)."""
    n, m = ref_times.size, other.size
    anchor, best = 0, math.inf
    for row in range(n):                      # argmin of |other - ref[order] - lag|, row-major
        for k in range(m):
            gap = abs(other[k] - ref_times[order[row]] - lag_s)
            if gap < best:
                anchor, best = row, gap
    axles = np.empty(n, np.int64)
    matched = np.empty(n, np.int64)
    used = np.zeros(m, np.bool_)
    count = 0
    for direction in (1, -1):
        lag = lag_s
        row = anchor if direction == 1 else anchor - 1
        while 0 <= row < n:
            i = order[row]
            for trial_index in range(2):
                trial = lag if trial_index == 0 else lag_s
                k_best, distance = 0, math.inf
                for k in range(m):
                    if not used[k]:
                        d = abs(other[k] - ref_times[i] - trial)
                        if d < distance:
                            k_best, distance = k, d
                if distance < tolerance_s:
                    axles[count] = i
                    matched[count] = k_best
                    count += 1
                    used[k_best] = True
                    lag += smoothing * (other[k_best] - ref_times[i] - lag)
                    break
            row += direction
    return axles, matched, count


def identify_train(detectors: Sequence[Detector], pulses_s: Sequence[ArrayLike],
                   span_m: float, library: Optional[Sequence[Train]] = None,
                   options: DetectorOptions = DetectorOptions()) -> TrainIdentification:
    """
    Identify the train of one passage from its detector pulses.

    Parameters
    ----------
    detectors : sequence of Detector
        At least two, with distinct chainages.
    pulses_s : sequence of array_like
        The pulse times [s] of each detector (one array per detector, same order).
    span_m : float
        Span L [m] (the last axle leaves at chainage L).
    library : sequence of Train, optional
        Default: the ten HSLM-A trains.
    options : DetectorOptions
        Settings of the identification.

    Raises
    ------
    ValueError
        For a configuration error (fewer than two detectors, equal chainages); bad
        detections never raise, they give a ``failed`` or ``degraded`` status.

    """
    if len(detectors) < 2:
        raise ValueError(f'at least two wheel detectors are needed, got {len(detectors)}')
    if len(pulses_s) != len(detectors):
        raise ValueError(f'{len(detectors)} detectors but {len(pulses_s)} pulse lists')
    chainages = [d.chainage_m for d in detectors]
    if len(set(chainages)) != len(chainages):
        raise ValueError(f'detector chainages must be distinct, got {chainages}')
    library = list(hslm_a_trains() if library is None else library)
    order = np.argsort(chainages)                          # farthest first
    reasons: list[str] = []
    live: list[tuple[Detector, NDArray]] = []
    for j in order:
        times = np.sort(np.asarray(pulses_s[j], dtype=float).ravel())
        times = times[np.isfinite(times)]
        times, bounced = _debounce(times, options.debounce_s)
        if bounced:
            reasons.append(f'{detectors[j].name}: {bounced} extra pulse(s) within '
                           f'{options.debounce_s * 1e3:g} ms of the previous one dropped')
        if times.size == 0:
            reasons.append(f'detector {detectors[j].name} dead (no pulse)')
            continue
        live.append((detectors[j], times))
    if len(live) < 2:
        return _failed(*reasons, f'{len(live)} live detector(s): at least two are needed '
                                 'for the speed')
    counts = [t.size for _, t in live]
    if max(counts) - min(counts) > MAX_AMBIGUOUS:
        listing = ', '.join(f'{d.name} {t.size}' for d, t in live)
        return _failed(*reasons, f'pulse counts differ by more than {MAX_AMBIGUOUS} '
                                 f'({listing}): a train reversing or stopping between the '
                                 'detectors, or corrupted detections')
    # axles in the reference frame (farthest live detector): times there, and who saw them
    ref_det, ref_times = live[0]
    axles: list[dict[int, float]] = [{0: float(t)} for t in ref_times]
    lags = [0.0]
    for k, (det, times) in enumerate(live[1:], start=1):
        frame = np.array([_frame_time(a, lags) for a in axles])
        tolerance = 0.3 * float(np.min(np.diff(np.sort(frame)))) if frame.size > 1 else 1.0
        lag, pairs = _best_lag(np.sort(frame), frame, times, tolerance)
        if lag <= 0.0:
            return _failed(*reasons, f'pulses reach {det.name} (chainage {det.chainage_m:g} m) '
                                     f'before {ref_det.name} ({ref_det.chainage_m:g} m): the '
                                     'train moves away from the span or reverses')
        lags.append(lag)
        for i, p in pairs.items():
            axles[i][k] = float(times[p])
        for p in sorted(set(range(times.size)) - set(pairs.values())):
            axles.append({k: float(times[p])})
        axles.sort(key=lambda a: _frame_time(a, lags))
    return _resolve(axles, live, lags, span_m, library, options, reasons)


def _frame_time(axle: dict[int, float], lags: Sequence[float]) -> float:
    k = min(axle)
    return axle[k] - lags[k]


def _resolve(axles: list[dict[int, float]], live: list[tuple[Detector, NDArray]],
             lags: list[float], span_m: float, library: list[Train],
             options: DetectorOptions, reasons: list[str]) -> TrainIdentification:
    n_live = len(live)
    partial = [i for i, a in enumerate(axles) if len(a) < n_live]
    sure, ambiguous = [], []
    for i in partial:
        seen = len(axles[i])
        names = ', '.join(live[k][0].name for k in axles[i])
        missing = ', '.join(live[k][0].name for k in range(n_live) if k not in axles[i])
        if n_live >= 3 and seen == 1:
            reasons.append(f'a pulse at {names} ({_frame_time(axles[i], lags):.4f} s) seen by '
                           'no other detector: extra pulse dropped')
            sure.append((i, False))
        elif seen >= 2:
            reasons.append(f'axle at {_frame_time(axles[i], lags):.4f} s missed by {missing}')
            sure.append((i, True))
        else:
            ambiguous.append(i)
    if len(ambiguous) > MAX_AMBIGUOUS:
        return _failed(*reasons, f'{len(ambiguous)} pulses seen by one detector only: '
                                 'too many to resolve')
    dropped = {i for i, keep in sure if not keep}
    trials = []
    for keep in itertools.product((True, False), repeat=len(ambiguous)):
        drop = dropped | {i for i, k in zip(ambiguous, keep) if not k}
        kept = [a for i, a in enumerate(axles) if i not in drop]
        trial = _kinematics(kept, live, span_m, library, options)
        if isinstance(trial, str):
            trials.append((keep, None, trial))
        else:
            trials.append((keep, trial, ''))
    matched = [t for t in trials if t[1] is not None and t[1].matched is not None]
    if ambiguous:
        where = '; '.join(
            f'{live[next(iter(axles[i]))][0].name} at {_frame_time(axles[i], lags):.4f} s'
            for i in ambiguous)
        if len(matched) != 1:
            detail = ('no reading matches a library train' if not matched else
                      f'{len(matched)} readings match library trains')
            return _failed(*reasons, f'pulse(s) seen by one detector only ({where}): a missed '
                                     f'axle or an extra pulse; {detail}')
        keep, result, _ = matched[0]
        for i, k in zip(ambiguous, keep):
            reasons.append(
                f'pulse {live[next(iter(axles[i]))][0].name} at {_frame_time(axles[i], lags):.4f}'
                f' s seen by one detector: read as {"a missed axle" if k else "an extra pulse"} '
                f'(the only reading matching {result.matched})')
    else:
        _, result, error = trials[0]
        if result is None:
            return _failed(*reasons, error)
    status = OK if not reasons and not result.reasons and result.matched else DEGRADED
    return TrainIdentification(status, tuple(reasons + list(result.reasons)), result.train,
                               result.matched, result.confidence, result.speed_m_per_s,
                               result.speed_change_m_per_s2, result.entry_time_s,
                               result.last_exit_time_s, result.axle_offsets_m,
                               result.axle_speeds_m_per_s, result.candidates)


def _kinematics(axles: list[dict[int, float]], live: list[tuple[Detector, NDArray]],
                span_m: float, library: list[Train],
                options: DetectorOptions) -> TrainIdentification | str:
    """Speeds, offsets and the library match of one reading of the pulses (or why not)."""
    x = np.array([d.chainage_m for d, _ in live])
    n = len(axles)
    speeds = np.full(n, np.nan)
    entry = np.full(n, np.nan)
    mean_time = np.full(n, np.nan)
    for j, axle in enumerate(axles):
        if len(axle) < 2:
            continue
        ks = sorted(axle)
        t = [axle[k] for k in ks]
        slope, intercept = _line(t, [float(x[k]) for k in ks])      # x = v t + c
        if math.isnan(slope):
            return (f'an axle at {t[0]:.4f} s reaches {len(ks)} detectors at one instant: '
                    'corrupted pulses')
        speeds[j] = slope
        entry[j] = -intercept / slope if slope > 0 else np.nan
        mean_time[j] = sum(t) / len(t)
    good = np.isfinite(speeds)
    if np.any(speeds[good] <= 0.0):
        return 'an axle runs away from the span: the train reverses'
    if not np.all(good):
        # an axle seen by one detector: speed interpolated from its neighbours
        idx = np.arange(n)
        for j in np.flatnonzero(~good):
            k = next(iter(axles[j]))
            speeds[j] = np.interp(j, idx[good], speeds[good])
            entry[j] = axles[j][k] - x[k] / speeds[j]
            mean_time[j] = axles[j][k]
    v_min, v_max = float(speeds.min()), float(speeds.max())
    if v_min < SPEED_RATIO_REVERSING * v_max:
        return (f'axle speeds from {v_min * 3.6:.1f} to {v_max * 3.6:.1f} km/h: the train is '
                'stopping or reversing over the detectors')
    try:
        SPEED_M_PER_S.check(float(np.median(speeds)), 'measured speed_m_per_s')
    except ValueError as error:
        return str(error)
    order = np.argsort(entry)
    if not np.array_equal(order, np.arange(n)):
        return 'axles reach the span in another order than the detectors: corrupted pulses'
    change = float(np.polyfit(mean_time, speeds, 1)[0]) if n > 2 else 0.0
    reasons = []
    spread = (v_max - v_min) / float(np.median(speeds))
    if spread > SPEED_CHANGE_NOTED:
        reasons.append(f'speed changes by {100 * spread:.1f} % along the train '
                       f'({change:+.3f} m/s^2); the model runs at the entrance speed of the '
                       'first axle')
    v_model = float(np.mean(speeds))
    offsets, sigma, sigma_dof = _offsets(axles, float(np.mean(speeds)), entry,
                                         options.offset_sigma_floor_m)
    candidates = _match(offsets, sigma, sigma_dof, library, options)
    best = candidates[0] if candidates else None
    if best is not None and best.p_value >= options.min_match_p:
        train = next(t for t in library if t.name == best.train)
        speed = float(np.mean(speeds)) / best.scale
        return TrainIdentification(
            OK, tuple(reasons), train, train.name, best.p_value, speed, change,
            float(entry[0]), float(entry[0] + (train.length_m + span_m) / speed), offsets,
            speeds, tuple(candidates))
    if best is None:
        reasons.append(f'no library train has {n} axles: measured pattern with '
                       f'{options.default_axle_load_n / 1e3:g} kN per axle (default)')
    else:
        reasons.append(f'no library train matches (best {best.train}: RMS '
                       f'{best.rms_distance_m:.3g} m, p = {best.p_value:.2g} < '
                       f'{options.min_match_p:g}): measured pattern with '
                       f'{options.default_axle_load_n / 1e3:g} kN per axle (default)')
    model_offsets = v_model * (entry - entry[0])
    train = Train(f'measured-{n}-axles', model_offsets,
                  np.full(n, options.default_axle_load_n), source='wheel detectors')
    return TrainIdentification(
        DEGRADED, tuple(reasons), train, None, 0.0, v_model, change, float(entry[0]),
        float(entry[0] + (train.length_m + span_m) / v_model), offsets, speeds,
        tuple(candidates))


def _line(t: Sequence[float], x: Sequence[float]) -> tuple[float, float]:
    """
    Return the least-squares line x = slope t + intercept through the points.

    The closed form about the means (the normal equations of np.polyfit(t, x, 1), without
    its per-call overhead: a few axles a passage, one line each).

    """
    n = len(t)
    t_mean, x_mean = sum(t) / n, sum(x) / n
    spread = sum((ti - t_mean) ** 2 for ti in t)
    if not spread > 0.0:
        return math.nan, math.nan
    slope = sum((ti - t_mean) * (xi - x_mean) for ti, xi in zip(t, x)) / spread
    return slope, x_mean - slope * t_mean


def _offsets(axles: list[dict[int, float]], mean_speed_m_per_s: float, entry: NDArray,
             floor_m: float) -> tuple[NDArray, float, int]:
    """
    Axle offsets d_j at the mean speed, their 1-sigma [m] and its degrees of freedom.

    At each detector k seeing axles 1 and j, d_jk = v_mean (t_jk - t_1k); d_j is their mean over
    the detectors (an axle not seen with axle 1: from the entry times). A speed error or a
    steady speed change makes d_j a smooth function of the true offsets, which the library
    match absorbs (:func:`_match`). The pulse timing sigma_t comes from the travel times
    t_jk - t_j0 between the farthest detector and each other one, a straight line in j removed
    (braking), var = 2 sigma_t^2; then sigma_d = v_mean sigma_t / sqrt(K) (K detectors per
    axle; the first axle's error is the fitted constant), at least ``floor_m`` (0 degrees of
    freedom when the floor is used).

    """
    first = axles[0]
    offsets = mean_speed_m_per_s * (entry - entry[0])
    for j in range(1, len(axles)):
        common = [k for k in axles[j] if k in first]
        if common:
            offsets[j] = mean_speed_m_per_s * (sum(axles[j][k] - first[k] for k in common)
                                               / len(common))
    residuals, dof, seen = 0.0, 0, []
    detectors = sorted({k for a in axles for k in a})
    for k in detectors[1:]:
        rows = [(j, a[k] - a[detectors[0]]) for j, a in enumerate(axles)
                if k in a and detectors[0] in a]
        if len(rows) < 4:
            continue
        j_axle, travel = np.array(rows).T
        line = np.polyval(np.polyfit(j_axle, travel, 1), j_axle)
        residuals += float(((travel - line) ** 2).sum())
        dof += len(rows) - 2
    seen = sum(len(a) for a in axles) / len(axles)
    sigma = (mean_speed_m_per_s * math.sqrt(residuals / dof / 2.0 / seen)
             if dof else 0.0)
    if sigma <= floor_m:
        return offsets, floor_m, 0
    return offsets, sigma, dof


def _match(offsets: NDArray, sigma_m: float, sigma_dof: int, library: list[Train],
           options: DetectorOptions) -> list[LibraryMatch]:
    """
    Distance of the measured offsets to every library train with the same axle count.

    d = c + d_lib (s + r d_lib) by linear least squares: c absorbs the first axle's pulse
    error (common to every d_j), s the speed error, r a steady speed change (d at the mean
    speed is then quadratic in the true offset); chi^2 of the residual with N - 4 degrees of
    freedom; with sigma estimated from the pulses (``sigma_dof``
    degrees of freedom) the ratio chi^2 / (N - 4) is F-distributed, and its F p-value is used.

    """
    matches = []
    n = offsets.size
    for train in library:
        if train.n_axles != n or n < 5:
            continue
        lib = train.axle_offsets_m
        basis = np.column_stack([np.ones(n), lib, lib ** 2])
        coef, *_ = np.linalg.lstsq(basis, offsets, rcond=None)
        scale = float(coef[1])
        residual = offsets - basis @ coef
        rms = float(np.sqrt(np.mean(residual ** 2)))
        if abs(scale - 1.0) > options.max_scale_deviation:
            matches.append(LibraryMatch(train.name, rms, 0.0, float(scale)))
            continue
        chi2 = float((residual ** 2).sum() / sigma_m ** 2)
        p_value = (stats.f.sf(chi2 / (n - 4), n - 4, sigma_dof) if sigma_dof
                   else stats.chi2.sf(chi2, n - 4))
        matches.append(LibraryMatch(train.name, rms, float(p_value), float(scale)))
    matches.sort(key=lambda m: (-m.p_value, m.rms_distance_m))
    return matches
