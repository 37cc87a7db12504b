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
Trains as sequences of moving axle loads.

The ten HSLM-A universal trains of EN 1991-2 6.4.6.1.1 (Figure 6.12, Table 6.3) are built from
their parameters (N, D, d, P); HSLM-B (6.4.6.1.1(4), Figure 6.13) from its N point forces of
170 kN at a uniform spacing d; real trains ship as train files in ``ved_bridge_sim/data/trains``
(their source in each header) and are selected by name; user trains come from YAML or CSV files.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
import math
from pathlib import Path
import re
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .plausibility import AXLE_COUNT, AXLE_LOAD_N, AXLE_OFFSET_M, short, TRAIN_NAME_CHARS

# EN 1991-2 Table 6.3: number of intermediate coaches N, coach length D [m],
# bogie axle spacing d [m], point force P [N].
HSLM_A_PARAMETERS: dict[str, tuple[int, float, float, float]] = {
    'HSLM-A1': (18, 18.0, 2.0, 170e3),
    'HSLM-A2': (17, 19.0, 3.5, 200e3),
    'HSLM-A3': (16, 20.0, 2.0, 180e3),
    'HSLM-A4': (15, 21.0, 3.0, 190e3),
    'HSLM-A5': (14, 22.0, 2.0, 170e3),
    'HSLM-A6': (13, 23.0, 2.0, 180e3),
    'HSLM-A7': (13, 24.0, 2.0, 190e3),
    'HSLM-A8': (12, 25.0, 2.5, 190e3),
    'HSLM-A9': (11, 26.0, 2.0, 210e3),
    'HSLM-A10': (11, 27.0, 2.0, 210e3),
}
HSLM_A_NAMES: tuple[str, ...] = tuple(HSLM_A_PARAMETERS)

POWER_CAR_AXLES_M = (0.0, 3.0, 14.0, 17.0)   # 3 - 11 - 3 m
POWER_CAR_TO_END_COACH_M = 3.525

# EN 1991-2 6.4.6.1.1(4), Figure 6.13: HSLM-B is N point forces of 170 kN at a uniform spacing
# d; the figure gives N and d as functions of the span L < 7 m on axes N = 10..20 and
# d = 2.5..3.5 m (the ends of the axes, read exactly). The curves inside are not read here
# (docs/VALIDATION.md): a sweep covers the whole family of the axes instead.
HSLM_B_POINT_FORCE_N = 170e3
HSLM_B_COUNTS = tuple(range(10, 21))
HSLM_B_SPACING_RANGE_M = (2.5, 3.5)
HSLM_B_SPACING_STEP_M = 0.1
# EN 1991-2 Table 6.4: HSLM-A for simply supported spans L >= 7 m, HSLM-B for L < 7 m
HSLM_B_SPAN_LIMIT_M = 7.0
STANDARD_SETS = ('auto', 'hslm-a', 'hslm-b', 'both')
DATA_TRAINS_DIR = Path(__file__).resolve().parents[1] / 'data' / 'trains'


