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
The study file: a table of bridges (CSV or YAML) times a grid of damper designs and temperatures.

The designs are of four families (:data:`FAMILIES`): the bare deck, VEDs (``dampers``), a
tuned mass damper (``tmd``: mass ratio, station, tuning) and linear fluid viscous dampers
(``fluid_dampers``: count, damping coefficient, mounts); a study file of earlier versions
(VEDs only) reads as before.

Every bridge row is checked on its own: a bad row (negative span, unknown track form, NaN, a
missing column, a damper layout that does not fit the span) is set aside with its row number,
its bridge id and one reason, and the rest of the study runs. A bad study file (unknown key,
bad grid) is one ``ValueError`` for the whole file. The format is in docs/STUDY.md.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
import io
import math
from pathlib import Path
import re
from typing import Any, Mapping, Optional, Sequence

from ..physics import eurocode
from ..physics.bridge import Bridge
from ..physics.dampers import Eq3Coefficients, VedMaterial
from ..physics.plausibility import (Bound, DAMPER_COUNT, DAMPER_POSITION_M, N_MODES,
                                    SHEAR_AREA_M2, short, SPAN_M, SPEED_KMH, STEP_KMH)
from ..physics.tmd import FREQUENCY_RATIO_MAX, MASS_RATIO_MAX
from ..physics.trains import get_train, HSLM_A_NAMES, real_train_names
from ..physics.yamlio import check_keys, load_yaml, MAX_BYTES

# Bounds of the bridge columns that physics/plausibility.py does not hold yet: generous
# physical limits (any railway deck in service lies well inside), not design limits.
FIRST_FREQUENCY_HZ = Bound('first_frequency_hz', 0.1, 200.0, 'Hz')
MASS_PER_LENGTH = Bound('mass_per_length_kg_per_m', 100.0, 1.0e6, 'kg/m')
BENDING_STIFFNESS = Bound('bending_stiffness_n_m2', 1.0e6, 1.0e14, 'N m^2')
DAMPING_RATIO = Bound('damping_ratio', 0.0, 0.2, '')
ECCENTRICITY_M = Bound('eccentricity_m', 0.0, 10.0, 'm')
TEMPERATURE_C = Bound('temperature_c', -60.0, 80.0, 'deg C')
SHEAR_THICKNESS_M = Bound('shear_thickness_m', 1.0e-3, 0.5, 'm')
INCLINATION_RAD = Bound('inclination_rad', math.pi / 4.0, math.pi / 2.0, 'rad')
# The TMD's and the fluid dampers' grid (the physics modules' own bounds, as Bounds here).
TMD_MASS_RATIO = Bound('tmd.mass_ratios', 1.0e-4, MASS_RATIO_MAX, '(m_t / (m L / 2))')
TMD_STATION_FRACTION = Bound('tmd.station_span_fraction', 0.01, 0.99, '(x / L)')
TMD_FREQUENCY_RATIO = Bound('tmd.tuning.frequency_ratio', 0.01, FREQUENCY_RATIO_MAX, '')
TMD_DAMPING_RATIO = Bound('tmd.tuning.damping_ratio', 0.0, 0.99, '')
FLUID_COEFFICIENT = Bound('fluid_dampers.damping_coefficients_n_s_per_m', 1.0, 1.0e10, 'N s/m')
# A study of more cases than this is refused before anything runs (100,000 cases of the
# default grid are about 3 h of one core and 2.6 GB of Parquet).
MAX_CASES = 1_000_000
MAX_BRIDGES = 100_000
MAX_GRID = 64                 # values of one grid axis (N_d, A, layouts, temperatures)

BRIDGE_ID = re.compile(r'^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$')
REQUIRED_COLUMNS = ('bridge_id', 'span_m', 'mass_per_length_kg_per_m', 'damping_ratio',
                    'track_form', 'eccentricity_m')
OPTIONAL_COLUMNS = ('first_frequency_hz', 'bending_stiffness_n_m2', 'deck_type',
                    'max_line_speed_kmh')
COLUMNS = REQUIRED_COLUMNS + OPTIONAL_COLUMNS

