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
A viaduct of simply supported spans, end to end, each its own modal system (ROS-free).

A :class:`Viaduct` is a tuple of spans (anything with a ``bridge``, a ``track``,
``solver_system()`` and ``deck_loads()``: a :class:`.scenario.Scenario` per span, with its own
span, stiffness, mass, damping and dampers) and the gaps between them. The spans do not
interact: the train crosses them in turn, and span k is loaded exactly as a single span whose
entrance the first axle reaches ``start_k / v`` after it reaches the viaduct's entrance (the
start of span 1). Every response here is the existing solver's (:mod:`.solver`), its time
moved by that delay; times are seconds from the first axle reaching the viaduct's entrance.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Protocol, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bridge import Bridge
from .modal import ModalModel
from .solver import batch_peaks, passage_peaks, PassagePeaks, Peaks, time_history, TimeHistory
from .track import LoadDistribution
from .trains import Train

MAX_SPANS = 64


class SpanModel(Protocol):
    """What a span of a viaduct offers (a :class:`.scenario.Scenario` does)."""

    bridge: Bridge
    track: LoadDistribution

    def solver_system(self) -> ModalModel:
        """Return the modal model the solvers integrate."""

    def deck_loads(self, train: Train) -> Train:
        """Return the train's loads as the track spreads them on the deck."""


@dataclass(frozen=True)
class Viaduct:
    """
    Simply supported spans end to end, with a gap between each two.

    Parameters
    ----------
    spans : tuple of SpanModel
        The spans in the train's direction, span 1 first (1 to :data:`MAX_SPANS`).
    gaps_m : tuple of float
        Clear distance between span k and span k + 1 [m], ``len(spans) - 1`` values >= 0
        (empty: the spans abut).

    """

    spans: tuple[SpanModel, ...]
    gaps_m: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        spans = tuple(self.spans)
        if not 1 <= len(spans) <= MAX_SPANS:
            raise ValueError(f'spans must hold 1 to {MAX_SPANS} spans, got {len(spans)}')
        gaps = tuple(float(g) for g in self.gaps_m) or (0.0,) * (len(spans) - 1)
        if len(gaps) != len(spans) - 1:
            raise ValueError(f'gaps_m must hold {len(spans) - 1} values (one between each two '
                             f'spans), got {len(gaps)}')
        for k, gap in enumerate(gaps, start=1):
            if not (math.isfinite(gap) and gap >= 0.0):
                raise ValueError(f'gaps_m[{k - 1}] (between span {k} and {k + 1}) must be >= 0 '
                                 f'and finite, got {gap!r}')
        object.__setattr__(self, 'spans', spans)
        object.__setattr__(self, 'gaps_m', gaps)

    @property
    def n_spans(self) -> int:
        """Spans of the viaduct."""
        return len(self.spans)

    @property
    def span_lengths_m(self) -> tuple[float, ...]:
        """Span of each deck [m]."""
        return tuple(float(s.bridge.span_m) for s in self.spans)

    @property
    def starts_m(self) -> tuple[float, ...]:
        """Distance from the viaduct's entrance to the start of each span [m] (0 for span 1)."""
        starts = [0.0]
        for length, gap in zip(self.span_lengths_m[:-1], self.gaps_m):
            starts.append(starts[-1] + length + gap)
        return tuple(starts)

    @property
    def length_m(self) -> float:
        """From the start of span 1 to the end of the last span [m]."""
        return self.starts_m[-1] + self.span_lengths_m[-1]

    def entry_delay_s(self, index: int, speed_m_per_s: float) -> float:
        """
        Return when the first axle reaches span ``index`` (from 1) after the entrance [s].

        start_k / v: span k's loading is that of a single span, this much later.

        """
        if not 1 <= index <= self.n_spans:
            raise ValueError(f'index must be a span from 1 to {self.n_spans}, got {index!r}')
        if not (math.isfinite(speed_m_per_s) and speed_m_per_s > 0.0):
            raise ValueError(f'speed_m_per_s must be positive and finite, got {speed_m_per_s!r}')
        return self.starts_m[index - 1] / speed_m_per_s


def _shifted(peaks: PassagePeaks, delay_s: float) -> PassagePeaks:
    return PassagePeaks(peaks.peak_acceleration_m_per_s2,
                        peaks.time_of_peak_acceleration_s + delay_s,
                        peaks.displacement_at_peak_acceleration_m, peaks.peak_displacement_m,
                        peaks.time_of_peak_displacement_s + delay_s,
                        peaks.acceleration_at_peak_displacement_m_per_s2)


