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
``ved-bridge recover FILE``: rebuild a readable, indexed MCAP from a truncated or unindexed one.

The input is scanned record by record from the start. Every record that is complete (and, for
chunks, whose CRC matches) is kept: schemas, channels, metadata and the messages of complete
chunks or top-level messages. A chunk is framed by its own fields (a damaged length field
alone costs nothing when its data passes its CRC); after a record that cannot be read (a bad
CRC, a broken frame) the scan resynchronises on the next intact chunk (the summary's chunk
offsets first, else every Chunk opcode byte, each checked by its fields and CRC), so a damaged
chunk costs only its own messages. When the summary is intact its schemas and channels are
kept first. A file with an intact footer is checked first: the summary's chunk offsets
against the chunks, then the records in order. The output (default ``<stem>.recovered.mcap``
next to the input; an existing file is replaced only with ``--overwrite``) is written to a
temporary file and renamed, removed on any error, with
:class:`~.writer.McapRecordingWriter`: chunked, indexed, CRCs, summary with Statistics,
plus a ``ved_bridge_sim.recovery`` metadata record saying what was kept. A message equal to
one already kept (channel, times, sequence and bytes: a chunk written twice) is dropped and
counted. When the input's summary is intact, the data section CRC fails with every chunk
intact, and the walk of :func:`.reading.verify_records` names a Metadata record or the Header,
or no other record (so the damaged byte is in a record without a CRC of its own), the
metadata records are dropped and counted, as nothing shows which of them is intact.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import hashlib
from io import BytesIO
import os
from pathlib import Path
import sys
from typing import BinaryIO, Iterator, Optional, Sequence, Union
import zlib

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.summary import Summary

from .errors import RecordingWriteError, RecoverError
from .reading import check_file, DATA_CRC_FINDING, Integrity, verify_chunks
from .writer import MAGIC, McapRecordingWriter


@dataclass
class RecoveryResult:
    """What :func:`recover_file` kept from the input."""

    input_path: Path
    output_path: Path
    messages: int = 0
    chunks: int = 0
    schemas: int = 0
    channels: int = 0
    metadata_records: int = 0
    bytes_used: int = 0
    bytes_total: int = 0
    stop_reason: str = ''
    messages_in_summary: Optional[int] = None   # Statistics of the input, when readable
    channel_counts: dict[str, int] = field(default_factory=dict)
    damaged: list[str] = field(default_factory=list)     # skipped records, where and why
    duplicates_dropped: int = 0       # messages equal to one already kept (a repeated chunk)
    metadata_dropped: int = 0         # metadata records not kept: they could not be verified


KNOWN_OPCODES = frozenset(int(op) for op in Opcode)
PRIVATE_OPCODES = 0x80           # 0x80-0xff: records of other tools, skipped as whole frames


def _chunk_length(stream: BinaryIO, at: int, size: int) -> Optional[int]:
    """
    Get the length of the Chunk record body at ``at`` from its own fields (not its length field).

    start, end, uncompressed size, CRC, compression string and records; None if it cannot be.
    """
    stream.seek(at)
    fixed = stream.read(8 + 8 + 8 + 4 + 4)
    if len(fixed) < 32:
        return None
    n = int.from_bytes(fixed[28:32], 'little')
    if n > 16 or at + 32 + n + 8 > size:
        return None
    stream.seek(at + 32 + n)
    records = int.from_bytes(stream.read(8), 'little')
    length = 32 + n + 8 + records
    return length if at + length <= size else None


def _valid_chunk(stream: BinaryIO, offset: int, size: int) -> Optional[tuple[int, list]]:
    """(body length, records) of an intact chunk at ``offset`` (CRC set and matching)."""
    stream.seek(offset)
    if stream.read(1) != bytes([Opcode.CHUNK]):
        return None
    length = _chunk_length(stream, offset + 9, size)
    if length is None:
        return None
    stream.seek(offset + 9)
    try:
        chunk = Chunk.read(ReadDataStream(BytesIO(stream.read(length))))
        if not chunk.uncompressed_crc:
            return None  # without a CRC a chance match of the frame cannot be told apart
        return length, list(_chunk_records(chunk))
    except Exception:  # noqa: B902 (CRC, decompression, struct errors: not a chunk)
        return None


