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
The bridge simulator without ROS (live/simulator.py), driven directly with integer-ns times.

Its samples and passage peaks against the offline solver, partial passages, refusals and the
engine status. No node, no spinning.
"""

import numpy as np
import pytest

from ved_bridge_sim.contract.records import AxleEvent as Axle, PassageDescription
from ved_bridge_sim.live.simulator import LiveSimulator, SimulatorSettings
from ved_bridge_sim.physics.compliance import Level
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks, time_history
from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.physics.units import kmh_to_m_per_s

S = 1_000_000_000
SPEED = kmh_to_m_per_s(286.5)
FIRST_NS = 10 * S


class Wall:
    """A wall clock the test moves [ns]: the simulator's wait for an axle is wall time."""

    def __init__(self) -> None:
        self.now_ns = 0

    def __call__(self) -> int:
        return self.now_ns


def _simulator(logs=None, scenario=None):
    scenario = scenario or paper_scenario('paper_bridge_1', with_dampers=True)
    log = (lambda severity, text: logs.append((severity, text))) if logs is not None else None
    wall = Wall()
    sim = LiveSimulator(scenario, SimulatorSettings(output_rate_hz=200.0), log, wall)
    sim.wall = wall
    return sim


def _describe(sim, train, now_ns):
    sim.take_description(PassageDescription(train, FIRST_NS, SPEED), now_ns)


def _axles(train, indices):
    return [Axle(train.name, k, FIRST_NS + int(round(train.axle_offsets_m[k - 1] / SPEED * S)),
                 float(train.axle_loads_n[k - 1]), SPEED) for k in indices]


def _run(sim, train, indices, until_ns, step_ns=10_000_000, delays_ns=None):
    """
    Give the axles as the clock passes their entry instants, collecting every tick's output.

    An axle comes at its entry instant plus ``delays_ns[k]`` (a loaded machine). Wall time runs
    with the clock.
    """
    delays_ns = delays_ns or {}
    pending = _axles(train, indices)
    samples, reports = [], []
    now = FIRST_NS - S
    while now <= until_ns:
        due = [a for a in pending if a.stamp_ns + delays_ns.get(a.axle_index, 0) <= now]
        pending = [a for a in pending if a not in due]
        if due:
            sim.take_axles(due, now)
        sim.wall.now_ns = now
        tick = sim.tick(now)
        samples += tick.samples
        reports += tick.reports
        now += step_ns
    return samples, reports


def test_samples_and_peaks_of_a_whole_passage_are_the_offline_solution():
    sim = _simulator()
    train = hslm_a('A8')
    _describe(sim, train, FIRST_NS - S)
    samples, reports = _run(sim, train, range(1, train.n_axles + 1), FIRST_NS + 12 * S)
    # every sample is the exact solution at its stamp, for the axles at their stamped (ns)
    # entry instants
    stamps = np.array([s.stamp_ns for s in samples])
    inside = stamps >= FIRST_NS
    stamped = Train(train.name, np.array([(a.stamp_ns - FIRST_NS) / S for a in _axles(
        train, range(1, train.n_axles + 1))]) * SPEED, train.axle_loads_n)
    exact = time_history(sim.system, stamped, SPEED, (stamps[inside] - FIRST_NS) / S)
    got = np.array([s.displacement_m for s in samples])[inside]
    assert np.max(np.abs(got - exact.displacement_m)) <= 1e-9 * np.max(np.abs(got))
    assert np.all(np.array([s.acceleration_m_per_s2 for s in samples])[~inside] == 0.0)
    (report,) = reports
    assert report.complete and (report.axles_seen, report.axles_expected) == (38, 38)
    offline = passage_peaks(sim.system, stamped, SPEED)
    assert report.peaks.peak_acceleration_m_per_s2 == pytest.approx(
        offline.peak_acceleration_m_per_s2, rel=1e-9)
    assert report.peaks.peak_displacement_m == pytest.approx(offline.peak_displacement_m,
                                                             rel=1e-9)
    assert report.peaks.time_of_peak_acceleration_s == pytest.approx(
        FIRST_NS / S + offline.time_of_peak_acceleration_s, abs=1e-6)


