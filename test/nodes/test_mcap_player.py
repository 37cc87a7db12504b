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

"""The player: recorded bytes republished with their timing, rate, /clock and latched QoS."""

import contextlib
import threading
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from ved_bridge_sim.nodes.mcap_player import McapPlayer
from ved_bridge_sim.recording.qos import QosProfile
from ved_bridge_sim.recording.schemas import message_schema
from ved_bridge_sim.recording.writer import McapRecordingWriter

pytestmark = pytest.mark.ros

N_SAMPLES = 100
PERIOD_NS = 20_000_000  # 50 Hz recorded: 2 s of recorded time
START_NS = 1_000_000_000_000


def _record(path):
    writer = McapRecordingWriter(path, fsync=False)
    writer.start()
    imu_schema = message_schema('sensor_msgs/msg/Imu')
    js_schema = message_schema('sensor_msgs/msg/JointState')
    stream = writer.add_channel('/bridge/midspan/acceleration', writer.add_schema(imu_schema),
                                [QosProfile(history='unknown', depth=0)], imu_schema.type_hash)
    latched = writer.add_channel(
        '/train/passage', writer.add_schema(js_schema),
        [QosProfile(history='unknown', depth=0, durability='transient_local')],
        js_schema.type_hash)
    writer.add_message(latched, START_NS, serialize_message(
        JointState(name=['HSLM-A8/axle_1'], velocity=[79.6], effort=[170e3])), START_NS)
    for i in range(N_SAMPLES):
        msg = Imu()
        msg.linear_acceleration.z = 0.5 * i
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(START_NS + i * PERIOD_NS,
                                                                1_000_000_000)
        writer.add_message(stream, START_NS + i * PERIOD_NS, serialize_message(msg),
                           START_NS + i * PERIOD_NS)
    writer.finish()


@pytest.fixture
def recording(tmp_path):
    """Write a recorded file: one latched passage, then N_SAMPLES accelerations at 50 Hz."""
    path = tmp_path / 'run.mcap'
    _record(path)
    return path


@contextlib.contextmanager
def spinning(context, node):
    """Yield an executor with ``node``, spun in a thread while the block runs."""
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.02)

    spinner = threading.Thread(target=spin)
    spinner.start()
    try:
        yield executor
    finally:
        stop.set()
        spinner.join()


