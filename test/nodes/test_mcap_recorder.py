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

"""The mcap_recorder node as a real process: signals, SIGKILL + recover, bad paths, disk full."""

import json
import os
from pathlib import Path
import resource
import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores
from sensor_msgs.msg import Imu, JointState

from ved_bridge_sim.nodes.rclpy_qos import rclpy_qos
from ved_bridge_sim.recording import suite
from ved_bridge_sim.recording.reading import check_file, open_recording
from ved_bridge_sim.recording.recover import recover_file

pytestmark = pytest.mark.processes

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
ACC = suite.ACCELERATION


def _recorder(path, *params, preexec_fn=None, remap=None):
    argv = [sys.executable, '-m', 'ved_bridge_sim.nodes.mcap_recorder', '--ros-args',
            '-p', f'output_path:={path}', '-p', 'chunk_duration_s:=0.2']
    if remap:
        argv += ['-r', f'__node:={remap}']
    for param in params:
        argv += ['-p', param]
    return subprocess.Popen(argv, env=dict(os.environ), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=preexec_fn)


class _Publishers:
    """A latched passage (published before the recorder starts) and an Imu stream."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node('test_publisher', context=self.context)
        self.node.declare_parameter('answer_m', 42.0)
        self.passage = self.node.create_publisher(JointState, suite.PASSAGE,
                                                  rclpy_qos(suite.LATCHED_QOS))
        self.passage.publish(JointState(name=['HSLM-A8/axle_1', 'HSLM-A8/axle_2'],
                                        velocity=[79.6, 79.6], effort=[170e3, 170e3]))
        self.matched = 0
        self.stream = self.node.create_publisher(
            Imu, ACC, rclpy_qos(suite.STREAM_QOS),
            event_callbacks=PublisherEventCallbacks(matched=self._on_matched))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin)
        self.thread.start()
        self.sent = 0
        self.sent_at = []

    def _on_matched(self, info):
        self.matched = info.current_count

    def _spin(self):
        while not self.stop.is_set():
            self.executor.spin_once(timeout_sec=0.02)

    def wait_for_recorder(self, count=1, timeout_s=20.0):
        """Until DDS has matched ``count`` readers with the stream (not just seen them)."""
        deadline = time.monotonic() + timeout_s
        while self.matched < count:
            assert time.monotonic() < deadline, 'the recorder never subscribed'
            time.sleep(0.05)
        time.sleep(0.2)

    def publish(self, count, rate_hz=500.0):
        for _ in range(count):
            msg = Imu()
            msg.header.stamp.sec = self.sent
            msg.linear_acceleration.z = 0.001 * self.sent
            self.stream.publish(msg)
            self.sent += 1
            self.sent_at.append(time.monotonic())
            time.sleep(1.0 / rate_hz)

    def close(self):
        self.stop.set()
        self.thread.join()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def publishers():
    pubs = _Publishers()
    yield pubs
    pubs.close()


def _decoded_stream(path):
    with RosbagsReader(path) as bag:
        return [TYPESTORE.deserialize_cdr(raw, c.msgtype) for c, _, raw in bag.messages()
                if c.topic == ACC]


@pytest.mark.ros
@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_signal_finishes_the_file(tmp_path, publishers, signum):
    path = tmp_path / 'run.mcap'
    recorder = _recorder(path)
    try:
        publishers.wait_for_recorder()
        publishers.publish(400)
        time.sleep(0.5)
    finally:
        recorder.send_signal(signum)
        output, _ = recorder.communicate(timeout=20)
    assert recorder.returncode == 0, output
    assert 'Traceback' not in output
    assert check_file(path).ok
    values = [m.linear_acceleration.z for m in _decoded_stream(path)]
    assert values == [0.001 * i for i in range(400)]
    with open_recording(path) as recording:
        counts = recording.message_counts()
        channels = recording.channels()
        meta = recording.metadata()
        # the decoded JointState via mcap_ros2 as an independent check of the latched message
        from ved_bridge_sim.recording.reading import iter_decoded
        passages = [d.message for d in iter_decoded(recording, [suite.PASSAGE])]
        publish_times = [m.publish_time for _, _, m in recording.reader.iter_messages(
            topics=[ACC])]
    assert counts[ACC] == 400 and counts[suite.PASSAGE] == 1
    assert list(passages[0].effort) == [170e3, 170e3]
    assert min(publish_times) > 0  # the sender's source timestamps
    assert 'durability: transient_local' in channels[suite.PASSAGE][0].metadata[
        'offered_qos_profiles']
    assert channels[ACC][0].metadata['topic_type_hash'].startswith('RIHS01_')
    provenance = meta['ved_bridge_sim.provenance']
    assert provenance['package_version'] and provenance['host']
    assert json.loads(provenance['recorder_parameters'])['output_path'] == str(path)
    params = meta['ved_bridge_sim.node_parameters']
    assert params['node'] == '/test_publisher'
    assert json.loads(params['parameters_json'])['answer_m'] == 42.0
    assert json.loads(meta['ved_bridge_sim.run_end']['message_counts_json'])[ACC] == 400


@pytest.mark.ros
@pytest.mark.slow
def test_sigkill_loses_at_most_the_open_chunk_and_recover_repairs(tmp_path, publishers):
    path = tmp_path / 'run.mcap'
    recorder = _recorder(path)
    try:
        publishers.wait_for_recorder()
        publishers.publish(1000)  # about 2 s
        killed_at = time.monotonic()
        recorder.send_signal(signal.SIGKILL)
    finally:
        recorder.communicate(timeout=20)
    assert check_file(path).kind == 'truncated'
    result = recover_file(path)
    assert check_file(result.output_path).ok
    values = [m.linear_acceleration.z for m in _decoded_stream(result.output_path)]
    # a gap-free prefix of what was sent ...
    assert values == [0.001 * i for i in range(len(values))]
    # ... that holds everything sent up to two chunk periods (0.2 s) and some slack before
    sent_before = sum(t < killed_at - 0.6 for t in publishers.sent_at)
    assert len(values) >= sent_before
    with open_recording(result.output_path) as recording:
        meta = recording.metadata()
    assert 'ved_bridge_sim.provenance' in meta and 'ved_bridge_sim.recovery' in meta


def test_unwritable_paths_stop_at_start_with_one_line(tmp_path):
    for output, reason in ((tmp_path / 'missing' / 'run.mcap', 'does not exist'),
                           (tmp_path, 'is a directory')):
        recorder = _recorder(output)
        out, _ = recorder.communicate(timeout=20)
        assert recorder.returncode == 1
        assert reason in out and 'Traceback' not in out
    recorder = _recorder(tmp_path / 'run.mcap', f'min_free_bytes:={2**62}')
    out, _ = recorder.communicate(timeout=20)
    assert recorder.returncode == 1 and 'MiB free' in out
    earlier = tmp_path / 'earlier.mcap'
    earlier.write_bytes(b'an earlier recording')
    recorder = _recorder(earlier)
    out, _ = recorder.communicate(timeout=20)
    assert recorder.returncode == 1 and 'exists' in out
    assert earlier.read_bytes() == b'an earlier recording'


@pytest.mark.ros
def test_disk_full_stops_cleanly_and_leaves_a_recoverable_file(tmp_path, publishers):
    path = tmp_path / 'run.mcap'
    limit = 120_000

    def small_disk():  # writes past the limit fail with EFBIG, as a full disk would
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    recorder = _recorder(path, preexec_fn=small_disk)
    try:
        publishers.wait_for_recorder()
        publishers.publish(1500, rate_hz=1000.0)
        out, _ = recorder.communicate(timeout=20)
    finally:
        if recorder.poll() is None:
            recorder.kill()
    assert recorder.returncode == 1
    assert 'File too large' in out and 'recover' in out and 'Traceback' not in out
    assert check_file(path).kind == 'truncated'  # never a corrupt file presented as good
    assert path.stat().st_size <= limit
    result = recover_file(path)
    values = [m.linear_acceleration.z for m in _decoded_stream(result.output_path)]
    assert len(values) > 100 and values == [0.001 * i for i in range(len(values))]


@pytest.mark.ros
@pytest.mark.slow
def test_all_topics_and_parameter_changes(tmp_path, publishers):
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from ved_bridge_sim.recording.report import make_report
    chatter = publishers.node.create_publisher(String, '/chatter', 10)
    suite_file, all_file = tmp_path / 'suite.mcap', tmp_path / 'all.mcap'
    recorders = [_recorder(suite_file),
                 _recorder(all_file, 'all_topics:=true', remap='mcap_recorder_all')]
    try:
        publishers.wait_for_recorder(count=2)
        deadline = time.monotonic() + 20.0
        while chatter.get_subscription_count() < 1:  # the all-topics recorder found /chatter
            assert time.monotonic() < deadline
            time.sleep(0.05)
        time.sleep(0.5)
        publishers.publish(50)
        for i in range(5):
            chatter.publish(String(data=f'hello {i}'))
            time.sleep(0.01)
        publishers.node.set_parameters([Parameter('answer_m', value=43.0)])
        time.sleep(0.5)
    finally:
        for recorder in recorders:
            recorder.send_signal(signal.SIGINT)
        outputs = [r.communicate(timeout=20)[0] for r in recorders]
    assert [r.returncode for r in recorders] == [0, 0], outputs
    with RosbagsReader(all_file) as bag:
        by_topic = {c.topic: c for c in bag.connections}
        texts = [TYPESTORE.deserialize_cdr(raw, c.msgtype).data
                 for c, _, raw in bag.messages(connections=[by_topic['/chatter']])]
    assert texts == [f'hello {i}' for i in range(5)]
    assert '/parameter_events' not in by_topic and ACC in by_topic
    result = make_report(suite_file, plots=False)
    assert any('/test_publisher answer_m = 43.0' in note for note in result.notes), result.notes


MCAP_RECORDER = Path(sys.executable).parent / 'mcap_recorder'


@pytest.mark.parametrize('param,expected', [
    ('chunk_size_bytes:=big', "'chunk_size_bytes' to 'big'"),
    ('run_config:={a: 1}', "parameter run_config: value '{a: 1}' is a YAML mapping"),
    ('queue_depth:=1000000000', 'queue_depth out of range. Min: 1, Max: 100000'),
    ('max_duration_s:=-1.0', 'max_duration_s out of range'),
    ('max_duration_s:=.nan', 'value: nan'),
    ('min_free_bytes:=-1', 'min_free_bytes out of range. Min: 0'),
    ("topics:=['']", "topics must be a list of topic names, none empty, got ['']"),
    ('chunk_duration_s:=0.0', 'chunk_duration_s out of range'),
    ('compression:=gzip', "compression must be one of ('', 'zstd', 'lz4'), got 'gzip'"),
    ('run_config_file:=/nonexistent/run.yaml', "run_config_file '/nonexistent/run.yaml': No "
     'such file or directory'),
])
def test_bad_parameters_stop_the_recorder_with_one_line_and_no_file(tmp_path, param, expected):
    path = tmp_path / 'run.mcap'
    done = subprocess.run([str(MCAP_RECORDER), '--ros-args', '-p', f'output_path:={path}',
                           '-p', param], env=dict(os.environ), capture_output=True, text=True,
                          timeout=30)
    assert done.returncode == 1, done.stdout + done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert 'cannot start' in line and expected in line
    assert list(tmp_path.iterdir()) == []       # nothing written, not even a header


def test_provenance_names_the_code_the_libraries_and_the_configuration(tmp_path):
    import hashlib
    from importlib import metadata

    import ved_bridge_sim
    config_file = tmp_path / 'scenario.yaml'
    config_file.write_text('bridge: paper_bridge_1\n')
    path = tmp_path / 'run.mcap'
    done = subprocess.run(
        [str(MCAP_RECORDER), '--ros-args', '-p', f'output_path:={path}',
         '-p', 'max_duration_s:=0.5', '-p', 'run_config:="{speed_kmh: 286.5}"',
         '-p', f'run_config_file:={config_file}'],
        env=dict(os.environ), capture_output=True, text=True, timeout=30)
    assert done.returncode == 0, done.stderr
    with open_recording(path) as recording:
        provenance = recording.metadata()[suite.PROVENANCE_RECORD]
    # run_config_sha256: SHA-256 of run_config, a NUL byte, then the file's text (UTF-8)
    assert provenance['run_config_sha256'] == hashlib.sha256(
        b'{speed_kmh: 286.5}\0bridge: paper_bridge_1\n').hexdigest()
    package = Path(ved_bridge_sim.__file__).parent
    digest = hashlib.sha256()
    for source in sorted(package.rglob('*.py')):
        digest.update(source.relative_to(package).as_posix().encode() + b'\0'
                      + source.read_bytes() + b'\0')
    assert provenance['package_sources_sha256'] == digest.hexdigest()
    head = subprocess.run(['git', '-C', str(package), 'rev-parse', 'HEAD'],
                          capture_output=True, text=True)
    assert provenance['git_commit'] == (head.stdout.strip() if head.returncode == 0 else '')
    for name in ('numpy', 'scipy', 'rclpy', 'mcap', 'mcap-ros2-support'):
        key = f'{name.replace("-", "_")}_version'
        assert provenance[key] == metadata.version(name) != ''
