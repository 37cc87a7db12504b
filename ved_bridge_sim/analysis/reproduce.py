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
Every published number of the paper beside ours, with the convention and the relative error.

Conventions (:data:`ved_bridge_sim.physics.scenario.CONVENTIONS`):

``paper`` (default for the tables)
    The paper calibration: the damper dashpot scaled so that xi_T is the paper's 3.86 % / 3.89 %
    at its reference layout (N_d = 4, A = 0.12 m^2); the same scale for other N_d and A.
``consistent``
    The dimensionally consistent reading of Eq 8-10 (xi_T 7.5 % / 8.7 %).
``printed``
    Eq 5e/9 as printed, c_D = G_C A / (h omega_b) (xi_T 1.3 % / 2.1 %).

The bare deck does not depend on the convention. Damper stiffness is left out everywhere except
in :func:`stiffness_shift`, as in the paper's tables ("determined without taking into account
the stiffness of dampers", Sec 3.4).

"Associated critical speed" of Table 6: for each train, the speed of the largest peak
acceleration within +-5 % of its resonance speed v_i = n0 D / i of the order i the paper used
for its design train: i = 1 for bridge 1 (286.5 km/h = n0 D of HSLM-A8) and i = 4 for bridge 2
(220 km/h ~ n0 D / 4 of HSLM-A2; i = 1 would be 875 km/h). The envelope maximum over 100-420
km/h is reported beside it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Callable, Optional, Sequence

import numpy as np

from . import paper

from ..physics.bridge import bridge_preset
from ..physics.dampers import equivalent_viscous_coefficient, participation_matrix
from ..physics.modal import PAPER_INCLUDES_DAMPER_STIFFNESS
from ..physics.scenario import CONVENTIONS, PAPER_DAMPERS, paper_retrofit, paper_scenario
from ..physics.solver import batch_peaks, passage_peaks
from ..physics.trains import hslm_a
from ..physics.units import KMH_PER_M_PER_S

Progress = Optional[Callable[[str], None]]
TABLE_6_ORDER = {'paper_bridge_1': 1, 'paper_bridge_2': 4}
TABLE_6_WINDOW = 0.05
SPEED_STEP_KMH = 0.1


@dataclass(frozen=True)
class Cell:
    """
    One published number and ours.

    ``relative_error`` is ours / paper - 1 (NaN when the paper's value is 0). ``comparable``
    is False for cells that are not a like-for-like check (an imposed value, another reading,
    another search domain); they are shown but left out of :meth:`Reproduction.largest_errors`.

    """

    table: str
    row: str
    quantity: str
    unit: str
    paper: float
    ours: float
    convention: str
    note: str = ''
    comparable: bool = True

    @property
    def relative_error(self) -> float:
        """Return ours / paper - 1."""
        return self.ours / self.paper - 1.0 if self.paper else math.nan


@dataclass(frozen=True)
class Reproduction:
    """All cells of one run, grouped by table, with the convention used."""

    convention: str
    sections: dict[str, tuple[Cell, ...]] = field(default_factory=dict)

    @property
    def cells(self) -> list[Cell]:
        """Every cell, in section order."""
        return [c for cells in self.sections.values() for c in cells]

    def largest_errors(self, count: int = 5) -> list[Cell]:
        """Return the cells with the largest absolute relative error."""
        valid = [c for c in self.cells if c.comparable and math.isfinite(c.relative_error)]
        return sorted(valid, key=lambda c: -abs(c.relative_error))[:count]


def _label(bridge_name: str) -> str:
    return bridge_name.replace('paper_bridge_', 'bridge ')


def _system(bridge_name: str, with_dampers: bool, convention: str, n_modes: int = 1,
            include_damper_stiffness: bool = PAPER_INCLUDES_DAMPER_STIFFNESS,
            n_dampers: Optional[int] = None,
            shear_area_m2: Optional[float] = None):
    return paper_scenario(bridge_name, with_dampers, convention, n_modes,
                          include_damper_stiffness, n_dampers, shear_area_m2).modal_system()


def _critical_speed_m_per_s(bridge_name: str) -> float:
    return paper.CRITICAL_SPEED_KMH[bridge_name].value / KMH_PER_M_PER_S


