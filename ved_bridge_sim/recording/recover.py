"""
``ved-bridge recover FILE``: rebuild a readable, indexed MCAP from a truncated or unindexed one.

The input is scanned record by record from the start. Every record that is complete (and, for
chunks, whose CRC matches) is kept: schemas, channels, metadata and the messages of complete
chunks or top-level messages. A damaged record whose frame (opcode and length) is intact, a
chunk with a bad CRC say, is skipped and counted, and the scan goes on with the next record;
it stops at an incomplete record (the file was cut) or a broken frame, where what follows is
lost. The output (default ``<stem>.recovered.mcap`` next to the input) is written
with :class:`~.writer.McapRecordingWriter`: chunked, indexed, CRCs, summary with Statistics,
plus a ``ved_bridge_sim.recovery`` metadata record saying what was kept.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from io import BytesIO
import os
from pathlib import Path
import sys
from typing import BinaryIO, Iterator, Optional, Union
import zlib

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Metadata, Schema

from .reading import check_file
from .writer import MAGIC, McapRecordingWriter, RecordingError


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
    channel_counts: dict[str, int] = field(default_factory=dict)
    damaged: list[str] = field(default_factory=list)     # skipped records, where and why


KNOWN_OPCODES = frozenset(int(op) for op in Opcode)
PRIVATE_OPCODES = 0x80           # 0x80-0xff: records of other tools, skipped as whole frames


class RecoverError(Exception):
    """Nothing can be recovered (not MCAP, empty, no header...)."""


def _records(stream: BinaryIO, size: int, result: RecoveryResult
             ) -> Iterator[Union[Schema, Channel, Message, Metadata]]:
    """Complete records of the data section, chunks opened; sets ``result.stop_reason``."""
    offset = len(MAGIC)
    stream.seek(offset)
    while True:
        head = stream.read(9)
        if len(head) == 0:
            result.stop_reason = 'end of file'
            break
        if len(head) < 9:
            result.stop_reason = f'incomplete record header at byte {offset}'
            break
        opcode = head[0]
        length = int.from_bytes(head[1:], 'little')
        if offset + 9 + length > size:
            result.stop_reason = (f'incomplete record (opcode 0x{opcode:02x}, {length} bytes) '
                                  f'at byte {offset}: the file was cut there')
            break
        body = stream.read(length)
        if opcode in (Opcode.DATA_END, Opcode.FOOTER):
            result.stop_reason = 'end of the data section'
            result.bytes_used = offset
            return
        if opcode not in KNOWN_OPCODES and opcode < PRIVATE_OPCODES:
            result.stop_reason = (f'broken record frame (opcode 0x{opcode:02x}) at byte {offset}:'
                                  ' nothing after it can be located')
            break
        try:
            if opcode == Opcode.CHUNK:
                records = list(_chunk_records(Chunk.read(ReadDataStream(BytesIO(body)))))
                result.chunks += 1
            else:
                record = _parse(opcode, body)
                records = [record] if record is not None else []
        except Exception as err:  # ValueError, struct.error, EndOfFile, decompression errors
            # the frame is intact (a known opcode, a length inside the file): skip the record
            result.damaged.append(f'record (opcode 0x{opcode:02x}, {length} bytes) at byte '
                                  f'{offset}: {err}')
            records = []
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


def damaged_records(input_path: Union[str, os.PathLike]) -> list[str]:
    """
    The damaged records of a file whose footer and summary are intact (chunks decompressed and
    their CRCs checked): what a reader would fail on further in.
    """
    path = Path(input_path)
    result = RecoveryResult(path, path, bytes_total=path.stat().st_size)
    with open(path, 'rb') as stream:
        for _ in _records(stream, result.bytes_total, result):
            pass
    return result.damaged


def default_output(path: Path) -> Path:
    """``run.mcap`` -> ``run.recovered.mcap`` in the same folder."""
    return path.with_name(f'{path.stem}.recovered.mcap')


def recover_file(input_path: Union[str, os.PathLike], output_path: Optional[Path] = None,
                 ) -> RecoveryResult:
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
    result = RecoveryResult(input_path, output_path, bytes_total=check.size_bytes)
    schema_map: dict[int, int] = {}
    channel_map: dict[int, int] = {}
    channel_topics: dict[int, str] = {}
    pending_metadata: list[Metadata] = []
    tmp_path = output_path.with_name(output_path.name + '.tmp')
    try:
        writer = McapRecordingWriter(tmp_path, fsync=False, chunk_duration_s=0.0)
        writer.start()
    except RecordingError as err:
        raise RecoverError(str(err)) from None
    try:
        with open(input_path, 'rb') as stream:
            for record in _records(stream, check.size_bytes, result):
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
                    pending_metadata.append(record)
                elif isinstance(record, Message) and record.channel_id in channel_map:
                    writer.add_message(channel_map[record.channel_id], record.log_time,
                                       record.data, record.publish_time, record.sequence)
                    topic = channel_topics[record.channel_id]
                    result.channel_counts[topic] = result.channel_counts.get(topic, 0) + 1
                    result.messages += 1
        for record in pending_metadata:
            writer.add_metadata(record.name, record.metadata)
            result.metadata_records += 1
        writer.add_metadata('ved_bridge_sim.recovery', {
            'source': str(input_path), 'source_bytes': str(result.bytes_total),
            'bytes_used': str(result.bytes_used), 'messages': str(result.messages),
            'chunks': str(result.chunks), 'stopped_at': result.stop_reason,
            'damaged_records_skipped': str(len(result.damaged)),
            **{f'damaged_{i}': note for i, note in enumerate(result.damaged[:20])}})
        writer.finish()
    except RecordingError as err:
        writer.abort()
        tmp_path.unlink(missing_ok=True)
        raise RecoverError(str(err)) from None
    except BaseException:
        writer.abort()
        tmp_path.unlink(missing_ok=True)
        raise
    if result.schemas == 0 and result.channels == 0 and result.messages == 0:
        tmp_path.unlink(missing_ok=True)
        raise RecoverError(f'{input_path}: no complete record to recover '
                           f'({result.stop_reason})')
    os.replace(tmp_path, output_path)
    return result


# ------------------------------------------------------------------------------------ command

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``ved-bridge recover``."""
    parser.add_argument('file', type=Path, help='the truncated or unindexed MCAP file')
    parser.add_argument('-o', '--output', type=Path, default=None,
                        help='output file (default: <stem>.recovered.mcap next to the input)')
    parser.add_argument('--force', action='store_true',
                        help='rewrite even a file that is already readable')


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
        result = recover_file(args.file, args.output)
    except RecoverError as err:
        print(f'recover: {err}', file=sys.stderr)
        return 1
    print(f'recovered {result.messages} messages on {result.channels} channels '
          f'({result.chunks} chunks, {result.metadata_records} metadata records) from '
          f'{result.bytes_used} of {result.bytes_total} bytes of {result.input_path}')
    print(f'scan stopped: {result.stop_reason}')
    if result.damaged:
        print(f'skipped {len(result.damaged)} damaged record(s) (their messages are lost):')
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