def test_a_passage_cut_after_13_of_38_axles_is_partial_and_says_so():
    # a publisher killed after 13 axles once gave "exact" peaks of 13 axles, judged pass
    sim = _simulator()
    train = hslm_a('A8')
    _describe(sim, train, FIRST_NS - S)
    _, reports = _run(sim, train, range(1, 14), FIRST_NS + 14 * S)
    (report,) = reports
    assert not report.complete
    assert (report.axles_seen, report.axles_expected) == (13, 38)
    assert report.incomplete_reason == (
        '13 of 38 axles seen; axle 14 of 38 not received within max_axle_wait_s = 2 s (wall '
        'time) of its samples: the train stopped or its events were lost')
    assert sim.partial_passages == 1 and sim.axles_given_up == 1


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_axles_delivered_late_give_the_same_samples_and_peaks_as_on_time(seed):
    # a loaded machine: each axle event reaches the simulator up to 1.5 s (wall) after its
    # entry instant, far beyond the 0.05 s latency budget. The old simulator superposed them
    # "from then on", so the published samples were not the exact solution (a stream peak
    # 4 % high was seen); with the watermark every sample waits for its axles
    train = hslm_a('A8')
    every = range(1, train.n_axles + 1)
    quiet = _simulator()
    _describe(quiet, train, FIRST_NS - S)
    quiet_samples, quiet_reports = _run(quiet, train, every, FIRST_NS + 14 * S)
    rng = np.random.default_rng(seed)
    delays = {k: int(rng.uniform(0.0, 1.5) * S) for k in every}
    loaded = _simulator()
    _describe(loaded, train, FIRST_NS - S)
    samples, reports = _run(loaded, train, every, FIRST_NS + 14 * S, delays_ns=delays)
    assert loaded.late_axles == 0 and loaded.axles_given_up == 0
    assert loaded.axle_waits > 0 and 0.0 < loaded.longest_axle_wait_s <= 1.5
    n = len(samples)
    assert n > 2000 and [x.stamp_ns for x in samples] == [x.stamp_ns for x in quiet_samples][:n]
    for field in ('displacement_m', 'acceleration_m_per_s2'):
        got = np.array([getattr(x, field) for x in samples])
        want = np.array([getattr(x, field) for x in quiet_samples[:n]])
        assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want)), field
    (report,), (quiet_report,) = reports, quiet_reports
    assert report.complete and report.peaks == quiet_report.peaks


def test_a_track_spread_holds_samples_from_before_the_axles_entry():
    # with sleepers and ballast an axle loads the deck reach / v before its entry stamp: the
    # watermark starts there, so late axles still leave the samples exact
    from ved_bridge_sim.physics.scenario import load_scenario
    from ved_bridge_sim.config_files import resolve_config_file

    scenario = load_scenario(resolve_config_file('bridge_2_veds_ballasted.yaml'))
    assert scenario.track.reach_m > 0.0
    train = hslm_a('A2')
    every = range(1, train.n_axles + 1)
    runs = []
    for delays in ({}, {k: S // 2 for k in every}):
        sim = _simulator(scenario=scenario)
        _describe(sim, train, FIRST_NS - S)
        runs.append(_run(sim, train, every, FIRST_NS + 12 * S, delays_ns=delays))
        assert sim.late_axles == 0
    (quiet, _), (loaded, _) = runs
    n = len(loaded)
    got = np.array([x.acceleration_m_per_s2 for x in loaded])
    want = np.array([x.acceleration_m_per_s2 for x in quiet[:n]])
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))


