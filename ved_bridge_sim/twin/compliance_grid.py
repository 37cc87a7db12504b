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
The predicted compliance between envelopes at grid nodes: what a passage reuses from the last.

The twin's predicted compliance is the envelope (10 HSLM-A trains x 321 speeds, the compiled
kernels: 25-40 ms) at the tracked xi_T and n0, which move little from one passage to the next.
:class:`ComplianceGrid` computes the envelope's peak accelerations at nodes of a geometric grid
in (xi_T, n0) (steps ``damping_step`` and ``frequency_step``, relative) and interpolates the
peaks at the estimate bilinearly in (ln xi_T, ln n0) of ln peak (exact for a peak proportional
to a power of xi_T, as at resonance, Eq 8's 1 / xi regime). The four nodes of the estimate's
cell are computed once and kept (the last ``kept_nodes``): a passage whose estimate stays in the
cell costs an interpolation, one that crosses into a neighbouring cell two new envelopes.

The error: every interpolated peak is within ``PEAK_TOLERANCE`` of the envelope's worst peak
of the direct envelope at the estimate (at most 7e-4 of it measured with the default steps on
the paper bridges, 0.5-1.1 x their design xi_T, n0 +-3 %; test/twin/test_compliance_grid.py
holds it on random estimates). The verdict is the direct one's: when any interpolated peak lies
within that of the limit (so that the interpolation could put it on the wrong side), the
envelope is computed directly at the estimate; otherwise every train's first speed above the
limit (``exceeding``) is the direct envelope's exactly. The worst peak is within the tolerance;
its train and speed are the direct's or ones whose direct peak is within the tolerance of it.
"""

from __future__ import annotations

from collections import OrderedDict
import math
from typing import Callable, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .health import PredictedCompliance

from ..physics import eurocode
from ..physics.modal import ModalModel
from ..physics.sweep import default_speeds_kmh, envelope
from ..physics.trains import hslm_a_trains, Train

DAMPING_STEP = 0.02          # relative step of the xi_T nodes [-]
FREQUENCY_STEP = 0.001       # relative step of the n0 nodes [-]
PEAK_TOLERANCE = 2.0e-3      # interpolated peaks within this x the worst peak of the direct [-]
KEPT_NODES = 16


class ComplianceGrid:
    """
    The predicted compliance at (xi_T, n0) from envelopes at the nodes around it.

    Parameters
    ----------
    system_at : callable
        (total_damping_ratio [-], first_frequency_hz [Hz]) -> the modal model whose envelope is
        the compliance there (the twin's updated scenario's).
    trains : sequence of Train, optional
        Default: the ten HSLM-A trains.
    speeds_kmh : array_like, optional
        Default 100-420 km/h at 1 km/h.
    track_form : str
        The acceleration limit's track form (EN 1990 A2.4.4.2.1).
    damping_step, frequency_step : float
        Relative steps of the grid [-].

    """

    def __init__(self, system_at: Callable[[float, float], ModalModel],
                 trains: Optional[Sequence[Train]] = None,
                 speeds_kmh: Optional[Sequence[float]] = None, track_form: str = 'ballasted',
                 damping_step: float = DAMPING_STEP,
                 frequency_step: float = FREQUENCY_STEP) -> None:
        for name, step in (('damping_step', damping_step), ('frequency_step', frequency_step)):
            if not (math.isfinite(step) and 0.0 < step < 0.5):
                raise ValueError(f'{name} must be in (0, 0.5), got {step!r}')
        self._system_at = system_at
        self.trains = list(hslm_a_trains() if trains is None else trains)
        self.speeds_kmh = (default_speeds_kmh() if speeds_kmh is None
                           else np.asarray(speeds_kmh, dtype=float))
        self.limit_m_per_s2 = eurocode.acceleration_limit_m_per_s2(track_form)
        self._log_steps = (math.log1p(damping_step), math.log1p(frequency_step))
        self._nodes: OrderedDict[tuple[int, int], NDArray[np.float64]] = OrderedDict()
        self.envelopes_run = 0          # node envelopes and direct ones, for the bench
        self.direct_runs = 0

    def _node_peaks(self, node: tuple[int, int]) -> NDArray[np.float64]:
        if node in self._nodes:
            self._nodes.move_to_end(node)
            return self._nodes[node]
        xi = math.exp(node[0] * self._log_steps[0])
        n0 = math.exp(node[1] * self._log_steps[1])
        peaks = self._peaks(self._system_at(xi, n0))
        self._nodes[node] = peaks
        while len(self._nodes) > KEPT_NODES:
            self._nodes.popitem(last=False)
        return peaks

    def _peaks(self, system: ModalModel) -> NDArray[np.float64]:
        self.envelopes_run += 1
        result = envelope(system, self.trains, self.speeds_kmh, refine_step_kmh=None)
        return result.peaks.peak_acceleration_m_per_s2

    def interpolated_peaks(self, total_damping_ratio: float,
                           first_frequency_hz: float) -> NDArray[np.float64]:
        """Return the peak accelerations (trains x speeds) interpolated at the estimate [m/s^2]."""
        if not (total_damping_ratio > 0.0 and first_frequency_hz > 0.0):
            raise ValueError(f'need a positive xi_T and n0, got {total_damping_ratio!r}, '
                             f'{first_frequency_hz!r}')
        u = math.log(total_damping_ratio) / self._log_steps[0]
        v = math.log(first_frequency_hz) / self._log_steps[1]
        i, j = math.floor(u), math.floor(v)
        a, b = u - i, v - j
        log_peaks = ((1.0 - a) * (1.0 - b) * np.log(self._node_peaks((i, j)))
                     + a * (1.0 - b) * np.log(self._node_peaks((i + 1, j)))
                     + (1.0 - a) * b * np.log(self._node_peaks((i, j + 1)))
                     + a * b * np.log(self._node_peaks((i + 1, j + 1))))
        return np.exp(log_peaks)

    def compliance(self, total_damping_ratio: float,
                   first_frequency_hz: float) -> PredictedCompliance:
        """Return the predicted compliance at the estimate (direct near the limit)."""
        peaks = self.interpolated_peaks(total_damping_ratio, first_frequency_hz)
        # the bound on the interpolation, with a margin: the worst interpolated peak may itself
        # be below the direct one's by the tolerance
        bound = PEAK_TOLERANCE * float(peaks.max()) / (1.0 - PEAK_TOLERANCE)
        if np.any(np.abs(peaks - self.limit_m_per_s2) <= bound):
            self.direct_runs += 1
            peaks = self._peaks(self._system_at(total_damping_ratio, first_frequency_hz))
        return compliance_of_peaks(peaks, self.trains, self.speeds_kmh, self.limit_m_per_s2,
                                   total_damping_ratio, first_frequency_hz)


def compliance_of_peaks(peaks_m_per_s2: NDArray, trains: Sequence[Train],
                        speeds_kmh: NDArray, limit_m_per_s2: float,
                        total_damping_ratio: float,
                        first_frequency_hz: float) -> PredictedCompliance:
    """
    Return the compliance of an envelope's peaks: the worst train and speed, the exceedances.

    As :func:`.health.predicted_compliance` reads its envelope: each train's first speed above
    the limit; the worst, the first train's grid maximum among the largest.

    """
    exceeding = []
    best = (-math.inf, '', math.nan)
    for k, train in enumerate(trains):
        above = np.flatnonzero(peaks_m_per_s2[k] > limit_m_per_s2)
        if above.size:
            exceeding.append((train.name, float(speeds_kmh[above[0]])))
        j = int(np.argmax(peaks_m_per_s2[k]))
        if peaks_m_per_s2[k, j] > best[0]:
            best = (float(peaks_m_per_s2[k, j]), train.name, float(speeds_kmh[j]))
    return PredictedCompliance(total_damping_ratio, first_frequency_hz, limit_m_per_s2,
                               best[1], best[0], best[2], tuple(exceeding))
