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

"""Envelopes over trains x speeds, resonance speeds, Eurocode checks and efficiency indicators."""

from __future__ import annotations

from dataclasses import dataclass
import math
import time
from typing import Callable, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import eurocode
from .comfort import comfort_level, deflection_comfort, DeflectionComfort
from .interaction import AxleVehicle, DEFAULT_RTOL, interaction_passage
from .modal import ModalSystem
from .solver import batch_peaks, case_peaks, Peaks
from .trains import hslm_a_trains, Train
from .units import KMH_PER_M_PER_S

QUANTITIES = ('acceleration', 'displacement')
REFINE_HALF_WIDTH_KMH = 1.0


def default_speeds_kmh(min_kmh: float = 100.0, max_kmh: float = 420.0,
                       step_kmh: float = 1.0) -> NDArray[np.float64]:
    """Speeds from min to max inclusive [km/h] (EUROCODE.md section 4: 100..420 at 1 km/h)."""
    if not (0.0 < min_kmh <= max_kmh) or not step_kmh > 0.0:
        raise ValueError(
            f'need 0 < min_kmh <= max_kmh and step_kmh > 0, got {min_kmh}, {max_kmh}, {step_kmh}')
    count = int(round((max_kmh - min_kmh) / step_kmh)) + 1
    return min_kmh + step_kmh * np.arange(count)


@dataclass(frozen=True)
class EnvelopeMaximum:
    """
    The extreme of one quantity for one train, with what goes with it.

    ``value`` is the absolute peak (m/s^2 for acceleration, m for displacement);
    ``companion_value`` the other quantity at the same instant (m or m/s^2, positive
    downwards); ``time_s`` from the first axle's entry.

    """

    train: str
    quantity: str
    speed_kmh: float
    value: float
    time_s: float
    companion_value: float


@dataclass(frozen=True, eq=False)
class Envelope:
    """Peak mid-span response for every train (rows) and speed (columns)."""

    train_names: tuple[str, ...]
    speeds_kmh: NDArray[np.float64]
    peaks: Peaks
    maxima: tuple[EnvelopeMaximum, ...]
    resonance_speeds_kmh: dict[str, NDArray[np.float64]]

    @property
    def peak_acceleration_m_per_s2(self) -> NDArray[np.float64]:
        """(T, S) absolute peak accelerations [m/s^2]."""
        return self.peaks.peak_acceleration_m_per_s2

    @property
    def peak_displacement_m(self) -> NDArray[np.float64]:
        """(T, S) absolute peak displacements [m]."""
        return self.peaks.peak_displacement_m

    def maximum(self, train: str, quantity: str = 'acceleration') -> EnvelopeMaximum:
        """Return the refined maximum of one train."""
        for item in self.maxima:
            if item.train == train and item.quantity == quantity:
                return item
        raise KeyError(f'no maximum for train {train!r} and quantity {quantity!r}')

    def worst(self, quantity: str = 'acceleration') -> EnvelopeMaximum:
        """Return the largest refined maximum over all trains."""
        if quantity not in QUANTITIES:
            raise ValueError(f'quantity must be one of {QUANTITIES}, got {quantity!r}')
        return max((m for m in self.maxima if m.quantity == quantity), key=lambda m: m.value)


