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
Open MCAP files for reading, with a clear message for every kind of bad input (no rclpy).

:func:`check_file` classifies a path without trusting it: missing, empty, not MCAP, truncated
(no footer: a recorder that was killed or a copy cut short), without a summary or without
Statistics (both mean rosbag2 cannot open it), or readable. :func:`open_recording` returns an
indexed reader or raises :class:`RecordingInputError` whose text is meant for the user.
Decoding uses ``mcap_ros2`` with the schemas stored in the file, so files written by other
tools (rosbag2, Foxglove) decode as long as their types are ROS 2 ``.msg`` schemas.

A file with an intact footer can still hold a damaged chunk (a flipped byte, a damaged length
field). :func:`verify_chunks` checks every chunk the summary indexes: the record at the indexed
offset must be a Chunk of the indexed length and sizes, and ``mcap``'s own chunk reader
(``breakup_chunk`` with ``validate_crc``) must accept its data. :func:`open_recording` reads
only the chunks that pass, through ``mcap``'s ``SeekingReader`` with ``validate_crcs``, and
says in :attr:`Recording.integrity` what was dropped, so no damaged data is ever decoded.
"""

from __future__ import annotations

from dataclasses import dataclass
import io
import json
import os
from pathlib import Path
import struct
from typing import Any, Iterator, Optional, Sequence
import zlib

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader, NonSeekingReader, SeekingReader
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Header, Message, MessageIndex,
                          Metadata, Schema)
from mcap.stream_reader import breakup_chunk, get_chunk_data_stream
from mcap.summary import Summary

from .errors import RecordingInputError
from .writer import MAGIC

from ..contract import NS_PER_S

FOOTER_LENGTH = 1 + 8 + 20
DATA_CRC_FINDING = 'the data section CRC (Data End) does not match'
MIN_MCAP_BYTES = len(MAGIC) * 2 + FOOTER_LENGTH


@dataclass(frozen=True)
class FileCheck:
    """The result of :func:`check_file`: ``kind`` is ``ok`` or the problem found."""

    path: Path
    kind: str
    message: str
    size_bytes: int = 0

    @property
    def ok(self) -> bool:
        """Tell whether the file has a valid footer and a summary with Statistics."""
        return self.kind == 'ok'

    @property
    def recoverable(self) -> bool:
        """Tell whether ``recover`` can make a readable file of it."""
        return self.kind in ('truncated', 'no_summary', 'no_statistics')


def check_file(path: os.PathLike | str) -> FileCheck:
    """
    Classify a file.

    ``ok``, ``missing``, ``not_a_file``, ``empty``, ``not_mcap``, ``truncated``, ``no_summary``,
    ``no_statistics`` or ``corrupt``.
    """
    path = Path(path)
    if not path.exists():
        return FileCheck(path, 'missing', f'{path}: no such file')
    if not path.is_file():
        return FileCheck(path, 'not_a_file', f'{path}: not a regular file')
    size = path.stat().st_size
    if size == 0:
        return FileCheck(path, 'empty', f'{path}: empty file (0 bytes), nothing was recorded')
    try:
        with open(path, 'rb') as stream:
            head = stream.read(len(MAGIC))
            if head != MAGIC:
                return FileCheck(path, 'not_mcap', f'{path}: not an MCAP file (it does not '
                                 'start with the MCAP magic bytes)', size)
            if size < MIN_MCAP_BYTES:
                return _truncated(path, size)
            stream.seek(size - len(MAGIC) - FOOTER_LENGTH)
            tail = stream.read(FOOTER_LENGTH + len(MAGIC))
            if tail[-len(MAGIC):] != MAGIC or tail[0] != 0x02:
                return _truncated(path, size)
            length, summary_start, summary_offset_start, summary_crc = struct.unpack(
                '<QQQI', tail[1:FOOTER_LENGTH])
            if length != 20:
                return _truncated(path, size)
            footer_at = size - len(MAGIC) - FOOTER_LENGTH
            if summary_start == 0:
                return FileCheck(path, 'no_summary', f'{path}: the file has no summary '
                                 '(no index, no Statistics), so rosbag2 cannot open it; run '
                                 f'`ved-bridge recover {path}`', size)
            if not len(MAGIC) < summary_start <= footer_at:
                return FileCheck(path, 'corrupt', f'{path}: the footer points outside the file '
                                 f'(summary at {summary_start}); run `ved-bridge recover '
                                 f'{path}`', size)
            if summary_crc:
                stream.seek(summary_start)
                summary_data = stream.read(footer_at - summary_start)
                crc = zlib.crc32(tail[:1 + 8 + 16], zlib.crc32(summary_data))
                if crc != summary_crc:
                    return FileCheck(path, 'corrupt', f'{path}: summary CRC mismatch (the end '
                                     f'of the file is damaged); run `ved-bridge recover '
                                     f'{path}`', size)
    except OSError as err:
        return FileCheck(path, 'unreadable', f'{path}: cannot read: {err.strerror}', size)
    try:
        with open(path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
    except (McapError, ValueError, struct.error, EOFError) as err:
        return FileCheck(path, 'corrupt', f'{path}: the summary cannot be read ({err}); run '
                         f'`ved-bridge recover {path}`', size)
    if summary is None or summary.statistics is None:
        return FileCheck(path, 'no_statistics', f'{path}: the summary has no Statistics record, '
                         f'so rosbag2 cannot open it; run `ved-bridge recover {path}`', size)
    return FileCheck(path, 'ok', f'{path}: readable MCAP', size)


def _truncated(path: Path, size: int) -> FileCheck:
    return FileCheck(path, 'truncated', f'{path}: truncated MCAP ({size} bytes, no footer): the '
                     'recording was not finished (killed, power cut or disk full); run '
                     f'`ved-bridge recover {path}` to rebuild a readable file from its '
                     'complete chunks', size)


@dataclass(frozen=True)
class Integrity:
    """
    What :func:`verify_chunks` found.

    Chunks indexed, the damaged ones (where and why) and the messages they held (Statistics'
    count minus the messages of the intact chunks).
    """

    chunks: int = 0
    damaged: tuple[str, ...] = ()
    messages_dropped: int = 0
    damaged_spans_ns: tuple[tuple[int, int], ...] = ()   # log times of the damaged chunks
    chunks_without_crc: int = 0                          # read, but cannot be checked
    # damage outside the chunks' data (header, frames, message indexes, schemas, channels,
    # metadata, the data section CRC, Statistics and the indexes against what the file holds)
    records: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """Plain values (for the report's JSON)."""
        return {'damaged': not self.ok, 'chunks': self.chunks,
                'chunks_without_crc': self.chunks_without_crc,
                'damaged_chunks': list(self.damaged), 'damaged_records': list(self.records),
                'messages_dropped': self.messages_dropped,
                'damaged_log_time_spans_s': [[lo / NS_PER_S, hi / NS_PER_S]
                                             for lo, hi in self.damaged_spans_ns]}

    @property
    def ok(self) -> bool:
        """Tell whether every indexed chunk and every other record is intact."""
        return not self.damaged and not self.records

    def line(self, path: os.PathLike | str) -> str:
        """One line for the user: what is damaged, how much was dropped, and what to do."""
        records = ''
        if self.records:
            records = (f"{len(self.records)} damaged record(s) outside the chunks' data "
                       f'({self.records[0]}{"; ..." if len(self.records) > 1 else ""})')
        if not self.damaged:
            return (f'{path}: DAMAGED: {records}; no message was dropped (the chunks pass '
                    'their CRC), but what the damaged records say is not to be trusted; run '
                    f'`ved-bridge recover {path}` to rebuild the file from its intact chunks')
        also = f'; also {records}' if records else ''
        return (f'{path}: DAMAGED: {len(self.damaged)} of {self.chunks} chunks fail their '
                f'check ({self.damaged[0]}{"; ..." if len(self.damaged) > 1 else ""}){also}; '
                f'{self.messages_dropped} messages in them were dropped, the rest is read; '
                f'run `ved-bridge recover {path}` to rebuild the file from its intact chunks')


def verify_chunks(stream: Any, summary: Summary) -> tuple[list[ChunkIndex], Integrity]:
    """
    Check every chunk the summary indexes; returns the intact chunk indexes and the findings.

    A chunk is intact when the record at its indexed offset is a Chunk whose length,
    compression and sizes match the index, whose data ``mcap`` decompresses and whose CRC
    matches (``breakup_chunk(validate_crc=True)``), and whose messages are all on channels of
    the summary. A chunk whose record length field alone disagrees with the index (readers
    that walk the records, or check the index, fail on it) is listed as damaged but still read
    when its data passes a non-zero CRC: the CRC shows the messages are intact.

    """
    good: list[ChunkIndex] = []
    damaged: list[str] = []
    spans: list[tuple[int, int]] = []
    kept = unchecked = 0
    for index in summary.chunk_indexes:
        where = f'chunk at byte {index.chunk_start_offset}'
        frame = ''
        try:
            stream.seek(index.chunk_start_offset)
            head = stream.read(9)
            if len(head) < 9 or head[0] != Opcode.CHUNK:
                raise ValueError('no Chunk record at the offset the index gives')
            length = int.from_bytes(head[1:], 'little')
            if 9 + length != index.chunk_length:
                frame = (f'its length field says {length} bytes, the index '
                         f'{index.chunk_length - 9}')
            chunk = Chunk.read(ReadDataStream(stream))
            if frame and not chunk.uncompressed_crc:
                raise ValueError(f'{frame}, and it has no CRC to show its data is intact')
            if (chunk.compression != index.compression
                    or len(chunk.data) != index.compressed_size
                    or chunk.uncompressed_size != index.uncompressed_size):
                raise ValueError('its compression or sizes differ from the index')
            records = breakup_chunk(chunk, validate_crc=True)
        except Exception as err:  # noqa: B902 (CRC, decompression, struct and mcap errors)
            damaged.append(f'{where}: {frame + "; " if frame else ""}{err}')
            spans.append((index.message_start_time, index.message_end_time))
            continue
        messages = [r for r in records if isinstance(r, Message)]
        if any(m.channel_id not in summary.channels for m in messages):
            damaged.append(f'{where}: a message on a channel the summary does not have')
            spans.append((index.message_start_time, index.message_end_time))
            continue
        if frame:
            damaged.append(f'{where}: {frame} (its data passes its CRC and is read)')
        good.append(index)
        kept += len(messages)
        unchecked += not chunk.uncompressed_crc
    total = summary.statistics.message_count if summary.statistics else kept
    if not summary.chunk_indexes:  # nothing indexed: read every record in order, CRCs checked
        stream.seek(0)
        try:
            for _ in NonSeekingReader(stream, validate_crcs=True).iter_messages(
                    log_time_order=False):
                kept += 1
        except (McapError, ValueError, struct.error) as err:
            damaged.append(f'reading the records in order (no chunk index) failed after {kept} '
                           f'messages: {err}')
    records = verify_records(stream, summary, counts_comparable=not damaged)
    return good, Integrity(len(summary.chunk_indexes), tuple(damaged),
                           max(total - kept, 0) if damaged else 0, tuple(spans), unchecked,
                           tuple(records))


@dataclass
class _ChunkSeen:
    """A Chunk met by the walk: where, its messages (offset in the chunk, channel, log time)."""

    offset: int
    length: int
    messages: Optional[list[tuple[int, int, int]]]   # None: its data cannot be read
    index_offsets: dict[int, int]                     # channel -> Message Index record offset
    index_length: int = 0


def _chunk_messages(chunk: Chunk) -> Optional[list[tuple[int, int, int]]]:
    """(offset, channel, log time) of every Message in a chunk; None when it fails its CRC."""
    try:
        data_stream, length = get_chunk_data_stream(chunk, validate_crc=True)
        out = []
        while data_stream.count < length:
            at = data_stream.count
            opcode = data_stream.read1()
            size = data_stream.read8()
            body = data_stream.read(size)
            if len(body) != size:
                return None
            if opcode == Opcode.MESSAGE:
                message = Message.read(ReadDataStream(io.BytesIO(body)), size)
                out.append((at, message.channel_id, message.log_time))
        return out
    except Exception:  # noqa: B902 (CRC, decompression and struct errors: said by verify_chunks)
        return None


def verify_records(stream: Any, summary: Summary, counts_comparable: bool = True) -> list[str]:
    """
    Every record of the data section walked in order and checked against the summary.

    Checked: the Header at the start, every record's frame (a known opcode, a length within
    the data section), the Data End CRC of the data section (when not 0), each Message Index
    (after its chunk, on the chunk's channel, every entry the offset and log time of a message
    of that channel in the chunk, every message indexed), the Schemas and Channels against the
    summary's, the Chunk Indexes against the chunks (offset, length, message times, Message
    Index offsets and length), the Metadata Indexes against the Metadata records, the data
    section ending where the summary starts, and Statistics against what the walk read
    (counts per channel, first and last log time; compared only when every chunk could be
    read: ``counts_comparable``, which also leaves out the data section CRC, explained by the
    damaged chunks). Returns one phrase per finding (empty: intact).
    """
    findings: list[str] = []
    stream.seek(0, io.SEEK_END)
    size = stream.tell()
    stream.seek(size - len(MAGIC) - FOOTER_LENGTH + 1 + 8)   # the Footer's summary_start
    summary_start = struct.unpack('<Q', stream.read(8))[0]
    end = summary_start or size - len(MAGIC) - FOOTER_LENGTH
    stream.seek(0)
    crc = zlib.crc32(stream.read(len(MAGIC)))   # the data section CRC, as the walk goes
    chunks: dict[int, _ChunkSeen] = {}
    metadata: dict[int, tuple[str, int]] = {}
    counts: dict[int, int] = {}
    first = last = None
    offset = len(MAGIC)
    current: Optional[_ChunkSeen] = None
    data_end_seen = False
    known = {Opcode.HEADER, Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE, Opcode.CHUNK,
             Opcode.MESSAGE_INDEX, Opcode.METADATA, Opcode.ATTACHMENT, Opcode.DATA_END}
    while offset < end:
        if offset + 9 > end:
            findings.append(f'a record frame cut at byte {offset} (the data section ends at '
                            f'{end})')
            break
        frame = stream.read(9)     # one record at a time: the file is never held whole
        opcode = frame[0]
        length = int.from_bytes(frame[1:9], 'little')
        where = f'byte {offset}'
        if offset == len(MAGIC) and opcode != Opcode.HEADER:
            findings.append(f'no Header record at the start (opcode 0x{opcode:02x})')
        if opcode not in known:
            findings.append(f'unknown record opcode 0x{opcode:02x} at {where}: a damaged '
                            'frame; the walk stops there')
            break
        if offset + 9 + length > end:
            findings.append(f'the record at {where} (opcode 0x{opcode:02x}) runs {length} bytes,'
                            f' past the end of the data section at {end}')
            break
        body = stream.read(length)
        section_crc = crc
        crc = zlib.crc32(body, zlib.crc32(frame, crc))
        reader = ReadDataStream(io.BytesIO(body))
        try:
            if opcode == Opcode.DATA_END:
                written = DataEnd.read(reader).data_section_crc
                if written and counts_comparable and written != section_crc:
                    findings.append(f'{DATA_CRC_FINDING}: a byte of the data section is '
                                    'damaged')
                data_end_seen = True
                offset += 9 + length
                break
            if opcode == Opcode.CHUNK:
                chunk = Chunk.read(reader)
                current = chunks[offset] = _ChunkSeen(offset, 9 + length,
                                                      _chunk_messages(chunk), {})
                for at, channel, log_time in current.messages or ():
                    counts[channel] = counts.get(channel, 0) + 1
                    first = log_time if first is None else min(first, log_time)
                    last = log_time if last is None else max(last, log_time)
            elif opcode == Opcode.MESSAGE_INDEX:
                findings += _check_message_index(MessageIndex.read(reader), current, offset,
                                                 9 + length)
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                record = (Schema if opcode == Opcode.SCHEMA else Channel).read(reader)
                known_copy = (summary.schemas if opcode == Opcode.SCHEMA
                              else summary.channels).get(record.id)
                if known_copy is not None and known_copy != record:
                    findings.append(f'the {type(record).__name__} record {record.id} at {where} '
                                    'differs from its copy in the summary')
                current = None
            elif opcode == Opcode.METADATA:
                metadata[offset] = (Metadata.read(reader).name, 9 + length)
                current = None
            elif opcode == Opcode.HEADER:
                Header.read(reader)
                if offset != len(MAGIC):
                    findings.append(f'a second Header record at {where}')
            else:
                current = None
        except (McapError, ValueError, struct.error, UnicodeDecodeError, KeyError,
                EOFError) as err:
            findings.append(f'the record at {where} (opcode 0x{opcode:02x}) cannot be read: '
                            f'{err}')
        offset += 9 + length
    if not data_end_seen:
        findings.append('the data section does not end with a Data End record')
    elif summary_start and offset != summary_start:
        findings.append(f'the data section ends at byte {offset}, the summary starts at '
                        f'{summary_start}')
    findings += _check_indexes(summary, chunks, metadata)
    statistics = summary.statistics
    if statistics is not None and counts_comparable and all(
            c.messages is not None for c in chunks.values()) and summary.chunk_indexes:
        total = sum(counts.values())
        if statistics.message_count != total:
            findings.append(f'Statistics count {statistics.message_count} messages, the chunks '
                            f'hold {total}')
        wrong = sorted(ch for ch in set(counts) | set(statistics.channel_message_counts)
                       if statistics.channel_message_counts.get(ch, 0) != counts.get(ch, 0))
        if wrong:
            findings.append(f'Statistics message counts of channel(s) {wrong} differ from the '
                            'messages in the chunks')
        if total and (statistics.message_start_time, statistics.message_end_time) != (
                first, last):
            findings.append('Statistics first / last log times differ from the messages')
        if statistics.chunk_count != len(chunks):
            findings.append(f'Statistics count {statistics.chunk_count} chunks, the file '
                            f'holds {len(chunks)}')
        if statistics.metadata_count != len(metadata):
            findings.append(f'Statistics count {statistics.metadata_count} metadata records, '
                            f'the file holds {len(metadata)}')
        if (statistics.channel_count, statistics.schema_count) != (
                len(summary.channels), len(summary.schemas)):
            findings.append('Statistics channel / schema counts differ from the summary')
    return findings


def _check_message_index(index: MessageIndex, chunk: Optional[_ChunkSeen], offset: int,
                         length: int) -> list[str]:
    """Check a Message Index record against the chunk it follows."""
    where = f'the Message Index at byte {offset}'
    if chunk is None:
        return [f'{where} follows no chunk']
    chunk.index_offsets[index.channel_id] = offset
    chunk.index_length += length
    if chunk.messages is None:
        return []   # the chunk itself is damaged (said by verify_chunks)
    expected = [(log_time, at) for at, channel, log_time in chunk.messages
                if channel == index.channel_id]
    if sorted(index.records) != sorted(expected):
        return [f'{where} (channel {index.channel_id}, {len(index.records)} entries) does not '
                f'match the {len(expected)} messages of that channel in the chunk at byte '
                f'{chunk.offset}']
    return []


def _check_indexes(summary: Summary, chunks: dict[int, _ChunkSeen],
                   metadata: dict[int, tuple[str, int]]) -> list[str]:
    """Check the summary's Chunk and Metadata Indexes against the records the walk met."""
    out = []
    indexed = {i.chunk_start_offset: i for i in summary.chunk_indexes}
    unindexed = sorted(set(chunks) - set(indexed))
    if unindexed and summary.chunk_indexes:
        out.append(f'{len(unindexed)} chunk(s) without a Chunk Index (first at byte '
                   f'{unindexed[0]})')
    for at, index in sorted(indexed.items()):
        seen = chunks.get(at)
        where = f'the Chunk Index of the chunk at byte {at}'
        if seen is None:
            continue   # no chunk there: said by verify_chunks
        messages = seen.messages
        if messages:
            times = [log_time for _, _, log_time in messages]
            if (index.message_start_time, index.message_end_time) != (min(times), max(times)):
                out.append(f"{where}: its message times differ from the chunk's")
        if seen.index_offsets and (index.message_index_offsets != seen.index_offsets
                                   or index.message_index_length != seen.index_length):
            out.append(f'{where}: its Message Index offsets or length differ from the records '
                       'after the chunk')
    for index in summary.metadata_indexes:
        seen_meta = metadata.get(index.offset)
        if seen_meta is None or seen_meta != (index.name, index.length):
            out.append(f'the Metadata Index of {index.name!r} (byte {index.offset}) does not '
                       'point at that Metadata record')
    unindexed_meta = len(metadata) - len(summary.metadata_indexes)
    if summary.metadata_indexes and unindexed_meta > 0:
        out.append(f'{unindexed_meta} Metadata record(s) without a Metadata Index')
    return out


class _IntactChunksReader(SeekingReader):
    """``mcap``'s seeking reader (CRCs validated) over the intact chunks only."""

    def __init__(self, stream: Any, summary: Summary, intact: list[ChunkIndex],
                 **kwargs: Any) -> None:
        super().__init__(stream, validate_crcs=True, **kwargs)
        self._intact_summary = Summary()
        self._intact_summary.__dict__.update(summary.__dict__)
        self._intact_summary.chunk_indexes = list(intact)

        self._all_damaged = bool(summary.chunk_indexes) and not intact

    def get_summary(self) -> Optional[Summary]:
        return self._intact_summary

    def iter_messages(self, *args: Any, **kwargs: Any) -> Iterator[tuple]:
        if self._all_damaged:  # else mcap would scan the file linearly, damaged chunks too
            return iter(())
        if not self._intact_summary.chunk_indexes:  # no index: in order, CRCs checked
            return self._in_order(*args, **kwargs)
        return super().iter_messages(*args, **kwargs)

    def _in_order(self, topics: Any = None, *args: Any, log_time_order: bool = True,
                  **kwargs: Any) -> Iterator[tuple]:
        """Messages read in file order up to the first damaged record (said by verify)."""
        self._stream.seek(0)
        iterator = NonSeekingReader(self._stream, validate_crcs=True).iter_messages(
            topics, *args, log_time_order=False, **kwargs)
        messages = []
        while True:
            try:
                messages.append(next(iterator))
            except StopIteration:
                break
            except (McapError, ValueError, struct.error):
                break
        if log_time_order:
            messages.sort(key=lambda item: item[2].log_time)
        return iter(messages)


@dataclass
class Recording:
    """An open, indexed MCAP file: the reader, its summary and the channels by topic."""

    path: Path
    reader: SeekingReader
    summary: Summary
    profile: str
    library: str
    stream: Any = None
    integrity: Integrity = Integrity()

    def channels(self) -> dict[str, tuple[Channel, Optional[Schema]]]:
        """Topic -> (channel, schema) of every channel in the file."""
        return {channel.topic: (channel, self.summary.schemas.get(channel.schema_id))
                for channel in self.summary.channels.values()}

    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata records by name (the last one wins)."""
        return dict(self.metadata_records())

    def metadata_records(self) -> list[tuple[str, dict[str, str]]]:
        """
        Every metadata record as (name, values), in file order.

        One that cannot be read where its index points (a damaged file: :attr:`integrity` names
        it) is left out.
        """
        out = []
        for index in sorted(self.summary.metadata_indexes, key=lambda i: i.offset):
            try:
                self.stream.seek(index.offset)
                head = self.stream.read(9)
                if len(head) < 9 or head[0] != Opcode.METADATA:
                    continue
                body = self.stream.read(int.from_bytes(head[1:], 'little'))
                record = Metadata.read(ReadDataStream(io.BytesIO(body)))
            except (McapError, ValueError, struct.error, UnicodeDecodeError, EOFError,
                    OverflowError, MemoryError):
                continue
            out.append((record.name, dict(record.metadata)))
        return out

    def node_parameters(self) -> dict[str, dict[str, Any]]:
        """Node -> parameters from the recorder's ``ved_bridge_sim.node_parameters`` records."""
        out: dict[str, dict[str, Any]] = {}
        for name, values in self.metadata_records():
            if name == 'ved_bridge_sim.node_parameters' and 'node' in values:
                try:
                    out[values['node']] = json.loads(values.get('parameters_json', '{}'))
                except ValueError:
                    continue
        return out

    def message_counts(self) -> dict[str, int]:
        """Topic -> message count (from Statistics)."""
        counts = self.summary.statistics.channel_message_counts
        return {channel.topic: counts.get(channel_id, 0)
                for channel_id, channel in self.summary.channels.items()}

    def close(self) -> None:
        """Close the file."""
        if self.stream is not None:
            self.stream.close()

    def __enter__(self) -> 'Recording':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_recording(path: os.PathLike | str) -> Recording:
    """Open a finished MCAP file, or raise :class:`RecordingInputError` saying why not."""
    check = check_file(path)
    if not check.ok:
        raise RecordingInputError(check.message)
    from mcap_ros2.decoder import DecoderFactory
    stream = open(check.path, 'rb')
    try:
        plain = make_reader(stream)
        header = plain.get_header()
        summary = plain.get_summary()
        intact, integrity = verify_chunks(stream, summary)
        stream.seek(0)
        reader = _IntactChunksReader(stream, summary, intact,
                                     decoder_factories=[DecoderFactory()])
    except (McapError, ValueError, struct.error, EOFError, OverflowError, KeyError, IndexError,
            MemoryError) as err:
        stream.close()
        raise RecordingInputError(f'{check.path}: DAMAGED: cannot read the file ({err}); run '
                                  f'`ved-bridge recover {check.path}` to rebuild it from its '
                                  'intact records') from None
    return Recording(check.path, reader, summary, header.profile, header.library, stream,
                     integrity)


@dataclass(frozen=True)
class DecodedMessage:
    """One decoded message with its channel's topic and type and its two times [ns]."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    message: object


def iter_decoded(recording: Recording, topics: Sequence[str],
                 errors: Optional[dict[str, str]] = None) -> Iterator[DecodedMessage]:
    """
    Yield the decoded messages of some topics in log-time order.

    A channel whose schema cannot be decoded (unknown encoding, broken definition) is skipped
    and named in ``errors`` (topic -> reason) instead of raising.

    """
    wanted = set(topics)
    channels = {topic: pair for topic, pair in recording.channels().items() if topic in wanted}
    usable = []
    for topic, (channel, schema) in channels.items():
        reason = _undecodable_reason(channel, schema)
        if reason and errors is not None:
            errors[topic] = reason
        elif not reason:
            usable.append(topic)
    if not usable:
        return
    iterator = recording.reader.iter_decoded_messages(topics=usable, log_time_order=True)
    while True:
        try:
            schema, channel, message, decoded = next(iterator)
        except StopIteration:
            return
        except (McapError, ValueError, KeyError, IndexError, struct.error) as err:
            if errors is not None:
                errors['<file>'] = f'decoding stopped: {err}'
            return
        yield DecodedMessage(channel.topic, schema.name if schema else '', message.log_time,
                             message.publish_time, decoded)


def _undecodable_reason(channel: Channel, schema: Optional[Schema]) -> str:
    if schema is None:
        return 'no schema'
    if channel.message_encoding != 'cdr':
        return f'message encoding {channel.message_encoding!r} (expected cdr)'
    if schema.encoding != 'ros2msg':
        return f'schema encoding {schema.encoding!r} (expected ros2msg)'
    try:
        from mcap_ros2._dynamic import generate_dynamic
        generate_dynamic(schema.name, schema.data.decode())
    except Exception as err:  # the vendored parser raises many exception types
        return f'schema {schema.name} cannot be parsed: {err}'
    return ''
