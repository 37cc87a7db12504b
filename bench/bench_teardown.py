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
How often a node's teardown hangs when its peers stop at the same time, and when one at a time.

Fast DDS 2.14.5 (the Jazzy wheels' ``libfastrtps.so.2.14``, the newest the registry has) can
deadlock while the last node of a process is destroyed. gdb on a hung process: the main thread
in ``rmw_destroy_node`` -> ``rmw_fastrtps_shared_cpp::destroy_participant`` ->
``DomainParticipant::set_listener(nullptr)``, which waits, with no time limit, for the
participant listener's callbacks in progress to end; a ``dds.udp`` receive thread inside such
a callback (``onReaderDiscovery`` from ``PDP::removeReaderProxyData``: a peer's reader leaving,
as every peer's does when it stops) waiting on a mutex. Neither moves: ``destroy_node`` never
returns (a node's bounded teardown exits 1 with a thread dump after 8 s,
``nodes/params.TEARDOWN_LIMIT_S``).

Each round starts plain rclpy processes (no ved_bridge_sim import: one publisher of /clock and
three topics at 200 Hz, ``--peers`` subscribers of them; each spins as the nodes do, waits of
0.1 s and a Python SIGINT handler, ``rclpy.init`` with no signal handlers unless
``--rclpy-handlers on``), stops them with SIGINT - all at once (``concurrent``, as
``ros2 launch`` does), each once the previous one has exited (``sequential``), or each
``--settle-s`` after that (``settled``: its departure seen by the others) - and times each
process's ``destroy_node``. A teardown over ``--hang-s`` (default 5 s) is counted as hung and
the process killed; one ended by a signal or a fatal error as crashed. The order does not
avoid the deadlock (docs/TOPICS.md, "Parameters"): ``nodes/graph.py`` names such an exit
rather than fail the run. rclpy's handlers add to it: their thread races the executor's
teardown.

    .venv/bin/python bench/bench_teardown.py [--rounds 40] [--peers 4] [--modes concurrent ...]
        [--rclpy-handlers off|on]
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import time

NODE = r"""
import signal, sys, time
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

role, index, handlers = sys.argv[1:4]
stop = []
signal.signal(signal.SIGINT, lambda *_: stop.append(1))     # as nodes/params.run_node
rclpy.init(signal_handler_options=(SignalHandlerOptions.ALL if handlers == 'on'
                                   else SignalHandlerOptions.NO))
node = Node(f'teardown_{role}_{index}')
if role == 'pub':
    clock = node.create_publisher(Clock, '/clock', 10)
    streams = [node.create_publisher(Float64, f'/stream_{k}', 10) for k in range(3)]

    def tick():
        clock.publish(Clock())
        for stream in streams:
            stream.publish(Float64(data=1.0))

    node.create_timer(0.005, tick)
else:
    for k in range(3):
        node.create_subscription(Float64, f'/stream_{k}', lambda msg: None, 10)
    node.create_subscription(Clock, '/clock', lambda msg: None, 10)
executor = SingleThreadedExecutor()
executor.add_node(node)
print('spinning', flush=True)
try:
    while not stop and rclpy.ok():                           # the nodes' spin
        executor.spin_once(timeout_sec=0.1)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
signal.signal(signal.SIGINT, signal.SIG_IGN)
executor.shutdown(timeout_sec=0.5)
start = time.monotonic()
node.destroy_node()
print(f'destroy_node {time.monotonic() - start:.3f} s', flush=True)
rclpy.try_shutdown()
"""

MODES = ('concurrent', 'sequential', 'settled')
HUNG, CRASHED = 'hung', 'crashed'


def one_round(peers: int, mode: str, hang_s: float, settle_s: float, handlers: str,
              env: dict) -> list:
    """
    Each process's teardown for one start and stop.

    Its ``destroy_node`` time [s], HUNG (no exit within ``hang_s`` + 5 s: killed) or CRASHED
    (ended by a signal or a fatal error).
    """
    sequential = mode != 'concurrent'
    processes = [subprocess.Popen([sys.executable, '-c', NODE, role, str(k), handlers],
                                  env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                  text=True)
                 for k, role in enumerate(['pub'] + ['sub'] * peers)]
    for process in processes:                        # each has built its node and spins
        process.stdout.readline()
    time.sleep(2.0)                                  # matched, streaming
    order = processes[::-1]
    if not sequential:
        for process in order:
            process.send_signal(signal.SIGINT)
    outcomes = []
    for process in order:
        if sequential:
            process.send_signal(signal.SIGINT)
        try:
            out, _ = process.communicate(timeout=hang_s + 5.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
            outcomes.append(HUNG)
            continue
        found = re.search(r'destroy_node ([0-9.]+) s', out)
        if process.returncode < 0 or 'Fatal Python error' in out:
            outcomes.append(CRASHED)
        elif found is None or float(found.group(1)) > hang_s:
            outcomes.append(HUNG)
        else:
            outcomes.append(float(found.group(1)))
        if mode == 'settled':
            time.sleep(settle_s)                     # the peers see it leave
    return outcomes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rounds', type=int, default=40)
    parser.add_argument('--peers', type=int, default=4)
    parser.add_argument('--hang-s', type=float, default=5.0)
    parser.add_argument('--settle-s', type=float, default=1.0,
                        help='settled mode: wait after each exit [s]')
    parser.add_argument('--modes', nargs='+', default=list(MODES), choices=MODES)
    parser.add_argument('--domain', type=int, default=97)
    parser.add_argument('--rclpy-handlers', choices=('off', 'on'), default='off',
                        help="off: the nodes' way (rclpy.init with no signal handlers); on: "
                             "rclpy's own (their thread races the executor's teardown)")
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    print(f'{args.rounds} rounds per mode, 1 publisher + {args.peers} subscribers each, '
          f"rclpy's signal handlers {args.rclpy_handlers}; load average at start "
          f'{os.getloadavg()[0]:.1f}')
    print(f'{"mode":<12}{"teardowns":>10}{"hung":>6}{"crashed":>8}{"median s":>10}{"max s":>8}')
    for mode in args.modes:
        outcomes = []
        for _ in range(args.rounds):
            outcomes += one_round(args.peers, mode, args.hang_s, args.settle_s,
                                  args.rclpy_handlers, env)
        done = sorted(x for x in outcomes if isinstance(x, float))
        median = done[len(done) // 2] if done else float('nan')
        print(f'{mode:<12}{len(outcomes):>10}{outcomes.count(HUNG):>6}'
              f'{outcomes.count(CRASHED):>8}{median:>10.3f}'
              f'{max(done, default=float("nan")):>8.3f}', flush=True)
    print(f'load average at end {os.getloadavg()[0]:.1f}')


if __name__ == '__main__':
    main()
