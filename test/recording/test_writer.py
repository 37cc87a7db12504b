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

"""The ROS-free MCAP writer, recover and the file checks, read back by rosbags and mcap_ros2."""

import io
import os
import shutil

from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores
from sensor_msgs.msg import Imu, JointState

from ved_bridge_sim.recording import qos as qos_mod
from ved_bridge_sim.recording.reading import check_file, open_recording, RecordingInputError
from ved_bridge_sim.recording.recover import recover_file, RecoverError
from ved_bridge_sim.recording.schemas import message_definition, message_schema
from ved_bridge_sim.recording.writer import McapRecordingWriter, RecordingError

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
N_MESSAGES = 300


def _imu(i):
    msg = Imu()
    msg.header.stamp.sec = i
    msg.header.stamp.nanosec = 7
    msg.header.frame_id = 'deck_midspan'
    msg.linear_acceleration.z = -0.01 * i
    msg.orientation_covariance[0] = -1.0
    return msg


def _write(path, n=N_MESSAGES, chunk_size_bytes=4096, **kwargs):
    writer = McapRecordingWriter(path, chunk_size_bytes=chunk_size_bytes, fsync=False,
                                 **kwargs)
    writer.start()
    imu_schema = message_schema('sensor_msgs/msg/Imu')
    js_schema = message_schema('sensor_msgs/msg/JointState')
    imu = writer.add_channel('/bridge/midspan/acceleration', writer.add_schema(imu_schema),
                             [qos_mod.QosProfile(depth=1000)], imu_schema.type_hash)
    latched = writer.add_channel(
        '/train/passage', writer.add_schema(js_schema),
        [qos_mod.QosProfile(depth=1, durability='transient_local')], js_schema.type_hash)
    writer.add_metadata('ved_bridge_sim.provenance', {'package_version': '0.1.0'})
    passage = JointState(name=['HSLM-A8/axle_1', 'HSLM-A8/axle_2'], position=[0.0, -3.0],
                         velocity=[79.58, 79.58], effort=[170e3, 170e3])
    writer.add_message(latched, 5, serialize_message(passage), 4)
    for i in range(n):
        writer.add_message(imu, 1_000_000_000 + i * 1000, serialize_message(_imu(i)),
                           1_000_000_000 + i * 1000 - 10, sequence=i)
    return writer


def test_write_then_read_with_rosbags_and_mcap_ros2(tmp_path):
    path = tmp_path / 'run.mcap'
    _write(path).finish()
    # mcap_ros2 (decodes with the schema text stored in the file)
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary.statistics.message_count == N_MESSAGES + 1
        assert summary.statistics.chunk_count == len(summary.chunk_indexes) > 3
        values = [(m.log_time, d.linear_acceleration.z, d.header.stamp.sec, m.sequence)
                  for _, _, m, d in reader.iter_decoded_messages(
                      topics=['/bridge/midspan/acceleration'])]
        assert values == [(1_000_000_000 + i * 1000, -0.01 * i, i, i) for i in range(N_MESSAGES)]
        schemas = {s.name: s for s in summary.schemas.values()}
        channels = {c.topic: c for c in summary.channels.values()}
        imu_meta = channels['/bridge/midspan/acceleration'].metadata
        assert imu_meta['topic_type_hash'].startswith('RIHS01_')
        assert channels['/bridge/midspan/acceleration'].message_encoding == 'cdr'
        assert schemas['sensor_msgs/msg/Imu'].encoding == 'ros2msg'
        assert b'MSG: std_msgs/Header' in schemas['sensor_msgs/msg/Imu'].data
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta['ved_bridge_sim.provenance'] == {'package_version': '0.1.0'}
    # rosbags (an independent reader of the ros2 MCAP profile)
    with RosbagsReader(path) as bag:
        assert bag.message_count == N_MESSAGES + 1
        by_topic = {c.topic: c for c in bag.connections}
        latched = by_topic['/train/passage']
        assert latched.msgtype == 'sensor_msgs/msg/JointState'
        offered = latched.ext.offered_qos_profiles
        assert offered[0].durability.name == 'TRANSIENT_LOCAL'
        assert offered[0].reliability.name == 'RELIABLE'
        decoded = [TYPESTORE.deserialize_cdr(raw, c.msgtype) for c, _, raw in bag.messages()]
    passage = [m for m in decoded if hasattr(m, 'effort')][0]
    assert list(passage.effort) == [170e3, 170e3]
    assert list(passage.name) == ['HSLM-A8/axle_1', 'HSLM-A8/axle_2']
    imus = [m.linear_acceleration.z for m in decoded if hasattr(m, 'linear_acceleration')]
    assert imus == [-0.01 * i for i in range(N_MESSAGES)]
    # every CRC (chunks, data section, summary) validates
    records = list(StreamReader(str(path), validate_crcs=True).records)
    assert sum(type(r).__name__ == 'Message' for r in records) == N_MESSAGES + 1


