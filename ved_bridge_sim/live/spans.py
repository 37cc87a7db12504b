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
A viaduct in the live graph without ROS: one simulator and one monitor per span.

:class:`ViaductSimulator` runs a :class:`.simulator.LiveSimulator` per span of the scenario
(``Scenario.spans``), each given the same axle events and descriptions, stamped at the
viaduct's entrance, and the start of its span (``span_start_m``: its stamps move by
``records.span_shift_ns``, its engine by the exact start / v). :class:`ViaductMonitor` runs a
:class:`.monitor.LiveMonitor` per span with that span's deck (span, n0, n3, L/600) and start,
each on its span's streams and exact peaks, with the same rules as one deck; a passage's
verdict is :func:`combine_span_verdicts` of its spans' verdicts, once every span has judged
it. A one-span scenario is one simulator and one monitor, as without a viaduct.

A deck given by its modes (``Scenario.deck``: a continuous beam or an FE export) is run the
same way, sensor k as span k: a simulator per sensor, each with the deck's exact engine read
at that sensor (:class:`..physics.deck_streaming.DeckStreamingResponse`) and the whole deck
as the length every axle crosses (its stamps not shifted: the deck starts at the entrance);
a monitor per sensor with that span's length for L/600, the deck's n0 and n3, and the whole
deck for its window (:func:`span_decks`). The passage's verdict is
:func:`combine_span_verdicts` of the spans', a pass only when every span passes.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, replace
import math
import time
from typing import Callable, Optional, Sequence

from .monitor import LiveMonitor, MonitorSettings
from .simulator import LiveSimulator, Log, SimulatorSettings, Tick

from ..contract.records import AxleEvent, PassageDescription, PassagePeaksReport, VerdictReport
from ..physics.scenario import Scenario

# passages whose span verdicts are being collected at once (the oldest forgotten beyond)
OPEN_PASSAGES_MEMORY = 256


@dataclass(frozen=True)
class SpanDeck:
    """
    What span k's stream is judged with.

    ``span_m`` [m] (L/600), n0 and n3 [Hz], ``span_start_m`` behind the entrance [m],
    ``window_length_m`` the length the axles cross before its window closes [m] (the span,
    or the whole deck of a DeckModes scenario), ``sensor_position_m`` where a DeckModes deck
    is read [m along the deck] (None: a simply supported span's mid-span).

    """

    span_m: float
    first_frequency_hz: float
    third_frequency_hz: float
    span_start_m: float
    window_length_m: float
    sensor_position_m: Optional[float] = None


def span_decks(scenario: Scenario) -> tuple[SpanDeck, ...]:
    """
    Return each span's deck values, span 1 first: the viaduct's spans, or the deck's sensors.

    A DeckModes deck (``scenario.deck``, one sensor per span, sensor k on span k): span k's
    length, the deck's n0 and n3 (the highest mode given when it has fewer than three: the
    low-pass cutoff max(30 Hz, 1.5 n0, n3) then keeps every mode the engine has), the whole
    deck as the window. A simply supported span: its n0 and n3 = 9 n0 (Eq 5e).

    """
    deck = scenario.deck
    if deck is not None:
        f = deck.frequencies_hz
        n0, n3 = float(f[0]), float(f[min(2, f.size - 1)])
        return tuple(SpanDeck(float(span), n0, n3, 0.0, deck.length_m, float(sensor))
                     for span, sensor in zip(deck.span_lengths_m, deck.sensor_positions_m))
    return tuple(SpanDeck(span.bridge.span_m, span.bridge.natural_frequency_hz(1),
                          span.bridge.natural_frequency_hz(3), start, span.bridge.span_m)
                 for span, start in zip(scenario.spans, scenario.span_starts_m))


def span_count(scenario: Scenario) -> int:
    """Return how many spans (streams) the live graph runs for a scenario."""
    return len(span_decks(scenario))


def _prefixed(log: Optional[Log], index: int, n_spans: int) -> Optional[Log]:
    """Return a log sink that names span ``index`` (the sink itself for one span)."""
    if log is None or n_spans == 1:
        return log
    return lambda severity, text: log(severity, f'span {index}: {text}')