def envelope(system: ModalSystem, trains: Optional[Sequence[Train]] = None,
             speeds_kmh: Optional[ArrayLike] = None, refine_step_kmh: Optional[float] = 0.1,
             progress: Optional[Callable[[str], None]] = None) -> Envelope:
    """
    Exact peak response of every train at every speed, maxima refined near the peaks.

    Parameters
    ----------
    system : ModalSystem
        The modal model of the deck.
    trains : sequence of Train, optional
        Default: all ten HSLM-A trains.
    speeds_kmh : array_like, optional
        Default :func:`default_speeds_kmh` (100..420 km/h at 1 km/h).
    refine_step_kmh : float or None
        Each train's maximum of each quantity is searched again at this step within
        +-1 km/h of the grid maximum; None keeps the grid maximum.
    progress : callable, optional
        Called with a short line of text as the work proceeds.

    """
    train_list = list(trains) if trains is not None else hslm_a_trains()
    if not train_list:
        raise ValueError('need at least one train')
    speeds = default_speeds_kmh() if speeds_kmh is None else np.atleast_1d(
        np.asarray(speeds_kmh, dtype=float))
    if not np.all(np.isfinite(speeds) & (speeds > 0.0)):
        raise ValueError(f'speeds_kmh must be positive and finite, got {speeds}')
    if progress:
        progress(f'envelope: {len(train_list)} trains x {speeds.size} speeds')
    peaks = batch_peaks(system, train_list, speeds / KMH_PER_M_PER_S)
    fields = {
        'acceleration': ('peak_acceleration_m_per_s2', 'time_of_peak_acceleration_s',
                         'displacement_at_peak_acceleration_m'),
        'displacement': ('peak_displacement_m', 'time_of_peak_displacement_s',
                         'acceleration_at_peak_displacement_m_per_s2'),
    }
    grid_best = {}
    fine = {}
    for k in range(len(train_list)):
        for quantity in QUANTITIES:
            j = int(np.argmax(getattr(peaks, fields[quantity][0])[k]))
            grid_best[k, quantity] = (speeds[j], *(getattr(peaks, f)[k, j]
                                                   for f in fields[quantity]))
            if refine_step_kmh and speeds.size > 1:
                grid = np.arange(speeds[j] - REFINE_HALF_WIDTH_KMH,
                                 speeds[j] + REFINE_HALF_WIDTH_KMH + 0.5 * refine_step_kmh,
                                 refine_step_kmh)
                fine[k, quantity] = grid[(grid >= speeds.min()) & (grid <= speeds.max())]
    refined = {}
    if fine:
        # every train's and quantity's speeds in one batch (case_peaks: no Python between the
        # cases, none on numba's threads), each case once
        keys = list(fine)
        train_index = np.concatenate([np.full(fine[key].size, key[0]) for key in keys])
        fine_kmh = np.concatenate([fine[key] for key in keys])
        _, first, inverse = np.unique(np.stack([train_index, fine_kmh]), axis=1,
                                      return_index=True, return_inverse=True)
        local = case_peaks(system, train_list, train_index[first],
                           fine_kmh[first] / KMH_PER_M_PER_S)
        inverse = inverse.reshape(-1)
        start = 0
        for key in keys:
            rows = inverse[start:start + fine[key].size]
            start += fine[key].size
            refined[key] = [getattr(local, f)[rows] for f in fields[key[1]]]
    maxima = []
    for k, train in enumerate(train_list):
        for quantity in QUANTITIES:
            best = grid_best[k, quantity]
            if (k, quantity) in refined:
                values = refined[k, quantity]
                i = int(np.argmax(values[0]))
                if values[0][i] > best[1]:
                    best = (fine[k, quantity][i], values[0][i], values[1][i], values[2][i])
            maxima.append(EnvelopeMaximum(train.name, quantity, float(best[0]), float(best[1]),
                                          float(best[2]), float(best[3])))
        if progress:
            top = maxima[-2]
            progress(f'  {train.name}: max {top.value:.3f} m/s^2 at {top.speed_kmh:.1f} km/h')
    n0 = system.first_frequency_hz
    resonance = {t.name: eurocode.resonance_speeds_m_per_s(n0, t.coach_length_m) * KMH_PER_M_PER_S
                 for t in train_list if t.coach_length_m}
    return Envelope(tuple(t.name for t in train_list), speeds, peaks, tuple(maxima), resonance)


def efficiency_indicators(peak_acceleration_with_m_per_s2: float,
                          peak_acceleration_without_m_per_s2: float,
                          peak_displacement_with_m: float,
                          peak_displacement_without_m: float) -> tuple[float, float]:
    """
    J1 and J2, the relative reductions of peak acceleration and displacement.

    Notes
    -----
    Eq 12: J1 = 1 - a_max(with VED) / a_max(without VED);
    Eq 13: J2 = 1 - w_max(with VED) / w_max(without VED).

    """
    j1 = 1.0 - peak_acceleration_with_m_per_s2 / peak_acceleration_without_m_per_s2  # Eq 12
    j2 = 1.0 - peak_displacement_with_m / peak_displacement_without_m                # Eq 13
    return j1, j2


