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
Any linear output y = c^T x of a modal model, exact through the core solver.

The exact solver (:mod:`.solver`) reads the mid-span displacement sum_i sin(i pi / 2) q_i of a
:class:`.modal.ModalModel` from the first N rows of its eigenvectors V. :class:`OutputView` is
the same model with those rows replaced by c^T V in the row of mode 1 (sin(pi / 2) = 1), so
that :func:`.solver.passage_peaks`, :func:`.solver.batch_peaks` and
:func:`.solver.time_history` give the exact peaks and history of y, of y' and of y'' (in the
fields they name displacement, velocity and acceleration): a damper's stroke (elongation) or
force, a TMD's stroke or force, with no time step and the solver's certified peak search.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bridge import Bridge
from .modal import Eigen, ModalModel
from .solver import passage_peaks, time_history
from .trains import Train


@dataclass(frozen=True, eq=False)
class OutputView:
    """
    ``system`` read through the output y = ``output_row`` . x (x the model's state).

    A :class:`.modal.ModalModel` with the same eigenvalues and V^-1 B; only the output the
    solver reads at mid-span changes. ``output_row`` has one entry per state.

    """

    system: ModalModel
    output_row: NDArray[np.float64]
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        row = np.asarray(self.output_row, dtype=float)
        size = self.system.eigen()[0].size
        if row.shape != (size,) or not np.all(np.isfinite(row)):
            raise ValueError(f'output_row must be {size} finite numbers (one per state), '
                             f'got shape {row.shape}')
        object.__setattr__(self, 'output_row', row)

    @property
    def bridge(self) -> Bridge:
        """Return the deck."""
        return self.system.bridge

    @property
    def n_modes(self) -> int:
        """Return the number of modes N of the model."""
        return self.system.n_modes

    @property
    def first_circular_frequency_rad_per_s(self) -> float:
        """Return the model's omega_1 [rad/s] (the free vibration followed after the last axle)."""
        return self.system.first_circular_frequency_rad_per_s

    @property
    def first_frequency_hz(self) -> float:
        """Return the model's first frequency [Hz]."""
        return self.system.first_frequency_hz

    @property
    def total_damping_ratio(self) -> float:
        """Return the model's xi_T."""
        return self.system.total_damping_ratio

    @property
    def added_damping_ratio(self) -> float:
        """Return the model's added damping ratio."""
        return self.system.added_damping_ratio

    def state_matrices(self) -> tuple[NDArray, NDArray]:
        """Return A and B of the model (unchanged)."""
        return self.system.state_matrices()

    def eigen(self) -> Eigen:
        """Return lambda and V^-1 B of the model; V's displacement rows read as y = c^T V."""
        if 'vec' not in self._cache:
            lam, vec, inv_b = self.system.eigen()
            view = vec.copy()
            view[:self.n_modes] = 0.0
            view[0] = self.output_row @ vec          # mode 1 at mid-span: sin(pi / 2) = 1
            self._cache.update(lam=lam, vec=view, inv_b=inv_b)
        return self._cache['lam'], self._cache['vec'], self._cache['inv_b']


@dataclass(frozen=True)
class OutputPeak:
    """Exact largest |y| of one passage [unit of y] and when (first axle at t = 0) [s]."""

    peak: float
    time_s: float


def output_peak(system: ModalModel, output_row: ArrayLike, train: Train, speed_m_per_s: float,
                backend: Optional[str] = None) -> OutputPeak:
    """Exact max |c^T x(t)| over one passage and its free vibration (:func:`.solver`)."""
    peaks = passage_peaks(OutputView(system, np.asarray(output_row, float)), train,
                          speed_m_per_s, backend)
    return OutputPeak(peaks.peak_displacement_m, peaks.time_of_peak_displacement_s)


def largest_output_peak(system: ModalModel, output_rows: ArrayLike, train: Train,
                        speed_m_per_s: float, backend: Optional[str] = None) -> OutputPeak:
    """
    Return the largest of :func:`output_peak` over several outputs (rows (K, states)).

    Rows equal up to their sign (dampers mirrored about mid-span in a first-mode model) share
    one solve: |y| of -c is that of c.
    """
    rows = np.atleast_2d(np.asarray(output_rows, dtype=float))
    signs = np.sign(rows[np.arange(rows.shape[0]), np.argmax(np.abs(rows), axis=1)])
    distinct = np.unique(rows * np.where(signs == 0.0, 1.0, signs)[:, None], axis=0)
    peaks = [output_peak(system, row, train, speed_m_per_s, backend) for row in distinct]
    return max(peaks, key=lambda p: p.peak)


def output_history(system: ModalModel, output_row: ArrayLike, train: Train,
                   speed_m_per_s: float, times_s: Optional[ArrayLike] = None,
                   sample_rate_hz: float = 1000.0) -> tuple[NDArray, NDArray, NDArray]:
    """Exact y, y', y'' = c^T x and its derivatives at the instants (first axle at t = 0)."""
    history = time_history(OutputView(system, np.asarray(output_row, float)), train,
                           speed_m_per_s, times_s, sample_rate_hz)
    return history.time_s, history.displacement_m, history.velocity_m_per_s


def state_row(n_modes: int, n_states: int, displacement: Optional[ArrayLike] = None,
              velocity: Optional[ArrayLike] = None,
              extra: Optional[dict[int, float]] = None) -> NDArray[np.float64]:
    """
    Build the row c of y = c^T x for x = [q (N), q' (N), more states].

    ``displacement`` and ``velocity`` weigh q and q' (N each, default zero); ``extra`` maps a
    state index to its weight (e.g. a TMD's displacement and velocity).

    """
    row = np.zeros(n_states)
    if displacement is not None:
        row[:n_modes] = np.asarray(displacement, dtype=float)
    if velocity is not None:
        row[n_modes:2 * n_modes] = np.asarray(velocity, dtype=float)
    for index, weight in (extra or {}).items():
        row[index] += weight
    return row


__all__ = ['OutputPeak', 'OutputView', 'largest_output_peak', 'output_history', 'output_peak',
           'state_row']
