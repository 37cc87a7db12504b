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

"""Damaged files are never read as good: report, play and recover on a damaged chunk."""

import errno
import json
import os
from pathlib import Path
import subprocess
import sys

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import make_reader, NonSeekingReader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk, CRCValidationError
import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
from test_report import write_suite_file  # pytest puts test/recording/ on sys.path

from ved_bridge_sim import cli
from ved_bridge_sim.recording.reading import open_recording
from ved_bridge_sim.recording.report import make_report

BIN = Path(sys.executable).parent


def _chunks(path):
    """(offset, record length) of every Chunk, walking the data section's record frames."""
    data = path.read_bytes()
    offset, out = 8, []
    while data[offset] != 0x0F:  # Data End
        length = int.from_bytes(data[offset + 1:offset + 9], 'little')
        if data[offset] == 0x06:
            out.append((offset, length))
        offset += 9 + length
    return out


def _messages_in_chunk(path, offset):
    """Messages of the chunk at ``offset``, read with mcap's own chunk reader."""
    with open(path, 'rb') as stream:
        stream.seek(offset + 9)
        chunk = Chunk.read(ReadDataStream(stream))
    return sum(isinstance(r, Message) for r in breakup_chunk(chunk, validate_crc=True))


def _damage(tmp_path, kind, which=1):
    """
    Copy a good suite file with chunk ``which`` damaged.

    A flipped data byte, or its length field.
    """
    good = tmp_path / 'good.mcap'
    if not good.exists():
        write_suite_file(good)
    offset, length = _chunks(good)[which]
    data = bytearray(good.read_bytes())
    if kind == 'flip':
        data[offset + 9 + length - 100] ^= 0x40     # inside the chunk's (uncompressed) records
    else:
        data[offset + 3] ^= 0x01                    # the chunk's length field, +64 KiB
    path = tmp_path / f'{kind}.mcap'
    path.write_bytes(bytes(data))
    return good, path, _messages_in_chunk(good, offset)


@pytest.mark.parametrize('kind', ['flip', 'length'])
def test_mcap_itself_rejects_the_damaged_files(tmp_path, kind):
    """The damage is real: mcap's reader of the records with CRC validation fails on both."""
    _, path, _ = _damage(tmp_path, kind)
    with open(path, 'rb') as stream, pytest.raises((McapError, CRCValidationError)):
        for _ in NonSeekingReader(stream, validate_crcs=True).iter_messages():
            pass


@pytest.mark.parametrize('kind', ['flip', 'length'])
def test_report_of_a_damaged_file_says_so(tmp_path, capsys, kind):
    good, path, in_chunk = _damage(tmp_path, kind)
    # a flipped byte fails the chunk's CRC: its messages are dropped; a damaged length field
    # alone leaves data that passes its CRC: read, and the file still reported as damaged
    dropped = in_chunk if kind == 'flip' else 0
    with open(good, 'rb') as stream:
        total = make_reader(stream).get_summary().statistics.message_count
    code = cli.main(['report', str(path), '--no-plots'])
    captured = capsys.readouterr()
    assert code == 3                                  # written, but from a damaged file
    (line,) = captured.err.strip().splitlines()
    assert 'DAMAGED' in line and f'{dropped} messages' in line and 'recover' in line
    folder = tmp_path / f'{path.stem}_report'
    assert 'DAMAGED FILE' in (folder / 'summary.md').read_text()
    report = json.loads((folder / 'summary.json').read_text())
    assert report['integrity']['damaged'] is True
    assert report['integrity']['messages_dropped'] == dropped
    # the rest is read, nothing of the damaged chunk: every value is a plausible one
    with open_recording(path) as recording:
        assert recording.integrity.messages_dropped == dropped
        read = sum(1 for _ in recording.reader.iter_messages())
    assert read == total - dropped
    assert all(abs(r['peak_acceleration_m_per_s2'] or 0.0) < 10.0
               for r in report['passages'])
    if kind == 'flip':  # no passage with a dropped chunk in it is judged from the streams
        assert [r['stream_verdict'] for r in report['passages']] == ['incomplete'] * 2
        assert all('damaged chunk' in r['stream_incomplete_reason'] for r in report['passages'])
    else:  # as from the intact file: one sample lost in the first passage, one axle event
        # in the second (streams that cover the window are no evidence the train crossed)
        assert [r['stream_verdict'] for r in report['passages']] == ['incomplete'] * 2
        assert [r['stream_incomplete_reason'] for r in report['passages']][1] == (
            '3 of 4 axles recorded')


def test_report_of_an_intact_file_has_no_damage(tmp_path):
    path = tmp_path / 'good.mcap'
    write_suite_file(path)
    result = make_report(path, plots=False)
    assert result.integrity.ok and not any('DAMAGED' in n for n in result.notes)
    assert json.loads((result.folder / 'summary.json').read_text())['integrity']['damaged'] \
        is False


def _run(*argv):
    done = subprocess.run([str(a) for a in argv], env=dict(os.environ), capture_output=True,
                          text=True, timeout=60)
    assert 'Traceback' not in done.stdout + done.stderr
    return done


def _rosbags_count(path):
    with RosbagsReader(path) as bag:
        return sum(1 for _ in bag.messages())


@pytest.fixture
def many_chunks(tmp_path):
    """Write a suite file of many small chunks (16 KiB), its chunks and its message count."""
    path = tmp_path / 'run.mcap'
    write_suite_file(path, chunk_size_bytes=16 * 1024)
    with open(path, 'rb') as stream:
        total = make_reader(stream).get_summary().statistics.message_count
    chunks = _chunks(path)
    assert len(chunks) > 20
    return path, chunks, total


