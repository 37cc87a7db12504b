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
How a passage's peak acceleration moves when the model keeps more modes.

A modal model truncated at N modes (the paper's one, or EN 1991-2's cut-off max(30 Hz,
1.5 n0, n3)) leaves out the higher modes, which carry most of the acceleration at low speeds
and on short spans. :func:`mode_convergence` solves the same passage exactly with twice the
modes and at least two more (on a simply supported span the even modes vanish at mid-span, so
1 -> 2 modes would show no change), at most the plausibility bound, and says how much the
peaks changed, so that a truncation is visible where it matters.

An envelope's maxima get the same check (:func:`maxima_convergence`: one passage with more
modes at each train's maximum, so a sweep's cost barely moves), and
:func:`converged_modes` raises the mode count by two at a time until the peak acceleration
of one passage changes by less than a tolerance, within the plausibility bound of the modes
(refused beyond it rather than taken as converged). :func:`eurocode_cutoff_peaks` gives the
same passage with EN 1990 A2.4.4.2.1(4)P's cut-off max(30 Hz, 1.5 n0, n3).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

from typing import Mapping, Optional, Sequence

from .plausibility import Bound, N_MODES
from .scenario import Scenario
from .solver import passage_peaks, PassagePeaks
from .sweep import EnvelopeMaximum
from .trains import Train
from .units import KMH_PER_M_PER_S

# The relative change of a peak below which more modes count as converged [-].
CONVERGENCE_TOLERANCE = Bound('convergence tolerance', 1e-6, 0.5, '(relative)')
DEFAULT_CONVERGENCE_TOLERANCE = 0.01
# Modes added at each step of converged_modes: on a simply supported span the even modes
# vanish at mid-span (phi_n(L / 2) = sin(n pi / 2)), so a step of one would stall on them.
CONVERGENCE_MODE_STEP = 2


def more_modes_count(n_modes: int) -> int:
    """Return max(2 N, N + 2), at most the plausibility bound of the modes."""
    return min(max(2 * n_modes, n_modes + 2), int(N_MODES.high))


@dataclass(frozen=True)
class ModeConvergence:
    """
    The peaks of one passage with the scenario's modes and with more.

    ``more_modes`` equals ``n_modes`` (and the changes are nan) when the scenario already
    holds the most modes the suite takes (``plausibility.N_MODES``).

    """

    n_modes: int
    peaks: PassagePeaks
    more_modes: int
    more_peaks: PassagePeaks

    @property
    def acceleration_change(self) -> float:
        """Return the relative change of the peak acceleration with more modes [-]."""
        if self.more_modes == self.n_modes:
            return math.nan
        return (self.more_peaks.peak_acceleration_m_per_s2
                / self.peaks.peak_acceleration_m_per_s2 - 1.0)

    @property
    def displacement_change(self) -> float:
        """Return the relative change of the peak displacement with more modes [-]."""
        if self.more_modes == self.n_modes:
            return math.nan
        return self.more_peaks.peak_displacement_m / self.peaks.peak_displacement_m - 1.0

    def summary(self) -> str:
        """Describe the change in one line (for the command line)."""
        if self.more_modes == self.n_modes:
            return (f'mode convergence: {self.n_modes} modes is the most the suite takes '
                    f'({N_MODES.rule()}): not checked')
        return (f'mode convergence: peak acceleration '
                f'{self.peaks.peak_acceleration_m_per_s2:.4f} m/s^2 with {self.n_modes} '
                f'mode(s), {self.more_peaks.peak_acceleration_m_per_s2:.4f} with '
                f'{self.more_modes} ({100 * self.acceleration_change:+.2f} %); peak '
                f'displacement {100 * self.displacement_change:+.3f} %')


def mode_convergence(scenario: Scenario, train: Train, speed_m_per_s: float,
                     peaks: PassagePeaks | None = None) -> ModeConvergence:
    """
    Solve one passage with the scenario's N modes and with max(2 N, N + 2), exactly.

    Parameters
    ----------
    scenario : Scenario
        The deck, its dampers and its mode count N.
    train : Train
        The train as it loads the deck (after the scenario's track).
    speed_m_per_s : float
        Train speed [m/s].
    peaks : PassagePeaks, optional
        The peaks with N modes, if already computed (not computed again).

    """
    n_modes = scenario.n_modes
    if peaks is None:
        peaks = passage_peaks(scenario.solver_system(), train, speed_m_per_s)
    more = more_modes_count(n_modes)
    if more == n_modes:
        return ModeConvergence(n_modes, peaks, n_modes, peaks)
    more_system = replace(scenario, n_modes=more).solver_system()
    return ModeConvergence(n_modes, peaks, more,
                           passage_peaks(more_system, train, speed_m_per_s))


