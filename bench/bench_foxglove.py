#!/usr/bin/env python3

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
Benchmark: the rate foxglove_server holds with 1 and 3 clients, at the default output rate.

Runs the graph (three processes, sim time at the graph's default real-time factor, the
simulator's default output rate) one passage at a time: first without the server (the
baseline), then with it and 1, then 3 WebSocket clients (the protocol client of
test/nodes/test_foxglove_server.py), each watching both streams. The simulator publishes one sample
per output period, so what should arrive is known: per run it prints the samples over the
span a ROS subscriber (rclpy, in this process) covered, how many of those that subscriber and
each client did not get, and the rate each client held per stream.

    nice -n 19 .venv/bin/python bench/bench_foxglove.py [--real-time-factor 5] [--clients 1 3]
"""

import argparse
import os
from pathlib import Path
import random
import sys
import time

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test' / 'nodes'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 101)))

from test_foxglove_server import (decoder, FoxgloveClient, free_port,  # noqa: E402
                                  run_in_thread, Spinner, STREAMS)

from ved_bridge_sim.nodes.graph import GraphOptions  # noqa: E402

OUTPUT_RATE_HZ = 200.0                          # the simulator's default output_rate_hz
PERIOD_NS = int(round(1e9 / OUTPUT_RATE_HZ))


def run(clients: int, real_time_factor: float) -> dict:
    """One passage with ``clients`` WebSocket clients (0: no server)."""
    port = free_port()
    probe = Spinner(name='fox_bench_probe')
    ready = ['fox_bench_probe:' + t for t in STREAMS]
    if clients:
        ready += ['foxglove_server:' + t for t in STREAMS]
    start = time.monotonic()
    thread, result = run_in_thread(GraphOptions(
        passages=1, foxglove=bool(clients), wait_for_nodes=ready,
        real_time_factor=real_time_factor,
        node_parameters={'foxglove_server': {'port': port}} if clients else {}))
    websockets = [FoxgloveClient(port) for _ in range(clients)]
    for client in websockets:
        client.subscribe(STREAMS)
    thread.join(600.0)
    wall_s = time.monotonic() - start
    try:
        if 'error' in result:
            raise result['error']
        stamps = {name: probe.node.stream(which)[0]
                  for name, which in zip(STREAMS, ('acceleration', 'displacement'))}
        # every sample the simulator published over the span the ROS subscriber covered: one
        # per output period
        expected = {t: set(range(int(s[0]), int(s[-1]) + 1, PERIOD_NS))
                    for t, s in stamps.items()}
        total = sum(len(e) for e in expected.values())
        span_s = max((s[-1] - s[0]) / 1e9 for s in stamps.values())
        ros_lost = sum(len(expected[t] - set(s.tolist())) for t, s in stamps.items())
        lost = []
        for client in websockets:
            missing = 0
            for topic in STREAMS:
                decode = decoder(client.advertised()[topic])
                received = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                            for m in (decode(d) for _, d in client.messages(topic))}
                missing += len(expected[topic] - received)
            lost.append(missing)
        return {'total': total, 'ros_lost': ros_lost, 'lost': lost, 'wall_s': wall_s,
                'span_s': span_s}
    finally:
        for client in websockets:
            client.close()
        probe.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--real-time-factor', type=float, default=5.0,
                        help="simulated seconds per wall second (the graph's default)")
    parser.add_argument('--clients', type=int, nargs='+', default=[1, 3])
    args = parser.parse_args()
    print(f'one passage of HSLM-A8 at 286.5 km/h, default output rate, sim time at '
          f'{args.real_time_factor:g}x; both streams watched by every client\n')
    header = (f'{"clients":>7} {"samples":>8} {"sim span [s]":>12} {"wall [s]":>8} '
              f'{"ROS lost":>8} {"lost per client":>18} {"rate per client [Hz]":>24}')
    print(header)
    print('-' * len(header))
    for n in [0] + list(args.clients):
        r = run(n, args.real_time_factor)
        lost = ' '.join(str(x) for x in r['lost']) or '-'
        rates = ' '.join(f'{OUTPUT_RATE_HZ * (1 - x / r["total"]):.1f}' for x in r['lost'])
        print(f'{n if n else "none":>7} {r["total"]:>8} {r["span_s"]:>12.1f} '
              f'{r["wall_s"]:>8.1f} {r["ros_lost"]:>8} {lost:>18} {rates or "-":>24}')
    print(f'\nsamples: both streams over the span the ROS subscriber covered (one per '
          f'{PERIOD_NS / 1e6:g} ms of sim time each);\nlost: of those, not received (ROS: the '
          "bench's own rclpy subscriber,\nin the same process as the clients);\nrate: "
          'samples received per simulated second per stream (the output rate when none is '
          'lost;\ntimes the real-time factor per wall second); wall: the whole run, start-up '
          'included')


if __name__ == '__main__':
    main()