def test_replay_timing_rate_clock_and_latched_qos(recording, context):
    player = McapPlayer(context=context, parameter_overrides=[
        Parameter('file', value=str(recording)), Parameter('rate', value=4.0),
        Parameter('clock', value=True), Parameter('wait_for_subscribers_s', value=5.0)])
    listener = Node('listener', context=context)
    received, arrival, clocks = [], [], []
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

    def on_imu(msg):
        received.append(msg.linear_acceleration.z)
        arrival.append(time.monotonic())

    listener.create_subscription(Imu, '/bridge/midspan/acceleration', on_imu, reliable)
    listener.create_subscription(Clock, '/clock', lambda m: clocks.append(
        m.clock.sec * 1_000_000_000 + m.clock.nanosec),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    with spinning(context, listener) as executor:
        wall_start = time.monotonic()
        published = player.play()
        wall = time.monotonic() - wall_start
        deadline = time.monotonic() + 5.0
        while len(received) < N_SAMPLES and time.monotonic() < deadline:
            time.sleep(0.02)
        # a subscriber that joins after the playback still gets the latched passage
        passages = []
        late = Node('late_listener', context=context)
        late.create_subscription(JointState, '/train/passage',
                                 lambda m: passages.append(list(m.name)),
                                 QoSProfile(depth=1,
                                            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        executor.add_node(late)
        deadline = time.monotonic() + 5.0
        while not passages and time.monotonic() < deadline:
            time.sleep(0.02)
    assert published == N_SAMPLES + 1
    assert received == [0.5 * i for i in range(N_SAMPLES)]
    # 1.98 s of recorded time at 4x: about 0.5 s of wall time
    recorded_s = (N_SAMPLES - 1) * PERIOD_NS / 1e9
    assert 0.9 * recorded_s / 4.0 < wall < recorded_s / 4.0 + 1.0
    # the recorded 20 ms spacing at 4x: 5 ms between sends (median: robust to a busy CPU)
    spacing = sorted(b - a for a, b in zip(arrival, arrival[1:]))[len(arrival) // 2]
    assert abs(spacing - PERIOD_NS / 1e9 / 4.0) < 0.5 * PERIOD_NS / 1e9 / 4.0
    assert passages == [['HSLM-A8/axle_1']]
    # /clock follows the recorded time, monotonic, at least 100 Hz of recorded time
    assert clocks and clocks == sorted(clocks)
    assert clocks[0] >= START_NS and clocks[-1] <= START_NS + recorded_s * 1e9
    assert len(clocks) >= 0.8 * recorded_s * 100
    late.destroy_node()
    listener.destroy_node()
    player.destroy_node()


def test_player_refuses_a_truncated_file(recording, context):
    data = recording.read_bytes()
    recording.write_bytes(data[:len(data) // 2])
    try:
        McapPlayer(context=context, parameter_overrides=[Parameter('file', value=str(recording))])
    except Exception as err:  # RecordingInputError with the advice to recover
        assert 'truncated' in str(err) and 'recover' in str(err)
    else:
        raise AssertionError('a truncated file was played')


def test_replay_window_with_the_latched_state_before_it(recording, context):
    # 1.0 s in, 0.5 s long: samples 50..74; the passage (recorded at the start) comes first
    player = McapPlayer(context=context, parameter_overrides=[
        Parameter('file', value=str(recording)), Parameter('rate', value=4.0),
        Parameter('start_offset_s', value=1.0), Parameter('duration_s', value=0.5),
        Parameter('wait_for_subscribers_s', value=5.0)])
    listener = Node('listener', context=context)
    received, passages = [], []
    listener.create_subscription(
        Imu, '/bridge/midspan/acceleration', lambda m: received.append(
            round(m.linear_acceleration.z / 0.5)),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    listener.create_subscription(
        JointState, '/train/passage', lambda m: passages.append(list(m.name)),
        QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    with spinning(context, listener):
        published = player.play()
        deadline = time.monotonic() + 5.0
        while (len(received) < 25 or not passages) and time.monotonic() < deadline:
            time.sleep(0.02)
    assert published == 25 + 1
    assert received == list(range(50, 75))
    assert passages == [['HSLM-A8/axle_1']]
    listener.destroy_node()
    player.destroy_node()
    with pytest.raises(ValueError, match='start_offset_s'):
        McapPlayer(context=context, parameter_overrides=[
            Parameter('file', value=str(recording)), Parameter('start_offset_s', value=-1.0)])


def test_clock_only_at_its_frequency(recording, context):
    """/clock at 100 Hz of recorded time and nothing else: no extra tick per message."""
    player = McapPlayer(context=context, parameter_overrides=[
        Parameter('file', value=str(recording)), Parameter('rate', value=50.0),
        Parameter('clock', value=True)])
    ticks = []
    publish = player._clock_publisher.publish
    player._clock_publisher.publish = lambda msg: (
        ticks.append(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec), publish(msg))
    assert player.play() == N_SAMPLES + 1
    player.destroy_node()
    # the first message at START_NS, the last at START_NS + 1.98 s: ticks every 10 ms from
    # the first message up to the last one, 0 .. 1.97 s (198 ticks)
    assert ticks == [START_NS + k * 10_000_000 for k in range(198)]


def test_a_file_without_qos_replays_the_suite_topics_with_their_documented_qos(
        tmp_path, context):
    """A file written by mcap_ros2 (no offered_qos_profiles): /train/passage stays latched."""
    from mcap_ros2.writer import Writer

    from ved_bridge_sim.recording.schemas import message_definition
    path = tmp_path / 'foreign.mcap'
    with open(path, 'wb') as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef('sensor_msgs/msg/JointState',
                                        message_definition('sensor_msgs/msg/JointState'))
        writer.write_message('/train/passage', schema, {
            'header': {'stamp': {'sec': 1000, 'nanosec': 0}, 'frame_id': 'x'},
            'name': ['HSLM-A8/axle_1'], 'position': [0.0], 'velocity': [79.6],
            'effort': [170e3]}, log_time=START_NS, publish_time=START_NS)
        writer.finish()
    player = McapPlayer(context=context, parameter_overrides=[
        Parameter('file', value=str(path))])
    (info,) = player.get_publishers_info_by_topic('/train/passage')
    assert info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert player.defaulted_qos == ['/train/passage']
    player.destroy_node()


@pytest.mark.parametrize('name,value', [('rate', float('inf')), ('rate', float('nan')),
                                        ('clock_frequency_hz', float('inf')),
                                        ('duration_s', float('nan'))])
def test_player_refuses_non_finite_values(recording, context, name, value):
    with pytest.raises(ValueError, match=f'{name} must be finite'):
        McapPlayer(context=context, parameter_overrides=[
            Parameter('file', value=str(recording)), Parameter(name, value=value)])


def test_player_refuses_a_file_with_nothing_to_replay(tmp_path, context):
    """Only /parameter_events (not replayed by default): refused, not 0 messages silently."""
    path = tmp_path / 'events.mcap'
    writer = McapRecordingWriter(path, fsync=False)
    writer.start()
    schema = message_schema('rcl_interfaces/msg/ParameterEvent')
    writer.add_channel('/parameter_events', writer.add_schema(schema), [], schema.type_hash)
    writer.finish()
    with pytest.raises(ValueError, match='nothing to replay from'):
        McapPlayer(context=context, parameter_overrides=[Parameter('file', value=str(path))])