@dataclass(frozen=True)
class ComplianceRow:
    """Eurocode verdict of one train over the speeds of an envelope."""

    train: str
    peak_acceleration_m_per_s2: float
    speed_of_peak_acceleration_kmh: float
    acceleration_limit_m_per_s2: float
    peak_displacement_m: float
    speed_of_peak_displacement_kmh: float
    displacement_limit_m: float

    @property
    def acceleration_ok(self) -> bool:
        """Peak deck acceleration within the EN 1990 A2 limit."""
        return self.peak_acceleration_m_per_s2 <= self.acceleration_limit_m_per_s2

    @property
    def displacement_ok(self) -> bool:
        """Peak displacement within L / 600."""
        return self.peak_displacement_m <= self.displacement_limit_m

    @property
    def passes(self) -> bool:
        """Both checks pass."""
        return self.acceleration_ok and self.displacement_ok


def compliance(result: Envelope, span_m: float, track_form: str = 'ballasted',
               acceleration_limit_m_per_s2: Optional[float] = None,
               displacement_limit_m: Optional[float] = None) -> list[ComplianceRow]:
    """
    Pass/fail per train: deck acceleration (EN 1990 A2.4.4.2.1) and displacement L / 600.

    Limits default to the recommended values; a National Annex value may be given instead.

    """
    acc_limit = (eurocode.acceleration_limit_m_per_s2(track_form)
                 if acceleration_limit_m_per_s2 is None else acceleration_limit_m_per_s2)
    disp_limit = (eurocode.displacement_limit_m(span_m) if displacement_limit_m is None
                  else displacement_limit_m)
    rows = []
    for name in result.train_names:
        acc = result.maximum(name, 'acceleration')
        disp = result.maximum(name, 'displacement')
        rows.append(ComplianceRow(name, acc.value, acc.speed_kmh, acc_limit, disp.value,
                                  disp.speed_kmh, disp_limit))
    return rows


@dataclass(frozen=True)
class CoverageRow:
    """
    How a train compares with the HSLM-A envelope at the same speeds (EN 1991-2 E.1 intent).

    ``*_ratio_at_speed`` is the largest ratio train / envelope taken speed by speed (1 or less:
    covered at every speed), ``*_ratio_of_maxima`` the ratio of the two maxima over the speeds.

    """

    train: str
    peak_acceleration_m_per_s2: float
    speed_of_peak_acceleration_kmh: float
    envelope_acceleration_m_per_s2: float
    acceleration_ratio_at_speed: float
    speed_of_acceleration_ratio_kmh: float
    acceleration_ratio_of_maxima: float
    peak_displacement_m: float
    envelope_displacement_m: float
    displacement_ratio_at_speed: float
    speed_of_displacement_ratio_kmh: float
    displacement_ratio_of_maxima: float

    @property
    def covered(self) -> bool:
        """Both of the train's maxima over the speeds within the envelope's."""
        return (self.acceleration_ratio_of_maxima <= 1.0
                and self.displacement_ratio_of_maxima <= 1.0)

    @property
    def covered_at_every_speed(self) -> bool:
        """Acceleration and displacement within the envelope at every speed (stricter)."""
        return self.acceleration_ratio_at_speed <= 1.0 and self.displacement_ratio_at_speed <= 1.0


