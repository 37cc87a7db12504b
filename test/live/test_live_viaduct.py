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
A viaduct in the live layer without ROS (live/spans.py): a simulator and a monitor per span.

Each span's samples and exact peaks against the offline viaduct (physics/viaduct.py) to
1e-12; each span judged against its own limits; a span whose peaks or stream stop makes the
passage incomplete with that span named. No node, no spinning.
"""

import numpy as np
import pytest

from ved_bridge_sim.contract.records import PassageDescription
from ved_bridge_sim.live.monitor import MonitorSettings
from ved_bridge_sim.live.simulator import SimulatorSettings
from ved_bridge_sim.live.spans import combine_span_verdicts, ViaductMonitor, ViaductSimulator
from ved_bridge_sim.physics.compliance import deck_limits
from ved_bridge_sim.physics.scenario import load_scenario, paper_scenario
from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.physics.units import kmh_to_m_per_s
from ved_bridge_sim.physics.viaduct import viaduct_peaks, viaduct_time_histories

S = 1_000_000_000
FIRST_NS = 10 * S
SPEED = kmh_to_m_per_s(286.5)          # bridge 1's first resonance under HSLM-A8


class Wall:
    """A wall clock the test moves [ns]."""

    def __init__(self) -> None:
        self.now_ns = 0

    def __call__(self) -> int:
        return self.now_ns


def run(train, until_ns, settings=MonitorSettings(), drop_peaks=(), stream_stops=None,
        axle_events=False):
    """
    Drive simulator and monitor of the three-span viaduct as the clock passes the axles.

    ``drop_peaks``: spans whose exact peaks never reach the monitor; ``stream_stops``:
    {span: stamp [ns]} after which that span's samples are lost.
    """
    scenario = load_scenario('config/viaduct_three_spans.yaml')
    wall = Wall()
    sim = ViaductSimulator(scenario, SimulatorSettings(output_rate_hz=200.0), None, wall)
    mon = ViaductMonitor(scenario, settings, wall)
    description = PassageDescription(train, FIRST_NS, SPEED)
    pending = description.axle_events()
    stream_stops = stream_stops or {}
    samples = {k: [] for k in (1, 2, 3)}
    reports = {k: [] for k in (1, 2, 3)}
    span_verdicts, passage_verdicts = [], []

    def take(judged):
        span_verdicts.extend(judged.spans)
        passage_verdicts.extend(judged.passages)

    now = FIRST_NS - S
    sim.take_description(description, now)
    take(mon.on_passage(description, now))
    while now <= until_ns:
        due = [a for a in pending if a.stamp_ns <= now]
        pending = [a for a in pending if a.stamp_ns > now]
        if due:
            sim.take_axles(due, now)
            if axle_events:
                for a in due:
                    mon.on_axle_event(a)
        wall.now_ns = now
        for k, tick in enumerate(sim.tick(now), start=1):
            samples[k] += tick.samples
            reports[k] += tick.reports
            for sample in tick.samples:
                if sample.stamp_ns <= stream_stops.get(k, until_ns):
                    mon.on_acceleration(k, sample.stamp_ns, sample.acceleration_m_per_s2, now)
                    mon.on_displacement(k, sample.stamp_ns, sample.displacement_m, now)
            take(mon.take_pending())
            if k not in drop_peaks:
                for report in tick.reports:
                    take(mon.on_exact_peaks(k, report, now))
        take(mon.check(now))
        now += 10_000_000
    # the wall time runs on past the window end: peaks that did not come are given up
    wall.now_ns = now + 11 * S
    take(mon.check(now))
    return scenario, samples, reports, span_verdicts, passage_verdicts


def stamped(train):
    """Return the train with its axles where their ns entry stamps put them (as live)."""
    d = PassageDescription(train, FIRST_NS, SPEED)
    return Train(train.name, np.array([(a.stamp_ns - FIRST_NS) / S for a in d.axle_events()])
                 * SPEED, train.axle_loads_n)


@pytest.mark.slow
def test_each_span_streams_and_peaks_are_the_offline_viaduct():
    train = hslm_a('A8')
    scenario, samples, reports, span_verdicts, passage_verdicts = run(train, FIRST_NS + 13 * S)
    offline_train = stamped(train)
    peaks = viaduct_peaks(scenario.viaduct, offline_train, SPEED)
    for k in (1, 2, 3):
        stamps = np.array([s.stamp_ns for s in samples[k]])
        t = (stamps - FIRST_NS) / S
        (history,) = viaduct_time_histories(scenario.viaduct, offline_train, SPEED, t)[k - 1:k]
        for field in ('displacement_m', 'acceleration_m_per_s2'):
            got = np.array([getattr(s, field) for s in samples[k]])
            want = getattr(history, field)
            assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want)), (k, field)
        # span k is at rest until the first axle reaches it, start_k / v after the entrance
        start_s = scenario.span_starts_m[k - 1] / SPEED
        quiet = t < start_s
        assert quiet.sum() > 50 * (k > 1) and np.all(
            np.array([s.acceleration_m_per_s2 for s in samples[k]])[quiet] == 0.0)
        (report,) = reports[k]
        assert report.complete and report.first_entry_ns == FIRST_NS
        p = peaks[k - 1]
        assert report.peaks.peak_acceleration_m_per_s2 == pytest.approx(
            p.peak_acceleration_m_per_s2, rel=1e-12)
        assert report.peaks.peak_displacement_m == pytest.approx(p.peak_displacement_m,
                                                                 rel=1e-12)
        assert report.peaks.time_of_peak_acceleration_s == pytest.approx(
            FIRST_NS / S + p.time_of_peak_acceleration_s, abs=1e-9)
    # each span against its own limits: 3.5 m/s^2 and its own L / 600
    outcomes = {}
    for k, report in span_verdicts:
        span = scenario.spans[k - 1]
        limits = deck_limits('ballasted', span.bridge.span_m)
        v = report.verdict
        assert v.displacement_limit_m == pytest.approx(span.bridge.span_m / 600.0, rel=1e-15)
        assert v.peak_acceleration_m_per_s2 == reports[k][0].peaks.peak_acceleration_m_per_s2
        want = ('pass' if peaks[k - 1].peak_acceleration_m_per_s2 <= 3.5
                and peaks[k - 1].peak_displacement_m <= limits.displacement_limit_m else 'fail')
        outcomes[k] = v.outcome
        assert v.outcome == want and report.first_entry_ns == FIRST_NS
    # bridge 1 with its VEDs passes at its resonance, bridge 1 without them (span 3) does not
    assert outcomes[1] == 'pass' and outcomes[3] == 'fail'
    ((governing, combined),) = passage_verdicts
    assert governing == 3
    assert combined.verdict.outcome == 'fail' and combined.first_entry_ns == FIRST_NS
    assert combined.verdict.peak_acceleration_m_per_s2 == \
        reports[3][0].peaks.peak_acceleration_m_per_s2


@pytest.mark.slow
def test_a_span_whose_peaks_do_not_come_makes_the_passage_incomplete_naming_it():
    train = hslm_a('A1')
    _, _, _, span_verdicts, passage_verdicts = run(train, FIRST_NS + 12 * S, drop_peaks=(2,))
    by_span = {k: r.verdict for k, r in span_verdicts}
    assert by_span[2].outcome == 'incomplete'
    assert 'exact peaks not received' in by_span[2].incomplete_reason
    ((_, combined),) = passage_verdicts
    assert combined.verdict.outcome in ('incomplete', 'fail')
    assert combined.verdict.incomplete_reason.startswith('span 2: exact peaks not received')
    assert 'span 1' not in combined.verdict.incomplete_reason


@pytest.mark.slow
def test_a_span_whose_stream_stops_is_incomplete_on_stream_evidence():
    # without exact peaks (a real deck's sensors) span 3's streams stop 1 s after the first
    # axle reached it: that span is incomplete, named; the others are judged on their streams
    train = hslm_a('A1')
    settings = MonitorSettings(use_exact_peaks=False)
    scenario = load_scenario('config/viaduct_three_spans.yaml')
    stop_ns = FIRST_NS + int((scenario.span_starts_m[2] / SPEED + 1.0) * S)
    _, _, _, span_verdicts, passage_verdicts = run(
        train, FIRST_NS + 12 * S, settings, stream_stops={3: stop_ns}, axle_events=True)
    by_span = {k: r.verdict for k, r in span_verdicts}
    assert by_span[1].complete and by_span[2].complete, by_span
    assert by_span[3].outcome == 'incomplete'
    assert 'acceleration stream ends' in by_span[3].incomplete_reason
    ((_, combined),) = passage_verdicts
    assert combined.verdict.incomplete_reason.startswith('span 3: ')
    assert 'span 1' not in combined.verdict.incomplete_reason


def test_one_span_scenario_is_one_simulator_and_one_monitor():
    scenario = paper_scenario('paper_bridge_1', True, 'paper')
    sim = ViaductSimulator(scenario)
    mon = ViaductMonitor(scenario, MonitorSettings())
    assert sim.n_spans == 1 and sim.spans[0].span_start_m == 0.0
    (settings,) = [m.settings for m in mon.monitors]
    assert settings.span_start_m == 0.0 and settings.span_m == scenario.bridge.span_m


def test_combined_verdict_needs_every_span_to_pass():
    from ved_bridge_sim.contract.records import VerdictReport
    from ved_bridge_sim.physics.compliance import passage_verdict

    limits = deck_limits('ballasted', 30.0)

    def report(acc, reason=''):
        return VerdictReport(passage_verdict('T', 200.0, acc, 1.0, 0.001, limits, 'exact',
                                             reason), FIRST_NS)

    span, combined = combine_span_verdicts([report(1.0), report(3.0), report(2.0)])
    assert span == 2 and combined.verdict.outcome == 'pass'
    span, combined = combine_span_verdicts([report(1.0), report(4.0), report(5.0, 'x')])
    assert span == 3 and combined.verdict.outcome == 'incomplete'
    assert combined.verdict.incomplete_reason == 'span 3: x'
    assert not combined.verdict.within_limits
    span, combined = combine_span_verdicts([report(1.0, 'lost'), report(2.0)])
    assert combined.verdict.outcome == 'incomplete'
    assert combined.verdict.incomplete_reason == 'span 1: lost'


def test_span_topic_names_keep_one_deck_unchanged():
    from ved_bridge_sim import contract
    from ved_bridge_sim.contract.records import span_shift_ns

    assert contract.viaduct_topics(1) == ()
    for topic in contract.ALL_TOPICS:
        assert contract.span_topic(topic, 1) == topic
    assert contract.span_topic_name('/bridge/midspan/acceleration', 3) == \
        '/bridge/span_3/midspan/acceleration'
    assert contract.span_topic_name('/compliance/verdict', 1, keep_first=False) == \
        '/compliance/span_1/verdict'
    assert contract.span_topic_name('/peaks', 2) == '/span_2/peaks'
    names = [t.name for t in contract.viaduct_topics(3)]
    assert len(names) == len(set(names)) == 2 * 3 + 3
    assert not set(names) & {t.name for t in contract.ALL_TOPICS}
    with pytest.raises(ValueError, match='span index'):
        contract.span_topic_name('/a/b', 0)
    # 40.7 m at 79.583 m/s: 0.5114 s, to the nearest ns; 0 m: no shift at all
    assert span_shift_ns(40.7, SPEED) == round(40.7 / SPEED * 1e9)
    assert span_shift_ns(0.0, SPEED) == 0
