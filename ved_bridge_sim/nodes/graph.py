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
The whole graph without ``ros2 launch``: train publisher, bridge simulator, compliance monitor.

``run_graph`` starts the three nodes (as separate processes by default, or composed in this
process), plus any extra processes (the MCAP recorder), plays a number of passages and returns
the verdicts; ``ved_bridge_graph`` is its command line.
"""

from __future__ import annotations

import argparse
import collections
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any, Callable, Mapping, Optional, Sequence

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
import yaml

from . import topics
from .params import resolve_config_file, stuck_in_rcl_teardown

from ..contract import layouts
from ..physics.compliance import PassageVerdict
from ..physics.deck_streaming import deck_passage_duration_s
from ..physics.plausibility import arg_type, REAL_TIME_FACTOR, SAMPLE_RATE_HZ, SPEED_KMH
from ..physics.scenario import load_scenario, Scenario
from ..physics.solver import passage_duration_s
from ..physics.trains import get_train
from ..physics.units import kmh_to_m_per_s

NODES = ('compliance_monitor', 'bridge_simulator', 'train_publisher')
MODULES = {name: f'ved_bridge_sim.nodes.{name}' for name in NODES}
STOP_TIMEOUT_S = 10.0
TAIL_LINES, TAIL_CHARS = 200, 20000     # of a process's output, kept to read how it ended
FORWARD_JOIN_S = 2.0                    # for the rest of an exited process's stderr [s]
RECORDER_NODE = 'mcap_recorder'
FOXGLOVE_NODE, FOXGLOVE_MODULE = 'foxglove_server', 'ved_bridge_sim.nodes.foxglove_server'
# what each node must have subscribed before the first passage (the train publisher waits)
GRAPH_READY = ('bridge_simulator',
               f'compliance_monitor:{topics.ACCELERATION.name}',
               f'compliance_monitor:{topics.DISPLACEMENT.name}',
               f'compliance_monitor:{topics.PASSAGE_PEAKS.name}')


def is_recorder(argv: Sequence[str]) -> bool:
    """Tell whether an extra process is the MCAP recorder (its console script or its module)."""
    return any(Path(str(a)).name == RECORDER_NODE or str(a).endswith('.mcap_recorder')
               for a in argv)


class GraphError(RuntimeError):
    """A node of the graph failed to start or to stop, or the passages did not finish."""


def _param_file(overrides: Mapping[str, Mapping[str, Any]], directory: str) -> str:
    data = {node: {'ros__parameters': dict(values)} for node, values in overrides.items()
            if values}
    path = os.path.join(directory, 'ved_bridge_graph_overrides.yaml')
    with open(path, 'w') as stream:
        yaml.safe_dump(data, stream)
    return path


def _expected_duration_s(scenario: Scenario, trains: Sequence[str],
                         speeds_kmh: Sequence[float], passages: int, interval_s: float) -> float:
    deck = scenario.deck                    # a deck by its modes: no simply supported model
    system = scenario.modal_system() if deck is None else None
    total = 0.0
    for k in range(passages):
        train = get_train(trains[k % len(trains)])
        speed = kmh_to_m_per_s(speeds_kmh[k % len(speeds_kmh)])
        total += (passage_duration_s(system, train, speed) if deck is None
                  else deck_passage_duration_s(deck, train, speed)) + interval_s
    return total


@dataclass(frozen=True)
class GraphOptions:
    """
    One run of the graph: the passages, the time base, the nodes' extra parameters, processes.

    Attributes
    ----------
    passages : int
        Passages to play; 0 runs until KeyboardInterrupt (Ctrl-C) and returns what was judged.
    scenario_file : str
        Scenario YAML for the simulator and the monitor (a path or a name in config/),
        resolved and read once.
    train, speed_kmh, schedule_trains, schedule_speeds_kmh, interval_s
        The passages (see the ``train_publisher`` parameters; speeds in km/h, interval in s).
    params_file : str, optional
        A ROS parameters file (e.g. config/nodes.yaml) applied before the options above.
    use_sim_time, publish_clock, real_time_factor
        Simulated time: the train publisher drives /clock at ``real_time_factor`` times wall
        time and the other nodes follow it. ``use_sim_time=False`` runs on wall time.
    output_rate_hz : float, optional
        Simulator stream rate [Hz] (default: the node's).
    node_parameters : mapping, optional
        More parameters per node name, e.g. ``{'compliance_monitor': {'lowpass': True}}``;
        applied last.
    composed : bool
        Build the three nodes in this process on one executor instead of three processes.
    extra_processes : sequence of argv lists
        Started first and stopped last (SIGINT), with the same environment, e.g.
        ``[['mcap_recorder', '--ros-args', '-p', 'output_path:=run.mcap',
        '-p', 'use_sim_time:=true']]``.
    wait_for_subscribers : mapping topic -> count, optional
        Before starting the train publisher, wait until each topic has at least that many
        subscriptions (counts only: prefer ``wait_for_nodes``).
    wait_for_nodes : sequence of str
        More entries for the train publisher's ``wait_for_nodes`` (``node`` or
        ``node:/topic``). It always waits for the simulator's subscription to the axle events
        and the monitor's to the streams and peaks (``GRAPH_READY``), and, when an extra
        process is the MCAP recorder, for the recorder's subscriptions to the suite's
        topics (the publisher's ``wait_for_recorder``): no passage starts into an unready
        graph.
    timeout_s : float, optional
        Wall-time limit [s]; default the expected duration plus 60 s.
    log_dir : str, optional
        Write each process's output to ``<log_dir>/<name>.log`` instead of this terminal.
    env : mapping, optional
        Environment of the processes (default: this one, ROS_DOMAIN_ID included).
    foxglove : bool
        Also start ``foxglove_server`` (docs/FOXGLOVE.md), first and stopped last, on the
        graph's time base; its parameters (``port``, ...) through ``node_parameters``.

    """

    passages: int = 1
    scenario_file: str = 'bridge_1_veds.yaml'
    train: str = 'HSLM-A8'
    speed_kmh: float = 286.5
    schedule_trains: Sequence[str] = ()
    schedule_speeds_kmh: Sequence[float] = ()
    interval_s: float = 2.0
    params_file: Optional[str] = None
    use_sim_time: bool = True
    publish_clock: bool = True
    real_time_factor: float = 5.0
    output_rate_hz: Optional[float] = None
    node_parameters: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    composed: bool = False
    extra_processes: Sequence[Sequence[str]] = ()
    wait_for_subscribers: Mapping[str, int] = field(default_factory=dict)
    wait_for_nodes: Sequence[str] = ()
    timeout_s: Optional[float] = None
    log_dir: Optional[str] = None
    env: Optional[Mapping[str, str]] = None
    foxglove: bool = False


def run_graph(options: GraphOptions = GraphOptions(),
              on_verdict: Optional[Callable[[PassageVerdict, int], None]] = None
              ) -> list[PassageVerdict]:
    """
    Run the graph for ``options.passages`` passages and return their verdicts, in order.

    Parameters
    ----------
    options : GraphOptions
        The run (passages, time base, parameters, extra processes, limits).
    on_verdict : callable(verdict, first_entry_ns), optional
        Called in this thread for every verdict as it arrives.

    Returns
    -------
    list of PassageVerdict
        One per passage (from /compliance/verdict as received).

    Raises
    ------
    GraphError
        A node exited early or with a non-zero code, or the timeout passed. Not the bounded
        exit 1 of a clean-up stuck in Fast DDS (``params.stuck_in_rcl_teardown``): that one
        is named on stderr.
    ValueError
        The scenario file cannot be found or read.

    """
    o = options
    scenario_path = resolve_config_file(o.scenario_file)
    scenario = load_scenario(scenario_path)
    trains = list(o.schedule_trains) or [o.train]
    speeds = [float(v) for v in o.schedule_speeds_kmh] or [float(o.speed_kmh)]
    overrides: dict[str, dict[str, Any]] = {name: {} for name in NODES}
    for name in ('bridge_simulator', 'compliance_monitor'):
        overrides[name]['scenario_file'] = str(scenario_path)
        overrides[name]['use_sim_time'] = bool(o.use_sim_time)
    if o.use_sim_time and o.publish_clock:
        # the same wall-time slack for late events at any speed-up
        overrides['bridge_simulator']['latency_budget_s'] = max(0.05, 0.02 * o.real_time_factor)
        overrides['bridge_simulator']['max_catch_up_s'] = max(30.0, 10.0 * o.real_time_factor)
    if o.output_rate_hz is not None:
        overrides['bridge_simulator']['output_rate_hz'] = float(o.output_rate_hz)
    wanted = {topic: int(count) for topic, count in o.wait_for_subscribers.items()}
    ready = list(GRAPH_READY) + list(o.wait_for_nodes)
    overrides['train_publisher'].update(
        train=str(trains[0]), speed_kmh=speeds[0], passages=int(o.passages),
        interval_s=float(o.interval_s),
        publish_clock=bool(o.publish_clock and o.use_sim_time),
        use_sim_time=bool(o.use_sim_time and not o.publish_clock),
        real_time_factor=float(o.real_time_factor),
        min_subscribers=wanted.get(topics.AXLE_EVENTS.name, 1), start_delay_s=0.5,
        wait_for_nodes=list(dict.fromkeys(ready)),
        wait_for_recorder=any(is_recorder(argv) for argv in o.extra_processes))
    if o.schedule_trains:
        overrides['train_publisher']['schedule_trains'] = [str(t) for t in trains]
    if o.schedule_speeds_kmh:
        overrides['train_publisher']['schedule_speeds_kmh'] = speeds
    if o.foxglove:
        overrides[FOXGLOVE_NODE] = {'use_sim_time': bool(o.use_sim_time)}
    for name, values in o.node_parameters.items():
        overrides.setdefault(name, {}).update(values)
    timeout_s = o.timeout_s
    if timeout_s is None and o.passages:
        rtf = o.real_time_factor if o.use_sim_time and o.publish_clock else 1.0
        timeout_s = _expected_duration_s(scenario, trains, speeds, o.passages,
                                         o.interval_s) / rtf + 60.0
    child_env = dict(os.environ if o.env is None else o.env)

    with tempfile.TemporaryDirectory(prefix='ved_bridge_graph_') as directory:
        files = [str(o.params_file)] if o.params_file else []
        files.append(_param_file(overrides, directory))
        ros_args = ['--ros-args'] + [a for f in files for a in ('--params-file', f)]
        graph = _Graph(o.log_dir, child_env)
        try:
            for argv in o.extra_processes:
                graph.spawn(Path(argv[0]).name, list(argv))
            if o.foxglove:
                graph.spawn(FOXGLOVE_NODE, [sys.executable, '-m', FOXGLOVE_MODULE] + ros_args)
            deadline = None if timeout_s is None else time.monotonic() + timeout_s
            for name in NODES:
                if name == 'train_publisher':
                    graph.wait_for(wanted, deadline)
                if o.composed:
                    graph.compose(name, ros_args)
                else:
                    graph.spawn(name, [sys.executable, '-m', MODULES[name]] + ros_args)
            return graph.collect(o.passages, on_verdict, deadline)
        finally:
            graph.stop()


class _Graph:
    """
    The processes and the observer node of one run.

    ``nodes``: the names of the graph's own processes, stopped first (reverse start order);
    every other process (the recorder) is stopped after them. nodes/twin_graph.py runs the
    twin's graph with it.

    """

    def __init__(self, log_dir: Optional[str], env: Mapping[str, str],
                 nodes: Sequence[str] = NODES) -> None:
        self.env = dict(env)
        self.log_dir = log_dir
        self.nodes = tuple(nodes)
        self.processes: list[tuple[str, subprocess.Popen]] = []
        self.logs: list = []
        self.tails: dict[str, _Tail] = {}
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.node = rclpy.create_node('ved_bridge_graph', context=self.context)
        self.executor.add_node(self.node)
        self.composed_nodes: list = []
        self.verdicts: dict[int, PassageVerdict] = {}
        self.order: list[int] = []
        self.node.create_subscription(topics.VERDICT.msg_type, topics.VERDICT.name,
                                      self._on_verdict, topics.LATCHED_QOS)
        self.on_verdict: Optional[Callable[[PassageVerdict, int], None]] = None

    def spawn(self, name: str, argv: list[str]) -> None:
        if self.log_dir:
            Path(self.log_dir).mkdir(parents=True, exist_ok=True)
            path = Path(self.log_dir) / f'{name}.log'
            output = open(path, 'w')
            self.logs.append(output)
            process = subprocess.Popen(argv, env=self.env, stdout=output,
                                       stderr=subprocess.STDOUT)
            self.tails[name] = _Tail(path=path)
        else:
            # stderr passed on as it comes, its end kept: how the process ended is read there
            process = subprocess.Popen(argv, env=self.env, stderr=subprocess.PIPE, text=True,
                                       errors='replace')
            self.tails[name] = _Tail(stream=process.stderr)
        self.processes.append((name, process))

    def compose(self, name: str, ros_args: list[str]) -> None:
        from .bridge_simulator import BridgeSimulator
        from .compliance_monitor import ComplianceMonitor
        from .train_publisher import TrainPublisher

        factory = {'bridge_simulator': BridgeSimulator, 'compliance_monitor': ComplianceMonitor,
                   'train_publisher': TrainPublisher}[name]
        node = factory(context=self.context, cli_args=ros_args)
        self.composed_nodes.append(node)
        self.executor.add_node(node)

    def wait_for(self, wanted: Mapping[str, int], deadline: Optional[float]) -> None:
        """Spin until every topic has its number of subscriptions."""
        while True:
            missing = {t: n for t, n in wanted.items() if self.node.count_subscribers(t) < n}
            if not missing:
                return
            self.executor.spin_once(timeout_sec=0.05)
            self._check_alive()
            if deadline is not None and time.monotonic() > deadline:
                raise GraphError(f'subscribers missing on {missing}')

    def _on_verdict(self, msg) -> None:
        report = layouts.read_verdict(msg)
        verdict, first_ns = report.verdict, report.first_entry_ns
        if first_ns in self.verdicts:
            return
        self.verdicts[first_ns] = verdict
        self.order.append(first_ns)
        if self.on_verdict is not None:
            self.on_verdict(verdict, first_ns)

    def check_alive(self) -> None:
        """Raise GraphError if a process has exited."""
        self._check_alive()

    def _check_alive(self) -> None:
        for name, process in self.processes:
            code = process.poll()
            if code is not None:
                raise GraphError(f'{name} exited early with code {code}')

    def collect(self, passages: int, on_verdict,
                deadline: Optional[float]) -> list[PassageVerdict]:
        self.on_verdict = on_verdict
        interrupted = []
        previous = {}
        if threading.current_thread() is threading.main_thread():
            # Ctrl-C ends the run between two spins (a KeyboardInterrupt raised inside a
            # message conversion would surface as a RuntimeError)
            for stop_signal in (signal.SIGINT, signal.SIGTERM):
                previous[stop_signal] = signal.signal(
                    stop_signal, lambda signum, frame: interrupted.append(signum))
        try:
            while not interrupted and (not passages or len(self.order) < passages):
                self.executor.spin_once(timeout_sec=0.05)
                if interrupted:
                    break
                self._check_alive()
                if deadline is not None and time.monotonic() > deadline:
                    raise GraphError(f'{len(self.order)} of {passages} verdicts before the '
                                     f'timeout')
        finally:
            for stop_signal, handler in previous.items():
                signal.signal(stop_signal, handler)
        if interrupted:
            time.sleep(0.5)     # the nodes got the same Ctrl-C from the terminal
        return [self.verdicts[k] for k in self.order]

    def stop(self) -> dict[str, int]:
        codes: dict[str, int] = {}
        try:
            for node in self.composed_nodes:
                self.executor.remove_node(node)
                node.destroy_node()
            # the nodes first (reverse start order), the extra processes (recorder) last
            nodes = [p for p in self.processes if p[0] in self.nodes][::-1]
            extra = [p for p in self.processes if p[0] not in self.nodes]
            for group in (nodes, extra):
                for name, process in group:
                    if process.poll() is None:
                        process.send_signal(signal.SIGINT)
                for name, process in group:
                    try:
                        codes[name] = process.wait(STOP_TIMEOUT_S)
                    except subprocess.TimeoutExpired:
                        process.kill()
                        codes[name] = process.wait()
        finally:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
            rclpy.try_shutdown(context=self.context)
            for log in self.logs:
                log.close()
        bad = {name: code for name, code in codes.items() if code not in (0, -signal.SIGINT)}
        for name in list(bad):
            if stuck_in_rcl_teardown(bad[name], self.tails[name].text(ended=True)):
                # its work had ended: named, not an error (params.stuck_in_rcl_teardown)
                print(f'ved_bridge_graph: {name} took the bounded exit 1 of a clean-up stuck '
                      f"in Fast DDS (its participant's deletion deadlocked after the spin)",
                      file=sys.stderr, flush=True)
                del bad[name]
        if bad and sys.exc_info()[0] is None:
            raise GraphError(f'nodes exited with {bad}')
        return codes


class _Tail:
    """The end of a process's output: its log file's, or its stderr's, passed on as it comes."""

    def __init__(self, path: Optional[Path] = None, stream=None) -> None:
        self.path = path
        self.lines: collections.deque = collections.deque(maxlen=TAIL_LINES)
        self.thread = None
        if stream is not None:
            self.thread = threading.Thread(target=self._forward, args=(stream,), daemon=True)
            self.thread.start()

    def _forward(self, stream) -> None:
        for line in stream:
            sys.stderr.write(line)
            self.lines.append(line)
        stream.close()

    def text(self, ended: bool = False) -> str:
        """Return the output's end so far (``ended``: the process exited, wait for the rest)."""
        if self.path is not None:
            return self.path.read_text(errors='replace')[-TAIL_CHARS:]
        if ended:
            self.thread.join(FORWARD_JOIN_S)
        return ''.join(self.lines)


def main(argv: Optional[Sequence[str]] = None) -> None:
    """Console script ``ved_bridge_graph``."""
    parser = argparse.ArgumentParser(
        prog='ved_bridge_graph',
        description='Run train publisher, bridge simulator and compliance monitor together.')
    parser.add_argument('--scenario', default='bridge_1_veds.yaml',
                        help='scenario YAML (path or name in config/)')
    parser.add_argument('--params-file', help='ROS parameters file, e.g. config/nodes.yaml')
    parser.add_argument('--train', default='HSLM-A8', help='HSLM-A name or train file')
    parser.add_argument('--speed-kmh', type=arg_type(SPEED_KMH), default=286.5)
    parser.add_argument('--passages', type=int, default=1, help='0: until Ctrl-C')
    parser.add_argument('--interval-s', type=float, default=2.0)
    parser.add_argument('--wall-time', action='store_true',
                        help='run on wall time (default: simulated time driven by /clock)')
    parser.add_argument('--real-time-factor', type=arg_type(REAL_TIME_FACTOR), default=5.0)
    parser.add_argument('--output-rate-hz', type=arg_type(SAMPLE_RATE_HZ, 'output_rate_hz'))
    parser.add_argument('--composed', action='store_true',
                        help='one process, one executor (default: three processes)')
    parser.add_argument('--foxglove', action='store_true',
                        help='also serve the topics to Foxglove on ws://127.0.0.1:8765')
    args = parser.parse_args(argv)
    if args.passages < 0 or not (math.isfinite(args.speed_kmh) and args.speed_kmh > 0.0):
        parser.error('passages must be >= 0 and speed positive')
    try:
        verdicts = run_graph(GraphOptions(
            args.passages, scenario_file=args.scenario, train=args.train,
            speed_kmh=args.speed_kmh, interval_s=args.interval_s, params_file=args.params_file,
            use_sim_time=not args.wall_time, publish_clock=not args.wall_time,
            real_time_factor=args.real_time_factor, output_rate_hz=args.output_rate_hz,
            composed=args.composed, foxglove=args.foxglove))
    except KeyboardInterrupt:
        sys.exit(0)
    except (GraphError, ValueError) as error:
        print(f'ved_bridge_graph: {error}', file=sys.stderr)
        sys.exit(1)
    for v in verdicts:
        word = {'pass': 'pass', 'fail': 'FAIL', 'incomplete': 'INCOMPLETE'}[v.outcome]
        print(f'{word}  {v.train} at {v.speed_kmh:.1f} km/h: '
              f'peak acceleration {v.peak_acceleration_m_per_s2:.3f} m/s^2 '
              f'(limit {v.acceleration_limit_m_per_s2:g}), peak displacement '
              f'{1e3 * v.peak_displacement_m:.2f} mm (limit {1e3 * v.displacement_limit_m:.2f})'
              + ('' if v.complete else f': {v.incomplete_reason}'))
    sys.exit(0)


if __name__ == '__main__':
    main()

__all__ = ['GraphError', 'GraphOptions', 'main', 'run_graph']