def table_4(convention: str = 'paper', n_modes: int = 1) -> list[Cell]:
    """
    Table 4: design train at the paper's critical speed, without and with 4 VEDs.

    Parameters
    ----------
    convention : str
        Damper convention for the retrofitted deck.
    n_modes : int
        Bending modes (the paper: 1).

    """
    cells = []
    for name in paper.BRIDGES:
        train = hslm_a(paper.DESIGN_TRAIN[name])
        speed_kmh = paper.CRITICAL_SPEED_KMH[name].value
        for with_dampers in (False, True):
            peaks = passage_peaks(_system(name, with_dampers, convention, n_modes), train,
                                  _critical_speed_m_per_s(name))
            published = paper.TABLE_4[(name, with_dampers)]
            row = (f'{_label(name)}, {"with" if with_dampers else "without"} VEDs, '
                   f'{train.name} at {speed_kmh:g} km/h')
            conv = convention if with_dampers else 'bare deck'
            suffix = f', {n_modes} modes' if n_modes > 1 else ''
            cells.append(Cell('Table 4', row + suffix, 'peak acceleration', 'm/s^2',
                              published['peak_acceleration_m_per_s2'],
                              peaks.peak_acceleration_m_per_s2, conv))
            cells.append(Cell('Table 4', row + suffix, 'peak displacement', 'mm',
                              1e3 * published['peak_displacement_m'],
                              1e3 * peaks.peak_displacement_m, conv))
    return cells


def efficiency(table_4_cells: Sequence[Cell], convention: str = 'paper') -> list[Cell]:
    """J1, J2 (Eq 12-13) from the Table 4 cells, against the paper's percentages."""
    from ..physics.sweep import efficiency_indicators

    cells = []
    for name in paper.BRIDGES:
        mine = [c for c in table_4_cells if c.row.startswith(_label(name) + ',')]

        def ours(quantity: str, with_dampers: bool) -> float:
            return next(c.ours for c in mine
                        if c.quantity == quantity and (' with ' in c.row) == with_dampers)

        j1, j2 = efficiency_indicators(ours('peak acceleration', True),
                                       ours('peak acceleration', False),
                                       ours('peak displacement', True),
                                       ours('peak displacement', False))   # Eq 12-13
        for key, value, what in (('j1', j1, 'acceleration'), ('j2', j2, 'displacement')):
            published = paper.EFFICIENCY[name][key]
            cells.append(Cell('J1/J2 (Eq 12-13)', _label(name),
                              f'{key.upper()} = 1 - peak {what} with / without', '%',
                              100.0 * published.value, 100.0 * value, convention,
                              published.source))
    return cells


def total_damping(conventions: Sequence[str] = CONVENTIONS) -> list[Cell]:
    """xi_T of the first mode at the Table 3 layout under each convention (Eq 10)."""
    cells = []
    for name in paper.BRIDGES:
        published = paper.TOTAL_DAMPING_RATIO[name]
        for convention in conventions:
            system = _system(name, True, convention)
            note = 'imposed (calibration)' if convention == 'paper' else ''
            cells.append(Cell('xi_T (Eq 10)', _label(name), 'total damping ratio', '%',
                              100.0 * published.value, 100.0 * system.total_damping_ratio,
                              convention, note, comparable=False))
    return cells


def table_5(convention: str = 'paper') -> list[Cell]:
    """
    Table 5: total equivalent damping coefficient C_D [kN s/m].

    Ours is the modal dashpot the VEDs add to the first mode, (P^T C_eq P)_11 =
    2 M omega_b xi_VED (Eq 4, 10), read from the assembled system. The note gives the sum of the
    dampers' own dashpots N_d C_eq (Eq 8 per damper, before the participation phi_1^2).

    """
    cells = []
    for name in paper.BRIDGES:
        bare = _system(name, False, convention)
        system = _system(name, True, convention)
        modal = system.damping_n_s_per_m[0, 0] - bare.damping_n_s_per_m[0, 0]
        retrofit = system.retrofit
        own = system.damping_scale * retrofit.n_dampers * equivalent_viscous_coefficient(
            retrofit.fractional_coefficient_per_damper / (
                system.bridge.circular_frequency_rad_per_s(1)
                if system.linearisation.reading == 'printed' else 1.0),
            retrofit.material.fractional_order, system.bridge.circular_frequency_rad_per_s(1))
        published = paper.TABLE_5[name]['total_damping_coefficient_n_s_per_m']
        cells.append(Cell('Table 5', f'{_label(name)}, 4 VEDs, A = 0.12 m^2',
                          'C_D = (P^T C_eq P)_11', 'kN s/m', 1e-3 * published, 1e-3 * modal,
                          convention, f'N_d x C_eq per damper = {1e-3 * own:.1f} kN s/m'))
    return cells


