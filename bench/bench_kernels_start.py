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
How soon bridge_simulator answers from an empty numba cache (a fresh install) or a warm one.

Starts the node as a process with NUMBA_CACHE_DIR a new empty directory (``--cache empty``,
the default) or the one given (``--cache DIR``: run twice on one directory for the warm
figure), and prints, in seconds from the start, each line it logs and its first /diagnostics
status seen by a subscriber in this process (after DDS discovery: it may miss the first one);
``--wait-ready`` also waits for the switch to the compiled kernels. Prints the load average.

    .venv/bin/python bench/bench_kernels_start.py [--cache empty|DIR] [--wait-ready]
"""

import argparse
import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--cache', default='empty',
                        help="'empty' (a new directory) or a numba cache directory")
    parser.add_argument('--wait-ready', action='store_true',
                        help='also wait for the compiled kernels (up to 600 s; without it '
                             '300 s for the status)')
    args = parser.parse_args()
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from ved_bridge_sim.nodes import topics

    cache = tempfile.mkdtemp(prefix='numba_cache_') if args.cache == 'empty' else args.cache
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                      ROS_DOMAIN_ID=str(random.randint(1, 101)), NUMBA_CACHE_DIR=cache)
    print(f'load average {os.getloadavg()[0]:.1f}; NUMBA_CACHE_DIR={cache}')
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_kernels_start', context=context)
    seen = {'status': None, 'ready': False}

    def on_status(msg):
        if seen['status'] is None and any(s.name.startswith('bridge_simulator')
                                          for s in msg.status):
            seen['status'] = time.monotonic() - start
            print(f'{seen["status"]:7.2f} s  first /diagnostics status', flush=True)

    node.create_subscription(topics.DIAGNOSTICS.msg_type, topics.DIAGNOSTICS.name, on_status,
                             topics.DIAGNOSTICS_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    start = time.monotonic()
    process = subprocess.Popen([str(Path(sys.executable).parent / 'bridge_simulator')],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)

    def read():
        for line in process.stderr:
            print(f'{time.monotonic() - start:7.2f} s  {line.rstrip()[:160]}', flush=True)
            seen['ready'] = seen['ready'] or 'compiled kernels ready' in line

    threading.Thread(target=read, daemon=True).start()
    try:
        limit_s = 600.0 if args.wait_ready else 300.0
        while (time.monotonic() - start < limit_s and process.poll() is None
               and not (seen['status'] is not None
                        and (seen['ready'] or not args.wait_ready))):
            executor.spin_once(timeout_sec=0.1)
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(60)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        if args.cache == 'empty':
            shutil.rmtree(cache, ignore_errors=True)
    print(f'load average {os.getloadavg()[0]:.1f}')


if __name__ == '__main__':
    main()