_TOP_KEYS = ('description', 'bridges', 'material', 'temperature', 'dampers', 'tmd',
             'fluid_dampers', 'analysis')
_TMD_KEYS = ('mass_ratios', 'station_span_fraction', 'tuning')
_TUNING_KEYS = ('frequency_ratio', 'damping_ratio')
_FLUID_KEYS = ('n_dampers', 'damping_coefficients_n_s_per_m', 'layouts')
# The damper family of a design (a row's damper_family): the bare deck, VEDs, a tuned mass
# damper, linear fluid viscous dampers.
FAMILIES = ('bare', 'ved', 'tmd', 'fluid')
_MATERIAL_KEYS = ('storage_modulus_pa', 'loss_factor', 'fractional_order', 'shear_thickness_m')
_TEMPERATURE_KEYS = ('temperatures_c', 'eq3')
_EQ3_KEYS = ('a0_pa', 'mu', 'beta_m3_per_j', 'nu_j_per_m3_k', 'reference_temperature_c')
_DAMPER_KEYS = ('n_dampers', 'shear_area_m2', 'layouts')
_LAYOUT_KEYS = ('name', 'position_m', 'inclination_rad')
_ANALYSIS_KEYS = ('trains', 'min_speed_kmh', 'max_speed_kmh', 'step_kmh', 'refine_step_kmh',
                  'n_modes', 'include_bare', 'include_damper_stiffness')


@dataclass(frozen=True)
class BridgeRow:
    """
    One bridge of the inventory, checked.

    ``first_frequency_hz`` n0 [Hz] is used when given (EI then follows from it:
    EI = m (omega_1 L^2 / pi^2)^2, Eq 5e inverted); otherwise n0 comes from
    ``bending_stiffness_n_m2`` EI [N m^2]. ``eccentricity_m`` e [m] is the distance from the
    neutral axis to the damper fixing point on the soffit; ``max_line_speed_kmh`` [km/h], when
    given, sets the highest speed checked to 1.2 x it (EN 1991-2 6.4.6.2).

    """

    bridge_id: str
    span_m: float
    mass_per_length_kg_per_m: float
    damping_ratio: float
    track_form: str
    eccentricity_m: float
    first_frequency_hz: Optional[float] = None
    bending_stiffness_n_m2: Optional[float] = None
    deck_type: str = 'prestressed_concrete'
    max_line_speed_kmh: Optional[float] = None

    def bridge(self) -> Bridge:
        """Return the deck as the physics library models it."""
        omega = (None if self.first_frequency_hz is None
                 else 2.0 * math.pi * self.first_frequency_hz)
        stiffness = self.bending_stiffness_n_m2
        if stiffness is None:
            stiffness = self.mass_per_length_kg_per_m * (
                omega * self.span_m ** 2 / math.pi ** 2) ** 2     # Eq 5e: omega_1 = (pi/L)^2 ...
        return Bridge(self.bridge_id, self.span_m, stiffness, self.mass_per_length_kg_per_m,
                      self.damping_ratio, omega, self.deck_type)


@dataclass(frozen=True)
class Layout:
    """Where the dampers go: x [m] from the support and theta [rad] (None: the best at x)."""

    name: str
    position_m: float
    inclination_rad: Optional[float]


