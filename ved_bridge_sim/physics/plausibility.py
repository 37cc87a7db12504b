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
Plausibility bounds on every quantity that comes from outside: parameters, messages, files.

One table, read by the train publisher's parameter ranges, the nodes' message checks, the
scenario loader and the CLI, so that a value refused in one place is refused everywhere. The
bounds are generous physical limits (well beyond any train or deck in service), not design
limits: they exist so that a typo or a corrupted message cannot run as something else or make
the work unbounded. Each check raises ``ValueError`` with one line naming the field, the value
and the rule.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import math
from numbers import Integral, Real
from typing import Callable


@dataclass(frozen=True)
class Bound:
    """A closed range ``[low, high]`` of one quantity, with its unit (``integer``: whole)."""

    name: str
    low: float
    high: float
    unit: str
    integer: bool = False

    def rule(self) -> str:
        """Write the rule as text: 'in [1, 1000] km/h'."""
        return f'in [{self.low:g}, {self.high:g}] {self.unit}'.rstrip()

    def check(self, value: float, what: str | None = None) -> float:
        """
        ``value`` if finite and within the bound, else ValueError naming it.

        A float for a real bound; an int for an ``integer`` bound (which refuses 2.5 and True).

        """
        label = what or self.name
        kind = 'an integer' if self.integer else 'a number'
        if isinstance(value, bool) or not isinstance(value, Real) or (
                self.integer and not isinstance(value, Integral)):
            raise ValueError(f'{label} must be {kind} {self.rule()}, got {short(value)}')
        if not (math.isfinite(value) and self.low <= value <= self.high):
            raise ValueError(f'{label} must be finite and {self.rule()}, got {short(value)}')
        return int(value) if self.integer else float(value)

    def parse(self, text: str, what: str | None = None) -> float:
        """Parse a command-line or text value as an int or a float, and check it."""
        label = what or self.name
        try:
            value = int(text) if self.integer else float(text)
        except (TypeError, ValueError):
            kind = 'an integer' if self.integer else 'a number'
            raise ValueError(f'{label} must be {kind} {self.rule()}, '
                             f'got {short(text)[1:-1]}') from None
        try:
            return self.check(value, label)
        except ValueError:
            raise ValueError(f'{label} must be finite and {self.rule()}, '
                             f'got {short(text)[1:-1]}') from None


def arg_type(bound: Bound, what: str | None = None) -> Callable[[str], float]:
    """
    Build an argparse ``type=`` for ``bound``: the error is argparse's one line, with the rule.

    ``parser.add_argument('--step-kmh', type=arg_type(STEP_KMH))`` refuses ``1e-6`` with
    ``argument --step-kmh: step_kmh must be finite and in [0.01, 100] km/h, got 1e-06``.

    """
    def parse(text: str) -> float:
        try:
            return bound.parse(text, what)
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from None

    parse.__name__ = bound.name
    return parse


def check_sweep_work(n_speeds: int, n_modes: int, n_axles: int, what: str = 'sweep') -> None:
    """
    Refuse a sweep whose memory (:data:`SWEEP_WORK`) would exceed about 2 GB.

    ``n_axles`` is that of the longest train swept.

    """
    work = n_speeds * n_modes ** 3 * n_axles
    if work > SWEEP_WORK.high:
        raise ValueError(
            f'{what}: {n_speeds} speeds x {n_modes} modes^3 x {n_axles} axles = {work:.3g} '
            f'must be at most {SWEEP_WORK.high:g} (about '
            f'{SWEEP_BYTES_PER_UNIT * SWEEP_WORK.high / 1e9:.0f} GB): fewer speeds (a larger '
            f'step, a narrower range) or fewer modes')


