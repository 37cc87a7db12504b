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
Live streams cut into passages without ROS (twin/stream.py).

The next train's first pulses, which reach the detectors ahead of the span while the previous
passage's free vibration is still being recorded, belong to the next passage.
"""

import re

import numpy as np
import pytest

from ved_bridge_sim.physics.stamps import check_stamps
from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS
from ved_bridge_sim.twin.stream import LATE_PULSE, PassageAssembler


def test_pulses_after_a_passage_closed_open_the_next_one():
    # before: they were refused ('pulse after its passage closed'), so the second train of a
    # campaign 5 s apart reached the twin with 12 of its 22 pulses on D1 (train 'none')
    assembler = PassageAssembler(DEFAULT_DETECTORS, quiet_s=1.0, tail_s=3.0)
    first = [0.0, 0.1, 0.2]                      # train 1 on D1 and D2
    for t in first:
        assembler.add_pulse('D1', t)
        assembler.add_pulse('D2', t + 1.0)
    times = np.arange(-1.0, 12.0, 0.005)
    handed = ready = None
    second = [4.0, 4.1]                          # train 2 reaches D1 before train 1 is ready
    for t in times:
        assembler.add_sample(float(t), 0.0)
        if handed is None:
            handed = assembler.closed_pulses()
            if handed is not None:
                assembler.set_exit(2.0)          # train 1 left the span at 2 s
        if abs(t - 4.2) < 1e-9:
            for p in second:
                assert assembler.add_pulse('D1', p)
        if ready is None:
            ready = assembler.take_ready()
    assert handed is not None and [list(x) for x in handed] == [first, [1.0, 1.1, 1.2]]
    assert ready is not None and list(ready.data.pulses_s[0]) == first    # train 1 alone
    assert assembler.rejected[LATE_PULSE] == 0
    # train 2's pulses are the open passage's now; it closes quiet_s after its last pulse
    assert [list(x) for x in assembler.closed_pulses()] == [second, []]


def test_a_late_pulse_of_the_closed_passage_is_still_refused():
    assembler = PassageAssembler(DEFAULT_DETECTORS, quiet_s=1.0, tail_s=3.0)
    assembler.add_pulse('D1', 0.0)
    assembler.add_pulse('D1', 0.5)
    for t in np.arange(-1.0, 2.0, 0.01):
        assembler.add_sample(float(t), 0.0)
    assert assembler.closed_pulses() is not None
    assert not assembler.add_pulse('D1', 0.4)     # older than the passage's last pulse
    assert assembler.rejected[LATE_PULSE] == 1


def test_the_next_trains_pulse_closes_a_passage_whose_samples_lag_behind():
    # the sample queue behind the pulse queue (a loaded executor): train 2's first pulse comes
    # before train 1's quiet period is in the samples; it must not join train 1's pulses
    assembler = PassageAssembler(DEFAULT_DETECTORS, quiet_s=2.0, tail_s=3.0)
    first = [0.0, 0.1, 0.2]
    for t in first:
        assembler.add_pulse('D1', t)
    for t in np.arange(-1.0, 0.5, 0.005):          # samples only up to 0.5 s so far
        assembler.add_sample(float(t), 0.0)
    assert assembler.closed_pulses() is None         # 2 s of quiet not yet seen, no new pulse
    assert assembler.add_pulse('D1', 9.0)           # train 2, 8.8 s after train 1's last
    handed = assembler.closed_pulses()
    assert handed is not None and [list(x) for x in handed] == [first, []]
    assembler.set_exit(2.0)
    for t in np.arange(0.5, 12.0, 0.005):
        assembler.add_sample(float(t), 0.0)
    ready = assembler.take_ready()
    assert ready is not None and list(ready.data.pulses_s[0]) == first   # train 1 alone
    # train 2's pulse is the open passage's, closed by its own quiet period
    assert [list(x) for x in assembler.closed_pulses()] == [[9.0], []]


def test_trains_that_come_while_the_caller_is_busy_stay_separate_passages():
    # the twin still busy with train 1 (its identification in the worker) while trains 2 and
    # 3 pass: three passages, not train 1 and a merged 2 + 3
    assembler = PassageAssembler(DEFAULT_DETECTORS, quiet_s=2.0, tail_s=1.0)
    trains = [[0.0, 0.1], [20.0, 20.1], [40.0, 40.1]]
    for t in trains[0]:
        assembler.add_pulse('D1', t)
    for t in np.arange(-1.0, 60.0, 0.01):
        assembler.add_sample(float(t), 0.0)
        if abs(t - 25.0) < 1e-6:
            for p in trains[1]:
                assembler.add_pulse('D1', p)
        if abs(t - 45.0) < 1e-6:
            for p in trains[2]:
                assembler.add_pulse('D1', p)
    got = []
    for _ in trains:                                 # the caller catches up only now
        handed = assembler.closed_pulses()
        assert handed is not None
        assembler.set_exit(float(handed[0][-1]) + 1.0)
        ready = assembler.take_ready()
        assert ready is not None
        got.append(list(ready.data.pulses_s[0]))
    assert got == trains
    assert assembler.closed_pulses() is None and not assembler.rejected


# ----------------------------------------------------------------------------------------
# passages from the stamps only, and the streams' faults

QUIET_S, TAIL_S, RATE_HZ = 2.0, 3.0, 200.0
TRAIN_STARTS_S = (0.0, 20.0, 40.0)


def _train_pulses(t0, axles=20, spacing_s=0.25, lag_s=1.0):
    """D1 and D2 pulses of one train: an axle every spacing_s, D2 lag_s after D1."""
    d1 = [t0 + spacing_s * k for k in range(axles)]
    return [(t, 'D1') for t in d1] + [(t + lag_s, 'D2') for t in d1]


def _run(samples, pulses, lead_s=lambda t: 0.0, exit_after_s=1.0):
    """
    Feed an assembler as a node does and collect its passages.

    ``lead_s(t)``: how far the sample stream runs ahead of the pulse stream (a pulse stamped t
    reaches the assembler only once the samples are lead_s(t) past it: a loaded executor).
    After every message the node's poll: hand the closed pulses, give the exit (last pulse +
    exit_after_s), take what is ready.
    """
    assembler = PassageAssembler(DEFAULT_DETECTORS, quiet_s=QUIET_S, tail_s=TAIL_S)
    pulses = sorted(pulses)
    out, k = [], 0

    def poll():
        handed = assembler.closed_pulses()
        if handed is not None:
            every = np.concatenate(handed)
            assembler.set_exit(float(every.max()) + exit_after_s if every.size else np.nan)
        ready = assembler.take_ready()
        if ready is not None:
            out.append(ready)

    for t, a in samples:
        while k < len(pulses) and pulses[k][0] + lead_s(pulses[k][0]) <= t:
            assembler.add_pulse(pulses[k][1], pulses[k][0])
            k += 1
            poll()
        assembler.add_sample(t, a)
        poll()
    for time_s, name in pulses[k:]:
        assembler.add_pulse(name, time_s)
    for _ in range(3):
        poll()
    return out, assembler


def _samples(t0=-1.0, t1=60.0, rate_hz=RATE_HZ):
    times = t0 + np.arange(int(round((t1 - t0) * rate_hz)) + 1) / rate_hz
    return [(float(t), float(np.sin(20.0 * t))) for t in times]


def _pulses():
    return [p for t0 in TRAIN_STARTS_S for p in _train_pulses(t0)]


def test_samples_running_ahead_of_the_pulses_never_split_a_passage():
    # a loaded node took 51 samples a round and one pulse: the samples ran more than quiet_s
    # ahead of the pulses, a train's pulses were cut in two by the samples' quiet time and the
    # demo turned 8 passages into 9-13 (trains 'none'). The passages come from the stamps:
    # three trains are three passages, whenever the pulses come
    in_order, _ = _run(_samples(), _pulses())
    assert len(in_order) == 3 and all(p.complete for p in in_order)
    assert [p.data.pulses_s[0][0] for p in in_order] == list(TRAIN_STARTS_S)
    assert [sum(x.size for x in p.data.pulses_s) for p in in_order] == [40, 40, 40]
    for lead_s in (2.5, 4.0, 7.0):
        # a steady skew of the two streams is measured and waited for: the same passages
        late, assembler = _run(_samples(), _pulses(), lead_s=lambda t: lead_s)
        assert len(late) == 3, (lead_s, [p.data.pulses_s for p in late])
        for p, q in zip(late, in_order):
            assert p.complete, p.faults
            assert all(np.array_equal(x, y) for x, y in zip(p.data.pulses_s, q.data.pulses_s))
            assert np.array_equal(p.data.time_s, q.data.time_s)
        assert assembler.skew_s == pytest.approx(lead_s, abs=0.01)


def test_a_pulse_stream_falling_behind_is_said_never_an_extra_passage():
    # the pulses stall 2.5 s (the samples go on) in the middle of train 2: those that come
    # after its pulses were final are named in it (or counted, once it is processed), and none
    # opens a passage of its own
    got, assembler = _run(_samples(), _pulses(), lead_s=lambda t: 2.5 if t > 21.0 else 0.0)
    assert len(got) == 3
    assert [p.data.pulses_s[0][0] for p in got] == list(TRAIN_STARTS_S)
    assert got[0].complete and got[2].complete, (got[0].faults, got[2].faults)
    second = got[1]
    used = sum(x.size for x in second.data.pulses_s)
    assert not second.complete and second.late_pulses > 0
    assert used + assembler.late_pulses == 40
    assert any(f'{second.late_pulses} pulse(s) came after' in f for f in second.faults)
    # train 3's pulses are whole: the late pulses of train 2 did not eat into them
    assert sum(x.size for x in got[2].data.pulses_s) == 40


def test_nan_samples_are_counted_and_make_the_passage_incomplete():
    rng = np.random.default_rng(4)
    samples = [(t, np.nan if rng.random() < 0.3 else a) for t, a in _samples(t1=25.0)]
    got, assembler = _run(samples, _pulses()[:40])
    assert len(got) == 1
    p = got[0]
    nans = sum(1 for t, a in samples if np.isnan(a)
               and p.data.time_s[0] - 1e-9 <= t <= p.data.end_time_s)
    assert p.rejected_samples == nans > 0
    assert dict(p.rejected_by_rule) == {'sample not finite': nans}
    assert not p.complete
    assert any(f.startswith('too few valid samples') for f in p.faults), p.faults
    assert assembler.samples_rejected == sum(1 for _, a in samples if np.isnan(a))


def test_a_dropout_inside_the_free_decay_is_a_named_gap():
    # the train's last pulse at 5.75 s, its exit at 6.75 s: 2 s lost from 8.0 s
    samples = [(t, a) for t, a in _samples(t1=25.0) if not 8.0 < t < 10.0]
    got, _ = _run(samples, _pulses()[:40])
    assert len(got) == 1 and not got[0].complete
    assert got[0].faults == (
        'sample stamps gap of 2 s after 8.000000 s (samples lost, or the clock stepped forward)',
        'too few valid samples: 1801 of about 2151 (84 %, at least 90 %) between -1.000 s and '
        '9.750 s'), got[0].faults
    # 1 % of the samples lost in bursts of 5 (the demo's dropouts) is not a gap
    kept = [s for k, s in enumerate(_samples(t1=25.0)) if k % 500 >= 5]
    got, _ = _run(kept, _pulses()[:40])
    assert len(got) == 1 and got[0].complete, got[0].faults


def test_an_absurd_stamp_is_refused_without_blinding_the_stream():
    # before: one sample stamped 2^31 - 1 s became the stream's latest stamp and every later
    # sample was refused as out of order: the twin was blind until restarted
    samples = _samples(t1=25.0)
    samples.insert(1000, (2.0 ** 31 - 1, 0.1))
    samples.insert(1500, (samples[1490][0], 0.1))     # and one stray sample 50 ms back
    got, assembler = _run(samples, _pulses()[:40])
    assert assembler.rejected['sample stamp far ahead of the stream'] == 1
    assert assembler.rejected['sample out of order'] == 1
    assert assembler.samples_rejected == 2 and assembler.clock_steps_back == 0
    assert assembler.latest_sample_s == samples[-1][0]
    assert len(got) == 1
    # the stray sample is named as a step back in the passage; no good sample was lost
    assert got[0].faults == (f'sample clock step back of 0.05 s after {samples[1499][0]:.6f} s '
                             f'(next stamp {samples[1500][0]:.6f} s)',), got[0].faults
    assert np.array_equal(got[0].data.time_s, [t for t, _ in _samples(t1=25.0)
                                               if -1.0 <= t <= got[0].data.end_time_s])


def test_a_gap_between_passages_is_taken_after_a_few_samples_in_step():
    # a stamp far ahead is held until samples in step with it confirm it (a DAQ that sends
    # only around trains); none is lost
    samples = [(t, a) for t, a in _samples() if not 12.0 < t < 18.5]
    got, assembler = _run(samples, _pulses()[:80])
    assert len(got) == 2 and all(p.complete for p in got), [p.faults for p in got]
    assert assembler.samples_rejected == 0


def _stepped(step_at_s, step_s, t1=25.0):
    """Return samples at 200 Hz whose clock steps by step_s after the sample at step_at_s."""
    out = []
    for t, a in _samples(t1=t1):
        out.append((t if t <= step_at_s + 1e-9 else t + step_s, a))
    return out


def test_a_clock_step_back_inside_a_passage_is_named_and_not_fitted():
    got, assembler = _run(_stepped(8.0, -0.5), _pulses()[:40])
    assert len(got) == 1 and not got[0].complete
    assert got[0].faults == ('sample clock step back of 0.5 s after 8.000000 s (next stamp '
                             '7.505000 s)',), got[0].faults
    assert assembler.clock_steps_back == 1
    # taken as the new time base after a few samples: the stream is not blind after it
    assert assembler.latest_sample_s == pytest.approx(25.0 - 0.5)


def test_a_clock_step_forward_by_a_fraction_of_a_period_is_named_once():
    # 52.3 ms: 10 periods and 2.3 ms, no gap (under 20 periods) but off the grid; named by the
    # stream (before, only the twin's own check of the passage found it, after the worker)
    got, assembler = _run(_stepped(8.0, 0.0523), _pulses()[:40])
    assert len(got) == 1 and not got[0].complete
    assert got[0].faults == ('sample clock step forward of 0.0023 s (plus any whole number of '
                             'periods) after 8.000000 s (next stamp 8.057300 s)',), got[0].faults
    assert assembler.samples_rejected == 0


def test_a_passage_the_stream_passes_has_no_fault_for_the_twins_own_check():
    # the twin checks a passage's sorted samples again (Twin.process, the same check_stamps,
    # a gap over max(0.1 s, 25 periods), above the stream's 20): the demo's dropouts and
    # jitter pass both, so a fault is never named by the stream and again by the twin
    rng = np.random.default_rng(2)
    samples = [(t + rng.normal(0.0, 2e-5), a) for k, (t, a) in enumerate(_samples(t1=25.0))
               if k % 500 >= 5 and not 1600 <= k < 1610]      # bursts of 5, one of 10
    got, _ = _run(samples, _pulses()[:40])
    assert len(got) == 1 and got[0].complete, got[0].faults
    assert check_stamps(got[0].data.time_s) == ()
    assert np.diff(got[0].data.time_s).max() == pytest.approx(11 / RATE_HZ, abs=1e-4)


def test_a_rate_halved_is_named_by_the_count_or_the_stamps_in_a_bounded_reason():
    # half the rate is every other sample lost, to the stamps: from 4.0 s on (half the window)
    # the valid samples are too few; from 0.5 s on (86 %) the median interval is two periods
    # and the intervals before it are a fraction of a period short: named, the first three
    def halved(from_s):
        return [(t, a) for t, a in _samples(t1=25.0)
                if t <= from_s or round((t - from_s) * RATE_HZ) % 2 == 0]

    got, _ = _run(halved(4.0), _pulses()[:40])
    assert len(got) == 1 and got[0].faults == (
        'too few valid samples: 1576 of about 2151 (73 %, at least 90 %) between -1.000 s and '
        '9.750 s',), got[0].faults
    got, _ = _run(halved(0.5), _pulses()[:40])
    assert len(got) == 1 and len(got[0].faults) == 1, got[0].faults
    (reason,) = got[0].faults
    assert 'sample rate change from -1.000000 s to 0.500000 s: the period moved by -5 ms' in reason
    assert reason.startswith('sample clock step back of 0.005 s') and len(reason) < 400
    assert re.search(r'; and \d+ more$', reason), reason


def test_a_rate_change_and_duplicate_stamps_are_named():
    samples = _samples(t1=8.0) + [(8.0 + k / 250.0, 0.0) for k in range(1, 17 * 250)]
    got, _ = _run(samples, _pulses()[:40])
    assert len(got) == 1 and not got[0].complete
    assert len(got[0].faults) == 1, got[0].faults
    # 250 Hz from 8.0 s on: the period moved by -1 ms (4 ms instead of 5 ms)
    assert re.fullmatch(r'sample rate change from 8\.000000 s to \d+\.\d{6} s: the period '
                        r'moved by -1 ms', got[0].faults[0]), got[0].faults
    samples = _samples(t1=25.0)
    stuck = samples[1600][0]
    samples[1601:1601] = [(stuck, 0.0)] * 5        # the DAQ clock stuck for five samples
    got, assembler = _run(samples, _pulses()[:40])
    assert len(got) == 1 and not got[0].complete
    # the sample and its five copies: one run of six samples on one stamp
    assert got[0].faults == (f'sample stamps duplicate: 6 samples stamped {stuck:.6f} s',), \
        got[0].faults
    assert dict(got[0].rejected_by_rule) == {'sample duplicate stamp': 5}