@dataclass(frozen=True, eq=False)
class Train:
    """
    A train: axle loads at fixed offsets behind the first axle.

    Parameters
    ----------
    name : str
        Display name, e.g. ``'HSLM-A8'``.
    axle_offsets_m : array_like
        Distance of each axle behind the first one [m], non-decreasing, first one 0.
    axle_loads_n : array_like
        Vertical load of each axle [N], positive and finite.
    coach_length_m : float, optional
        Regular spacing D of the axle groups [m], used for resonance speeds v = n0 D / i.
    source : str, optional
        Where the train comes from (a clause, a file, a publication).
    patch_length_m : float, optional
        Each load spread uniformly over this length of deck [m], starting at its offset (the
        ballast spreading of :mod:`.track`); 0 (default): point loads. The solver treats a
        patch exactly (:func:`.solver.event_sequence`).

    """

    name: str
    axle_offsets_m: NDArray[np.float64]
    axle_loads_n: NDArray[np.float64]
    coach_length_m: Optional[float] = None
    source: str = field(default='', compare=False)
    patch_length_m: float = 0.0

    def __post_init__(self) -> None:
        offsets = np.array(self.axle_offsets_m, dtype=float).ravel()
        loads = np.array(self.axle_loads_n, dtype=float).ravel()
        if offsets.size == 0:
            raise ValueError(f'train {self.name!r}: at least one axle is needed, got none')
        if offsets.shape != loads.shape:
            raise ValueError(
                f'train {self.name!r}: {offsets.size} axle offsets but {loads.size} axle loads')
        if not np.all(np.isfinite(offsets)):
            raise ValueError(f'train {self.name!r}: axle_offsets_m must be finite, got {offsets}')
        bad = np.flatnonzero(~(np.isfinite(loads) & (loads > 0.0)))
        if bad.size:
            raise ValueError(
                f'train {self.name!r}: axle_loads_n must be positive and finite; axle '
                f'{int(bad[0]) + 1} has {loads[bad[0]]!r} N')
        steps = np.diff(offsets)
        if np.any(steps < 0.0):
            k = int(np.flatnonzero(steps < 0.0)[0])
            raise ValueError(
                f'train {self.name!r}: axle_offsets_m must be non-decreasing; axle {k + 2} at '
                f'{offsets[k + 1]!r} m is ahead of axle {k + 1} at {offsets[k]!r} m')
        if offsets[0] != 0.0:
            offsets = offsets - offsets[0]
        if self.coach_length_m is not None and not (
                math.isfinite(self.coach_length_m) and self.coach_length_m > 0.0):
            raise ValueError(
                f'train {self.name!r}: coach_length_m must be positive, '
                f'got {self.coach_length_m!r}')
        if not (math.isfinite(self.patch_length_m) and self.patch_length_m >= 0.0):
            raise ValueError(
                f'train {self.name!r}: patch_length_m must be finite and >= 0, '
                f'got {self.patch_length_m!r}')
        offsets.setflags(write=False)
        loads.setflags(write=False)
        object.__setattr__(self, 'axle_offsets_m', offsets)
        object.__setattr__(self, 'axle_loads_n', loads)

    @property
    def n_axles(self) -> int:
        """Return the number of axles."""
        return int(self.axle_offsets_m.size)

    @property
    def length_m(self) -> float:
        """Distance from the first to the last axle [m]."""
        return float(self.axle_offsets_m[-1])

    @property
    def total_load_n(self) -> float:
        """Sum of the axle loads [N]."""
        return float(self.axle_loads_n.sum())


def hslm_a_axle_offsets_m(
        n_coaches: int, coach_length_m: float, bogie_axle_spacing_m: float) -> NDArray[np.float64]:
    """
    Axle offsets of an HSLM-A train behind its first axle [m].

    Notes
    -----
    EN 1991-2 Figure 6.12: power car 3 - 11 - 3 m, 3.525 m to the end coach, its own bogie (d),
    then D - 1.5 d - 3.525 / 2 to the first of N + 1 articulated bogies at pitch D (axles d
    apart); the rear is the mirror image. 2 (N + 1) + 12 axles in all.

    """
    big_d, small_d = coach_length_m, bogie_axle_spacing_m
    front = list(POWER_CAR_AXLES_M)
    x = front[-1] + POWER_CAR_TO_END_COACH_M
    front += [x, x + small_d]
    first_bogie = x + small_d + big_d - 1.5 * small_d - POWER_CAR_TO_END_COACH_M / 2.0
    articulated = []
    for j in range(n_coaches + 1):
        start = first_bogie + j * big_d
        articulated += [start, start + small_d]
    last = articulated[-1]
    gap = big_d - 1.5 * small_d - POWER_CAR_TO_END_COACH_M / 2.0
    rear_coach = [last + gap, last + gap + small_d]
    y = rear_coach[-1] + POWER_CAR_TO_END_COACH_M
    rear = [y + a for a in POWER_CAR_AXLES_M]
    return np.array(front + articulated + rear_coach + rear, dtype=float)


