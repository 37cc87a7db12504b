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
The bridge simulator without ROS: axles in, exact samples and exact passage peaks out.

:class:`LiveSimulator` holds what the ``bridge_simulator`` node drives: the admission of axle
events and passage descriptions (:mod:`.admission`), their de-duplication, the passages
(:mod:`.passages`), the scenario's streaming engine (:mod:`..physics.streaming`), the sample
grid and the exact peaks of each closed passage. Times are integer ns of ROS time; the engine
works in seconds from the grid's epoch. The node only turns messages into calls, the results
into messages, and :meth:`LiveSimulator.status` into a diagnostic status.

The sample at instant t is the exact solution for the axles whose entry stamps are before t.
Samples lie on a fixed grid (multiples of the period) computed ``latency_budget_ns`` behind the
clock. A described passage (``/train/passage``) gives every axle's entry instant, so a sample
that an axle not yet received would change waits for it (the watermark of
:meth:`.passages.PassageTracker.hold`): the streams are the exact solution whatever the load
of the machine, only later. The wait is bounded in wall time (``max_axle_wait_ns``): an axle
that does not come within it (the train stopped, the events were lost) is given up, its
passage is reported partial with that reason and the samples go on. An axle of no
description that comes after its samples were published is superposed exactly from then on
and counted (late). Every log line goes through the ``log`` sink given at construction
(severity, text); repeating warnings are throttled here.
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass, replace
import math
import time
from typing import Callable, Optional, Sequence

import numpy as np

from .passages import Hold, PassageTracker, TrackedPassage
from .throttle import Throttle

from ..contract import admission, NS_PER_S, ns_to_s, s_to_ns
from ..contract.layouts import number
from ..contract.records import (AxleEvent, PassageDescription, PassagePeaksReport, Sample,
                                span_shift_ns)
from ..physics import kernels
from ..physics.compliance import Level
from ..physics.deck_streaming import (deck_passage_peaks, deck_window_peaks,
                                      DeckStreamingResponse)
from ..physics.deck_streaming import free_vibration_duration_s as deck_free_vibration_s
from ..physics.scenario import Scenario
from ..physics.solver import free_vibration_duration_s, passage_peaks, PassagePeaks
from ..physics.streaming import make_streaming_engine, window_peaks
from ..physics.trains import Train
from ..physics.units import m_per_s_to_kmh

DUPLICATE_MEMORY = 100_000
# axle events taken per tick before the samples: beyond it, queued messages are shed (counted)
DRAIN_AXLE_BUDGET = 5_000
# rejections logged one line each per status period; beyond that they are counted only
REJECTION_LOG_LINES = 20
# distinct speeds on the deck at once: each is a group the engine sums at every sample
# (about 15 us each here), so an axle bringing one more is shed (a train has one speed)
MAX_DECK_SPEEDS = 64

Log = Callable[[str, str], None]          # (severity: 'info' | 'warning' | 'error', text)


@dataclass(frozen=True)
class SimulatorSettings:
    """
    The simulator's timing and bounds (the node's read-only parameters), in ns.

    ``max_axle_wait_ns`` is wall time (how long the machine may lag); the others are ROS time.

    """

    output_rate_hz: float = 200.0
    latency_budget_ns: int = 50_000_000
    future_bound_ns: int = 10 * NS_PER_S
    max_catch_up_ns: int = 30 * NS_PER_S
    passage_gap_ns: int = 2 * NS_PER_S
    max_open_passages: int = 16
    # wall time a sample waits for a described axle before the axle is given up
    max_axle_wait_ns: int = 2 * NS_PER_S

    @property
    def period_ns(self) -> int:
        """Sample period [ns]."""
        return int(round(NS_PER_S / self.output_rate_hz))


@dataclass(frozen=True)
class Tick:
    """What one tick produced: the due samples and the passages that closed."""

    samples: tuple[Sample, ...]
    reports: tuple[PassagePeaksReport, ...]


