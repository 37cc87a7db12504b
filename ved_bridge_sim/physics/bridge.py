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

"""Simply supported Euler-Bernoulli deck and its modal properties (paper Eq 5b)."""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Optional

from . import eurocode


@dataclass(frozen=True)
class Bridge:
    """
    A simply supported Euler-Bernoulli deck.

    Parameters
    ----------
    name : str
        Display name.
    span_m : float
        Span L [m].
    bending_stiffness_n_m2 : float
        EI [N m^2].
    mass_per_length_kg_per_m : float
        m [kg/m].
    damping_ratio : float
        Structural damping ratio xi_b of every mode (fraction of critical, 0.01 = 1 %).
    first_circular_frequency_rad_per_s : float, optional
        omega_1 [rad/s] when given (the paper's Table 1); otherwise from
        omega_n = (n pi / L)^2 sqrt(EI / m).
    deck_type : str
        One of :data:`eurocode.DECK_TYPES`, for the EN 1991-2 damping lower bound.

    """

    name: str
    span_m: float
    bending_stiffness_n_m2: float
    mass_per_length_kg_per_m: float
    damping_ratio: float
    first_circular_frequency_rad_per_s: Optional[float] = None
    deck_type: str = 'prestressed_concrete'

    def __post_init__(self) -> None:
        for name in ('span_m', 'bending_stiffness_n_m2', 'mass_per_length_kg_per_m'):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be positive and finite, got {value!r}')
        if not (_is_number(self.damping_ratio) and 0.0 <= self.damping_ratio < 1.0):
            raise ValueError(f'damping_ratio must be in [0, 1), got {self.damping_ratio!r}')
        omega = self.first_circular_frequency_rad_per_s
        if omega is not None and not (_is_number(omega) and math.isfinite(omega) and omega > 0):
            raise ValueError(
                f'first_circular_frequency_rad_per_s must be positive, got {omega!r}')
        if self.deck_type not in eurocode.DECK_TYPES:
            raise ValueError(
                f'deck_type must be one of {eurocode.DECK_TYPES}, got {self.deck_type!r}')

    def circular_frequency_rad_per_s(self, mode: int = 1) -> float:
        """omega_n = (n pi / L)^2 sqrt(EI / m) [rad/s], scaled from omega_1 when it is given."""
        if mode < 1:
            raise ValueError(f'mode must be >= 1, got {mode!r}')
        if self.first_circular_frequency_rad_per_s is not None:
            return mode**2 * self.first_circular_frequency_rad_per_s
        return self.beam_theory_circular_frequency_rad_per_s(mode)

    def beam_theory_circular_frequency_rad_per_s(self, mode: int = 1) -> float:
        """omega_n = (n pi / L)^2 sqrt(EI / m) [rad/s], always from the formula (Eq 5e)."""
        return (mode * math.pi / self.span_m) ** 2 * math.sqrt(
            self.bending_stiffness_n_m2 / self.mass_per_length_kg_per_m)

    def natural_frequency_hz(self, mode: int = 1) -> float:
        """n_i = omega_i / (2 pi) [Hz]."""
        return self.circular_frequency_rad_per_s(mode) / (2.0 * math.pi)

    @property
    def modal_mass_kg(self) -> float:
        """M_ii = m L / 2 [kg] (Eq 5b), for mode shapes sin(i pi x / L)."""
        return 0.5 * self.mass_per_length_kg_per_m * self.span_m

    def modal_stiffness_n_per_m(self, mode: int = 1) -> float:
        """K_ii = omega_i^2 m L / 2 [N/m] (Eq 5b)."""
        return self.circular_frequency_rad_per_s(mode) ** 2 * self.modal_mass_kg

    def modal_damping_n_s_per_m(self, mode: int = 1) -> float:
        """C_ii = xi_i omega_i m L [N s/m] (Eq 5b)."""
        return (self.damping_ratio * self.circular_frequency_rad_per_s(mode)
                * self.mass_per_length_kg_per_m * self.span_m)

    def modes_up_to(self, cutoff_frequency_hz: float) -> int:
        """Count the modes with n_i <= cutoff_frequency_hz (at least 1)."""
        count = 1
        while self.natural_frequency_hz(count + 1) <= cutoff_frequency_hz * (1.0 + 1e-12):
            count += 1
        return count

    def eurocode_cutoff_frequency_hz(self) -> float:
        """max(30 Hz, 1.5 n0, n3) [Hz], EN 1990 A2.4.4.2.1(4)P."""
        return eurocode.cutoff_frequency_hz(self.natural_frequency_hz(1),
                                            self.natural_frequency_hz(3))

    def eurocode_mode_count(self) -> int:
        """Count the modes up to the EN 1990 A2 cut-off frequency."""
        return self.modes_up_to(self.eurocode_cutoff_frequency_hz())

    def en1991_damping_ratio(self, with_interaction: bool = True) -> float:
        """EN 1991-2 Table 6.6 lower bound (+ Figure 6.15 interaction damping) for this deck."""
        return eurocode.en1991_damping_ratio(self.deck_type, self.span_m, with_interaction)

    def deck_checks(self) -> 'DeckChecks':
        """Run the EN 1991-2 checks of the bare deck (Figure 6.10 frequency range, Table 6.6)."""
        n0 = self.natural_frequency_hz(1)
        try:
            lower, upper = eurocode.first_frequency_limits_hz(self.span_m)
        except ValueError:
            lower, upper = math.nan, math.nan
        return DeckChecks(n0, lower, upper, self.damping_ratio,
                          self.en1991_damping_ratio(with_interaction=True))

    def with_damping_ratio(self, damping_ratio: float) -> 'Bridge':
        """Return a copy with another structural damping ratio."""
        return replace(self, damping_ratio=damping_ratio)