def hslm_a(name: str | int) -> Train:
    """
    One of the HSLM-A universal trains (EN 1991-2 6.4.6.1.1, Table 6.3).

    Parameters
    ----------
    name : str or int
        ``'HSLM-A8'``, ``'A8'``, ``'a8'`` or ``8``.

    """
    key = _hslm_key(name)
    if key not in HSLM_A_PARAMETERS:
        raise ValueError(
            f'unknown train {name!r}: expected one of {", ".join(HSLM_A_NAMES)} or a train file')
    n_coaches, big_d, small_d, load = HSLM_A_PARAMETERS[key]
    offsets = hslm_a_axle_offsets_m(n_coaches, big_d, small_d)
    return Train(key, offsets, np.full(offsets.size, load), coach_length_m=big_d,
                 source='EN 1991-2 Table 6.3')


def hslm_a_trains() -> list[Train]:
    """All ten HSLM-A trains, A1 to A10."""
    return [hslm_a(name) for name in HSLM_A_NAMES]


def hslm_b(n_loads: int, spacing_m: float) -> Train:
    """
    HSLM-B (EN 1991-2 6.4.6.1.1(4), Figure 6.13): N point forces of 170 kN, d apart.

    Parameters
    ----------
    n_loads : int
        N, 10 to 20 (the figure's axis).
    spacing_m : float
        d [m], 2.5 to 3.5 (the figure's axis).

    """
    if isinstance(n_loads, bool) or not isinstance(n_loads, (int, np.integer)) or not (
            HSLM_B_COUNTS[0] <= n_loads <= HSLM_B_COUNTS[-1]):
        raise ValueError(f'HSLM-B: N must be an integer in [{HSLM_B_COUNTS[0]}, '
                         f'{HSLM_B_COUNTS[-1]}] (EN 1991-2 Figure 6.13), got {n_loads!r}')
    low, high = HSLM_B_SPACING_RANGE_M
    if not (math.isfinite(spacing_m) and low - 1e-9 <= spacing_m <= high + 1e-9):
        raise ValueError(f'HSLM-B: d must be in [{low:g}, {high:g}] m (EN 1991-2 Figure 6.13), '
                         f'got {spacing_m!r}')
    n = int(n_loads)
    return Train(f'HSLM-B{n}-{spacing_m:.2f}', spacing_m * np.arange(n),
                 np.full(n, HSLM_B_POINT_FORCE_N), coach_length_m=float(spacing_m),
                 source='EN 1991-2 6.4.6.1.1(4), Figure 6.13')


def hslm_b_trains(spacing_step_m: float = HSLM_B_SPACING_STEP_M) -> list[Train]:
    """
    Build the HSLM-B family over the axes of Figure 6.13: N = 10..20 x d = 2.5..3.5 m.

    Every (N, d) the figure can give for a span under 7 m has N on this grid and d within
    ``spacing_step_m`` / 2 of it (121 trains at the default 0.1 m).

    """
    low, high = HSLM_B_SPACING_RANGE_M
    count = int(round((high - low) / spacing_step_m)) + 1
    spacings = np.round(low + spacing_step_m * np.arange(count), 6)
    return [hslm_b(n, float(d)) for n in HSLM_B_COUNTS for d in spacings]


def standard_trains(span_m: float, which: str = 'auto') -> list[Train]:
    """
    Return the HSLM trains a simply supported span is checked with (EN 1991-2 Table 6.4).

    ``auto``: HSLM-A (A1..A10) for L >= 7 m, the HSLM-B family (:func:`hslm_b_trains`) for
    L < 7 m; ``hslm-a``, ``hslm-b`` or ``both`` on request.

    """
    if which not in STANDARD_SETS:
        raise ValueError(f'trains must be one of {", ".join(STANDARD_SETS)}, got {which!r}')
    if which == 'auto':
        which = 'hslm-b' if span_m < HSLM_B_SPAN_LIMIT_M else 'hslm-a'
    return ((hslm_a_trains() if which in ('hslm-a', 'both') else [])
            + (hslm_b_trains() if which in ('hslm-b', 'both') else []))


def real_train_names() -> tuple[str, ...]:
    """List the real trains shipped in ``ved_bridge_sim/data/trains`` (selectable by name)."""
    return tuple(sorted(_real_train_files()))


