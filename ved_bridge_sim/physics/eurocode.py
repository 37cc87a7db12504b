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
Eurocode rules used by the analysis: damping, frequency limits, limits, resonance speeds.

References: EN 1991-2:2003 (6.4.4, 6.4.6), EN 1990:2002/A1:2005 Annex A2 (A2.4.4.2).
Clause numbers as collected in shared/reference/EUROCODE.md.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

DECK_TYPES = ('steel_composite', 'prestressed_concrete', 'reinforced_concrete')
TRACK_FORMS = ('ballasted', 'direct_fastening')

# EN 1990 A2.4.4.2.1(4)P, recommended values.
ACCELERATION_LIMIT_M_PER_S2 = {'ballasted': 3.5, 'direct_fastening': 5.0}
# EN 1990 A2.4.4.2.1(4)P: frequencies up to max(30 Hz, 1.5 n0, n3) are to be considered.
CUTOFF_FLOOR_HZ = 30.0


def lower_bound_damping_ratio(deck_type: str, span_m: float) -> float:
    """
    Lower limit of the structural damping ratio (fraction of critical).

    Notes
    -----
    EN 1991-2 6.4.6.3.1, Table 6.6 (percent of critical damping):
    steel and composite 0.5 + 0.125 (20 - L) for L < 20 m, else 0.5;
    prestressed concrete 1.0 + 0.07 (20 - L), else 1.0;
    filler beam and reinforced concrete 1.5 + 0.07 (20 - L), else 1.5.

    """
    _check_span(span_m)
    table = {
        'steel_composite': (0.5, 0.125),
        'prestressed_concrete': (1.0, 0.07),
        'reinforced_concrete': (1.5, 0.07),
    }
    if deck_type not in table:
        raise ValueError(f'deck_type must be one of {DECK_TYPES}, got {deck_type!r}')
    base_percent, slope = table[deck_type]
    percent = base_percent + slope * (20.0 - span_m) if span_m < 20.0 else base_percent
    return percent / 100.0


def additional_damping_ratio(span_m: float) -> float:
    """
    Additional damping for vehicle-bridge interaction, spans below 30 m (fraction).

    Notes
    -----
    EN 1991-2 6.4.6.3.1(3), Figure 6.15:
    dzeta = (0.0187 L - 0.00064 L^2) / (1 - 0.0441 L - 0.0044 L^2 + 0.000255 L^3) [%].

    """
    _check_span(span_m)
    if span_m >= 30.0:
        return 0.0
    s = span_m
    percent = (0.0187 * s - 0.00064 * s**2) / (1.0 - 0.0441 * s - 0.0044 * s**2 + 0.000255 * s**3)
    return max(percent, 0.0) / 100.0


def en1991_damping_ratio(deck_type: str, span_m: float, with_interaction: bool = True) -> float:
    """Table 6.6 lower bound plus, optionally, the Figure 6.15 interaction damping."""
    extra = additional_damping_ratio(span_m) if with_interaction else 0.0
    return lower_bound_damping_ratio(deck_type, span_m) + extra


def first_frequency_limits_hz(span_m: float) -> tuple[float, float]:
    """
    Lower and upper limit of the first natural frequency n0 [Hz].

    Notes
    -----
    EN 1991-2 6.4.4, Figure 6.10: upper n0 = 94.76 L^-0.748; lower n0 = 80 / L for
    4 m <= L <= 20 m, 23.58 L^-0.592 for 20 m < L <= 100 m.

    """
    _check_span(span_m)
    if not 4.0 <= span_m <= 100.0:
        raise ValueError(f'Figure 6.10 covers spans of 4 m to 100 m, got span_m={span_m!r}')
    upper = 94.76 * span_m ** -0.748
    lower = 80.0 / span_m if span_m <= 20.0 else 23.58 * span_m ** -0.592
    return lower, upper


def acceleration_limit_m_per_s2(track_form: str) -> float:
    """Peak deck acceleration limit [m/s^2], EN 1990 A2.4.4.2.1(4)P."""
    if track_form not in ACCELERATION_LIMIT_M_PER_S2:
        raise ValueError(f'track_form must be one of {TRACK_FORMS}, got {track_form!r}')
    return ACCELERATION_LIMIT_M_PER_S2[track_form]


def displacement_limit_m(span_m: float, divisor: float = 600.0) -> float:
    """Vertical displacement limit L / 600 [m] (EN 1990 A2.4.4.2.3(1), as the paper uses it)."""
    _check_span(span_m)
    return span_m / divisor


def cutoff_frequency_hz(first_frequency_hz: float, third_frequency_hz: float) -> float:
    """Highest frequency to include, max(30 Hz, 1.5 n0, n3) [Hz] (EN 1990 A2.4.4.2.1(4)P)."""
    return max(CUTOFF_FLOOR_HZ, 1.5 * first_frequency_hz, third_frequency_hz)


def resonance_speeds_m_per_s(
        first_frequency_hz: float, coach_length_m: float, orders: int = 4) -> NDArray[np.float64]:
    """
    Resonance speeds v_i = n0 D / i for i = 1..orders [m/s] (EN 1991-2 6.4.4).

    With i = 1 this is the formula of Xia et al. used by the paper, v = omega_b D / (2 pi).

    """
    if not first_frequency_hz > 0.0 or not coach_length_m > 0.0:
        raise ValueError('first_frequency_hz and coach_length_m must be positive')
    return first_frequency_hz * coach_length_m / np.arange(1, orders + 1, dtype=float)


def _check_span(span_m: float) -> None:
    if not (isinstance(span_m, (int, float)) and math.isfinite(span_m) and span_m > 0.0):
        raise ValueError(f'span_m must be positive and finite, got {span_m!r}')
