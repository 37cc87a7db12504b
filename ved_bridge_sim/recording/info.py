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
``ved-bridge info FILE.mcap``: what ``ros2 bag info`` tells about a recording (no rclpy).

Duration, start and end (log time), size, compression, message count; per topic the type,
the message count, the mean rate, and the QoS the publishers offered (the channel's
``offered_qos_profiles``, rosbag2's form); the metadata records; whether the file is indexed
(a summary with Statistics, chunk indexes and message indexes) and whether its CRCs hold.

The file is opened by :func:`.reading.open_recording` and its chunks checked by
:func:`.reading.verify_chunks`: a damaged file is reported as damaged (exit code 3) with what
was dropped, and a file that cannot be opened (truncated, no summary, no Statistics) gets its
one-line reason and exit code 1. The rate of a topic is ``(count - 1) / (last - first)`` over
the log times of its readable messages [Hz]; reading them costs one pass over the chunks,
which the CRC check makes anyway. A topic that lost messages in damaged chunks has no rate
("incomplete"), not a rate lowered by the gap.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import datetime
import json
import os
from pathlib import Path
import sys
from typing import Any, Optional

from .errors import RecordingInputError
from .qos import load_profiles, profile_to_dict
from .reading import Integrity, open_recording

from ..contract import INFINITE_NS, NS_PER_S, QosProfile

DAMAGED_EXIT_CODE = 3   # the information was printed, from a file with damaged chunks
UNREADABLE_EXIT_CODE = 1
BROKEN_PIPE_EXIT_CODE = 128 + 13   # as a process ended by SIGPIPE
METADATA_VALUE_CHARS = 72


@dataclass(frozen=True)
class TopicInfo:
    """One channel: its type, counts and times [ns], mean rate [Hz] and offered QoS."""

    topic: str
    type_name: str
    message_encoding: str
    schema_encoding: str
    message_count: int              # from Statistics
    readable_count: int             # in the intact chunks
    first_log_time_ns: Optional[int]
    last_log_time_ns: Optional[int]
    offered_qos: tuple[QosProfile, ...]
    qos_error: str = ''             # the offered_qos_profiles text could not be read
    type_hash: str = ''

    @property
    def rate_hz(self) -> Optional[float]:
        """
        Mean rate ``(count - 1) / (last - first)`` [Hz].

        None for fewer than two messages, no time span, or messages lost in damaged chunks (the
        gap would lower it unseen).
        """
        if (self.readable_count < 2 or self.first_log_time_ns is None
                or self.readable_count != self.message_count):
            return None
        span_ns = self.last_log_time_ns - self.first_log_time_ns
        return (self.readable_count - 1) * NS_PER_S / span_ns if span_ns > 0 else None

    @property
    def rate_text(self) -> str:
        """Return the rate column: ``100.000``, or why there is none."""
        if self.readable_count != self.message_count:
            return 'incomplete (damaged chunks)'
        rate = self.rate_hz
        return f'{rate:.3f}' if rate is not None else '-'


@dataclass(frozen=True)
class RecordingInfo:
    """What :func:`recording_info` found in a file."""

    path: Path
    size_bytes: int
    profile: str
    library: str
    message_count: int
    start_ns: int
    end_ns: int
    compression: tuple[str, ...]        # of the chunks ('none' for uncompressed)
    compressed_bytes: int
    uncompressed_bytes: int
    chunk_count: int
    indexed: bool
    index_note: str
    integrity: Integrity
    topics: tuple[TopicInfo, ...]
    metadata: tuple[tuple[str, dict[str, str]], ...]
    attachment_count: int = 0
    notes: tuple[str, ...] = field(default=())

    @property
    def duration_s(self) -> float:
        """From the first to the last message's log time [s]."""
        return (self.end_ns - self.start_ns) / NS_PER_S if self.message_count else 0.0


def recording_info(path: os.PathLike | str) -> RecordingInfo:
    """Read the summary, check every chunk and count the messages of each topic."""
    with open_recording(path) as recording:
        summary = recording.summary
        stats = summary.statistics
        counts = stats.channel_message_counts
        first: dict[int, int] = {}
        last: dict[int, int] = {}
        readable: dict[int, int] = {}
        for _, channel, message in recording.reader.iter_messages(log_time_order=False):
            cid = channel.id
            readable[cid] = readable.get(cid, 0) + 1
            first[cid] = min(first.get(cid, message.log_time), message.log_time)
            last[cid] = max(last.get(cid, message.log_time), message.log_time)
        topics = []
        for cid, channel in sorted(summary.channels.items(), key=lambda kv: kv[1].topic):
            schema = summary.schemas.get(channel.schema_id)
            qos_text = channel.metadata.get('offered_qos_profiles', '')
            try:
                offered, qos_error = tuple(load_profiles(qos_text)), ''
            except ValueError as err:
                offered, qos_error = (), f'offered_qos_profiles unreadable: {err}'
            topics.append(TopicInfo(
                channel.topic, schema.name if schema else '', channel.message_encoding,
                schema.encoding if schema else '', counts.get(cid, 0), readable.get(cid, 0),
                first.get(cid), last.get(cid), offered, qos_error,
                channel.metadata.get('topic_type_hash', '')))
        indexes = summary.chunk_indexes
        compression = tuple(sorted({i.compression or 'none' for i in indexes}))
        if not indexes and stats.chunk_count:
            compression = ('unknown (no chunk index)',)
        indexed, index_note = _index_state(summary)
        notes = []
        for topic in topics:
            if topic.readable_count != topic.message_count and recording.integrity.ok:
                notes.append(f'{topic.topic}: Statistics count {topic.message_count} messages, '
                             f'the chunks hold {topic.readable_count}')
        return RecordingInfo(
            recording.path, recording.path.stat().st_size, recording.profile,
            recording.library, stats.message_count, stats.message_start_time,
            stats.message_end_time, compression, sum(i.compressed_size for i in indexes),
            sum(i.uncompressed_size for i in indexes), stats.chunk_count, indexed, index_note,
            recording.integrity, tuple(topics), tuple(recording.metadata_records()),
            len(summary.attachment_indexes), tuple(notes))


def _index_state(summary: Any) -> tuple[bool, str]:
    indexes = summary.chunk_indexes
    chunks = summary.statistics.chunk_count
    if not chunks and not summary.statistics.message_count:
        return True, 'summary with Statistics (no messages)'
    if not indexes:
        return False, (f'no chunk index ({chunks} chunks): readers must scan the file; '
                       'run `ved-bridge recover` to index it')
    without = sum(1 for i in indexes if not i.message_index_offsets)
    if len(indexes) != chunks or without:
        return False, (f'{len(indexes)} chunk indexes for {chunks} chunks, {without} without '
                       'message indexes; run `ved-bridge recover` to index it')
    return True, f'summary with Statistics, {len(indexes)} chunk indexes and message indexes'


# ---------------------------------------------------------------------------------- output

def _time_text(ns: int) -> str:
    stamp = datetime.datetime.fromtimestamp(ns // NS_PER_S, datetime.timezone.utc)
    return f'{stamp:%Y-%m-%d %H:%M:%S}.{ns % NS_PER_S:09d} UTC ({ns / NS_PER_S:.9f} s)'


def _duration_text(ns: int) -> str:
    if ns >= INFINITE_NS:
        return 'infinite'
    return f'{ns / NS_PER_S:g} s'


def qos_text(profile: QosProfile) -> str:
    """One offered profile in a few words: ``reliable transient_local keep_last(1)``."""
    history = (f'keep_last({profile.depth})' if profile.history == 'keep_last'
               else profile.history)
    words = [profile.reliability, profile.durability, history]
    if profile.deadline_ns < INFINITE_NS:
        words.append(f'deadline {_duration_text(profile.deadline_ns)}')
    if profile.lifespan_ns < INFINITE_NS:
        words.append(f'lifespan {_duration_text(profile.lifespan_ns)}')
    if profile.liveliness != 'automatic' or profile.liveliness_lease_duration_ns < INFINITE_NS:
        words.append(f'liveliness {profile.liveliness} '
                     f'{_duration_text(profile.liveliness_lease_duration_ns)}')
    return ' '.join(words)


def _size_text(n_bytes: int) -> str:
    for unit, scale in (('GiB', 1 << 30), ('MiB', 1 << 20), ('KiB', 1 << 10)):
        if n_bytes >= scale:
            return f'{n_bytes / scale:.1f} {unit} ({n_bytes} bytes)'
    return f'{n_bytes} bytes'


def _crc_text(info: RecordingInfo) -> str:
    integrity = info.integrity
    if not integrity.ok:
        return info.integrity.line(info.path)
    unchecked = (f', {integrity.chunks_without_crc} of them without a CRC (not checkable)'
                 if integrity.chunks_without_crc else '')
    return (f'ok: {integrity.chunks} chunks pass their CRC and index checks{unchecked}; '
            'summary CRC holds')


def format_info(info: RecordingInfo) -> str:
    """Format the readable table."""
    compressed = info.uncompressed_bytes and info.compressed_bytes != info.uncompressed_bytes
    ratio = (f', {_size_text(info.compressed_bytes)} from '
             f'{_size_text(info.uncompressed_bytes)}' if compressed else '')
    lines = [
        f'Files:        {info.path}',
        f'Size:         {_size_text(info.size_bytes)}',
        f'Storage:      mcap, profile {info.profile!r}, written by {info.library}',
        f'Duration:     {info.duration_s:.9f} s',
    ]
    if info.message_count:
        lines += [f'Start:        {_time_text(info.start_ns)}',
                  f'End:          {_time_text(info.end_ns)}']
    lines += [
        f'Messages:     {info.message_count}',
        f'Compression:  {", ".join(info.compression) or "none"} ({info.chunk_count} chunks'
        f'{ratio})',
        f'Indexed:      {"yes" if info.indexed else "NO"}: {info.index_note}',
        f'CRCs:         {_crc_text(info)}',
        f'Attachments:  {info.attachment_count}',
        f'Topics:       {len(info.topics)}',
    ]
    header = ('topic', 'type', 'count', 'rate (Hz)', 'offered QoS')
    rows = []
    for topic in info.topics:
        count = (str(topic.message_count) if topic.readable_count == topic.message_count
                 else f'{topic.message_count} ({topic.readable_count} readable)')
        offers = ([qos_text(p) for p in topic.offered_qos] or [topic.qos_error or 'none'])
        if topic.message_encoding != 'cdr' or topic.schema_encoding not in ('ros2msg', ''):
            type_name = f'{topic.type_name} [{topic.message_encoding}/{topic.schema_encoding}]'
        else:
            type_name = topic.type_name
        rows.append((topic.topic, type_name, count, topic.rate_text, offers[0]))
        rows += [('', '', '', '', offer) for offer in offers[1:]]
    widths = [max(len(str(r[i])) for r in [header] + rows) for i in range(len(header))]
    for row in [header] + rows:
        lines.append('  ' + '  '.join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip())
    lines.append(f'Metadata:     {len(info.metadata)} records')
    for name, values in info.metadata:
        lines.append(f'  {name}')
        for key, value in values.items():
            one_line = ' '.join(value.split())
            if len(one_line) > METADATA_VALUE_CHARS:
                one_line = one_line[:METADATA_VALUE_CHARS] + f'... ({len(value)} chars)'
            lines.append(f'    {key}: {one_line}')
    lines += [f'note: {note}' for note in info.notes]
    return '\n'.join(lines)


def info_as_dict(info: RecordingInfo) -> dict[str, Any]:
    """Plain values for ``--json`` (times in ns and s, rates in Hz, QoS as rosbag2 writes it)."""
    return {
        'path': str(info.path), 'size_bytes': info.size_bytes, 'profile': info.profile,
        'library': info.library, 'message_count': info.message_count,
        'start_ns': info.start_ns, 'end_ns': info.end_ns, 'duration_s': info.duration_s,
        'compression': list(info.compression), 'chunk_count': info.chunk_count,
        'compressed_bytes': info.compressed_bytes, 'uncompressed_bytes': info.uncompressed_bytes,
        'indexed': info.indexed, 'index_note': info.index_note,
        'integrity': info.integrity.as_dict(), 'attachment_count': info.attachment_count,
        'topics': [{
            'topic': t.topic, 'type': t.type_name, 'message_encoding': t.message_encoding,
            'schema_encoding': t.schema_encoding, 'type_hash': t.type_hash,
            'message_count': t.message_count, 'readable_count': t.readable_count,
            'first_log_time_ns': t.first_log_time_ns, 'last_log_time_ns': t.last_log_time_ns,
            'rate_hz': t.rate_hz, 'rate': t.rate_text,
            'offered_qos_profiles': [profile_to_dict(p) for p in t.offered_qos],
            'qos_error': t.qos_error} for t in info.topics],
        'metadata': [{'name': name, 'values': values} for name, values in info.metadata],
        'notes': list(info.notes),
    }


# ------------------------------------------------------------------------------------ command

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``ved-bridge info``."""
    parser.add_argument('file', type=Path, help='MCAP recording')
    parser.add_argument('--json', action='store_true', help='print JSON instead of the table')


def run(args: argparse.Namespace) -> int:
    """Print the information: 0, 3 for a damaged file (printed), 1 when it cannot be read."""
    try:
        info = recording_info(args.file)
    except RecordingInputError as err:
        print(f'info: {err}', file=sys.stderr)
        return UNREADABLE_EXIT_CODE
    try:
        print(json.dumps(info_as_dict(info), indent=2) if args.json else format_info(info))
        sys.stdout.flush()
    except BrokenPipeError:
        # the reader went away (`info FILE | head -1`): stop quietly, as Unix tools do when
        # SIGPIPE ends them (exit 128 + SIGPIPE); nothing more is written to the closed pipe
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return BROKEN_PIPE_EXIT_CODE
    if not info.integrity.ok:
        print(f'info: {info.integrity.line(args.file)}', file=sys.stderr)
        return DAMAGED_EXIT_CODE
    return 0


def main(argv: Optional[list[str]] = None) -> int:
    """Stand-alone entry point (``python -m ved_bridge_sim.recording.info``)."""
    parser = argparse.ArgumentParser(prog='ved-bridge info', description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
