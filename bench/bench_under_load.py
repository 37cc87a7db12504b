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
The graph's answers under load.

The same scenarios with 0, 2, 4 and 8 CPU-bound helper processes beside them, every difference
from the quiet run printed.

On simulated time a busy machine may deliver a result later, never a different one. Each
scenario runs as a user runs it (real processes over DDS) and is reduced to what a user reads:

- ``demo``: the demo pair, bridge 1 under HSLM-A8 at 286.5 km/h without and with VEDs on
  simulated time, recorded: each verdict (outcome, source, peaks, reason) and the recording's
  message count per topic and its missing samples (``ved-bridge report``'s row);
- ``replay``: the quiet run's recording played back (``mcap_player``) into two monitors, one
  as recorded and one re-judging the streams with a raised limit: their verdicts;
- ``twin``: the twin demo's campaign (emulator -> twin over DDS), shortened: per passage the
  train, speed, n0 and xi_T;
- ``stopped``: the train publisher killed 1.5 s into HSLM-A8 on wall time: the verdict's
  outcome (never pass; the axles seen depend on when the kill lands, so they are not
  compared).

Prints one line per scenario and helper count: ``0 differences`` or each difference, and the
wall time beside the quiet run's. Not a test: ``.venv/bin/python bench/bench_under_load.py
[--helpers 0 2 4 8] [--scenarios demo replay twin stopped] [--twin-passages 6]``.
"""

from __future__ import annotations

import argparse
from collections import Counter
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import threading
import time

HOG = [sys.executable, '-c', 'while True: pass']


def _hogs(count: int) -> list[subprocess.Popen]:
    return [subprocess.Popen(HOG) for _ in range(count)]


def _verdict_row(verdict) -> dict:
    return {'outcome': verdict.outcome, 'source': verdict.peak_source,
            'peak_acceleration_m_per_s2': verdict.peak_acceleration_m_per_s2,
            'peak_displacement_m': verdict.peak_displacement_m,
            'incomplete_reason': verdict.incomplete_reason}


def _recording_counts(path: Path) -> dict:
    from mcap.reader import make_reader

    counts: Counter = Counter()
    with open(path, 'rb') as stream:
        for _, channel, _ in make_reader(stream).iter_messages():
            counts[channel.topic] += 1
    return dict(counts)


def _window_samples(path: Path, window_s: float) -> tuple[int, float]:
    """Acceleration samples recorded in [first entry, + window_s] and their largest |value|."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    first_ns, samples = None, []
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=['/train/passage', '/bridge/midspan/acceleration']):
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            if channel.topic == '/train/passage':
                first_ns = first_ns or stamp
            else:
                samples.append((stamp, msg.linear_acceleration.z))
    inside = [abs(a) for t, a in samples
              if first_ns is not None and 0 <= t - first_ns <= window_s * 1e9]
    return len(inside), max(inside, default=math.nan)


def scenario_demo(folder: Path) -> dict:
    """Run the demo pair on simulated time, recorded."""
    from ved_bridge_sim.nodes.graph import GraphOptions, run_graph
    from ved_bridge_sim.recording.reading import open_recording
    from ved_bridge_sim.recording.report import load_run, summarise

    out = {}
    for label, scenario in (('no_veds', 'bridge_1.yaml'), ('veds', 'bridge_1_veds.yaml')):
        recording = folder / f'{label}.mcap'
        recorder = [sys.executable, '-m', 'ved_bridge_sim.nodes.mcap_recorder',
                    '--ros-args', '-p', f'output_path:={recording}', '-p', 'use_sim_time:=true']
        verdicts = run_graph(GraphOptions(
            1, scenario_file=scenario, train='HSLM-A8', speed_kmh=286.5,
            real_time_factor=5.0, extra_processes=[recorder],
            log_dir=str(folder / 'logs' / label)),
            on_verdict=lambda v, ns: time.sleep(1.0))
        for k, verdict in enumerate(verdicts):
            for key, value in _verdict_row(verdict).items():
                out[f'{label} verdict {k} {key}'] = value
        counts = _recording_counts(recording)
        for topic in ('/train/passage', '/train/axle_events', '/bridge/passage_peaks',
                      '/compliance/verdict'):
            out[f'{label} recorded {topic}'] = counts.get(topic, 0)
        with open_recording(recording) as opened:
            for k, row in enumerate(summarise(load_run(opened))):
                out[f'{label} report row {k} missing samples'] = row.missing_samples
                out[f'{label} report row {k} axles'] = (row.axles_received, row.axles_announced)
        # the passage as recorded: its samples over 7 s from the first entry (HSLM-A8 takes
        # 6.0 s to cross and ring down) and their peak
        count, peak = _window_samples(recording, 7.0)
        out[f'{label} recorded samples in the window'] = count
        out[f'{label} recorded stream peak (m/s^2)'] = peak
    return out