def real_train(name: str) -> Train:
    """Load a shipped real train by name (case and ``_``/``-``/space insensitive)."""
    files = _real_train_files()
    key = _name_key(name)
    for known, path in files.items():
        if _name_key(known) == key:
            return load_train_file(path)
    raise ValueError(f'unknown train {name!r}: expected one of {", ".join(HSLM_A_NAMES)}, '
                     f'HSLM-B<N>-<d> (e.g. HSLM-B15-3.00), {", ".join(sorted(files))} '
                     f'or a train file')


def _real_train_files() -> dict[str, Path]:
    return {path.stem: path for path in sorted(DATA_TRAINS_DIR.glob('*.yaml'))}


def _name_key(name: str) -> str:
    return re.sub(r'[\s_\-]', '', str(name)).upper()


_HSLM_B_NAME = re.compile(r'^HSLM-?B(\d+)-(\d+(?:\.\d*)?)$', re.IGNORECASE)


def _hslm_key(name: str | int) -> str:
    if isinstance(name, (int, np.integer)):
        return f'HSLM-A{int(name)}'
    text = str(name).strip().upper().replace('_', '-')
    if text.startswith('HSLM-'):
        return text
    if text.startswith('HSLM'):
        return 'HSLM-' + text[4:]
    return 'HSLM-' + text


def load_train_file(path: str | Path) -> Train:
    """
    Read a user train from a YAML or CSV file.

    YAML: ``name``, ``coach_length_m``, ``source`` (each optional) and ``axles``, a list of
    ``{offset_m: ..., load_n: ...}``. CSV: a header with ``offset_m`` and ``load_n`` columns, one
    axle a row. The axle count, offsets and loads are checked against
    :mod:`.plausibility` (``AXLE_COUNT``, ``AXLE_OFFSET_M``, ``AXLE_LOAD_N``) before the train
    is built; YAML files are read by :func:`.yamlio.load_yaml`, and an unknown key is an error
    naming the nearest valid one.

    Raises
    ------
    ValueError
        For a missing file, unknown, missing or non-numeric fields, values out of bounds, and
        any invalid train (see :class:`Train`).

    """
    file = Path(path)
    if not file.is_file():
        raise ValueError(f'train file {str(file)!r} does not exist')
    suffix = file.suffix.lower()
    if suffix in ('.yaml', '.yml'):
        train = _train_from_yaml(file)
    elif suffix == '.csv':
        train = _train_from_csv(file)
    else:
        raise ValueError(f'train file {str(file)!r}: expected a .yaml, .yml or .csv file')
    # two axles of a real train never share a place: a repeated row is a mistake in the file
    same = np.flatnonzero(np.diff(train.axle_offsets_m) == 0.0)
    if same.size:
        k = int(same[0])
        raise ValueError(f'train file {str(file)!r}: axles {k + 1} and {k + 2} are both at '
                         f'{float(train.axle_offsets_m[k])!r} m (two axles cannot share a '
                         f'place)')
    return train


_TRAIN_KEYS = ('name', 'coach_length_m', 'source', 'axles')
_AXLE_KEYS = ('offset_m', 'load_n')


def _number(value: object, what: str) -> float:
    if isinstance(value, bool) or value is None:
        raise ValueError(f'{what} must be a number, got {short(value)}')
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f'{what} must be a number, got {short(value)}') from None


def _axle(offset: object, load: object, k: int, source: str) -> tuple[float, float]:
    """
    One axle's offset and load, within the plausibility bounds.

    Negative, zero and non-finite values are left to :class:`Train`, whose messages say which
    rule they break (non-decreasing offsets, positive loads); the bounds refuse the rest.

    """
    offset_m = _number(offset, f'{source}: axle {k} offset_m')
    load_n = _number(load, f'{source}: axle {k} load_n')
    if math.isfinite(offset_m) and offset_m >= 0.0:
        AXLE_OFFSET_M.check(offset_m, f'{source}: axle {k} offset_m')
    if math.isfinite(load_n) and load_n > 0.0:
        AXLE_LOAD_N.check(load_n, f'{source}: axle {k} load_n')
    return offset_m, load_n


def _too_many_axles(source: str, count: str) -> ValueError:
    return ValueError(f'{source}: axle count must be {AXLE_COUNT.rule()}, got {count}')