def _peaks_with(scenario: Scenario, n_modes: int, train: Train,
                speed_m_per_s: float) -> PassagePeaks:
    return passage_peaks(replace(scenario, n_modes=n_modes).solver_system(), train,
                         speed_m_per_s)


@dataclass(frozen=True)
class MaximumConvergence:
    """
    One envelope maximum (a train's worst passage) solved again with more modes.

    ``speed_kmh`` is the maximum's speed [km/h]; ``convergence`` the passage at that speed
    with the scenario's N modes and with max(2 N, N + 2) (:func:`mode_convergence`).

    """

    train: str
    speed_kmh: float
    convergence: ModeConvergence

    def as_dict(self) -> dict:
        """Return the figures by name (for JSON and CSV), units in the names."""
        c = self.convergence
        return {'train': self.train, 'speed_kmh': self.speed_kmh, 'n_modes': c.n_modes,
                'peak_acceleration_m_per_s2': c.peaks.peak_acceleration_m_per_s2,
                'more_modes': c.more_modes,
                'more_modes_peak_acceleration_m_per_s2':
                    c.more_peaks.peak_acceleration_m_per_s2,
                'acceleration_change': c.acceleration_change,
                'peak_displacement_m': c.peaks.peak_displacement_m,
                'more_modes_peak_displacement_m': c.more_peaks.peak_displacement_m,
                'displacement_change': c.displacement_change}


def maxima_convergence(scenario: Scenario, trains: Mapping[str, Train],
                       maxima: Sequence[EnvelopeMaximum]) -> list[MaximumConvergence]:
    """
    Solve each acceleration maximum of an envelope again with max(2 N, N + 2) modes.

    Parameters
    ----------
    scenario : Scenario
        The scenario the envelope was computed with (its N modes).
    trains : mapping of str to Train
        The envelope's trains by name, as they load the deck.
    maxima : sequence of EnvelopeMaximum
        The envelope's maxima (:attr:`.sweep.Envelope.maxima`); the displacement ones are
        skipped.

    """
    n_modes = scenario.n_modes
    more = more_modes_count(n_modes)
    system = scenario.solver_system()          # each system built once for all the maxima
    more_system = replace(scenario, n_modes=more).solver_system() if more != n_modes else None
    result = []
    for item in maxima:
        if item.quantity != 'acceleration':
            continue
        train, speed_m_per_s = trains[item.train], item.speed_kmh / KMH_PER_M_PER_S
        peaks = passage_peaks(system, train, speed_m_per_s)
        more_peaks = (peaks if more_system is None
                      else passage_peaks(more_system, train, speed_m_per_s))
        result.append(MaximumConvergence(
            item.train, item.speed_kmh,
            ModeConvergence(n_modes, peaks, more if more_system else n_modes, more_peaks)))
    return result


@dataclass(frozen=True)
class ConvergedModes:
    """
    The mode count at which one passage's peak acceleration stops moving.

    ``mode_counts`` and ``peak_acceleration_m_per_s2`` are the counts tried (N, N + 2, ...)
    and the peak [m/s^2] with each; ``n_modes`` the first count whose peak differs from the
    previous count's by less than ``tolerance`` (relative), ``change`` that difference.

    """

    n_modes: int
    tolerance: float
    mode_counts: tuple[int, ...]
    peak_acceleration_m_per_s2: tuple[float, ...]

    @property
    def peak(self) -> float:
        """Return the peak acceleration with the converged count [m/s^2]."""
        return self.peak_acceleration_m_per_s2[-1]

    @property
    def change(self) -> float:
        """Return the relative change of the last step [-]."""
        values = self.peak_acceleration_m_per_s2
        return values[-1] / values[-2] - 1.0

    def summary(self) -> str:
        """Describe the result in one line (for the command line)."""
        return (f'converged modes: {self.n_modes} (peak acceleration {self.peak:.4f} m/s^2, '
                f'{100 * self.change:+.3f} % from {self.mode_counts[-2]} modes, tolerance '
                f'{100 * self.tolerance:g} %; tried {", ".join(map(str, self.mode_counts))})')