# Vehicle-bridge interaction (physics/interaction.py) is integrated over the whole passage with
# adaptive steps (about 1 s per HSLM passage here): it has no bounded per-sample work, so the
# live engine refuses it rather than stream moving forces for a scenario that asks for it.
VEHICLE_REFUSAL = ('scenario has a vehicle section: vehicle-bridge interaction is computed '
                   'offline only (ved-bridge passage/sweep --interaction); the live simulator '
                   'streams the exact moving-force solution: remove vehicle from the scenario')


class LiveSimulator:
    """
    The deck as a live, exact, deterministic simulation (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        Deck, dampers and model; its streaming engine computes every sample.
    settings : SimulatorSettings
    log : callable(severity, text), optional
        Where log lines go (default: nowhere).
    monotonic_ns : callable, optional
        Wall clock for the log throttles (default ``time.monotonic_ns``).
    span_start_m : float, optional
        Where this deck starts behind the entrance the axle events and descriptions are
        stamped at [m] (span k of a viaduct, :mod:`.spans`): every axle reaches it
        ``span_start_m / v`` after its stamp. Stamps move by that delay rounded to the ns
        (:func:`span_shift_ns`), the engine takes the exact delay; published peaks keep the
        passage's own first-entry stamp (at the entrance). 0: the deck starts there.
    sensor_position_m : float, optional
        A deck given by its modes (``scenario.deck``): the sensor this simulator streams
        [m along the deck] (its engine :class:`..physics.deck_streaming.DeckStreamingResponse`,
        its peaks :func:`..physics.deck_streaming.deck_window_peaks`); default the deck's
        first sensor. Not with a simply supported span.

    """

    def __init__(self, scenario: Scenario, settings: SimulatorSettings = SimulatorSettings(),
                 log: Optional[Log] = None,
                 monotonic_ns: Callable[[], int] = time.monotonic_ns,
                 span_start_m: float = 0.0,
                 sensor_position_m: Optional[float] = None) -> None:
        if scenario.vehicle is not None:
            raise ValueError(VEHICLE_REFUSAL)
        if not (math.isfinite(span_start_m) and span_start_m >= 0.0):
            raise ValueError(f'span_start_m must be >= 0 and finite, got {span_start_m!r}')
        self.span_start_m = float(span_start_m)
        self.scenario = scenario
        self.settings = settings
        self._log = log or (lambda severity, text: None)
        self._monotonic_ns = monotonic_ns
        kernels.warm_up_in_background(self._log)   # numpy path until compiled kernels load
        self.deck = scenario.deck
        if self.deck is not None:
            self.engine = DeckStreamingResponse(self.deck, sensor_position_m)
            self.sensor_position_m: Optional[float] = self.engine.sensor_position_m
            self._free_s = deck_free_vibration_s(self.deck)
            length_m = self.deck.length_m
        else:
            if sensor_position_m is not None:
                raise ValueError('sensor_position_m is for a deck given by its modes '
                                 '(scenario deck:); a simply supported span streams mid-span')
            self.engine = make_streaming_engine(scenario)
            self.sensor_position_m = None
            self._free_s = free_vibration_duration_s(self.engine.system)
            length_m = scenario.bridge.span_m
        self.system = self.engine.system           # linearised, fractional or the deck's
        self._free_ns = s_to_ns(self._free_s)
        self._period_ns = settings.period_ns
        # an axle's spread load (scenario.track) leaves the deck reach / v after the axle
        self.tracker = PassageTracker(length_m + scenario.track.reach_m,
                                      self._free_ns,
                                      settings.passage_gap_ns, settings.max_open_passages,
                                      lead_m=scenario.track.reach_m)
        self._epoch_ns: Optional[int] = None
        self._next_ns: Optional[int] = None
        self._last_now_ns: Optional[int] = None
        self._seen: set = set()
        self._seen_order: deque = deque()
        self.future_bound_ns = settings.future_bound_ns      # live: the node may change it
        self.samples_published = 0
        self.events_accepted = 0
        self.late_axles = 0
        self.max_lateness_s = 0.0
        self.rejected_events = 0
        self.duplicate_events = 0
        self.clock_resets = 0
        self.engine_failures = 0
        self.passages_published = 0
        self.partial_passages = 0
        self.shed_events = 0
        self.axle_waits = 0               # samples held for a described axle (watermark)
        self.longest_axle_wait_s = 0.0    # wall time
        self.axles_given_up = 0
        self._waiting: Optional[tuple[int, int, int]] = None   # (passage id, axle, since ns)
        self.rejections: Counter = Counter()      # by rule: load_n, speed_m_per_s, stamp, ...
        self._late_since_status = 0
        self._rejected_since_status = 0
        self._shed_since_status = 0
        # hot-path warnings (shed, duplicate, late, partial): one line a second at most
        self._throttles = {key: Throttle(NS_PER_S)
                           for key in ('shed', 'duplicate', 'late', 'partial', 'description')}

    # ------------------------------------------------------------------------------ logging

    def reject(self, rule: str, text: str) -> None:
        """Count one refused input under ``rule`` and log it (a bounded number of lines)."""
        self.rejected_events += 1
        self._rejected_since_status += 1
        self.rejections[rule] += 1
        if self._rejected_since_status <= REJECTION_LOG_LINES:
            self._log('warning', text)
        elif self._rejected_since_status == REJECTION_LOG_LINES + 1:
            self._log('warning', f'more than {REJECTION_LOG_LINES} rejected events in this '
                                 'status period: the rest are counted on /diagnostics, not logged')

    def _warn(self, key: str, text: str) -> None:
        """Log a repeating warning at most one line a second (with the count of those left out)."""
        throttle = self._throttles[key]
        if throttle.ready(self._monotonic_ns()):
            skipped = throttle.take_skipped()
            self._log('warning',
                      text + (f' ({skipped} similar line(s) left out)' if skipped else ''))

    def _shed(self, count: int, text: str) -> None:
        self.shed_events += count
        self._shed_since_status += count
        self._warn('shed', f'{text}; {self.shed_events} shed so far')

    # ------------------------------------------------------------------------------- events

    def _engine_time_s(self, when_ns: int) -> float:
        return ns_to_s(when_ns - self._epoch_ns)

    def _shift_ns(self, speed_m_per_s: float) -> int:
        """Return how much later than its stamp an axle reaches this deck, to the ns [ns]."""
        return span_shift_ns(self.span_start_m, speed_m_per_s)

    def _residual_s(self, speed_m_per_s: float) -> float:
        """Return what the ns rounding of :meth:`_shift_ns` leaves of start / v [s]."""
        if not self.span_start_m:
            return 0.0
        return self.span_start_m / speed_m_per_s - ns_to_s(self._shift_ns(speed_m_per_s))

    def _engine_entry_s(self, axle: AxleEvent) -> float:
        """Return the engine time of an axle (its stamp already on this deck) [s]."""
        return self._engine_time_s(axle.stamp_ns) + self._residual_s(axle.speed_m_per_s)

    def _start_grid(self, target_ns: int) -> None:
        """Start (or restart) the sample grid at the first grid instant >= target."""
        first = -(-target_ns // self._period_ns) * self._period_ns
        self._epoch_ns = first
        self._next_ns = first
        self.engine.reset(0.0)

    def _first_grid_target_ns(self, target_ns: int, *first_loads_ns: int) -> int:
        """
        Where the first sample grid starts: the clock, or earlier to cover a passage.

        A simulator whose first tick comes late (a busy machine starting up) still samples
        every described passage (and the first axle) from before its first load, at most
        ``max_catch_up_ns`` back: its streams then come later, but whole.

        """
        loads = list(first_loads_ns) + [
            self.tracker.first_load_ns(p.description.first_entry_ns, p.description.speed_m_per_s)
            for p in self.tracker.open if p.description is not None]
        earliest = min(loads, default=target_ns) - self._period_ns
        return max(min(target_ns, earliest), target_ns - self.settings.max_catch_up_ns)

    def admit_message(self, count: int, budget: int) -> bool:
        """
        Whether a message of ``count`` axles may be parsed within ``budget`` axles of work.

        Sizes are checked before anything is parsed: a message beyond the axle-count bound is
        refused (counted), one beyond the budget of this cycle is shed (counted).

        """
        try:
            admission.check_axle_count(count)
        except admission.Rejection as error:
            self.reject(error.rule, f'axle event message refused: {error}')
            return False
        if count > budget:
            self.tracker.shed(count)
            self._shed(count, f'{count} axle event(s) shed: more than {DRAIN_AXLE_BUDGET} '
                              f'queued in one cycle')
            return False
        return True

    def take_axles(self, axles: Sequence[AxleEvent], now_ns: int) -> None:
        """Admit the axles of one message (already within :meth:`admit_message`)."""
        self.tracker.listen_from(now_ns)
        for axle in axles:
            self._take_axle(axle, now_ns)

    def _take_axle(self, axle: AxleEvent, now_ns: int) -> None:
        name = axle.name
        try:
            admission.admit_axle_event(axle, now_ns, self.future_bound_ns)
        except admission.Rejection as error:
            self.reject(error.rule, f'axle event {name} rejected: {error}')
            return
        if self.span_start_m:
            axle = replace(axle, stamp_ns=axle.stamp_ns + self._shift_ns(axle.speed_m_per_s))
        key = (name, axle.stamp_ns)
        if key in self._seen:
            self.duplicate_events += 1
            self._warn('duplicate', f'duplicate axle event {name} at {axle.stamp_ns} ns ignored')
            return
        groups = self.engine.speeds_on_deck
        if axle.speed_m_per_s not in groups and len(groups) >= MAX_DECK_SPEEDS:
            self.tracker.shed(1)
            self._shed(1, f'axle event {name} shed: {len(groups)} distinct speeds on the '
                          f'deck already (bound {MAX_DECK_SPEEDS})')
            return
        passage, new = self.tracker.place(axle)
        if passage is None:
            self._shed(1, f'axle event {name} shed: {len(self.tracker.open)} passages '
                          f'open (bound max_open_passages = {self.tracker.max_open})')
            return
        self._remember(key)
        if self._epoch_ns is None:
            self._start_grid(self._first_grid_target_ns(
                now_ns - self.settings.latency_budget_ns,
                self.tracker.first_load_ns(axle.stamp_ns, axle.speed_m_per_s)))
        try:
            late = self.engine.add_axle(self._engine_entry_s(axle), axle.load_n,
                                        axle.speed_m_per_s)
        except (KeyError, ValueError) as error:
            self._engine_failure(f'adding axle {name}', error)
            return
        self.events_accepted += 1
        if late and self.samples_published:
            lateness_s = self.engine.time_s - self._engine_time_s(axle.stamp_ns)
            self.late_axles += 1
            self._late_since_status += 1
            self.max_lateness_s = max(self.max_lateness_s, lateness_s)
            self._warn(
                'late',
                f'axle event {name} arrived {lateness_s:.3f} s after its samples were '
                f'published (latency budget {ns_to_s(self.settings.latency_budget_ns):g} s): '
                f'superposed exactly from now on; {self.late_axles} late so far')
        if new:
            passage.context = self.engine.snapshot()
        self.tracker.add(passage, axle)

    def _remember(self, key) -> None:
        self._seen.add(key)
        self._seen_order.append(key)
        if len(self._seen_order) > DUPLICATE_MEMORY:
            self._seen.discard(self._seen_order.popleft())

    def admit_description_size(self, count: int) -> bool:
        """Whether a description of ``count`` axles may be parsed (refused: a warning)."""
        try:
            admission.check_axle_count(count, 'axles in a passage description')
        except admission.Rejection as error:
            self.description_refused(f'passage description ignored: {error}')
            return False
        return True

    def description_refused(self, text: str) -> None:
        """Report a description that could not be read (throttled warning, one line a second)."""
        self._warn('description', text)

    def take_description(self, description: PassageDescription, now_ns: int) -> None:
        """Take a passage description, admitted here (refused: a throttled warning)."""
        try:
            admission.admit_description(description)
        except ValueError as error:
            self.description_refused(f'passage description ignored: {error}')
            return
        if self.span_start_m:
            description = replace(description, first_entry_ns=description.first_entry_ns
                                  + self._shift_ns(description.speed_m_per_s))
        self.tracker.listen_from(now_ns)
        train, first_entry_ns = description.train_name, description.first_entry_ns
        outcome = self.tracker.describe(description)
        if outcome.startswith('shed'):
            self._warn('description',
                       f'passage description of {train} at {first_entry_ns} ns not tracked '
                       f'({outcome}); {self.tracker.shed_descriptions} shed so far')
        elif outcome.startswith('ended'):
            self._log('info', f'passage {train} at {first_entry_ns} ns ignored: it {outcome}')

    # ------------------------------------------------------------------------------ samples

    def tick(self, now_ns: int) -> Tick:
        """Return the samples due at ``now_ns`` (the clock) and the passages closed meanwhile."""
        if now_ns <= 0:
            return Tick((), ())
        self.tracker.listen_from(now_ns)
        if self._last_now_ns is not None and now_ns < self._last_now_ns:
            self._clock_reset(now_ns)
        self._last_now_ns = now_ns
        target_ns = now_ns - self.settings.latency_budget_ns
        if self._next_ns is None:
            self._start_grid(self._first_grid_target_ns(target_ns))
        held = self.tracker.hold()
        if target_ns - self._next_ns > self.settings.max_catch_up_ns and (
                held is None or held.until_ns > target_ns):
            skipped = ns_to_s(target_ns - self._next_ns)
            self._log('warning',
                      f'clock jumped {skipped:.3f} s forward: resuming samples at the clock')
            self._next_ns = -(-target_ns // self._period_ns) * self._period_ns
        samples: list[Sample] = []
        reports: list[PassagePeaksReport] = []
        next_close = self.tracker.next_close_ns()
        hold = self._watermark()
        while self._next_ns <= target_ns:
            sample_ns = self._next_ns
            if hold is not None and sample_ns >= hold.until_ns:
                if not self._wait_expired(hold):
                    break                 # this sample waits for the axle
                hold = self._watermark()
                continue
            if next_close is not None and next_close < sample_ns:
                reports += self._close_passages(sample_ns)
                next_close = self.tracker.next_close_ns()
            try:
                w, _, a = self.engine.evaluate(self._engine_time_s(sample_ns))
            except (KeyError, ValueError) as error:
                self._engine_failure(f'evaluating at {sample_ns} ns', error)
                w, _, a = self.engine.evaluate(self._engine_time_s(sample_ns))
            samples.append(Sample(sample_ns, w, a))
            self.samples_published += 1
            self._next_ns = sample_ns + self._period_ns
        if next_close is not None and next_close < self._next_ns:
            reports += self._close_passages(self._next_ns)
        return Tick(tuple(samples), tuple(reports))

    def _watermark(self) -> Optional[Hold]:
        """Return the axle the samples must wait for now; end the record of a wait that is over."""
        hold = self.tracker.hold()
        waiting = self._waiting
        if waiting is not None and (hold is None or
                                    (id(hold.passage), hold.axle_index) != waiting[:2]):
            waited_s = ns_to_s(self._monotonic_ns() - waiting[2])
            self.longest_axle_wait_s = max(self.longest_axle_wait_s, waited_s)
            self._waiting = None
        return hold

    def _wait_expired(self, hold: Hold) -> bool:
        """
        Whether the wait for the held axle is over (then it is given up, with the reason).

        The wait is wall time from the first sample that had to wait for it: on simulated
        time a loaded machine delivers the axle later in wall time, never at another stamp.

        """
        now = self._monotonic_ns()
        key = (id(hold.passage), hold.axle_index)
        if self._waiting is None or self._waiting[:2] != key:
            self._waiting = (*key, now)
            self.axle_waits += 1
            return False
        waited_ns = now - self._waiting[2]
        if waited_ns <= self.settings.max_axle_wait_ns:
            return False
        d = hold.passage.description
        limit_s = ns_to_s(self.settings.max_axle_wait_ns)
        reason = (f'axle {hold.axle_index} of {d.n_axles} not received within '
                  f'max_axle_wait_s = {limit_s:g} s (wall time) of its samples: the train '
                  f'stopped or its events were lost')
        self.tracker.give_up(hold, reason)
        self.axles_given_up += 1
        self.longest_axle_wait_s = max(self.longest_axle_wait_s, ns_to_s(waited_ns))
        self._waiting = None
        self._log('warning', f'passage {d.train} at {d.first_entry_ns} ns: {reason}; samples '
                             f'go on without it')
        return True

    def _engine_failure(self, what: str, error: Exception) -> None:
        """Handle an engine failure: restart it at rest from the next sample, loudly, and go on."""
        self.engine_failures += 1
        self._log('error', f'engine failed {what} ({type(error).__name__}: {error}): deck '
                           f'state reset at rest; {self.engine_failures} failure(s) so far')
        self._epoch_ns = self._next_ns
        self.engine.reset(0.0)
        self.tracker.engine_reset()        # its engine times are gone: peaks as if at rest

    def _clock_reset(self, now_ns: int) -> None:
        self.clock_resets += 1
        self._log('warning',
                  f'clock went back from {ns_to_s(self._last_now_ns):.6f} s to '
                  f'{ns_to_s(now_ns):.6f} s: '
                  f'deck state reset, {len(self.tracker.open)} open passage(s) dropped')
        self.tracker.clear()
        self.tracker.listen_from(now_ns)
        self._seen.clear()
        self._seen_order.clear()
        self._start_grid(now_ns - self.settings.latency_budget_ns)

    def _close_passages(self, before_ns: int) -> list[PassagePeaksReport]:
        reports = []
        for passage in self.tracker.due(before_ns):
            if not passage.axles and passage.description is None:
                continue                     # opened for an axle the engine then refused
            report = self._exact_peaks(passage)
            reports.append(report)
            self.passages_published += 1
            p = report.peaks
            text = (f'passage {report.train} at {report.speed_kmh:.1f} km/h '
                    f'({passage.axles_seen} axles): peak acceleration '
                    f'{p.peak_acceleration_m_per_s2:.4f} m/s^2, peak displacement '
                    f'{1e3 * p.peak_displacement_m:.3f} mm')
            if report.complete:
                self._log('info', text)
            else:
                self.partial_passages += 1
                self._warn('partial', f'partial {text} ({report.incomplete_reason})')
        return reports

    def _exact_peaks(self, passage: TrackedPassage) -> PassagePeaksReport:
        """
        Compute the library's exact peaks of the passage window, times moved to ROS time.

        With the engine snapshot taken at the passage's first axle, the window (first entry to
        the last exit plus the free-vibration duration) includes whatever still rang on the
        deck (:func:`..physics.streaming.window_peaks`); without one (after an engine reset)
        the deck is taken at rest. A passage of which no axle arrived has zero peaks (partial).

        """
        reason = passage.incomplete_reason(self.tracker.listening_since_ns)
        expected = passage.axles_expected
        first_ns = passage.first_entry_ns
        if self.span_start_m:          # the passage's stamp at the entrance, as described
            d = passage.description
            first_ns -= self._shift_ns(d.speed_m_per_s if d is not None
                                       else min(passage.axles, key=lambda e: e.stamp_ns
                                                ).speed_m_per_s)
        if not passage.axles:
            d = passage.description
            t = ns_to_s(first_ns)
            return PassagePeaksReport(passage.train, m_per_s_to_kmh(d.speed_m_per_s), first_ns,
                                      PassagePeaks(0.0, t, 0.0, 0.0, t, 0.0), 0, expected,
                                      reason)
        events = sorted(passage.axles, key=lambda e: (e.stamp_ns, e.axle_index))
        speed = events[0].speed_m_per_s
        system = self.system
        if passage.context is not None:
            later = [(self._engine_entry_s(e), e.load_n, e.speed_m_per_s)
                     for e in passage.axles[1:]]            # the first is in the snapshot
            end_s = self._engine_time_s(passage.last_exit_ns) + self._free_s
            lead_s = self.scenario.track.reach_m / events[0].speed_m_per_s
            if self.deck is not None:
                peaks = deck_window_peaks(self.deck, passage.context, later, end_s,
                                          from_time_s=self._engine_entry_s(events[0]),
                                          sensor_position_m=self.sensor_position_m)
            else:
                peaks = window_peaks(system, passage.context, later, end_s,
                                     from_time_s=self._engine_entry_s(events[0]) - lead_s,
                                     track=self.scenario.track)
            to_ros_s = ns_to_s(self._epoch_ns)
        else:
            if any(abs(e.speed_m_per_s - speed) > 1e-9 * speed for e in events):
                self._log('warning',
                          f'passage {passage.train}: axle speeds differ; exact peaks use the '
                          f'first axle speed {speed:.4f} m/s with the axles at their stamped '
                          f'entry instants')
            offsets = np.array([ns_to_s(e.stamp_ns - events[0].stamp_ns) for e in events]) * speed
            train = self.scenario.deck_loads(
                Train(passage.train, offsets, [e.load_n for e in events]))
            peaks = (passage_peaks(system, train, speed) if self.deck is None else
                     deck_passage_peaks(self.deck, train, speed, self.sensor_position_m))
            # t = 0 of the library is the first spread load reaching the span
            to_ros_s = (ns_to_s(events[0].stamp_ns) - self.scenario.track.reach_m / speed
                        + self._residual_s(speed))
        shifted = PassagePeaks(
            peaks.peak_acceleration_m_per_s2, to_ros_s + peaks.time_of_peak_acceleration_s,
            peaks.displacement_at_peak_acceleration_m, peaks.peak_displacement_m,
            to_ros_s + peaks.time_of_peak_displacement_s,
            peaks.acceleration_at_peak_displacement_m_per_s2)
        return PassagePeaksReport(passage.train, m_per_s_to_kmh(speed), first_ns, shifted,
                                  passage.axles_seen, expected, reason)

    # ------------------------------------------------------------------------------- status

    def status(self) -> tuple[Level, str, tuple[tuple[str, str], ...]]:
        """
        Level, message and key-values of the engine status; starts a new status period.

        OK; WARN when late, rejected or shed events came in the period; ERROR after an engine
        failure. Numbers as text at full precision ('nan' when unknown).

        """
        problems = (self._late_since_status + self._rejected_since_status
                    + self._shed_since_status)
        level = Level.ERROR if self.engine_failures else Level.WARN if problems else Level.OK
        message = (f'{self._late_since_status} late, {self._rejected_since_status} rejected, '
                   f'{self._shed_since_status} shed event(s) in the last period'
                   if problems else 'running')
        self._late_since_status = 0
        self._rejected_since_status = 0
        self._shed_since_status = 0
        by_rule = ', '.join(f'{rule} {n}' for rule, n in sorted(self.rejections.items()))

        values = (
            ('Samples published', str(self.samples_published)),
            ('Axle events accepted', str(self.events_accepted)),
            ('Late axles', str(self.late_axles)),
            ('Largest lateness (s)', number(self.max_lateness_s)),
            ('Rejected events', str(self.rejected_events)),
            ('Duplicate events', str(self.duplicate_events)),
            ('Clock resets', str(self.clock_resets)),
            ('Engine failures', str(self.engine_failures)),
            ('Rejected events by rule', by_rule or 'none'),
            ('Shed events', str(self.shed_events)),
            ('Shed descriptions', str(self.tracker.shed_descriptions)),
            ('Open passages', str(len(self.tracker.open))),
            ('Passages', str(self.passages_published)),
            ('Partial passages', str(self.partial_passages)),
            ('Axle waits', str(self.axle_waits)),
            ('Longest axle wait (s)', number(self.longest_axle_wait_s)),
            ('Axles given up', str(self.axles_given_up)),
            ('Output rate (Hz)', number(self.settings.output_rate_hz)),
            ('Latency budget (s)', number(ns_to_s(self.settings.latency_budget_ns))),
        )
        return level, message, values


__all__ = ['DRAIN_AXLE_BUDGET', 'LiveSimulator', 'MAX_DECK_SPEEDS', 'SimulatorSettings',
           'Tick']
