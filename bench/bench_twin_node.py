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
Benchmark of the ``twin`` node: executor blocking and sample loss over rclpy.

Runs ``sensor_emulator`` -> ``twin`` as two processes (nodes/twin_graph.py, as ``ved-bridge
demo --twin`` does; ``--record`` adds the MCAP recorder) at the default rate (200 Hz) while
the twin identifies each passage, re-runs the envelope and publishes its prediction, and
prints, per real-time factor of the emulator:

- samples and pulses sent by the emulator and received by the twin (from their statuses);
- the twin's longest callback (wall time, and CPU time of its executor thread: the wall time
  also holds what the other processes of this 2-core machine take from it) against the sample
  period, per callback (from the node's log);
- the largest lag from a sample's publish to its callback in the twin, against the same lag
  of a bare subscriber in this process (the baseline of the same run: DDS and an executor that
  does nothing else).

Not a test. ``nice -n 19 .venv/bin/python bench/bench_twin_node.py [--passages 3]
[--real-time-factor 1 8] [--bridge 1] [--record]``
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import random
import re
import sys
import tempfile
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from ved_bridge_sim import contract as c
from ved_bridge_sim.demo_twin import campaign
from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.twin_graph import run_twin_graph, TwinGraphOptions

RATE_HZ = 200.0
CALLBACKS = re.compile(r'(\w+) ([\d.]+) / ([\d.]+) ms')


class Baseline:
    """A bare subscriber of the measured stream in this process: its lag and callback times."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('bench_twin_baseline', context=self.context)
        self.count = 0
        self.largest_lag_s = 0.0
        self.longest_callback_s = 0.0
        self.node.create_subscription(topics.MEASURED_ACCELERATION.msg_type,
                                      topics.MEASURED_ACCELERATION.name, self._on_sample,
                                      topics.STREAM_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on_sample(self, _msg, info) -> None:
        started = time.perf_counter()
        self.count += 1
        lag_s = (time.time_ns() - info['source_timestamp']) / c.NS_PER_S
        self.largest_lag_s = max(self.largest_lag_s, lag_s)
        self.longest_callback_s = max(self.longest_callback_s, time.perf_counter() - started)

    def _spin(self) -> None:
        while not self.stop:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.stop = True
        self.thread.join(5.0)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def one_run(bridge: int, passages: int, rtf: float, record: bool, folder: Path) -> dict:
    trains, speeds, factors = campaign(passages, 0.6, 2026)
    logs = folder / f'rtf_{rtf:g}'
    extra = []
    if record:
        extra = [[sys.executable, '-m', 'ved_bridge_sim.nodes.mcap_recorder', '--ros-args',
                  '-p', f'output_path:={logs / "run.mcap"}']]
    baseline = Baseline()
    started = time.monotonic()
    try:
        run = run_twin_graph(TwinGraphOptions(
            trains, speeds, factors, scenario_file=f'bridge_{bridge}_veds.yaml',
            sample_rate_hz=RATE_HZ, noise_rms_m_per_s2=0.02, clock_offset_s=0.015,
            dropout_fraction=0.01, gap_s=5.0, real_time_factor=rtf, extra_processes=extra,
            node_parameters={c.TWIN_NODE: {'poll_period_s': min(0.05, 0.05 / rtf)}},
            log_dir=str(logs), timeout_s=120.0 + 3.0 * passages * 35.0 / rtf))
    finally:
        baseline.close()
    text = (logs / 'twin.log').read_text()
    per_callback = {name: (float(wall), float(cpu)) for name, wall, cpu in
                    CALLBACKS.findall(text.split('longest callbacks')[-1])}
    return {'run': run, 'baseline': baseline, 'wall_s': time.monotonic() - started,
            'callbacks': per_callback}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--passages', type=int, default=3)
    parser.add_argument('--real-time-factor', type=float, nargs='+', default=[1.0, 4.0])
    parser.add_argument('--bridge', type=int, choices=(1, 2), default=1)
    parser.add_argument('--record', action='store_true', help='also run the MCAP recorder')
    args = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 101)))
    folder = Path(tempfile.mkdtemp(prefix='bench_twin_node_'))
    period_ms = 1e3 / RATE_HZ
    print(f'twin node, paper bridge {args.bridge}, {args.passages} passages at {RATE_HZ:g} Hz '
          f'(sample period {period_ms:g} ms){", with the recorder" if args.record else ""}; '
          f'load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; logs {folder}')
    print(f'{"rtf":>4} {"msg/s":>6} | {"sent":>6} {"recv":>6} {"pulses":>9} {"lost":>4} | '
          f'{"longest cb ms":>13} {"CPU ms":>7} {"CPU/period":>10} | {"lag ms":>7} '
          f'{"baseline":>8} {"ratio":>6} | {"wall s":>6}')
    details = []
    for rtf in args.real_time_factor:
        r = one_run(args.bridge, args.passages, rtf, args.record, folder)
        run, base = r['run'], r['baseline']
        h, e = run.latest_health, run.emulator
        sent, received = int(e.get(c.SAMPLES_PUBLISHED_KEY, -1)), int(
            h.get(c.SAMPLES_RECEIVED_KEY, -1))
        pulses = f'{h.get(c.PULSES_RECEIVED_KEY, "?")}/{e.get(c.PULSES_PUBLISHED_KEY, "?")}'
        wall_ms = 1e3 * float(h.get(c.LONGEST_CALLBACK_KEY, 'nan'))
        cpu_ms = 1e3 * float(h.get(c.LONGEST_CALLBACK_CPU_KEY, 'nan'))
        lag_ms = 1e3 * float(h.get(c.LARGEST_SAMPLE_LAG_KEY, 'nan'))
        base_ms = 1e3 * base.largest_lag_s
        print(f'{rtf:>4g} {RATE_HZ * rtf:>6.0f} | {sent:>6} {received:>6} {pulses:>9} '
              f'{sent - received:>4} | {wall_ms:>13.2f} {cpu_ms:>7.2f} '
              f'{cpu_ms / period_ms:>10.2f} | {lag_ms:>7.1f} {base_ms:>8.1f} '
              f'{lag_ms / base_ms if base_ms else float("nan"):>6.2f} | {r["wall_s"]:>6.1f}',
              flush=True)
        details.append((rtf, r['callbacks'], len(run.passages),
                        [p.get(c.FIT_STATUS_KEY) for p in run.passages], base.count))
    print('per callback, longest wall / CPU time [ms] (twin log):')
    for rtf, callbacks, identified, fits, base_count in details:
        cells = ', '.join(f'{k} {w:.2f} / {cpu:.2f}' for k, (w, cpu) in sorted(callbacks.items()))
        print(f'  rtf {rtf:g}: {cells}; passages {identified} '
              f'({fits.count("identified")} identified); baseline received {base_count}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
