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

from dataclasses import dataclass
import math


@dataclass(frozen=True)
class Bound:
    """A closed range ``[low, high]`` of one quantity, with its unit."""

    name: str
    low: float
    high: float
    unit: str

    def rule(self) -> str:
        """The rule as text: 'in [1, 1000] km/h'."""
        return f'in [{self.low:g}, {self.high:g}] {self.unit}'.rstrip()

    def check(self, value: float, what: str | None = None) -> float:
        """``value`` as a float if finite and within the bound, else ValueError naming it."""
        label = what or self.name
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f'{label} must be a number {self.rule()}, got {value!r}')
        if not (math.isfinite(value) and self.low <= value <= self.high):
            raise ValueError(f'{label} must be finite and {self.rule()}, got {value!r}')
        return float(value)


# Train and passage: the fastest train in service runs at 350-380 km/h, the fastest test run
# was 575 km/h; the heaviest axles in service are about 35 t (343 kN); the longest passenger
# trains are about 400 m and freight trains rarely over 1,500 m with about 300 axles.
SPEED_KMH = Bound('speed_kmh', 1.0, 1000.0, 'km/h')
SPEED_M_PER_S = Bound('speed_m_per_s', 1.0 / 3.6, 1000.0 / 3.6, 'm/s')
AXLE_LOAD_N = Bound('load_n', 1.0, 1.0e6, 'N')
AXLE_COUNT = Bound('axle count', 1, 1000, 'axles')
AXLE_OFFSET_M = Bound('offset_m', 0.0, 5000.0, 'm')

# Deck and model
SPAN_M = Bound('span_m', 1.0, 500.0, 'm')
N_MODES = Bound('n_modes', 1, 200, 'modes')

# Streams and time
SAMPLE_RATE_HZ = Bound('sample_rate_hz', 1.0, 100_000.0, 'Hz')
FUTURE_STAMP_S = Bound('future stamp', 0.0, 3600.0, 's')
# an axle event this far behind the receiver's clock is stale (its response has died out)
PAST_STAMP_S = Bound('past stamp', 0.0, 3600.0, 's')


__all__ = ['AXLE_COUNT', 'AXLE_LOAD_N', 'AXLE_OFFSET_M', 'Bound', 'FUTURE_STAMP_S', 'N_MODES',
           'PAST_STAMP_S', 'SAMPLE_RATE_HZ', 'SPAN_M', 'SPEED_KMH', 'SPEED_M_PER_S']
