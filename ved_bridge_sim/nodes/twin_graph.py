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
The twin's graph without ``ros2 launch``: ``sensor_emulator`` -> ``twin`` (+ the recorder).

``run_twin_graph`` starts the twin and the emulator as two processes with the machinery of
:mod:`.graph` (the same process group, logs, environment and stop order: the two nodes first
with SIGINT, the extra processes such as the MCAP recorder last), waits for one
``/twin/passage`` status per passage the twin cut, until the twin has received every message
the emulator published and has no passage pending (its health status counts them), and returns
what it observed, whether it cut as many passages as there were trains or not. The
emulator's data clock starts only once the twin (and the recorder, when it is an extra
process) has subscribed to both measured topics (its ``wait_for_nodes``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
import sys
import tempfile
import time
from typing import Any, Callable, Mapping, Optional, Sequence

from . import topics
from .graph import _Graph, _param_file, GraphError, is_recorder, RECORDER_NODE
from .twin_node import PASSAGES_PENDING_KEY

from .. import contract as c
from ..contract import layouts, LEVEL_NAMES

TWIN_MODULE = 'ved_bridge_sim.nodes.twin_node'
EMULATOR_MODULE = 'ved_bridge_sim.nodes.sensor_emulator'
TWIN_NODES = (c.TWIN_NODE, c.EMULATOR_NODE)
SETTLE_S = 15.0  # after the last passage: wall time allowed for the counters to agree


@dataclass(frozen=True)
class TwinGraphOptions:
    """
    One emulated campaign through the twin's graph.

    Attributes
    ----------
    trains, speeds_kmh, shear_area_factors : sequences
        One entry a passage (HSLM-A names or train files, km/h, remaining damper area [-]).
    scenario_file : str
        The design the twin compares with (a path or a name in config/).
    truth_scenario_file : str, optional
        The emulator's truth before the change (default: ``scenario_file``).
    sample_rate_hz, noise_rms_m_per_s2, sample_jitter_s, dropout_fraction,
    missed_pulse_probability, bounce_probability, clock_offset_s, seed, gap_s
        The emulator's sensor model and campaign (see the ``sensor_emulator`` parameters;
        ``clock_offset_s`` is the emulated accelerometer minus detector offset, which the
        twin measures).
    real_time_factor : float
        Data seconds per wall second of the emulator.
    node_parameters : mapping
        More parameters per node (``twin``, ``sensor_emulator``), applied last.
    extra_processes : sequence of argv lists
        Started first and stopped last (the MCAP recorder).
    timeout_s : float
        Wall-time limit [s] for the whole run.
    log_dir, env
        As in :class:`.graph.GraphOptions`.

    """

    trains: Sequence[str]
    speeds_kmh: Sequence[float]
    shear_area_factors: Sequence[float]
    scenario_file: str = 'bridge_1_veds.yaml'
    truth_scenario_file: Optional[str] = None
    sample_rate_hz: float = 200.0
    noise_rms_m_per_s2: float = 0.02
    sample_jitter_s: float = 0.0
    dropout_fraction: float = 0.0
    missed_pulse_probability: float = 0.0
    bounce_probability: float = 0.0
    clock_offset_s: float = 0.0
    seed: int = 0
    gap_s: float = 5.0
    real_time_factor: float = 5.0
    node_parameters: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    extra_processes: Sequence[Sequence[str]] = ()
    timeout_s: float = 600.0
    log_dir: Optional[str] = None
    env: Optional[Mapping[str, str]] = None

    def __post_init__(self) -> None:
        n = len(self.trains)
        if n == 0 or not n == len(self.speeds_kmh) == len(self.shear_area_factors):
            raise ValueError(f'trains ({n}), speeds_kmh ({len(self.speeds_kmh)}) and '
                             f'shear_area_factors ({len(self.shear_area_factors)}) need one '
                             'entry a passage, at least one')


@dataclass
class TwinGraphRun:
    """What the observer saw: the passage statuses, the twin's health, the emulator's counts."""

    passages: list[dict[str, str]] = field(default_factory=list)
    passage_levels: list[str] = field(default_factory=list)
    health: list[tuple[str, str, dict[str, str]]] = field(default_factory=list)
    emulator: dict[str, str] = field(default_factory=dict)
    settled: bool = False

    def health_after(self, passage: int) -> Optional[tuple[str, str, dict[str, str]]]:
        """(level, message, values) of the first health status after ``passage`` passages."""
        return next((h for h in self.health
                     if h[2].get(c.PASSAGES_PROCESSED_KEY) == str(passage)), None)

    @property
    def latest_health(self) -> dict[str, str]:
        """Values of the latest health status ({} before any)."""
        return self.health[-1][2] if self.health else {}

    @property
    def twin_idle(self) -> bool:
        """
        Tell whether the twin is idle.

        The latest health status: every passage the twin cut is out, none pending.
        """
        h = self.latest_health
        return h.get(PASSAGES_PENDING_KEY) == '0' and h.get(c.PASSAGES_PROCESSED_KEY) == str(
            len(self.passages))

    def counts_agree(self) -> bool:
        """
        Tell whether the counts agree.

        The emulator is done and the twin received every sample and pulse it published.
        """
        e, h = self.emulator, self.latest_health
        return bool(e) and e.get(c.SAMPLES_PUBLISHED_KEY) is not None and (
            int(e[c.SAMPLES_PUBLISHED_KEY]) + int(e[c.PULSES_PUBLISHED_KEY])
            == int(e[c.MESSAGES_TOTAL_KEY])) and h.get(c.SAMPLES_RECEIVED_KEY) == e.get(
            c.SAMPLES_PUBLISHED_KEY) and h.get(c.PULSES_RECEIVED_KEY) == e.get(
            c.PULSES_PUBLISHED_KEY)


_values = layouts.status_values


def _level(status: Any) -> str:
    return LEVEL_NAMES[int(layouts.level_of(status.level))]


def run_twin_graph(options: TwinGraphOptions,
                   on_passage: Optional[Callable[[dict[str, str], str], None]] = None
                   ) -> TwinGraphRun:
    """
    Run the campaign through ``sensor_emulator`` -> ``twin`` and return what was observed.

    Parameters
    ----------
    options : TwinGraphOptions
        The campaign, the design the twin compares with, and the run's limits.
    on_passage : callable(values, level), optional
        Called in this thread for every ``/twin/passage`` status as it arrives.

    Raises
    ------
    GraphError
        A node exited early or with a non-zero code, or the passages did not come in time.

    """
    o = options
    recorder = any(is_recorder(argv) for argv in o.extra_processes)
    measured, detectors = topics.MEASURED_ACCELERATION.name, topics.WHEEL_DETECTORS.name
    wait = [c.TWIN_NODE, f'{c.TWIN_NODE}:{detectors}']
    if recorder:
        wait += [RECORDER_NODE, f'{RECORDER_NODE}:{detectors}']
    overrides: dict[str, dict[str, Any]] = {
        c.TWIN_NODE: {'scenario_file': str(o.scenario_file)},
        c.EMULATOR_NODE: {
            'scenario_file': str(o.truth_scenario_file or o.scenario_file),
            'trains': [str(t) for t in o.trains],
            'speeds_kmh': [float(v) for v in o.speeds_kmh],
            'shear_area_factors': [float(f) for f in o.shear_area_factors],
            'sample_rate_hz': float(o.sample_rate_hz),
            'noise_rms_m_per_s2': float(o.noise_rms_m_per_s2),
            'sample_jitter_s': float(o.sample_jitter_s),
            'dropout_fraction': float(o.dropout_fraction),
            'missed_pulse_probability': float(o.missed_pulse_probability),
            'bounce_probability': float(o.bounce_probability),
            'clock_offset_s': float(o.clock_offset_s), 'seed': int(o.seed),
            'gap_s': float(o.gap_s), 'real_time_factor': float(o.real_time_factor),
            'acceleration_topic': measured, 'wait_for_nodes': wait}}
    for name, values in o.node_parameters.items():
        overrides.setdefault(name, {}).update(values)
    child_env = dict(os.environ if o.env is None else o.env)
    run = TwinGraphRun()
    with tempfile.TemporaryDirectory(prefix='ved_bridge_twin_graph_') as directory:
        ros_args = ['--ros-args', '--params-file', _param_file(overrides, directory)]
        graph = _Graph(o.log_dir, child_env, TWIN_NODES)
        seen: set[str] = set()

        def on_twin_passage(msg: Any) -> None:
            for status in msg.status:
                values = _values(status)
                key = values.get(c.TWIN_PASSAGE_KEY, '?')
                if status.name != c.TWIN_PASSAGE_STATUS_NAME or key in seen:
                    continue    # a latched status heard twice
                seen.add(key)
                run.passages.append(values)
                run.passage_levels.append(_level(status))
                if on_passage is not None:
                    on_passage(values, _level(status))

        def on_diagnostics(msg: Any) -> None:
            for status in msg.status:
                if status.name == c.TWIN_HEALTH_STATUS_NAME:
                    run.health.append((_level(status), status.message, _values(status)))
                elif status.name == c.EMULATOR_STATUS_NAME:
                    run.emulator = _values(status)

        # latched on the twin's side (depth 1); a deeper queue here so that no status is
        # overwritten between two spins
        graph.node.create_subscription(topics.TWIN_PASSAGE.msg_type, topics.TWIN_PASSAGE.name,
                                       on_twin_passage, topics.rclpy_profile(
                                           c.QosProfile(depth=100,
                                                        durability='transient_local')))
        graph.node.create_subscription(topics.DIAGNOSTICS.msg_type, topics.DIAGNOSTICS.name,
                                       on_diagnostics, topics.DIAGNOSTICS_QOS)
        deadline = time.monotonic() + o.timeout_s
        try:
            for argv in o.extra_processes:
                graph.spawn(os.path.basename(str(argv[0])), list(argv))
            graph.spawn(c.TWIN_NODE, [sys.executable, '-m', TWIN_MODULE] + ros_args)
            graph.spawn(c.EMULATOR_NODE, [sys.executable, '-m', EMULATOR_MODULE] + ros_args)
            settle_until = None
            while True:
                graph.executor.spin_once(timeout_sec=0.05)
                graph.check_alive()
                now = time.monotonic()
                if run.counts_agree() and run.twin_idle:
                    # everything sent came in and is out: as many passages as the twin cut
                    # (the caller compares them with the trains)
                    run.settled = True
                    break
                if len(run.passages) >= len(o.trains):
                    settle_until = settle_until or now + SETTLE_S
                    if now > settle_until:
                        break       # the caller compares the counts and says what was lost
                if now > deadline:
                    raise GraphError(f'{len(run.passages)} of {len(o.trains)} twin passages '
                                     f'before the {o.timeout_s:g} s timeout')
        finally:
            graph.stop()
    return run


__all__ = ['run_twin_graph', 'TwinGraphOptions', 'TwinGraphRun']
