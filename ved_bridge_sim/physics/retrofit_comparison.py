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
Three retrofit families on one deck, side by side: VEDs, a tuned mass damper, fluid dampers.

For each family (and the bare deck), one row: the added mass, the largest force and stroke of
one device at the critical passage (the train and speed of the HSLM-A envelope's worst peak
acceleration), a cost proxy, the envelope's peak acceleration and the highest speed up to which
the deck stays within the acceleration limit. Every number is exact (the exact solver on the
family's ModalModel; device forces and strokes as linear outputs, :mod:`.outputs`).

Cost proxy: n_devices x F_peak x s_peak [J], the force-stroke product a device must be rated
for. A damper's size and price grow with its rated force (bore, pressure, shear area) and
stroke (length, thickness of the viscoelastic layer), so F x s is a volume-like measure that
applies to a VED, a fluid damper and a TMD's spring-dashpot unit alike. The TMD's mass is
not in it: it is the separate ``added_mass_kg`` column (and a load the deck must carry).

Each row also holds its critical passage solved again with max(2 N, N + 2) modes (the same
family built on more modes, :mod:`.convergence`): one passage per family, so that the
truncation of the comparison's modes is visible.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
import time
from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .convergence import more_modes_count
from .dampers import participation_matrix
from .eurocode import ACCELERATION_LIMIT_M_PER_S2
from .fluid_dampers import add_fluid_dampers, fluid_damper_peaks, symmetric_fluid_dampers
from .modal import build_modal_system, ModalModel, ModalSystem
from .outputs import largest_output_peak, OutputPeak, state_row
from .scenario import PAPER_DAMPERS, paper_scenario
from .solver import passage_peaks
from .sweep import default_speeds_kmh, Envelope, envelope
from .tmd import build_tmd_system, optimised_tmd_tuning, tmd_peaks, TunedMassDamper
from .trains import get_train, Train
from .units import KMH_PER_M_PER_S

FAMILIES = ('none', 'VED', 'TMD', 'fluid')
DEFAULT_TMD_MASS_RATIO = 0.02
DEFAULT_FLUID_COEFFICIENT_N_S_PER_M = 2.0e6


@dataclass(frozen=True)
class RetrofitRow:
    """
    One family on the deck.

    Attributes
    ----------
    family : str
        ``none``, ``VED``, ``TMD``, ``fluid`` (and ``TMD-opt``, the optimised tuning, when
        asked for).
    description : str
    n_devices : int
    added_mass_kg : float
        The TMD's mass; 0 for dampers (their own mass is not modelled).
    peak_device_force_n, peak_device_stroke_m : float
        Largest force [N] and stroke (elongation; the TMD's relative displacement) [m] of one
        device at the critical passage; 0 for the bare deck.
    cost_proxy_j : float
        n_devices x force x stroke [J] (module notes).
    total_damping_ratio : float
        xi_T of the first mode (coupled, for the TMD: the lighter damped of the split pair).
    peak_acceleration_m_per_s2 : float
        Worst refined peak of the envelope [m/s^2].
    critical_train : str
    critical_speed_kmh : float
    highest_compliant_speed_kmh : float
        Highest grid speed up to which every train stays within the limit (the grid's last
        speed if none exceeds it; NaN if its first one already does) [km/h].
    envelope_seconds : float
        Wall time of the envelope [s].
    more_modes : int
        max(2 N, N + 2) (at most the bound of the modes; N when already there).
    more_modes_peak_acceleration_m_per_s2 : float
        The critical passage's peak with ``more_modes`` modes [m/s^2] (NaN when
        ``more_modes`` is N).

    """

    family: str
    description: str
    n_devices: int
    added_mass_kg: float
    peak_device_force_n: float
    peak_device_stroke_m: float
    cost_proxy_j: float
    total_damping_ratio: float
    peak_acceleration_m_per_s2: float
    critical_train: str
    critical_speed_kmh: float
    highest_compliant_speed_kmh: float
    envelope_seconds: float
    more_modes: int = 0
    more_modes_peak_acceleration_m_per_s2: float = math.nan

    @property
    def mode_convergence_acceleration_change(self) -> float:
        """Return the relative change of the critical peak with ``more_modes`` modes [-]."""
        return self.more_modes_peak_acceleration_m_per_s2 / self.peak_acceleration_m_per_s2 - 1.0


@dataclass(frozen=True, eq=False)
class RetrofitComparison:
    """
    The rows, and per family the envelope (max over trains) at every grid speed (the plot).

    ``envelope_acceleration_m_per_s2[family]`` is an array over ``speeds_kmh`` [m/s^2];
    ``systems[family]`` the ModalModel each row was computed on.

    """

    bridge_name: str
    rows: tuple[RetrofitRow, ...]
    speeds_kmh: NDArray[np.float64]
    envelope_acceleration_m_per_s2: dict[str, NDArray[np.float64]]
    acceleration_limit_m_per_s2: float
    systems: dict[str, ModalModel]

    def row(self, family: str) -> RetrofitRow:
        """Return the row of one family."""
        for row in self.rows:
            if row.family == family:
                return row
        raise KeyError(f'no row for family {family!r}: expected one of {FAMILIES}')

    def table_lines(self) -> list[str]:
        """Write the table as text, one line per family."""
        top = self.speeds_kmh[-1]
        lines = [f'{"family":<7} {"devices":>7} {"mass kg":>8} {"force kN":>9} '
                 f'{"stroke mm":>9} {"cost kJ":>8} {"xi_T %":>6} {"a_max":>6} '
                 f'{"critical":>18} {f"ok up to (<= {self.acceleration_limit_m_per_s2:g})":>17}'
                 f' {"env s":>6} {"a more modes":>15}']
        for r in self.rows:
            within = ('none' if math.isnan(r.highest_compliant_speed_kmh)
                      else f'{r.highest_compliant_speed_kmh:.0f} km/h'
                      + ('+' if r.highest_compliant_speed_kmh >= top else ''))
            lines.append(
                f'{r.family:<7} {r.n_devices:>7d} {r.added_mass_kg:>8.0f} '
                f'{r.peak_device_force_n / 1e3:>9.1f} {r.peak_device_stroke_m * 1e3:>9.2f} '
                f'{r.cost_proxy_j / 1e3:>8.2f} {100 * r.total_damping_ratio:>6.2f} '
                f'{r.peak_acceleration_m_per_s2:>6.2f} '
                f'{r.critical_train + " @ " + format(r.critical_speed_kmh, ".1f"):>18} '
                f'{within:>17} {r.envelope_seconds:>6.2f} {_more(r):>15}')
        return lines


def _more(row: RetrofitRow) -> str:
    if math.isnan(row.more_modes_peak_acceleration_m_per_s2):
        return 'n/a'
    return (f'{row.more_modes_peak_acceleration_m_per_s2:.2f} '
            f'({100 * row.mode_convergence_acceleration_change:+.1f} %)')


def highest_compliant_speed_kmh(result: Envelope, limit_m_per_s2: float) -> float:
    """Highest grid speed up to which the envelope (all trains) stays within the limit [km/h]."""
    worst = result.peak_acceleration_m_per_s2.max(axis=0)
    above = np.flatnonzero(worst > limit_m_per_s2)
    if above.size == 0:
        return float(result.speeds_kmh[-1])
    if above[0] == 0:
        return math.nan
    return float(result.speeds_kmh[above[0] - 1])


def ved_device_rows(system: ModalSystem) -> tuple[NDArray, NDArray]:
    """
    Rows (N_d, 2N) of each VED's elongation [m] and force [N] in the linearised model.

    f_j = k e_j + c e_j' with the per-damper c and k the model carries:
    C - C_b = c P^T P and K - K_b = k P^T P (Eq 4; k = 0 when the damper stiffness is left
    out), read from its matrices.

    """
    retrofit = system.retrofit
    if retrofit is None:
        raise ValueError('the system has no VEDs')
    bare = build_modal_system(system.bridge, None, None, system.n_modes)
    p = participation_matrix(retrofit, system.bridge.span_m, system.n_modes)   # Eq 5c
    ptp = float((p.T @ p)[0, 0])
    c = float((system.damping_n_s_per_m - bare.damping_n_s_per_m)[0, 0]) / ptp
    k = float((system.stiffness_n_per_m - bare.stiffness_n_per_m)[0, 0]) / ptp
    n, size = system.n_modes, 2 * system.n_modes
    strokes = np.array([state_row(n, size, displacement=row) for row in p])
    forces = np.array([state_row(n, size, displacement=k * row, velocity=c * row) for row in p])
    return strokes, forces


def _row(family: str, description: str, system: ModalModel, trains: Sequence[Train],
         speeds_kmh: NDArray, limit: float, refine_step_kmh: Optional[float], devices,
         n_devices: int, added_mass_kg: float) -> tuple[RetrofitRow, NDArray]:
    start = time.perf_counter()
    result = envelope(system, trains, speeds_kmh, refine_step_kmh)
    seconds = time.perf_counter() - start
    worst = result.worst('acceleration')
    force = stroke = OutputPeak(0.0, math.nan)
    if devices is not None:
        train = next(t for t in trains if t.name == worst.train)
        stroke, force = devices(train, worst.speed_kmh / KMH_PER_M_PER_S)
    row = RetrofitRow(family, description, n_devices, added_mass_kg, force.peak, stroke.peak,
                      n_devices * force.peak * stroke.peak, system.total_damping_ratio,
                      worst.value, worst.train, worst.speed_kmh,
                      highest_compliant_speed_kmh(result, limit), seconds)
    return row, result.peak_acceleration_m_per_s2.max(axis=0)


def compare_retrofits(bridge_name: str = 'paper_bridge_1', convention: str = 'paper',
                      tmd_mass_ratio: float = DEFAULT_TMD_MASS_RATIO,
                      tmd_station_m: Optional[float] = None,
                      fluid_damping_coefficient_n_s_per_m: float =
                      DEFAULT_FLUID_COEFFICIENT_N_S_PER_M,
                      n_modes: int = 1, trains: Optional[Sequence[Train]] = None,
                      speeds_kmh: Optional[NDArray] = None,
                      acceleration_limit_m_per_s2: float =
                      ACCELERATION_LIMIT_M_PER_S2['ballasted'],
                      refine_step_kmh: Optional[float] = 0.1,
                      optimise_tmd: bool = False) -> RetrofitComparison:
    """
    Compare the bare deck, its paper VEDs, a Den Hartog TMD and linear fluid dampers, one row each.

    Parameters
    ----------
    bridge_name : str
        A paper preset (``paper_bridge_1``, ``paper_bridge_2``).
    convention : str
        Of the VEDs (``paper``: the paper's calibration, :func:`.scenario.paper_scenario`).
    tmd_mass_ratio : float
        m_t / (m L / 2); Den Hartog tuning to the bare deck's first mode.
    tmd_station_m : float, optional
        Default mid-span.
    fluid_damping_coefficient_n_s_per_m : float
        c per damper, on the VEDs' Table 3 mounts (same number, positions, inclinations).
    n_modes : int
        Deck modes (the paper's sweeps: 1).
    trains : sequence of Train, optional
        Default HSLM-A1..A10.
    speeds_kmh : array, optional
        Default 100..420 km/h at 1 km/h.
    acceleration_limit_m_per_s2 : float
        3.5 m/s^2 ballasted (EN 1990 A2.4.4.2.1(4)P).
    refine_step_kmh : float or None
        As :func:`.sweep.envelope`.
    optimise_tmd : bool
        Add a row ``TMD-opt``: the same TMD tuned by :func:`.tmd.optimised_tmd_tuning` over
        the same trains and speeds (its search time is not in ``envelope_seconds``).

    """
    if bridge_name not in PAPER_DAMPERS:
        raise ValueError(f'bridge_name must be one of {list(PAPER_DAMPERS)}, got {bridge_name!r}')
    train_list = list(trains) if trains is not None else [
        get_train(f'HSLM-A{i}') for i in range(1, 11)]
    speeds = (default_speeds_kmh() if speeds_kmh is None
              else np.atleast_1d(np.asarray(speeds_kmh, dtype=float)))
    limit = float(acceleration_limit_m_per_s2)
    ved_scenario = paper_scenario(bridge_name, True, convention, n_modes=n_modes)
    span = ved_scenario.bridge.span_m
    case = PAPER_DAMPERS[bridge_name]
    tmd = TunedMassDamper(0.5 * span if tmd_station_m is None else tmd_station_m,
                          mass_ratio=tmd_mass_ratio)
    fluid = symmetric_fluid_dampers(fluid_damping_coefficient_n_s_per_m, case.n_dampers,
                                    case.position_m, case.inclination_rad, case.eccentricity_m,
                                    span)

    def family_systems(modes: int) -> dict[str, ModalModel]:
        deck = paper_scenario(bridge_name, False, n_modes=modes).modal_system()
        with_veds = paper_scenario(bridge_name, True, convention, n_modes=modes)
        return {'none': deck, 'VED': with_veds.modal_system(),
                'TMD': build_tmd_system(deck, tmd), 'fluid': add_fluid_dampers(deck, fluid)}

    built = family_systems(n_modes)
    bare, ved, tmd_system, fluid_system = (built['none'], built['VED'], built['TMD'],
                                           built['fluid'])
    ved_strokes, ved_forces = ved_device_rows(ved)

    def ved_devices(train, speed):
        return (largest_output_peak(ved, ved_strokes, train, speed),
                largest_output_peak(ved, ved_forces, train, speed))

    def tmd_devices(train, speed):
        return tmd_peaks(tmd_system, train, speed)

    def fluid_devices(train, speed):
        return fluid_damper_peaks(fluid_system, fluid, train, speed)

    f, zeta = tmd_system.frequency_ratio, tmd_system.tmd_damping_ratio
    specs = [
        ('none', 'bare deck', bare, None, 0, 0.0),
        ('VED', ved_scenario.description, ved, ved_devices, ved.retrofit.n_dampers, 0.0),
        ('TMD', f'TMD mu = {tmd_mass_ratio:g} at x = {tmd.station_m:g} m, Den Hartog f = '
                f'{f:.4f}, zeta = {zeta:.4f}', tmd_system, tmd_devices, 1,
         tmd_system.tmd_mass_kg),
        ('fluid', f'{fluid.n_dampers} linear fluid dampers, c = '
                  f'{fluid_damping_coefficient_n_s_per_m:.3g} N s/m each, VED mounts',
         fluid_system, fluid_devices, fluid.n_dampers, 0.0),
    ]
    found = None
    if optimise_tmd:
        found = optimised_tmd_tuning(bare, tmd, train_list, speeds)
        tuned = build_tmd_system(bare, found.tmd(tmd))
        specs.append(('TMD-opt', f'TMD mu = {tmd_mass_ratio:g} at x = {tmd.station_m:g} m, '
                                 f'optimised f = {found.frequency_ratio:.4f}, zeta = '
                                 f'{found.damping_ratio:.4f} ({found.evaluations} envelopes)',
                      tuned, lambda train, speed: tmd_peaks(tuned, train, speed), 1,
                      tuned.tmd_mass_kg))
    more = more_modes_count(n_modes)
    more_systems = family_systems(more) if more != n_modes else {}
    if found is not None and more_systems:
        more_systems['TMD-opt'] = build_tmd_system(more_systems['none'], found.tmd(tmd))
    rows, curves, systems = [], {}, {}
    for family, description, system, devices, count, mass in specs:
        row, curve = _row(family, description, system, train_list, speeds, limit,
                          refine_step_kmh, devices, count, mass)
        more_peak = math.nan
        if more_systems:       # the critical passage with max(2 N, N + 2) modes
            train = next(t for t in train_list if t.name == row.critical_train)
            more_peak = passage_peaks(more_systems[family], train,
                                      row.critical_speed_kmh / KMH_PER_M_PER_S
                                      ).peak_acceleration_m_per_s2
        row = replace(row, more_modes=more, more_modes_peak_acceleration_m_per_s2=more_peak)
        rows.append(row)
        curves[family] = curve
        systems[family] = system
    return RetrofitComparison(bridge_name, tuple(rows), speeds, curves, limit, systems)


__all__ = ['FAMILIES', 'RetrofitComparison', 'RetrofitRow', 'compare_retrofits',
           'highest_compliant_speed_kmh', 'ved_device_rows']
