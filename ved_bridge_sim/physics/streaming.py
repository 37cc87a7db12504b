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
The live engine: the exact solution of :mod:`.solver` fed one axle at a time.

:class:`StreamingResponse` is what the bridge simulator runs (axles added with their true entry
instants, the response evaluated at any later instant, a late axle superposed exactly);
:class:`EngineSnapshot` a copy of its state; :func:`window_peaks` the exact extremes of the
total response over a window that starts from a snapshot (an earlier passage still ringing
included); :func:`make_streaming_engine` the engine of a scenario's model. A track that
spreads the axle loads (:mod:`.track`: three sleeper loads, each a ballast patch or not) is
fed the same way: each axle becomes its sleeper loads, each load its events (entry and exit,
or the four events of a patch, :func:`.solver.patch_residues`), all exact.
"""

from __future__ import annotations

from dataclasses import dataclass
import heapq
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from . import kernels
from .extrema import segment_extrema
from .modal import ModalSystem
from .scenario import Scenario
from .solver import _event_residues, _value_at, PassagePeaks, unit_response
from .track import LoadDistribution, NO_DISTRIBUTION, SLEEPER_SHARES

# distinct speeds whose unit responses are kept (beyond it, those of no open axle are dropped
# and rebuilt, exactly, if they come again)
SPEED_MEMORY = 256


@dataclass(frozen=True, eq=False)
class _UnitEvents:
    """Exponents (J,) and residues (K, J) of the unit events of one speed (one kind of load)."""

    exponents: NDArray[np.complex128]
    residues: NDArray[np.complex128]


def _unit_events(system: ModalSystem, speed_m_per_s: float, track: LoadDistribution,
                 output_position_m: Optional[float] = None) -> _UnitEvents:
    speeds = np.array([speed_m_per_s])
    exponents, residues = _event_residues(unit_response(system, speeds, output_position_m),
                                          speeds, track.patch_length_m)
    return _UnitEvents(exponents[0], residues[0])


def axle_events(entry_time_s: float, load_n: float, speed_m_per_s: float, span_m: float,
                track: LoadDistribution = NO_DISTRIBUTION) -> list[tuple[float, float, int]]:
    """
    List the (time [s], load [N], kind) events one axle puts on the deck through ``track``.

    Point loads: entry at the axle's entry instant, exit L / v later (kinds 0, 1). Sleepers:
    Q/4, Q/2, Q/4 at -a, 0, +a from the axle (EN 1991-2 6.3.6.1); with ballast each is a
    patch b long centred on its sleeper, its entry from (x - b / 2) / v to (x + b / 2) / v
    and its exit L / v later (kinds 0..3, :func:`.solver.event_sequence`).

    """
    if track.kind == 'none':
        return [(entry_time_s, load_n, 0), (entry_time_s + span_m / speed_m_per_s, load_n, 1)]
    a, b = track.sleeper_spacing_m, track.patch_length_m
    events = []
    for shift, share in zip((-a, 0.0, a), SLEEPER_SHARES):
        start = entry_time_s + (shift - 0.5 * b) / speed_m_per_s
        marks = ((0.0, 0), (span_m, 1)) if b == 0.0 else (
            (0.0, 0), (b, 1), (span_m, 2), (span_m + b, 3))
        events += [(start + x / speed_m_per_s, share * load_n, kind) for x, kind in marks]
    return events


class StreamingResponse:
    """
    The same exact solution, fed one axle at a time (the live simulator's engine).

    Axles are added with their true entry instants; :meth:`evaluate` gives the exact response
    at any instant not earlier than the last one evaluated. An axle added with an entry
    instant already passed is superposed exactly (the model is linear): later samples include
    it, samples already taken do not, and :meth:`add_axle` says so by returning True.

    Parameters
    ----------
    system : ModalSystem
    output_position_m : float, optional
        Where the response is read; default mid-span.
    backend : {'numba', 'numpy'}, optional
        How each sample is evaluated and the state propagated: compiled
        (:func:`.kernels.response_sums`, :func:`.kernels.propagate`) or with numpy; the same
        sums. Default :data:`.kernels.DEFAULT_BACKEND`, asked at every sample (numpy while
        :func:`.kernels.warm_up_in_background` prepares the compiled kernels).
    track : LoadDistribution, optional
        How the track spreads each axle's load on the deck (:func:`axle_events`); default
        point loads.

    """

    def __init__(self, system: ModalSystem, output_position_m: Optional[float] = None,
                 backend: Optional[str] = None,
                 track: LoadDistribution = NO_DISTRIBUTION) -> None:
        self.system = system
        self.track = track
        kernels.resolve_backend(backend)          # a bad backend is refused here
        self._backend = backend
        self._output_position_m = output_position_m
        lam = system.eigen()[0]
        self._n_free = lam.size
        self._lam = lam
        self._units: dict[float, _UnitEvents] = {}
        self.reset()

    @property
    def _compiled(self) -> bool:
        # asked at every step: with no backend given, the engine follows the process's
        # default, which switches to 'numba' once kernels.warm_up_in_background has them (the
        # state arrays are the same on both paths)
        return kernels.resolve_backend(self._backend) == 'numba'

    def reset(self, time_s: float = 0.0) -> None:
        """Forget every axle; the deck is at rest at ``time_s``."""
        self._time_s = float(time_s)
        self._free = np.zeros(self._n_free, complex)
        self._groups: dict[float, dict] = {}
        self._pending: list[tuple[float, int, float, float, int]] = []
        self._sequence = 0

    @property
    def time_s(self) -> float:
        """Return the instant the state refers to [s]."""
        return self._time_s

    @property
    def axles_pending(self) -> int:
        """Entries and exits scheduled after :attr:`time_s`."""
        return len(self._pending)

    @property
    def speeds_on_deck(self) -> frozenset:
        """Return the distinct speeds [m/s] of the axles whose entries or exits are still open."""
        return frozenset(self._groups)

    @property
    def cached_speeds(self) -> int:
        """How many unit responses (one per distinct speed) are kept (<= SPEED_MEMORY + 1)."""
        return len(self._units)

    def _unit(self, speed_m_per_s: float) -> _UnitEvents:
        if speed_m_per_s not in self._units:
            if len(self._units) >= SPEED_MEMORY:  # bounded memory for any stream of speeds
                for speed in [v for v in self._units if v not in self._groups]:
                    del self._units[speed]
            self._units[speed_m_per_s] = _unit_events(self.system, speed_m_per_s, self.track,
                                                      self._output_position_m)
        return self._units[speed_m_per_s]

    def add_axle(self, entry_time_s: float, load_n: float, speed_m_per_s: float) -> bool:
        """
        Schedule one axle.

        Entry at ``entry_time_s`` [s], exit L / v later (its events through the track,
        :func:`axle_events`).

        Returns
        -------
        bool
            True when its first event lies before :attr:`time_s` (a late axle, superposed
            exactly from now on).

        """
        for name, value in (('entry_time_s', entry_time_s), ('load_n', load_n),
                            ('speed_m_per_s', speed_m_per_s)):
            if not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
        if load_n <= 0.0:
            raise ValueError(f'load_n must be positive, got {load_n!r}')
        if speed_m_per_s <= 0.0:
            raise ValueError(f'speed_m_per_s must be positive, got {speed_m_per_s!r}')
        speed = float(speed_m_per_s)
        self._unit(speed)
        group = self._groups.setdefault(speed, {'state': None, 'open': 0})
        if group['state'] is None:
            group['state'] = np.zeros(self._units[speed].exponents.size, complex)
        events = axle_events(entry_time_s, load_n, speed, self.system.bridge.span_m, self.track)
        late = min(when for when, _, _ in events) < self._time_s
        group['open'] += len(events)      # the group closes when all its events are applied
        for when, load, kind in events:
            if when < self._time_s:
                self._apply(speed, when, load, kind)
            else:
                heapq.heappush(self._pending, (when, self._sequence, speed, load, kind))
                self._sequence += 1
        return late

    def _apply(self, speed: float, when: float, load_n: float, kind: int) -> None:
        """Superpose one event at ``when`` <= time_s onto the state at time_s."""
        unit = self._units[speed]
        group = self._groups[speed]
        group['state'] += load_n * unit.residues[kind] * np.exp(
            unit.exponents * (self._time_s - when))
        group['open'] -= 1
        if group['open'] == 0:
            # all its axles have left: the forced (and patch) terms cancel, the free part
            # joins the rest
            self._free += group['state'][:self._n_free]
            del self._groups[speed]

    def _propagate(self, time_s: float) -> None:
        dt = time_s - self._time_s
        if dt and self._compiled:
            kernels.propagate(self._free, self._lam, dt)
            for speed, group in self._groups.items():
                kernels.propagate(group['state'], self._units[speed].exponents, dt)
        elif dt:
            self._free *= np.exp(self._lam * dt)
            for speed, group in self._groups.items():
                group['state'] *= np.exp(self._units[speed].exponents * dt)
        self._time_s = time_s

    def advance(self, time_s: float) -> None:
        """Move the state to ``time_s`` (not earlier than :attr:`time_s`), applying events."""
        if time_s < self._time_s:
            raise ValueError(
                f'cannot go back in time: state at {self._time_s!r} s, asked {time_s!r} s')
        while self._pending and self._pending[0][0] <= time_s:
            when, _, speed, load, kind = heapq.heappop(self._pending)
            self._propagate(when)
            self._apply(speed, when, load, kind)
        self._propagate(time_s)

    def snapshot(self) -> 'EngineSnapshot':
        """Copy the state at :attr:`time_s` and the pending events."""
        return EngineSnapshot(
            self._time_s, self._free.copy(),
            tuple((speed, group['state'].copy()) for speed, group in self._groups.items()),
            tuple((when, speed, load, kind)
                  for when, _, speed, load, kind in sorted(self._pending)))

    def evaluate(self, time_s: float) -> tuple[float, float, float]:
        """Displacement [m] (down positive), velocity [m/s], acceleration [m/s^2] at time_s."""
        self.advance(time_s)
        if self._compiled:
            sums = np.zeros(3)
            kernels.response_sums(self._free, self._lam, sums)
            for speed, group in self._groups.items():
                kernels.response_sums(group['state'], self._units[speed].exponents, sums)
            return float(sums[0]), float(sums[1]), float(sums[2])
        out = []
        for d in (0, 1, 2):
            total = (self._free * self._lam**d).sum()
            for speed, group in self._groups.items():
                total += (group['state'] * self._units[speed].exponents ** d).sum()
            out.append(float(total.real))
        return out[0], out[1], out[2]


@dataclass(frozen=True, eq=False)
class EngineSnapshot:
    """
    A copy of a :class:`StreamingResponse`: its state at ``time_s`` and its pending events.

    ``groups`` are (speed [m/s], exponential state) of the axles still open; ``pending`` the
    scheduled (time [s], speed [m/s], load [N], kind) events (kinds of
    :func:`axle_events`: 0 entry, 1 exit of a point load, 0..3 for patches).

    """

    time_s: float
    free: NDArray[np.complex128]
    groups: tuple[tuple[float, NDArray[np.complex128]], ...]
    pending: tuple[tuple[float, float, float, bool], ...]


def window_peaks(system: ModalSystem, start: EngineSnapshot,
                 axles: Sequence[tuple[float, float, float]], end_time_s: float,
                 from_time_s: Optional[float] = None,
                 track: LoadDistribution = NO_DISTRIBUTION) -> PassagePeaks:
    """
    Exact extremes of the total response over [from_time_s, end_time_s].

    The deck starts in the state of ``start`` (earlier passages still ringing, their pending
    exits), and the ``axles`` (entry time [s], load [N], speed [m/s]) are added; whatever
    happens before the window (default: from the snapshot's instant) is superposed exactly into
    its initial state. Times in the result are the engine's [s]. ``track``: that of the engine
    the snapshot comes from.

    """
    n_free = system.eigen()[0].size
    speeds = sorted({v for v, _ in start.groups} | {v for _, v, _, _ in start.pending}
                    | {a[2] for a in axles})
    units = {v: _unit_events(system, v, track) for v in speeds}
    width = units[speeds[0]].exponents.size - n_free          # forced (and patch) terms
    block = {v: n_free + width * k for k, v in enumerate(speeds)}
    n_j = n_free + width * len(speeds)
    mu = np.empty(n_j, complex)
    mu[:n_free] = system.eigen()[0]
    for v in speeds:
        mu[block[v]:block[v] + width] = units[v].exponents[n_free:]

    def spread(v: float, vector: NDArray) -> NDArray:
        full = np.zeros(n_j, complex)
        full[:n_free] = vector[:n_free]
        full[block[v]:block[v] + width] = vector[n_free:]
        return full

    state = np.zeros(n_j, complex)
    state[:n_free] = start.free
    for v, group in start.groups:
        state += spread(v, group)
    t0 = start.time_s if from_time_s is None else max(from_time_s, start.time_s)
    state *= np.exp(mu * (t0 - start.time_s))
    span = system.bridge.span_m
    events = list(start.pending)
    for entry, load, v in axles:
        events += [(when, v, share, kind)
                   for when, share, kind in axle_events(entry, load, v, span, track)]
    events.sort(key=lambda e: e[0])
    times, states = [t0], []
    for when, v, load, kind in events:
        residue = spread(v, units[v].residues[kind]) * load
        if when <= t0:
            state += residue * np.exp(mu * (t0 - when))
            continue
        if when > end_time_s:
            break
        states.append(state.copy())
        state = state * np.exp(mu * (when - times[-1])) + residue
        times.append(when)
    states.append(state)
    t = np.array(times)
    st = np.array(states).T[:, None, :]                            # (J, 1, E)
    durations = np.diff(np.append(t, max(end_time_s, t[-1])))[None]
    mu_k = mu[:, None]
    acc, t_acc = segment_extrema(st * (mu_k**2)[:, :, None], mu_k, t[None], durations)
    disp, t_disp = segment_extrema(st, mu_k, t[None], durations)
    disp_at_acc = _value_at(t[None], st, mu_k, t_acc, 0)
    acc_at_disp = _value_at(t[None], st, mu_k, t_disp, 2)
    return PassagePeaks(float(acc[0]), float(t_acc[0]), float(disp_at_acc[0]), float(disp[0]),
                        float(t_disp[0]), float(acc_at_disp[0]))


def make_streaming_engine(scenario: Scenario,
                          output_position_m: Optional[float] = None) -> StreamingResponse:
    """
    Build a streaming solver (``add_axle`` / ``evaluate`` / ``reset``) for the scenario's model.

    ``linearised``: the exact modal solution of Eq 4 with the Eq 8 dashpot.
    ``fractional``: the same exact solution of Eq 4 / Eq 6 with c D^alpha kept (diffusive
    representation, :mod:`.fractional`). Both through :meth:`Scenario.solver_system`; the
    axle loads spread by the scenario's track (:attr:`Scenario.track`).

    """
    return StreamingResponse(scenario.solver_system(), output_position_m, track=scenario.track)


__all__ = ['axle_events', 'EngineSnapshot', 'make_streaming_engine', 'SPEED_MEMORY',
           'StreamingResponse', 'window_peaks']