@dataclass(frozen=True)
class DamperDesign:
    """
    One design: N_d VEDs of shear area A [m^2] in one layout, a TMD or fluid dampers.

    ``n_dampers`` 0 is the bare deck. ``family`` ``ved`` (the default: the designs of earlier
    versions), ``tmd`` (one TMD of ``tmd_mass_ratio`` m_t / (m L / 2) at
    ``tmd_station_fraction`` x / L, Den Hartog's tuning or the ``tmd_frequency_ratio`` and
    ``tmd_damping_ratio`` given; ``n_dampers`` 1, no layout) or ``fluid`` (``n_dampers``
    linear fluid dampers of ``fluid_damping_coefficient_n_s_per_m`` c [N s/m] each on the
    layout's mounts; ``shear_area_m2`` 0).

    """

    n_dampers: int
    shear_area_m2: float
    layout: Optional[Layout]
    family: str = 'ved'
    tmd_mass_ratio: Optional[float] = None
    tmd_station_fraction: Optional[float] = None
    tmd_frequency_ratio: Optional[float] = None
    tmd_damping_ratio: Optional[float] = None
    fluid_damping_coefficient_n_s_per_m: Optional[float] = None

    @property
    def damper_family(self) -> str:
        """Return the family: ``bare``, ``ved``, ``tmd`` or ``fluid`` (:data:`FAMILIES`)."""
        if self.family == 'ved' and (self.n_dampers == 0 or self.layout is None):
            return 'bare'
        return self.family

    @property
    def tmd_tuning(self) -> str:
        """Return ``den_hartog`` or ``given`` (a TMD's tuning), '' for the other families."""
        if self.family != 'tmd':
            return ''
        return 'den_hartog' if self.tmd_frequency_ratio is None else 'given'

    @property
    def design_id(self) -> str:
        """
        Return a readable id.

        ``none``, ``4x0.12m2@near_support`` (VEDs), ``tmd0.02@0.5L`` (Den Hartog's tuning) or
        ``tmd0.02@0.5L_f0.98_z0.08``, ``4xfluid2e+06Nspm@paper``.

        """
        family = self.damper_family
        if family == 'bare':
            return 'none'
        if family == 'tmd':
            tuning = ('' if self.tmd_frequency_ratio is None else
                      f'_f{self.tmd_frequency_ratio:g}_z{self.tmd_damping_ratio:g}')
            return f'tmd{self.tmd_mass_ratio:g}@{self.tmd_station_fraction:g}L{tuning}'
        if family == 'fluid':
            return (f'{self.n_dampers}xfluid{self.fluid_damping_coefficient_n_s_per_m:g}Nspm@'
                    f'{self.layout.name}')
        return f'{self.n_dampers}x{self.shear_area_m2:g}m2@{self.layout.name}'


@dataclass(frozen=True)
class Analysis:
    """What one case computes: trains, the speed grid [km/h], modes, damper stiffness."""

    trains: tuple[str, ...]
    min_speed_kmh: float
    max_speed_kmh: float
    step_kmh: float
    refine_step_kmh: Optional[float]
    n_modes: int
    include_bare: bool
    include_damper_stiffness: bool


@dataclass(frozen=True)
class RejectedRow:
    """A row set aside: its number in the table (1 = first data row), id and the reason."""

    row: int
    bridge_id: str
    reason: str

    def line(self) -> str:
        """One line for stderr."""
        return f'row {self.row} ({self.bridge_id}): {self.reason}'


@dataclass(frozen=True)
class Study:
    """A study file read and checked: the valid bridges, the rejected rows, the grid."""

    description: str
    source: str
    bridges: tuple[BridgeRow, ...]
    rejected: tuple[RejectedRow, ...]
    material: VedMaterial
    shear_thickness_m: float
    eq3: Optional[Eq3Coefficients]
    temperatures_c: tuple[Optional[float], ...]
    designs: tuple[DamperDesign, ...]
    analysis: Analysis


def load_study(path: str | Path) -> Study:
    """
    Read a study YAML file (the bridge table it names is read relative to it).

    Raises
    ------
    ValueError
        One line naming the file, the key and the rule, for an error of the study itself.
        Bad bridge rows are not errors: they are in ``Study.rejected``.

    """
    path = Path(path)
    data = load_yaml(path, 'study file')
    return study_from_mapping(data, str(path), path.parent)


