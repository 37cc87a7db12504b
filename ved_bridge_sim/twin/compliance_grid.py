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
and interpolates them at the estimate; the nodes are computed once and kept (the last
``KEPT_NODES``), so a passage whose estimate stays between the same nodes costs an
interpolation. An estimate whose nodes are not all kept (a first passage, a damper that failed
since the last one) takes the direct envelope at the estimate instead, one envelope on the
compliance's speeds (a node's one-mode envelope has four times as many), and leaves its nodes to
:meth:`ComplianceGrid.prefetch`, which computes between passages the estimate's own bracket and
then the brackets on either side (the twin node's worker runs it after each passage). The peaks are
interpolated linearly in ln xi_T of ln peak (exact for a peak proportional to a power of
xi_T, as at resonance where it goes as 1 / xi).

One mode (the twin's scenarios): n0 needs no nodes. With omega' = lambda omega and
v' = lambda v, q(lambda t) / lambda^2 solves q'' + 2 xi omega' q' + omega'^2 q = f(v' t) / M
(Eq 4 with one mode, the load's shape unchanged) when q solves it at (omega, v), so the peak
acceleration at (v', n0') is the one at (v, n0): the envelope at n0 is the reference's (the
node's, at ``reference_frequency_hz``) read at the speeds v n0_ref / n0, linearly between the
node's speeds (``FINE_STEP_KMH`` apart, over the speeds widened by ``SCALED_RANGE``). The
nodes are then in xi_T only (``damping_step``); an n0 further than SCALED_RANGE from the
reference, or several modes, use nodes in (xi_T, n0) as well (bilinear in the logs,
``frequency_step``).

The error: every interpolated peak is within ``PEAK_TOLERANCE`` of the worst peak of the
direct envelope at the estimate (at most 8e-4 of it measured on the paper bridges, 0.5-1.1 x
their design xi_T, n0 +-3 %; test/twin/test_compliance_grid.py holds it on random estimates).
The verdict is the direct one's: the cases (train, speed) whose interpolated peak lies within
that of the limit (so that the interpolation could put them on the wrong side) are computed
exactly at the estimate (:func:`.solver.case_peaks`, the envelope's kernel on those cases
only), so every train's first speed above the limit (``exceeding``) is the direct envelope's
exactly. The worst peak is within the tolerance; its train and speed are the direct's or
ones whose direct peak is within the tolerance of it. A deck near its limit pays those few
cases at every passage (tens of cases: about a millisecond).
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
from ..physics.solver import case_peaks
from ..physics.sweep import default_speeds_kmh, envelope
from ..physics.trains import hslm_a_trains, Train
from ..physics.units import KMH_PER_M_PER_S

DAMPING_STEP = 0.02          # relative step of the xi_T nodes [-]
FREQUENCY_STEP = 0.001       # relative step of the n0 nodes [-]
PEAK_TOLERANCE = 2.0e-3      # interpolated peaks within this x the worst peak of the direct [-]
KEPT_NODES = 16
FINE_STEP_KMH = 0.25         # the speeds of a one-mode node [km/h]
SCALED_RANGE = 0.04          # n0 within this (relative) of the reference: one-mode nodes [-]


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
    reference_frequency_hz : float, optional
        The n0 of a one-mode deck's nodes [Hz] (its envelope at another n0 is theirs at
        rescaled speeds); None: nodes in n0 too (several modes).

    """

    def __init__(self, system_at: Callable[[float, float], ModalModel],
                 trains: Optional[Sequence[Train]] = None,
                 speeds_kmh: Optional[Sequence[float]] = None, track_form: str = 'ballasted',
                 damping_step: float = DAMPING_STEP,
                 frequency_step: float = FREQUENCY_STEP,
                 reference_frequency_hz: Optional[float] = None) -> None:
        for name, step in (('damping_step', damping_step), ('frequency_step', frequency_step)):
            if not (math.isfinite(step) and 0.0 < step < 0.5):
                raise ValueError(f'{name} must be in (0, 0.5), got {step!r}')
        self._system_at = system_at
        self.trains = list(hslm_a_trains() if trains is None else trains)
        self.speeds_kmh = (default_speeds_kmh() if speeds_kmh is None
                           else np.asarray(speeds_kmh, dtype=float))
        self.limit_m_per_s2 = eurocode.acceleration_limit_m_per_s2(track_form)
        self._log_steps = (math.log1p(damping_step), math.log1p(frequency_step))
        self._nodes: OrderedDict[tuple, NDArray[np.float64]] = OrderedDict()
        self.reference_frequency_hz = reference_frequency_hz
        low, high = self.speeds_kmh.min(), self.speeds_kmh.max()
        self._fine_kmh = np.arange(low * (1.0 - SCALED_RANGE) / (1.0 + 1e-3),
                                   high * (1.0 + SCALED_RANGE) * (1.0 + 1e-3) + FINE_STEP_KMH,
                                   FINE_STEP_KMH)
        self.envelopes_run = 0          # envelopes computed, nodes and direct (the bench counts)
        self.direct_envelopes = 0       # estimates answered by the direct envelope (nodes missing)
        self.direct_runs = 0            # estimates with cases near the limit computed exactly
        self.direct_cases = 0

    def _node_peaks(self, node: tuple) -> NDArray[np.float64]:
        if node in self._nodes:
            self._nodes.move_to_end(node)
            return self._nodes[node]
        xi = math.exp(node[0] * self._log_steps[0])
        if node[1] is None:                       # one mode: the reference n0, fine speeds
            peaks = self._peaks(self._system_at(xi, self.reference_frequency_hz),
                                self._fine_kmh)
        else:
            peaks = self._peaks(self._system_at(xi, math.exp(node[1] * self._log_steps[1])))
        self._nodes[node] = peaks
        while len(self._nodes) > KEPT_NODES:
            self._nodes.popitem(last=False)
        return peaks

    def _peaks(self, system: ModalModel,
               speeds_kmh: Optional[NDArray] = None) -> NDArray[np.float64]:
        self.envelopes_run += 1
        result = envelope(system, self.trains,
                          self.speeds_kmh if speeds_kmh is None else speeds_kmh,
                          refine_step_kmh=None)
        return result.peaks.peak_acceleration_m_per_s2

    def interpolated_peaks(self, total_damping_ratio: float,
                           first_frequency_hz: float) -> NDArray[np.float64]:
        """Return the peak accelerations (trains x speeds) interpolated at the estimate [m/s^2]."""
        _check_estimate(total_damping_ratio, first_frequency_hz)
        u = math.log(total_damping_ratio) / self._log_steps[0]
        i = math.floor(u)
        a = u - i
        if self._scaled(first_frequency_hz):
            fine = np.exp((1.0 - a) * np.log(self._node_peaks((i, None)))
                          + a * np.log(self._node_peaks((i + 1, None))))
            # the reference's speeds
            at = self.speeds_kmh * self.reference_frequency_hz / first_frequency_hz
            return np.array([np.interp(at, self._fine_kmh, row) for row in fine])
        v = math.log(first_frequency_hz) / self._log_steps[1]
        j = math.floor(v)
        b = v - j
        log_peaks = ((1.0 - a) * (1.0 - b) * np.log(self._node_peaks((i, j)))
                     + a * (1.0 - b) * np.log(self._node_peaks((i + 1, j)))
                     + (1.0 - a) * b * np.log(self._node_peaks((i, j + 1)))
                     + a * b * np.log(self._node_peaks((i + 1, j + 1))))
        return np.exp(log_peaks)

    def _scaled(self, first_frequency_hz: float) -> bool:
        """Whether the nodes at n0 are the reference's one-mode nodes (nodes in xi_T only)."""
        ref = self.reference_frequency_hz
        return ref is not None and abs(first_frequency_hz / ref - 1.0) <= SCALED_RANGE

    def _nodes_around(self, first_frequency_hz: float, xi_nodes: Sequence[int]) -> list:
        """Return the nodes at the xi_T node indices ``xi_nodes`` around the estimate's n0."""
        if self._scaled(first_frequency_hz):
            return [(k, None) for k in xi_nodes]
        j = math.floor(math.log(first_frequency_hz) / self._log_steps[1])
        return [(k, m) for k in xi_nodes for m in (j, j + 1)]

    def _bracket(self, total_damping_ratio: float, first_frequency_hz: float) -> list:
        """Return the nodes :meth:`interpolated_peaks` reads at the estimate."""
        i = math.floor(math.log(total_damping_ratio) / self._log_steps[0])
        return self._nodes_around(first_frequency_hz, (i, i + 1))

    def prefetch(self, total_damping_ratio: float, first_frequency_hz: float) -> int:
        """
        Compute the nearest node not yet kept around the estimate; return how many.

        First the estimate's own bracket (which :meth:`compliance` left to the direct envelope
        when it was not kept), then the nodes beyond it: the next estimate, a passage later, is
        usually in this bracket or the next one. Run between passages (the node's worker does
        it after each), this makes that next one an interpolation. At most one node envelope a
        call (the xi_T side nearer the estimate first, then the other); 0 when the bracket and
        both neighbours (and their n0 nodes) are kept.
        """
        if not (total_damping_ratio > 0.0 and first_frequency_hz > 0.0):
            return 0
        u = math.log(total_damping_ratio) / self._log_steps[0]
        i = math.floor(u)
        sides = (i - 1, i + 2) if u - i < 0.5 else (i + 2, i - 1)
        wanted = (self._bracket(total_damping_ratio, first_frequency_hz)
                  + self._nodes_around(first_frequency_hz, sides))
        for node in wanted:
            if node not in self._nodes:
                self._node_peaks(node)
                return 1
        return 0

    def compliance(self, total_damping_ratio: float,
                   first_frequency_hz: float) -> PredictedCompliance:
        """
        Return the predicted compliance at the estimate (cases near the limit exact).

        Interpolated when the estimate's nodes are kept; else the direct envelope at the
        estimate, its nodes left to :meth:`prefetch`.
        """
        _check_estimate(total_damping_ratio, first_frequency_hz)
        if any(node not in self._nodes
               for node in self._bracket(total_damping_ratio, first_frequency_hz)):
            self.direct_envelopes += 1
            peaks = self._peaks(self._system_at(total_damping_ratio, first_frequency_hz))
            return compliance_of_peaks(peaks, self.trains, self.speeds_kmh,
                                       self.limit_m_per_s2, total_damping_ratio,
                                       first_frequency_hz)
        peaks = self.interpolated_peaks(total_damping_ratio, first_frequency_hz)
        # the bound on the interpolation, with a margin: the worst interpolated peak may itself
        # be below the direct one's by the tolerance
        bound = PEAK_TOLERANCE * float(peaks.max()) / (1.0 - PEAK_TOLERANCE)
        near = np.abs(peaks - self.limit_m_per_s2) <= bound
        if np.any(near):
            # those cases exactly (the compiled kernel on them only): every peak is then on
            # the direct envelope's side of the limit
            self.direct_runs += 1
            self.direct_cases += int(near.sum())
            rows, columns = np.nonzero(near)
            exact = case_peaks(self._system_at(total_damping_ratio, first_frequency_hz),
                               self.trains, rows, self.speeds_kmh[columns] / KMH_PER_M_PER_S)
            peaks = peaks.copy()
            peaks[rows, columns] = exact.peak_acceleration_m_per_s2
        return compliance_of_peaks(peaks, self.trains, self.speeds_kmh, self.limit_m_per_s2,
                                   total_damping_ratio, first_frequency_hz)


def _check_estimate(total_damping_ratio: float, first_frequency_hz: float) -> None:
    """Raise ValueError unless xi_T [-] and n0 [Hz] are positive."""
    if not (total_damping_ratio > 0.0 and first_frequency_hz > 0.0):
        raise ValueError(f'need a positive xi_T and n0, got {total_damping_ratio!r}, '
                         f'{first_frequency_hz!r}')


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