def short(value: object, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters with its full length noted (for messages)."""
    text = repr(value)
    return text if len(text) <= limit else f'{text[:limit]}... ({len(text)} characters)'


# Train and passage: the fastest train in service runs at 350-380 km/h, the fastest test run
# was 575 km/h; the heaviest axles in service are about 35 t (343 kN); the longest passenger
# trains are about 400 m and freight trains rarely over 1,500 m with about 300 axles.
SPEED_KMH = Bound('speed_kmh', 1.0, 1000.0, 'km/h')
SPEED_M_PER_S = Bound('speed_m_per_s', 1.0 / 3.6, 1000.0 / 3.6, 'm/s')
AXLE_LOAD_N = Bound('load_n', 1.0, 1.0e6, 'N')
AXLE_COUNT = Bound('axle count', 1, 1000, 'axles', integer=True)
AXLE_OFFSET_M = Bound('offset_m', 0.0, 5000.0, 'm')

TRAIN_NAME_CHARS = Bound('train name length', 1, 100, 'characters', integer=True)

# Track (EN 1991-2 6.3.6): sleepers of main lines lie 0.6 to 0.65 m apart, 0.25-0.3 m wide at
# their base, on 0.25 to 0.55 m of ballast; the bounds allow twice what is laid anywhere.
SLEEPER_SPACING_M = Bound('sleeper_spacing_m', 0.3, 1.2, 'm')
BALLAST_DEPTH_M = Bound('ballast_depth_m', 0.05, 1.5, 'm')
SLEEPER_WIDTH_M = Bound('sleeper_width_m', 0.0, 0.6, 'm')

# Deck and model. n_modes: the exact solver couples the modes through the dampers, and its
# memory and time per passage grow about as n^3 and with the axle count (bridge 1 at 286.5
# km/h, HSLM-A8: 30 modes 0.02 GB, 50 modes 0.36 GB and 1.4 s, 100 modes 2.8 GB and 13 s, 200
# modes 22 GB and 107 s; a 1000-axle train: 30 modes 0.5 GB and 3 s, 50 modes 2.3 GB and 14 s).
# 30 keeps the worst passage (AXLE_COUNT axles) within seconds and half a gigabyte, and is
# twice the EN 1990 A2.4.4.2.1(4)P cut-off max(30 Hz, 1.5 n0, n3) of any plausible deck (3 for
# bridge 1, about 14 for a 500 m span; 30 modes would need n0 < 0.034 Hz).
SPAN_M = Bound('span_m', 1.0, 500.0, 'm')
# the deck's other properties (the same limits as a study's bridge table)
BENDING_STIFFNESS_N_M2 = Bound('bending_stiffness_n_m2', 1.0e6, 1.0e14, 'N m^2')
MASS_PER_LENGTH_KG_PER_M = Bound('mass_per_length_kg_per_m', 100.0, 1.0e6, 'kg/m')
FIRST_CIRCULAR_FREQUENCY_RAD_PER_S = Bound('first_circular_frequency_rad_per_s',
                                           2.0 * math.pi * 0.1, 2.0 * math.pi * 200.0, 'rad/s')
N_MODES = Bound('n_modes', 1, 30, 'modes', integer=True)

# Offline analysis (the ved-bridge commands). A sweep holds every speed of a train at once:
# its memory is about SWEEP_BYTES_PER_UNIT x speeds x n_modes^3 x axles (bridge 1, HSLM-A8 at
# 100-110 km/h: 321 speeds x 10 modes 1 GB, 11 speeds x 50 modes 3.7 GB; 32,001 speeds x 1
# mode 0.08 GB), so SWEEP_WORK bounds that product to about 2 GB. STEP_KMH with SPEED_KMH bound
# a sweep to 99,901 speeds. The Fig 3 map grows as grid^2 (101: 0.2 s, 301: 1.8 s, 1001: about
# 20 s).
SWEEP_BYTES_PER_UNIT = 70
SWEEP_WORK = Bound('speeds x n_modes^3 x axles', 1, 3.0e7, '')
STEP_KMH = Bound('step_kmh', 0.01, 100.0, 'km/h')
GRID_NODES = Bound('grid', 2, 1001, 'nodes', integer=True)
DAMPER_COUNT = Bound('dampers', 1, 64, 'dampers', integer=True)
SHEAR_AREA_M2 = Bound('shear_area_m2', 1.0e-4, 10.0, 'm^2')
DAMPER_POSITION_M = Bound('position_m', 0.0, 250.0, 'm')
HISTORY_SAMPLES = Bound('samples per history', 1, 2_000_000, 'samples', integer=True)
RESONANCE_ORDER = Bound('resonance order', 1, 20, '', integer=True)
REAL_TIME_FACTOR = Bound('real_time_factor', 0.01, 1000.0, '')   # = train_publisher's range

# Vehicle-bridge interaction (physics/interaction.py). Per-axle vehicle shares: the heaviest
# car bodies are about 60 t (15 t per axle), wheelsets 2-3 t, suspension stages 0.1-10 MN/m and
# 1-200 kN s/m; the bounds are ten times wider. An interaction passage costs about 4-9 ms
# compiled and 0.2-0.5 s on scipy's DOP853, the reference (bench/bench_interaction.py), so a
# sweep is bounded to INTERACTION_PASSAGES passages: the default HSLM-A envelope (10 x
# (321 + 21) = 3420 passages, about 18 s compiled) runs, a finer or wider one is refused.
VEHICLE_MASS_KG = Bound('vehicle mass', 0.0, 1.0e6, 'kg')
VEHICLE_STIFFNESS_N_PER_M = Bound('suspension stiffness', 0.0, 1.0e9, 'N/m')
VEHICLE_DAMPING_N_S_PER_M = Bound('suspension damping', 0.0, 1.0e7, 'N s/m')
INTERACTION_PASSAGES = Bound('interaction passages (trains x speeds)', 1, 4000, 'passages',
                             integer=True)

# Streams and time
SAMPLE_RATE_HZ = Bound('sample_rate_hz', 1.0, 100_000.0, 'Hz')
FUTURE_STAMP_S = Bound('future stamp', 0.0, 3600.0, 's')
# The live graph's two waits, one derived from the other (wall time): the simulator waits at
# most MAX_AXLE_WAIT_S for a described axle, then publishes the passage's peaks; the monitor
# waits at least PEAKS_WAIT_MARGIN_S longer than that for them before it says they never came.
MAX_AXLE_WAIT_S = 5.0
PEAKS_WAIT_MARGIN_S = 1.0
MIN_PEAKS_WAIT_S = MAX_AXLE_WAIT_S + PEAKS_WAIT_MARGIN_S
# an axle event this far behind the receiver's clock is stale (its response has died out)
PAST_STAMP_S = Bound('past stamp', 0.0, 3600.0, 's')
CLOCK_FREQUENCY_HZ = Bound('clock_frequency_hz', 1.0, 10_000.0, 'Hz')
# measured data (a DAQ's CSV, a recording): a stamp is seconds from an origin at or after 0
# (Unix time up to the year 2100), an accelerometer reads at most 100 g, a deck moves < 1 m
MEASURED_STAMP_S = Bound('time_s', 0.0, 4.1e9, 's')
MEASURED_ACCELERATION_M_PER_S2 = Bound('acceleration', -1000.0, 1000.0, 'm/s^2')
MEASURED_DISPLACEMENT_M = Bound('displacement', -1.0, 1.0, 'm')


__all__ = ['arg_type', 'AXLE_COUNT', 'AXLE_LOAD_N', 'AXLE_OFFSET_M', 'BALLAST_DEPTH_M',
           'BENDING_STIFFNESS_N_M2', 'Bound', 'check_sweep_work', 'CLOCK_FREQUENCY_HZ',
           'DAMPER_COUNT', 'DAMPER_POSITION_M', 'FIRST_CIRCULAR_FREQUENCY_RAD_PER_S',
           'FUTURE_STAMP_S', 'GRID_NODES', 'HISTORY_SAMPLES', 'INTERACTION_PASSAGES',
           'MASS_PER_LENGTH_KG_PER_M', 'MAX_AXLE_WAIT_S', 'MEASURED_ACCELERATION_M_PER_S2',
           'MEASURED_DISPLACEMENT_M', 'MEASURED_STAMP_S', 'MIN_PEAKS_WAIT_S', 'N_MODES',
           'PAST_STAMP_S', 'PEAKS_WAIT_MARGIN_S', 'REAL_TIME_FACTOR', 'RESONANCE_ORDER',
           'SAMPLE_RATE_HZ', 'SHEAR_AREA_M2', 'short', 'SLEEPER_SPACING_M', 'SLEEPER_WIDTH_M',
           'SPAN_M', 'SPEED_KMH', 'SPEED_M_PER_S', 'STEP_KMH', 'SWEEP_WORK', 'TRAIN_NAME_CHARS',
           'VEHICLE_DAMPING_N_S_PER_M', 'VEHICLE_MASS_KG', 'VEHICLE_STIFFNESS_N_PER_M']