def hslm_coverage(system: ModalSystem, trains: Sequence[Train], speeds_kmh: ArrayLike,
                  envelope_trains: Optional[Sequence[Train]] = None) -> list[CoverageRow]:
    """
    Each train's exact peaks against the envelope of ``envelope_trains`` (default HSLM-A).

    EN 1991-2 E.1 states HSLM-A's intent: its envelope covers the dynamic effects of the
    interoperable high-speed trains. Both sets are solved at the same speeds (no refinement,
    so that the ratios compare the same instants of the sweep).

    """
    speeds = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
    reference = list(envelope_trains) if envelope_trains is not None else hslm_a_trains()
    if not trains or not reference:
        raise ValueError('need at least one train and one envelope train')
    base = batch_peaks(system, reference, speeds / KMH_PER_M_PER_S)
    peaks = batch_peaks(system, list(trains), speeds / KMH_PER_M_PER_S)
    env_acc = base.peak_acceleration_m_per_s2.max(axis=0)
    env_disp = base.peak_displacement_m.max(axis=0)
    rows = []
    for k, train in enumerate(trains):
        acc = peaks.peak_acceleration_m_per_s2[k]
        disp = peaks.peak_displacement_m[k]
        acc_ratio = acc / env_acc
        disp_ratio = disp / env_disp
        i, j, m = int(np.argmax(acc)), int(np.argmax(acc_ratio)), int(np.argmax(disp_ratio))
        rows.append(CoverageRow(
            train.name, float(acc[i]), float(speeds[i]), float(env_acc.max()),
            float(acc_ratio[j]), float(speeds[j]), float(acc.max() / env_acc.max()),
            float(disp.max()), float(env_disp.max()), float(disp_ratio[m]), float(speeds[m]),
            float(disp.max() / env_disp.max())))
    return rows


# ----------------------------------------------------------------- vehicle-bridge interaction


@dataclass(frozen=True, eq=False)
class InteractionEnvelope:
    """
    Peaks with vehicle-bridge interaction for every train (rows) and speed (columns).

    Arrays (T, S): deck mid-span acceleration [m/s^2] and displacement [m], car-body
    acceleration [m/s^2]. ``maxima`` per train and quantity (``acceleration``,
    ``displacement``, ``body_acceleration``), refined like :func:`envelope`.
    ``seconds_per_train`` is the measured wall time of each train's envelope [s].

    """

    train_names: tuple[str, ...]
    speeds_kmh: NDArray[np.float64]
    peak_acceleration_m_per_s2: NDArray[np.float64]
    peak_displacement_m: NDArray[np.float64]
    peak_body_acceleration_m_per_s2: NDArray[np.float64]
    maxima: tuple[EnvelopeMaximum, ...]
    vehicle: AxleVehicle
    rtol: float
    passages: int
    seconds_per_train: tuple[float, ...]

    def maximum(self, train: str, quantity: str = 'acceleration') -> EnvelopeMaximum:
        """Return the refined maximum of one train."""
        for item in self.maxima:
            if item.train == train and item.quantity == quantity:
                return item
        raise KeyError(f'no maximum for train {train!r} and quantity {quantity!r}')


def interaction_work(n_trains: int, n_speeds: int, refine_step_kmh: Optional[float],
                     step_kmh: float) -> int:
    """Passages an interaction envelope integrates: the grid, then each train's refinement."""
    refine = 0
    if refine_step_kmh and n_speeds > 1:
        refine = int(2 * min(REFINE_HALF_WIDTH_KMH, step_kmh) / refine_step_kmh) + 1
    return n_trains * (n_speeds + refine)


_INTERACTION_FIELDS = {
    'acceleration': ('peak_acceleration_m_per_s2', 'time_of_peak_acceleration_s'),
    'displacement': ('peak_displacement_m', 'time_of_peak_displacement_s'),
    'body_acceleration': ('peak_body_acceleration_m_per_s2', 'time_of_peak_body_acceleration_s'),
}


