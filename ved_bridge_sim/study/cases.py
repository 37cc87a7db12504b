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
One case of a study: a bridge, a damper design (or none) and a temperature -> one result row.

A case computes, with the physics library's public functions, the envelope of exact mid-span
peaks over the study's trains (default the ten HSLM-A) and speeds (default 100 km/h to
1.2 x the line speed, or 420 km/h, at 1 km/h, maxima refined to 0.1 km/h) of the first mode
(``analysis.n_modes``), with the dampers linearised by Eq 8 (consistent reading, damper
stiffness included) and their material at the case's temperature by Eq 3 (W = 0). The
verdicts are EN 1990 A2.4.4.2.1(4)P (deck acceleration, 3.5 / 5 m/s^2 by track form) and
L / 600 (displacement), as :func:`ved_bridge_sim.physics.sweep.compliance` gives them.

Every case has a stable key: the SHA-256 of its inputs (as canonical JSON) and the package
version, so a resumed or repeated study recognises the cases it has already computed. A row
holds those inputs and the speed axis of its envelope (``provenance``).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import time
from typing import Any, Optional

import numpy as np

from .case_provenance import case_inputs, case_key, DAMPER_CONVENTION, input_columns, INPUT_FIELDS
from .inventory import Analysis, BridgeRow, DamperDesign, Study

from .. import __version__
from ..physics import kernels
from ..physics.dampers import Eq3Coefficients, symmetric_retrofit, VedMaterial, VedRetrofit
from ..physics.modal import build_modal_system, Linearisation, ModalSystem
from ..physics.optimise import best_inclination_rad
from ..physics.sweep import compliance, default_speeds_kmh, envelope
from ..physics.trains import get_train

# EN 1991-2 6.4.6.2: speeds up to 1.2 x the maximum line speed.
DESIGN_SPEED_FACTOR = 1.2
VERDICTS = ('pass', 'fail', 'invalid')

# (column, kind) of a result row, in order; kinds: str, float, int, bool, list_str, list_float.
RESULT_FIELDS: tuple[tuple[str, str], ...] = (
    ('key', 'str'), ('design_id', 'str'), ('n_dampers', 'int'), ('shear_area_m2', 'float'),
    ('layout', 'str'), ('position_m', 'float'), ('inclination_rad', 'float'),
    ('temperature_c', 'float'), ('storage_modulus_pa', 'float'),
    ('first_frequency_hz', 'float'), ('total_damping_ratio', 'float'),
    ('track_form', 'str'), ('span_m', 'float'),
    ('min_speed_kmh', 'float'), ('max_speed_kmh', 'float'), ('step_kmh', 'float'),
    ('peak_acceleration_m_per_s2', 'float'), ('critical_train', 'str'),
    ('critical_speed_kmh', 'float'), ('acceleration_limit_m_per_s2', 'float'),
    ('acceleration_margin_m_per_s2', 'float'),
    ('peak_displacement_m', 'float'), ('displacement_critical_train', 'str'),
    ('displacement_critical_speed_kmh', 'float'), ('displacement_limit_m', 'float'),
    ('displacement_margin_m', 'float'),
    ('acceleration_ok', 'bool'), ('displacement_ok', 'bool'), ('verdict', 'str'),
    ('reason', 'str'),
    ('train_names', 'list_str'), ('train_peak_acceleration_m_per_s2', 'list_float'),
    ('train_critical_speed_kmh', 'list_float'), ('train_peak_displacement_m', 'list_float'),
    ('envelope_acceleration_m_per_s2', 'list_float'), ('envelope_displacement_m', 'list_float'),
    ('package_version', 'str'), ('compute_s', 'float'),
) + INPUT_FIELDS


@dataclass(frozen=True)
class CaseSpec:
    """Everything one case depends on (plain values: it travels to the Dask workers)."""

    bridge: BridgeRow
    design: DamperDesign
    temperature_c: Optional[float]
    material: VedMaterial
    shear_thickness_m: float
    eq3: Optional[Eq3Coefficients]
    analysis: Analysis

    @property
    def key(self) -> str:
        """SHA-256 (hex, 64 characters) of the inputs and the package version."""
        return case_key(case_inputs(self, __version__))

    @property
    def speeds_kmh(self) -> np.ndarray:
        """Return the speed grid [km/h]: min to min(max, 1.2 x line speed) at the step."""
        high = self.analysis.max_speed_kmh
        if self.bridge.max_line_speed_kmh is not None:
            high = DESIGN_SPEED_FACTOR * self.bridge.max_line_speed_kmh
        high = max(high, self.analysis.min_speed_kmh)
        return default_speeds_kmh(self.analysis.min_speed_kmh, high, self.analysis.step_kmh)

    def material_at_temperature(self) -> VedMaterial:
        """G_E at the case's temperature by Eq 3 (W = 0), G_C = eta G_E; else the nominal."""
        if self.eq3 is None or self.temperature_c is None:
            return self.material
        return self.eq3.material(self.material.loss_factor, self.material.fractional_order,
                                 0.0, self.temperature_c)

    def retrofit(self) -> Optional[VedRetrofit]:
        """Return the dampers of the design on this deck (None for the bare deck)."""
        design = self.design
        if design.n_dampers == 0 or design.layout is None:
            return None
        layout = design.layout
        theta = layout.inclination_rad
        if theta is None:
            theta = best_inclination_rad(layout.position_m, self.bridge.eccentricity_m,
                                         self.bridge.span_m)
        return symmetric_retrofit(self.material_at_temperature(), design.n_dampers,
                                  layout.position_m, theta, design.shear_area_m2,
                                  self.shear_thickness_m, self.bridge.eccentricity_m,
                                  self.bridge.span_m)

    def system(self) -> ModalSystem:
        """Build the linearised modal model (Eq 4 with Eq 8) of the case."""
        return build_modal_system(
            self.bridge.bridge(), self.retrofit(),
            Linearisation(reading=DAMPER_CONVENTION,
                          include_damper_stiffness=self.analysis.include_damper_stiffness),
            self.analysis.n_modes)