def test_schema_text_and_hash_match_the_installed_type_description():
    text = message_definition('diagnostic_msgs/msg/DiagnosticArray')
    sections = text.split('=' * 80 + '\n')
    assert [s.splitlines()[0] for s in sections[1:]] == [
        'MSG: diagnostic_msgs/DiagnosticStatus', 'MSG: diagnostic_msgs/KeyValue',
        'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']   # rosbag2's sorted order
    # the hash rclpy reports for a live publisher of the type
    assert message_schema('sensor_msgs/msg/Imu').type_hash == (
        'RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b')


def test_qos_yaml_round_trip_and_rosbag2_v8_integers():
    profile = qos_mod.QosProfile(depth=1, durability='transient_local')
    text = qos_mod.dump_profiles([profile])
    assert 'durability: transient_local' in text and 'history: keep_last' in text
    assert qos_mod.load_profiles(text) == [profile]
    old = qos_mod.load_profiles('- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n'
                                '  liveliness: 1\n')
    assert old[0].reliability == 'reliable' and old[0].latched
    assert qos_mod.replay_profile(old).latched
    mixed = [qos_mod.QosProfile(durability='volatile'), profile]
    assert not qos_mod.replay_profile(mixed).latched


def test_truncated_file_is_rejected_then_recovered(tmp_path):
    path = tmp_path / 'run.mcap'
    _write(path).finish()
    size = path.stat().st_size
    cut = tmp_path / 'cut.mcap'
    shutil.copy(path, cut)
    os.truncate(cut, size // 2)
    check = check_file(cut)
    assert check.kind == 'truncated' and 'ved-bridge recover' in check.message
    with pytest.raises(RecordingInputError, match='truncated'):
        open_recording(cut)
    result = recover_file(cut)
    assert result.output_path == tmp_path / 'cut.recovered.mcap'
    assert check_file(result.output_path).ok
    with RosbagsReader(result.output_path) as bag:
        values = [TYPESTORE.deserialize_cdr(raw, c.msgtype) for c, _, raw in bag.messages()
                  if c.topic == '/bridge/midspan/acceleration']
    # whole chunks only: a prefix of what was written, most of the first half
    assert 0 < len(values) == result.channel_counts['/bridge/midspan/acceleration']
    assert [v.linear_acceleration.z for v in values] == [-0.01 * i for i in range(len(values))]
    assert len(values) > N_MESSAGES // 2 - 40


def test_file_without_summary_is_recovered(tmp_path):
    path = tmp_path / 'nosummary.mcap'
    with open(path, 'wb') as stream:
        writer = _write(stream)
        writer.close_chunk()
        # a Data End and a Footer with summary_start 0: finished but never indexed
        stream.write(bytes([0x0F]) + (4).to_bytes(8, 'little') + bytes(4))
        stream.write(bytes([0x02]) + (20).to_bytes(8, 'little') + bytes(20) + b'\x89MCAP0\r\n')
    assert check_file(path).kind == 'no_summary'
    result = recover_file(path)
    assert result.messages == N_MESSAGES + 1
    with open(result.output_path, 'rb') as stream:
        stats = make_reader(stream).get_summary().statistics
    assert stats.message_count == N_MESSAGES + 1


def _chunk_frames(path):
    """(offset, length) of every top-level Chunk record of a finished file."""
    data = path.read_bytes()
    frames, offset = [], 8
    while offset + 9 <= len(data):
        opcode, length = data[offset], int.from_bytes(data[offset + 1:offset + 9], 'little')
        if opcode == 0x06:
            frames.append((offset, length))
        if opcode == 0x0F:
            break
        offset += 9 + length
    return frames


def test_a_damaged_chunk_in_the_middle_is_skipped_and_the_rest_recovered(tmp_path):
    path = tmp_path / 'run.mcap'
    _write(path).finish()
    frames = _chunk_frames(path)
    assert len(frames) >= 4
    data = bytearray(path.read_bytes())
    offset, length = frames[1]
    for i in range(offset + length - 40, offset + length - 8):      # inside its compressed data
        data[i] ^= 0xA5
    damaged = tmp_path / 'damaged.mcap'
    damaged.write_bytes(bytes(data))
    result = recover_file(damaged)
    assert len(result.damaged) == 1 and f'at byte {offset}' in result.damaged[0]
    assert result.stop_reason == 'end of the data section'
    with RosbagsReader(result.output_path) as bag:
        values = [TYPESTORE.deserialize_cdr(raw, c.msgtype).linear_acceleration.z
                  for c, _, raw in bag.messages() if c.topic == '/bridge/midspan/acceleration']
    # every chunk but the damaged one: a gap in the sequence, and messages after it
    expected = [-0.01 * i for i in range(N_MESSAGES)]
    assert 0 < len(values) < N_MESSAGES and values[-1] == expected[-1]
    assert set(values) < set(expected)
    with open(result.output_path, 'rb') as stream:
        info = {m.name: m.metadata for m in make_reader(stream).iter_metadata()}
    assert info['ved_bridge_sim.recovery']['damaged_records_skipped'] == '1'


class _FullDisk(io.BytesIO):
    """A stream that fails like a full disk after ``limit`` bytes."""

    def __init__(self, limit):
        super().__init__()
        self.limit = limit

    def write(self, data):
        if self.tell() + len(data) > self.limit:
            raise OSError(28, 'No space left on device')
        return super().write(data)


def test_disk_full_stops_with_a_clear_error_and_a_recoverable_file(tmp_path):
    stream = _FullDisk(30_000)
    with pytest.raises(RecordingError, match='No space left on device.*recover'):
        _write(stream, n=2000)
    data = stream.getvalue()
    path = tmp_path / 'full.mcap'
    path.write_bytes(data)
    assert check_file(path).kind == 'truncated'  # never presented as a good file
    result = recover_file(path)
    assert result.messages > 10
    assert check_file(result.output_path).ok


@pytest.mark.parametrize('content,kind', [
    (b'', 'empty'),
    (b'PK\x03\x04 this is a zip, not mcap', 'not_mcap'),
    (b'\x89MCAP0\r\n\x01', 'truncated'),
])
def test_bad_inputs_are_named(tmp_path, content, kind):
    path = tmp_path / 'bad.mcap'
    path.write_bytes(content)
    check = check_file(path)
    assert check.kind == kind
    with pytest.raises(RecordingInputError):
        open_recording(path)
    if kind in ('empty', 'not_mcap'):
        with pytest.raises(RecoverError):
            recover_file(path)
    assert check_file(tmp_path / 'missing.mcap').kind == 'missing'


def test_message_indexes_point_at_their_messages(tmp_path):
    """What rosbag2's C++ reader uses for log-time order: chunk and message indexes."""
    from io import BytesIO

    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, Message, MessageIndex
    import zstandard

    path = tmp_path / 'run.mcap'
    _write(path, compression='zstd').finish()
    data = path.read_bytes()
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    seen = 0
    for index in summary.chunk_indexes:
        record = data[index.chunk_start_offset:index.chunk_start_offset + index.chunk_length]
        assert record[0] == 0x06
        chunk = Chunk.read(ReadDataStream(BytesIO(record[9:])))
        records = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size)
        assert index.message_index_length == sum(
            9 + int.from_bytes(data[o + 1:o + 9], 'little')
            for o in index.message_index_offsets.values())
        for channel_id, offset in index.message_index_offsets.items():
            assert data[offset] == 0x07
            message_index = MessageIndex.read(ReadDataStream(BytesIO(data[offset + 9:])))
            assert message_index.channel_id == channel_id
            for log_time, position in message_index.records:
                assert records[position] == 0x05
                length = int.from_bytes(records[position + 1:position + 9], 'little')
                message = Message.read(ReadDataStream(BytesIO(
                    records[position + 9:position + 9 + length])), length)
                assert (message.channel_id, message.log_time) == (channel_id, log_time)
                assert index.message_start_time <= log_time <= index.message_end_time
                seen += 1
    assert seen == N_MESSAGES + 1


