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
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

from .plausibility import N_MODES
from .scenario import Scenario
from .solver import passage_peaks, PassagePeaks
from .trains import Train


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
    more = min(max(2 * n_modes, n_modes + 2), int(N_MODES.high))
    if more == n_modes:
        return ModeConvergence(n_modes, peaks, n_modes, peaks)
    more_system = replace(scenario, n_modes=more).solver_system()
    return ModeConvergence(n_modes, peaks, more,
                           passage_peaks(more_system, train, speed_m_per_s))


__all__ = ['ModeConvergence', 'mode_convergence']
