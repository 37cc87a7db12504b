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
Benchmark of the node suite, with the executables as separate processes.

Prints: the highest stream rate sustained with no lost sample (stamps on the simulator's grid,
so a gap is a lost sample), the latency from an axle event's stamp to the arrival of the first
sample that includes it (p50 / p99), the real-time factor reached in sim-time mode without
loss, CPU and memory per node. Not a test; ``--quick`` runs short versions.

``--floods`` instead feeds the simulator, a separate process, implausible and
overwhelming input: one axle at 1e8 and at 1e9 m/s, one at 1e12 N, one JointState of 20,000
axles, single-axle passages at about 2,000/s for ``--flood-s`` seconds. For each it prints the
longest gap in the stream's arrivals (the stall), the simulator's memory, the counters on
/diagnostics, the recovery time (from the end of the input until the stream is current again
and no passage is open) and whether the next valid passage's exact peaks are complete and equal
to the offline solver's.

    .venv/bin/python bench/bench_nodes.py [--quick]
    .venv/bin/python bench/bench_nodes.py --floods [--flood-s 10]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from ved_bridge_sim.contract import layouts
from ved_bridge_sim.contract.records import AxleEvent, PassageDescription
from ved_bridge_sim.nodes import conversions as conv
from ved_bridge_sim.nodes import topics

import yaml

PAGE = os.sysconf('SC_PAGE_SIZE')
LOG_DIR = tempfile.mkdtemp(prefix='bench_nodes_')
TICK = os.sysconf('SC_CLK_TCK')


def cpu_s(pid: int) -> float:
    fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def rss_mb(pid: int) -> float:
    return int(open(f'/proc/{pid}/statm').read().split()[1]) * PAGE / 1e6


