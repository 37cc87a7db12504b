"""Damaged files are never read as good: report, play and recover on a damaged chunk."""

import json
from pathlib import Path
import sys

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import make_reader, NonSeekingReader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk, CRCValidationError
import pytest

from test_recording_report import write_suite_file  # pytest puts test/ on sys.path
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
    """A copy of a good suite file with chunk ``which`` damaged: a flipped data byte, or its
    length field."""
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
    else:  # as from the intact file: one sample lost in the first passage
        assert [r['stream_verdict'] for r in report['passages']] == ['incomplete', 'pass']


def test_report_of_an_intact_file_has_no_damage(tmp_path):
    path = tmp_path / 'good.mcap'
    write_suite_file(path)
    result = make_report(path, plots=False)
    assert result.integrity.ok and not any('DAMAGED' in n for n in result.notes)
    assert json.loads((result.folder / 'summary.json').read_text())['integrity']['damaged'] \
        is False
