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
One damaged byte anywhere in a recording: every reader refuses the file or names the damage.

A small twin recording is written with the package's writer (bench/bench_damage_sweep.py:
two emulated passages of bridge 2, the measured Imu, the detector pulses, the twin's passage
status and parameters, 16 KiB chunks). Each test damages a copy and reads it back; mcap's own
reader (with CRC validation) shows that the damage is real where our reader must find it.
"""

import io
import shutil
import zlib

from bench_damage_sweep import positions, record_starts, write_twin_recording
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader, NonSeekingReader
from mcap.records import Chunk, Message, MessageIndex
from mcap.stream_reader import breakup_chunk
import pytest

from ved_bridge_sim import cli
from ved_bridge_sim.recording.errors import RecordingInputError
from ved_bridge_sim.recording.measured_topics import read_measured_recording
from ved_bridge_sim.recording.reading import check_file, open_recording
from ved_bridge_sim.recording.recover import damaged_records, recover_file

MESSAGE_INDEX, CHUNK, DATA_END, STATISTICS = 0x07, 0x06, 0x0F, 0x0B


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    path = write_twin_recording(tmp_path_factory.mktemp('damage') / 'twin.mcap')
    data = path.read_bytes()
    with open(path, 'rb') as stream:
        total = make_reader(stream).get_summary().statistics.message_count
    return path, data, total


def _copy(tmp_path, data, name='damaged.mcap'):
    path = tmp_path / name
    path.write_bytes(bytes(data))
    return path


def _first(data, opcode):
    return next(offset for offset, op in record_starts(data) if op == opcode)


def _with_data_crc(data):
    """Recompute the data section CRC: only the structural checks can then find a change."""
    data = bytearray(data)
    end = _first(data, DATA_END)
    data[end + 9:end + 13] = zlib.crc32(bytes(data[:end])).to_bytes(4, 'little')
    return data


def _verdict(path):
    """'refused', 'named' or 'silent' (our reader, as every command opens the file)."""
    try:
        with open_recording(path) as opened:
            return 'silent' if opened.integrity.ok else 'named'
    except RecordingInputError:
        return 'refused'


def test_the_intact_recording_reads_as_intact(recording, tmp_path):
    path, data, total = recording
    assert _verdict(path) == 'silent' and damaged_records(path) == []
    with open(path, 'rb') as stream:   # mcap itself: every CRC holds
        assert sum(1 for _ in NonSeekingReader(stream, validate_crcs=True).iter_messages()) \
            == total
    assert cli.main(['info', str(path)]) == 0


@pytest.mark.slow
def test_a_flipped_byte_anywhere_is_refused_or_named_by_every_reader(recording, tmp_path):
    path, data, _ = recording
    where = positions(data, 200)
    assert len(where) >= 200
    outcomes = {'refused': 0, 'named': 0, 'silent': []}
    unnamed_by_recover = []
    for at in where:
        damaged = bytearray(data)
        damaged[at] ^= 0xFF
        copy = _copy(tmp_path, damaged)
        verdict = _verdict(copy)
        if verdict == 'silent':
            outcomes['silent'].append(at)
        else:
            outcomes[verdict] += 1
        # recover: a file that opens is checked first and must not be called intact
        if check_file(copy).ok and not damaged_records(copy):
            unnamed_by_recover.append(at)
    assert outcomes['silent'] == [], f'read as intact with the byte at {outcomes["silent"]}'
    assert unnamed_by_recover == []
    assert outcomes['refused'] > 0 and outcomes['named'] > 0   # both paths are exercised


@pytest.mark.parametrize('opcode, offset_in_record', [
    (0x01, 12),            # the Header's profile
    (0x03, 14),            # a Schema's name
    (0x04, 20),            # a Channel's topic
    (0x0C, 16),            # a Metadata record (the twin's parameters)
    (CHUNK, 9 + 40 + 30),  # inside a chunk's records
    (MESSAGE_INDEX, 20),   # a Message Index entry
    (STATISTICS, 9),       # Statistics' message count (summary)
    (0x02, 12),            # the Footer
])
def test_the_commands_refuse_or_name_each_kind_of_record(recording, tmp_path, capsys, opcode,
                                                         offset_in_record):
    path, data, _ = recording
    damaged = bytearray(data)
    damaged[_first(data, opcode) + offset_in_record] ^= 0xFF
    copy = _copy(tmp_path, damaged)
    capsys.readouterr()
    info = cli.main(['info', str(copy)])
    report = cli.main(['report', str(copy), '--no-plots', '-o', str(tmp_path / 'report')])
    identify = cli.main(['identify', str(copy), '--no-plots', '--no-compliance', '--out',
                         str(tmp_path / 'identify')])
    err = capsys.readouterr().err
    assert info in (1, 3) and report in (1, 3)
    assert identify == 2 and not (tmp_path / 'identify').exists()
    assert 'DAMAGED' in err or 'recover' in err
    recovered = tmp_path / 'recovered.mcap'
    assert cli.main(['recover', str(copy), '-o', str(recovered)]) == 0
    out = capsys.readouterr().out
    assert 'damaged record' in out or 'scan stopped' in out
    assert _verdict(recovered) == 'silent'


def test_a_damaged_message_index_is_named_even_with_a_matching_data_crc(recording, tmp_path,
                                                                        capsys):
    path, data, _ = recording
    at = _first(data, MESSAGE_INDEX)
    damaged = bytearray(data)
    damaged[at + 9 + 6 + 8] ^= 0x10     # the first entry's offset within the chunk
    index = MessageIndex.read(ReadDataStream(io.BytesIO(bytes(damaged[at + 9:]))))
    assert index.records    # still a well-formed record: only its content is wrong
    copy = _copy(tmp_path, _with_data_crc(damaged))
    with open(copy, 'rb') as stream:   # mcap reads it without complaint
        sum(1 for _ in NonSeekingReader(stream, validate_crcs=True).iter_messages())
    capsys.readouterr()
    assert cli.main(['info', str(copy)]) == 3
    captured = capsys.readouterr()
    crc_line = captured.out.split('CRCs:')[1].splitlines()[0]
    assert 'DAMAGED' in crc_line and 'index checks' not in crc_line
    assert 'Message Index' in captured.err


def test_statistics_that_disagree_with_the_messages_are_named(recording, tmp_path):
    # a file whose writer left the summary CRC at 0 (allowed): the counts are compared
    path, data, total = recording
    damaged = bytearray(data)
    at = _first(data, STATISTICS)
    damaged[at + 9] ^= 0x01                                 # message_count +- 1
    damaged[len(damaged) - 8 - 4:len(damaged) - 8] = b'\0\0\0\0'   # summary CRC: none
    copy = _copy(tmp_path, damaged)
    with open_recording(copy) as opened:
        assert any('Statistics count' in r for r in opened.integrity.records)


@pytest.mark.parametrize('opcode, offset_in_record, metadata_kept', [
    (0x0C, 60, 0),          # inside the twin's parameters: no record of them can be trusted
    (MESSAGE_INDEX, 20, 1),  # a Message Index: rebuilt, the metadata is intact
])
def test_recover_drops_the_metadata_only_when_it_may_be_the_damaged_record(
        recording, tmp_path, capsys, opcode, offset_in_record, metadata_kept):
    path, data, total = recording
    damaged = bytearray(data)
    damaged[_first(data, opcode) + offset_in_record] ^= 0x20
    copy = _copy(tmp_path, damaged)
    capsys.readouterr()
    assert cli.main(['recover', str(copy), '-o', str(tmp_path / 'r.mcap')]) == 0
    out = capsys.readouterr().out
    with open_recording(tmp_path / 'r.mcap') as opened:
        names = [name for name, _ in opened.metadata_records()]
        assert sum(1 for _ in opened.reader.iter_messages()) == total
    assert names.count('ved_bridge_sim.node_parameters') == metadata_kept
    assert ('metadata record(s) are dropped' in out) == (not metadata_kept)


@pytest.mark.parametrize('cut', ['every record boundary'])
def test_a_cut_at_every_record_boundary_is_refused_and_recovered(recording, tmp_path, cut):
    path, data, total = recording
    boundaries = [offset for offset, _ in record_starts(data)] + [len(data) - 8]
    assert len(boundaries) > 300
    for at in boundaries:
        copy = _copy(tmp_path, data[:at])
        assert not check_file(copy).ok
        assert _verdict(copy) == 'refused'
    # recover on a few of them: a whole, readable file with the messages of complete chunks
    for at in boundaries[::60]:
        copy = _copy(tmp_path, data[:at])
        try:
            result = recover_file(copy, tmp_path / 'r.mcap', overwrite=True)
        except Exception as err:  # noqa: B902 (nothing to recover in the first bytes)
            assert 'no complete record' in str(err)
            continue
        assert result.messages <= total
        assert _verdict(tmp_path / 'r.mcap') == 'silent'


def test_recover_drops_a_chunk_written_twice_and_says_so(recording, tmp_path, capsys):
    path, data, total = recording
    starts = record_starts(data)
    chunks = [k for k, (_, op) in enumerate(starts) if op == CHUNK]
    k = chunks[3]
    begin = starts[k][0]
    end = next(offset for offset, op in starts[k + 1:] if op != MESSAGE_INDEX)
    data_end = _first(data, DATA_END)
    # the chunk and its message indexes twice, the file then cut after the data section (a
    # recorder that repeated a chunk and was killed)
    twice = data[:end] + data[begin:end] + data[end:data_end]
    copy = _copy(tmp_path, twice, 'twice.mcap')
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        original = [(m.channel_id, m.log_time, m.data) for _, _, m in
                    reader.iter_messages(log_time_order=False)]
    capsys.readouterr()
    recovered = tmp_path / 'once.mcap'
    assert cli.main(['recover', str(copy), '-o', str(recovered)]) == 0
    out = capsys.readouterr().out
    with open(recovered, 'rb') as stream:
        kept = [(m.channel_id, m.log_time, m.data) for _, _, m in
                make_reader(stream, validate_crcs=True).iter_messages(log_time_order=False)]
    assert len(kept) == total and sorted(kept) == sorted(original)
    with open(path, 'rb') as stream:
        stream.seek(begin + 9)
        in_chunk = sum(isinstance(r, Message) for r in breakup_chunk(
            Chunk.read(ReadDataStream(stream)), validate_crc=True))
    assert f'{in_chunk} messages repeated exactly' in out


def test_identify_on_the_twin_recording_still_works(recording, tmp_path, capsys):
    path, _, _ = recording
    shutil.copy(path, tmp_path / 'twin.mcap')
    assert cli.main(['identify', str(tmp_path / 'twin.mcap'), '--no-plots', '--no-compliance',
                     '--out', str(tmp_path / 'id')]) == 0
    out = capsys.readouterr().out
    assert out.count('HSLM-A') >= 2


def test_a_refusal_under_a_long_path_keeps_what_and_what_to_do(recording, tmp_path, capsys):
    # a message longer than the CLI's bound (the path appears in it three times): its tail,
    # "identify refuses a damaged file", was cut off before (the twin graph test, 1 run in 2
    # under load, where pytest's paths are long)
    path, data, _ = recording
    damaged = bytearray(data)
    damaged[_first(data, MESSAGE_INDEX) + 20] ^= 0xFF
    folder = tmp_path / ('a_folder_with_a_long_name_' * 6)
    folder.mkdir()
    copy = _copy(folder, damaged)
    with pytest.raises(RecordingInputError) as refused:
        read_measured_recording(copy)
    assert len(' '.join(str(refused.value).split())) > cli.MESSAGE_CHARS
    capsys.readouterr()
    assert cli.main(['identify', str(copy), '--no-plots', '--no-compliance', '--out',
                     str(tmp_path / 'identify')]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    line = err.strip()
    assert line.startswith(f'ved-bridge: error: {copy}: DAMAGED')
    assert line.endswith('identify refuses a damaged file (a passage with missing samples '
                         'would be fitted as if whole)')
    assert ' ... ' in line and len(line) <= len('ved-bridge: error: ') + cli.MESSAGE_CHARS + 5
