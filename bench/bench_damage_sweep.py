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
One damaged byte anywhere in a recording: what every reader does with it.

Writes a small twin recording with the package's writer (two emulated passages of bridge 2
as the measured ``sensor_msgs/Imu`` and the ``sensor_msgs/TimeReference`` pulses, the twin's
parameters as the recorder stores them, chunks of 16 KiB), then, for each of ``--positions``
positions spread over the file (and the first bytes of its Header, a Schema, a Channel, a
Metadata record, a Chunk, a Message Index, the Data End, every summary record and the
Footer), flips that byte (XOR 0xFF) and runs ``info``, ``report``, ``identify`` and ``recover``
through ``ved-bridge`` in this process, and ``play``'s check of the file (the player opens it
with the same ``open_recording`` and refuses (exit 1), or plays what is intact after naming
the damage (exit 3); it is a ROS node, not started here). ``--truncate`` also cuts the file
at every record boundary. Prints the count of positions per reader and outcome:

- ``refused``: exit 1 or 2 with one line, nothing read;
- ``named``: the damage named (exit 3, ``DAMAGED``; for ``recover`` the damaged records
  listed), what was dropped said;
- ``SILENT``: exit 0 as if the file were whole (the failure this bench looks for);
- ``TRACEBACK``: the reader crashed.