def test_writer_as_a_context_manager_finishes_the_file(tmp_path):
    path = tmp_path / 'with.mcap'
    schema = message_schema('sensor_msgs/msg/Imu')
    with McapRecordingWriter(path, fsync=False) as writer:
        channel = writer.add_channel('/bridge/midspan/acceleration', writer.add_schema(schema),
                                     [qos_mod.QosProfile(depth=1000)], schema.type_hash)
        for i in range(5):
            writer.add_message(channel, 1_000 + i, serialize_message(_imu(i)), 1_000 + i)
    assert not writer.is_open
    with open_recording(path) as recording:
        assert recording.message_counts() == {'/bridge/midspan/acceleration': 5}
    # mcap_ros2, a reader we did not write, decodes the five values
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        values = [d.linear_acceleration.z for _, _, _, d in reader.iter_decoded_messages()]
    assert values == [-0.01 * i for i in range(5)]


def test_writer_context_manager_aborts_on_error_leaving_a_recoverable_file(tmp_path):
    path = tmp_path / 'broken.mcap'
    with pytest.raises(KeyError):
        with _write(path, n=N_MESSAGES) as writer:
            writer.close_chunk()
            raise KeyError('the caller failed')
    assert not writer.is_open
    assert check_file(path).kind == 'truncated'  # no footer: never a good-looking file
    assert recover_file(path).messages == N_MESSAGES + 1


def test_one_error_root_for_recording(tmp_path):
    from ved_bridge_sim.recording import errors
    for error in (errors.RecordingWriteError, RecordingInputError, RecoverError,
                  errors.ReportWriteError, errors.SchemaError, errors.RecorderStartError):
        assert issubclass(error, RecordingError), error
    path = tmp_path / 'bad.mcap'
    path.write_bytes(b'not mcap')
    for call in (open_recording, recover_file):
        with pytest.raises(RecordingError):
            call(path)
    with pytest.raises(RecordingError):
        message_schema('no_such_msgs/msg/Nothing')
