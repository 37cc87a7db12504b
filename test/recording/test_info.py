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
``ved-bridge info``.

The figures of files written here with known counts, times, rates and QoS, the counts
cross-checked with ``mcap``'s own reader; damaged, truncated and unindexed files say so.
"""

import json

from mcap.reader import make_reader
from mcap.writer import IndexType, Writer as McapWriter
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

from ved_bridge_sim import cli
from ved_bridge_sim.recording.info import recording_info
from ved_bridge_sim.recording.qos import QosProfile
from ved_bridge_sim.recording.schemas import message_schema
from ved_bridge_sim.recording.writer import McapRecordingWriter

T0_NS = 1_765_000_000 * 10**9          # 2025-12-06 05:46:40 UTC
RATE_HZ = 100.0
N_IMU = 201                             # 2 s at 100 Hz, both ends included
STREAM_QOS = QosProfile(depth=1000)
LATCHED_QOS = QosProfile(depth=1, durability='transient_local')
BEST_EFFORT_QOS = QosProfile(depth=5, reliability='best_effort',
                             deadline_ns=250_000_000)   # 0.25 s deadline
PROVENANCE = {'package_version': '0.1.0', 'host': 'deck-pc'}


def _write(path, compression='zstd', chunk_size_bytes=8192):
    writer = McapRecordingWriter(path, fsync=False, compression=compression,
                                 chunk_size_bytes=chunk_size_bytes)
    writer.start()
    ids = {}
    for topic, type_name, offers in (
            ('/bridge/midspan/acceleration', 'sensor_msgs/msg/Imu', [STREAM_QOS]),
            ('/train/passage', 'sensor_msgs/msg/JointState', [LATCHED_QOS, BEST_EFFORT_QOS]),
            ('/chatter', 'std_msgs/msg/String', [BEST_EFFORT_QOS]),
            ('/silent', 'std_msgs/msg/String', [])):
        schema = message_schema(type_name)
        ids[topic] = writer.add_channel(topic, writer.add_schema(schema), offers,
                                        schema.type_hash)
    writer.add_metadata('ved_bridge_sim.provenance', PROVENANCE)
    writer.add_metadata('ved_bridge_sim.run_end', {'reason': 'SIGINT'})
    for i in range(N_IMU):
        msg = Imu()
        msg.linear_acceleration.z = 0.01 * i
        stamp = T0_NS + i * 10_000_000
        writer.add_message(ids['/bridge/midspan/acceleration'], stamp, serialize_message(msg),
                           stamp)
    for k in range(3):   # 3 passages, 4 s apart
        writer.add_message(ids['/train/passage'], T0_NS + k * 4 * 10**9,
                           serialize_message(JointState(name=['HSLM-A8/axle_1'])), T0_NS)
    writer.add_message(ids['/chatter'], T0_NS + 5 * 10**8, serialize_message(String(data='x')),
                       T0_NS)
    writer.finish()
    return path


def _counts_by_mcap(path):
    counts = {}
    with open(path, 'rb') as stream:
        for _, channel, _ in make_reader(stream).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def test_figures_are_what_was_written(tmp_path):
    path = _write(tmp_path / 'run.mcap')
    info = recording_info(path)
    topics = {t.topic: t for t in info.topics}
    # counts: what was written, and what mcap's reader counts
    assert {t: topics[t].message_count for t in topics} == {
        '/bridge/midspan/acceleration': N_IMU, '/train/passage': 3, '/chatter': 1, '/silent': 0}
    assert dict(_counts_by_mcap(path).items()) == {
        t: topics[t].message_count for t in topics if topics[t].message_count}
    assert info.message_count == N_IMU + 3 + 1
    # times: first and last log time, 8 s from the first passage to the third
    assert info.start_ns == T0_NS and info.end_ns == T0_NS + 8 * 10**9
    assert info.duration_s == 8.0
    # rates: (count - 1) / span: 200 intervals of 10 ms, 2 intervals of 4 s
    assert topics['/bridge/midspan/acceleration'].rate_hz == pytest.approx(RATE_HZ, rel=1e-12)
    assert topics['/train/passage'].rate_hz == pytest.approx(0.25, rel=1e-12)
    assert topics['/chatter'].rate_hz is None and topics['/silent'].rate_hz is None
    # types and offered QoS as written (two publishers on /train/passage)
    assert topics['/train/passage'].type_name == 'sensor_msgs/msg/JointState'
    assert topics['/bridge/midspan/acceleration'].offered_qos == (STREAM_QOS,)
    assert topics['/train/passage'].offered_qos == (LATCHED_QOS, BEST_EFFORT_QOS)
    assert topics['/silent'].offered_qos == ()
    assert topics['/chatter'].type_hash == message_schema('std_msgs/msg/String').type_hash
    # file, compression, index, CRCs, metadata
    assert info.size_bytes == path.stat().st_size
    assert info.compression == ('zstd',) and info.chunk_count > 1
    assert info.compressed_bytes < info.uncompressed_bytes
    assert info.indexed and info.integrity.ok and info.integrity.chunks == info.chunk_count
    assert info.metadata == (('ved_bridge_sim.provenance', PROVENANCE),
                             ('ved_bridge_sim.run_end', {'reason': 'SIGINT'}))


def test_table_and_json_from_the_command(tmp_path, capsys):
    path = _write(tmp_path / 'run.mcap', compression='')
    assert cli.main(['info', str(path)]) == 0
    table = capsys.readouterr().out
    assert 'Start:        2025-12-06 05:46:40.000000000 UTC (1765000000.000000000 s)' in table
    assert 'Duration:     8.000000000 s' in table
    assert 'Compression:  none' in table and 'Indexed:      yes' in table
    assert 'CRCs:         ok' in table
    rows = {line.split()[0]: line.split() for line in table.splitlines()
            if line.startswith('  /')}
    assert rows['/bridge/midspan/acceleration'][2:] == [
        str(N_IMU), '100.000', 'reliable', 'volatile', 'keep_last(1000)']
    assert rows['/train/passage'][2:] == ['3', '0.250', 'reliable', 'transient_local',
                                          'keep_last(1)']
    # the second publisher's profile on its own line under it
    assert '  best_effort volatile keep_last(5) deadline 0.25 s' in table
    assert '    host: deck-pc' in table
    assert cli.main(['info', '--json', str(path)]) == 0
    data = json.loads(capsys.readouterr().out)
    by_topic = {t['topic']: t for t in data['topics']}
    assert by_topic['/train/passage']['offered_qos_profiles'][0]['durability'] == (
        'transient_local')
    assert by_topic['/bridge/midspan/acceleration']['rate_hz'] == pytest.approx(RATE_HZ)
    assert data['message_count'] == N_IMU + 4 and data['indexed'] is True
    assert data['integrity']['damaged'] is False


def test_a_damaged_chunk_is_reported_with_what_it_held(tmp_path, capsys):
    path = _write(tmp_path / 'run.mcap', compression='')
    with open(path, 'rb') as stream:
        index = make_reader(stream).get_summary().chunk_indexes[1]
    data = bytearray(path.read_bytes())
    data[index.chunk_start_offset + index.chunk_length - 40] ^= 0xFF   # inside its records
    path.write_bytes(bytes(data))
    assert cli.main(['info', str(path)]) == 3
    out, err = capsys.readouterr()
    assert 'CRCs:         ' in out and 'DAMAGED: 1 of' in out and 'DAMAGED: 1 of' in err
    info = recording_info(path)
    acceleration = {t.topic: t for t in info.topics}['/bridge/midspan/acceleration']
    assert acceleration.message_count == N_IMU                  # Statistics
    assert 0 < acceleration.readable_count < N_IMU              # the intact chunks
    assert acceleration.rate_hz is None                         # not one lowered by the gap
    assert '(damaged chunks)' in out
    assert info.integrity.messages_dropped == N_IMU + 4 - sum(
        t.readable_count for t in info.topics)


def test_a_truncated_file_says_so_and_what_to_do(tmp_path, capsys):
    path = _write(tmp_path / 'run.mcap')
    path.write_bytes(path.read_bytes()[:path.stat().st_size // 2])
    assert cli.main(['info', str(path)]) == 1
    err = capsys.readouterr().err
    assert 'truncated MCAP' in err and f'ved-bridge recover {path}' in err


def test_a_file_without_indexes_says_it_is_not_indexed(tmp_path, capsys):
    path = tmp_path / 'plain.mcap'
    schema = message_schema('std_msgs/msg/String')
    with open(path, 'wb') as stream:
        writer = McapWriter(stream, index_types=IndexType.NONE)
        writer.start(profile='ros2', library='mcap test')
        schema_id = writer.register_schema(schema.name, schema.encoding, schema.data)
        channel_id = writer.register_channel('/chatter', 'cdr', schema_id)
        for i in range(10):
            writer.add_message(channel_id, T0_NS + i * 10**8,
                               serialize_message(String(data=str(i))), T0_NS)
        writer.finish()
    info = recording_info(path)
    assert not info.indexed and 'no chunk index' in info.index_note
    assert info.topics[0].message_count == 10 and info.topics[0].readable_count == 10
    assert info.topics[0].rate_hz == pytest.approx(10.0, rel=1e-12)
    assert cli.main(['info', str(path)]) == 0
    assert 'Indexed:      NO: no chunk index' in capsys.readouterr().out