class ViaductSimulator:
    """
    The simulators of every span of a scenario, fed alike (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        One deck, or a viaduct (``scenario.viaduct``): a simulator per span.
    settings : SimulatorSettings
        Shared by every span.
    log, monotonic_ns
        As :class:`.simulator.LiveSimulator` (lines prefixed ``span <k>:`` when N > 1).

    """

    def __init__(self, scenario: Scenario, settings: SimulatorSettings = SimulatorSettings(),
                 log: Optional[Log] = None,
                 monotonic_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self.scenario = scenario
        if scenario.deck is not None:       # one deck, a simulator per sensor
            decks = span_decks(scenario)
            self.spans = tuple(
                LiveSimulator(scenario, settings, _prefixed(log, k, len(decks)), monotonic_ns,
                              sensor_position_m=d.sensor_position_m)
                for k, d in enumerate(decks, start=1))
            return
        spans, starts = scenario.spans, scenario.span_starts_m
        self.spans = tuple(
            LiveSimulator(span, settings, _prefixed(log, k, len(spans)), monotonic_ns,
                          span_start_m=start)
            for k, (span, start) in enumerate(zip(spans, starts), start=1))

    @property
    def n_spans(self) -> int:
        """Spans simulated."""
        return len(self.spans)

    @property
    def top_frequency_hz(self) -> float:
        """Return the highest modal frequency span 1's engine streams [Hz]."""
        scenario = self.scenario
        if scenario.deck is not None:
            return float(scenario.deck.frequencies_hz[-1])
        return scenario.bridge.natural_frequency_hz(scenario.n_modes)

    def deck_lines(self) -> tuple[str, ...]:
        """Return one line per span of a DeckModes deck (its length and sensor), else none."""
        deck = self.scenario.deck
        if deck is None:
            return ()
        return tuple(f'{d.span_m:g} m span of the deck {deck.name} ({deck.n_modes} modes, n0 '
                     f'{d.first_frequency_hz:.3f} Hz), sensor at {d.sensor_position_m:g} m'
                     for d in span_decks(self.scenario))

    def listen_from(self, now_ns: int) -> None:
        """Let every span listen from ``now_ns``."""
        for sim in self.spans:
            sim.tracker.listen_from(now_ns)

    def admit_message(self, count: int, budget: int) -> bool:
        """Whether every span admits a message of ``count`` axles (each counts a refusal)."""
        admitted = [sim.admit_message(count, budget) for sim in self.spans]   # each counts
        return all(admitted)

    def reject(self, rule: str, text: str) -> None:
        """Count one refused input on every span."""
        for sim in self.spans:
            sim.reject(rule, text)

    def take_axles(self, axles: Sequence[AxleEvent], now_ns: int) -> None:
        """Give the axles of one message (stamped at the entrance) to every span."""
        for sim in self.spans:
            sim.take_axles(axles, now_ns)

    def admit_description_size(self, count: int) -> bool:
        """Whether a description of ``count`` axles may be parsed (every span decides alike)."""
        admitted = [sim.admit_description_size(count) for sim in self.spans]  # each counts
        return all(admitted)

    def description_refused(self, text: str) -> None:
        """Report a description that could not be read, on every span."""
        for sim in self.spans:
            sim.description_refused(text)

    def take_description(self, description: PassageDescription, now_ns: int) -> None:
        """Give a passage description (stamped at the entrance) to every span."""
        for sim in self.spans:
            sim.take_description(description, now_ns)

    def tick(self, now_ns: int) -> tuple[Tick, ...]:
        """Return each span's due samples and closed passages, span 1 first."""
        return tuple(sim.tick(now_ns) for sim in self.spans)


@dataclass(frozen=True)
class Judged:
    """
    What the monitors judged in one call, as (span, report) pairs.

    ``spans``: each span's verdict; ``passages``: each passage's verdict with its governing
    span (:func:`combine_span_verdicts`).

    """

    spans: tuple[tuple[int, VerdictReport], ...] = ()
    passages: tuple[tuple[int, VerdictReport], ...] = ()


def _utilisation(report: VerdictReport) -> float:
    """Return max(a / a_lim, w / w_lim) of a verdict, -inf when its peaks are unknown."""
    v = report.verdict
    ratios = [v.peak_acceleration_m_per_s2 / v.acceleration_limit_m_per_s2,
              v.peak_displacement_m / v.displacement_limit_m]
    finite = [r for r in ratios if math.isfinite(r)]
    return max(finite) if finite else -math.inf


def combine_span_verdicts(reports: Sequence[VerdictReport]) -> tuple[int, VerdictReport]:
    """
    Return the governing span (from 1) and the passage's verdict from its spans' verdicts.

    ``reports[k - 1]`` is span k's. The verdict is the governing span's (its peaks against its
    limits): the failing span of the highest utilisation max(a / a_lim, w / w_lim) if any
    fails, else the span of the highest utilisation. It is incomplete when any span's is,
    with each such span named and its reason (``span 2: exact peaks not received ...``): a
    pass needs every span to pass on positive evidence.

    """
    if not reports:
        raise ValueError('a passage verdict needs the verdict of at least one span')
    indexed = list(enumerate(reports, start=1))
    failing = [(k, r) for k, r in indexed if not r.verdict.within_limits]
    candidates = failing or indexed
    index, governing = max(candidates, key=lambda kr: _utilisation(kr[1]))
    reason = '; '.join(f'span {k}: {r.verdict.incomplete_reason}' for k, r in indexed
                       if not r.verdict.complete)
    verdict = replace(governing.verdict, incomplete_reason=reason,
                      rejected_samples=sum(r.verdict.rejected_samples for r in reports))
    return index, VerdictReport(verdict, governing.first_entry_ns)


class ViaductMonitor:
    """
    The monitors of every span of a scenario and the verdict of each passage over them.

    Parameters
    ----------
    scenario : Scenario
        The deck or viaduct: each span's monitor takes its span, n0, n3 and start.
    settings : MonitorSettings
        Shared settings (limits, hysteresis, waits); the deck fields come from each span.
    monotonic_ns : callable, optional
        Wall clock, as :class:`.monitor.LiveMonitor`.

    """

    def __init__(self, scenario: Scenario, settings: MonitorSettings,
                 monotonic_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self.scenario = scenario
        self.monitors = tuple(LiveMonitor(s, monotonic_ns)
                              for s in self.span_settings(scenario, settings))
        self._collected: OrderedDict[int, dict[int, VerdictReport]] = OrderedDict()
        self.passage_verdicts = 0
        self.forgotten_passages = 0

    @staticmethod
    def span_settings(scenario: Scenario, settings: MonitorSettings
                      ) -> tuple[MonitorSettings, ...]:
        """Return the settings of each span's monitor: its deck and start, the rest shared."""
        return tuple(replace(settings, span_m=d.span_m, first_frequency_hz=d.first_frequency_hz,
                             third_frequency_hz=d.third_frequency_hz,
                             span_start_m=d.span_start_m,
                             window_length_m=(0.0 if d.window_length_m == d.span_m
                                              else d.window_length_m))
                     for d in span_decks(scenario))

    @property
    def n_spans(self) -> int:
        """Spans judged."""
        return len(self.monitors)

    def configure(self, settings: MonitorSettings) -> None:
        """Take new shared settings (live parameters) on every span."""
        for monitor, s in zip(self.monitors, self.span_settings(self.scenario, settings)):
            monitor.configure(s)

    def _judged(self, index: int, reports: Sequence[VerdictReport]) -> Judged:
        spans, passages = [], []
        for report in reports:
            spans.append((index, report))
            collected = self._collected.setdefault(report.first_entry_ns, {})
            collected[index] = report
            if len(collected) == self.n_spans:
                del self._collected[report.first_entry_ns]
                passages.append(combine_span_verdicts([collected[k]
                                                       for k in range(1, self.n_spans + 1)]))
                self.passage_verdicts += 1
        while len(self._collected) > OPEN_PASSAGES_MEMORY:
            self._collected.popitem(last=False)
            self.forgotten_passages += 1
        return Judged(tuple(spans), tuple(passages))

    @staticmethod
    def _merge(parts: Sequence[Judged]) -> Judged:
        return Judged(tuple(x for p in parts for x in p.spans),
                      tuple(x for p in parts for x in p.passages))

    def on_acceleration(self, index: int, stamp_ns: int, acceleration_m_per_s2: float,
                        now_ns: int) -> Optional[str]:
        """One acceleration sample of span ``index`` [m/s^2, down]; the refusal or None."""
        return self.monitors[index - 1].on_acceleration(stamp_ns, acceleration_m_per_s2, now_ns)

    def on_displacement(self, index: int, stamp_ns: int, displacement_m: float,
                        now_ns: int) -> Optional[str]:
        """One displacement sample of span ``index`` [m, down]; the refusal or None."""
        return self.monitors[index - 1].on_displacement(stamp_ns, displacement_m, now_ns)

    def take_pending(self) -> Judged:
        """Return the verdicts the samples' clock readings produced (every span)."""
        return self._merge([self._judged(k, m.take_pending())
                            for k, m in enumerate(self.monitors, start=1)])

    def on_passage(self, passage: PassageDescription, now_ns: int) -> Judged:
        """
        Take a passage description on every span.

        Raises
        ------
        admission.Rejection
            For a description beyond the plausibility bounds (as one deck).

        """
        return self._merge([self._judged(k, m.on_passage(passage, now_ns))
                            for k, m in enumerate(self.monitors, start=1)])

    def on_axle_event(self, event: AxleEvent) -> Optional[str]:
        """Count an axle event on every span; the refusal reason (the same for all) or None."""
        reasons = [m.on_axle_event(event) for m in self.monitors]
        return reasons[0]

    def on_exact_peaks(self, index: int, peaks: PassagePeaksReport, now_ns: int) -> Judged:
        """Take the exact peaks of span ``index`` (stamped with the passage's entry)."""
        return self._judged(index, self.monitors[index - 1].on_exact_peaks(peaks, now_ns))

    def check(self, now_ns: int) -> Judged:
        """Run every span's periodic check."""
        return self._merge([self._judged(k, m.check(now_ns))
                            for k, m in enumerate(self.monitors, start=1)])


__all__ = ['combine_span_verdicts', 'Judged', 'OPEN_PASSAGES_MEMORY', 'span_count',
           'span_decks', 'SpanDeck', 'ViaductMonitor', 'ViaductSimulator']
