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

A design is of one family (``damper_family``): the bare deck, VEDs, a tuned mass damper or
linear fluid viscous dampers; the TMD and the fluid dampers are built as
:func:`ved_bridge_sim.physics.retrofit_comparison.compare_retrofits` builds them
(:func:`.tmd.build_tmd_system`, :func:`.fluid_dampers.add_fluid_dampers` on the bare deck's
modes) and do not depend on the temperature (one case each, as the bare deck). Each row also
holds its worst passage solved again with max(2 N, N + 2) modes (``more_modes``,
:mod:`ved_bridge_sim.physics.convergence`): one passage more per case.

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
from ..physics.convergence import more_modes_count
from ..physics.dampers import Eq3Coefficients, symmetric_retrofit, VedMaterial, VedRetrofit
from ..physics.fluid_dampers import (add_fluid_dampers, FluidViscousDampers,
                                     symmetric_fluid_dampers)
from ..physics.modal import build_modal_system, Linearisation, ModalModel
from ..physics.optimise import best_inclination_rad
from ..physics.solver import passage_peaks
from ..physics.sweep import compliance, default_speeds_kmh, envelope
from ..physics.tmd import build_tmd_system, TunedMassDamper
from ..physics.trains import get_train
from ..physics.units import KMH_PER_M_PER_S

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
    ('tmd_frequency_ratio', 'float'), ('tmd_damping_ratio', 'float'), ('tmd_mass_kg', 'float'),
    ('more_modes', 'int'), ('more_modes_peak_acceleration_m_per_s2', 'float'),
    ('mode_convergence_acceleration_change', 'float'),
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

    def inclination_rad(self) -> float:
        """Return theta of the layout's mounts [rad]: as given, or the best at x; NaN if none."""
        layout = self.design.layout
        if layout is None or self.design.damper_family not in ('ved', 'fluid'):
            return math.nan
        if layout.inclination_rad is not None:
            return layout.inclination_rad
        return best_inclination_rad(layout.position_m, self.bridge.eccentricity_m,
                                    self.bridge.span_m)

    def retrofit(self) -> Optional[VedRetrofit]:
        """Return the VEDs of the design on this deck (None for another family)."""
        design = self.design
        if design.damper_family != 'ved':
            return None
        return symmetric_retrofit(self.material_at_temperature(), design.n_dampers,
                                  design.layout.position_m, self.inclination_rad(),
                                  design.shear_area_m2, self.shear_thickness_m,
                                  self.bridge.eccentricity_m, self.bridge.span_m)

    def tmd(self) -> Optional[TunedMassDamper]:
        """Return the TMD of the design on this deck (None for another family)."""
        design = self.design
        if design.damper_family != 'tmd':
            return None
        station_m = design.tmd_station_fraction * self.bridge.span_m
        if design.tmd_frequency_ratio is None:
            return TunedMassDamper(station_m, mass_ratio=design.tmd_mass_ratio)
        return TunedMassDamper(station_m, mass_ratio=design.tmd_mass_ratio, tuning='given',
                               frequency_ratio=design.tmd_frequency_ratio,
                               damping_ratio=design.tmd_damping_ratio)

    def fluid_dampers(self) -> Optional[FluidViscousDampers]:
        """Return the linear fluid dampers of the design (None for another family)."""
        design = self.design
        if design.damper_family != 'fluid':
            return None
        return symmetric_fluid_dampers(design.fluid_damping_coefficient_n_s_per_m,
                                       design.n_dampers, design.layout.position_m,
                                       self.inclination_rad(), self.bridge.eccentricity_m,
                                       self.bridge.span_m)

    def system(self, n_modes: Optional[int] = None) -> ModalModel:
        """
        Build the modal model of the case (``n_modes``: default the analysis's).

        VEDs: Eq 4 with Eq 8 (consistent reading). A TMD or fluid dampers: on the bare
        deck's modes, as :func:`.retrofit_comparison.compare_retrofits` builds them.

        """
        modes = self.analysis.n_modes if n_modes is None else n_modes
        system = build_modal_system(
            self.bridge.bridge(), self.retrofit(),
            Linearisation(reading=DAMPER_CONVENTION,
                          include_damper_stiffness=self.analysis.include_damper_stiffness),
            modes)
        tmd, fluid = self.tmd(), self.fluid_dampers()
        if tmd is not None:
            return build_tmd_system(system, tmd)
        if fluid is not None:
            return add_fluid_dampers(system, fluid)
        return system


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
            temperatures = (study.temperatures_c if design.damper_family == 'ved'
                            else (None,))
            for temperature in temperatures:
                case = CaseSpec(row, design, temperature, study.material,
                                study.shear_thickness_m, study.eq3, study.analysis)
                try:
                    case.retrofit()
                    case.tmd()
                    case.fluid_dampers()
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
               position_m=(design.layout.position_m if design.layout else math.nan)
               if design.damper_family != 'tmd' else row['position_m'],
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
        acc = result.worst('acceleration')
        n_modes = case.analysis.n_modes
        more = more_modes_count(n_modes)
        more_peak = math.nan
        if more != n_modes:     # the worst passage with max(2 N, N + 2) modes
            train = next(t for t in trains if t.name == acc.train)
            more_peak = passage_peaks(case.system(more), train,
                                      acc.speed_kmh / KMH_PER_M_PER_S).peak_acceleration_m_per_s2
    except ValueError as error:
        row.update(verdict='invalid', reason=' '.join(str(error).split())[:300],
                   compute_s=time.perf_counter() - started)
        return row
    disp = result.worst('displacement')
    acc_limit = rows[0].acceleration_limit_m_per_s2
    disp_limit = rows[0].displacement_limit_m
    acc_ok = all(r.acceleration_ok for r in rows)
    disp_ok = all(r.displacement_ok for r in rows)
    tmd = system if case.design.damper_family == 'tmd' else None
    row.update(
        inclination_rad=(retrofit.mounts[0].inclination_rad if retrofit
                         else case.inclination_rad()),
        tmd_frequency_ratio=tmd.frequency_ratio if tmd else math.nan,
        tmd_damping_ratio=tmd.tmd_damping_ratio if tmd else math.nan,
        tmd_mass_kg=tmd.tmd_mass_kg if tmd else math.nan,
        more_modes=more, more_modes_peak_acceleration_m_per_s2=float(more_peak),
        mode_convergence_acceleration_change=float(more_peak / acc.value - 1.0),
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