def test_implausible_and_duplicate_axles_are_refused_counted_and_logged():
    logs = []
    sim = _simulator(logs)
    now = FIRST_NS
    good = Axle('HSLM-A8', 1, FIRST_NS, 170e3, SPEED)
    sim.take_axles([Axle('HSLM-A8', 1, FIRST_NS, 170e3, 1e8),      # 1e8 m/s froze the node
                    Axle('HSLM-A8', 2, FIRST_NS, 1e12, SPEED),     # 1e12 N
                    good, good], now)
    assert sim.rejections == {'speed_m_per_s': 1, 'load_n': 1}
    assert (sim.events_accepted, sim.duplicate_events) == (1, 1)
    warnings = [text for severity, text in logs if severity == 'warning']
    assert any(t.startswith('axle event HSLM-A8/axle_1 rejected: speed_m_per_s') for t in warnings)
    assert any(t.startswith('axle event HSLM-A8/axle_2 rejected: load_n') for t in warnings)
    assert not sim.admit_message(20_000, 5_000)        # beyond the axle-count bound
    assert sim.rejections['axle count'] == 1
    level, message, values = sim.status()
    assert level == Level.WARN and '3 rejected' in message
    values = dict(values)
    assert values['Rejected events'] == '3' and values['Duplicate events'] == '1'
    level, message, _ = sim.status()                   # a new period: nothing came
    assert (level, message) == (Level.OK, 'running')


def test_a_clock_going_back_resets_the_deck_and_forgets_what_it_had_seen():
    sim = _simulator()
    axle = Axle('HSLM-A8', 1, FIRST_NS, 170e3, SPEED)
    sim.take_axles([axle], FIRST_NS)
    sim.tick(FIRST_NS + S)
    sim.tick(FIRST_NS - 5 * S)                         # a replay restarted, say
    assert sim.clock_resets == 1 and not sim.tracker.open
    sim.take_axles([axle], FIRST_NS - 5 * S)           # the same event again is not a duplicate
    assert sim.duplicate_events == 0 and sim.events_accepted == 2


def test_a_scenario_with_a_vehicle_is_refused_with_its_reason():
    # interaction has no bounded per-sample work (physics/interaction.py): offline only
    from dataclasses import replace

    from ved_bridge_sim.live.simulator import VEHICLE_REFUSAL
    from ved_bridge_sim.physics.interaction import ICE3_COACH

    scenario = replace(paper_scenario('paper_bridge_2', with_dampers=False), vehicle=ICE3_COACH)
    with pytest.raises(ValueError) as error:
        LiveSimulator(scenario)
    assert str(error.value) == VEHICLE_REFUSAL
    assert 'ved-bridge passage/sweep --interaction' in VEHICLE_REFUSAL


def test_a_simulator_whose_first_tick_comes_late_still_samples_the_whole_passage():
    # a busy machine: the simulator's first tick (its first clock reading) comes 2 s after
    # the first axle's entry, with the description and the first axles already queued. It
    # used to start its sample grid at that tick: the passage's first 2 s had no sample at
    # all and its first axles were superposed late
    train = hslm_a('A8')
    every = range(1, train.n_axles + 1)
    quiet = _simulator()
    _describe(quiet, train, FIRST_NS - S)
    quiet_samples, _ = _run(quiet, train, every, FIRST_NS + 12 * S)
    late = _simulator()
    _describe(late, train, FIRST_NS + 2 * S)
    first = FIRST_NS + 2 * S
    late.take_axles([a for a in _axles(train, every) if a.stamp_ns <= first], first)
    samples = []
    now = first
    pending = [a for a in _axles(train, every) if a.stamp_ns > first]
    while now <= FIRST_NS + 12 * S:
        due = [a for a in pending if a.stamp_ns <= now]
        pending = [a for a in pending if a not in due]
        if due:
            late.take_axles(due, now)
        late.wall.now_ns = now
        samples += late.tick(now).samples
        now += 10_000_000
    assert late.late_axles == 0
    assert samples[0].stamp_ns < FIRST_NS                  # from before the first load
    quiet_by_stamp = {x.stamp_ns: x for x in quiet_samples}
    common = [x for x in samples if x.stamp_ns in quiet_by_stamp]
    assert len(common) > 1900
    peak = max(abs(x.acceleration_m_per_s2) for x in quiet_samples)
    assert max(abs(x.acceleration_m_per_s2 - quiet_by_stamp[x.stamp_ns].acceleration_m_per_s2)
               for x in common) <= 1e-12 * peak
