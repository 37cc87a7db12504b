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

r"""
The ros2msg schema text is byte for byte what rosbag2 Jazzy writes.

The reference below is built the way rosbag2_cpp builds it
(``message_definitions/local_message_definition_source.cpp``, ``get_full_text``): the .msg
file found through the ament index, its dependencies matched by rosbag2's regular expression
over the raw text and kept in a sorted set (``std::set<std::string>``), then depth first for
each dependency not seen yet: ``"\n"``, 80 ``=``, ``"\n"``, ``MSG: <dep>``, ``"\n"`` and the
dependency's text with its own dependencies. It shares no code with
``ved_bridge_sim.recording.schemas``.
"""

import re
import sys

from ament_index_python.packages import get_package_share_directory
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores
from sensor_msgs.msg import MagneticField

from ved_bridge_sim.recording import suite
from ved_bridge_sim.recording.qos import QosProfile
from ved_bridge_sim.recording.schemas import message_definition, message_schema
from ved_bridge_sim.recording.writer import McapRecordingWriter

# rosbag2_cpp: MSG_FIELD_TYPE_REGEX and PRIMITIVE_TYPES
ROSBAG2_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
ROSBAG2_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
                      'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string'}
TYPES = sorted(set(suite.TOPIC_TYPES.values()) | {
    'rcl_interfaces/msg/ParameterEvent',       # three levels of nesting
    'sensor_msgs/msg/MagneticField',           # its .msg file has no final newline
    'sensor_msgs/msg/Imu', 'rosgraph_msgs/msg/Clock', 'geometry_msgs/msg/PoseStamped',
})


@pytest.fixture(autouse=True)
def _ament_index(monkeypatch):
    # the wheels install the ament index under the interpreter's prefix
    monkeypatch.setenv('AMENT_PREFIX_PATH', sys.prefix)


def rosbag2_full_text(root_type):
    """Return the ros2msg text rosbag2 Jazzy stores for ``root_type`` (``pkg/msg/Type``)."""
    seen = set()

    def load(type_name):
        parts = type_name.split('/')
        package, type_short = parts[0], parts[-1]
        path = f'{get_package_share_directory(package)}/msg/{type_short}.msg'
        with open(path, 'rb') as stream:      # std::ifstream: the bytes as they are
            text = stream.read().decode()
        dependencies = set()
        for match in ROSBAG2_FIELD_TYPE.finditer(text):
            field_type = match.group(1)
            if field_type in ROSBAG2_PRIMITIVES:
                continue
            dependencies.add(field_type if '/' in field_type else f'{package}/{field_type}')
        return text, sorted(dependencies)

    def append_recursive(type_name):
        text, dependencies = load(type_name)
        result = text
        for dep in dependencies:
            if dep not in seen:
                seen.add(dep)
                result += '\n' + '=' * 80 + '\n' + 'MSG: ' + dep + '\n'
                result += append_recursive(dep)
        return result

    return append_recursive(root_type).encode()


def _msg_lines(data):
    return [line for line in data.decode().splitlines() if line.startswith('MSG: ')]


@pytest.mark.parametrize('type_name', TYPES)
def test_schema_text_is_rosbag2s_byte_for_byte(type_name):
    assert message_definition(type_name).encode() == rosbag2_full_text(type_name)
    assert message_schema(type_name).data == rosbag2_full_text(type_name)


def test_dependencies_in_sorted_order_not_field_order():
    # Imu.msg declares header (std_msgs/Header), then orientation (Quaternion), then the
    # Vector3s: rosbag2 sorts them, and Header's builtin_interfaces/Time comes under it
    assert _msg_lines(message_schema('sensor_msgs/msg/Imu').data) == [
        'MSG: geometry_msgs/Quaternion', 'MSG: geometry_msgs/Vector3', 'MSG: std_msgs/Header',
        'MSG: builtin_interfaces/Time']
    # DiagnosticArray: DiagnosticStatus (same package, written without it) before Header
    assert _msg_lines(message_schema('diagnostic_msgs/msg/DiagnosticArray').data) == [
        'MSG: diagnostic_msgs/DiagnosticStatus', 'MSG: diagnostic_msgs/KeyValue',
        'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']


def test_text_without_final_newline_is_kept_as_it_is():
    data = message_schema('sensor_msgs/msg/MagneticField').data
    own = open(f'{get_package_share_directory("sensor_msgs")}/msg/MagneticField.msg',
               'rb').read()
    assert not own.endswith(b'\n')
    # rosbag2 adds exactly one "\n" before the delimiter: no blank line is inserted
    assert data.startswith(own + b'\n' + b'=' * 80 + b'\nMSG: geometry_msgs/Vector3\n')


def test_recorded_file_carries_the_text_and_decoders_read_it(tmp_path):
    path = tmp_path / 'field.mcap'
    writer = McapRecordingWriter(path, fsync=False)
    writer.start()
    schema = message_schema('sensor_msgs/msg/MagneticField')
    channel = writer.add_channel('/deck/magnetic_field', writer.add_schema(schema),
                                 [QosProfile(depth=10)], schema.type_hash)
    for i in range(5):
        msg = MagneticField()
        msg.header.stamp.sec = 10 + i
        msg.header.frame_id = 'deck'
        msg.magnetic_field.z = 1e-5 * i
        msg.magnetic_field_covariance[8] = 0.25
        writer.add_message(channel, 1_000_000_000 * (10 + i), serialize_message(msg),
                           1_000_000_000 * (10 + i))
    writer.finish()
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        stored = list(reader.get_summary().schemas.values())
        assert [s.data for s in stored] == [rosbag2_full_text('sensor_msgs/msg/MagneticField')]
        decoded = [(d.header.stamp.sec, d.header.frame_id, d.magnetic_field.z,
                    d.magnetic_field_covariance[8])
                   for _, _, _, d in reader.iter_decoded_messages()]
    assert decoded == [(10 + i, 'deck', 1e-5 * i, 0.25) for i in range(5)]
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with RosbagsReader(path) as bag:
        values = [typestore.deserialize_cdr(raw, c.msgtype).magnetic_field.z
                  for c, _, raw in bag.messages()]
    assert values == [1e-5 * i for i in range(5)]