def _train_name(value: object, source: str) -> str:
    if not isinstance(value, str):
        raise ValueError(f'{source}: name must be text, got {short(value)}')
    TRAIN_NAME_CHARS.check(len(value), f'{source}: name length')
    return value


def _train_from_yaml(file: Path) -> Train:
    from .yamlio import check_keys, load_yaml

    source = f'train file {str(file)!r}'
    data = load_yaml(file, 'train file')
    if not isinstance(data, dict) or 'axles' not in data:
        raise ValueError(f'{source}: expected a mapping with an "axles" list')
    check_keys(data, _TRAIN_KEYS, '', source)
    axles = data['axles']
    if not isinstance(axles, list) or not axles:
        raise ValueError(f'{source}: "axles" must be a non-empty list')
    if len(axles) > AXLE_COUNT.high:
        raise _too_many_axles(source, str(len(axles)))
    offsets, loads = [], []
    for k, axle in enumerate(axles, start=1):
        if not isinstance(axle, dict):
            raise ValueError(f'{source}: axle {k} must be a mapping')
        check_keys(axle, _AXLE_KEYS, f'axles[{k}]', source)
        for key in _AXLE_KEYS:
            if key not in axle:
                raise ValueError(f'{source}: axle {k} has no {key!r}')
        offset, load = _axle(axle['offset_m'], axle['load_n'], k, source)
        offsets.append(offset)
        loads.append(load)
    coach = data.get('coach_length_m')
    name = _train_name(data.get('name', file.stem), source)
    origin = data.get('source', str(file))
    if not isinstance(origin, str):
        raise ValueError(f'{source}: source must be text, got {short(origin)}')
    return Train(name, np.array(offsets), np.array(loads),
                 coach_length_m=None if coach is None else _number(coach, 'coach_length_m'),
                 source=origin[:200])


def _train_from_csv(file: Path) -> Train:
    source = f'train file {str(file)!r}'
    try:
        with file.open(newline='') as stream:
            reader = csv.DictReader(stream)
            fields = [f.strip() for f in (reader.fieldnames or [])]
            if 'offset_m' not in fields or 'load_n' not in fields:
                raise ValueError(
                    f'{source}: the CSV header must name offset_m and load_n, '
                    f'got {short(fields)}')
            offsets, loads = [], []
            for k, row in enumerate(reader, start=1):
                if k > AXLE_COUNT.high:
                    raise _too_many_axles(source, f'more than {AXLE_COUNT.high:g}')
                row = {key.strip(): (value or '').strip() for key, value in row.items()
                       if isinstance(key, str)}
                if row.get('load_n', '') == '':
                    raise ValueError(f'{source}: axle {k} has no load_n')
                offset, load = _axle(row['offset_m'], row['load_n'], k, source)
                offsets.append(offset)
                loads.append(load)
    except OSError as error:
        raise ValueError(f'{source} cannot be read: {error.strerror or error}') from None
    except (UnicodeDecodeError, csv.Error) as error:
        raise ValueError(f'{source} is not a CSV text file: {short(str(error))}') from None
    if not offsets:
        raise ValueError(f'{source}: at least one axle is needed, got none')
    return Train(_train_name(file.stem, source), np.array(offsets), np.array(loads),
                 source=str(file))


def get_train(name_or_path: str | int | Path) -> Train:
    """
    Get a train by name or a user train from a file path.

    Names: HSLM-A (``HSLM-A8``, ``A8``, ``8``), HSLM-B (``HSLM-B15-3.00``: N = 15, d = 3.00 m)
    and the real trains of :func:`real_train_names` (``AVE_S103``).

    """
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or text.lower().endswith(('.yaml', '.yml', '.csv')):
        return load_train_file(text)
    match = _HSLM_B_NAME.match(text.strip().replace('_', '-'))
    if match:
        return hslm_b(int(match.group(1)), float(match.group(2)))
    if isinstance(name_or_path, (int, np.integer)) or _hslm_key(text) in HSLM_A_PARAMETERS:
        return hslm_a(name_or_path)
    return real_train(text)


def as_float_array(values: ArrayLike) -> NDArray[np.float64]:
    """Convert to a 1-D float array."""
    return np.atleast_1d(np.asarray(values, dtype=float))