def scenario_replay(folder: Path, recording: Path) -> dict:
    """Replay the quiet run's recording into a monitor as recorded and one re-judging."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from diagnostic_msgs.msg import DiagnosticArray

    from ved_bridge_sim.recording import suite
    from ved_bridge_sim.nodes.mcap_player import McapPlayer
    from ved_bridge_sim.nodes.rclpy_qos import rclpy_qos

    monitors = {
        'same': [],
        'rejudged': ['use_exact_peaks:=false', f'axle_events_topic:={suite.AXLE_EVENTS}',
                     'acceleration_limit_m_per_s2:=8.0'],
    }
    processes = []
    for name, params in monitors.items():
        argv = [sys.executable, '-m', 'ved_bridge_sim.nodes.compliance_monitor', '--ros-args',
                '-r', f'__node:=monitor_{name}', '-p', 'use_sim_time:=true',
                '-p', 'scenario_file:=bridge_1.yaml', '-p', f'verdict_topic:=/replay/{name}']
        for param in params:
            argv += ['-p', param]
        log = open(folder / f'monitor_{name}.log', 'w')
        processes.append((subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT), log))
    context = Context()
    rclpy.init(context=context)
    received: dict = {name: [] for name in monitors}
    stop = threading.Event()
    try:
        listener = Node('bench_replay_listener', context=context)
        for name in monitors:
            listener.create_subscription(
                DiagnosticArray, f'/replay/{name}',
                lambda msg, name=name: received[name].append(
                    {kv.key: kv.value for kv in msg.status[0].values}),
                rclpy_qos(suite.LATCHED_QOS))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(listener)
        spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.02)
                                                   for _ in iter(stop.is_set, True)])
        spinner.start()
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and any(
                listener.count_publishers(f'/replay/{name}') < 1 for name in monitors):
            time.sleep(0.05)
        player = McapPlayer(context=context, parameter_overrides=[
            Parameter('file', value=str(recording)), Parameter('rate', value=3.0),
            Parameter('clock', value=True), Parameter('wait_for_subscribers_s', value=20.0),
            Parameter('clock_tail_s', value=15.0),
            Parameter('topics', value=[suite.PASSAGE, suite.AXLE_EVENTS, suite.ACCELERATION,
                                       suite.DISPLACEMENT, suite.PASSAGE_PEAKS])])
        player.play()
        deadline = time.monotonic() + 90.0
        while time.monotonic() < deadline and not all(received.values()):
            time.sleep(0.05)
        player.destroy_node()
    finally:
        stop.set()
        for process, log in processes:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
            log.close()
        rclpy.try_shutdown(context=context)
    out = {}
    for name, verdicts in received.items():
        out[f'{name} verdicts'] = len(verdicts)
        for k, values in enumerate(verdicts):
            for key in ('Verdict', 'Peak source', 'Peak acceleration (m/s^2)',
                        'Peak displacement (m)', 'Incomplete reason'):
                out[f'{name} verdict {k} {key}'] = values.get(key)
    return out


def scenario_twin(folder: Path, passages: int) -> dict:
    """Run the twin demo's campaign through emulator -> twin, shortened."""
    from ved_bridge_sim import contract as c
    from ved_bridge_sim.demo_twin import campaign
    from ved_bridge_sim.nodes.twin_graph import run_twin_graph, TwinGraphOptions

    trains, speeds, factors = campaign(passages, 0.55, 2026)
    run = run_twin_graph(TwinGraphOptions(
        trains, speeds, factors, scenario_file='bridge_1_veds.yaml', noise_rms_m_per_s2=0.02,
        sample_jitter_s=2e-5, dropout_fraction=0.01, missed_pulse_probability=0.1,
        bounce_probability=0.05, clock_offset_s=0.015, seed=2026, gap_s=5.0,
        real_time_factor=8.0, log_dir=str(folder / 'logs' / 'twin')))
    out = {'twin passages': len(run.passages), 'counts agree': run.counts_agree()}
    for k, values in enumerate(run.passages, start=1):
        for key in (c.TRAIN_KEY, c.SPEED_KEY, c.FIRST_FREQUENCY_KEY, c.DAMPING_RATIO_KEY):
            out[f'passage {k} {key}'] = values.get(key)
    return out