@dataclass(frozen=True)
class DeckChecks:
    """
    EN 1991-2 checks of a deck.

    ``first_frequency_hz`` against the Figure 6.10 range [Hz] (NaN outside 4..100 m spans);
    the damping ratio used against the Table 6.6 lower bound plus the Figure 6.15 term.

    """

    first_frequency_hz: float
    frequency_lower_limit_hz: float
    frequency_upper_limit_hz: float
    damping_ratio: float
    en1991_damping_ratio: float

    @property
    def frequency_within_limits(self) -> bool:
        """n0 inside the Figure 6.10 range (outside it EN 1991-2 asks for a dynamic analysis)."""
        return self.frequency_lower_limit_hz <= self.first_frequency_hz <= \
            self.frequency_upper_limit_hz

    def lines(self) -> list[str]:
        """Human-readable summary."""
        inside = 'inside' if self.frequency_within_limits else 'OUTSIDE'
        return [
            f'first frequency n0 = {self.first_frequency_hz:.3f} Hz, {inside} the EN 1991-2 '
            f'Fig 6.10 range {self.frequency_lower_limit_hz:.2f}..'
            f'{self.frequency_upper_limit_hz:.2f} Hz',
            f'structural damping {100 * self.damping_ratio:.2f} % (EN 1991-2 Table 6.6 + '
            f'Fig 6.15: {100 * self.en1991_damping_ratio:.2f} %)',
        ]


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


# The two decks of the paper's Table 1, with its own omega_b (the formula gives 20.08 and
# 80.33 rad/s).
PAPER_BRIDGE_1 = Bridge(
    name='paper_bridge_1', span_m=30.0, bending_stiffness_n_m2=83.8e9,
    mass_per_length_kg_per_m=25000.0, damping_ratio=0.01,
    first_circular_frequency_rad_per_s=20.0, deck_type='prestressed_concrete')
PAPER_BRIDGE_2 = Bridge(
    name='paper_bridge_2', span_m=9.70, bending_stiffness_n_m2=5.72e9,
    mass_per_length_kg_per_m=9754.0, damping_ratio=0.02,
    first_circular_frequency_rad_per_s=80.42, deck_type='prestressed_concrete')

BRIDGE_PRESETS: dict[str, Bridge] = {b.name: b for b in (PAPER_BRIDGE_1, PAPER_BRIDGE_2)}


def bridge_preset(name: str) -> Bridge:
    """Return a named bridge preset (``paper_bridge_1``, ``paper_bridge_2``)."""
    if name not in BRIDGE_PRESETS:
        raise ValueError(f'unknown bridge {name!r}: expected one of {", ".join(BRIDGE_PRESETS)}')
    return BRIDGE_PRESETS[name]