def _local_maximum(system, train, centre_kmh: float, window: float = TABLE_6_WINDOW):
    speeds = np.arange(centre_kmh * (1.0 - window), centre_kmh * (1.0 + window),
                       SPEED_STEP_KMH)
    peaks = batch_peaks(system, [train], speeds / KMH_PER_M_PER_S)
    j = int(np.argmax(peaks.peak_acceleration_m_per_s2[0]))
    return float(speeds[j]), float(peaks.peak_acceleration_m_per_s2[0, j])


def table_6(convention: str = 'paper', progress: Progress = None) -> list[Cell]:
    """
    Table 6: every HSLM-A train at its associated critical speed (module notes).

    The note of each cell gives the speed of our maximum and the envelope maximum of the train
    over 100-420 km/h at 1 km/h refined to 0.1 km/h.

    """
    from ..physics.sweep import envelope

    cells = []
    for name in paper.BRIDGES:
        order = TABLE_6_ORDER[name]
        for with_dampers in (False, True):
            system = _system(name, with_dampers, convention)
            env = envelope(system)
            n0 = system.first_frequency_hz
            published = paper.TABLE_6[(name, with_dampers)]
            for k, train_name in enumerate(paper.TRAIN_NAMES):
                train = hslm_a(train_name)
                centre = n0 * train.coach_length_m / order * KMH_PER_M_PER_S
                speed, value = _local_maximum(system, train, centre)
                top = env.maximum(train_name)
                note = (f'near v_{order} = {centre:.1f} km/h: max at {speed:.1f} km/h; '
                        f'envelope 100-420 km/h: {top.value:.2f} m/s^2 at '
                        f'{top.speed_kmh:.1f} km/h')
                cells.append(Cell('Table 6', f'{_label(name)}, '
                                  f'{"with 4 VEDs" if with_dampers else "before"}, {train_name}',
                                  'peak acceleration', 'm/s^2', published[k], value,
                                  convention if with_dampers else 'bare deck', note))
            if progress:
                progress(f'Table 6: {_label(name)} {"with" if with_dampers else "without"} VEDs')
    return cells


def tables_7_8(convention: str = 'paper') -> list[Cell]:
    """Tables 7 and 8: peak acceleration against A for N_d = 4, 8 at the critical speed."""
    cells = []
    for name in paper.BRIDGES:
        train = hslm_a(paper.DESIGN_TRAIN[name])
        speed = _critical_speed_m_per_s(name)
        for n_dampers, row in paper.TABLE_7_8[name].items():
            for area, published in zip(paper.SHEAR_AREAS_M2, row):
                if area == 0.0:
                    system = _system(name, False, convention)
                else:
                    system = _system(name, True, convention, n_dampers=n_dampers,
                                     shear_area_m2=area)
                value = passage_peaks(system, train, speed).peak_acceleration_m_per_s2
                cells.append(Cell(paper.TABLE_7_8_NAME[name],
                                  f'{_label(name)}, N_d = {n_dampers}, A = {area:.2f} m^2',
                                  'peak acceleration', 'm/s^2', published, value,
                                  convention if area else 'bare deck'))
    return cells


def critical_speeds() -> list[Cell]:
    """Compare the paper's critical speeds against v_i = n0 D / i and our envelope maximum."""
    cells = []
    for name in paper.BRIDGES:
        system = _system(name, False, 'paper')
        train = hslm_a(paper.DESIGN_TRAIN[name])
        order = TABLE_6_ORDER[name]
        v_i = system.first_frequency_hz * train.coach_length_m / order * KMH_PER_M_PER_S
        speed, _ = _local_maximum(system, train, v_i)
        published = paper.CRITICAL_SPEED_KMH[name]
        cells.append(Cell('critical speed', f'{_label(name)}, {train.name}',
                          f'v_{order} = n0 D / {order}', 'km/h', published.value, v_i,
                          'bare deck', published.source))
        cells.append(Cell('critical speed', f'{_label(name)}, {train.name}',
                          'speed of the peak acceleration (0.1 km/h)', 'km/h', published.value,
                          speed, 'bare deck'))
    return cells


