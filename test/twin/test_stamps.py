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
Sample stamps off their grid: named where and how large, the passage refused, never fitted.

Passages are emulated on the twin's own design (bridge 1, HSLM-A8 at 250 km/h, 200 Hz,
0.02 m/s^2 noise, 1 % dropouts), then their stamps are changed in acquisition order at the
start, in the middle of the forced part or in the middle of the free decay, and read back
through the CSV reader (rows in acquisition order) as ``ved-bridge identify`` reads them.
The check itself (``physics/stamps.py``, the one check of the offline readers and the live
stream cutter) also on hand-made stamps, with the offline and the live stream's tolerances.
"""

from dataclasses import replace
import math
from pathlib import Path
import sys

import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.stamps import (check_stamps, faults_text, period_of_intervals_s,
                                           robust_period_s, StampFault, StampOptions)
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import (changed_scenario, DEFAULT_DETECTORS, emulate_passage,
                                          SensorModel)
from ved_bridge_sim.twin.health import STALE, WARN
from ved_bridge_sim.twin.identification import IDENTIFIED, NOT_IDENTIFIED
from ved_bridge_sim.twin.measured_csv import MAGIC, read_measured_csv
from ved_bridge_sim.twin.twin import split_passages, Twin, TwinSettings

PERIOD_S = 1.0 / 200.0
SPEED = 250 / 3.6
# the live stream cutter's tolerances (twin/stream.py): a gap is over 20 periods, nothing else
STREAM = StampOptions(max_gap_s=0.0, min_gap_periods=20.0)


@pytest.fixture(scope='module')
def scenario():
    return paper_scenario('paper_bridge_1', True, 'consistent', 1, True)


def _passage(scenario, area=1.0, seed=3, tail_s=None):
    truth = changed_scenario(scenario, area).solver_system() if area <= 1.0 else replace(
        scenario, retrofit=replace(scenario.retrofit, shear_area_m2=area
                                   * scenario.retrofit.shear_area_m2)).solver_system()
    return emulate_passage(truth, hslm_a('A8'), SPEED,
                           SensorModel(200.0, 0.02, dropout_fraction=0.01),
                           np.random.default_rng(seed), tail_s=tail_s)


def _instants(passage, span_m):
    """Stamps (detector clock = accelerometer clock here) of the three places."""
    entry = passage.entry_time_s
    exit_s = entry + (passage.train.length_m + span_m) / SPEED
    return {'start': passage.time_s[0] + 0.3,
            'forced': 0.5 * (entry + exit_s),
            'free decay': exit_s + 2.0}


def _write(path, times, values, pulses):
    """Write a measured CSV with the accelerometer rows in the order given (acquisition order)."""
    lines = [MAGIC] + [f'# detector,{d.name},{d.chainage_m!r}' for d in DEFAULT_DETECTORS]
    lines += ['# acceleration_axis,down', 'time_s,source,value']
    lines += [f'{t:.6f},acc,{a:.6g}' for t, a in zip(times, values)]
    for d, ts in zip(DEFAULT_DETECTORS, pulses):
        lines += [f'{t:.6f},{d.name},1' for t in ts]
    path.write_text('\n'.join(lines) + '\n')
    return path


def _through_the_twin(scenario, path):
    data = read_measured_csv(path)
    twin = Twin(scenario, TwinSettings(data.detectors))
    passages = split_passages(data.pulses_s, data.time_s, data.acceleration_m_per_s2,
                              stamp_faults=data.stamp_faults)
    assert len(passages) == 1
    return twin, twin.process(passages[0]), data


def _changed(t, kind, at_s):
    t = t.copy()
    i = int(np.searchsorted(t, at_s))
    if kind == 'step back':
        t[i:] -= 0.5
    elif kind == 'step forward':
        t[i:] += 0.0523
    elif kind == 'gap':         # a step forward by whole periods, or 0.5 s of lost samples
        t[i:] += 0.5
    elif kind == 'rate change':
        t[i:] = t[i] + (t[i:] - t[i]) * 1.02
    elif kind == 'duplicate':
        t[i:i + 10] = t[i]
    return t


def test_the_unchanged_passage_is_identified(scenario, tmp_path):
    passage = _passage(scenario)
    assert check_stamps(passage.time_s) == ()
    path = _write(tmp_path / 'clean.csv', passage.time_s, passage.acceleration_m_per_s2,
                  passage.pulses_s)
    twin, result, data = _through_the_twin(scenario, path)
    assert data.stamp_faults == ()
    assert result.fit.status == IDENTIFIED and result.fit.reason == ''
    assert result.health.level != STALE


@pytest.mark.parametrize('where', ['start', 'forced', 'free decay'])
@pytest.mark.parametrize('kind', ['step back', 'step forward', 'gap', 'rate change',
                                  'duplicate'])
def test_a_stamp_fault_is_named_and_the_passage_refused(scenario, tmp_path, kind, where):
    passage = _passage(scenario)
    at_s = _instants(passage, scenario.bridge.span_m)[where]
    t = _changed(passage.time_s, kind, at_s)
    path = _write(tmp_path / 'm.csv', t, passage.acceleration_m_per_s2, passage.pulses_s)
    twin, result, data = _through_the_twin(scenario, path)
    first = data.stamp_faults[0]
    assert first.kind == kind
    if kind == 'rate change':
        # stretches of 50 intervals are compared with the median period: the change is at
        # one end of the stretch named (at its start when most of the record has the new rate)
        assert min(abs(first.at_s - at_s), abs(first.after_s - at_s)) < 50 * PERIOD_S
        assert abs(first.size_s) == pytest.approx(0.02 * PERIOD_S, rel=0.03)
    else:
        assert first.at_s == pytest.approx(at_s, abs=2 * PERIOD_S + 0.01)  # where
        size = {'step back': -0.5, 'step forward': 0.0523 - 10 * PERIOD_S, 'gap': 0.5,
                'duplicate': 9 * PERIOD_S}[kind]
        assert first.size_s == pytest.approx(size, abs=1e-5)                # how large
    # refused with the fault named, never fitted across it; the health did not move
    assert result.fit.status == NOT_IDENTIFIED
    assert kind in result.fit.reason and 'not fitted' in result.fit.reason
    assert math.isnan(result.fit.total_damping_ratio)
    assert result.health.level == STALE and twin.health.state().level == STALE


def test_a_step_back_is_found_even_after_the_rows_were_sorted(scenario, tmp_path):
    # a file re-sorted by time hides the step back in file order: the passage's own samples
    # then hold pairs of equal stamps (an exact 0.5 s step) where the two stretches overlap
    passage = _passage(scenario)
    at_s = _instants(passage, scenario.bridge.span_m)['free decay']
    t = _changed(passage.time_s, 'step back', at_s)
    order = np.argsort(t, kind='stable')
    path = _write(tmp_path / 'sorted.csv', t[order], passage.acceleration_m_per_s2[order],
                  passage.pulses_s)
    _, result, data = _through_the_twin(scenario, path)
    assert data.stamp_faults and data.stamp_faults[0].kind == 'duplicate'
    assert result.fit.status == NOT_IDENTIFIED and 'duplicate' in result.fit.reason


def test_a_step_back_in_a_recording_is_named_and_its_passage_refused(tmp_path, capsys):
    # the recording reader (identify RECORDING.mcap): stamps in receive order, checked there
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'bench'))
    from bench_damage_sweep import write_twin_recording
    from ved_bridge_sim import cli
    from ved_bridge_sim.recording.measured_topics import read_measured_recording

    def step_back(t):
        end = t[int(np.argmax(np.diff(t) > 1.0))]   # the last sample of passage 1
        t = t.copy()
        t[(t >= end - 0.6) & (t <= end)] -= 0.5      # in its free decay (bridge 2: ~1 s)
        return t

    path = write_twin_recording(tmp_path / 'step.mcap', change_stamps=step_back)
    recorded = read_measured_recording(path)
    assert recorded.stamp_faults[0].kind == 'step back'
    assert recorded.stamp_faults[0].size_s == pytest.approx(-0.5, abs=1e-6)
    capsys.readouterr()
    assert cli.main(['identify', str(path), '--no-plots', '--no-compliance', '--out',
                     str(tmp_path / 'id')]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line[:3].strip().isdigit()]
    assert rows[0][2:4] == ['300', 'not']           # passage 1 not identified ...
    assert 'passage 1: sample clock step back of 0.5 s' in out   # ... and why
    assert rows[1][3] != 'not'                      # passage 2 is


def test_an_implausible_stamp_in_a_recording_is_refused_with_one_line(tmp_path, capsys):
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'bench'))
    from bench_damage_sweep import write_twin_recording
    from ved_bridge_sim import cli

    def stamped_in_1938(t):
        t = t.copy()
        t[100] = -1e9
        return t

    path = write_twin_recording(tmp_path / 'old.mcap', change_stamps=stamped_in_1938)
    capsys.readouterr()
    assert cli.main(['identify', str(path), '--no-plots', '--no-compliance', '--out',
                     str(tmp_path / 'id')]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert 'header.stamp must be finite and in [0, 4.1e+09] s, got -1000000000.0' in line
    assert not (tmp_path / 'id').exists()


def test_passages_recorded_at_different_rates_are_no_fault(scenario, tmp_path):
    # a DAQ that records train by train, at 200 Hz and then at 500 Hz: each stretch of the
    # record is judged against its own period
    from ved_bridge_sim.twin.measured_csv import write_measured_csv
    truth = scenario.solver_system()
    rng = np.random.default_rng(4)
    first = emulate_passage(truth, hslm_a('A8'), SPEED, SensorModel(200.0, 0.02), rng, 10.0)
    second = emulate_passage(truth, hslm_a('A3'), SPEED, SensorModel(500.0, 0.02), rng, 80.0)
    path = write_measured_csv(tmp_path / 'two.csv', DEFAULT_DETECTORS, [first, second])
    data = read_measured_csv(path)
    assert data.stamp_faults == ()
    twin = Twin(scenario, TwinSettings(data.detectors))
    results = [twin.process(p) for p in split_passages(
        data.pulses_s, data.time_s, data.acceleration_m_per_s2, stamp_faults=data.stamp_faults)]
    assert [r.fit.status for r in results] == [IDENTIFIED, IDENTIFIED]


def test_the_check_itself_on_a_closed_form_grid():
    t = 100.0 + PERIOD_S * np.arange(4000)
    assert check_stamps(t) == ()
    keep = np.ones(t.size, bool)
    keep[[10, 11, 12, 500, 2000, 2001]] = False      # short dropouts are no fault
    assert check_stamps(t[keep]) == ()
    back = t.copy()
    back[3000:] -= 0.25
    (fault,) = check_stamps(back)
    assert fault == StampFault('step back', t[2999], t[3000] - 0.25, -0.25)
    assert '0.25 s' in fault.text() and f'{t[2999]:.6f}' in fault.text()
    # the expected rate given: a record at 190 Hz is a rate change from its start
    slow = 100.0 + np.arange(400) / 190.0
    (fault,) = check_stamps(slow, PERIOD_S)
    assert fault.kind == 'rate change' and fault.at_s == slow[0]
    assert fault.size_s == pytest.approx(1 / 190 - PERIOD_S, rel=1e-6)


def test_jitter_and_the_demos_dropout_bursts_are_no_fault_on_either_path():
    # 200 Hz, 20 us jitter (the demo's), bursts of 5 lost (gaps of 6 periods) and two bursts
    # meeting (a gap of 11 periods): no fault with the offline tolerances (a gap is over
    # max(0.1 s, 25 periods) = 0.125 s) nor with the live stream's (over 20 periods = 0.1 s)
    rng = np.random.default_rng(1)
    t = 10.0 + PERIOD_S * np.arange(4000) + rng.normal(0.0, 2e-5, 4000)
    keep = np.ones(t.size, bool)
    keep[100:105] = keep[700:705] = keep[2000:2010] = False
    for options in (StampOptions(), STREAM):
        assert check_stamps(t[keep], options=options) == ()
    # the monitor's period rule keeps the grid's period (lost samples only lengthen intervals)
    assert robust_period_s(t[keep]) == pytest.approx(PERIOD_S, rel=0.01)
    assert robust_period_s(t[::2][:1000].tolist() + t[2000:2100].tolist()) == pytest.approx(
        PERIOD_S * 2.0, rel=0.01)   # three quarters of its intervals at twice the period
    # 21 periods lost: a gap for the live stream (0.105 s over 0.1 s), a dropout offline
    keep[3000:3020] = False
    assert check_stamps(t[keep], options=StampOptions()) == ()
    (gap,) = check_stamps(t[keep], options=STREAM)
    assert gap.kind == 'gap' and gap.at_s == t[2999] and gap.after_s == t[3020]
    assert gap.size_s == pytest.approx(20 * PERIOD_S, abs=1e-4)
    assert STREAM.gap_limit_s(PERIOD_S) == pytest.approx(0.1)
    assert StampOptions().gap_limit_s(PERIOD_S) == pytest.approx(0.125)
    assert StampOptions().gap_limit_s(1 / 500) == pytest.approx(0.1)


def test_several_faults_in_one_record_each_where_and_how_large():
    rate_hz = 100.0
    t = list(np.arange(100) / rate_hz)                    # 0.00 .. 0.99
    t += [0.99] * 3                                       # three copies of 0.99
    t += [0.50 + k / rate_hz for k in range(60)]          # the clock back: 0.50 after 0.99
    t += [1.10 + 0.5 + k / rate_hz for k in range(100)]   # 0.5 s lost after 1.09
    t += [2.59 + k / 125.0 for k in range(1, 101)]        # then 125 Hz
    for options in (StampOptions(), STREAM):
        faults = check_stamps(t, options=options)
        assert [(f.kind, f.at_s, f.after_s, f.samples) for f in faults[:3]] == [
            ('duplicate', 0.99, 0.99, 3),                 # one run, its length in samples
            ('step back', 0.99, 0.50, 1),
            ('gap', t[162], 1.60, 1)], faults   # t[162]: 1.09
        assert [f.size_s for f in faults[:3]] == pytest.approx([0.03, -0.5, 0.5])
        rate = faults[3]
        assert len(faults) == 4 and rate.kind == 'rate change'
        # stretches of 50 intervals: the change at 2.59 s lies in the first stretch named
        assert rate.at_s <= 2.59 < rate.at_s + 50 / rate_hz and rate.after_s == t[-1]
        assert rate.size_s == pytest.approx(1 / 125.0 - 1 / rate_hz, rel=1e-6)
        assert [f.text() for f in faults] == [
            'sample stamps duplicate: 4 samples stamped 0.990000 s',
            'sample clock step back of 0.5 s after 0.990000 s (next stamp 0.500000 s)',
            'sample stamps gap of 0.51 s after 1.090000 s (samples lost, or the clock stepped '
            'forward)',
            f'sample rate change from {rate.at_s:.6f} s to 3.390000 s: the period moved by '
            '-2 ms']
        assert faults_text(faults).endswith('(samples lost, or the clock stepped forward); and '
                                            '1 more')
    # half the rate is every other sample lost to the stamps: a dropout, no fault (the live
    # stream counts a passage's valid samples against its duration for that)
    assert check_stamps(list(np.arange(300) / rate_hz) + [2.99 + k / 50.0
                                                          for k in range(1, 200)]) == ()


def test_the_check_refuses_bad_arguments():
    with pytest.raises(ValueError, match='period_s'):
        check_stamps([0.0, 1.0], 0.0)
    with pytest.raises(ValueError, match='period_s'):
        check_stamps([0.0, 1.0], math.nan)
    with pytest.raises(ValueError, match='finite'):     # the callers refuse them first
        check_stamps([math.nan, 1.0])
    with pytest.raises(ValueError, match='max_gap_s'):
        StampOptions(max_gap_s=-1.0)
    with pytest.raises(ValueError, match='min_gap_periods'):
        StampOptions(max_gap_s=0.0, min_gap_periods=0.0)
    assert math.isnan(robust_period_s([1.0])) and math.isnan(robust_period_s([1.0, 1.0]))
    assert math.isnan(period_of_intervals_s([]))


def test_a_damping_above_the_design_is_flagged_not_good_health(scenario, tmp_path):
    # 60 % more damper area than the design: more damping than the dampers were designed to
    # give is what a clock or sensor fault produces, and must not read as healthy dampers
    passage = _passage(scenario, area=1.6)
    path = _write(tmp_path / 'above.csv', passage.time_s, passage.acceleration_m_per_s2,
                  passage.pulses_s)
    twin, result, _ = _through_the_twin(scenario, path)
    assert result.fit.status == IDENTIFIED
    assert result.fit.total_damping_ratio > twin.design_damping_ratio + 3 * \
        result.fit.total_damping_sigma
    assert 'above the design' in result.fit.reason and 'not folded' in result.fit.reason
    assert result.health.level == WARN and 'above the design' in result.health.message
    assert twin.health.state().level == STALE       # nothing folded in


@pytest.mark.slow
def test_trailing_rows_after_the_last_passage_do_not_dilute_its_residual(scenario, tmp_path):
    # the passage recorded for 12 design decay time constants after its exit (the twin takes
    # 10), then 1000 s more of a quiet deck: the residual is the passage's alone
    system = scenario.modal_system()
    tau = 1.0 / (system.total_damping_ratio * system.first_circular_frequency_rad_per_s)
    passage = _passage(scenario, tail_s=12.0 * tau)
    path = _write(tmp_path / 'one.csv', passage.time_s, passage.acceleration_m_per_s2,
                  passage.pulses_s)
    _, alone, _ = _through_the_twin(scenario, path)
    rng = np.random.default_rng(1)
    tail = passage.time_s[-1] + PERIOD_S * np.arange(1, 200_001)   # 1000 s of quiet deck
    t = np.concatenate([passage.time_s, tail])
    a = np.concatenate([passage.acceleration_m_per_s2, rng.normal(0.0, 0.02, tail.size)])
    path = _write(tmp_path / 'tail.csv', t, a, passage.pulses_s)
    _, with_tail, _ = _through_the_twin(scenario, path)
    assert with_tail.prediction.residual_rms_m_per_s2 == pytest.approx(
        alone.prediction.residual_rms_m_per_s2, rel=1e-9)
    assert with_tail.fit.total_damping_ratio == alone.fit.total_damping_ratio


def test_a_two_second_dropout_is_flagged_and_does_not_move_the_health(scenario, tmp_path):
    passage = _passage(scenario)
    at_s = _instants(passage, scenario.bridge.span_m)['free decay']
    keep = (passage.time_s < at_s) | (passage.time_s >= at_s + 2.0)
    path = _write(tmp_path / 'gap.csv', passage.time_s[keep],
                  passage.acceleration_m_per_s2[keep], passage.pulses_s)
    twin, result, _ = _through_the_twin(scenario, path)
    assert result.fit.status == NOT_IDENTIFIED and 'gap of 2' in result.fit.reason
    assert twin.health.state().level == STALE


def test_duplicate_stamps_exact_repeats_dropped_conflicting_values_named(tmp_path):
    t = 10.0 + PERIOD_S * np.arange(200)
    a = np.sin(t)
    head = [MAGIC, '# detector,D1,-150.0', '# detector,D2,-50.0', 'time_s,source,value']
    rows = [f'{x:.6f},acc,{y:.6g}' for x, y in zip(t, a)]
    exact = rows[:50] + [rows[49]] * 3 + rows[50:]
    (tmp_path / 'exact.csv').write_text('\n'.join(head + exact) + '\n')
    data = read_measured_csv(tmp_path / 'exact.csv')
    assert data.duplicates_dropped == 3 and data.stamp_faults == ()
    assert data.time_s.size == 200
    conflict = rows[:50] + [f'{t[49]:.6f},acc,{a[49] + 1.0:.6g}'] + rows[50:]
    (tmp_path / 'conflict.csv').write_text('\n'.join(head + conflict) + '\n')
    data = read_measured_csv(tmp_path / 'conflict.csv')
    assert data.duplicates_dropped == 0
    (fault,) = data.stamp_faults
    assert fault.kind == 'duplicate' and fault.at_s == pytest.approx(t[49])


@pytest.mark.parametrize('row, words', [
    ('10.000000,acc,1e300', ['value must be finite', '1e+300', '[-1000, 1000] m/s^2']),
    ('-1e9,acc,0.1', ['time_s', '-1000000000', '[0, 4.1e+09] s']),
    ('-1e9,D1,1', ['time_s', '-1000000000']),
    ('10.0,disp,5', ['value must be finite', '[-1, 1] m']),
])
def test_implausible_samples_are_refused_with_one_line(tmp_path, row, words):
    head = [MAGIC, '# detector,D1,-150.0', '# detector,D2,-50.0', 'time_s,source,value']
    path = tmp_path / 'bad.csv'
    path.write_text('\n'.join(head + ['9.995,acc,0.0', row]) + '\n')
    with pytest.raises(ValueError) as info:
        read_measured_csv(path)
    text = str(info.value)
    assert f'{path}:6' in text and '\n' not in text
    for word in words:
        assert word in text
