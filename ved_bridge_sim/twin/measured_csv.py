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
The measured-data CSV: DAQ samples and wheel-detector pulses in one file.

Format (version 1), UTF-8 text::

    # ved-bridge measured v1
    # detector,D1,-150.0            name and chainage [m] (negative: ahead of the span)
    # detector,D2,-50.0             at least two
    # acceleration_axis,up          up (z up, as the ROS topics) or down (the load direction)
    # displacement_axis,up          optional, for disp rows: up (default) or down
    # truth,1,3.0512,0.0612         optional: passage, n0 [Hz], xi_T [-] (emulated data)
    time_s,source,value
    12.000000,acc,0.00123           an accelerometer sample [m/s^2] at the DAQ stamp [s]
    12.000000,disp,-0.000412        optional: a mid-span displacement sample [m], DAQ stamp
    12.731250,D1,1                  a pulse of detector D1 (value ignored)

Comment lines start with ``#``; the header row is required. The ``acc`` rows are in the order
the DAQ took them (their stamps increasing); detector and ``disp`` rows may be anywhere. Any
other ``source`` is an error, as is a time or value beyond its plausibility bound
(:mod:`ved_bridge_sim.physics.plausibility`); every error names the line, the field, the value
and the rule. A row repeated exactly (same stamp, same value) is dropped and counted; the
accelerometer stamps are then checked in file order
(:func:`ved_bridge_sim.physics.stamps.checked_samples`: a step back or forward, a gap, a rate
change, equal stamps with different values) and every fault is kept with the data
(:attr:`MeasuredData.stamp_faults`): the twin refuses the passage it falls in.
Accelerometer (and displacement) stamps and detector pulses may be on different clocks (a
fixed offset, measured by the twin); displacement stamps are on the accelerometer's clock. At
most ``MAX_ROWS`` rows. The ``disp`` source is optional: a file without it is read as before,
and a file written without displacement is byte for byte what the writer wrote before it
existed.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Iterable, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

from .detectors import Detector

from ..physics.plausibility import (MEASURED_ACCELERATION_M_PER_S2, MEASURED_DISPLACEMENT_M,
                                    MEASURED_STAMP_S)
from ..physics.stamps import checked_samples, exact_duplicates, StampFault

MAGIC = '# ved-bridge measured v1'
HEADER = ('time_s', 'source', 'value')
ACCELERATION_SOURCE = 'acc'
DISPLACEMENT_SOURCE = 'disp'
AXES = ('up', 'down')
MAX_ROWS = 20_000_000


@dataclass(frozen=True, eq=False)
class MeasuredData:
    """
    The content of a measured CSV, acceleration positive downwards (the library's sign).

    ``truth`` maps a passage number (from 1) to (n0 [Hz], xi_T [-]) where the file gives it;
    ``displacement_time_s`` [s] and ``displacement_m`` (positive downwards [m]) are empty when
    the file has no ``disp`` rows. ``stamp_faults``: where the accelerometer stamps leave their
    grid, in acquisition order (before the sort); ``duplicates_dropped``: rows repeated exactly.

    """

    detectors: tuple[Detector, ...]
    time_s: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    pulses_s: tuple[NDArray[np.float64], ...]
    truth: dict[int, tuple[float, float]] = field(default_factory=dict)
    displacement_time_s: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    displacement_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    stamp_faults: tuple[StampFault, ...] = ()
    duplicates_dropped: int = 0


def _number(text: str, what: str, where: str, bound=None) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f'{where}: {what} must be a number, got {text!r}') from None
    if not math.isfinite(value):
        raise ValueError(f'{where}: {what} must be finite, got {text!r}')
    if bound is not None:
        try:
            bound.check(value, what)
        except ValueError as err:
            raise ValueError(f'{where}: {err}') from None
    return value