def study_from_mapping(data: Any, source: str = 'study', base: Path = Path('.')) -> Study:
    """Build a :class:`Study` from a parsed YAML mapping (see :func:`load_study`)."""
    if not isinstance(data, Mapping):
        raise ValueError(f'{source}: expected a mapping, got {type(data).__name__}')
    check_keys(data, _TOP_KEYS, '', source)
    for key in ('bridges', 'material'):
        if key not in data:
            raise ValueError(f'{source}: {key} is missing')
    if all(data.get(key) is None for key in ('dampers', 'tmd', 'fluid_dampers')):
        raise ValueError(f'{source}: dampers is missing (or tmd, fluid_dampers: at least one '
                         f'design family)')
    material_spec = _mapping(data['material'], 'material', _MATERIAL_KEYS, source, True)
    thickness = SHEAR_THICKNESS_M.check(material_spec['shear_thickness_m'],
                                        f'{source}: material.shear_thickness_m')
    material = _build(VedMaterial, source, 'material',
                      _number(material_spec['storage_modulus_pa'],
                              'material.storage_modulus_pa', source),
                      _number(material_spec['loss_factor'], 'material.loss_factor', source),
                      _number(material_spec['fractional_order'], 'material.fractional_order',
                              source))
    eq3, temperatures = None, (None,)
    if data.get('temperature') is not None:
        spec = _mapping(data['temperature'], 'temperature', _TEMPERATURE_KEYS, source, True)
        eq3_spec = _mapping(spec['eq3'], 'temperature.eq3', _EQ3_KEYS, source, True)
        eq3 = _build(Eq3Coefficients, source, 'temperature.eq3',
                     *(_number(eq3_spec[k], f'temperature.eq3.{k}', source) for k in _EQ3_KEYS))
        temperatures = tuple(TEMPERATURE_C.check(t, f'{source}: temperature.temperatures_c')
                             for t in _list(spec['temperatures_c'], 'temperature.temperatures_c',
                                            source))
    designs, layouts = (), ()
    if data.get('dampers') is not None:
        designs, layouts = _designs(data['dampers'], source)
    if data.get('tmd') is not None:
        designs += _tmd_designs(data['tmd'], source)
    if data.get('fluid_dampers') is not None:
        designs += _fluid_designs(data['fluid_dampers'], layouts, source)
    analysis = _analysis(data.get('analysis') or {}, source)
    if analysis.include_bare:
        designs = (DamperDesign(0, 0.0, None),) + designs
    description = data.get('description', Path(source).stem)
    if not isinstance(description, str):
        raise ValueError(f'{source}: description must be text, got {short(description)}')
    rows, rejected = read_bridges(data['bridges'], source, base)
    study = Study(description[:200], source, rows, rejected, material, thickness, eq3,
                  temperatures, designs, analysis)
    return study


def read_bridges(spec: Any, source: str, base: Path = Path('.')
                 ) -> tuple[tuple[BridgeRow, ...], tuple[RejectedRow, ...]]:
    """
    Read the bridge table: a CSV or YAML file name (relative to ``base``) or an inline list.

    A YAML table file holds ``{bridges: [...]}`` or the list itself. Columns are
    :data:`COLUMNS`; an unknown column (a typo) is an error for the whole table, naming the
    nearest valid one. Bad rows are returned apart, with the reason.

    """
    label = source
    if isinstance(spec, str):
        path = Path(spec) if Path(spec).is_absolute() else base / spec
        label = str(path)
        if path.suffix.lower() == '.csv':
            records = _read_csv(path)
        elif path.suffix.lower() in ('.yaml', '.yml'):
            loaded = load_yaml(path, 'bridge table')
            if isinstance(loaded, Mapping):
                check_keys(loaded, ('bridges',), '', label)
                loaded = loaded.get('bridges')
            records = loaded
        else:
            raise ValueError(f'{source}: bridges must name a .csv or .yaml file or be a list, '
                             f'got {short(spec)}')
    else:
        records = spec
    if not isinstance(records, list) or not records:
        raise ValueError(f'{label}: the bridge table must be a non-empty list of rows')
    if len(records) > MAX_BRIDGES:
        raise ValueError(f'{label}: {len(records)} bridges, at most {MAX_BRIDGES}')
    rows, rejected, seen = [], [], set()
    for number, record in enumerate(records, start=1):
        if isinstance(record, _BadRecord):
            rejected.append(RejectedRow(number, '?', record.reason))
            continue
        if not isinstance(record, Mapping):
            rejected.append(RejectedRow(number, '?', f'expected a mapping, got {short(record)}'))
            continue
        check_keys(record, COLUMNS, '', f'{label} row {number}')
        bridge_id = str(record.get('bridge_id') or '?')
        try:
            row = bridge_row(record)
            if row.bridge_id in seen:
                raise ValueError(f'bridge_id {row.bridge_id!r} is used by an earlier row')
        except ValueError as error:
            rejected.append(RejectedRow(number, bridge_id[:64], str(error)))
            continue
        seen.add(row.bridge_id)
        rows.append(row)
    return tuple(rows), tuple(rejected)


