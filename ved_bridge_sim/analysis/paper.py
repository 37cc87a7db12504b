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
The paper's published values, each with where it is printed.

Paper: "Application of viscoelastic dampers for reducing dynamic response of high-speed
railway bridges" (``/work/shared/reference/ved_railway_bridges_paper.md``). The copy has no page
numbers, so every value names its table, or the section and sentence it is quoted from.
Bridges are ``paper_bridge_1`` (L = 30 m, HSLM-A8) and ``paper_bridge_2`` (L = 9.7 m, HSLM-A2).
"""

from __future__ import annotations

from dataclasses import dataclass

BRIDGES = ('paper_bridge_1', 'paper_bridge_2')
TRAIN_NAMES = tuple(f'HSLM-A{k}' for k in range(1, 11))


@dataclass(frozen=True)
class Published:
    """One published number, its unit and where it is printed."""

    value: float
    unit: str
    source: str


# Table 1: material and geometric properties.
TABLE_1 = {
    'paper_bridge_1': {'span_m': 30.0, 'bending_stiffness_n_m2': 83.8e9,
                       'mass_per_length_kg_per_m': 25000.0, 'damping_ratio': 0.01,
                       'first_circular_frequency_rad_per_s': 20.0},
    'paper_bridge_2': {'span_m': 9.70, 'bending_stiffness_n_m2': 5.72e9,
                       'mass_per_length_kg_per_m': 9754.0, 'damping_ratio': 0.02,
                       'first_circular_frequency_rad_per_s': 80.42},
}

# Table 2: the design trains (N coaches, D [m], d [m], F [N]).
TABLE_2 = {
    'HSLM-A8': {'n_coaches': 12, 'coach_length_m': 25.0, 'bogie_axle_spacing_m': 2.5,
                'axle_load_n': 190e3},
    'HSLM-A2': {'n_coaches': 17, 'coach_length_m': 19.0, 'bogie_axle_spacing_m': 3.5,
                'axle_load_n': 200e3},
}
DESIGN_TRAIN = {'paper_bridge_1': 'HSLM-A8', 'paper_bridge_2': 'HSLM-A2'}

# Table 3: optimal VED configuration.
TABLE_3 = {
    'paper_bridge_1': {'eccentricity_m': 1.5, 'position_m': 2.4, 'inclination_rad': 1.05},
    'paper_bridge_2': {'eccentricity_m': 0.36, 'position_m': 0.776, 'inclination_rad': 1.13},
}

# Table 4: peaks at mid-span, design train at the critical speed, without / with 4 VEDs.
TABLE_4 = {
    ('paper_bridge_1', False): {'peak_acceleration_m_per_s2': 7.50,
                                'peak_displacement_m': 23.82e-3},
    ('paper_bridge_1', True): {'peak_acceleration_m_per_s2': 3.18,
                               'peak_displacement_m': 12.63e-3},
    ('paper_bridge_2', False): {'peak_acceleration_m_per_s2': 6.169,
                                'peak_displacement_m': 2.033e-3},
    ('paper_bridge_2', True): {'peak_acceleration_m_per_s2': 3.34, 'peak_displacement_m': 1.59e-3},
}

# Table 5: total equivalent damping coefficient C_D ("the number of dampers used by the damping
# of a single damper") [N s/m], ours (no auxiliary beam) and the reference systems with an
# auxiliary beam (Luu et al. [9] for bridge 1, Moliner et al. [16] for bridge 2). The copy's
# columns are shifted: the reference rows read C_D, section area, moment of inertia.
TABLE_5 = {
    'paper_bridge_1': {'total_damping_coefficient_n_s_per_m': 434.2e3,
                       'reference_total_damping_coefficient_n_s_per_m': 852.0e3,
                       'reference': 'Luu et al. [9]'},
    'paper_bridge_2': {'total_damping_coefficient_n_s_per_m': 145.0e3,
                       'reference_total_damping_coefficient_n_s_per_m': 418.5e3,
                       'reference': 'Moliner et al. [16]'},
}

# Table 6: peak acceleration [m/s^2] per HSLM-A train at "the associated critical speed",
# A = 0.12 m^2, N_d = 4: (before retrofitting, with VEDs), A1..A10.
TABLE_6 = {
    ('paper_bridge_1', False): (3.39, 1.80, 0.52, 1.77, 3.18, 4.75, 6.56, 7.50, 9.43, 11.05),
    ('paper_bridge_1', True): (1.15, 0.71, 0.45, 0.62, 1.13, 1.84, 2.63, 3.18, 4.24, 5.09),
    ('paper_bridge_2', False): (2.76, 6.17, 2.83, 2.37, 3.24, 3.23, 2.88, 2.76, 3.12, 3.75),
    ('paper_bridge_2', True): (2.24, 3.34, 1.83, 1.76, 2.03, 2.09, 1.94, 1.87, 1.95, 2.50),
}

# Tables 7 and 8: peak acceleration [m/s^2] of the design train at the critical speed against
# the shear area A [m^2] for N_d = 4 and 8 (T = 20 C).
SHEAR_AREAS_M2 = (0.0, 0.06, 0.08, 0.10, 0.12, 0.14)
TABLE_7_8 = {
    'paper_bridge_1': {4: (7.50, 4.64, 4.04, 3.57, 3.18, 2.86),
                       8: (7.50, 3.18, 2.60, 2.19, 1.90, 1.68)},
    'paper_bridge_2': {4: (6.17, 4.38, 3.96, 3.62, 3.34, 3.11),
                       8: (6.17, 3.34, 2.91, 2.59, 2.35, 2.15)},
}
TABLE_7_8_NAME = {'paper_bridge_1': 'Table 7', 'paper_bridge_2': 'Table 8'}

# Numbers quoted in the text.
CRITICAL_SPEED_KMH = {
    'paper_bridge_1': Published(286.5, 'km/h', 'Sec 3.1 and Table 7: v_1,crit (HSLM-A8)'),
    'paper_bridge_2': Published(220.0, 'km/h', 'Sec 3.1 and Table 8: v_2,crit (HSLM-A2)'),
}
TOTAL_DAMPING_RATIO = {
    'paper_bridge_1': Published(0.0386, '-', 'Sec 3.2, after Table 4: xi_T = 3.86 %'),
    'paper_bridge_2': Published(0.0389, '-', 'Sec 3.2, Fig 5 discussion: xi_T = 3.89 %'),
}
EFFICIENCY = {
    'paper_bridge_1': {'j1': Published(0.5760, '-', 'Sec 3.2, after Table 4: 57.60 %'),
                       'j2': Published(0.4698, '-', 'Sec 3.2, after Table 4: 46.98 %')},
    'paper_bridge_2': {'j1': Published(0.4586, '-', 'Sec 3.2, Fig 5 discussion: 45.86 %'),
                       'j2': Published(0.2179, '-', 'Sec 3.2, Fig 5 discussion: 21.79 %')},
}
STIFFNESS_SHIFT = {
    'critical_speed_without_kmh': Published(286.5, 'km/h', 'Sec 3.4, last paragraph'),
    'critical_speed_with_kmh': Published(289.8, 'km/h', 'Sec 3.4, last paragraph'),
    'peak_acceleration_m_per_s2': Published(3.29, 'm/s^2', 'Sec 3.4, last paragraph'),
}
MATERIAL = {
    'storage_modulus_pa': Published(2.152e6, 'Pa', 'Sec 3.1: G_E = 2.152 MPa'),
    'loss_modulus_pa': Published(2.444e6, 'Pa s^alpha', 'Sec 3.1: G_C = 2.444 MPa'),
    'loss_factor_bridge_1': Published(1.14, '-', 'Sec 3.1: eta = 1.14 (bridge 1)'),
    'loss_factor_bridge_2': Published(1.19, '-', 'Sec 3.1: eta = 1.19 (bridge 2)'),
    'fractional_order': Published(0.6, '-', 'Sec 3.1: alpha = 0.6'),
    'shear_thickness_m': Published(0.025, 'm', 'Sec 3.1: h_VED = 0.025 m'),
    'shear_area_m2': Published(0.12, 'm^2', 'Sec 3.1: A = 0.12 m^2 (Ref [16])'),
    'temperature_c': Published(20.0, 'C', 'Sec 3.1: T = 20 C'),
}
# Sec 3.4: 3.18 m/s^2 at 20 C rises to 6.37 m/s^2 at 40 C (Fig 8a). Not reproducible: the Eq 3
# coefficients (A0, mu, beta, nu, T0) are not printed.
TEMPERATURE_40C_PEAK_ACCELERATION = Published(6.37, 'm/s^2', 'Sec 3.4, Fig 8a: 40 C')

__all__ = ['BRIDGES', 'CRITICAL_SPEED_KMH', 'DESIGN_TRAIN', 'EFFICIENCY', 'MATERIAL',
           'Published', 'SHEAR_AREAS_M2', 'STIFFNESS_SHIFT', 'TABLE_1', 'TABLE_2', 'TABLE_3',
           'TABLE_4', 'TABLE_5', 'TABLE_6', 'TABLE_7_8',
           'TABLE_7_8_NAME', 'TEMPERATURE_40C_PEAK_ACCELERATION', 'TOTAL_DAMPING_RATIO',
           'TRAIN_NAMES']
