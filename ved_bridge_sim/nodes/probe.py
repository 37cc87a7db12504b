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
An observer node that collects every topic of the contract, parsed (tests, bench, demos).

Everything it stores crossed rclpy: streams as (stamp ns, value positive downwards, receive
wall ns), axle events, passages, exact peaks, verdicts and /diagnostics statuses by name.
"""

from __future__ import annotations

import time
from typing import Callable, Optional

import numpy as np
from numpy.typing import NDArray
from rclpy.node import Node

from . import topics

from ..contract import layouts
from ..contract.records import (AxleEvent, PassageDescription, PassagePeaksReport,
                                StatusReport, VerdictReport)


class GraphProbe(Node):
    """Subscribes to the topics of the contract (``streams=False`` leaves the streams out)."""

    def __init__(self, name: str = 'graph_probe', streams: bool = True, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.acceleration: list[tuple[int, float, int]] = []
        self.displacement: list[tuple[int, float, int]] = []
        self.events: list[AxleEvent] = []
        self.passages: list[PassageDescription] = []
        self.peaks: list[PassagePeaksReport] = []
        self.verdicts: list[VerdictReport] = []
        self.statuses: dict[str, list[StatusReport]] = {}
        if streams:
            self.create_subscription(topics.ACCELERATION.msg_type, topics.ACCELERATION.name,
                                     self._on_acceleration, topics.STREAM_RECEIVE_QOS)
            self.create_subscription(topics.DISPLACEMENT.msg_type, topics.DISPLACEMENT.name,
                                     self._on_displacement, topics.STREAM_RECEIVE_QOS)
        self.malformed_events = 0
        self.create_subscription(topics.AXLE_EVENTS.msg_type, topics.AXLE_EVENTS.name,
                                 self._on_event, topics.STREAM_RECEIVE_QOS)
        self.create_subscription(topics.PASSAGE.msg_type, topics.PASSAGE.name,
                                 lambda m: self.passages.append(layouts.read_passage(m)),
                                 topics.LATCHED_QOS)
        self.create_subscription(topics.PASSAGE_PEAKS.msg_type, topics.PASSAGE_PEAKS.name,
                                 lambda m: self.peaks.append(layouts.read_peaks(m)),
                                 topics.LATCHED_QOS)
        self.create_subscription(topics.VERDICT.msg_type, topics.VERDICT.name,
                                 lambda m: self.verdicts.append(layouts.read_verdict(m)),
                                 topics.LATCHED_QOS)
        self.create_subscription(topics.DIAGNOSTICS.msg_type, topics.DIAGNOSTICS.name,
                                 self._on_diagnostics, topics.DIAGNOSTICS_QOS)

    def _on_event(self, msg) -> None:
        try:
            self.events.extend(layouts.read_axle_events(msg))
        except ValueError:
            self.malformed_events += 1

    def _on_acceleration(self, msg) -> None:
        stamp, value = layouts.read_acceleration(msg)
        self.acceleration.append((stamp, value, time.time_ns()))

    def _on_displacement(self, msg) -> None:
        stamp, value = layouts.read_displacement(msg)
        self.displacement.append((stamp, value, time.time_ns()))

    def _on_diagnostics(self, msg) -> None:
        for report in layouts.read_statuses(msg):
            self.statuses.setdefault(report.name, []).append(report)

    def stream(self, which: str = 'acceleration') -> tuple[NDArray[np.int64], NDArray]:
        """(stamps ns, values) of a stream, sorted by stamp."""
        data = getattr(self, which)
        stamps = np.array([d[0] for d in data], dtype=np.int64)
        values = np.array([d[1] for d in data], dtype=float)
        order = np.argsort(stamps, kind='stable')
        return stamps[order], values[order]

    def status_values(self, name: str) -> Optional[dict[str, str]]:
        """Return the key/values of the latest status called ``name``."""
        reports = self.statuses.get(name)
        return dict(reports[-1].values) if reports else None


def spin_until(executor, condition: Callable[[], bool], timeout_s: float,
               step_s: float = 0.02) -> bool:
    """Spin ``executor`` until ``condition()`` or the wall-time timeout; returns condition()."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=step_s)
    return True
