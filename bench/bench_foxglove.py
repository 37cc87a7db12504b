#!/usr/bin/env python3
"""
Benchmark: the rate foxglove_server holds with 1 and 3 clients, at the default output rate.

Runs the graph (three processes, sim time at the graph's default real-time factor, the
simulator's default output rate) one passage at a time: first without the server (the baseline:
what a ROS subscriber gets), then with it and 1, then 3 WebSocket clients (the protocol client of
test/test_nodes_foxglove.py), each watching both streams. Prints, per run, the samples the ROS
subscriber got, per client the samples received over the same stamps and the share of the ROS
count, the wall rate they came at, and the ratio of the ROS subscriber's count to the baseline's
(the graph is not slowed by the server).

    nice -n 19 .venv/bin/python bench/bench_foxglove.py [--real-time-factor 5] [--clients 1 3]
"""

import argparse
import os
from pathlib import Path
import random
import sys
import time

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 101)))

from test_nodes_foxglove import (decoder, FoxgloveClient, free_port,  # noqa: E402
                                 run_in_thread, Spinner, STREAMS)

from ved_bridge_sim.nodes.graph import GraphOptions  # noqa: E402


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
        ros = sum(len(s) for s in stamps.values())
        span_s = {t: (s[-1] - s[0]) / 1e9 for t, s in stamps.items()}
        ros_rate = sum((len(s) - 1) / span_s[t] for t, s in stamps.items()) / len(stamps)
        shares, rates = [], []
        for client in websockets:
            got, rate = 0, 0.0
            for topic, ros_stamps in stamps.items():
                lo, hi = ros_stamps[0], ros_stamps[-1]
                decode = decoder(client.advertised()[topic])
                received = [decode(d).header.stamp for _, d in client.messages(topic)]
                inside = sum(lo <= s.sec * 10**9 + s.nanosec <= hi for s in received)
                got += inside
                rate += (inside - 1) / span_s[topic] / len(stamps)
            shares.append(got / ros)
            rates.append(rate)
        return {'ros': ros, 'shares': shares, 'rates': rates, 'wall_s': wall_s,
                'ros_rate': ros_rate, 'span_s': max(span_s.values())}
    finally:
        for client in websockets:
            client.close()
        probe.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--real-time-factor', type=float, default=5.0,
                        help='simulated seconds per wall second (the graph\'s default)')
    parser.add_argument('--clients', type=int, nargs='+', default=[1, 3])
    args = parser.parse_args()
    print(f'one passage of HSLM-A8 at 286.5 km/h, default output rate, sim time at '
          f'{args.real_time_factor:g}x; both streams watched by every client\n')
    header = (f'{"clients":>7} {"ROS samples":>11} {"ROS rate [Hz]":>13} {"wall [s]":>8} '
              f'{"per client received / ROS":>27} {"per client rate [Hz]":>24}')
    print(header)
    print('-' * len(header))
    baseline = run(0, args.real_time_factor)
    print(f'{"none":>7} {baseline["ros"]:>11} {baseline["ros_rate"]:>13.1f} '
          f'{baseline["wall_s"]:>8.1f}')
    for n in args.clients:
        r = run(n, args.real_time_factor)
        shares = ' '.join(f'{s:.4f}' for s in r['shares'])
        rates = ' '.join(f'{x:.1f}' for x in r['rates'])
        print(f'{n:>7} {r["ros"]:>11} {r["ros_rate"]:>13.1f} {r["wall_s"]:>8.1f} '
              f'{shares:>27} {rates:>24}')
    print('\nreceived / ROS: samples a client got over the stamps the ROS subscriber got '
          '(1.0000: none lost);\nrates per stream in samples per simulated second (the output '
          'rate when none is lost;\ntimes the real-time factor per wall second); wall: the '
          'whole run, start-up included')


if __name__ == '__main__':
    main()
