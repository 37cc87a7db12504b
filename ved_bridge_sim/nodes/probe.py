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

from . import conversions as conv
from . import topics


class GraphProbe(Node):
    """Subscribes to the topics of the contract (``streams=False`` leaves the streams out)."""

    def __init__(self, name: str = 'graph_probe', streams: bool = True, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.acceleration: list[tuple[int, float, int]] = []
        self.displacement: list[tuple[int, float, int]] = []
        self.events: list[conv.AxleEvent] = []
        self.passages: list[conv.PassageDescription] = []
        self.peaks: list[conv.PassagePeaksReport] = []
        self.verdicts: list[tuple[object, int]] = []
        self.statuses: dict[str, list[conv.StatusReport]] = {}
        if streams:
            self.create_subscription(topics.ACCELERATION.msg_type, topics.ACCELERATION.name,
                                     self._on_acceleration, topics.STREAM_RECEIVE_QOS)
            self.create_subscription(topics.DISPLACEMENT.msg_type, topics.DISPLACEMENT.name,
                                     self._on_displacement, topics.STREAM_RECEIVE_QOS)
        self.malformed_events = 0
        self.create_subscription(topics.AXLE_EVENTS.msg_type, topics.AXLE_EVENTS.name,
                                 self._on_event, topics.STREAM_RECEIVE_QOS)
        self.create_subscription(topics.PASSAGE.msg_type, topics.PASSAGE.name,
                                 lambda m: self.passages.append(conv.passage_from_msg(m)),
                                 topics.LATCHED_QOS)
        self.create_subscription(topics.PASSAGE_PEAKS.msg_type, topics.PASSAGE_PEAKS.name,
                                 lambda m: self.peaks.append(conv.passage_peaks_from_msg(m)),
                                 topics.LATCHED_QOS)
        self.create_subscription(topics.VERDICT.msg_type, topics.VERDICT.name,
                                 lambda m: self.verdicts.append(conv.verdict_from_msg(m)),
                                 topics.LATCHED_QOS)
        self.create_subscription(topics.DIAGNOSTICS.msg_type, topics.DIAGNOSTICS.name,
                                 self._on_diagnostics, topics.DIAGNOSTICS_QOS)

    def _on_event(self, msg) -> None:
        try:
            self.events.extend(conv.axle_events_from_msg(msg))
        except ValueError:
            self.malformed_events += 1

    def _on_acceleration(self, msg) -> None:
        stamp, value = conv.acceleration_from_msg(msg)
        self.acceleration.append((stamp, value, time.time_ns()))

    def _on_displacement(self, msg) -> None:
        stamp, value = conv.displacement_from_msg(msg)
        self.displacement.append((stamp, value, time.time_ns()))

    def _on_diagnostics(self, msg) -> None:
        for report in conv.status_from_msg(msg):
            self.statuses.setdefault(report.name, []).append(report)

    def stream(self, which: str = 'acceleration') -> tuple[NDArray[np.int64], NDArray]:
        """(stamps ns, values) of a stream, sorted by stamp."""
        data = getattr(self, which)
        stamps = np.array([d[0] for d in data], dtype=np.int64)
        values = np.array([d[1] for d in data], dtype=float)
        order = np.argsort(stamps, kind='stable')
        return stamps[order], values[order]

    def status_values(self, name: str) -> Optional[dict[str, str]]:
        """The key/values of the latest status called ``name``."""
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