def _resynchronise(stream: BinaryIO, size: int, after: int, hints: list[int]
                   ) -> Optional[int]:
    """
    Return the offset of the next intact chunk after byte ``after``.

    First the chunk offsets the summary gives (``hints``), else every Chunk opcode byte of the
    rest of the file, each checked by its own length fields and CRC.
    """
    for offset in hints:
        if offset > after and _valid_chunk(stream, offset, size) is not None:
            return offset
    block = 1 << 20
    position = after + 1
    while position < size:
        stream.seek(position)
        data = stream.read(block + 8)
        found = data.find(bytes([Opcode.CHUNK]))
        while 0 <= found < block:
            if _valid_chunk(stream, position + found, size) is not None:
                return position + found
            found = data.find(bytes([Opcode.CHUNK]), found + 1)
        position += block
    return None


def _records(stream: BinaryIO, size: int, result: RecoveryResult, hints: Sequence[int] = ()
             ) -> Iterator[Union[Schema, Channel, Message, Metadata]]:
    """
    Complete records of the data section, chunks opened; sets ``result.stop_reason``.

    A chunk whose length field disagrees with its own fields is read by its fields (and
    kept when its CRC matches). After a record that cannot be read (a chunk with a bad CRC,
    an unknown opcode, a length past the end) the scan goes on at the next intact chunk
    (:func:`_resynchronise`), so one damaged chunk costs only its own messages.
    """
    offset = len(MAGIC)
    hints = sorted(hints)
    while True:
        stream.seek(offset)
        head = stream.read(9)
        if len(head) == 0:
            result.stop_reason = 'end of file'
            break
        opcode = head[0]
        length = int.from_bytes(head[1:], 'little') if len(head) == 9 else 0
        problem = ''
        records: list = []
        if len(head) < 9:
            problem = f'incomplete record header at byte {offset}'
        elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
            result.stop_reason = 'end of the data section'
            result.bytes_used = offset
            return
        elif opcode == Opcode.CHUNK:
            own = _chunk_length(stream, offset + 9, size)
            if own is not None and own != length:
                result.damaged.append(f'chunk at byte {offset}: its length field says '
                                      f'{length} bytes, its fields {own}: read by its fields')
                length = own
            if offset + 9 + length > size:
                problem = (f'incomplete record (opcode 0x{opcode:02x}, {length} bytes) at '
                           f'byte {offset}: the file was cut there')
            else:
                stream.seek(offset + 9)
                try:
                    records = list(_chunk_records(Chunk.read(ReadDataStream(
                        BytesIO(stream.read(length))))))
                    result.chunks += 1
                except Exception as err:  # noqa: B902 (CRC, decompression, struct errors)
                    problem = f'chunk ({length} bytes) at byte {offset}: {err}'
        elif opcode not in KNOWN_OPCODES and opcode < PRIVATE_OPCODES:
            problem = f'broken record frame (opcode 0x{opcode:02x}) at byte {offset}'
        elif offset + 9 + length > size:
            problem = (f'incomplete record (opcode 0x{opcode:02x}, {length} bytes) at byte '
                       f'{offset}: the file was cut there')
        else:
            try:
                record = _parse(opcode, stream.read(length))
                records = [record] if record is not None else []
            except Exception as err:  # noqa: B902 (ValueError, struct.error, EndOfFile)
                problem = f'record (opcode 0x{opcode:02x}, {length} bytes) at byte {offset}: {err}'
        if problem:
            following = _resynchronise(stream, size, offset, hints)
            if following is None:
                result.stop_reason = f'{problem}; no intact chunk after it'
                if 'cut there' not in problem:
                    result.damaged.append(problem)
                break
            result.damaged.append(f'{problem}; bytes {offset}-{following} skipped, the scan '
                                  f'goes on at the intact chunk at byte {following}')
            offset = following
            continue
        yield from records
        offset += 9 + length
        result.bytes_used = offset


