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
Frozen records of the concepts that cross the package's boundaries.

One frozen record per concept that crosses a boundary between the nodes, the live layer and
the recording.

The train publisher makes them, :mod:`.layouts` turns them into messages and back (rclpy or
MCAP-decoded), :mod:`.admission` checks them once where they enter a node's logic, and the
live layer takes and returns them. Nothing here checks a value: a record holds what a message
said. Times are integer ns of ROS time, speeds m/s, loads N, lengths m, library values
positive downwards.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Optional

from . import axle_name, MIDSPAN_FRAME, s_to_ns

from ..physics.compliance import Level, PassageVerdict
from ..physics.solver import PassagePeaks
from ..physics.trains import Train
from ..physics.units import m_per_s_to_kmh


def entry_instant_ns(first_entry_ns: int, offset_m: float, speed_m_per_s: float) -> int:
    """
    Return the instant a point ``offset_m`` behind the first axle reaches the entrance [ns].

    The one rule for an axle's entry instant (``offset_m`` its offset behind the first axle)
    and, with the span added to the offset, for its exit; rounded to the nearest ns.

    """
    return first_entry_ns + s_to_ns(float(offset_m) / speed_m_per_s)


def span_shift_ns(span_start_m: float, speed_m_per_s: float) -> int:
    """
    Return how long after its stamp an axle reaches a deck ``span_start_m`` in [ns].

    start / v rounded to the nearest ns (0 for the deck at the entrance): the one rule by which
    a viaduct's simulator and monitor move a passage's stamps onto span k.

    """
    return s_to_ns(span_start_m / speed_m_per_s) if span_start_m else 0


@dataclass(frozen=True)
class AxleEvent:
    """One axle reaching the bridge entrance: its instant [ns], load [N] and speed [m/s]."""

    train: str
    axle_index: int
    stamp_ns: int
    load_n: float
    speed_m_per_s: float

    @property
    def name(self) -> str:
        """``<train>/axle_<k>``."""
        return axle_name(self.train, self.axle_index)


@dataclass(frozen=True)
class PassageDescription:
    """
    A passage of a train over the deck.

    The train (axle offsets behind the first [m], loads [N]), its first axle's entry
    instant [ns] and its speed [m/s].

    """

    train: Train
    first_entry_ns: int
    speed_m_per_s: float

    @property
    def train_name(self) -> str:
        """Return the train's name (the passage's key with ``first_entry_ns``)."""
        return self.train.name

    @property
    def n_axles(self) -> int:
        """Axles described."""
        return self.train.n_axles

    @property
    def speed_kmh(self) -> float:
        """Speed [km/h]."""
        return m_per_s_to_kmh(self.speed_m_per_s)

    def entry_ns(self, index: int) -> int:
        """Entry instant of axle ``index`` (from 1) [ns]."""
        return entry_instant_ns(self.first_entry_ns, self.train.axle_offsets_m[index - 1],
                                self.speed_m_per_s)

    @cached_property
    def entry_instants_ns(self) -> tuple[int, ...]:
        """Entry instant of every axle, in axle order [ns]."""
        return tuple(entry_instant_ns(self.first_entry_ns, offset, self.speed_m_per_s)
                     for offset in self.train.axle_offsets_m)

    @property
    def last_entry_ns(self) -> int:
        """Entry instant of the last axle [ns]."""
        return self.entry_instants_ns[-1]

    def exit_ns(self, span_m: float) -> int:
        """Return the instant the last axle leaves a deck of ``span_m`` [ns]."""
        return entry_instant_ns(self.first_entry_ns,
                                float(self.train.axle_offsets_m[-1]) + span_m,
                                self.speed_m_per_s)

    def axle_events(self) -> list[AxleEvent]:
        """Build the axle events of this passage, in entry order."""
        return [AxleEvent(self.train.name, k, stamp, float(load), self.speed_m_per_s)
                for k, (stamp, load) in enumerate(zip(self.entry_instants_ns,
                                                      self.train.axle_loads_n), start=1)]


@dataclass(frozen=True)
class Sample:
    """One instant of the mid-span streams: displacement [m] and acceleration [m/s^2], down."""

    stamp_ns: int
    displacement_m: float
    acceleration_m_per_s2: float


@dataclass(frozen=True)
class PassagePeaksReport:
    """
    The exact peaks of one passage as published: times as ROS time [s].

    ``peaks`` holds the library's values (absolute peaks, companions positive downwards)
    with its times moved from "seconds after the first entry" to ROS time. A passage the
    simulator did not see whole carries its ``incomplete_reason`` (partial).

    """

    train: str
    speed_kmh: float
    first_entry_ns: int
    peaks: PassagePeaks
    axles_seen: Optional[int] = None
    axles_expected: Optional[int] = None
    incomplete_reason: str = ''

    @property
    def complete(self) -> bool:
        """Tell whether the simulator saw the whole passage (every axle described, from entry)."""
        return not self.incomplete_reason


@dataclass(frozen=True)
class VerdictReport:
    """A passage verdict as published, with the first-entry stamp of its passage [ns]."""

    verdict: PassageVerdict
    first_entry_ns: int


@dataclass(frozen=True)
class StatusReport:
    """A node status for ``/diagnostics``: level, message and unit-carrying key/values."""

    name: str
    level: Level
    message: str
    values: tuple[tuple[str, str], ...] = ()
    hardware_id: str = MIDSPAN_FRAME


__all__ = ['AxleEvent', 'PassageDescription', 'PassagePeaksReport', 'Sample', 'StatusReport',
           'VerdictReport', 'entry_instant_ns', 'span_shift_ns']
