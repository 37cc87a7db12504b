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
``ved-bridge report FILE``: summary table, plots and CSV of a recorded run (no rclpy).

Decodes the suite's topics (docs/ARCHITECTURE.md) with ``mcap_ros2`` from the schemas stored in
the file, so it works on recordings made by other tools (rosbag2, Foxglove) that use the same
topics and types. Passages come from ``/train/passage`` (else from the peaks or verdicts, else
the whole stream is one passage); each sample belongs to the passage whose first axle entered
last before it.

Written to ``<stem>_report/`` next to the file: ``summary.csv`` and ``summary.md`` (per passage:
train, speed, axles announced / received / late, peak acceleration and displacement with their
times from the streams, the simulator's exact peaks, limits, margins, the monitor's verdict and
the verdict of the recorded streams), ``passage_<n>.png`` (acceleration and displacement vs time
with the limit lines and the monitor's alarm state), ``peaks.png`` (peak vs passage), one CSV
per stream and ``summary.json`` (the rows, the notes and the file's integrity).

A passage must be covered by both streams from its first entry to its last exit plus the free
vibration: samples missing at its start, its end or in gaps are lost, and such a passage is
``incomplete`` from the streams. A file with damaged chunks is read without them
(:func:`.reading.open_recording`) and the report says it is damaged. Everything is written to
a staging folder first and moved in, so a full disk leaves no partial report.

A recording of the twin (docs/TWIN.md: ``/twin/passage``, the damper health on
``/diagnostics``, the measured and predicted streams) adds ``twin.md`` / the twin table in
``summary.md`` (one row per passage: train, speed, n0 and xi_T with 1-sigma, the truth of an
emulated campaign, the tracked estimates, the added-damping loss, the health level, the
residuals and the predicted compliance), ``twin_passages.csv`` (the ``ved-bridge identify``
columns), ``twin_trend.png`` (n0 and xi_T with the design and the truth) and
``measured.csv`` / ``predicted.csv``; a file with only the twin's topics is reported as such.

This module writes the folder and is the command; the file is decoded by :mod:`.decoding`,
analysed by :mod:`.summary` and plotted by :mod:`.plots`.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
from dataclasses import dataclass
import json
import math
import os
from pathlib import Path
import shutil
import sys
from typing import Any, Optional

from . import suite
from .decoding import load_run, RecordedPassage, RunData, Stream  # noqa: F401
from .errors import RecordingInputError, ReportWriteError  # noqa: F401
from .reading import open_recording
from .report_plots import write_plots
from .span_summary import format_span_table, span_rows
from .summary import (deck_extent, DeckExtent, DEFAULT_ACCELERATION_LIMIT,  # noqa: F401
                      DEFAULT_LATE_THRESHOLD_S, format_table, PassageSummary,
                      simulator_notes, summarise)
from .twin_summary import (design_values, format_twin_table, plot_trend, REPORT_COLUMNS,
                           twin_rows)

from ..contract import LEVEL_NAMES, NS_PER_S

NS = NS_PER_S  # the name demo.py imports
DAMAGED_EXIT_CODE = 3  # the report was written, from a file with damaged chunks dropped


def _write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> None:
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        writer.writerows(rows)


def write_csv_exports(run: RunData, rows: list[PassageSummary], folder: Path) -> list[Path]:
    """One CSV per stream plus summary.csv; returns the paths."""
    out = []
    for name, stream, column in (('acceleration', run.acceleration, 'acceleration_z_m_per_s2'),
                                 ('displacement', run.displacement, 'displacement_z_m')):
        path = folder / f'{name}.csv'
        _write_csv(path, ['stamp_s', 'log_time_s', column],
                   [[s / NS_PER_S, lg / NS_PER_S, v] for s, lg, v in
                    zip(stream.stamp_ns, stream.log_ns, stream.value)])
        out.append(path)
    path = folder / 'axle_events.csv'
    _write_csv(path, ['stamp_s', 'log_time_s', 'axle', 'speed_m_per_s', 'load_n'],
               [[e['stamp_ns'] / NS_PER_S, e['log_ns'] / NS_PER_S, e['name'], e['speed_m_per_s'],
                 e['load_n']] for e in run.axle_events])
    out.append(path)
    path = folder / 'passages.csv'
    _write_csv(path, ['first_entry_s', 'train', 'axle_count', 'speed_m_per_s'],
               [[p.first_entry_ns / NS_PER_S, p.train, p.axle_count, p.speed_m_per_s]
                for p in run.passages])
    out.append(path)
    for name, entries in (('passage_peaks', run.peaks), ('verdicts', run.verdicts)):
        keys = sorted({k for e in entries for k in e if not k.startswith('_')})
        path = folder / f'{name}.csv'
        _write_csv(path, ['stamp_s', 'level'] + keys,
                   [[e['_stamp_ns'] / NS_PER_S, LEVEL_NAMES.get(e['_level'], e['_level'])]
                    + [e.get(k, '') for k in keys] for e in entries])
        out.append(path)
    path = folder / 'diagnostics.csv'
    _write_csv(path, ['stamp_s', 'log_time_s', 'name', 'level', 'message'],
               [[d['stamp_ns'] / NS_PER_S, d['log_ns'] / NS_PER_S, d['name'],
                 LEVEL_NAMES.get(d['level'], d['level']), d['message']]
                for d in run.diagnostics])
    out.append(path)
    path = folder / 'summary.csv'
    fields = list(PassageSummary.__dataclass_fields__)
    _write_csv(path, fields, [[getattr(r, f) for f in fields] for r in rows])
    out.append(path)
    return out


@dataclass
class ReportResult:
    """What :func:`make_report` wrote."""

    folder: Path
    rows: list[PassageSummary]
    table: str
    files: list[Path]
    notes: list[str]
    integrity: Any = None


def make_report(path: Path, output_dir: Optional[Path] = None,
                acceleration_limit: Optional[float] = None,
                displacement_limit: Optional[float] = None,
                late_threshold_s: Optional[float] = None, plots: bool = True) -> ReportResult:
    """
    Read a recording and write the report folder.

    Raises
    ------
    RecordingInputError
        Bad file (not MCAP, truncated, no summary, empty) or no suite stream in it.

    """
    path = Path(path)
    for name, value, low in (('acceleration limit (m/s^2)', acceleration_limit, 'gt'),
                             ('displacement limit (m)', displacement_limit, 'gt'),
                             ('late threshold (s)', late_threshold_s, 'ge')):
        if value is not None and not (math.isfinite(value) and (
                value > 0.0 if low == 'gt' else value >= 0.0)):
            rule = '> 0' if low == 'gt' else '>= 0'
            raise ValueError(f'{name} must be finite and {rule}, got {value!r}')
    with open_recording(path) as recording:
        run = load_run(recording)
        integrity = recording.integrity
    notes = [] if integrity.ok else [integrity.line(path)]
    if integrity.chunks_without_crc:
        notes.append(f'{integrity.chunks_without_crc} of {integrity.chunks} chunks have no CRC '
                     '(written without one): their data cannot be checked')
    notes += [f'ignored {t}: {why}' for t, why in sorted(run.ignored_topics.items())]
    notes += [f'could not decode {t}: {why}' for t, why in sorted(run.errors.items())]
    notes += simulator_notes(run)
    notes += [f'parameter changed at {c["stamp_ns"] / NS_PER_S:.3f} s: {c["node"]} {c["name"]} = '
              f'{c["value"]!r}' for c in run.parameter_changes]
    twin = twin_rows(run)
    if not (run.has_suite_streams or twin):
        found = ', '.join(f'{t} ({n})' for t, n in sorted(run.counts.items())) or 'none'
        raise RecordingInputError(
            f'{path}: no acceleration, displacement, peaks or verdict messages of the suite '
            f'(topics {suite.ACCELERATION}, {suite.DISPLACEMENT}, {suite.VERDICT} with their '
            f'contract types) and no twin passage ({suite.TWIN_PASSAGE}); topics found: '
            f'{found}' + (f'; {"; ".join(notes)}' if notes else ''))
    rows = (summarise(run, acceleration_limit, displacement_limit, late_threshold_s,
                      integrity.damaged_spans_ns) if run.has_suite_streams else [])
    notes += _twin_notes(run, twin)
    for row in rows:
        if row.stream_incomplete_reason:
            notes.append(f'passage {row.index}: streams incomplete: '
                         f'{row.stream_incomplete_reason}')
        if row.monitor_incomplete_reason:
            notes.append(f'passage {row.index}: monitor {row.monitor_verdict}: '
                         f'{row.monitor_incomplete_reason}')
    folder = Path(output_dir) if output_dir else path.with_name(f'{path.stem}_report')
    tables = ([format_table(rows)] if run.has_suite_streams else []) + (
        ['## Twin passages', '', format_twin_table(twin)] if twin else [])
    table = '\n\n'.join(t for t in tables if t != '') if twin else tables[0]
    spans = span_rows(run)          # a viaduct: one row per passage and span
    if spans:
        table += '\n\n## Spans\n\n' + format_span_table(spans)
        notes.append(f'a viaduct of {max(r.span for r in spans)} spans: the passage table is '
                     f"span 1's streams and peaks, its monitor verdict the passage's over "
                     f'every span (Spans: each span against its own limits)')
    with _AtomicFolder(folder) as staging:
        files = write_csv_exports(run, rows, staging) if run.has_suite_streams else []
        if plots and run.has_suite_streams:
            files += write_plots(run, rows, staging)
        if twin:
            files += _write_twin(run, twin, staging, plots)
        summary_md = staging / 'summary.md'
        summary_md.write_text('\n'.join(_summary_header(path, run, integrity) + [table, '']
                                        + [f'- {n}' for n in notes]) + '\n')
        summary_json = staging / 'summary.json'
        summary_json.write_text(json.dumps(_json_safe({
            'file': str(path), 'integrity': integrity.as_dict(), 'notes': notes,
            'passages': [dataclasses.asdict(r) for r in rows],
            'twin_passages': [dict(zip(REPORT_COLUMNS, r)) for r in twin]}
            | ({'spans': [dataclasses.asdict(r) for r in spans]} if spans else {})),
            indent=1) + '\n')
        files += [summary_md, summary_json]
    files = [folder / f.name for f in files]
    return ReportResult(folder, rows, table, files, notes, integrity)


def _twin_notes(run: RunData, twin: list[tuple]) -> list[str]:
    """Say what the twin's counters say about the recording (lost or rejected input, timing)."""
    from .. import contract as c
    from .decoding import float_or_nan
    from .twin_summary import twin_health

    if not twin:
        return []
    notes = []
    health = twin_health(run)
    last = health[-1]['values'] if health else {}
    recorded = len(run.measured.value)
    received = last.get(c.SAMPLES_RECEIVED_KEY, '?')
    emulator = [d for d in run.diagnostics if d['name'] == c.EMULATOR_STATUS_NAME]
    sent = emulator[-1]['values'].get(c.SAMPLES_PUBLISHED_KEY, '?') if emulator else None
    counts = {str(recorded), received} | ({sent} if sent is not None else set())
    notes.append(('twin: ' if len(counts) == 1 else 'twin: SAMPLES DIFFER: ')
                 + (f'{sent} measured samples sent by the emulator, ' if sent else '')
                 + f'{received} received by the twin, {recorded} recorded')
    for row in twin:
        if row[8] != 'identified' or row[2] != 'ok':
            notes.append(f'twin passage {row[0]}: train {row[2]}, fit {row[8]}'
                         + (f': {row[18]}' if row[18] else ''))
    if last:
        longest = float_or_nan(last.get(c.LONGEST_CALLBACK_KEY))
        notes.append(f'twin: longest callback {longest:.4f} '
                     f's (CPU {float_or_nan(last.get(c.LONGEST_CALLBACK_CPU_KEY)):.4f} s), '
                     f'largest sample lag {float_or_nan(last.get(c.LARGEST_SAMPLE_LAG_KEY)):.4f} s'
                     f'; final health {c.LEVEL_NAMES.get(health[-1]["level"], "?")}: '
                     f'{health[-1]["message"]}')
    return notes


def _write_twin(run: RunData, twin: list[tuple], folder: Path, plots: bool) -> list[Path]:
    """twin_passages.csv, twin.md, measured.csv, predicted.csv and the trend plot."""
    out = []
    path = folder / 'twin_passages.csv'
    _write_csv(path, list(REPORT_COLUMNS), [list(r) for r in twin])
    out.append(path)
    for name, stream in (('measured', run.measured), ('predicted', run.predicted)):
        path = folder / f'{name}.csv'
        _write_csv(path, ['stamp_s', 'log_time_s', 'acceleration_z_m_per_s2'],
                   [[st / NS_PER_S, lg / NS_PER_S, v] for st, lg, v in
                    zip(stream.stamp_ns, stream.log_ns, stream.value)])
        out.append(path)
    path = folder / 'twin.md'
    path.write_text('# Twin passages\n\n' + format_twin_table(twin) + '\n')
    out.append(path)
    if plots:
        n0, xi = design_values(run)
        out.append(plot_trend(twin, n0, xi, folder / 'twin_trend.png',
                              'twin: identified, tracked, design and truth per passage'))
    return out


def _json_safe(value: Any) -> Any:
    """Replace NaN and infinities by null (JSON has none)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


class _AtomicFolder:
    """
    Write a report into a hidden staging folder next to ``folder``, then move each file in.

    Renames: no space needed. On any error the staging folder is removed, and the error is
    raised as :class:`ReportWriteError` naming the file, so no partial output is left.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.staging = folder.with_name(f'.{folder.name}.tmp-{os.getpid()}')

    def __enter__(self) -> Path:
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            self.staging.mkdir()
        except OSError as err:
            raise ReportWriteError(f'cannot write the report to {err.filename or self.folder}'
                                   f': {err.strerror}') from None
        return self.staging

    def __exit__(self, kind, error, _traceback) -> bool:
        try:
            if kind is None:
                for item in sorted(self.staging.iterdir()):
                    os.replace(item, self.folder / item.name)
        except OSError as err:
            error = err
        finally:
            shutil.rmtree(self.staging, ignore_errors=True)
        if isinstance(error, OSError):
            raise ReportWriteError(f'cannot write the report file '
                                   f'{error.filename or self.folder}: {error.strerror or error}; '
                                   'nothing was written') from None
        return False


def _summary_header(path: Path, run: RunData, integrity: Any) -> list[str]:
    header = [f'# Report of {path.name}', '']
    if not integrity.ok:
        header += [f'**DAMAGED FILE**: {integrity.line(path.name)}', '']
    provenance = run.metadata.get(suite.PROVENANCE_RECORD, {})
    if provenance:
        header += [f'Recorded {provenance.get("start_time_utc", "?")} on '
                   f'{provenance.get("host", "?")} with ved_bridge_sim '
                   f'{provenance.get("package_version", "?")}; run configuration SHA-256 '
                   f'{provenance.get("run_config_sha256", "?")[:16]}...', '']
    return header


# ------------------------------------------------------------------------------------ command

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``ved-bridge report``."""
    parser.add_argument('file', type=Path, help="MCAP recording of the suite's topics")
    parser.add_argument('-o', '--output-dir', type=Path, default=None,
                        help='report folder (default: <stem>_report next to the file)')
    parser.add_argument('--acceleration-limit', type=float, default=None,
                        help="limit in m/s^2 (default: the monitor's, else 3.5)")
    parser.add_argument('--displacement-limit', type=float, default=None,
                        help="limit in m (default: the monitor's, else none)")
    parser.add_argument('--late-threshold', type=float, default=None, metavar='SECONDS',
                        help='an axle event recorded later than this after its stamp is late '
                             "(default: the simulator's latency budget, else 0.2)")
    parser.add_argument('--no-plots', action='store_true', help='tables and CSV only')


def run(args: argparse.Namespace) -> int:
    """Run ``ved-bridge report``: 0 when the report was written, 1 for a bad file."""
    try:
        result = make_report(args.file, args.output_dir, args.acceleration_limit,
                             args.displacement_limit, args.late_threshold, not args.no_plots)
    except ValueError as err:
        print(f'report: {err}', file=sys.stderr)
        return 2
    except RecordingInputError as err:
        print(f'report: {err}', file=sys.stderr)
        return 1
    print(result.table)
    for note in result.notes:
        print(f'note: {note}')
    print(f'report: {result.folder}')
    for path in result.files:
        if path.suffix == '.png':
            print(f'  plot: {path}')
    if not result.integrity.ok:
        print(f'report: {result.integrity.line(args.file)}', file=sys.stderr)
        return DAMAGED_EXIT_CODE
    return 0


def main(argv: Optional[list[str]] = None) -> int:
    """Stand-alone entry point (``python -m ved_bridge_sim.recording.report``)."""
    parser = argparse.ArgumentParser(prog='ved-bridge report', description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