``python bench/bench_damage_sweep.py`` (2.5-3 minutes here; ``--positions 40`` for a quick
look). With ``PYTHONPATH`` at another checkout it measures that code (the figures before a fix).
"""

from __future__ import annotations

import argparse
from collections import Counter
import contextlib
import io
import json
from pathlib import Path
import sys
import tempfile
import time
from typing import Callable, Optional

import numpy as np


def write_twin_recording(path: Path, chunk_size_bytes: int = 16 * 1024,
                         change_stamps: Optional[Callable[[np.ndarray], np.ndarray]] = None
                         ) -> Path:
    """
    Two emulated passages of bridge 2 as a twin recording (the package's writer).

    ``change_stamps`` maps the accelerometer stamps of all passages [s] to the stamps written
    in the messages (a DAQ clock that steps); the messages keep their order and log times.
    """
    from rclpy.serialization import serialize_message

    from ved_bridge_sim import contract as c
    from ved_bridge_sim.contract import layouts, s_to_ns
    from ved_bridge_sim.nodes import conversions as conv
    from ved_bridge_sim.physics.scenario import paper_scenario
    from ved_bridge_sim.physics.trains import hslm_a
    from ved_bridge_sim.recording.schemas import message_schema
    from ved_bridge_sim.recording.suite import NODE_PARAMETERS_RECORD
    from ved_bridge_sim.recording.writer import McapRecordingWriter
    from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS, emulate_campaign, SensorModel

    scenario = paper_scenario('paper_bridge_2', True, 'consistent', 1, True)
    passages = emulate_campaign(scenario, [hslm_a('A8'), hslm_a('A5')],
                                [300 / 3.6, 250 / 3.6], [1.0, 0.8],
                                SensorModel(200.0, 0.02, dropout_fraction=0.01), seed=2,
                                gap_s=4.0)
    writer = McapRecordingWriter(path, fsync=False, chunk_size_bytes=chunk_size_bytes)
    writer.start()
    twin = {'detector_names': [d.name for d in DEFAULT_DETECTORS],
            'detector_chainages_m': [d.chainage_m for d in DEFAULT_DETECTORS],
            'clock_offset_s': 0.0, 'quiet_s': 2.0, 'acceleration_axis': 'z',
            'scenario_file': 'paper_bridge_2'}
    writer.add_metadata(NODE_PARAMETERS_RECORD, {
        'node': f'/{c.TWIN_NODE}', 'parameters_json': json.dumps(twin, sort_keys=True)})
    channels = {}
    for topic in (c.MEASURED_ACCELERATION, c.WHEEL_DETECTORS, c.TWIN_PASSAGE):
        schema = message_schema(topic.type_name)
        channels[topic.name] = writer.add_channel(topic.name, writer.add_schema(schema),
                                                  [topic.qos], schema.type_hash)
    events = []
    times = np.concatenate([p.time_s for p in passages])
    stamped = times if change_stamps is None else np.asarray(change_stamps(times), float)
    samples = np.concatenate([p.acceleration_m_per_s2 for p in passages])
    events += [(int(round(t * 1e9)), 0, stamp, a)
               for t, stamp, a in zip(times, stamped, samples)]
    for k, p in enumerate(passages, start=1):   # the twin's status after each passage
        values = {c.TWIN_PASSAGE_KEY: str(k), c.TRAIN_KEY: p.train.name,
                  c.SPEED_KEY: p.speed_m_per_s * 3.6, c.FIRST_FREQUENCY_KEY: p.first_frequency_hz,
                  c.DAMPING_RATIO_KEY: p.total_damping_ratio, c.FIT_STATUS_KEY: 'identified'}
        events.append((int(round(p.time_s[-1] * 1e9)) + 1, 2, p.time_s[-1], values))
        for d, pulses in zip(DEFAULT_DETECTORS, p.pulses_s):
            events += [(int(round(t * 1e9)), 1, t, d.name) for t in pulses]
    for stamp_ns, kind, t, value in sorted(events):
        if kind == 0:
            topic, msg = c.MEASURED_ACCELERATION.name, conv.acceleration_msg(
                s_to_ns(t), value, c.ACCELEROMETER_FRAME)
        elif kind == 2:
            topic, msg = c.TWIN_PASSAGE.name, conv.status_msg([layouts.status_report(
                c.TWIN_PASSAGE_STATUS_NAME, 'OK', f'passage {value[c.TWIN_PASSAGE_KEY]}', value,
                c.TWIN_NODE)], stamp_ns)
        else:
            topic, msg = c.WHEEL_DETECTORS.name, conv.pulse_msg(value, s_to_ns(t), stamp_ns)
        writer.add_message(channels[topic], stamp_ns + 1_000_000, serialize_message(msg),
                           stamp_ns)
    writer.finish()
    return path


def record_starts(data: bytes) -> list[tuple[int, int]]:
    """(offset, opcode) of every record of the file (data section and summary), in order."""
    out, offset = [], 8
    end = len(data) - 8
    while offset + 9 <= end:
        opcode = data[offset]
        out.append((offset, opcode))
        offset += 9 + int.from_bytes(data[offset + 1:offset + 9], 'little')
    return out


def positions(data: bytes, count: int) -> list[int]:
    """``count`` positions spread evenly over the file, and a few inside every kind of record."""
    spread = {int(x) for x in np.linspace(0, len(data) - 1, count)}
    first_of_kind: dict[int, list[int]] = {}
    for offset, opcode in record_starts(data):
        first_of_kind.setdefault(opcode, []).append(offset)
    for opcode, offsets in first_of_kind.items():
        for offset in offsets[:2] + offsets[-1:]:
            spread.update(o for o in (offset, offset + 3, offset + 9, offset + 12, offset + 20)
                          if o < len(data))
    return sorted(spread)


def _cli(argv: list[str]) -> tuple[int, str]:
    from ved_bridge_sim import cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(argv)
        except Exception as error:  # noqa: B902 (a traceback is an outcome counted here)
            return -1, f'Traceback: {type(error).__name__}: {error}'
    return code, out.getvalue() + err.getvalue()


def _exit_outcome(code: int, text: str) -> str:
    if code == -1:
        return 'TRACEBACK'
    if code == 0:
        return 'SILENT'
    if code == 3 and 'DAMAGED' in text:
        return 'named'
    if code in (1, 2) and 'Traceback' not in text:
        return 'refused'
    return f'exit {code}'


def outcomes(path: Path, work: Path, readers: tuple[str, ...]) -> dict[str, str]:
    """Return the outcome of every reader on one file."""
    from ved_bridge_sim.recording.errors import RecordingInputError
    from ved_bridge_sim.recording.reading import open_recording

    result = {}
    if 'info' in readers:
        result['info'] = _exit_outcome(*_cli(['info', str(path)]))
    if 'report' in readers:
        result['report'] = _exit_outcome(*_cli(['report', str(path), '--no-plots', '-o',
                                                str(work / 'report')]))
    if 'identify' in readers:
        code, text = _cli(['identify', str(path), '--no-plots', '--no-compliance', '--out',
                           str(work / 'identify')])
        result['identify'] = 'refused' if code == 2 else _exit_outcome(code, text)
    if 'play' in readers:
        try:
            with open_recording(path) as recording:
                result['play'] = 'named' if not recording.integrity.ok else 'SILENT'
                list(recording.reader.iter_messages())   # what the player replays
        except RecordingInputError:
            result['play'] = 'refused'
        except Exception:  # noqa: B902 (a traceback is an outcome counted here)
            result['play'] = 'TRACEBACK'
    if 'recover' in readers:
        code, text = _cli(['recover', str(path), '-o', str(work / 'recovered.mcap'),
                           '--overwrite'])
        if code == 0 and 'nothing to recover' in text:
            result['recover'] = 'SILENT'
        elif code == 0 and ('damaged record' in text or 'scan stopped' in text):
            result['recover'] = 'named'
        else:
            result['recover'] = ('refused' if code == 1 else 'TRACEBACK' if code == -1
                                 else f'exit {code}')
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--positions', type=int, default=200)
    parser.add_argument('--truncate', action='store_true',
                        help='also cut the file at every record boundary')
    parser.add_argument('--readers', default='info,report,identify,play,recover')
    args = parser.parse_args(argv)
    readers = tuple(args.readers.split(','))
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        good = write_twin_recording(work / 'twin.mcap')
        data = good.read_bytes()
        intact = outcomes(good, work, readers)
        if set(intact.values()) != {'SILENT'}:   # exit 0 on the intact file, every reader
            raise SystemExit(f'the intact recording is not read as intact: {intact}')
        where = positions(data, args.positions)
        counts: dict[str, Counter] = {r: Counter() for r in readers}
        silent: dict[str, list[int]] = {r: [] for r in readers}
        damaged = work / 'damaged.mcap'
        for at in where:
            flipped = bytearray(data)
            flipped[at] ^= 0xFF
            damaged.write_bytes(bytes(flipped))
            for reader, outcome in outcomes(damaged, work, readers).items():
                counts[reader][outcome] += 1
                if outcome == 'SILENT':
                    silent[reader].append(at)
        print(f'{len(where)} flipped bytes over a {len(data)}-byte twin recording '
              f'({len(record_starts(data))} records)')
        for reader in readers:
            line = ', '.join(f'{k} {v}' for k, v in sorted(counts[reader].items()))
            print(f'  {reader:<9} {line}' + (f'  (SILENT at bytes {silent[reader][:8]}'
                                             f'{" ..." if len(silent[reader]) > 8 else ""})'
                                             if silent[reader] else ''))
        if args.truncate:
            cuts = [offset for offset, _ in record_starts(data)] + [len(data) - 8]
            counts = {r: Counter() for r in readers}
            for at in cuts:
                damaged.write_bytes(data[:at])
                for reader, outcome in outcomes(damaged, work, readers).items():
                    counts[reader][outcome] += 1
            print(f'{len(cuts)} cuts at record boundaries')
            for reader in readers:
                line = ', '.join(f'{k} {v}' for k, v in sorted(counts[reader].items()))
                print(f'  {reader:<9} {line}')
    print(f'{time.monotonic() - started:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
