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
Passenger comfort, EN 1990:2002/A1:2005 A2.4.4.3.

Two criteria: the vertical car-body acceleration b_v against Table A2.9 (A2.4.4.3.1), and the
deck deflection against the L/delta limits of Figure A2.3 (A2.4.4.3.2).

Figure A2.3 is a chart; its curves are used here as read by one public source, the bacadra
package (github.com/bacadra/bacadra, ``ecode.dz_comfort``, EN 1990/A1 A2.4.4.3.2), which gives
the curves for V = 120, 160, 200 and 220 km/h as polylines (L [m], L/delta). Its 220 km/h
point (40 m, "170") is read as 1 700 (the curve rises from 1 200 to it; 170 is below the 600
floor, a dropped digit). The reading tolerance of such a digitisation is not stated by its
source; we take +-50 in L/delta (one minor grid step of the chart) and say so in the docs. The
curves for 250, 280, 300 and 350 km/h are not read from any source we could verify, so above
220 km/h the deflection criterion is reported as not available, never guessed.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from .plausibility import short

# EN 1990 A2.4.4.3.1(2), Table A2.9: recommended levels of comfort, vertical acceleration b_v
# inside the coach [m/s^2].
COMFORT_LEVELS_M_PER_S2: dict[str, float] = {'very_good': 1.0, 'good': 1.3, 'acceptable': 2.0}
COMFORT_NAMES = tuple(COMFORT_LEVELS_M_PER_S2)

# EN 1990 Figure A2.3, L/delta for b_v = 1 m/s^2 against the span L [m], per speed [km/h]
# (bacadra's polylines, see the module notes); between its points linear, beyond the last 600.
FIGURE_A2_3_CURVES: dict[float, tuple[tuple[float, float], ...]] = {
    120.0: ((0.0, 800.0), (10.0, 800.0), (22.0, 900.0), (35.0, 600.0), (120.0, 600.0)),
    160.0: ((0.0, 900.0), (12.0, 900.0), (29.0, 1200.0), (63.0, 600.0), (120.0, 600.0)),
    200.0: ((0.0, 1000.0), (14.0, 1000.0), (37.0, 1550.0), (90.0, 600.0), (120.0, 600.0)),
    220.0: ((0.0, 1200.0), (17.0, 1200.0), (40.0, 1700.0), (102.0, 600.0), (120.0, 600.0)),
}
FIGURE_MAX_SPAN_M = 120.0          # A2.4.4.3.2(6): beyond 120 m a special study is needed
FIGURE_MAX_SPEED_KMH = max(FIGURE_A2_3_CURVES)
MINIMUM_SPAN_TO_DEFLECTION = 600.0   # A2.4.4.3.2(3): L/delta never below 600
# A2.4.4.3.2(4): a single simply supported span (or two): the Figure's L/delta times 0.7.
SINGLE_SPAN_FACTOR = 0.7


def comfort_level(body_acceleration_m_per_s2: float) -> str:
    """
    Return the best Table A2.9 level the vertical car-body acceleration meets.

    ``very_good`` (b_v <= 1.0 m/s^2), ``good`` (<= 1.3), ``acceptable`` (<= 2.0), else
    ``not_acceptable``; ``not_computed`` for NaN (no car body: the moving-force model).

    """
    if isinstance(body_acceleration_m_per_s2, bool) or not isinstance(
            body_acceleration_m_per_s2, (int, float)):
        raise ValueError(f'body_acceleration_m_per_s2 must be a number, '
                         f'got {short(body_acceleration_m_per_s2)}')
    if math.isnan(body_acceleration_m_per_s2):
        return 'not_computed'
    if body_acceleration_m_per_s2 < 0.0:
        raise ValueError(f'body_acceleration_m_per_s2 must be >= 0 (a peak), '
                         f'got {body_acceleration_m_per_s2!r}')
    for name, limit in COMFORT_LEVELS_M_PER_S2.items():
        if body_acceleration_m_per_s2 <= limit:
            return name
    return 'not_acceptable'