def bridge_row(record: Mapping[str, Any]) -> BridgeRow:
    """
    One row checked against the bounds; ValueError naming the column, the value and the rule.

    Values may be numbers (YAML) or text (CSV); an empty text is a missing value.

    """
    values = {k: v for k, v in record.items() if not (isinstance(v, str) and not v.strip())
              and v is not None}
    for key in REQUIRED_COLUMNS:
        if key not in values:
            raise ValueError(f'{key} is missing')
    bridge_id = str(values['bridge_id']).strip()
    if not BRIDGE_ID.match(bridge_id):
        raise ValueError(f'bridge_id must be 1-64 letters, digits, _ . - (a directory name), '
                         f'got {short(bridge_id)}')
    track_form = str(values['track_form']).strip()
    if track_form not in eurocode.TRACK_FORMS:
        raise ValueError(f'track_form must be one of {", ".join(eurocode.TRACK_FORMS)}, '
                         f'got {short(track_form)}')
    deck_type = str(values.get('deck_type', 'prestressed_concrete')).strip()
    if deck_type not in eurocode.DECK_TYPES:
        raise ValueError(f'deck_type must be one of {", ".join(eurocode.DECK_TYPES)}, '
                         f'got {short(deck_type)}')
    if 'first_frequency_hz' not in values and 'bending_stiffness_n_m2' not in values:
        raise ValueError('first_frequency_hz or bending_stiffness_n_m2 is needed (both missing)')
    numbers = {}
    for key, bound in (('span_m', SPAN_M), ('mass_per_length_kg_per_m', MASS_PER_LENGTH),
                       ('damping_ratio', DAMPING_RATIO), ('eccentricity_m', ECCENTRICITY_M),
                       ('first_frequency_hz', FIRST_FREQUENCY_HZ),
                       ('bending_stiffness_n_m2', BENDING_STIFFNESS),
                       ('max_line_speed_kmh', SPEED_KMH)):
        if key in values:
            numbers[key] = bound.check(_as_number(values[key]), key)
    row = BridgeRow(bridge_id=bridge_id, track_form=track_form, deck_type=deck_type, **numbers)
    row.bridge()            # the library's own checks (Bridge.__post_init__)
    return row


def _read_csv(path: Path) -> list[dict[str, str]]:
    try:
        size = path.stat().st_size
        if size > 64 * MAX_BYTES:
            raise ValueError(f'{path}: {size} bytes, at most {64 * MAX_BYTES}')
        text = path.read_text(encoding='utf-8-sig')
    except OSError as error:
        raise ValueError(f'cannot read bridge table {path}: {error.strerror or error}') from None
    except UnicodeDecodeError:
        raise ValueError(f'bridge table {path} is not UTF-8 text') from None
    lines = [line for line in text.splitlines() if not line.lstrip().startswith('#')]
    reader = csv.DictReader(io.StringIO('\n'.join(lines)))
    if not reader.fieldnames:
        raise ValueError(f'{path}: no header row')
    check_keys({k.strip(): None for k in reader.fieldnames}, COLUMNS, '', str(path))
    records: list = []
    for record in reader:
        if None in record:
            records.append(_BadRecord(f'{len(record[None])} more cells than the header has '
                                      f'columns'))
        else:
            records.append({(k or '').strip(): v for k, v in record.items()})
    return records


@dataclass(frozen=True)
class _BadRecord:
    """A CSV line that is not a row of the header's columns."""

    reason: str


def _as_number(value: Any) -> Any:
    if isinstance(value, str):
        try:
            return float(value.strip())
        except ValueError:
            return value.strip()
    return value