def study_cases(study: Study) -> tuple[list[CaseSpec], list[tuple[int, str, str]]]:
    """
    Every case of a study, and the (row, bridge id, reason) of designs that cannot be built.

    A design that does not fit a deck (a mount beyond mid-span) is checked here, before
    anything runs, so it is reported with its bridge rather than computed.

    """
    cases, bad = [], []
    row_of = {}
    for number, row in enumerate(study.bridges, start=1):
        row_of[row.bridge_id] = number
    for row in study.bridges:
        for design in study.designs:
            temperatures = (None,) if design.n_dampers == 0 else study.temperatures_c
            for temperature in temperatures:
                case = CaseSpec(row, design, temperature, study.material,
                                study.shear_thickness_m, study.eq3, study.analysis)
                try:
                    case.retrofit()
                except ValueError as error:
                    bad.append((row_of[row.bridge_id], row.bridge_id,
                                f'design {design.design_id}: {error}'))
                    break
                cases.append(case)
    return cases, bad


def run_case(case: CaseSpec) -> dict[str, Any]:
    """
    Compute one case: the envelope, the verdicts and margins, the critical train and speed.

    A ``ValueError`` of the physics library (an input it refuses) gives a row with verdict
    ``invalid`` and the reason, so that the case is recorded as done rather than retried.

    """
    # one case per worker thread: Dask's workers are the parallelism, numba's threads would
    # only compete with them for the cores (kernels.on_calling_thread)
    with kernels.on_calling_thread():
        return _run_case(case)


def _run_case(case: CaseSpec) -> dict[str, Any]:
    started = time.perf_counter()
    design = case.design
    row: dict[str, Any] = {name: None for name, _ in RESULT_FIELDS}
    row.update(input_columns(case, __version__))
    row.update(key=case.key, design_id=design.design_id, n_dampers=design.n_dampers,
               shear_area_m2=design.shear_area_m2,
               layout=design.layout.name if design.layout else 'none',
               position_m=design.layout.position_m if design.layout else math.nan,
               temperature_c=math.nan if case.temperature_c is None else case.temperature_c,
               track_form=case.bridge.track_form, span_m=case.bridge.span_m,
               package_version=__version__, reason='')
    try:
        retrofit = case.retrofit()
        system = case.system()
        speeds = case.speeds_kmh
        trains = [get_train(name) for name in case.analysis.trains]
        result = envelope(system, trains, speeds, case.analysis.refine_step_kmh)
        rows = compliance(result, case.bridge.span_m, case.bridge.track_form)
    except ValueError as error:
        row.update(verdict='invalid', reason=' '.join(str(error).split())[:300],
                   compute_s=time.perf_counter() - started)
        return row
    acc = result.worst('acceleration')
    disp = result.worst('displacement')
    acc_limit = rows[0].acceleration_limit_m_per_s2
    disp_limit = rows[0].displacement_limit_m
    acc_ok = all(r.acceleration_ok for r in rows)
    disp_ok = all(r.displacement_ok for r in rows)
    row.update(
        inclination_rad=(retrofit.mounts[0].inclination_rad if retrofit else math.nan),
        storage_modulus_pa=(retrofit.material.storage_modulus_pa if retrofit else math.nan),
        first_frequency_hz=float(system.first_frequency_hz),
        total_damping_ratio=float(system.total_damping_ratio),
        min_speed_kmh=float(speeds[0]), max_speed_kmh=float(speeds[-1]),
        step_kmh=case.analysis.step_kmh,
        peak_acceleration_m_per_s2=acc.value, critical_train=acc.train,
        critical_speed_kmh=acc.speed_kmh, acceleration_limit_m_per_s2=acc_limit,
        acceleration_margin_m_per_s2=acc_limit - acc.value,
        peak_displacement_m=disp.value, displacement_critical_train=disp.train,
        displacement_critical_speed_kmh=disp.speed_kmh, displacement_limit_m=disp_limit,
        displacement_margin_m=disp_limit - disp.value,
        acceleration_ok=acc_ok, displacement_ok=disp_ok,
        verdict='pass' if acc_ok and disp_ok else 'fail',
        train_names=[r.train for r in rows],
        train_peak_acceleration_m_per_s2=[r.peak_acceleration_m_per_s2 for r in rows],
        train_critical_speed_kmh=[r.speed_of_peak_acceleration_kmh for r in rows],
        train_peak_displacement_m=[r.peak_displacement_m for r in rows],
        envelope_acceleration_m_per_s2=result.peak_acceleration_m_per_s2.max(axis=0).tolist(),
        envelope_displacement_m=result.peak_displacement_m.max(axis=0).tolist(),
        speeds_kmh=result.speeds_kmh.tolist(),
        compute_s=time.perf_counter() - started)
    return row


__all__ = ['CaseSpec', 'RESULT_FIELDS', 'run_case', 'study_cases', 'VERDICTS']
