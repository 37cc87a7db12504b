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
Recorder throughput: messages published vs recorded by one ``mcap_recorder`` process.

A publisher in this process sends ``sensor_msgs/Imu`` on the acceleration topic (reliable,
depth 1000, as the simulator does) at each rate for a few seconds; the recorder runs as its own
process and is stopped with SIGINT. Prints published, recorded, lost and the receive lag
(log time - source time) percentiles per rate. Not a test: the figures depend on the machine's
load.

    .venv/bin/python bench/bench_recorder.py --rates 2000 4000 6000 8000 --seconds 5
"""

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[2000.0, 4000.0, 6000.0])
    parser.add_argument('--seconds', type=float, default=5.0)
    args = parser.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 101)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import Imu

    from ved_bridge_sim.recording import suite
    from ved_bridge_sim.recording.reading import open_recording
    from ved_bridge_sim.nodes.rclpy_qos import rclpy_qos

    rclpy.init()
    node = Node('bench_recorder_publisher')
    publisher = node.create_publisher(Imu, suite.ACCELERATION, rclpy_qos(suite.STREAM_QOS))
    print('rate (msg/s)  published  recorded  lost (%)  lag p50 / p99 / max (ms)  file (MB)')
    with tempfile.TemporaryDirectory() as folder:
        for rate in args.rates:
            path = os.path.join(folder, f'bench_{int(rate)}.mcap')
            recorder = subprocess.Popen(
                [sys.executable, '-m', 'ved_bridge_sim.nodes.mcap_recorder', '--ros-args',
                 '-p', f'output_path:={path}', '-p', f'topics:=["{suite.ACCELERATION}"]'],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            while publisher.get_subscription_count() < 1:
                time.sleep(0.05)
            time.sleep(1.0)
            count = int(rate * args.seconds)
            msg = Imu()
            start = time.monotonic()
            for i in range(count):
                msg.header.stamp.sec = i
                publisher.publish(msg)
                target = start + (i + 1) / rate
                while time.monotonic() < target:
                    pass
            time.sleep(1.0)
            recorder.send_signal(signal.SIGINT)
            recorder.wait(30)
            with open_recording(path) as recording:
                times = np.array([(m.log_time - m.publish_time) / 1e6 for _, _, m in
                                  recording.reader.iter_messages()])
            lag = np.percentile(times, [50, 99, 100]) if times.size else [np.nan] * 3
            print(f'{rate:12.0f}  {count:9d}  {times.size:8d}  '
                  f'{100.0 * (count - times.size) / count:8.1f}  '
                  f'{lag[0]:7.1f} / {lag[1]:6.1f} / {lag[2]:6.1f}        '
                  f'{os.path.getsize(path) / 1e6:8.2f}')
            while publisher.get_subscription_count() > 0:
                time.sleep(0.05)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