@pytest.mark.processes
def test_recover_finds_a_damaged_length_field_and_keeps_every_message(tmp_path, many_chunks):
    path, chunks, total = many_chunks
    offset, _ = chunks[5]
    data = bytearray(path.read_bytes())
    data[offset + 3] ^= 0x01                 # its length field 64 KiB too long: data intact
    damaged = tmp_path / 'length.mcap'
    damaged.write_bytes(bytes(data))
    done = _run(BIN / 'ved-bridge', 'recover', damaged)   # without --force
    assert done.returncode == 0, done.stderr
    assert 'nothing to recover' not in done.stdout
    assert f'recovered {total} messages of the {total}' in done.stdout
    assert _rosbags_count(tmp_path / 'length.recovered.mcap') == total


@pytest.mark.processes
def test_recover_resynchronises_after_a_chunk_whose_frame_and_data_are_damaged(
        tmp_path, many_chunks):
    path, chunks, total = many_chunks
    offset, length = chunks[5]
    data = bytearray(path.read_bytes())
    data[offset + 9 + length - 50] ^= 0x40   # its data: the CRC fails
    data[offset + 3] ^= 0x01                 # and its length field: 64 KiB too long
    damaged = tmp_path / 'both.mcap'
    damaged.write_bytes(bytes(data))
    lost = _messages_in_chunk(path, offset)
    done = _run(BIN / 'ved-bridge', 'recover', damaged, '--force')
    assert done.returncode == 0, done.stderr
    assert f'recovered {total - lost} messages of the {total}' in done.stdout
    assert f'{lost} messages lost' in done.stdout
    # every other chunk kept, read back by rosbags
    assert _rosbags_count(tmp_path / 'both.recovered.mcap') == total - lost


@pytest.mark.processes
def test_recover_refuses_an_existing_output_and_a_directory(tmp_path):
    good = tmp_path / 'run.mcap'
    write_suite_file(good)
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(good.read_bytes()[:good.stat().st_size // 2])
    existing = tmp_path / 'keep.mcap'
    existing.write_bytes(b'precious')
    done = _run(BIN / 'ved-bridge', 'recover', cut, '-o', existing)
    assert done.returncode == 1
    (line,) = done.stderr.strip().splitlines()
    assert str(existing) in line and 'exists' in line and '--overwrite' in line
    assert existing.read_bytes() == b'precious'
    folder = tmp_path / 'out'
    folder.mkdir()
    done = _run(BIN / 'ved-bridge', 'recover', cut, '-o', folder)
    assert done.returncode == 1 and 'is a directory' in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ['cut.mcap', 'keep.mcap', 'out',
                                                          'run.mcap']
    done = _run(BIN / 'ved-bridge', 'recover', cut, '-o', existing, '--overwrite')
    assert done.returncode == 0, done.stderr
    assert _rosbags_count(existing) > 0


class _FullDisk:
    """A file object that fails like a full disk once ``limit`` bytes are written."""

    def __init__(self, stream, limit):
        self.stream, self.limit, self.written = stream, limit, 0

    def write(self, data):
        if self.written + len(data) > self.limit:
            raise OSError(errno.ENOSPC, 'No space left on device')
        self.written += len(data)
        return self.stream.write(data)

    def __getattr__(self, name):
        return getattr(self.stream, name)


def test_recover_on_a_full_disk_leaves_nothing(tmp_path, capsys, monkeypatch):
    from ved_bridge_sim.recording import recover

    good = tmp_path / 'run.mcap'
    write_suite_file(good)
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(good.read_bytes()[:good.stat().st_size * 3 // 4])

    class SmallDisk(recover.McapRecordingWriter):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._stream = _FullDisk(self._stream, 100_000)

    monkeypatch.setattr(recover, 'McapRecordingWriter', SmallDisk)
    assert cli.main(['recover', str(cut)]) == 1
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert 'No space left on device' in line and str(tmp_path / 'cut.recovered.mcap') in line
    assert '.tmp' not in line  # never points to the temporary file, which is gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ['cut.mcap', 'run.mcap']


def test_a_damaged_chunk_of_a_file_without_chunk_index_is_found(tmp_path):
    """A file of another writer (mcap's, no chunk index): read in order, CRCs checked."""
    from mcap.writer import CompressionType, IndexType, Writer

    good = tmp_path / 'good.mcap'
    write_suite_file(good)
    path = tmp_path / 'unindexed.mcap'
    with open(good, 'rb') as source, open(path, 'wb') as target:
        reader = make_reader(source)
        writer = Writer(target, chunk_size=16 * 1024, compression=CompressionType.NONE,
                        index_types=IndexType.NONE)
        writer.start('ros2', 'another tool')
        summary = reader.get_summary()
        for schema in summary.schemas.values():
            writer.register_schema(schema.name, schema.encoding, schema.data)
        for channel in summary.channels.values():
            writer.register_channel(channel.topic, channel.message_encoding, channel.schema_id)
        total = 0
        for _, channel, message in reader.iter_messages(log_time_order=False):
            writer.add_message(channel.id, message.log_time, message.data, message.publish_time)
            total += 1
        writer.finish()
    with open(path, 'rb') as stream:
        assert make_reader(stream).get_summary().chunk_indexes == []
    offset, length = _chunks(path)[4]
    data = bytearray(path.read_bytes())
    data[offset + 9 + length - 30] ^= 0x40
    path.write_bytes(bytes(data))
    with open_recording(path) as recording:
        integrity = recording.integrity
        read = sum(1 for _ in recording.reader.iter_messages())
    assert not integrity.ok and 'no chunk index' in integrity.damaged[0]
    assert read == total - integrity.messages_dropped > 0
    result = make_report(path, plots=False)
    assert 'DAMAGED' in result.notes[0]