def _library_delay_s(viaduct: Viaduct, index: int, speed_m_per_s: float) -> float:
    """Viaduct time of the library's t = 0 on span ``index`` (its first spread load) [s]."""
    span = viaduct.spans[index - 1]
    return viaduct.entry_delay_s(index, speed_m_per_s) - span.track.reach_m / speed_m_per_s


def viaduct_peaks(viaduct: Viaduct, train: Train, speed_m_per_s: float
                  ) -> tuple[PassagePeaks, ...]:
    """
    Exact mid-span extremes of each span for one passage, times on the viaduct's clock.

    Each span's peaks are :func:`.solver.passage_peaks` of that span alone; their times are
    moved by start_k / v (less the track's lead, the library's t = 0 being the first spread
    load on the span), so they are seconds after the first axle reached span 1.

    """
    out = []
    for k, span in enumerate(viaduct.spans, start=1):
        peaks = passage_peaks(span.solver_system(), span.deck_loads(train), speed_m_per_s)
        out.append(_shifted(peaks, _library_delay_s(viaduct, k, speed_m_per_s)))
    return tuple(out)


def viaduct_time_histories(viaduct: Viaduct, train: Train, speed_m_per_s: float,
                           times_s: ArrayLike) -> tuple[TimeHistory, ...]:
    """
    Exact mid-span response of each span at the instants ``times_s`` of the viaduct's clock.

    Parameters
    ----------
    viaduct : Viaduct
        The spans and gaps.
    train : Train
        Axle offsets and loads.
    speed_m_per_s : float
        Train speed v [m/s].
    times_s : array_like
        Instants [s] after the first axle reached the viaduct's entrance.

    Notes
    -----
    Span k at viaduct time t is the single span at t - start_k / v (zero before its
    loading starts); ``last_exit_time_s`` is on the viaduct's clock.

    """
    t = np.asarray(times_s, dtype=float)
    out = []
    for k, span in enumerate(viaduct.spans, start=1):
        delay = _library_delay_s(viaduct, k, speed_m_per_s)
        history = time_history(span.solver_system(), span.deck_loads(train), speed_m_per_s,
                               t - delay)
        out.append(TimeHistory(t, history.displacement_m, history.velocity_m_per_s,
                               history.acceleration_m_per_s2,
                               history.last_exit_time_s + delay))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class ViaductEnvelope:
    """Per-span extremes over trains x speeds (each :class:`.solver.Peaks` of shape (T, S))."""

    speeds_m_per_s: NDArray[np.float64]
    spans: tuple[Peaks, ...]

    @property
    def peak_acceleration_m_per_s2(self) -> NDArray[np.float64]:
        """Largest peak acceleration of any span at each speed, over the trains [m/s^2]."""
        return np.max([p.peak_acceleration_m_per_s2.max(axis=0) for p in self.spans], axis=0)

    @property
    def governing_span(self) -> NDArray[np.int64]:
        """Span (from 1) with the largest peak acceleration at each speed."""
        return 1 + np.argmax([p.peak_acceleration_m_per_s2.max(axis=0) for p in self.spans],
                             axis=0)


def viaduct_envelope(viaduct: Viaduct, trains: Sequence[Train],
                     speeds_m_per_s: ArrayLike) -> ViaductEnvelope:
    """Exact extremes of every span for every train x speed, times on the viaduct's clock."""
    speeds = np.atleast_1d(np.asarray(speeds_m_per_s, dtype=float))
    out = []
    for k, span in enumerate(viaduct.spans, start=1):
        peaks = batch_peaks(span.solver_system(), [span.deck_loads(t) for t in trains], speeds)
        delay = np.array([_library_delay_s(viaduct, k, v) for v in speeds])[None, :]
        out.append(Peaks(peaks.peak_acceleration_m_per_s2,
                         peaks.time_of_peak_acceleration_s + delay,
                         peaks.displacement_at_peak_acceleration_m, peaks.peak_displacement_m,
                         peaks.time_of_peak_displacement_s + delay,
                         peaks.acceleration_at_peak_displacement_m_per_s2))
    return ViaductEnvelope(speeds, tuple(out))


__all__ = ['MAX_SPANS', 'SpanModel', 'Viaduct', 'ViaductEnvelope', 'viaduct_envelope',
           'viaduct_peaks', 'viaduct_time_histories']