class Probe:
    """A subscriber in this process: streams, events, diagnostics, with receive times."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('bench_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.acc: list[tuple[int, int]] = []
        self.disp: list[int] = []
        self.events: list[int] = []
        self.status: dict[str, dict[str, str]] = {}
        n = self.node
        n.create_subscription(topics.ACCELERATION.msg_type, topics.ACCELERATION.name,
                              lambda m: self.acc.append((layouts.read_stamp(m.header.stamp),
                                                         time.time_ns())), topics.STREAM_QOS)
        n.create_subscription(topics.DISPLACEMENT.msg_type, topics.DISPLACEMENT.name,
                              lambda m: self.disp.append(layouts.read_stamp(m.header.stamp)),
                              topics.STREAM_QOS)
        n.create_subscription(topics.AXLE_EVENTS.msg_type, topics.AXLE_EVENTS.name,
                              lambda m: self.events.append(layouts.read_stamp(m.header.stamp)),
                              topics.EVENTS_QOS)
        n.create_subscription(topics.DIAGNOSTICS.msg_type, topics.DIAGNOSTICS.name,
                              self._on_status, topics.DIAGNOSTICS_QOS)

    def _on_status(self, msg) -> None:
        for s in msg.status:
            self.status[s.name] = {kv.key: kv.value for kv in s.values}

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def lost(stamps: list[int], period_ns: int) -> int:
    """Missing grid points between the first and the last stamp received."""
    if len(stamps) < 2:
        return 0
    s = np.unique(np.asarray(stamps, dtype=np.int64))
    expected = (s[-1] - s[0]) // period_ns + 1
    return int(expected - s.size)


def start(name: str, params: dict, directory: str) -> subprocess.Popen:
    path = os.path.join(directory, f'{name}.yaml')
    with open(path, 'w') as f:
        yaml.safe_dump({name: {'ros__parameters': params}}, f)
    log = open(os.path.join(LOG_DIR, f'{name}.log'), 'w')
    return subprocess.Popen([sys.executable, '-m', f'ved_bridge_sim.nodes.{name}',
                             '--ros-args', '--params-file', path, '--log-level', 'warn'],
                            stdout=log, stderr=subprocess.STDOUT)


def stop(processes: dict[str, subprocess.Popen]) -> dict[str, int]:
    for p in processes.values():
        p.send_signal(signal.SIGINT)
    codes = {name: p.wait(15) for name, p in processes.items()}
    for name, code in codes.items():
        if code:
            tail = open(os.path.join(LOG_DIR, f'{name}.log')).read()[-1500:]
            print(f'{name} exited with {code}:\n{tail}')
    return codes


def run(probe: Probe, seconds: float, rate_hz: float, *, sim: bool = False, rtf: float = 1.0,
        trains: bool = False, budget_s: float = 0.05) -> dict:
    probe.acc.clear()
    probe.disp.clear()
    probe.events.clear()
    probe.status.clear()
    common = {'scenario_file': 'bridge_2_veds.yaml', 'use_sim_time': sim}
    with tempfile.TemporaryDirectory() as directory:
        procs = {
            'compliance_monitor': start('compliance_monitor', dict(common), directory),
            'bridge_simulator': start('bridge_simulator', dict(
                common, output_rate_hz=float(rate_hz), latency_budget_s=float(budget_s)),
                directory),
        }
        if trains or sim:
            procs['train_publisher'] = start('train_publisher', {
                'train': 'HSLM-A2', 'speed_kmh': 218.9, 'passages': 0, 'interval_s': 1.0,
                'start_delay_s': 0.5, 'publish_clock': sim, 'real_time_factor': float(rtf),
                'min_subscribers': 2}, directory)
        probe.spin_for(3.0)       # start-up and discovery, not measured
        probe.acc.clear()
        probe.disp.clear()
        probe.events.clear()
        cpu0 = {n: cpu_s(p.pid) for n, p in procs.items()}
        mem0 = {n: rss_mb(p.pid) for n, p in procs.items()}
        t0 = time.monotonic()
        wall0_ns = time.time_ns()
        probe.spin_for(seconds)
        elapsed = time.monotonic() - t0
        wall1_ns = time.time_ns()
        cpu = {n: (cpu_s(p.pid) - cpu0[n]) / elapsed for n, p in procs.items()}
        mem = {n: (mem0[n], rss_mb(p.pid)) for n, p in procs.items()}
        probe.spin_for(1.5)
        status = dict(probe.status)
        codes = stop(procs)
    period_ns = int(round(1e9 / rate_hz))
    acc_stamps = [s for s, _ in probe.acc]
    inside = [s for s, arrival in probe.acc if wall0_ns <= arrival <= wall1_ns]
    sim_status = status.get('bridge_simulator: engine', {})
    monitor_status = status.get('compliance_monitor: deck compliance', {})
    return {
        'published_total': int(sim_status.get('Samples published', '0')),
        'monitor_total': int(monitor_status.get('Samples received', '0')),
        'received': len(acc_stamps) + len(probe.disp),
        'lost_acc': lost(acc_stamps, period_ns), 'lost_disp': lost(probe.disp, period_ns),
        'late_axles': int(sim_status.get('Late axles', '0')),
        'cpu': cpu, 'mem': mem, 'codes': codes, 'elapsed': elapsed,
        'sim_span_s': ((max(inside) - min(inside)) / 1e9) if inside else 0.0,
        'acc': list(probe.acc), 'events': list(probe.events),
    }


def latency_ms(result: dict) -> tuple[float, float, int]:
    acc = np.array(result['acc'], dtype=np.int64)
    if acc.size == 0 or not result['events']:
        return float('nan'), float('nan'), 0
    order = np.argsort(acc[:, 0])
    stamps, arrivals = acc[order, 0], acc[order, 1]
    out = []
    for e in result['events']:
        k = np.searchsorted(stamps, e, side='right')
        if k < stamps.size:
            out.append((arrivals[k] - e) / 1e6)
    return float(np.percentile(out, 50)), float(np.percentile(out, 99)), len(out)


def fmt_monitor(result: dict) -> str:
    # cumulative counts of the last 1 Hz statuses (start-up included): within a second's worth
    return (f'monitor received {result["monitor_total"]} of 2 x {result["published_total"]} '
            f'published (last statuses)')


def fmt_cpu(result: dict) -> str:
    return ', '.join(f'{n} {100 * c:.0f} % ({result["mem"][n][0]:.0f}->{result["mem"][n][1]:.0f}'
                     f' MB)' for n, c in result['cpu'].items())


# ------------------------------------------------------------------------------- floods

FLOOD_SPEED = 55.0
FLOOD_RATE_HZ = 2000.0
FLOOD_SCRIPT = f"""
import sys, time
import rclpy
from ved_bridge_sim.nodes import conversions as conv, topics
rclpy.init()
node = rclpy.create_node('flooder')
pub = node.create_publisher(topics.AXLE_EVENTS.msg_type, topics.AXLE_EVENTS.name,
                            topics.EVENTS_QOS)