def _counts(spec: Any, where: str, source: str) -> list[int]:
    counts = [DAMPER_COUNT.check(n, f'{source}: {where}')
              for n in _list(spec, where, source)]
    for n in counts:
        if n % 4:
            raise ValueError(f'{source}: {where} must be multiples of 4 (symmetric '
                             f'layout, Section 3.2), got {n}')
    return counts


def _designs(spec: Any, source: str) -> tuple[tuple[DamperDesign, ...], tuple[Layout, ...]]:
    spec = _mapping(spec, 'dampers', _DAMPER_KEYS, source, True)
    counts = _counts(spec['n_dampers'], 'dampers.n_dampers', source)
    areas = [SHEAR_AREA_M2.check(a, f'{source}: dampers.shear_area_m2')
             for a in _list(spec['shear_area_m2'], 'dampers.shear_area_m2', source)]
    layouts = _layouts(spec['layouts'], 'dampers.layouts', source)
    return (tuple(DamperDesign(n, a, layout) for layout in layouts for n in counts
                  for a in areas), layouts)


def _tmd_designs(spec: Any, source: str) -> tuple[DamperDesign, ...]:
    spec = _mapping(spec, 'tmd', _TMD_KEYS, source, False)
    if 'mass_ratios' not in spec:
        raise ValueError(f'{source}: tmd.mass_ratios is missing')
    ratios = [TMD_MASS_RATIO.check(mu, f'{source}: tmd.mass_ratios')
              for mu in _list(spec['mass_ratios'], 'tmd.mass_ratios', source)]
    fraction = TMD_STATION_FRACTION.check(spec.get('station_span_fraction', 0.5),
                                          f'{source}: tmd.station_span_fraction')
    tuning = spec.get('tuning', 'den_hartog')
    f = z = None
    if isinstance(tuning, str) and tuning != 'den_hartog':
        raise ValueError(f'{source}: tmd.tuning must be den_hartog or a mapping of '
                         f'frequency_ratio and damping_ratio, got {short(tuning)}')
    if tuning != 'den_hartog':
        tuning = _mapping(tuning, 'tmd.tuning', _TUNING_KEYS, source, True)
        f = TMD_FREQUENCY_RATIO.check(tuning['frequency_ratio'],
                                      f'{source}: tmd.tuning.frequency_ratio')
        z = TMD_DAMPING_RATIO.check(tuning['damping_ratio'],
                                    f'{source}: tmd.tuning.damping_ratio')
    if len(set(ratios)) != len(ratios):
        raise ValueError(f'{source}: tmd.mass_ratios must be unique')
    return tuple(DamperDesign(1, 0.0, None, 'tmd', mu, fraction, f, z) for mu in ratios)


def _fluid_designs(spec: Any, layouts: tuple[Layout, ...],
                   source: str) -> tuple[DamperDesign, ...]:
    spec = _mapping(spec, 'fluid_dampers', _FLUID_KEYS, source, False)
    for key in ('n_dampers', 'damping_coefficients_n_s_per_m'):
        if key not in spec:
            raise ValueError(f'{source}: fluid_dampers.{key} is missing')
    counts = _counts(spec['n_dampers'], 'fluid_dampers.n_dampers', source)
    where = 'fluid_dampers.damping_coefficients_n_s_per_m'
    coefficients = [FLUID_COEFFICIENT.check(c, f'{source}: {where}')
                    for c in _list(spec['damping_coefficients_n_s_per_m'], where, source)]
    if spec.get('layouts') is not None:
        layouts = _layouts(spec['layouts'], 'fluid_dampers.layouts', source)
    elif not layouts:
        raise ValueError(f'{source}: fluid_dampers.layouts is missing (without dampers.layouts '
                         f'to share)')
    return tuple(DamperDesign(n, 0.0, layout, 'fluid', fluid_damping_coefficient_n_s_per_m=c)
                 for layout in layouts for n in counts for c in coefficients)


