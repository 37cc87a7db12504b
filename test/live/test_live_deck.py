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
A continuous deck in the live layer without ROS: a simulator and a monitor per sensor (span).

The three-span deck of config/deck_three_span_live.yaml: each sensor's samples against the
offline exact solver of any deck (physics/deck_solver.py) to 1e-10, its exact peaks against
deck_batch_peaks; each span judged with its own limits (3.5 m/s^2 ballasted, L_k / 600) and
the deck's n0; the passage's verdict a pass only when every span passes.
"""

import numpy as np
import pytest

from ved_bridge_sim.contract.records import PassageDescription
from ved_bridge_sim.live.monitor import MonitorSettings
from ved_bridge_sim.live.simulator import LiveSimulator, SimulatorSettings
from ved_bridge_sim.live.spans import span_count, ViaductMonitor, ViaductSimulator
from ved_bridge_sim.physics.deck_solver import deck_batch_peaks, deck_time_history
from ved_bridge_sim.physics.scenario import load_scenario, paper_scenario
from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.physics.units import kmh_to_m_per_s

S = 1_000_000_000
FIRST_NS = 10 * S
SCENARIO = 'config/deck_three_span_live.yaml'


class Wall:
    """A wall clock the test moves [ns]."""

    def __init__(self) -> None:
        self.now_ns = 0

    def __call__(self) -> int:
        return self.now_ns


def run(scenario, train, speed, until_ns, describe=True, axles_sent=None):
    """
    Drive the simulators and monitors of every span as the clock passes the axles.

    ``axles_sent``: only the first so many axle events come (a train that stops).
    """
    wall = Wall()
    sim = ViaductSimulator(scenario, SimulatorSettings(output_rate_hz=200.0), None, wall)
    mon = ViaductMonitor(scenario, MonitorSettings(), wall)
    n = sim.n_spans
    description = PassageDescription(train, FIRST_NS, speed)
    pending = description.axle_events()[:axles_sent]
    samples = {k: [] for k in range(1, n + 1)}
    reports = {k: [] for k in range(1, n + 1)}
    span_verdicts, passage_verdicts = [], []

    def take(judged):
        span_verdicts.extend(judged.spans)
        passage_verdicts.extend(judged.passages)

    now = FIRST_NS - S
    if describe:
        sim.take_description(description, now)
    take(mon.on_passage(description, now))
    while now <= until_ns:
        due = [a for a in pending if a.stamp_ns <= now]
        pending = [a for a in pending if a.stamp_ns > now]
        if due:
            sim.take_axles(due, now)
        wall.now_ns = now
        for k, tick in enumerate(sim.tick(now), start=1):
            samples[k] += tick.samples
            reports[k] += tick.reports
            for sample in tick.samples:
                mon.on_acceleration(k, sample.stamp_ns, sample.acceleration_m_per_s2, now)
                mon.on_displacement(k, sample.stamp_ns, sample.displacement_m, now)
            take(mon.take_pending())
            for report in tick.reports:
                take(mon.on_exact_peaks(k, report, now))
        take(mon.check(now))
        now += 10_000_000
    wall.now_ns = now + 11 * S
    take(mon.check(now))
    return sim, mon, samples, reports, span_verdicts, passage_verdicts


def stamped(train, speed):
    """Return the train with its axles where their ns entry stamps put them (as live)."""
    d = PassageDescription(train, FIRST_NS, speed)
    return Train(train.name, np.array([(a.stamp_ns - FIRST_NS) / S for a in d.axle_events()])
                 * speed, train.axle_loads_n)


@pytest.mark.slow
@pytest.mark.parametrize('train_name, speed_kmh', [('A1', 360.0), ('A3', 340.0)])
def test_each_span_streams_peaks_and_verdicts_are_the_offline_deck(train_name, speed_kmh):
    scenario = load_scenario(SCENARIO)
    deck = scenario.deck
    train, speed = hslm_a(train_name), kmh_to_m_per_s(speed_kmh)
    end_ns = FIRST_NS + int(((train.axle_offsets_m[-1] + deck.length_m) / speed + 1.0) * S)
    sim, mon, samples, reports, span_verdicts, passage_verdicts = run(scenario, train, speed,
                                                                      end_ns)
    assert sim.n_spans == mon.n_spans == span_count(scenario) == 3
    offline = stamped(train, speed)
    batch = deck_batch_peaks(deck, [offline], [speed])
    outcomes = {}
    for k in (1, 2, 3):
        stamps = np.array([s.stamp_ns for s in samples[k]])
        t = (stamps - FIRST_NS) / S
        history = deck_time_history(deck, offline, speed, t)
        for field in ('displacement_m', 'acceleration_m_per_s2'):
            got = np.array([getattr(s, field) for s in samples[k]])
            want = getattr(history, field)[:, k - 1]
            assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want)), (k, field)
        (report,) = reports[k]
        assert report.complete and report.first_entry_ns == FIRST_NS
        a_max = batch.peak_acceleration_m_per_s2[0, 0, k - 1]
        w_max = batch.peak_displacement_m[0, 0, k - 1]
        assert report.peaks.peak_acceleration_m_per_s2 == pytest.approx(a_max, rel=1e-9)
        assert report.peaks.peak_displacement_m == pytest.approx(w_max, rel=1e-9)
        assert report.peaks.time_of_peak_acceleration_s == pytest.approx(
            FIRST_NS / S + batch.time_of_peak_acceleration_s[0, 0, k - 1], abs=1e-9)
        # span k judged with its own limits: 3.5 m/s^2 (EN 1990 A2.4.4.2.1(4)P) and L_k / 600
        ((_, verdict),) = [(j, r) for j, r in span_verdicts if j == k]
        v = verdict.verdict
        span_m = (20.0, 25.0, 20.0)[k - 1]
        assert v.displacement_limit_m == pytest.approx(span_m / 600.0, rel=1e-15)
        assert v.acceleration_limit_m_per_s2 == 3.5
        assert v.peak_acceleration_m_per_s2 == pytest.approx(a_max, rel=1e-9)
        outcomes[k] = v.outcome
        assert v.outcome == ('pass' if a_max <= 3.5 and w_max <= span_m / 600.0 else 'fail')
    settings = [m.settings for m in mon.monitors]
    assert all(s.first_frequency_hz == deck.frequencies_hz[0] for s in settings)
    assert all(s.third_frequency_hz == deck.frequencies_hz[2] for s in settings)
    ((governing, combined),) = passage_verdicts
    assert combined.verdict.outcome == ('pass' if set(outcomes.values()) == {'pass'}
                                        else 'fail')
    assert outcomes[governing] == combined.verdict.outcome
    if train_name == 'A3':
        # HSLM-A3 at 340 km/h: the side spans (about 4.0 m/s^2) fail, the main span passes,
        # the passage fails on the span of the highest utilisation
        assert outcomes == {1: 'fail', 2: 'pass', 3: 'fail'}
        assert combined.verdict.outcome == 'fail' and governing in (1, 3)
    else:
        assert combined.verdict.outcome == 'pass'


@pytest.mark.slow
def test_late_axles_of_no_description_are_superposed_exactly_on_every_span():
    # no description: axles delivered 0.3 s after their stamps are late (their samples
    # already published); samples after the last delivery are the offline deck exactly
    scenario = load_scenario(SCENARIO)
    deck = scenario.deck
    train, speed = Train('short', [0.0, 3.0, 17.0, 20.0], [1.7e5] * 4), 50.0
    wall = Wall()
    sim = ViaductSimulator(scenario, SimulatorSettings(output_rate_hz=200.0), None, wall)
    axles = PassageDescription(train, FIRST_NS, speed).axle_events()
    samples = {k: [] for k in (1, 2, 3)}
    now = FIRST_NS
    sim.take_axles(axles[:1], now)
    delivered = 1
    while now <= FIRST_NS + 3 * S:
        if delivered < len(axles) and axles[delivered].stamp_ns + 300_000_000 <= now:
            sim.take_axles([axles[delivered]], now)
            delivered += 1
        wall.now_ns = now
        for k, tick in enumerate(sim.tick(now), start=1):
            samples[k] += tick.samples
        now += 10_000_000
    assert all(s.late_axles == 3 for s in sim.spans)
    last_ns = axles[-1].stamp_ns + 300_000_000
    for k in (1, 2, 3):
        after = [s for s in samples[k] if s.stamp_ns > last_ns]
        t = (np.array([s.stamp_ns for s in after]) - FIRST_NS) / S
        want = deck_time_history(deck, stamped(train, speed), speed, t).acceleration_m_per_s2
        got = np.array([s.acceleration_m_per_s2 for s in after])
        assert after and np.max(np.abs(got - want[:, k - 1])) <= 1e-10 * np.max(
            np.abs(want[:, k - 1]))


def test_a_deck_scenario_runs_a_simulator_and_monitor_per_sensor():
    scenario = load_scenario(SCENARIO)
    sim = ViaductSimulator(scenario)
    mon = ViaductMonitor(scenario, MonitorSettings())
    assert [s.sensor_position_m for s in sim.spans] == [10.0, 32.5, 55.0]
    assert all(s.span_start_m == 0.0 and s.tracker is not None for s in sim.spans)
    assert [m.settings.span_m for m in mon.monitors] == [20.0, 25.0, 20.0]
    assert all(m.settings.window_length_m == 65.0 for m in mon.monitors)
    assert [m.limits.displacement_limit_m for m in mon.monitors] == pytest.approx(
        [20.0 / 600.0, 25.0 / 600.0, 20.0 / 600.0], rel=1e-15)
    with pytest.raises(ValueError, match='sensor_position_m is for a deck'):
        LiveSimulator(paper_scenario('paper_bridge_1'), sensor_position_m=10.0)
    one = paper_scenario('paper_bridge_1')
    assert span_count(one) == 1
    assert ViaductMonitor(one, MonitorSettings()).monitors[0].settings.window_length_m == 0.0


@pytest.mark.slow
def test_an_fe_export_deck_streams_each_sensor_exactly():
    # the FE export example (2 x 20 m, 40 pieces: 41 crossings per axle) through the live
    # layer: each sensor's samples and exact peaks against the offline deck solver
    from ved_bridge_sim.physics.scenario import scenario_from_mapping

    scenario = scenario_from_mapping({'deck': 'fe_export_example/deck.yaml'}, 'fe live')
    deck = scenario.deck
    train, speed = Train('four', [0.0, 3.0, 17.0, 20.0], [1.7e5] * 4), 70.0
    end_ns = FIRST_NS + int(((20.0 + deck.length_m) / speed + 0.5) * S)
    sim, mon, samples, reports, span_verdicts, passage_verdicts = run(scenario, train, speed,
                                                                      end_ns)
    assert sim.n_spans == 2 and [m.settings.span_m for m in mon.monitors] == [20.0, 20.0]
    offline = stamped(train, speed)
    batch = deck_batch_peaks(deck, [offline], [speed])
    for k in (1, 2):
        t = (np.array([s.stamp_ns for s in samples[k]]) - FIRST_NS) / S
        want = deck_time_history(deck, offline, speed, t).acceleration_m_per_s2[:, k - 1]
        got = np.array([s.acceleration_m_per_s2 for s in samples[k]])
        assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want))
        (report,) = reports[k]
        assert report.peaks.peak_acceleration_m_per_s2 == pytest.approx(
            batch.peak_acceleration_m_per_s2[0, 0, k - 1], rel=1e-9)
    assert len(span_verdicts) == 2 and len(passage_verdicts) == 1


@pytest.mark.parametrize('whole_deck', [True, False])
def test_a_span_of_the_deck_is_watched_while_any_axle_is_on_the_deck(whole_deck):
    # judged on its streams (no exact peaks): span 1 (20 m) of the 65 m deck still rings
    # while the last axle is on span 3, so a 4 m/s^2 sample then counts in span 1's verdict;
    # a window of span 1 alone (what a simply supported span would have) would miss it
    from dataclasses import replace

    from ved_bridge_sim.live.monitor import LiveMonitor

    scenario = load_scenario(SCENARIO)
    (settings, _, _) = ViaductMonitor.span_settings(scenario,
                                                    MonitorSettings(use_exact_peaks=False))
    assert settings.span_m == 20.0 and settings.window_length_m == 65.0
    if not whole_deck:
        settings = replace(settings, window_length_m=0.0)
    wall = Wall()
    monitor = LiveMonitor(settings, wall)
    train, speed = Train('four', [0.0, 3.0, 17.0, 20.0], [1.7e5] * 4), 50.0
    description = PassageDescription(train, FIRST_NS, speed)
    verdicts = list(monitor.on_passage(description, FIRST_NS))
    for axle in description.axle_events():
        assert monitor.on_axle_event(axle) is None
    # the last axle leaves span 1 at (20 + 20) / v = 0.8 s, the deck at (20 + 65) / v = 1.7 s
    spike_ns = FIRST_NS + int(1.2 * S)
    period_ns = S // 200
    for stamp in range(FIRST_NS, FIRST_NS + 3 * S, period_ns):
        wall.now_ns = stamp
        value = 4.0 if stamp == spike_ns else 0.1
        monitor.on_acceleration(stamp, value, stamp)
        monitor.on_displacement(stamp, 1e-3, stamp)
        verdicts += monitor.take_pending()
        verdicts += monitor.check(stamp)
    (report,) = verdicts
    v = report.verdict
    assert v.complete
    assert v.peak_acceleration_m_per_s2 == (4.0 if whole_deck else 0.1)
    assert v.outcome == ('fail' if whole_deck else 'pass')


def test_a_train_that_stops_on_the_deck_is_incomplete_on_every_span_never_a_pass():
    # HSLM-A1 at 160 km/h (every span passes when the whole train crosses): the first 20
    # of its 50 axles come, then none (the train stopped on the deck, or its detector died)
    scenario = load_scenario(SCENARIO)
    train, speed = hslm_a('A1'), kmh_to_m_per_s(160.0)
    whole = run(scenario, train, speed, FIRST_NS + 12 * S)
    assert [v.verdict.outcome for _, v in whole[5]] == ['pass']
    _, _, _, _, spans, passages = run(scenario, train, speed, FIRST_NS + 12 * S, axles_sent=20)
    assert passages, 'the stopped passage was never judged'
    assert all(v.verdict.outcome != 'pass' for _, v in spans + passages)
    (_, passage), = passages
    assert passage.verdict.outcome == 'incomplete' and not passage.verdict.complete
    assert passage.verdict.incomplete_reason