def _parse(opcode: int, body: bytes):
    stream = ReadDataStream(BytesIO(body))
    if opcode == Opcode.SCHEMA:
        return Schema.read(stream)
    if opcode == Opcode.CHANNEL:
        return Channel.read(stream)
    if opcode == Opcode.MESSAGE:
        return Message.read(stream, len(body))
    if opcode == Opcode.METADATA:
        return Metadata.read(stream)
    return None  # Header, message indexes, attachments, unknown: not copied


def _chunk_records(chunk: Chunk) -> Iterator[Union[Schema, Channel, Message]]:
    if chunk.compression == 'zstd':
        import zstandard
        data = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == 'lz4':
        import lz4.frame
        data = lz4.frame.decompress(chunk.data)
    elif chunk.compression == '':
        data = chunk.data
    else:
        raise ValueError(f'unknown chunk compression {chunk.compression!r}')
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError('chunk CRC mismatch')
    position = 0
    records = []
    while position < len(data):
        if position + 9 > len(data):
            raise ValueError('chunk ends inside a record header')
        opcode = data[position]
        length = int.from_bytes(data[position + 1:position + 9], 'little')
        body = data[position + 9:position + 9 + length]
        if len(body) < length:
            raise ValueError('chunk ends inside a record')
        record = _parse(opcode, body)
        if record is not None:
            records.append(record)
        position += 9 + length
    return iter(records)


def _summary(stream: BinaryIO) -> Optional[Summary]:
    """Return the file's summary if its footer and summary can be read, else None."""
    try:
        stream.seek(0)
        return make_reader(stream).get_summary()
    except Exception:  # noqa: B902 (a damaged end of file: no summary to use)
        return None


def damaged_records(input_path: Union[str, os.PathLike]) -> list[str]:
    """
    Return the damaged records of a file whose footer and summary are intact.

    The summary's chunk offsets checked against the chunks (:func:`.reading.verify_chunks`), and
    every record of the data section read in order (chunks decompressed and their CRCs checked),
    so that a file that any reader, indexed or not, would fail on is found.
    """
    path = Path(input_path)
    result = RecoveryResult(path, path, bytes_total=path.stat().st_size)
    with open(path, 'rb') as stream:
        summary = _summary(stream)
        integrity = verify_chunks(stream, summary)[1] if summary else None
        found = list(integrity.damaged) + list(integrity.records) if integrity else []
        for _ in _records(stream, result.bytes_total, result):
            pass
    if result.stop_reason != 'end of the data section':
        result.damaged.append(f'the data section does not end with Data End: '
                              f'{result.stop_reason}')
    # the scan's findings name the same chunks, and more; the walk's name the other records
    return result.damaged + [f for f in found if f not in result.damaged] if result.damaged \
        else found


def _metadata_suspect(integrity: Integrity) -> str:
    """
    Why the metadata records cannot be trusted, else ''.

    The data section CRC fails, no chunk is damaged, and a finding names a Metadata record or
    the Header, or none names any other record (the damaged byte is then in a record without a
    CRC of its own).
    """
    records = integrity.records
    crc = next((r for r in records if DATA_CRC_FINDING in r), '')
    if not crc or integrity.damaged:
        return ''
    named = [r for r in records if 'Metadata' in r or 'Header' in r]
    others = [r for r in records if r != crc and r not in named]
    return named[0] if named else ('' if others else crc)


def default_output(path: Path) -> Path:
    """``run.mcap`` -> ``run.recovered.mcap`` in the same folder."""
    return path.with_name(f'{path.stem}.recovered.mcap')


