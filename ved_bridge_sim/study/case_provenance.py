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
What a study's results carry of where they came from.

A case's inputs and key, every file's provenance.

Every result row holds the inputs that define its case (:data:`KEY_COLUMNS`, with
``bridge_id`` from the partition) and the speed axis of its arrays (``speeds_kmh``). The case
key is the SHA-256 of those inputs as canonical JSON (:func:`case_key`), so it can be recomputed
from a row read back. Every Parquet file carries, in its key-value metadata, the code that wrote
it (package version, source hash, git commit and dirty flag), the study (its hash, its file's
path, SHA-256 and text) and the library versions (:func:`file_metadata`). The format is in
docs/STUDY.md.
"""

from __future__ import annotations

import datetime
import hashlib
import math
from pathlib import Path
import platform
import socket
from typing import Any, Optional, Protocol

from .inventory import Analysis, BridgeRow, DamperDesign

from ..physics.dampers import Eq3Coefficients, VedMaterial
from ..provenance import canonical_json, distribution_versions, source_revision

# How a study linearises the dampers: Eq 8 with the energy-equivalent dashpot of Eq 1
# (physics.modal.Linearisation's reading, docs/VALIDATION.md).
DAMPER_CONVENTION = 'consistent'

# (column, kind) of the inputs a result row holds beside its results; kinds as in
# cases.RESULT_FIELDS. The bridge table's own columns keep its names; the two of n0 and EI, and
# theta, are the values given (null when not), since the row's first_frequency_hz and
# inclination_rad are what the case computed.
INPUT_FIELDS: tuple[tuple[str, str], ...] = (
    ('mass_per_length_kg_per_m', 'float'), ('given_first_frequency_hz', 'float'),
    ('given_bending_stiffness_n_m2', 'float'), ('damping_ratio', 'float'),
    ('eccentricity_m', 'float'), ('deck_type', 'str'), ('max_line_speed_kmh', 'float'),
    ('given_inclination_rad', 'float'),
    ('material_storage_modulus_pa', 'float'), ('loss_factor', 'float'),
    ('fractional_order', 'float'), ('shear_thickness_m', 'float'),
    ('eq3_a0_pa', 'float'), ('eq3_mu', 'float'), ('eq3_beta_m3_per_j', 'float'),
    ('eq3_nu_j_per_m3_k', 'float'), ('eq3_reference_temperature_c', 'float'),
    ('trains', 'list_str'), ('analysis_min_speed_kmh', 'float'),
    ('analysis_max_speed_kmh', 'float'), ('refine_step_kmh', 'float'), ('n_modes', 'int'),
    ('include_damper_stiffness', 'bool'), ('damper_convention', 'str'),
    ('bending_stiffness_n_m2', 'float'), ('speeds_kmh', 'list_float'),
    ('damper_family', 'str'), ('tmd_mass_ratio', 'float'),
    ('tmd_station_span_fraction', 'float'), ('tmd_tuning', 'str'),
    ('tmd_given_frequency_ratio', 'float'), ('tmd_given_damping_ratio', 'float'),
    ('fluid_damping_coefficient_n_s_per_m', 'float'),
)

# The columns whose values define a case, in the order of docs/STUDY.md; the key is the SHA-256
# of them (case_key). bridge_id is the partition column.
KEY_COLUMNS: tuple[str, ...] = (
    'bridge_id', 'span_m', 'mass_per_length_kg_per_m', 'given_first_frequency_hz',
    'given_bending_stiffness_n_m2', 'damping_ratio', 'track_form', 'eccentricity_m',
    'deck_type', 'max_line_speed_kmh',
    'n_dampers', 'shear_area_m2', 'layout', 'position_m', 'given_inclination_rad',
    'temperature_c',
    'material_storage_modulus_pa', 'loss_factor', 'fractional_order', 'shear_thickness_m',
    'eq3_a0_pa', 'eq3_mu', 'eq3_beta_m3_per_j', 'eq3_nu_j_per_m3_k',
    'eq3_reference_temperature_c',
    'trains', 'analysis_min_speed_kmh', 'analysis_max_speed_kmh', 'step_kmh',
    'refine_step_kmh', 'n_modes', 'include_damper_stiffness', 'damper_convention',
    'package_version',
)

# The columns that define a TMD or fluid-damper case beside KEY_COLUMNS: part of the key of
# those cases only, so that the keys of the bare and VED cases (and of datasets of earlier
# versions, which hold no other family) are unchanged.
FAMILY_KEY_COLUMNS: tuple[str, ...] = (
    'damper_family', 'tmd_mass_ratio', 'tmd_station_span_fraction', 'tmd_tuning',
    'tmd_given_frequency_ratio', 'tmd_given_damping_ratio',
    'fluid_damping_coefficient_n_s_per_m',
)
KEYED_FAMILIES = ('tmd', 'fluid')

# Libraries whose versions every file names (they compute, or write, the rows).
VERSIONED_DISTRIBUTIONS = ('numpy', 'scipy', 'numba', 'pyarrow', 'dask', 'distributed')
METADATA_PREFIX = 'ved_bridge_sim.'


class CaseInputs(Protocol):
    """The values a case is defined by (a :class:`.cases.CaseSpec`): its key is theirs."""

    bridge: BridgeRow
    design: DamperDesign
    temperature_c: Optional[float]
    material: VedMaterial
    shear_thickness_m: float
    eq3: Optional[Eq3Coefficients]
    analysis: Analysis


def _number(value: Optional[float]) -> Optional[float]:
    return None if value is None else float(value)


def case_inputs(case: CaseInputs, package_version: str) -> dict[str, Any]:
    """
    Return the values that define a case, by column name (:data:`KEY_COLUMNS`), None when absent.

    Parameters
    ----------
    case : CaseInputs
        The case (a :class:`.cases.CaseSpec`): bridge, design, temperature, material, analysis.
    package_version : str
        The version of the package computing it (part of the key).

    Returns
    -------
    dict
        Floats as float, counts as int, flags as bool, the trains as a list of names:
        the values a Parquet row holds, so that the key recomputed from a row read back equals
        the key.

    """
    bridge, design, analysis = case.bridge, case.design, case.analysis
    layout = design.layout if design.n_dampers else None
    family = design.damper_family
    position = _number(layout.position_m) if layout else None
    if family == 'tmd':
        position = float(design.tmd_station_fraction * bridge.span_m)
    eq3 = case.eq3
    return {
        'bridge_id': bridge.bridge_id,
        'span_m': float(bridge.span_m),
        'mass_per_length_kg_per_m': float(bridge.mass_per_length_kg_per_m),
        'given_first_frequency_hz': _number(bridge.first_frequency_hz),
        'given_bending_stiffness_n_m2': _number(bridge.bending_stiffness_n_m2),
        'damping_ratio': float(bridge.damping_ratio),
        'track_form': bridge.track_form,
        'eccentricity_m': float(bridge.eccentricity_m),
        'deck_type': bridge.deck_type,
        'max_line_speed_kmh': _number(bridge.max_line_speed_kmh),
        'n_dampers': int(design.n_dampers),
        'shear_area_m2': float(design.shear_area_m2),
        'layout': layout.name if layout else 'none',
        'position_m': position,
        'given_inclination_rad': _number(layout.inclination_rad) if layout else None,
        'temperature_c': _number(case.temperature_c),
        'material_storage_modulus_pa': float(case.material.storage_modulus_pa),
        'loss_factor': float(case.material.loss_factor),
        'fractional_order': float(case.material.fractional_order),
        'shear_thickness_m': float(case.shear_thickness_m),
        'eq3_a0_pa': _number(eq3.a0_pa) if eq3 else None,
        'eq3_mu': _number(eq3.mu) if eq3 else None,
        'eq3_beta_m3_per_j': _number(eq3.beta_m3_per_j) if eq3 else None,
        'eq3_nu_j_per_m3_k': _number(eq3.nu_j_per_m3_k) if eq3 else None,
        'eq3_reference_temperature_c': _number(eq3.reference_temperature_c) if eq3 else None,
        'trains': list(analysis.trains),
        'analysis_min_speed_kmh': float(analysis.min_speed_kmh),
        'analysis_max_speed_kmh': float(analysis.max_speed_kmh),
        'step_kmh': float(analysis.step_kmh),
        'refine_step_kmh': _number(analysis.refine_step_kmh),
        'n_modes': int(analysis.n_modes),
        'include_damper_stiffness': bool(analysis.include_damper_stiffness),
        'damper_convention': DAMPER_CONVENTION,
        'package_version': package_version,
        'damper_family': family,
        'tmd_mass_ratio': _number(design.tmd_mass_ratio) if family == 'tmd' else None,
        'tmd_station_span_fraction': (_number(design.tmd_station_fraction)
                                      if family == 'tmd' else None),
        'tmd_tuning': design.tmd_tuning if family == 'tmd' else None,
        'tmd_given_frequency_ratio': (_number(design.tmd_frequency_ratio)
                                      if family == 'tmd' else None),
        'tmd_given_damping_ratio': (_number(design.tmd_damping_ratio)
                                    if family == 'tmd' else None),
        'fluid_damping_coefficient_n_s_per_m': (
            _number(design.fluid_damping_coefficient_n_s_per_m) if family == 'fluid' else None),
    }


def case_key(inputs: dict[str, Any]) -> str:
    """
    Return the case key: SHA-256 (64 hex characters) of the inputs as canonical JSON.

    The JSON object of the :data:`KEY_COLUMNS` (and, for a TMD or fluid-damper case, the
    :data:`FAMILY_KEY_COLUMNS`; a NaN written as null), keys sorted, no
    spaces (``separators=(',', ':')``), non-ASCII escaped, encoded as UTF-8.

    Parameters
    ----------
    inputs : dict
        At least the :data:`KEY_COLUMNS` (:func:`case_inputs`, or a result row with its
        ``bridge_id``).

    """
    values = {}
    columns = KEY_COLUMNS
    if inputs.get('damper_family') in KEYED_FAMILIES:
        columns = KEY_COLUMNS + FAMILY_KEY_COLUMNS
    for name in columns:
        value = inputs[name]
        values[name] = None if isinstance(value, float) and math.isnan(value) else value
    return hashlib.sha256(canonical_json(values).encode()).hexdigest()


def input_columns(case: CaseInputs, package_version: str) -> dict[str, Any]:
    """
    Return the inputs of a case as a result row holds them (all but ``bridge_id``, the partition).

    Adds ``bending_stiffness_n_m2``, the EI the deck model used (given, or from n0 by Eq 5e).

    """
    columns = case_inputs(case, package_version)
    del columns['bridge_id']
    columns['bending_stiffness_n_m2'] = float(case.bridge.bridge().bending_stiffness_n_m2)
    return columns


# Datasets of versions before the keys were full SHA-256 digests: 32 hex characters, the
# study hash too, no inputs nor provenance in their files.
LEGACY_HASH_LENGTH = 32


def is_legacy_study_hash(study_hash: Any) -> bool:
    """Whether a ``_study.json`` study hash is of the 32-character keys of earlier versions."""
    return isinstance(study_hash, str) and len(study_hash) == LEGACY_HASH_LENGTH


def legacy_dataset_message(out_dir: Path) -> str:
    """Return the one line refusing to resume or extend a dataset of an earlier version."""
    return (f'{out_dir} was written by an earlier version of ved_bridge_sim (32-character case '
            f'keys, no inputs or provenance in its files): it cannot be resumed or extended; '
            f'give another --out to run the study again (--report still reads it)')


def study_file_provenance(source: str) -> dict[str, str]:
    """
    ``study_file`` (the path given), ``study_file_sha256`` and ``study_file_text``.

    The hash is of the file's bytes, the text its UTF-8 text, both as read now; both '' when
    ``source`` is not a readable file (a study built from a mapping).

    """
    path = Path(source)
    try:
        data = path.read_bytes() if path.is_file() else None
    except OSError:
        data = None
    if data is None:
        return {'study_file': source, 'study_file_sha256': '', 'study_file_text': ''}
    return {'study_file': source, 'study_file_sha256': hashlib.sha256(data).hexdigest(),
            'study_file_text': data.decode('utf-8', errors='replace')}


def file_metadata(study_source: str, study_hash: str, description: str,
                  package_version: str) -> dict[str, str]:
    """
    Return the key-value metadata of every Parquet file a run writes.

    The keys are prefixed ``ved_bridge_sim.``.

    Parameters
    ----------
    study_source : str
        The study file's path (:attr:`Study.source`).
    study_hash : str
        The study's hash (SHA-256 of its sorted case keys, as in ``_study.json``).
    description : str
        The study's description.
    package_version : str
        The version of the package writing the files (``package_version``).

    Returns
    -------
    dict of str to str
        ``package_version``, ``package_sources_sha256``, ``git_commit``, ``git_dirty``
        (``true`` / ``false``; both '' outside a git work tree), ``study_hash``,
        ``study_description``, ``study_file``, ``study_file_sha256``, ``study_file_text``,
        ``run_started_utc``, ``host``, ``python_version`` and ``<library>_version`` of
        :data:`VERSIONED_DISTRIBUTIONS`: the process that writes the files (the workers are
        held to the package version by the key).

    """
    values = {'package_version': package_version, **source_revision(),
              'study_hash': study_hash, 'study_description': description,
              **study_file_provenance(study_source),
              'run_started_utc': datetime.datetime.now(datetime.timezone.utc).isoformat(),
              'host': socket.gethostname(), 'python_version': platform.python_version(),
              **distribution_versions(VERSIONED_DISTRIBUTIONS)}
    return {f'{METADATA_PREFIX}{name}': value for name, value in values.items()}


__all__ = ['case_inputs', 'case_key', 'DAMPER_CONVENTION', 'FAMILY_KEY_COLUMNS',
           'file_metadata', 'input_columns', 'KEYED_FAMILIES',
           'INPUT_FIELDS', 'is_legacy_study_hash', 'KEY_COLUMNS', 'legacy_dataset_message',
           'METADATA_PREFIX', 'study_file_provenance']