def figure_a2_3_span_to_deflection(span_m: float, speed_kmh: float) -> Optional[float]:
    """
    L/delta of Figure A2.3 (b_v = 1 m/s^2, three or more simply supported spans), or None.

    Linear in L along each curve and linear in V between the curves; below 120 km/h the
    120 km/h curve. None above 220 km/h or beyond 120 m (not available: see module notes).

    """
    for name, value, low in (('span_m', span_m, 0.0), ('speed_kmh', speed_kmh, 0.0)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and value > low):
            raise ValueError(f'{name} must be positive and finite, got {short(value)}')
    if span_m > FIGURE_MAX_SPAN_M or speed_kmh > FIGURE_MAX_SPEED_KMH:
        return None
    speeds = sorted(FIGURE_A2_3_CURVES)
    at_span = [float(np.interp(span_m, [p[0] for p in FIGURE_A2_3_CURVES[v]],
                               [p[1] for p in FIGURE_A2_3_CURVES[v]])) for v in speeds]
    return float(np.interp(speed_kmh, speeds, at_span))


@dataclass(frozen=True)
class DeflectionComfort:
    """
    The A2.4.4.3.2 check of one deflection: required L/delta, the limit and the verdict.

    ``available`` False (and NaN limits) when Figure A2.3 is not available for this span and
    speed; ``reason`` says why.

    """

    span_m: float
    speed_kmh: float
    level: str
    deflection_m: float
    required_span_to_deflection: float
    deflection_limit_m: float
    available: bool
    reason: str = ''

    @property
    def span_to_deflection(self) -> float:
        """L / delta of the deflection checked (inf for no deflection)."""
        return self.span_m / self.deflection_m if self.deflection_m > 0.0 else math.inf

    @property
    def passes(self) -> Optional[bool]:
        """Tell whether the check is met (True / False), None when not available."""
        if not self.available:
            return None
        return self.deflection_m <= self.deflection_limit_m

    def verdict(self) -> str:
        """'pass', 'FAIL' or 'n/a (reason)'."""
        if not self.available:
            return f'n/a ({self.reason})'
        return 'pass' if self.passes else 'FAIL'


def deflection_comfort(span_m: float, speed_kmh: float, deflection_m: float,
                       level: str = 'very_good', single_span: bool = True) -> DeflectionComfort:
    """
    EN 1990 A2.4.4.3.2: delta <= L / max(600, f Figure A2.3(L, V) / b_v).

    Parameters
    ----------
    span_m : float
        Span L [m].
    speed_kmh : float
        Train speed V [km/h] (the curves of Figure A2.3).
    deflection_m : float
        The deck deflection checked [m] (here the peak dynamic mid-span displacement; the
        standard asks for LM71 x Phi, see docs/VALIDATION.md).
    level : str
        Comfort level of Table A2.9 (``very_good``, ``good``, ``acceptable``): the Figure's
        L/delta is divided by its b_v [m/s^2] (A2.4.4.3.2(2)).
    single_span : bool
        f = 0.7 for a single span or two (A2.4.4.3.2(4)); 1.0 for three or more.

    """
    if level not in COMFORT_LEVELS_M_PER_S2:
        raise ValueError(f'comfort level must be one of {COMFORT_NAMES}, got {short(level)}')
    if isinstance(deflection_m, bool) or not isinstance(deflection_m, (int, float)) or not (
            math.isfinite(deflection_m) and deflection_m >= 0.0):
        raise ValueError(f'deflection_m must be finite and >= 0, got {short(deflection_m)}')
    figure = figure_a2_3_span_to_deflection(span_m, speed_kmh)
    if figure is None:
        reason = (f'Figure A2.3 not read above {FIGURE_MAX_SPEED_KMH:g} km/h'
                  if speed_kmh > FIGURE_MAX_SPEED_KMH else
                  f'Figure A2.3 ends at {FIGURE_MAX_SPAN_M:g} m spans')
        return DeflectionComfort(span_m, speed_kmh, level, deflection_m, math.nan, math.nan,
                                 False, reason)
    factor = SINGLE_SPAN_FACTOR if single_span else 1.0
    required = max(MINIMUM_SPAN_TO_DEFLECTION,
                   factor * figure / COMFORT_LEVELS_M_PER_S2[level])
    return DeflectionComfort(span_m, speed_kmh, level, deflection_m, required,
                             span_m / required, True)
