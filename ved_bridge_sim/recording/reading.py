"""
Open MCAP files for reading, with a clear message for every kind of bad input (no rclpy).

:func:`check_file` classifies a path without trusting it: missing, empty, not MCAP, truncated
(no footer: a recorder that was killed or a copy cut short), without a summary or without
Statistics (both mean rosbag2 cannot open it), or readable. :func:`open_recording` returns an
indexed reader or raises :class:`RecordingInputError` whose text is meant for the user.
Decoding uses ``mcap_ros2`` with the schemas stored in the file, so files written by other
tools (rosbag2, Foxglove) decode as long as their types are ROS 2 ``.msg`` schemas.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import os
from pathlib import Path
import struct
from typing import Any, Iterator, Optional, Sequence
import zlib

from mcap.exceptions import McapError
from mcap.reader import make_reader, SeekingReader
from mcap.records import Channel, Schema
from mcap.summary import Summary

from .writer import MAGIC

FOOTER_LENGTH = 1 + 8 + 20
MIN_MCAP_BYTES = len(MAGIC) * 2 + FOOTER_LENGTH


class RecordingInputError(Exception):
    """A file that cannot be read as asked; the text says what is wrong and what to do."""


@dataclass(frozen=True)
class FileCheck:
    """The result of :func:`check_file`: ``kind`` is ``ok`` or the problem found."""

    path: Path
    kind: str
    message: str
    size_bytes: int = 0

    @property
    def ok(self) -> bool:
        """True if the file has a valid footer and a summary with Statistics."""
        return self.kind == 'ok'

    @property
    def recoverable(self) -> bool:
        """True if ``recover`` can make a readable file of it."""
        return self.kind in ('truncated', 'no_summary', 'no_statistics')


def check_file(path: os.PathLike | str) -> FileCheck:
    """Classify a file: ``ok``, ``missing``, ``not_a_file``, ``empty``, ``not_mcap``,
    ``truncated``, ``no_summary``, ``no_statistics`` or ``corrupt``."""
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


@dataclass
class Recording:
    """An open, indexed MCAP file: the reader, its summary and the channels by topic."""

    path: Path
    reader: SeekingReader
    summary: Summary
    profile: str
    library: str
    stream: Any = None

    def channels(self) -> dict[str, tuple[Channel, Optional[Schema]]]:
        """Topic -> (channel, schema) of every channel in the file."""
        return {channel.topic: (channel, self.summary.schemas.get(channel.schema_id))
                for channel in self.summary.channels.values()}

    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata records by name (the last one wins)."""
        return {record.name: dict(record.metadata) for record in self.reader.iter_metadata()}

    def metadata_records(self) -> list[tuple[str, dict[str, str]]]:
        """Every metadata record as (name, values), in file order."""
        return [(record.name, dict(record.metadata)) for record in self.reader.iter_metadata()]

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
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
    except (McapError, ValueError, struct.error) as err:
        stream.close()
        raise RecordingInputError(f'{check.path}: cannot read the file: {err}') from None
    return Recording(check.path, reader, summary, header.profile, header.library, stream)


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
    Decoded messages of some topics in log-time order.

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
