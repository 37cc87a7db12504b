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
A crash-tolerant ROS 2 MCAP writer (no rclpy import).

Layout (MCAP v0, profile ``ros2``): magic, Header, then in the data section Schema and Channel
records as they are registered (outside chunks, so a truncated file still names every channel),
Metadata records, and Chunks, each followed by its Message Index records; then Data End with the
data section CRC, the summary (schemas, channels, Statistics, chunk and metadata indexes,
summary offsets), the Footer with the summary CRC, and the closing magic.

A chunk is closed when it reaches ``chunk_size_bytes`` or when its first message is older than
``chunk_duration_s`` (wall time), then flushed and, with ``fsync``, synced: after a SIGKILL or
a power cut at most the open chunk is lost, and :mod:`.recover` rebuilds the summary.

A write error (disk full, file size limit, I/O error) truncates the file back to the end of the
last complete chunk and raises :class:`.errors.RecordingWriteError`: the file is then a
truncated MCAP that readers reject and ``recover`` repairs, never a damaged file with a valid
footer.
"""

from __future__ import annotations

from collections import defaultdict
import os
from pathlib import Path
import time
from typing import BinaryIO, Dict, Iterable, Optional, Union
import zlib

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message, MessageIndex, Metadata,
    MetadataIndex, Schema, Statistics, SummaryOffset,
)
from mcap.well_known import MessageEncoding

from .errors import RecordingError, RecordingWriteError  # noqa: F401
from .qos import dump_profiles, QosProfile
from .schemas import MessageSchema

from .. import __version__

MAGIC = b'\x89MCAP0\r\n'
PROFILE = 'ros2'
LIBRARY = f'ved_bridge_sim {__version__} (mcap-python records)'
COMPRESSIONS = ('', 'zstd', 'lz4')


class McapRecordingWriter:
    """
    Write a ROS 2 MCAP file message by message.

    ``start``, ``add_*``, then ``finish`` (or ``abort``); or as a context manager, which
    starts on entry and finishes on exit (aborts when the block raised, keeping the complete
    chunks for ``recover``).

    Parameters
    ----------
    output:
        A path (created, must not be a directory) or a binary stream.
    chunk_size_bytes:
        Close a chunk once its uncompressed records reach this size [bytes].
    chunk_duration_s:
        Close a chunk once its first message is this old [s, wall time]; 0 disables.
    compression:
        ``''`` (none, rosbag2's default), ``'zstd'`` or ``'lz4'``.
    fsync:
        Sync the file to disk after every chunk and metadata record.

    """

    def __init__(self, output: Union[str, Path, BinaryIO], *,
                 chunk_size_bytes: int = 256 * 1024, chunk_duration_s: float = 1.0,
                 compression: str = '', fsync: bool = True,
                 library: str = LIBRARY) -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression must be one of {COMPRESSIONS}, got {compression!r}')
        if chunk_size_bytes < 1:
            raise ValueError(f'chunk_size_bytes must be positive, got {chunk_size_bytes!r}')
        if not chunk_duration_s >= 0.0:
            raise ValueError(f'chunk_duration_s must be >= 0, got {chunk_duration_s!r}')
        self.path: Optional[Path] = None
        if isinstance(output, (str, Path)):
            self.path = Path(output)
            try:
                self._stream: BinaryIO = open(self.path, 'wb')
            except OSError as err:
                raise RecordingWriteError(f'cannot create {self.path}: {err.strerror}') from None
            self._owns_stream = True
        else:
            self._stream = output
            self._owns_stream = False
        self._chunk_size = int(chunk_size_bytes)
        self._chunk_duration_s = float(chunk_duration_s)
        self._compression = compression
        self._fsync = fsync
        self._library = library
        self._offset = 0
        self._good_offset = 0
        self._data_crc = 0
        self._schemas: Dict[int, Schema] = {}
        self._schema_ids: Dict[str, int] = {}
        self._channels: Dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._message_count = 0
        self._channel_counts: Dict[int, int] = defaultdict(int)
        self._start_time = 0
        self._end_time = 0
        self._chunk = RecordBuilder()
        self._chunk_indices: Dict[int, MessageIndex] = {}
        self._chunk_messages = 0
        self._chunk_start = 0
        self._chunk_end = 0
        self._chunk_opened_at = 0.0
        self._state = 'new'
        self.bytes_written = 0

    def __enter__(self) -> 'McapRecordingWriter':
        """Start the file (unless already started); the ``with`` block adds to it."""
        if self._state == 'new':
            self.start()
        return self

    def __exit__(self, kind, error, _traceback) -> bool:
        """Finish the file; after an error in the block, abort (complete chunks are kept)."""
        if kind is None:
            self.finish()
        else:
            self.abort()
        return False

    # ------------------------------------------------------------------------------- writing

    def start(self) -> None:
        """Write the magic and the Header record."""
        self._require('new')
        builder = RecordBuilder()
        Header(PROFILE, self._library).write(builder)
        self._write(MAGIC + builder.end(), data=True)
        self._commit()
        if self._fsync and self.path is not None:
            # the new file's directory entry too, so that it survives a power cut
            try:
                folder = os.open(self.path.parent if str(self.path.parent) else '.', os.O_RDONLY)
                try:
                    os.fsync(folder)
                finally:
                    os.close(folder)
            except OSError:
                pass  # some file systems cannot sync a directory; the data is synced anyway
        self._state = 'open'

    def add_schema(self, schema: MessageSchema) -> int:
        """Register a schema once per type name; returns its id."""
        self._require('open')
        if schema.name in self._schema_ids:
            return self._schema_ids[schema.name]
        return self.add_raw_schema(schema.name, schema.encoding, schema.data)

    def add_raw_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema as given (recover copies schemas it did not build)."""
        self._require('open')
        schema_id = len(self._schemas) + 1
        record = Schema(id=schema_id, data=bytes(data), encoding=encoding, name=name)
        self._write_top_level(record)
        self._schemas[schema_id] = record
        self._schema_ids[name] = schema_id
        return schema_id

    def add_channel(self, topic: str, schema_id: int, offered_qos: Iterable[QosProfile],
                    type_hash: str = '', extra_metadata: Optional[Dict[str, str]] = None,
                    ) -> int:
        """Register a channel with cdr encoding, ``offered_qos_profiles`` and type hash."""
        metadata = {'offered_qos_profiles': dump_profiles(offered_qos)}
        if type_hash:
            metadata['topic_type_hash'] = type_hash
        metadata.update(extra_metadata or {})
        return self.add_raw_channel(topic, MessageEncoding.CDR, schema_id, metadata)

    def add_raw_channel(self, topic: str, message_encoding: str, schema_id: int,
                        metadata: Dict[str, str]) -> int:
        """Register a channel as given."""
        self._require('open')
        if schema_id != 0 and schema_id not in self._schemas:
            raise ValueError(f'unknown schema id {schema_id!r} for channel {topic!r}')
        channel_id = len(self._channels) + 1
        record = Channel(id=channel_id, topic=topic, message_encoding=message_encoding,
                         schema_id=schema_id, metadata=dict(metadata))
        self._write_top_level(record)
        self._channels[channel_id] = record
        return channel_id

    def add_metadata(self, name: str, data: Dict[str, str]) -> None:
        """Add a Metadata record (string keys and values), written and synced at once."""
        self._require('open')
        record = Metadata(name=name, metadata={str(k): str(v) for k, v in data.items()})
        offset = self._offset
        length = self._write_top_level(record)
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))
        self._commit()

    def add_message(self, channel_id: int, log_time_ns: int, data: bytes,
                    publish_time_ns: int, sequence: int = 0) -> None:
        """Append a message (log and publish time in ns) to the open chunk."""
        self._require('open')
        if channel_id not in self._channels:
            raise ValueError(f'unknown channel id {channel_id!r}')
        log_time_ns = int(log_time_ns)
        if self._chunk_messages == 0:
            self._chunk_start = self._chunk_end = log_time_ns
            self._chunk_opened_at = time.monotonic()
        else:
            self._chunk_start = min(self._chunk_start, log_time_ns)
            self._chunk_end = max(self._chunk_end, log_time_ns)
        index = self._chunk_indices.get(channel_id)
        if index is None:
            index = self._chunk_indices[channel_id] = MessageIndex(channel_id=channel_id,
                                                                   records=[])
        index.records.append((log_time_ns, self._chunk.count))
        Message(channel_id=channel_id, log_time=log_time_ns, data=bytes(data),
                publish_time=int(publish_time_ns), sequence=int(sequence) & 0xFFFFFFFF,
                ).write(self._chunk)
        self._chunk_messages += 1
        if self._message_count == 0:
            self._start_time = self._end_time = log_time_ns
        else:
            self._start_time = min(self._start_time, log_time_ns)
            self._end_time = max(self._end_time, log_time_ns)
        self._message_count += 1
        self._channel_counts[channel_id] += 1
        if self._chunk.count >= self._chunk_size:
            self.close_chunk()
        else:
            self.close_chunk_if_old()

    def close_chunk_if_old(self) -> bool:
        """Close the open chunk if its first message is older than ``chunk_duration_s``."""
        if (self._state == 'open' and self._chunk_messages and self._chunk_duration_s > 0.0
                and time.monotonic() - self._chunk_opened_at >= self._chunk_duration_s):
            self.close_chunk()
            return True
        return False

    def close_chunk(self) -> None:
        """Write the open chunk and its message indexes, flush and sync."""
        self._require('open')
        if self._chunk_messages == 0:
            return
        chunk_data = self._chunk.end()
        if self._compression == 'zstd':
            import zstandard
            compressed = zstandard.ZstdCompressor().compress(chunk_data)
        elif self._compression == 'lz4':
            import lz4.frame
            compressed = lz4.frame.compress(chunk_data)
        else:
            compressed = chunk_data
        chunk = Chunk(compression=self._compression, data=compressed,
                      message_start_time=self._chunk_start, message_end_time=self._chunk_end,
                      uncompressed_crc=zlib.crc32(chunk_data),
                      uncompressed_size=len(chunk_data))
        builder = RecordBuilder()
        chunk.write(builder)
        chunk_length = builder.count
        chunk_offset = self._offset
        index_offsets = {}
        for channel_id, index in sorted(self._chunk_indices.items()):
            index_offsets[channel_id] = chunk_offset + builder.count
            index.write(builder)
        payload = builder.end()
        self._write(payload, data=True)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end,
            chunk_start_offset=chunk_offset, chunk_length=chunk_length,
            message_index_offsets=index_offsets,
            message_index_length=len(payload) - chunk_length,
            compression=self._compression, compressed_size=len(compressed),
            uncompressed_size=len(chunk_data)))
        self._chunk_indices = {}
        self._chunk_messages = 0
        self._commit()

    def finish(self) -> None:
        """Close the last chunk, write Data End, the summary and the Footer, close the file."""
        if self._state in ('finished', 'failed'):
            return
        self._require('open')
        self.close_chunk()
        builder = RecordBuilder()
        DataEnd(self._data_crc).write(builder)
        self._write(builder.end(), data=True)
        summary_start = self._offset
        summary = RecordBuilder()
        offsets = []

        def group(opcode: int, records: Iterable) -> None:
            start = summary.count
            for record in records:
                record.write(summary)
            if summary.count > start:
                offsets.append(SummaryOffset(group_opcode=opcode,
                                             group_start=summary_start + start,
                                             group_length=summary.count - start))

        group(Opcode.SCHEMA, self._schemas.values())
        group(Opcode.CHANNEL, self._channels.values())
        group(Opcode.STATISTICS, [self.statistics()])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        summary_data = summary.end()
        footer_head = bytes([Opcode.FOOTER]) + (20).to_bytes(8, 'little') \
            + summary_start.to_bytes(8, 'little') + summary_offset_start.to_bytes(8, 'little')
        summary_crc = zlib.crc32(footer_head, zlib.crc32(summary_data))
        footer = RecordBuilder()
        Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
               summary_crc=summary_crc).write(footer)
        self._write(summary_data + footer.end() + MAGIC, data=False)
        self._commit()
        self._state = 'finished'
        if self._owns_stream:
            self._stream.close()

    def abort(self) -> None:
        """Stop without a summary: the file keeps every complete chunk (``recover`` repairs it)."""
        if self._state == 'open':
            self._state = 'failed'
            try:
                self._stream.flush()
            except OSError:
                pass
        if self._owns_stream and not self._stream.closed:
            try:
                self._stream.close()
            except OSError:
                pass

    # ---------------------------------------------------------------------------- queries

    @property
    def message_count(self) -> int:
        """Messages added so far."""
        return self._message_count

    @property
    def is_open(self) -> bool:
        """
        Tell whether the writer is open.

        Between :meth:`start` and :meth:`finish` / :meth:`abort` or a write error.
        """
        return self._state == 'open'

    def statistics(self) -> Statistics:
        """Return the Statistics record of what has been added."""
        return Statistics(
            attachment_count=0, channel_count=len(self._channels),
            channel_message_counts=dict(self._channel_counts),
            chunk_count=len(self._chunk_indexes), message_count=self._message_count,
            message_end_time=self._end_time, message_start_time=self._start_time,
            metadata_count=len(self._metadata_indexes), schema_count=len(self._schemas))

    # ---------------------------------------------------------------------------- internal

    def _require(self, state: str) -> None:
        if self._state != state:
            raise RecordingWriteError(f'writer is {self._state}, expected {state}')

    def _write_top_level(self, record) -> int:
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        self._write(data, data=True)
        return len(data)

    def _write(self, payload: bytes, data: bool) -> None:
        try:
            self._stream.write(payload)
        except (OSError, ValueError) as err:
            self._fail(err)
        self._offset += len(payload)
        self.bytes_written = self._offset
        if data:
            self._data_crc = zlib.crc32(payload, self._data_crc)

    def _commit(self) -> None:
        try:
            self._stream.flush()
            if self._fsync and hasattr(self._stream, 'fileno'):
                os.fsync(self._stream.fileno())
        except (OSError, ValueError) as err:
            self._fail(err)
        self._good_offset = self._offset

    def _fail(self, err: Exception) -> None:
        self._state = 'failed'
        reason = getattr(err, 'strerror', None) or str(err)
        where = str(self.path) if self.path else 'the output stream'
        kept = f'{len(self._chunk_indexes)} complete chunks ({self._good_offset} bytes)'
        try:
            if self._owns_stream:
                try:
                    self._stream.close()
                except OSError:
                    pass
                os.truncate(self.path, self._good_offset)
            else:
                self._stream.truncate(self._good_offset)
        except (OSError, ValueError, AttributeError):
            kept = 'what was written before the error'
        raise RecordingWriteError(
            f'writing {where} failed: {reason}. Recording stopped; the file keeps {kept} '
            f'and has no summary, so readers reject it: run `ved-bridge recover {where}` '
            f'to make it readable.') from None