def stiffness_shift(convention: str = 'paper') -> list[Cell]:
    """
    Sec 3.4: with the dampers' stiffness P^T K_D P, 286.5 -> 289.8 km/h and 3.29 m/s^2.

    Ours: v_1 = n0' D with the shifted first frequency n0', and the peak acceleration of HSLM-A8
    at that speed.

    """
    name = 'paper_bridge_1'
    train = hslm_a('HSLM-A8')
    system = _system(name, True, convention, include_damper_stiffness=True)
    v_kmh = system.first_frequency_hz * train.coach_length_m * KMH_PER_M_PER_S
    peak = passage_peaks(system, train, v_kmh / KMH_PER_M_PER_S).peak_acceleration_m_per_s2
    _, local = _local_maximum(system, train, v_kmh, 0.01)
    shift = paper.STIFFNESS_SHIFT
    return [
        Cell('damper stiffness (Sec 3.4)', 'bridge 1, HSLM-A8', 'critical speed with P^T K_D P',
             'km/h', shift['critical_speed_with_kmh'].value, v_kmh, convention),
        Cell('damper stiffness (Sec 3.4)', 'bridge 1, HSLM-A8', 'peak acceleration there',
             'm/s^2', shift['peak_acceleration_m_per_s2'].value, peak, convention,
             f'largest within +-1 %: {local:.3f} m/s^2'),
    ]


def multi_mode(convention: str = 'paper') -> list[Cell]:
    """Table 4 with the EN 1990 A2 cut-off max(30 Hz, 1.5 n0, n3) instead of one mode."""
    cells = []
    for name in paper.BRIDGES:
        n_modes = bridge_preset(name).eurocode_mode_count()
        cells += [c for c in table_4(convention, n_modes) if c.row.startswith(_label(name))]
    return [Cell('multi-mode', c.row, c.quantity, c.unit, c.paper, c.ours, c.convention,
                 'modes up to max(30 Hz, 1.5 n0, n3)') for c in cells]


@dataclass(frozen=True)
class Reading:
    """One reading of Eq 8-10 tried against the paper's xi_T."""

    label: str
    total_damping_ratio: dict[str, float]

    def relative_errors(self) -> dict[str, float]:
        """xi_T / xi_T(paper) - 1 for each bridge."""
        return {b: v / paper.TOTAL_DAMPING_RATIO[b].value - 1.0
                for b, v in self.total_damping_ratio.items()}

    @property
    def worst_relative_error(self) -> float:
        """Return the larger of the two bridges' absolute errors."""
        return max(abs(e) for e in self.relative_errors().values())


def xi_t_readings() -> list[Reading]:
    """
    Return the readings of Eq 5e/8-10 tried to reproduce xi_T = 3.86 % / 3.89 %, best first.

    Variations: G_C = eta G_E or the printed 2.444 MPa; Omega in rad/s or in Hz; c_D with or
    without the printed 1/omega_b; the prefactor of Eq 10 as 1/(m omega_b L) (consistent),
    1/(2 m omega_b L) (Eq 10 printed with the sine ratio taken as sin(alpha pi / 2)) or
    2/(m omega_b L). Each term uses Eq 5d and Eq 8 from the physics library.

    """
    variants = []
    for gc_label in ('eta G_E', 'G_C = 2.444 MPa'):
        for omega_label in ('Omega = omega_b [rad/s]', 'Omega = n0 [Hz]'):
            for printed in (False, True):
                for factor, f_label in ((1.0, '1/(m omega_b L)'), (0.5, '1/(2 m omega_b L)'),
                                        (2.0, '2/(m omega_b L)')):
                    values = {}
                    for name in paper.BRIDGES:
                        bridge = bridge_preset(name)
                        retrofit = paper_retrofit(name)
                        omega_b = bridge.circular_frequency_rad_per_s(1)
                        g_c = (retrofit.material.loss_modulus if gc_label == 'eta G_E'
                               else paper.MATERIAL['loss_modulus_pa'].value)
                        c_frac = g_c * retrofit.shear_area_m2 / retrofit.shear_thickness_m
                        if printed:
                            c_frac /= omega_b                              # Eq 5e as printed
                        big_omega = omega_b if 'rad' in omega_label else omega_b / (2 * math.pi)
                        c_eq = equivalent_viscous_coefficient(
                            c_frac, retrofit.material.fractional_order, big_omega)   # Eq 8
                        phi2 = float((participation_matrix(retrofit, bridge.span_m, 1) ** 2)
                                     .sum())                                        # Eq 9
                        added = factor * c_eq * phi2 / (
                            bridge.mass_per_length_kg_per_m * omega_b * bridge.span_m)  # Eq 10
                        values[name] = bridge.damping_ratio + added
                    label = (f'{gc_label}; {omega_label}; c_D '
                             f'{"with" if printed else "without"} 1/omega_b; {f_label}')
                    variants.append(Reading(label, values))
    return sorted(variants, key=lambda r: r.worst_relative_error)


