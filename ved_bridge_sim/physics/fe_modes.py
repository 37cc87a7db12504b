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
Mode shapes exported by an FE program, read and fitted into :class:`.DeckModes`.

An export is a YAML file (the deck, its supports and sensors, every mode's frequency,
damping ratio and modal mass, the wavenumber beta of every mode or the section's EI and m)
and a CSV of stations along the track (``station_m``, then each mode's vertical
displacement and, optionally, rotation). docs/FE_EXPORT.md documents the format with a
worked example (config/fe_export_example/).

The fit: every interval between consecutive stations is one piece of a
:class:`.PiecewiseShape`. On piece p (length h) the four coefficients of
a sin(beta xi) + b cos(beta xi) + c exp(-beta xi) + d exp(-beta (h - xi)) are the unique ones
matching the displacement and slope at both ends: a 4 x 4 solve per piece, the uniform beam's
own shape functions (solvable for beta h < 4.73, the first root of cos cosh = 1; refused
above :data:`MAX_BETA_H`). Without rotations the slope at every station is that of the
4-station interpolant in the same basis through it and its neighbours within its run (no
stencil crosses a support or a declared change of section, where the shape's second and
third derivatives jump). A mode of a uniform beam with the same beta is then reproduced to
rounding with or without rotations: it is in the basis on every span.

The error is stated per mode, Richardson-style: the same fit on every other station of each
run (supports, declared changes of section and both ends kept) against the fit on all
stations, max |coarse - full| over :data:`CHECK_POINTS_PER_PIECE` points of every interval.
Where the shape is smooth between stations the fit's error is O(h^4) and the coarse fit's
about 16 times the full fit's, so the difference is about 15 times the error it bounds; a
change of section at a station that is not declared makes the coarse fit O(h^2) there and
the bound conservative (up to about 10^5 times in the tests). What lies between two stations
and nowhere else (a stiffer part shorter than the spacing) no export shows: the stations
must include every change of section (an FE model has a node there). The stated bound is
never below :data:`ROUNDING_FLOOR` of the shape's largest value, and a bound above the file's
``max_relative_fit_error`` is an error, not a warning: measured data is never fitted blind.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
import yaml

from .deck_modes import DeckModes, PiecewiseShape
from .plausibility import short
from .yamlio import check_keys, load_yaml

FORMAT = 'ved-bridge fe modes v1'
DEFAULT_MAX_RELATIVE_FIT_ERROR = 0.01
MAX_BETA_H = 1.0            # beta h of an interval: about three stations per half-wave or more
ROUNDING_FLOOR = 1.0e-13    # the least stated error, relative to the shape's largest value
CHECK_POINTS_PER_PIECE = 15  # where the coarse and full fits are compared, per interval
MAX_CSV_BYTES = 64 << 20    # 64 MiB: 100,000 stations of 30 modes with rotations
MAX_STATIONS = 100_000
MAX_MODES = 200
SUPPORT_TOLERANCE_M = 1.0e-6  # a support is at a station within a micrometre

_TOP_KEYS = {'format', 'name', 'shapes_csv', 'support_positions_m', 'span_lengths_m',
             'sensor_positions_m', 'section_change_positions_m', 'section',
             'shapes_mass_normalised', 'rotation_sign',
             'max_relative_fit_error', 'modes'}
_SECTION_KEYS = {'bending_stiffness_n_m2', 'mass_per_length_kg_per_m'}
_MODE_KEYS = {'label', 'frequency_hz', 'damping_ratio', 'modal_mass_kg', 'wavenumber_per_m'}
STATION_COLUMN = 'station_m'


def displacement_column(mode: int) -> str:
    """Return the CSV column of mode ``mode``'s vertical displacement (1-based) [m]."""
    return f'mode_{mode}_displacement_m'


def rotation_column(mode: int) -> str:
    """Return the CSV column of mode ``mode``'s rotation about the lateral axis [rad]."""
    return f'mode_{mode}_rotation_rad'


@dataclass(frozen=True, eq=False)
class FitError:
    """
    The stated error of an FE export's fit, per mode.

    Attributes
    ----------
    error_bounds : ndarray (N,)
        Stated bound on |fitted shape - exported shape| between the stations, in the shape's
        units (the export's displacement unit, m).
    relative_error_bounds : ndarray (N,)
        The same divided by the shape's largest |value| at the stations [-].
    rotations_given : tuple of bool
        Per mode: fitted to exported rotations (True) or to slopes from the displacements.
    n_stations : int
        Stations of the export (pieces: one fewer).
    largest_beta_h : ndarray (N,)
        beta times the longest interval, per mode [-] (at most :data:`MAX_BETA_H`).

    """

    error_bounds: NDArray[np.float64]
    relative_error_bounds: NDArray[np.float64]
    rotations_given: tuple[bool, ...]
    n_stations: int
    largest_beta_h: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ('error_bounds', 'relative_error_bounds', 'largest_beta_h'):
            value = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            if value.ndim != 1 or not np.all(np.isfinite(value)) or np.any(value < 0.0):
                raise ValueError(f'{name} must be finite and non-negative, got {value!r}')
            object.__setattr__(self, name, value)
        if not (self.error_bounds.size == self.relative_error_bounds.size
                == self.largest_beta_h.size == len(self.rotations_given)):
            raise ValueError('one error bound, relative bound, rotation flag and beta h per '
                             'mode')
        if self.n_stations < 2:
            raise ValueError(f'n_stations must be >= 2, got {self.n_stations!r}')

    def describe(self) -> str:
        """Return one line: the fit and every mode's relative error bound."""
        bounds = ', '.join(f'{e:.1e}' for e in self.relative_error_bounds)
        given = ('rotations' if all(self.rotations_given) else
                 'slopes from displacements' if not any(self.rotations_given) else
                 'rotations where given, else slopes from displacements')
        return (f'{self.n_stations} stations fitted to displacements and {given}; '
                f'stated error |fit - shape| / max |shape| per mode: {bounds}')


@dataclass(frozen=True, eq=False)
class FeModes:
    """An FE export read and fitted: the deck by its modes and the fit's stated error."""

    deck_modes: DeckModes
    fit_error: FitError


# ---------------------------------------------------------------------------------------
# The fit (no files)

def _hermite_matrices(beta: float, h: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows phi(0), phi'(0) / beta, phi(h), phi'(h) / beta of the four basis functions."""
    s, c, e = np.sin(beta * h), np.cos(beta * h), np.exp(-beta * h)
    one, zero = np.ones_like(h), np.zeros_like(h)
    rows = [[zero, one, one, e],
            [one, zero, -one, e],
            [s, c, e, one],
            [c, -s, -e, one]]
    return np.moveaxis(np.array(rows), (0, 1), (1, 2))


def _piece_coefficients(stations_m: NDArray[np.float64], values: NDArray[np.float64],
                        slopes_per_m: NDArray[np.float64], beta: float) -> NDArray[np.float64]:
    """Return (P, 4) coefficients matching value and slope at both ends of every interval."""
    h = np.diff(stations_m)
    rhs = np.stack([values[:-1], slopes_per_m[:-1] / beta, values[1:], slopes_per_m[1:] / beta],
                   axis=1)
    return np.linalg.solve(_hermite_matrices(beta, h), rhs[:, :, None])[:, :, 0]


def _segments(stations_m: NDArray[np.float64],
              joint_indices: Sequence[int]) -> list[tuple[int, int]]:
    """Return (first, last) station indices of every run between supports and deck ends."""
    cuts = sorted({0, stations_m.size - 1, *joint_indices})
    return [(cuts[k], cuts[k + 1]) for k in range(len(cuts) - 1)]


def slopes_from_displacements(stations_m: ArrayLike, displacements: ArrayLike,
                              wavenumber_per_m: float,
                              joint_indices: Sequence[int] = ()) -> NDArray[np.float64]:
    """
    Return the slope phi' at every station [shape unit / m] from displacements alone.

    Each station's slope is that of the interpolant through 4 consecutive stations around it
    (itself and its neighbours, within its run between supports) in the basis sin, cos,
    exp(-beta (x - x_a)), exp(-beta (x_b - x)): exact for a uniform beam's mode with the same
    beta, O(h^3) otherwise. A run between supports needs at least 4 stations.
    """
    x = np.asarray(stations_m, dtype=float)
    w = np.asarray(displacements, dtype=float)
    beta = float(wavenumber_per_m)
    slopes = np.empty_like(w)
    for first, last in _segments(x, joint_indices):
        if last - first < 3:
            raise ValueError(f'the run of stations {float(x[first])!r} m to '
                             f'{float(x[last])!r} m has {last - first + 1} stations; without '
                             'rotations every span needs at least 4')
        j = np.arange(first, last + 1)
        k0 = np.clip(j - 1, first, last - 3)
        window = x[k0[:, None] + np.arange(4)]                   # (n, 4) stations
        centre = 0.5 * (window[:, :1] + window[:, 3:])
        x_a, x_b = window[:, :1], window[:, 3:]
        basis = np.stack([np.sin(beta * (window - centre)), np.cos(beta * (window - centre)),
                          np.exp(-beta * (window - x_a)), np.exp(-beta * (x_b - window))],
                         axis=2)                                  # (n, 4 points, 4 functions)
        coefficients = np.linalg.solve(basis, w[k0[:, None] + np.arange(4)][:, :, None])[:, :, 0]
        u = x[j][:, None]
        derivative = beta * np.concatenate([np.cos(beta * (u - centre)),
                                            -np.sin(beta * (u - centre)),
                                            -np.exp(-beta * (u - x_a)),
                                            np.exp(-beta * (x_b - u))], axis=1)
        slopes[j] = np.sum(derivative * coefficients, axis=1)
    return slopes


def fit_shape(stations_m: ArrayLike, displacements: ArrayLike, wavenumber_per_m: float,
              slopes_per_m: Optional[ArrayLike] = None,
              joint_indices: Sequence[int] = ()) -> PiecewiseShape:
    """
    Return the piecewise shape through the stations' displacements and slopes.

    Parameters
    ----------
    stations_m : array_like (S,)
        Stations along the track [m], strictly increasing: the breaks.
    displacements : array_like (S,)
        phi at the stations [shape unit, e.g. m].
    wavenumber_per_m : float
        beta of the mode [1/m].
    slopes_per_m : array_like (S,), optional
        phi' at the stations [shape unit / m]; None: :func:`slopes_from_displacements`.
    joint_indices : sequence of int
        Stations at supports (slope stencils do not cross them).

    Notes
    -----
    On every interval the unique a, b, c, d with phi and phi' matching at both ends (the
    uniform beam's shape functions; solvable for beta h < 4.73).

    """
    x = np.asarray(stations_m, dtype=float)
    w = np.asarray(displacements, dtype=float)
    beta = float(wavenumber_per_m)
    if slopes_per_m is None:
        slopes = slopes_from_displacements(x, w, beta, joint_indices)
    else:
        slopes = np.asarray(slopes_per_m, dtype=float)
    return PiecewiseShape(x, beta, _piece_coefficients(x, w, slopes, beta))


def _every_other(stations_m: NDArray[np.float64],
                 joint_indices: Sequence[int]) -> NDArray[np.int64]:
    """Return the kept stations of the coarse fit: every other one of each run, its ends."""
    kept: set[int] = set()
    for first, last in _segments(stations_m, joint_indices):
        if last - first < 2:
            raise ValueError(f'the error cannot be stated between {float(stations_m[first])!r} '
                             f'm and {float(stations_m[last])!r} m (supports or changes of '
                             'section with no station between them): export at least one')
        kept |= set(range(first, last + 1, 2)) | {last}
    return np.array(sorted(kept), dtype=np.int64)


def stated_error_bound(stations_m: ArrayLike, displacements: ArrayLike,
                       wavenumber_per_m: float, slopes_per_m: Optional[ArrayLike] = None,
                       joint_indices: Sequence[int] = ()) -> float:
    """
    Return the stated bound on |fit - shape| between the stations [shape unit].

    Richardson-style: the same fit on every other station (supports and ends kept) against
    the fit on all stations, max |coarse - full| over :data:`CHECK_POINTS_PER_PIECE` points in
    every interval and at the stations (where the full fit is the export). The coarse fit's
    error is about 16 times the full fit's where the shape is smooth between stations
    (O(h^4)), about 4 times next to a change of EI or m at a station (O(h^2) without
    rotations), so the difference exceeds the full fit's error. Never below
    :data:`ROUNDING_FLOOR` times the shape's largest |value|.
    """
    x = np.asarray(stations_m, dtype=float)
    w = np.asarray(displacements, dtype=float)
    kept = _every_other(x, joint_indices)
    coarse_joints = [int(np.searchsorted(kept, j)) for j in joint_indices]
    slopes = None if slopes_per_m is None else np.asarray(slopes_per_m, dtype=float)
    full = fit_shape(x, w, wavenumber_per_m, slopes, joint_indices)
    coarse = fit_shape(x[kept], w[kept], wavenumber_per_m,
                       None if slopes is None else slopes[kept], coarse_joints)
    fractions = np.arange(1, CHECK_POINTS_PER_PIECE + 1) / (CHECK_POINTS_PER_PIECE + 1)
    points = np.concatenate([x, (x[:-1, None] + np.diff(x)[:, None] * fractions).ravel()])
    difference = float(np.max(np.abs(coarse.values(points) - full.values(points))))
    return max(difference, ROUNDING_FLOOR * float(np.max(np.abs(w))))


# ---------------------------------------------------------------------------------------
# The files

def _marks(text: str) -> yaml.Node:
    """Return the composed YAML node tree (for the line and column of a value)."""
    return yaml.compose(text, Loader=yaml.SafeLoader)


def _where(root: yaml.Node, path: Sequence[Any], source: str) -> str:
    """Return 'source line L, column C (dotted.path)' for the value at ``path``."""
    node = root
    for key in path:
        found = None
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                if key_node.value == key:
                    found = value_node
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) \
                and key < len(node.value):
            found = node.value[key]
        if found is None:
            break
        node = found
    dotted = ''.join(f'[{k}]' if isinstance(k, int) else f'.{k}' for k in path).lstrip('.')
    mark = node.start_mark
    return f'{source} line {mark.line + 1}, column {mark.column + 1} ({dotted})'


class _Yaml:
    """The parsed YAML document with the marks of its values, for one-line errors."""

    def __init__(self, path: Path) -> None:
        self.source = str(path)
        self.data = load_yaml(path, 'FE export')
        self.root = _marks(path.read_text(encoding='utf-8'))

    def where(self, *path: Any) -> str:
        return _where(self.root, path, self.source)

    def number(self, value: Any, *path: Any, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f'{self.where(*path)}: must be a number, got {short(value)}')
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            raise ValueError(f'{self.where(*path)}: must be finite, got {short(value)}')
        if positive and not number > 0.0:
            raise ValueError(f'{self.where(*path)}: must be positive, got {value!r}')
        return number

    def numbers(self, value: Any, *path: Any, positive: bool = False) -> NDArray[np.float64]:
        if not isinstance(value, list) or not value:
            raise ValueError(f'{self.where(*path)}: must be a non-empty list of numbers, got '
                             f'{short(value)}')
        return np.array([self.number(v, *path, k, positive=positive)
                         for k, v in enumerate(value)])


@dataclass(frozen=True, eq=False)
class _Table:
    stations_m: NDArray[np.float64]
    station_lines: NDArray[np.int64]
    displacements: NDArray[np.float64]           # (S, N)
    rotations: tuple[Optional[NDArray[np.float64]], ...]
    columns: dict[str, int]


def _read_table(path: Path, n_modes: int) -> _Table:
    """Read and check the stations CSV (every refusal names the line and column)."""
    source = str(path)
    if not path.is_file():
        raise ValueError(f'FE export shapes file {source!r} does not exist')
    with path.open('rb') as stream:
        raw = stream.read(MAX_CSV_BYTES + 1)
    if len(raw) > MAX_CSV_BYTES:
        raise ValueError(f'{source}: larger than {MAX_CSV_BYTES} bytes')
    try:
        text = raw.decode('utf-8-sig')     # a byte-order mark (spreadsheets) is dropped
    except UnicodeDecodeError as error:
        raise ValueError(f'{source}: not UTF-8 text (byte {error.start})') from None
    lines = text.splitlines()
    if not text.endswith('\n'):
        raise ValueError(f'{source} line {len(lines)}: the file ends without a newline '
                         '(truncated?)')
    header: Optional[list[str]] = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    for number, line in enumerate(lines, start=1):
        if not line.strip() or line.lstrip().startswith('#'):
            continue
        fields = next(csv.reader([line]))
        if header is None:
            header, header_line = [f.strip() for f in fields], number
            continue
        rows.append((number, fields))
        if len(rows) > MAX_STATIONS:
            raise ValueError(f'{source} line {number}: more than {MAX_STATIONS} stations')
    if header is None:
        raise ValueError(f'{source}: no header line (station_m, then '
                         f'{displacement_column(1)}, ...)')
    columns: dict[str, int] = {}
    expected = {STATION_COLUMN} | {displacement_column(i) for i in range(1, n_modes + 1)} \
        | {rotation_column(i) for i in range(1, n_modes + 1)}
    for k, name in enumerate(header):
        where = f'{source} line {header_line}, column {k + 1}'
        if name in columns:
            raise ValueError(f'{where}: column {short(name)} repeats column {columns[name] + 1}')
        if name not in expected:
            raise ValueError(f'{where}: unknown column {short(name)} (the YAML file has '
                             f'{n_modes} modes: {STATION_COLUMN}, {displacement_column(1)}, '
                             f'{rotation_column(1)} (optional), ...)')
        columns[name] = k
    for name in [STATION_COLUMN] + [displacement_column(i) for i in range(1, n_modes + 1)]:
        if name not in columns:
            raise ValueError(f'{source} line {header_line}: column {name!r} is missing')
    if len(rows) < 2:
        raise ValueError(f'{source}: at least two stations are needed, got {len(rows)}')
    values = np.empty((len(rows), len(header)))
    for r, (number, fields) in enumerate(rows):
        if len(fields) != len(header):
            raise ValueError(f'{source} line {number}: {len(fields)} fields, the header (line '
                             f'{header_line}) has {len(header)} (a missing or extra column, or '
                             'a truncated line)')
        for k, field in enumerate(fields):
            where = f'{source} line {number}, column {k + 1} ({header[k]})'
            try:
                value = float(field)
            except ValueError:
                raise ValueError(f'{where}: must be a number, got {short(field.strip())}') \
                    from None
            if not math.isfinite(value):
                raise ValueError(f'{where}: must be finite, got {short(field.strip())}')
            values[r, k] = value
    lines_of = np.array([number for number, _ in rows], dtype=np.int64)
    stations = values[:, columns[STATION_COLUMN]]
    column = columns[STATION_COLUMN] + 1
    for r in range(1, stations.size):
        if stations[r] == stations[r - 1]:
            raise ValueError(f'{source} line {lines_of[r]}, column {column} ({STATION_COLUMN})'
                             f': duplicate station {float(stations[r])!r} (also at line '
                             f'{lines_of[r - 1]})')
        if stations[r] < stations[r - 1]:
            raise ValueError(f'{source} line {lines_of[r]}, column {column} ({STATION_COLUMN})'
                             f': station {float(stations[r])!r} is below line '
                             f"{lines_of[r - 1]}'s "
                             f'{float(stations[r - 1])!r} (stations must be strictly increasing)')
    displacements = np.stack([values[:, columns[displacement_column(i)]]
                              for i in range(1, n_modes + 1)], axis=1)
    rotations = tuple(values[:, columns[rotation_column(i)]] if rotation_column(i) in columns
                      else None for i in range(1, n_modes + 1))
    for i in range(n_modes):
        if not np.any(displacements[:, i] != 0.0):
            name = displacement_column(i + 1)
            raise ValueError(f'{source} column {columns[name] + 1} ({name}): mode {i + 1} is '
                             f'zero at every station (lines {lines_of[0]}-{lines_of[-1]})')
    return _Table(stations, lines_of, displacements, rotations, columns)


def load_fe_modes(path: str | Path) -> FeModes:
    """
    Read an FE export (docs/FE_EXPORT.md) and fit its shapes into :class:`.DeckModes`.

    Parameters
    ----------
    path : str or Path
        The export's YAML file; its ``shapes_csv`` is read relative to it.

    Returns
    -------
    FeModes
        ``deck_modes`` (its ``source`` names the file and the stated errors) and
        ``fit_error`` (per mode, :class:`FitError`).

    Raises
    ------
    ValueError
        One line naming the file, line and column: a value not finite, stations not strictly
        increasing or repeated, a missing or extra column, a mode zero at every station, a
        non-positive frequency or mass, frequencies not ascending, a sensor off the deck, a
        support not at a station, a truncated file, beta h above :data:`MAX_BETA_H`, a stated
        error above ``max_relative_fit_error``.

    """
    file = Path(path)
    doc = _Yaml(file)
    data = doc.data
    if not isinstance(data, dict):
        raise ValueError(f'{doc.source}: an FE export is a mapping (format, name, shapes_csv, '
                         f'modes, ...), got {short(data)}')
    check_keys(data, _TOP_KEYS, '', doc.source)
    for key in ('format', 'name', 'shapes_csv', 'sensor_positions_m', 'modes'):
        if key not in data:
            raise ValueError(f'{doc.source}: the key {key!r} is missing')
    if data['format'] != FORMAT:
        raise ValueError(f'{doc.where("format")}: must be {FORMAT!r}, got '
                         f'{short(data["format"])}')
    if not isinstance(data['name'], str) or not data['name'].strip():
        raise ValueError(f'{doc.where("name")}: must be a non-empty text')
    if not isinstance(data['shapes_csv'], str):
        raise ValueError(f'{doc.where("shapes_csv")}: must be a file name')
    normalised = data.get('shapes_mass_normalised', False)
    if not isinstance(normalised, bool):
        raise ValueError(f'{doc.where("shapes_mass_normalised")}: must be true or false')
    max_error = doc.number(data.get('max_relative_fit_error', DEFAULT_MAX_RELATIVE_FIT_ERROR),
                           'max_relative_fit_error', positive=True)
    section = data.get('section')
    if section is not None:
        if not isinstance(section, dict):
            raise ValueError(f'{doc.where("section")}: must be a mapping of '
                             f'{", ".join(sorted(_SECTION_KEYS))}')
        check_keys(section, _SECTION_KEYS, 'section', doc.source)
        for key in _SECTION_KEYS:
            if key not in section:
                raise ValueError(f'{doc.where("section")}: the key {key!r} is missing')
        ei = doc.number(section['bending_stiffness_n_m2'], 'section',
                        'bending_stiffness_n_m2', positive=True)
        mass = doc.number(section['mass_per_length_kg_per_m'], 'section',
                          'mass_per_length_kg_per_m', positive=True)
    modes = data['modes']
    if not isinstance(modes, list) or not modes or len(modes) > MAX_MODES:
        raise ValueError(f'{doc.where("modes")}: must be a list of 1 to {MAX_MODES} modes')
    frequencies, dampings, masses, betas = [], [], [], []
    for i, mode in enumerate(modes):
        if not isinstance(mode, dict):
            raise ValueError(f'{doc.where("modes", i)}: a mode is a mapping of '
                             f'{", ".join(sorted(_MODE_KEYS))}')
        check_keys(mode, _MODE_KEYS, f'modes[{i}]', doc.source)
        if 'label' in mode and not isinstance(mode['label'], str):
            raise ValueError(f'{doc.where("modes", i, "label")}: must be a text')
        for key in ('frequency_hz', 'damping_ratio'):
            if key not in mode:
                raise ValueError(f'{doc.where("modes", i)}: the key {key!r} is missing')
        frequency = doc.number(mode['frequency_hz'], 'modes', i, 'frequency_hz', positive=True)
        if frequencies and frequency < frequencies[-1]:
            raise ValueError(f'{doc.where("modes", i, "frequency_hz")}: {frequency!r} Hz is '
                             f"below modes[{i - 1}]'s {frequencies[-1]!r} Hz (modes must be "
                             'listed in ascending frequency)')
        damping = doc.number(mode['damping_ratio'], 'modes', i, 'damping_ratio')
        if not 0.0 <= damping < 1.0:
            raise ValueError(f'{doc.where("modes", i, "damping_ratio")}: must be in [0, 1), '
                             f'got {damping!r}')
        if normalised:
            if 'modal_mass_kg' in mode:
                raise ValueError(f'{doc.where("modes", i, "modal_mass_kg")}: the shapes are '
                                 'mass-normalised (shapes_mass_normalised: true); give no '
                                 'modal mass, or set it false')
            modal_mass = 1.0
        elif 'modal_mass_kg' not in mode:
            raise ValueError(f'{doc.where("modes", i)}: the key \'modal_mass_kg\' is missing '
                             '(or say shapes_mass_normalised: true)')
        else:
            modal_mass = doc.number(mode['modal_mass_kg'], 'modes', i, 'modal_mass_kg',
                                    positive=True)
        if 'wavenumber_per_m' in mode:
            beta = doc.number(mode['wavenumber_per_m'], 'modes', i, 'wavenumber_per_m',
                              positive=True)
        elif section is not None:
            omega = 2.0 * math.pi * frequency
            beta = (omega ** 2 * mass / ei) ** 0.25     # beta^4 = omega^2 m / EI
        else:
            raise ValueError(f'{doc.where("modes", i)}: no wavenumber_per_m and no section '
                             '(bending_stiffness_n_m2, mass_per_length_kg_per_m) to compute it')
        frequencies.append(frequency)
        dampings.append(damping)
        masses.append(modal_mass)
        betas.append(beta)
    table = _read_table(file.parent / data['shapes_csv'], len(modes))
    csv_source = str(file.parent / data['shapes_csv'])
    stations = table.stations_m
    supports = _supports(doc, data, stations)
    joint_indices = _joint_indices(doc, data, csv_source, table, supports)
    sensors = doc.numbers(data['sensor_positions_m'], 'sensor_positions_m')
    for k, sensor in enumerate(sensors):
        if not stations[0] <= sensor <= stations[-1]:
            raise ValueError(f'{doc.where("sensor_positions_m", k)}: sensor at '
                             f'{float(sensor)!r} m is off the deck [{float(stations[0])!r}, '
                             f'{float(stations[-1])!r}] m')
    if any(r is not None for r in table.rotations):
        if 'rotation_sign' not in data:
            raise ValueError(f'{doc.source}: the CSV has rotation columns: say rotation_sign: '
                             '1 (rotation = dw/dx) or -1 (rotation = -dw/dx), see '
                             'docs/FE_EXPORT.md')
        sign = data['rotation_sign']
        if sign not in (1, -1) or isinstance(sign, bool):
            raise ValueError(f'{doc.where("rotation_sign")}: must be 1 or -1, got '
                             f'{short(sign)}')
    else:
        sign = 1
    h_max = float(np.max(np.diff(stations)))
    shapes, bounds, relative, beta_h = [], [], [], []
    for i, beta in enumerate(betas):
        label = f'{doc.where("modes", i)}: mode {i + 1}'
        if beta * h_max > MAX_BETA_H:
            raise ValueError(f'{label}: beta h = {beta * h_max:.3g} (beta {beta:.4g} 1/m, '
                             f'longest interval {h_max:.4g} m) is above {MAX_BETA_H}: export '
                             'more stations')
        w = table.displacements[:, i]
        slopes = None if table.rotations[i] is None else sign * table.rotations[i]
        try:
            shapes.append(fit_shape(stations, w, beta, slopes, joint_indices))
            bound = stated_error_bound(stations, w, beta, slopes, joint_indices)
        except (ValueError, np.linalg.LinAlgError) as error:
            raise ValueError(f'{label}: {error}') from None
        scale = float(np.max(np.abs(w)))
        if bound > max_error * scale:
            column = displacement_column(i + 1)
            raise ValueError(f'{label}: the stated fit error {bound / scale:.2e} of the '
                             f'largest |value| is above max_relative_fit_error {max_error!r} '
                             f'({csv_source} column {table.columns[column] + 1}, {column}): '
                             "export more stations, or check the rotations' sign and beta")
        bounds.append(bound)
        relative.append(bound / scale)
        beta_h.append(beta * h_max)
    fit_error = FitError(np.array(bounds), np.array(relative),
                         tuple(r is not None for r in table.rotations), stations.size,
                         np.array(beta_h))
    deck = DeckModes(
        name=data['name'], frequencies_hz=np.array(frequencies),
        modal_masses_kg=np.array(masses), damping_ratios=np.array(dampings),
        shapes=tuple(shapes), sensor_positions_m=sensors,
        span_lengths_m=np.diff(supports),
        source=f'FE export {doc.source}: {fit_error.describe()}')
    return FeModes(deck, fit_error)


def _supports(doc: _Yaml, data: Mapping[str, Any],
              stations_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the support positions [m] from support_positions_m or span_lengths_m."""
    if ('support_positions_m' in data) == ('span_lengths_m' in data):
        raise ValueError(f'{doc.source}: give exactly one of support_positions_m and '
                         'span_lengths_m')
    if 'span_lengths_m' in data:
        spans = doc.numbers(data['span_lengths_m'], 'span_lengths_m', positive=True)
        return stations_m[0] + np.concatenate([[0.0], np.cumsum(spans)])
    supports = doc.numbers(data['support_positions_m'], 'support_positions_m')
    if supports.size < 2:
        raise ValueError(f'{doc.where("support_positions_m")}: at least two supports')
    for k in range(1, supports.size):
        if not supports[k] > supports[k - 1]:
            raise ValueError(f'{doc.where("support_positions_m", k)}: '
                             f'{float(supports[k])!r} m is not '
                             f'above {float(supports[k - 1])!r} m (strictly increasing)')
    return supports


def _joint_indices(doc: _Yaml, data: Mapping[str, Any], csv_source: str, table: _Table,
                   supports_m: NDArray[np.float64]) -> list[int]:
    """Return the interior stations at supports and changes of section (each at a station)."""
    stations = table.stations_m
    first, last = float(stations[0]), float(stations[-1])
    if first > supports_m[0] + SUPPORT_TOLERANCE_M:
        raise ValueError(f'{csv_source} line {table.station_lines[0]}: the first station '
                         f'{first!r} m is after the first support {float(supports_m[0])!r} m')
    if last < supports_m[-1] - SUPPORT_TOLERANCE_M:
        raise ValueError(f'{csv_source} line {table.station_lines[-1]}: the last station '
                         f'{last!r} m is before the last support {float(supports_m[-1])!r} m '
                         '(truncated?)')
    indices = []
    for k, support in enumerate(supports_m):
        j = int(np.argmin(np.abs(stations - support)))
        if abs(stations[j] - support) > SUPPORT_TOLERANCE_M:
            raise ValueError(f'{doc.source}: support {k + 1} at {float(support)!r} m is at no '
                             f'station of {csv_source} (nearest {float(stations[j])!r} m, line '
                             f'{table.station_lines[j]}); export a node at every support')
        indices.append(j)
    if 'section_change_positions_m' in data:
        changes = doc.numbers(data['section_change_positions_m'], 'section_change_positions_m')
        for k, change in enumerate(changes):
            j = int(np.argmin(np.abs(stations - change)))
            if abs(stations[j] - change) > SUPPORT_TOLERANCE_M:
                raise ValueError(f'{doc.where("section_change_positions_m", k)}: '
                                 f'{float(change)!r} m is at no station of {csv_source} '
                                 f'(nearest {float(stations[j])!r} m, line '
                                 f'{table.station_lines[j]}); export a node there')
            indices.append(j)
    return sorted({j for j in indices if 0 < j < stations.size - 1})


__all__ = ['DEFAULT_MAX_RELATIVE_FIT_ERROR', 'FORMAT', 'FeModes', 'FitError', 'MAX_BETA_H',
           'ROUNDING_FLOOR', 'STATION_COLUMN', 'displacement_column', 'fit_shape',
           'load_fe_modes', 'rotation_column', 'slopes_from_displacements',
           'stated_error_bound']