def scenario_stopped(folder: Path) -> dict:
    """Kill the train publisher 1.5 s into HSLM-A8 (wall time): the verdict."""
    import re

    env = dict(os.environ)

    def start(module, name, *params):
        argv = [sys.executable, '-m', f'ved_bridge_sim.nodes.{module}', '--ros-args']
        for param in params:
            argv += ['-p', param]
        log = open(folder / f'{name}.log', 'w')
        return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=env), log

    started = [start('bridge_simulator', 'simulator', 'scenario_file:=bridge_1.yaml'),
               start('compliance_monitor', 'monitor', 'scenario_file:=bridge_1.yaml')]
    publisher, log = start('train_publisher', 'publisher', 'train:=HSLM-A8',
                           'speed_kmh:=286.5', 'passages:=1', 'start_delay_s:=1.2')
    verdicts: list = []
    try:
        deadline = time.monotonic() + 60.0
        first = []
        while not first and time.monotonic() < deadline:
            first = re.findall(r'first entry at ([0-9.]+) s',
                               (folder / 'publisher.log').read_text())
            time.sleep(0.02)
        time.sleep(max(0.0, float(first[0]) + 1.5 - time.time()))
        publisher.send_signal(signal.SIGKILL)
        publisher.wait()
        deadline = time.monotonic() + 60.0
        while not verdicts and time.monotonic() < deadline:
            verdicts = re.findall(r'verdict (\w+): HSLM-A8',
                                  (folder / 'monitor.log').read_text())
            time.sleep(0.1)
    finally:
        log.close()
        for process, out in started:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
            out.close()
    return {'verdicts': verdicts}


# Two runs agree to the rounding of their floating-point paths, not bit for bit: the engine's
# time origin is the grid instant of the simulator's first tick, so the same stamps are
# different floats from one start to the next (measured: 1e-16 relative)
FLOAT_TOLERANCE = 1e-12


def _same(a, b) -> bool:
    for x, y in ((a, b), (b, a)):
        if isinstance(x, str) and not isinstance(y, str):
            return False
    try:
        x, y = float(a), float(b)
    except (TypeError, ValueError):
        return a == b
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    return abs(x - y) <= FLOAT_TOLERANCE * max(abs(x), abs(y))


def differences(quiet: dict, loaded: dict) -> list[str]:
    """Every key whose value differs (numbers beyond FLOAT_TOLERANCE, relative)."""
    out = []
    for key in sorted(set(quiet) | set(loaded)):
        a, b = quiet.get(key, '<absent>'), loaded.get(key, '<absent>')
        same = _same(a, b)
        if not same:
            out.append(f'{key}: {a!r} quiet, {b!r} here')
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--helpers', type=int, nargs='+', default=[0, 2, 4, 8])
    parser.add_argument('--scenarios', nargs='+', default=['demo', 'replay', 'twin', 'stopped'],
                        choices=['demo', 'replay', 'twin', 'stopped'])
    parser.add_argument('--twin-passages', type=int, default=6)
    args = parser.parse_args(argv)
    helpers = sorted(set(args.helpers) | {0})
    root = Path(tempfile.mkdtemp(prefix='bench_under_load_'))
    print(f'{os.cpu_count()} cores; outputs in {root}', flush=True)
    quiet: dict = {}
    quiet_wall: dict = {}
    total = 0
    for count in helpers:
        hogs = _hogs(count)
        try:
            time.sleep(1.0)
            for name in args.scenarios:
                folder = root / f'{count}_helpers' / name
                folder.mkdir(parents=True)
                start = time.monotonic()
                try:
                    if name == 'demo':
                        result = scenario_demo(folder)
                    elif name == 'replay':
                        result = scenario_replay(folder, root / '0_helpers' / 'demo'
                                                 / 'no_veds.mcap')
                    elif name == 'twin':
                        result = scenario_twin(folder, args.twin_passages)
                    else:
                        result = scenario_stopped(folder)
                except Exception as error:          # a failed run is a difference too
                    result = {'error': f'{type(error).__name__}: {error}'}
                wall_s = time.monotonic() - start
                load = os.getloadavg()[0]          # the 1-min average over the run
                if count == 0:
                    quiet[name], quiet_wall[name] = result, wall_s
                    print(f'{name:8s} quiet: {len(result)} values in {wall_s:.1f} s '
                          f'(load {load:.1f})', flush=True)
                    if name == 'stopped' and 'pass' in result.get('verdicts', []):
                        print('  the stopped train was judged pass', flush=True)
                        total += 1
                    continue
                found = differences(quiet[name], result)
                total += len(found)
                print(f'{name:8s} {count} helpers (load {load:.1f}): {len(found)} differences, '
                      f'{wall_s:.1f} s against {quiet_wall[name]:.1f} s quiet', flush=True)
                for line in found:
                    print(f'    {line}', flush=True)
        finally:
            for hog in hogs:
                hog.kill()
                hog.wait()
    print(f'total: {total} differences from the quiet run', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