def recover_file(input_path: Union[str, os.PathLike], output_path: Optional[Path] = None,
                 overwrite: bool = False) -> RecoveryResult:
    """
    Rewrite the complete records of ``input_path`` as a finished, indexed MCAP file.

    Raises
    ------
    RecoverError
        If the input is missing, empty, not MCAP, or holds no complete record.

    """
    input_path = Path(input_path)
    check = check_file(input_path)
    if check.kind in ('missing', 'not_a_file', 'empty', 'not_mcap', 'unreadable'):
        raise RecoverError(check.message)
    output_path = Path(output_path) if output_path else default_output(input_path)
    if output_path.resolve() == input_path.resolve():
        raise RecoverError('the output must differ from the input (the input is only read)')
    if output_path.is_dir():
        raise RecoverError(f'output {output_path} is a directory; give a file name')
    if output_path.exists() and not overwrite:
        raise RecoverError(f'output {output_path} exists; choose another -o or add '
                           '--overwrite')
    if not output_path.parent.is_dir():
        raise RecoverError(f'cannot write {output_path}: folder {output_path.parent} does not '
                           'exist')
    result = RecoveryResult(input_path, output_path, bytes_total=check.size_bytes)
    schema_map: dict[int, int] = {}
    channel_map: dict[int, int] = {}
    channel_topics: dict[int, str] = {}
    pending_metadata: list[Metadata] = []
    tmp_path = output_path.with_name(output_path.name + '.tmp')
    try:
        writer = McapRecordingWriter(tmp_path, fsync=False, chunk_duration_s=0.0)
        writer.start()
    except RecordingWriteError as err:
        raise RecoverError(str(err)) from None
    try:
        with open(input_path, 'rb') as stream:
            summary = _summary(stream)
            hints: list[int] = []
            unverified_metadata = ''
            if summary is not None and check.ok:
                unverified_metadata = _metadata_suspect(verify_chunks(stream, summary)[1])
            seen: set[tuple] = set()
            if summary is not None:
                # schemas and channels of an intact summary first: a damaged stretch of the data
                # section may hold the only copy of one; chunk offsets to resynchronise on
                for schema in summary.schemas.values():
                    schema_map[schema.id] = writer.add_raw_schema(
                        schema.name, schema.encoding, schema.data)
                    result.schemas += 1
                for channel in summary.channels.values():
                    channel_map[channel.id] = writer.add_raw_channel(
                        channel.topic, channel.message_encoding,
                        schema_map.get(channel.schema_id, 0), channel.metadata)
                    channel_topics[channel.id] = channel.topic
                    result.channels += 1
                hints = [index.chunk_start_offset for index in summary.chunk_indexes]
                if summary.statistics is not None:
                    result.messages_in_summary = summary.statistics.message_count
            for record in _records(stream, check.size_bytes, result, hints):
                if isinstance(record, Schema):
                    if record.id not in schema_map:
                        schema_map[record.id] = writer.add_raw_schema(
                            record.name, record.encoding, record.data)
                        result.schemas += 1
                elif isinstance(record, Channel):
                    if record.id not in channel_map:
                        schema_id = schema_map.get(record.schema_id, 0)
                        channel_map[record.id] = writer.add_raw_channel(
                            record.topic, record.message_encoding, schema_id, record.metadata)
                        channel_topics[record.id] = record.topic
                        result.channels += 1
                elif isinstance(record, Metadata):
                    if unverified_metadata:
                        result.metadata_dropped += 1
                    else:
                        pending_metadata.append(record)
                elif isinstance(record, Message) and record.channel_id in channel_map:
                    key = (record.channel_id, record.log_time, record.publish_time,
                           record.sequence, hashlib.blake2b(record.data, digest_size=16).digest())
                    if key in seen:
                        result.duplicates_dropped += 1
                        continue
                    seen.add(key)
                    writer.add_message(channel_map[record.channel_id], record.log_time,
                                       record.data, record.publish_time, record.sequence)
                    topic = channel_topics[record.channel_id]
                    result.channel_counts[topic] = result.channel_counts.get(topic, 0) + 1
                    result.messages += 1
        if result.metadata_dropped:
            result.damaged.append(f'{unverified_metadata}: the damaged byte is in the Header or '
                                  f'a Metadata record; the {result.metadata_dropped} metadata '
                                  'record(s) are dropped (none of them can be verified)')
        if result.duplicates_dropped:
            result.damaged.append(f'{result.duplicates_dropped} messages repeated exactly (a '
                                  'chunk written twice) dropped')
        for record in pending_metadata:
            writer.add_metadata(record.name, record.metadata)
            result.metadata_records += 1
        writer.add_metadata('ved_bridge_sim.recovery', {
            'source': str(input_path), 'source_bytes': str(result.bytes_total),
            'bytes_used': str(result.bytes_used), 'messages': str(result.messages),
            'chunks': str(result.chunks), 'stopped_at': result.stop_reason,
            'damaged_records_skipped': str(len(result.damaged)),
            'duplicate_messages_dropped': str(result.duplicates_dropped),
            'metadata_records_dropped': str(result.metadata_dropped),
            **{f'damaged_{i}': note for i, note in enumerate(result.damaged[:20])}})
        writer.finish()
    except RecordingWriteError as err:
        writer.abort()
        tmp_path.unlink(missing_ok=True)
        reason = str(err).split(' Recording stopped')[0].replace(str(tmp_path), str(output_path))
        raise RecoverError(f'{reason.rstrip(".")}; nothing was written (no partial file left)'
                           ) from None
    except BaseException:
        writer.abort()
        tmp_path.unlink(missing_ok=True)
        raise
    if result.schemas == 0 and result.channels == 0 and result.messages == 0:
        tmp_path.unlink(missing_ok=True)
        raise RecoverError(f'{input_path}: no complete record to recover '
                           f'({result.stop_reason})')
    try:
        os.replace(tmp_path, output_path)
    except OSError as err:
        tmp_path.unlink(missing_ok=True)
        raise RecoverError(f'cannot write {output_path}: {err.strerror}') from None
    return result