deadline = time.monotonic() + 10.0
while pub.get_subscription_count() < 2 and time.monotonic() < deadline:
    time.sleep(0.01)
start = time.monotonic()
end = start + float(sys.argv[1])
sent = 0
while time.monotonic() < end:
    due = int((time.monotonic() - start) * {FLOOD_RATE_HZ})
    while sent < due:
        pub.publish(conv.axle_event_msg(AxleEvent(
            f'flood_{{sent % 7}}', 1, time.time_ns() + 50_000_000, 1e3, {FLOOD_SPEED})))
        sent += 1
    time.sleep(0.002)
node.destroy_node()
rclpy.shutdown()
print(sent)
"""


class Feeder(Probe):
    """The probe plus publishers of axle events and descriptions, and the peaks received."""

    def __init__(self) -> None:
        super().__init__()
        n = self.node
        self.events_pub = n.create_publisher(topics.AXLE_EVENTS.msg_type,
                                             topics.AXLE_EVENTS.name, topics.EVENTS_QOS)
        self.passage_pub = n.create_publisher(topics.PASSAGE.msg_type, topics.PASSAGE.name,
                                              topics.PASSAGE.qos)
        self.peaks: list = []
        n.create_subscription(topics.PASSAGE_PEAKS.msg_type, topics.PASSAGE_PEAKS.name,
                              lambda m: self.peaks.append(layouts.read_peaks(m)),
                              topics.LATCHED_QOS)

    def send(self, train: str, index: int, stamp_ns: int, load_n: float, speed: float) -> None:
        self.events_pub.publish(conv.axle_event_msg(
            AxleEvent(train, index, stamp_ns, load_n, speed)))

    def spin_until(self, condition, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True


def _current(feeder: Feeder, since_ns: int, slack_ns: int) -> bool:
    """Tell whether a sample after ``since_ns`` was within ``slack_ns`` of its stamp; none open."""
    recent = [(s, a) for s, a in feeder.acc[-20:] if a > since_ns]
    status = feeder.status.get('bridge_simulator: engine', {})
    return bool(recent) and recent[-1][1] - recent[-1][0] < slack_ns and \
        status.get('Open passages') == '0' and \
        int(status.get('Samples published', '0')) > 0


def _valid_passage(feeder: Feeder, system) -> str:
    from ved_bridge_sim.physics.solver import passage_peaks
    from ved_bridge_sim.physics.trains import Train

    train = Train('short_train', [0.0, 2.5, 15.0, 17.5, 24.0],
                  [170e3, 170e3, 190e3, 190e3, 120e3])
    description = PassageDescription(train, time.time_ns() + 300_000_000, FLOOD_SPEED)
    feeder.passage_pub.publish(conv.passage_msg(description))
    for event in description.axle_events():
        feeder.events_pub.publish(conv.axle_event_msg(event))
    first = description.first_entry_ns
    if not feeder.spin_until(lambda: any(p.first_entry_ns == first for p in feeder.peaks),
                             60.0):
        return 'next valid passage: no peaks within 60 s'
    report = [p for p in feeder.peaks if p.first_entry_ns == first][0]
    events = description.axle_events()
    offsets = [(e.stamp_ns - events[0].stamp_ns) / 1e9 * FLOOD_SPEED for e in events]
    exact = passage_peaks(system, Train('ref', offsets, train.axle_loads_n), FLOOD_SPEED)
    error = abs(report.peaks.peak_acceleration_m_per_s2 / exact.peak_acceleration_m_per_s2 - 1)
    return (f'next valid passage: {"complete" if report.complete else "PARTIAL"} '
            f'({report.axles_seen} of {report.axles_expected}), peak acceleration '
            f'{report.peaks.peak_acceleration_m_per_s2:.6f} m/s^2, relative error against the '
            f'offline solver {error:.1e}')


def floods(flood_s: float) -> None:
    from sensor_msgs.msg import JointState

    from ved_bridge_sim.physics.scenario import paper_scenario

    system = paper_scenario('paper_bridge_2', True, 'paper').modal_system()
    feeder = Feeder()
    with tempfile.TemporaryDirectory() as directory:
        simulator = start('bridge_simulator', {'scenario_file': 'bridge_2_veds.yaml',
                                               'status_period_s': 0.2}, directory)
        try:
            if not feeder.spin_until(lambda: feeder.events_pub.get_subscription_count() >= 1
                                     and len(feeder.acc) > 50, 30.0):
                print('simulator did not start')
                return
            feeder.spin_for(1.0)
            baseline = np.percentile([a - s for s, a in feeder.acc[-100:]], 99)
            slack_ns = int(baseline) + 100_000_000
            print(f'## floods: bridge_simulator (separate process, wall time, 200 Hz) fed '
                  f'from this process; stream latency p99 at rest {baseline / 1e6:.1f} ms')

            def one_axle(train, load_n, speed):
                def feed():
                    feeder.send(train, 1, time.time_ns() + 100_000_000, load_n, speed)
                return feed

            def big_message():
                msg = JointState()
                msg.header.stamp = conv.time_msg(time.time_ns())
                msg.name = [f'big/axle_{k + 1}' for k in range(20_000)]
                msg.velocity = [FLOOD_SPEED] * 20_000
                msg.effort = [1e5] * 20_000
                feeder.events_pub.publish(msg)

            peak_rss = [0.0]

            def flood():
                # a separate process, so that this probe's arrivals measure the simulator
                flooder = subprocess.Popen([sys.executable, '-c', FLOOD_SCRIPT, str(flood_s)],
                                           stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                           text=True, env=dict(os.environ))
                while flooder.poll() is None:
                    feeder.spin_for(0.1)
                    peak_rss[0] = max(peak_rss[0], rss_mb(simulator.pid))
                out, err = flooder.communicate()
                return int(out.split()[-1]) if out.strip() else err

            cases = [('one axle at 1e8 m/s', one_axle('fast', 170e3, 1e8)),
                     ('one axle at 1e9 m/s', one_axle('faster', 170e3, 1e9)),
                     ('one axle of 1e12 N', one_axle('heavy', 1e12, FLOOD_SPEED)),
                     ('one JointState of 20,000 axles', big_message),
                     (f'single-axle passages at {FLOOD_RATE_HZ:g}/s for {flood_s:g} s', flood)]
            for label, feed in cases:
                before = dict(feeder.status.get('bridge_simulator: engine', {}))
                mem0 = rss_mb(simulator.pid)
                peak_rss[0] = mem0
                t0_ns = time.time_ns()
                sent = feed()
                t1_ns = time.time_ns()
                peak_mem = mem0
                ok = feeder.spin_until(lambda: _current(feeder, t1_ns, slack_ns), 300.0)
                recovered_ns = time.time_ns()
                peak_mem = max(peak_mem, peak_rss[0], rss_mb(simulator.pid))
                arrivals = np.array([a for _, a in feeder.acc if a >= t0_ns], dtype=np.int64)
                stall_ms = float(np.diff(arrivals).max() / 1e6) if arrivals.size > 1 else 0.0
                feeder.spin_for(0.5)
                status = feeder.status.get('bridge_simulator: engine', {})
                counters = ', '.join(f'{k} {status.get(k)}' for k in (
                    'Axle events accepted', 'Rejected events', 'Rejected events by rule',
                    'Shed events', 'Partial passages'))
                sent_text = ''
                if isinstance(sent, int):
                    taken = sum(int(status.get(k, '0')) - int(before.get(k, '0')) for k in (
                        'Axle events accepted', 'Rejected events', 'Shed events'))
                    sent_text = (f' ({sent} sent, {sent - taken} never reached the simulator: '
                                 f'dropped by its DDS queue, keep last 1000)')
                print(f'{label}{sent_text}: longest stream gap {stall_ms:.0f} ms; '
                      f'recovery {"" if ok else "NOT within 300 s, "}'
                      f'{(recovered_ns - t1_ns) / 1e9:.2f} s after the input ended; '
                      f'simulator memory {mem0:.0f} -> {peak_mem:.0f} MB; {counters}',
                      flush=True)
                feeder.spin_for(6.0)      # what rang on the deck dies out (xi_T 3.9 %)
                print(f'  {_valid_passage(feeder, system)}', flush=True)
        finally:
            stop({'bridge_simulator': simulator})
            feeder.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--quick', action='store_true', help='10 s runs instead of 60 s')
    parser.add_argument('--rates', type=float, nargs='*', default=[200.0, 400.0, 800.0, 1600.0])
    parser.add_argument('--rtfs', type=float, nargs='*', default=[2.0, 5.0, 10.0, 20.0])
    parser.add_argument('--sim-rates', type=float, nargs='*', default=[400.0, 200.0])
    parser.add_argument('--soak', type=float, metavar='SECONDS',
                        help='only a long wall-time run at the default 200 Hz (e.g. 600)')
    parser.add_argument('--floods', action='store_true',
                        help='only the implausible-input and flood cases')
    parser.add_argument('--flood-s', type=float, default=10.0,
                        help='duration of the single-axle passage flood [s]')
    args = parser.parse_args()
    if args.floods:
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
        floods(args.flood_s)
        return
    seconds = 10.0 if args.quick else 60.0
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    probe = Probe()
    if args.soak:
        try:
            r = run(probe, args.soak, 200.0, trains=True)
            p50, p99, n = latency_ms(r)
            print(f'soak {args.soak:g} s at 200 Hz: received {r["received"]} msgs, lost '
                  f'{r["lost_acc"]} acc / {r["lost_disp"]} disp, late axles '
                  f'{r["late_axles"]}; latency p50 {p50:.1f} ms p99 {p99:.1f} ms ({n} axles); '
                  f'CPU and memory (start->end) {fmt_cpu(r)}; exit {r["codes"]}')
        finally:
            probe.close()
        return
    try:
        print(f'## stream rate, wall time, {seconds:g} s each, trains passing '
              '(simulator -> monitor + this probe, separate processes)')
        best = None
        for rate in args.rates:
            r = run(probe, seconds, rate, trains=True)
            ok = r['lost_acc'] == 0 and r['lost_disp'] == 0
            best = rate if ok else best
            p50, p99, n = latency_ms(r)
            print(f'{rate:7.0f} Hz: received {r["received"]} msgs, lost {r["lost_acc"]} acc / '
                  f'{r["lost_disp"]} disp, late axles {r["late_axles"]}; event->sample latency '
                  f'p50 {p50:.1f} ms p99 {p99:.1f} ms ({n} axles); {fmt_monitor(r)}; '
                  f'CPU {fmt_cpu(r)}; '
                  f'exit {r["codes"]}', flush=True)
            if not ok:
                break
        print(f'highest rate with no lost sample: {best} Hz')
        for sim_rate in args.sim_rates:
            print(f'## sim time, {sim_rate:g} Hz, train_publisher drives /clock, '
                  f'{seconds:g} s wall each')
            best_rtf = None
            for rtf in args.rtfs:
                r = run(probe, seconds, sim_rate, sim=True, rtf=rtf,
                        budget_s=max(0.05, 0.02 * rtf))
                ok = r['lost_acc'] == 0 and r['lost_disp'] == 0 and r['late_axles'] == 0
                best_rtf = rtf if ok else best_rtf
                reached = r['sim_span_s'] / r['elapsed']
                print(f'  rtf {rtf:5.1f}: reached {reached:.2f}x, received {r["received"]} '
                      f'msgs, lost {r["lost_acc"]} / {r["lost_disp"]}, late axles '
                      f'{r["late_axles"]}; {fmt_monitor(r)}; CPU {fmt_cpu(r)}; '
                      f'exit {r["codes"]}', flush=True)
                if not ok:
                    break
            print(f'highest real-time factor with no loss at {sim_rate:g} Hz: {best_rtf}')
    finally:
        probe.close()


if __name__ == '__main__':
    main()