def interaction_envelope(system: ModalSystem, trains: Sequence[Train], speeds_kmh: ArrayLike,
                         vehicle: AxleVehicle, refine_step_kmh: Optional[float] = 0.1,
                         rtol: float = DEFAULT_RTOL,
                         progress: Optional[Callable[[str], None]] = None
                         ) -> InteractionEnvelope:
    """
    :func:`.interaction.interaction_passage` for every train x speed, maxima refined.

    Each passage is integrated (about 5 ms compiled), so one refinement per train: the speeds at
    ``refine_step_kmh`` within +-min(1 km/h, grid step) of the grid's deck-acceleration
    maximum; every quantity's maximum is then taken over the grid and those speeds.

    """
    train_list = list(trains)
    if not train_list:
        raise ValueError('need at least one train')
    speeds = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
    if not np.all(np.isfinite(speeds) & (speeds > 0.0)):
        raise ValueError(f'speeds_kmh must be positive and finite, got {speeds}')
    shape = (len(train_list), speeds.size)
    acc, disp, body = np.zeros(shape), np.zeros(shape), np.full(shape, np.nan)
    maxima: list[EnvelopeMaximum] = []
    seconds: list[float] = []
    passages = 0
    step = float(np.min(np.diff(speeds))) if speeds.size > 1 else 0.0
    for k, train in enumerate(train_list):
        start = time.perf_counter()
        results = []
        for j, speed in enumerate(speeds):
            result = interaction_passage(system, train, float(speed) / KMH_PER_M_PER_S,
                                         vehicle, rtol=rtol)
            results.append((float(speed), result))
            acc[k, j] = result.peak_acceleration_m_per_s2
            disp[k, j] = result.peak_displacement_m
            body[k, j] = result.peak_body_acceleration_m_per_s2
        passages += speeds.size
        if refine_step_kmh and speeds.size > 1:
            j = int(np.argmax(acc[k]))
            half = min(REFINE_HALF_WIDTH_KMH, step)
            fine = np.arange(speeds[j] - half, speeds[j] + half + 0.5 * refine_step_kmh,
                             refine_step_kmh)
            fine = fine[(fine >= speeds.min()) & (fine <= speeds.max())]
            for speed in fine:
                results.append((float(speed), interaction_passage(
                    system, train, float(speed) / KMH_PER_M_PER_S, vehicle, rtol=rtol)))
            passages += fine.size
        for quantity, (key, time_key) in _INTERACTION_FIELDS.items():
            values = np.array([getattr(r, key) for _, r in results])
            if np.all(np.isnan(values)):
                maxima.append(EnvelopeMaximum(train.name, quantity, math.nan, math.nan,
                                              math.nan, math.nan))
                continue
            best_speed, best = results[int(np.nanargmax(values))]
            maxima.append(EnvelopeMaximum(train.name, quantity, best_speed,
                                          float(getattr(best, key)),
                                          float(getattr(best, time_key)), math.nan))
        seconds.append(time.perf_counter() - start)
        if progress:
            top = maxima[-3]
            progress(f'  {train.name} (interaction): max {top.value:.3f} m/s^2 at '
                     f'{top.speed_kmh:.1f} km/h, {seconds[-1]:.1f} s')
    return InteractionEnvelope(tuple(t.name for t in train_list), speeds, acc, disp, body,
                               tuple(maxima), vehicle, rtol, passages, tuple(seconds))


@dataclass(frozen=True)
class ComfortRow:
    """
    Passenger comfort of one train over an interaction envelope (EN 1990 A2.4.4.3).

    The largest car-body acceleration [m/s^2] with its Table A2.9 level, and the largest deck
    displacement [m] against Figure A2.3 at the speed where it occurs.

    """

    train: str
    peak_body_acceleration_m_per_s2: float
    speed_of_peak_body_acceleration_kmh: float
    level: str
    deflection: DeflectionComfort


def comfort_rows(result: InteractionEnvelope, span_m: float,
                 level: str = 'very_good') -> list[ComfortRow]:
    """Table A2.9 level and the Figure A2.3 deflection check per train."""
    rows = []
    for name in result.train_names:
        body = result.maximum(name, 'body_acceleration')
        disp = result.maximum(name, 'displacement')
        rows.append(ComfortRow(name, body.value, body.speed_kmh, comfort_level(body.value),
                               deflection_comfort(span_m, disp.speed_kmh, disp.value, level)))
    return rows


def interaction_compliance(result: InteractionEnvelope, span_m: float,
                           track_form: str = 'ballasted') -> list[ComplianceRow]:
    """Return the deck verdicts of :func:`compliance` on the interaction peaks."""
    acc_limit = eurocode.acceleration_limit_m_per_s2(track_form)
    disp_limit = eurocode.displacement_limit_m(span_m)
    rows = []
    for name in result.train_names:
        acc = result.maximum(name, 'acceleration')
        disp = result.maximum(name, 'displacement')
        rows.append(ComplianceRow(name, acc.value, acc.speed_kmh, acc_limit, disp.value,
                                  disp.speed_kmh, disp_limit))
    return rows