# ------------------------------------------------------------------------------------ command

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``ved-bridge recover``."""
    parser.add_argument('file', type=Path, help='the truncated or unindexed MCAP file')
    parser.add_argument('-o', '--output', type=Path, default=None,
                        help='output file (default: <stem>.recovered.mcap next to the input)')
    parser.add_argument('--force', action='store_true',
                        help='rewrite even a file that is already readable')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace the output file if it exists')


def run(args: argparse.Namespace) -> int:
    """Run ``ved-bridge recover``; returns the exit code."""
    check = check_file(args.file)
    if check.ok and not args.force:
        damaged = damaged_records(args.file)
        if not damaged:
            print(f'{args.file}: already a readable, indexed MCAP file with intact chunks; '
                  'nothing to recover (use --force to rewrite it anyway)')
            return 0
        print(f'{args.file}: indexed, but {len(damaged)} damaged record(s) inside: recovering')
    try:
        result = recover_file(args.file, args.output, args.overwrite)
    except RecoverError as err:
        print(f'recover: {err}', file=sys.stderr)
        return 1
    of = (f' of the {result.messages_in_summary} its summary counts'
          if result.messages_in_summary is not None else '')
    print(f'recovered {result.messages} messages{of} on {result.channels} channels '
          f'({result.chunks} chunks, {result.metadata_records} metadata records) from '
          f'{result.bytes_used} of {result.bytes_total} bytes of {result.input_path}')
    print(f'scan stopped: {result.stop_reason}')
    if result.damaged:
        lost = (f', {result.messages_in_summary - result.messages} messages lost'
                if result.messages_in_summary is not None else '')
        print(f'found {len(result.damaged)} damaged record(s){lost}:')
        for note in result.damaged:
            print(f'  {note}')
    for topic, count in sorted(result.channel_counts.items()):
        print(f'  {topic}: {count}')
    print(f'written: {result.output_path}')
    return 0


def main(argv: Optional[list[str]] = None) -> int:
    """Stand-alone entry point (``python -m ved_bridge_sim.recording.recover``)."""
    parser = argparse.ArgumentParser(prog='ved-bridge recover', description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