def _layouts(spec: Any, where_list: str, source: str) -> tuple[Layout, ...]:
    layouts = []
    for k, item in enumerate(_list(spec, where_list, source)):
        where = f'{where_list}[{k}]'
        item = _mapping(item, where, _LAYOUT_KEYS, source, False)
        for key in ('name', 'position_m'):
            if key not in item:
                raise ValueError(f'{source}: {where}.{key} is missing')
        name = item['name']
        if not isinstance(name, str) or not BRIDGE_ID.match(name):
            raise ValueError(f'{source}: {where}.name must be 1-64 letters, digits, _ . -, '
                             f'got {short(name)}')
        position = DAMPER_POSITION_M.check(item['position_m'], f'{source}: {where}.position_m')
        theta = item.get('inclination_rad', 'best')
        theta = None if theta == 'best' else INCLINATION_RAD.check(
            theta, f'{source}: {where}.inclination_rad (or "best")')
        layouts.append(Layout(name, position, theta))
    if len({layout.name for layout in layouts}) != len(layouts):
        raise ValueError(f'{source}: {where_list} names must be unique')
    return tuple(layouts)


def _analysis(spec: Any, source: str) -> Analysis:
    spec = _mapping(spec, 'analysis', _ANALYSIS_KEYS, source, False)
    trains = spec.get('trains', 'HSLM-A')
    if trains == 'HSLM-A':
        trains = list(HSLM_A_NAMES)
    trains = _list(trains, 'analysis.trains', source)
    for name in trains:
        if not isinstance(name, str) or name.lower().endswith(('.yaml', '.yml', '.csv')):
            raise ValueError(f'{source}: analysis.trains must be train names (HSLM-A1..A10, '
                             f'HSLM-B<N>-<d>, {", ".join(real_train_names())}), '
                             f'got {short(name)}')
        try:
            get_train(name)
        except ValueError as error:
            raise ValueError(f'{source}: analysis.trains: {error}') from None
    low = SPEED_KMH.check(spec.get('min_speed_kmh', 100.0), f'{source}: analysis.min_speed_kmh')
    high = SPEED_KMH.check(spec.get('max_speed_kmh', 420.0), f'{source}: analysis.max_speed_kmh')
    if high < low:
        raise ValueError(f'{source}: analysis.max_speed_kmh {high:g} is below min_speed_kmh '
                         f'{low:g}')
    step = STEP_KMH.check(spec.get('step_kmh', 1.0), f'{source}: analysis.step_kmh')
    refine = spec.get('refine_step_kmh', 0.1)
    refine = None if refine is None else STEP_KMH.check(refine,
                                                        f'{source}: analysis.refine_step_kmh')
    n_modes = N_MODES.check(spec.get('n_modes', 1), f'{source}: analysis.n_modes')
    flags = []
    for key in ('include_bare', 'include_damper_stiffness'):
        value = spec.get(key, True)
        if not isinstance(value, bool):
            raise ValueError(f'{source}: analysis.{key} must be true or false, got '
                             f'{short(value)}')
        flags.append(value)
    return Analysis(tuple(dict.fromkeys(trains)), low, high, step, refine, n_modes, *flags)


def _mapping(value: Any, where: str, keys: Sequence[str], source: str,
             require_all: bool) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f'{source}: {where} must be a mapping, got {short(value)}')
    check_keys(value, keys, where, source)
    if require_all:
        for key in keys:
            if key not in value:
                raise ValueError(f'{source}: {where}.{key} is missing')
    return value


def _list(value: Any, where: str, source: str) -> list:
    if not isinstance(value, list):
        value = [value]
    if not 1 <= len(value) <= MAX_GRID:
        raise ValueError(f'{source}: {where} must hold 1 to {MAX_GRID} values, got '
                         f'{len(value)}')
    if len(set(map(repr, value))) != len(value):
        raise ValueError(f'{source}: {where} has a value twice: {short(value)}')
    return value


def _number(value: Any, what: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f'{source}: {what} must be a finite number, got {short(value)}')
    return float(value)


def _build(kind: type, source: str, where: str, *values: Any) -> Any:
    try:
        return kind(*values)
    except ValueError as error:
        raise ValueError(f'{source}: {where}: {error}') from None


__all__ = ['Analysis', 'BridgeRow', 'COLUMNS', 'DamperDesign', 'FAMILIES', 'Layout', 'load_study',
           'MAX_CASES', 'read_bridges', 'RejectedRow', 'Study', 'study_from_mapping']