def read_measured_csv(path: str | Path) -> MeasuredData:
    """Read and check a measured CSV (:mod:`this module <.measured>` documents the format)."""
    file = Path(path)
    detectors: list[Detector] = []
    axis = 'up'
    displacement_axis = 'up'
    displacement_times: list[float] = []
    displacements: list[float] = []
    truth: dict[int, tuple[float, float]] = {}
    times: list[float] = []
    values: list[float] = []
    pulses: dict[str, list[float]] = {}
    with file.open(newline='', encoding='utf-8') as stream:
        first = stream.readline().rstrip('\r\n')
        if first.strip() != MAGIC:
            raise ValueError(f'{file}: line 1 must be {MAGIC!r}, got {first[:60]!r}')
        header_seen = False
        for number, row in enumerate(csv.reader(stream), start=2):
            where = f'{file}:{number}'
            if not row or not ''.join(row).strip():
                continue
            if row[0].startswith('#'):
                key = row[0][1:].strip()
                if key == 'detector':
                    if len(row) != 3:
                        raise ValueError(f'{where}: a detector line is "# detector,NAME,'
                                         f'CHAINAGE_M", got {",".join(row)[:80]!r}')
                    name = row[1].strip()
                    if name in (ACCELERATION_SOURCE, DISPLACEMENT_SOURCE) or name in pulses:
                        raise ValueError(f'{where}: detector name {name!r} is reserved or '
                                         'repeated')
                    detectors.append(Detector(name, _number(row[2], 'chainage_m', where)))
                    pulses[name] = []
                elif key == 'acceleration_axis':
                    axis = row[1].strip() if len(row) > 1 else ''
                    if axis not in AXES:
                        raise ValueError(f'{where}: acceleration_axis must be one of {AXES}, '
                                         f'got {axis!r}')
                elif key == 'displacement_axis':
                    displacement_axis = row[1].strip() if len(row) > 1 else ''
                    if displacement_axis not in AXES:
                        raise ValueError(f'{where}: displacement_axis must be one of {AXES}, '
                                         f'got {displacement_axis!r}')
                elif key == 'truth' and len(row) == 4:
                    truth[int(_number(row[1], 'passage', where))] = (
                        _number(row[2], 'n0_hz', where), _number(row[3], 'xi_T', where))
                continue
            if not header_seen:
                if tuple(c.strip() for c in row) != HEADER:
                    raise ValueError(f'{where}: the header must be {",".join(HEADER)}, got '
                                     f'{",".join(row)[:80]!r}')
                header_seen = True
                continue
            if len(row) != 3:
                raise ValueError(f'{where}: expected 3 fields (time_s,source,value), got '
                                 f'{len(row)}')
            if len(times) + len(displacements) + sum(map(len, pulses.values())) >= MAX_ROWS:
                raise ValueError(f'{file}: more than {MAX_ROWS} rows')
            t = _number(row[0], 'time_s', where, MEASURED_STAMP_S)
            source = row[1].strip()
            if source == ACCELERATION_SOURCE:
                times.append(t)
                values.append(_number(row[2], 'value', where,
                                      MEASURED_ACCELERATION_M_PER_S2))
            elif source == DISPLACEMENT_SOURCE:
                displacement_times.append(t)
                displacements.append(_number(row[2], 'value', where,
                                             MEASURED_DISPLACEMENT_M))
            elif source in pulses:
                pulses[source].append(t)
            else:
                raise ValueError(f'{where}: source must be {ACCELERATION_SOURCE!r}, '
                                 f'{DISPLACEMENT_SOURCE!r} or a declared detector '
                                 f'{sorted(pulses)}, got {source[:40]!r}')
    if len(detectors) < 2:
        raise ValueError(f'{file}: at least two "# detector,NAME,CHAINAGE_M" lines are needed, '
                         f'got {len(detectors)}')
    if not header_seen:
        raise ValueError(f'{file}: no header row {",".join(HEADER)}')
    t, a, faults, dropped = checked_samples(
        np.array(times, dtype=float),
        np.array(values, dtype=float) * (-1.0 if axis == 'up' else 1.0))
    td = np.array(displacement_times, dtype=float)
    x = np.array(displacements, dtype=float) * (-1.0 if displacement_axis == 'up' else 1.0)
    repeat_d = exact_duplicates(td, x)
    td, x = td[~repeat_d], x[~repeat_d]
    order_d = np.argsort(td, kind='stable')
    return MeasuredData(tuple(detectors), t, a,
                        tuple(np.sort(np.array(pulses[d.name])) for d in detectors), truth,
                        td[order_d], x[order_d], faults,
                        dropped + int(np.count_nonzero(repeat_d)))


class WrittenPassage(Protocol):
    """
    What the writer stores of a passage (an emulated one: :class:`.emulator.EmulatedPassage`).

    Stamps [s] and samples positive downwards (acceleration [m/s^2], displacement [m], empty
    without a displacement sensor), each detector's pulse times [s], and the truth line's
    n0 [Hz] and xi_T [-].

    """

    time_s: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    pulses_s: tuple[NDArray[np.float64], ...]
    first_frequency_hz: float
    total_damping_ratio: float
    displacement_time_s: NDArray[np.float64]
    displacement_m: NDArray[np.float64]


def write_measured_csv(path: str | Path, detectors: Sequence[Detector],
                       passages: Iterable[WrittenPassage]) -> Path:
    """Write emulated passages in the format (acceleration and displacement z up, truth lines)."""
    file = Path(path)
    passages = list(passages)
    rows: list[tuple[float, str, str]] = []
    for p in passages:
        rows += [(float(t), ACCELERATION_SOURCE, f'{-a:.6g}')
                 for t, a in zip(p.time_s, p.acceleration_m_per_s2)]
        rows += [(float(t), DISPLACEMENT_SOURCE, f'{-x:.6g}')
                 for t, x in zip(p.displacement_time_s, p.displacement_m)]
        for d, times in zip(detectors, p.pulses_s):
            rows += [(float(t), d.name, '1') for t in times]
    rows.sort(key=lambda r: r[0])
    with file.open('w', newline='', encoding='utf-8') as stream:
        stream.write(MAGIC + '\n')
        for d in detectors:
            stream.write(f'# detector,{d.name},{d.chainage_m!r}\n')
        stream.write('# acceleration_axis,up\n')
        if any(p.displacement_m.size for p in passages):
            stream.write('# displacement_axis,up\n')
        for k, p in enumerate(passages, start=1):
            stream.write(f'# truth,{k},{p.first_frequency_hz:.8g},{p.total_damping_ratio:.8g}\n')
        writer = csv.writer(stream, lineterminator='\n')
        writer.writerow(HEADER)
        for t, source, value in rows:
            writer.writerow((f'{t:.6f}', source, value))
    return file
