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
The compliance monitor's rules without ROS.

Admission of samples, staleness, the level, passage windows and their completeness, driven
directly with integer-ns stamps.
"""

import math

import pytest

from ved_bridge_sim.contract import admission
from ved_bridge_sim.contract.records import AxleEvent, PassageDescription, PassagePeaksReport
from ved_bridge_sim.live.monitor import LiveMonitor, MonitorSettings
from ved_bridge_sim.physics.compliance import Level
from ved_bridge_sim.physics.solver import PassagePeaks
from ved_bridge_sim.physics.trains import Train

S = 1_000_000_000
MS = 1_000_000
PERIOD = 5 * MS                     # 200 Hz
T0 = 1000 * S                       # a first entry well after time 0
# bridge 1: span 30 m, limits 3.5 m/s^2 and 30 / 600 = 0.05 m (ballasted, EN 1990 A2)
A_LIM, W_LIM = 3.5, 0.05


class WallClock:
    """A wall clock the test moves by hand [ns] (the monitor's waits are wall time)."""

    def __init__(self) -> None:
        self.now_ns = 0

    def __call__(self) -> int:
        return self.now_ns


def monitor(**settings):
    wall = WallClock()
    m = LiveMonitor(MonitorSettings(span_m=30.0, first_frequency_hz=3.183, **settings), wall)
    m.wall = wall
    return m


def passage_of(train, first_entry_ns, speed_m_per_s, offsets_m, loads_n):
    """Make a passage description record (as ``contract.layouts.read_passage`` does)."""
    return PassageDescription(Train(train, offsets_m, loads_n), first_entry_ns, speed_m_per_s)


def axle(train, index, stamp_ns, load_n, speed_m_per_s):
    return AxleEvent(train, index, stamp_ns, load_n, speed_m_per_s)


def send_axles(m, passage, count=None):
    """Send the axle events of the passage's first ``count`` axles (all by default)."""
    for k, offset in enumerate(passage.train.axle_offsets_m[:count], start=1):
        stamp = passage.first_entry_ns + round(offset / passage.speed_m_per_s * S)
        assert m.on_axle_event(axle(passage.train_name, k, stamp, 1e5,
                                    passage.speed_m_per_s)) is None


def feed(m, start_ns, end_ns, acc=0.5, disp=0.001, step_ns=PERIOD, lag_ns=0):
    """Feed samples on both streams at [start, end) every step; values or functions of t [ns]."""
    levels = []
    for t in range(start_ns, end_ns, step_ns):
        a = acc(t) if callable(acc) else acc
        w = disp(t) if callable(disp) else disp
        if a is not None:
            m.on_acceleration(t, a, t + lag_ns)
        if w is not None:
            m.on_displacement(t, w, t + lag_ns)
        levels.append(m.level)
    return levels


def one_axle_passage(first_ns=T0, speed_m_per_s=100.0):
    # window: (0 + 30 m) / 100 m/s = 0.3 s on the deck + 2 / 3.183 Hz = 0.628 s of tail
    return passage_of('T', first_ns, speed_m_per_s, [0.0], [1e5])


def window_end(passage):
    # the last axle's exit from the 30 m span plus two first-mode periods of free vibration
    on_deck_s = (passage.train.axle_offsets_m[-1] + 30.0) / passage.speed_m_per_s
    return passage.first_entry_ns + round(on_deck_s * S) + round(2.0 / 3.183 * S)


def judge(m, passage, after_ns=3 * S):
    """Every verdict of the monitor's checks after the window and the wall-time wait."""
    now = window_end(passage) + after_ns
    out = m.check(now)
    m.wall.now_ns += round((m.settings.peaks_wait_s + 1.0) * S)
    return out + m.check(now + 1)


def values(m, now_ns):
    return dict(m.status_values(now_ns))


# ------------------------------------------------------------------------------- samples

def test_nan_acceleration_does_not_hide_a_displacement_over_its_limit():
    # the displacement at 120 % of L/600 is an ERROR whatever the acceleration sends
    m = monitor()
    levels = feed(m, T0, T0 + S // 2, acc=math.nan, disp=1.2 * W_LIM)
    assert levels[-1] == Level.ERROR
    v = values(m, T0 + S // 2)
    assert v['Rejected acceleration samples'] == str(len(levels))
    assert v['Non-finite samples'] == str(len(levels))
    assert v['Rejected displacement samples'] == '0'
    # after the stale time the acceleration is a data fault, but the exceedance stays ERROR
    levels = feed(m, T0 + S // 2, T0 + 4 * S, acc=math.nan, disp=1.2 * W_LIM)
    assert set(levels) == {Level.ERROR}
    assert 'data fault: no valid acceleration sample for 2 s' in m.message


def test_an_error_whose_other_stream_goes_bad_says_so():
    m = monitor()
    feed(m, T0, T0 + S, disp=1.2 * W_LIM)
    changes = m.status_changes
    assert m.level == Level.ERROR and 'data fault' not in m.message
    feed(m, T0 + S, T0 + 4 * S, acc=math.nan, disp=1.2 * W_LIM)
    assert m.level == Level.ERROR and m.status_changes == changes + 1
    # stale once more than 2 s without a valid one: 401 NaN at 200 Hz
    assert m.message == ('utilisation 120.0 % of the governing limit; data fault: no valid '
                         'acceleration sample for 2 s (401 rejected: non-finite)')


def test_a_sensor_sending_only_nan_never_clears_an_error():
    m = monitor(hold_time_s=1.0, stale_timeout_s=2.0)
    assert feed(m, T0, T0 + S // 2, acc=1.5 * A_LIM)[-1] == Level.ERROR
    levels = feed(m, T0 + S // 2, T0 + 4 * S, acc=math.nan, disp=math.nan)
    # NaN is not a sample: ERROR until the stale time, then STALE (a data fault), never OK
    assert Level.OK not in levels and levels[-1] == Level.STALE
    assert levels.index(Level.STALE) == pytest.approx((2 * S) // PERIOD, abs=2)
    assert m.message.startswith('data fault: no valid acceleration sample for 2 s')
    assert m.gates['acceleration'].stale(T0 + 4 * S, 2 * S)
    # valid low samples again: the ERROR still needs hold_time_s of them to clear
    levels = feed(m, T0 + 4 * S, T0 + 6 * S, acc=0.1)
    first_ok = levels.index(Level.OK)
    assert set(levels[:first_ok]) == {Level.ERROR}
    assert first_ok * PERIOD == pytest.approx(S, abs=2 * PERIOD)


def test_an_error_does_not_clear_on_one_stream_while_the_other_is_unknown():
    m = monitor(hold_time_s=1.0, stale_timeout_s=2.0)
    feed(m, T0, T0 + S // 2, acc=1.5 * A_LIM)
    feed(m, T0 + S // 2, T0 + S, acc=0.1)                 # below the clear level ...
    levels = feed(m, T0 + S, T0 + 6 * S, acc=math.nan)   # ... then NaN, displacement low
    assert set(levels) == {Level.ERROR}
    levels = feed(m, T0 + 6 * S, T0 + 8 * S, acc=0.1)
    assert levels.index(Level.OK) * PERIOD == pytest.approx(S, abs=2 * PERIOD)


def test_a_sample_stamped_ahead_does_not_bypass_the_hold():
    for bound_s in (2.0, 10.0):
        m = monitor(hold_time_s=1.0, future_bound_s=bound_s)
        assert feed(m, T0, T0 + S // 2, acc=1.5 * A_LIM)[-1] == Level.ERROR
        low_start = T0 + S // 2
        feed(m, low_start, low_start + S // 10, acc=0.1)          # 0.1 s below the clear level
        now = low_start + S // 10
        reason = m.on_acceleration(now + 5 * S, 0.1, now)            # stamped 5 s ahead
        m.on_displacement(now + 5 * S, 0.001, now)
        assert m.level == Level.ERROR, bound_s
        if bound_s < 5.0:
            assert reason == (f'acceleration sample stamped {(now + 5 * S) / S:.9f} s '
                              f'rejected: header.stamp must be at most future_bound_s = 2 s '
                              f'ahead of the clock, got 5.000 s ahead')
            assert values(m, now)['Samples stamped ahead of the clock'] == '2'
        else:
            assert reason is None          # within the bound: on the clock's time, not 5 s on
        # the next samples: ERROR until 1 s of clock below the clear level
        levels = feed(m, now + PERIOD, now + 2 * S, acc=0.1)
        assert levels[int(0.8 * S) // PERIOD] == Level.ERROR


def test_duplicate_backward_and_zero_stamps_are_rejected_and_counted():
    m = monitor()
    feed(m, T0, T0 + 10 * PERIOD)
    last = T0 + 9 * PERIOD
    gate = m.gates['acceleration']
    assert gate.accepted == 10
    assert m.on_acceleration(last, 3.0, last) == (
        f'acceleration sample stamped {last / S:.9f} s rejected: header.stamp must be after '
        f'the last accepted one ({last / S:.9f} s), got a duplicate stamp')
    assert 'got a backward stamp' in m.on_acceleration(last - PERIOD, 3.0, last)
    assert m.on_acceleration(0, 3.0, last).endswith('header.stamp must be positive, got 0 ns')
    assert m.on_displacement(-5, 0.01, last).endswith('header.stamp must be positive, got -5 ns')
    assert 'point.z must be finite, got inf' in m.on_displacement(last + PERIOD, math.inf, last)
    assert gate.accepted == 10 and m.gates['displacement'].accepted == 10
    assert gate.rejected == {'non-finite': 0, 'stamp not positive': 1, 'out of order': 2,
                             'future': 0}
    v = values(m, last)
    assert v['Rejected acceleration samples'] == '3'
    assert v['Rejected displacement samples'] == '2'
    assert v['Out-of-order samples (duplicate or backward)'] == '2'
    assert v['Samples stamped <= 0'] == '2'
    assert v['Samples received'] == '25' and v['Samples accepted'] == '20'
    # the refused samples (3.0 m/s^2) raised nothing
    assert m.level == Level.OK and v['Peak acceleration since last report (m/s^2)'] == '0.5'


def test_nan_samples_do_not_count_as_received_for_staleness():
    m = monitor(stale_timeout_s=0.5)
    assert feed(m, T0, T0 + S // 10)[-1] == Level.OK
    levels = feed(m, T0 + S // 10, T0 + S, acc=math.nan, disp=math.nan)
    assert levels[-1] == Level.STALE and Level.OK in levels
    v = values(m, T0 + S)
    assert float(v['Time since last sample (s)']) == pytest.approx(0.9, abs=0.01)


# ------------------------------------------------------------------------ stream windows

def test_a_whole_stream_gives_a_complete_verdict():
    # grid phase: the first sample in the window 1 ns short of a period after the first entry
    m = monitor(use_exact_peaks=False)
    passage = one_axle_passage(T0 + 1)
    assert m.on_passage(passage, T0 - S) == []
    send_axles(m, passage)
    end = window_end(passage)
    feed(m, T0 - S, end + 10 * PERIOD,
         acc=lambda t: 2.0 if t == T0 + 100 * PERIOD else 0.5)
    (judged,) = judge(m, passage)
    v = judged.verdict
    assert v.outcome == 'pass' and v.complete and v.rejected_samples == 0, v.incomplete_reason
    assert v.peak_acceleration_m_per_s2 == 2.0 and v.peak_source == 'stream'
    assert judged.first_entry_ns == T0 + 1
    assert m.open_windows == 0 and judge(m, passage) == []


def test_a_description_after_its_first_samples_still_gets_them():
    # /train/passage is latched and may be matched late (discovery): the samples and axle
    # events already received are the window's, from a bounded history
    passage = passage_of('T', T0, 20.0, [0.0, 10.0], [1e5, 1e5])
    m = monitor(use_exact_peaks=False)
    m.on_axle_event(axle('T', 1, T0, 1e5, 20.0))
    feed(m, T0 - S, T0 + 2 * S, acc=lambda t: 4.0 if t == T0 + S // 2 else 0.5)
    m.on_acceleration(T0 + 2 * S, math.nan, T0 + 2 * S)
    m.on_axle_event(axle('T', 2, T0 + S // 2, 1e5, 20.0))
    assert m.on_passage(passage, T0 + 2 * S) == []
    feed(m, T0 + 2 * S + PERIOD, window_end(passage) + 10 * PERIOD)
    (judged,) = judge(m, passage)
    v = judged.verdict
    assert v.peak_acceleration_m_per_s2 == 4.0 and v.rejected_samples == 1
    assert v.incomplete_reason == '1 rejected acceleration samples in the window'
    # the history holds 8192 samples a stream (41 s at 200 Hz): older ones are gone
    m = monitor(use_exact_peaks=False)
    feed(m, T0 - S, T0 + 60 * S, step_ns=PERIOD)
    m.on_passage(passage, T0 + 60 * S)
    (judged,) = m.check(T0 + 62 * S)
    first_kept = T0 + 60 * S - 8192 * PERIOD
    assert judged.verdict.incomplete_reason.startswith(
        f'acceleration stream starts {(first_kept - T0) / S:.2f} s after the first entry')


def test_a_nan_dropout_over_the_peak_makes_the_stream_verdict_incomplete():
    # 1 s of NaN over the 6 m/s^2 peak: the old monitor passed the passage at 1.0 m/s^2
    m = monitor(use_exact_peaks=False)
    passage = passage_of('T', T0, 20.0, [0.0, 10.0], [1e5, 1e5])   # 2 s on the deck

    def acc(t):
        # the true signal has its 6 m/s^2 peak at T0 + 1 s; the sensor sends NaN around it
        return math.nan if T0 + S // 2 <= t < T0 + 3 * S // 2 else 1.0

    m.on_passage(passage, T0 - S)
    send_axles(m, passage)
    feed(m, T0 - S // 10, window_end(passage) + 10 * PERIOD, acc=acc,
         disp=lambda t: math.nan if t == T0 + S else 0.001)
    (judged,) = judge(m, passage)
    v = judged.verdict
    assert v.outcome == 'incomplete' and not v.passed and v.level == Level.WARN
    assert v.peak_acceleration_m_per_s2 == 1.0
    assert v.rejected_samples == 200 + 1
    assert v.incomplete_reason == ('gap of 1.00 s in acceleration; 200 rejected acceleration '
                                   'samples in the window; 1 rejected displacement samples in '
                                   'the window')


@pytest.mark.parametrize('start_after_s, reason', [
    (4.5, 'acceleration stream starts 4.50 s after the first entry'),
    (0.02, 'acceleration stream starts 0.020 s after the first entry'),
])
def test_a_stream_starting_after_the_first_entry_is_incomplete(start_after_s, reason):
    # the simulator started after the passage began: the old monitor passed it at 0.000
    m = monitor(use_exact_peaks=False)
    passage = passage_of('T', T0, 40.0, [0.0, 100.0, 200.0], [1e5] * 3)   # 5.75 s on the deck
    m.on_passage(passage, T0 - S)
    send_axles(m, passage)
    start = T0 + round(start_after_s * S)
    feed(m, T0 - S, window_end(passage) + 10 * PERIOD,
         acc=lambda t: 0.0 if t >= start else None, disp=0.0)
    (judged,) = judge(m, passage)
    assert judged.verdict.outcome == 'incomplete'
    assert judged.verdict.incomplete_reason == reason


def test_a_stream_that_stops_in_the_passage_is_incomplete():
    # the simulator killed 1 s into a passage: judged once its streams are stale
    m = monitor(use_exact_peaks=False, stale_timeout_s=2.0)
    passage = passage_of('T', T0, 40.0, [0.0, 100.0, 200.0], [1e5] * 3)
    m.on_passage(passage, T0 - S)
    send_axles(m, passage)
    feed(m, T0 - S, T0 + S, acc=1.58)
    end = window_end(passage)
    assert m.check(end - 1) == []                           # the window is not over
    (judged,) = m.check(end)                                # streams stale long since
    v = judged.verdict
    assert v.outcome == 'incomplete' and v.peak_acceleration_m_per_s2 == 1.58
    last = T0 + S - PERIOD
    assert v.incomplete_reason == (
        f'acceleration stream ends {(end - last) / S:.2f} s before the window end; '
        f'displacement stream ends {(end - last) / S:.2f} s before the window end')


def test_a_missing_stream_is_an_incomplete_verdict_not_none():
    m = monitor(use_exact_peaks=False)
    passage = one_axle_passage()
    m.on_passage(passage, T0 - S)
    send_axles(m, passage)
    feed(m, T0 - S, window_end(passage) + 10 * PERIOD, disp=None)
    (judged,) = judge(m, passage)
    v = judged.verdict
    assert v.incomplete_reason == 'displacement stream missing'
    assert math.isnan(v.peak_displacement_m) and v.outcome == 'incomplete'
    # neither stream, nor exact peaks: still a verdict, incomplete
    m = monitor()
    m.on_passage(passage, T0 - S)
    (judged,) = judge(m, passage)
    assert judged.verdict.incomplete_reason == (
        'exact peaks not received within peaks_wait_s = 10 s (wall time) of the window end; '
        'acceleration stream missing; displacement stream missing')


def test_axle_events_short_of_the_description_make_the_stream_verdict_incomplete():
    # the train publisher killed after 13 of 38 axles: the streams cover the window, but
    # only 13 axles crossed; with no axle event at all the streams prove nothing either
    passage = passage_of('HSLM-A8', T0, 80.0, [2.0 * k for k in range(38)], [1.7e5] * 38)
    for sent, reason in ((13, 'axle events of 13 of 38 axles'),
                         (0, 'no axle event of this passage: the streams alone cannot show '
                             'that the whole train crossed (axle_events_topic)'),
                         (37, 'axle events of 37 of 38 axles'),
                         (38, '')):
        m = monitor(use_exact_peaks=False)
        m.on_passage(passage, T0 - S)
        for k in range(1, sent + 1):
            assert m.on_axle_event(axle('HSLM-A8', k, T0 + k * 25 * MS, 1.7e5, 80.0)) is None
        m.on_axle_event(axle('other', 14, T0 + S, 1.7e5, 80.0))    # not this train: not counted
        feed(m, T0 - S, window_end(passage) + 10 * PERIOD)
        (judged,) = judge(m, passage)
        assert judged.verdict.incomplete_reason == reason, sent
        assert judged.verdict.outcome == ('incomplete' if reason else 'pass')


def test_an_axle_event_the_simulator_refuses_is_not_counted_as_seen():
    passage = passage_of('T', T0, 80.0, [0.0, 2.5], [1.7e5] * 2)
    m = monitor(use_exact_peaks=False)
    m.on_passage(passage, T0 - S)
    assert m.on_axle_event(axle('T', 1, T0, 1.7e5, 80.0)) is None
    assert m.on_axle_event(axle('T', 2, T0 + 31 * MS, math.nan, 80.0)) == (
        'axle event T/axle_2 not counted: load must be positive and finite, got nan N')
    assert 'T/axle_2 not counted: speed must be positive and finite' in m.on_axle_event(
        axle('T', 2, T0 + 31 * MS, 1.7e5, 0.0))
    feed(m, T0 - S, window_end(passage) + 10 * PERIOD)
    (judged,) = judge(m, passage)
    assert judged.verdict.incomplete_reason == 'axle events of 1 of 2 axles'
    assert values(m, T0)['Rejected axle events'] == '2'


# --------------------------------------------------------------------------- exact peaks

def exact(peak_acceleration_m_per_s2=2.997, peak_displacement_m=0.01, **kw):
    peaks = PassagePeaks(peak_acceleration_m_per_s2, T0 / S + 3.0, 0.0, peak_displacement_m,
                         T0 / S + 3.1, 0.0)
    base = {'train': 'HSLM-A8', 'speed_kmh': 288.0, 'first_entry_ns': T0, 'peaks': peaks}
    base.update(kw)
    return PassagePeaksReport(**base)


@pytest.mark.parametrize('peaks, reason', [
    (exact(axles_seen=13, axles_expected=38,
           incomplete_reason='saw 13 of 38 axles (no axle for passage_gap_s = 2 s)'),
     'saw 13 of 38 axles (no axle for passage_gap_s = 2 s)'),
    (exact(axles_seen=13, axles_expected=38), 'exact peaks of 13 of 38 axles'),
    (exact(axles_seen=13, axles_expected=13),
     'exact peaks expect 13 axles, the passage has 38; exact peaks of 13 of 38 axles'),
    (exact(train='HSLM-A1', axles_seen=38, axles_expected=38),
     "exact peaks are of train 'HSLM-A1', the passage of 'HSLM-A8'"),
    (exact(axles_seen=39), 'exact peaks of 39 axles, the passage has 38'),
    (exact(peak_acceleration_m_per_s2=math.nan),
     'exact peaks not finite: nan m/s^2, 0.01 m'),
    (exact(axles_seen=38, axles_expected=38), ''),
    (exact(), ''),             # a simulator that does not report axles: its own word
])
def test_exact_peaks_of_a_partial_passage_give_an_incomplete_verdict(peaks, reason):
    passage = passage_of('HSLM-A8', T0, 80.0, [2.0 * k for k in range(38)], [1.7e5] * 38)
    for peaks_first in (False, True):
        m = monitor()
        out = m.on_exact_peaks(peaks, T0) if peaks_first else m.on_passage(passage, T0)
        assert out == []
        (judged,) = m.on_passage(passage, T0) if peaks_first else m.on_exact_peaks(peaks, T0)
        v = judged.verdict
        assert v.incomplete_reason == reason and v.peak_source == 'exact'
        assert v.outcome == ('incomplete' if reason else 'pass')


def test_a_restarted_monitor_waits_for_the_latched_peaks_of_a_past_passage():
    # both are latched: the description may come first, its window long past
    passage = one_axle_passage()
    m = monitor(peaks_wait_s=6.0)
    now = T0 + 3600 * S
    assert m.on_passage(passage, now) == [] and m.check(now) == []
    m.wall.now_ns += 6 * S                          # 6 s of wall time: still waiting
    assert m.check(now + 1) == []
    (judged,) = m.on_exact_peaks(exact(train='T', axles_seen=1, axles_expected=1), now + 2)
    assert judged.verdict.outcome == 'pass' and judged.verdict.peak_source == 'exact'
    # without peaks, judged peaks_wait_s of wall time after it was due: incomplete
    m = monitor(peaks_wait_s=6.0)
    m.on_passage(passage, now)
    assert m.check(now) == []
    m.wall.now_ns += 6 * S + 1
    (judged,) = m.check(now + 1)
    assert judged.verdict.incomplete_reason == (
        'exact peaks not received within peaks_wait_s = 6 s (wall time) of the window end; '
        'acceleration stream missing; displacement stream missing')


@pytest.mark.parametrize('stopped_after_axles', [0, 1, 13, 37, 38])
def test_a_train_that_stops_is_never_a_stream_pass_when_exact_peaks_are_expected(
        stopped_after_axles):
    # the default: a simulated deck. The streams cover the whole window at 0.5 m/s^2, well
    # within the limit, and the exact peaks never come (the train publisher stopped, the
    # simulator's report went missing): the old monitor judged the streams, pass
    passage = passage_of('HSLM-A8', T0, 80.0, [2.0 * k for k in range(38)], [1.7e5] * 38)
    m = monitor()
    m.on_passage(passage, T0 - S)
    send_axles(m, passage, stopped_after_axles)
    end = window_end(passage)
    feed(m, T0 - S, end + 400 * PERIOD)           # 2 s of stream past the window end
    waited = []
    for step in range(200):                       # 20 s of wall time, 0.1 s a check
        m.wall.now_ns += S // 10
        waited += m.check(end + 400 * PERIOD + step)
    (judged,) = waited
    v = judged.verdict
    assert v.outcome == 'incomplete' and not v.passed and v.peak_source == 'stream'
    assert v.incomplete_reason.startswith(
        'exact peaks not received within peaks_wait_s = 10 s (wall time) of the window end')


def test_a_clock_that_stops_judges_the_open_passages_incomplete():
    # simulated time whose source died mid-passage: the clock stands still, nothing comes;
    # the checks run on wall time and judge the passage rather than wait for ever
    passage = passage_of('HSLM-A8', T0, 80.0, [2.0 * k for k in range(38)], [1.7e5] * 38)
    m = monitor()
    m.on_passage(passage, T0 - S)
    feed(m, T0 - S, T0 + S)
    stopped = T0 + S - PERIOD
    assert m.check(stopped) == []
    m.wall.now_ns += 10 * S                       # exactly peaks_wait_s: still waiting
    assert m.check(stopped) == []
    m.wall.now_ns += 1
    (judged,) = m.check(stopped)
    assert judged.verdict.outcome == 'incomplete'
    assert judged.verdict.incomplete_reason.startswith(
        f'clock stopped at {stopped / S:.3f} s: no time advance for 10 s of wall time before '
        f'the passage was judged')
    assert m.open_windows == 0


@pytest.mark.parametrize('wait_s', [0.0, 1.0, 5.99])
def test_a_peaks_wait_shorter_than_the_simulators_axle_wait_is_refused(wait_s):
    # the old defaults contradicted each other: peaks_wait_s 1 s, passage_gap_s 2 s
    with pytest.raises(ValueError, match=r'peaks_wait_s must be at least 6 s \(the simulator '
                                         r'waits up to max_axle_wait_s <= 5 s'):
        MonitorSettings(peaks_wait_s=wait_s)


# ------------------------------------------------------------------------------ passages

@pytest.mark.parametrize('args, message', [
    ({'speed_m_per_s': 0.0},
     'speed_m_per_s must be finite and in [0.277778, 277.778] m/s, got 0.0'),
    ({'speed_m_per_s': math.nan},
     'speed_m_per_s must be finite and in [0.277778, 277.778] m/s, got nan'),
    ({'speed_m_per_s': -50.0}, 'speed_m_per_s must be finite and in'),
    ({'first_entry_ns': 0}, 'first entry stamp must be a positive number of ns, got 0'),
    ({'offsets_m': [0.0, 6000.0], 'loads_n': [1e5, 1e5]},
     'offset_m of axle 2 must be finite and in [0, 5000] m, got 6000.0'),
    ({'loads_n': [2e6]}, 'load_n of axle 1 must be finite and in [1, 1e+06] N'),
])
def test_bad_passages_are_refused_with_the_field_value_and_rule(args, message):
    base = {'train': 'T', 'first_entry_ns': T0, 'speed_m_per_s': 50.0, 'offsets_m': [0.0],
            'loads_n': [1e5]}
    base.update(args)
    m = monitor()
    with pytest.raises(admission.Rejection) as error:
        m.on_passage(passage_of(**base), T0)
    assert message in str(error.value)
    assert m.rejected_passages == 1 and m.open_windows == 0


def test_a_description_beyond_the_axle_count_is_refused_before_it_is_parsed():
    m = monitor()
    assert m.admit_description_size(1000) is None
    assert m.admit_description_size(1001) == ('passage description rejected: axles in a '
                                              'passage description must be finite and in '
                                              '[1, 1000] axles, got 1001')
    assert m.rejected_passages == 1


def test_open_windows_are_bounded_and_shed_with_incomplete_verdicts():
    m = monitor(max_open_windows=8)
    shed = []
    for k in range(4000):
        shed += m.on_passage(one_axle_passage(T0 + k * S), T0)
    assert m.open_windows == 8 and m.passages_shed == 4000 - 8 == len(shed)
    assert shed[0].first_entry_ns == T0 and shed[-1].first_entry_ns == T0 + (4000 - 9) * S
    assert {j.verdict.outcome for j in shed} == {'incomplete'}
    assert shed[0].verdict.incomplete_reason.startswith(
        'shed: more than max_open_windows = 8 passages open; acceleration stream missing')
    v = values(m, T0)
    assert v['Passages shed'] == '3992' and v['Open passage windows'] == '8'
    assert v['Verdicts incomplete'] == '3992' and v['Verdicts pass'] == '0'
    assert v['Last verdict'] == f'incomplete: T at 360.0 km/h, first entry {(T0 / S + 3991):.3f} s'
    assert v['Last incomplete reason'].startswith('shed: more than max_open_windows = 8')
    # a passage seen again (a latched description re-sent) is not judged twice
    assert m.on_passage(one_axle_passage(T0 + 3999 * S), T0) == []
    assert m.on_passage(one_axle_passage(T0 + 3990 * S), T0) == []
    assert m.open_windows == 8


def test_the_clock_going_back_judges_open_passages_and_restarts_the_streams():
    m = monitor(use_exact_peaks=False)
    passage = one_axle_passage()
    m.on_passage(passage, T0 - S)
    feed(m, T0 - S, T0 + S // 10)
    m.on_acceleration(T0 // 2, 0.5, T0 // 2)           # the clock and the stamps restart
    (judged,) = m.check(T0 // 2)
    assert judged.verdict.incomplete_reason.startswith(
        f'clock went back from {(T0 + S // 10 - PERIOD) / S:.3f} s to {T0 / 2 / S:.3f} s')
    assert m.clock_resets == 1 and m.open_windows == 0
    assert m.gates['acceleration'].last_stamp_ns == T0 // 2      # admitted after the reset
    assert m.on_acceleration(T0 // 2 + PERIOD, 0.5, T0 // 2 + PERIOD) is None
    assert m.notices and 'clock went back' in m.notices[0]


def test_settings_refuse_bad_values_naming_them():
    with pytest.raises(ValueError, match=r'future_bound_s must be finite and in \[0, 3600\] s, '
                                         r'got -1.0'):
        MonitorSettings(future_bound_s=-1.0)
    with pytest.raises(ValueError, match='max_open_windows must be an integer >= 1, got 0'):
        MonitorSettings(max_open_windows=0)
    with pytest.raises(ValueError, match='max_gap_periods must be >= 1'):
        MonitorSettings(max_gap_periods=0.5)
    with pytest.raises(ValueError, match='track_form must be one of'):
        MonitorSettings(track_form='gravel')
    with pytest.raises(ValueError, match='span_m must be positive and finite, got nan'):
        MonitorSettings(span_m=math.nan)