def layout_optimum(convention: str = 'paper') -> list[Cell]:
    """Table 3 against our optimum over x in [0, 2.5] m and over x in [0, 0.08 L]."""
    from ..physics.optimise import damping_map

    cells = []
    for name in paper.BRIDGES:
        bridge = bridge_preset(name)
        retrofit = paper_retrofit(name)
        lin = paper_scenario(name, True, convention).linearisation
        published = paper.TABLE_3[name]
        full = damping_map(bridge, retrofit, lin, n_positions=11, n_inclinations=11)
        capped = damping_map(bridge, retrofit, lin, position_max_m=0.08 * bridge.span_m,
                             n_positions=11, n_inclinations=11)
        for result, domain in ((full, 'x in [0, 2.5] m'), (capped, 'x in [0, 0.08 L]')):
            row = f'{_label(name)}, {domain}'
            same = result is capped
            cells.append(Cell('Table 3', row, 'optimal position x', 'm',
                              published['position_m'], result.optimum_position_m, convention,
                              comparable=same))
            cells.append(Cell('Table 3', row, 'optimal inclination theta', 'rad',
                              published['inclination_rad'], result.optimum_inclination_rad,
                              convention,
                              f'xi_T there {100 * result.optimum_total_damping_ratio:.2f} %',
                              comparable=same))
    return cells


def reproduce(convention: str = 'paper', progress: Progress = None) -> Reproduction:
    """
    Every comparison of this module under one convention.

    Parameters
    ----------
    convention : str
        ``paper`` (default), ``consistent`` or ``printed``.
    progress : callable (str), optional
        Called with a line of text after each section.

    """
    if convention not in CONVENTIONS:
        raise ValueError(f'convention must be one of {CONVENTIONS}, got {convention!r}')
    sections: dict[str, tuple[Cell, ...]] = {}

    def add(title: str, cells: Sequence[Cell]) -> None:
        sections[title] = tuple(cells)
        if progress:
            progress(f'{title}: {len(cells)} cells')

    t4 = table_4(convention)
    add('Table 4', t4)
    add('J1/J2', efficiency(t4, convention))
    add('xi_T', total_damping())
    add('Table 3', layout_optimum(convention))
    add('Table 5', table_5(convention))
    add('Table 6', table_6(convention, progress))
    add('Tables 7 and 8', tables_7_8(convention))
    add('Critical speeds', critical_speeds())
    add('Damper stiffness', stiffness_shift(convention))
    add('Multi-mode', multi_mode(convention))
    return Reproduction(convention, sections)


def paper_lower_bound_damping() -> dict[str, float]:
    """xi_b of Table 1 against EN 1991-2 Table 6.6 (+ delta-zeta) for each bridge."""
    return {name: bridge_preset(name).en1991_damping_ratio(True) for name in paper.BRIDGES}


def loss_moduli_pa() -> dict[str, float]:
    """G_C = eta G_E (Eq 3) for each bridge, against the single printed 2.444 MPa."""
    return {name: PAPER_DAMPERS[name].loss_factor * PAPER_DAMPERS[name].storage_modulus_pa
            for name in paper.BRIDGES}


__all__ = ['Cell', 'Reading', 'Reproduction', 'critical_speeds', 'efficiency',
           'layout_optimum', 'loss_moduli_pa', 'multi_mode', 'paper_lower_bound_damping',
           'reproduce', 'stiffness_shift', 'table_4', 'table_5', 'table_6', 'tables_7_8',
           'total_damping', 'xi_t_readings']