def converged_modes(scenario: Scenario, train: Train, speed_m_per_s: float,
                    tolerance: float = DEFAULT_CONVERGENCE_TOLERANCE,
                    start_modes: Optional[int] = None) -> ConvergedModes:
    """
    Raise the mode count by two until one passage's peak acceleration changes by < tolerance.

    Counts N, N + 2, N + 4, ... up to the bound (N the scenario's, or ``start_modes``; never
    a last step of one, which on a simply supported span may add a mode that vanishes at
    mid-span and so look converged); the answer is the first count M whose peak a(M)
    differs from the previous count's by less than the tolerance,
    |a(M) / a(M - 2) - 1| < tolerance.

    Raises
    ------
    ValueError
        When the tolerance is outside :data:`CONVERGENCE_TOLERANCE`, or the change is still
        at or above it at the plausibility bound of the modes (``plausibility.N_MODES``):
        the count would be unbounded, so it is refused rather than reported as converged.

    """
    CONVERGENCE_TOLERANCE.check(tolerance, 'convergence tolerance')
    n_modes = N_MODES.check(scenario.n_modes if start_modes is None else start_modes,
                            'start modes')
    counts = [n_modes]
    values = [_peaks_with(scenario, n_modes, train, speed_m_per_s).peak_acceleration_m_per_s2]
    while counts[-1] + CONVERGENCE_MODE_STEP <= N_MODES.high:
        counts.append(counts[-1] + CONVERGENCE_MODE_STEP)
        values.append(_peaks_with(scenario, counts[-1], train,
                                  speed_m_per_s).peak_acceleration_m_per_s2)
        if abs(values[-1] / values[-2] - 1.0) < tolerance:
            return ConvergedModes(counts[-1], float(tolerance), tuple(counts), tuple(values))
    last = (f'{100 * (values[-1] / values[-2] - 1.0):+.3f} % from {counts[-2]} to {counts[-1]}'
            if len(counts) > 1 else f'no count above {counts[0]} to try')
    raise ValueError(
        f'--modes converged: the peak acceleration still changes by at least '
        f'{100 * tolerance:g} % at {counts[-1]} modes ({last}), the bound of the mode count '
        f'({N_MODES.rule()}): not converged; raise --convergence-tolerance')


@dataclass(frozen=True)
class EurocodeCutoff:
    """One passage with EN 1990 A2.4.4.2.1(4)P's modes beside the scenario's N modes."""

    n_modes: int
    cutoff_modes: int
    cutoff_frequency_hz: float
    peaks: PassagePeaks
    cutoff_peaks: PassagePeaks

    @property
    def acceleration_change(self) -> float:
        """Return the relative change of the peak acceleration with the cut-off's modes [-]."""
        return (self.cutoff_peaks.peak_acceleration_m_per_s2
                / self.peaks.peak_acceleration_m_per_s2 - 1.0)

    def summary(self) -> str:
        """Describe the comparison in one line (for the command line)."""
        return (f'Eurocode cut-off max(30 Hz, 1.5 n0, n3) = {self.cutoff_frequency_hz:.2f} Hz: '
                f'{self.cutoff_modes} mode(s), peak acceleration '
                f'{self.cutoff_peaks.peak_acceleration_m_per_s2:.4f} m/s^2 '
                f'({100 * self.acceleration_change:+.2f} % from {self.n_modes} mode(s))')


def eurocode_cutoff_peaks(scenario: Scenario, train: Train,
                          speed_m_per_s: float) -> Optional[EurocodeCutoff]:
    """
    Solve one passage with every mode up to max(30 Hz, 1.5 n0, n3) (EN 1990 A2.4.4.2.1(4)P).

    Return None when the cut-off keeps the scenario's own mode count (nothing differs).

    """
    bridge = scenario.bridge
    count = min(bridge.eurocode_mode_count(), int(N_MODES.high))
    if count == scenario.n_modes:
        return None
    return EurocodeCutoff(scenario.n_modes, count, bridge.eurocode_cutoff_frequency_hz(),
                          _peaks_with(scenario, scenario.n_modes, train, speed_m_per_s),
                          _peaks_with(scenario, count, train, speed_m_per_s))


__all__ = ['CONVERGENCE_TOLERANCE', 'ConvergedModes', 'converged_modes',
           'DEFAULT_CONVERGENCE_TOLERANCE', 'eurocode_cutoff_peaks', 'EurocodeCutoff',
           'maxima_convergence', 'MaximumConvergence', 'ModeConvergence', 'mode_convergence',
           'more_modes_count']
