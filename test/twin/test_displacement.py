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

"""Measured mid-span displacement: the CSV format, the emulator and the twin's residual."""

import csv
import subprocess
import sys

import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import time_history
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import (changed_scenario, DEFAULT_DETECTORS, emulate_campaign,
                                          emulate_passage, SensorModel)
from ved_bridge_sim.twin.measured_csv import read_measured_csv, write_measured_csv
from ved_bridge_sim.twin.stream import PassageAssembler
from ved_bridge_sim.twin.twin import split_passages, Twin, TwinSettings


def test_emulated_displacement_is_the_solvers_plus_its_own_noise():
    system = paper_scenario('paper_bridge_1').modal_system()
    train, speed = hslm_a('A8'), 250 / 3.6
    clean = emulate_passage(system, train, speed, SensorModel(500.0, 0.02,
                                                              displacement_noise_rms_m=0.0),
                            np.random.default_rng(1), entry_time_s=10.0)
    offline = time_history(system, train, speed, clean.displacement_time_s - 10.0)
    np.testing.assert_array_equal(clean.displacement_time_s, clean.time_s)
    assert np.abs(clean.displacement_m - offline.displacement_m).max() < 1e-12
    noisy = emulate_passage(system, train, speed, SensorModel(500.0, 0.02,
                                                              displacement_noise_rms_m=3e-5),
                            np.random.default_rng(1), entry_time_s=10.0)
    assert np.std(noisy.displacement_m - offline.displacement_m) == pytest.approx(3e-5, rel=0.05)
    # the displacement noise is drawn last: the acceleration is the same as without it
    none = emulate_passage(system, train, speed, SensorModel(500.0, 0.02),
                           np.random.default_rng(1), entry_time_s=10.0)
    np.testing.assert_array_equal(none.acceleration_m_per_s2, noisy.acceleration_m_per_s2)
    assert none.displacement_m.size == 0
    with pytest.raises(ValueError, match='displacement_noise_rms_m must be None or in'):
        SensorModel(displacement_noise_rms_m=-1.0)


def test_round_trip_with_displacement_and_without(tmp_path):
    scenario = paper_scenario('paper_bridge_1')
    passages = emulate_campaign(scenario, [hslm_a('A8'), hslm_a('A3')], [250 / 3.6, 300 / 3.6],
                                [1.0, 0.8], SensorModel(200.0, 0.02,
                                                        displacement_noise_rms_m=2e-5), seed=2)
    path = write_measured_csv(tmp_path / 'with.csv', DEFAULT_DETECTORS, passages)
    assert '# displacement_axis,up' in path.read_text()
    data = read_measured_csv(path)
    expected = np.concatenate([p.displacement_m for p in passages])
    # written z up with 6 significant digits, read back positive downwards
    np.testing.assert_allclose(data.displacement_m, expected, rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(data.displacement_time_s,
                               np.concatenate([p.displacement_time_s for p in passages]),
                               atol=1e-6)
    # an independent reading with the csv module: the disp rows are z up
    with path.open() as stream:
        rows = list(csv.reader(line for line in stream if not line.startswith('#')))
    disp = [float(r[2]) for r in rows[1:] if r[1] == 'disp']
    assert len(disp) == expected.size
    assert disp[int(np.argmax(np.abs(disp)))] < 0.0       # the deck goes down: z negative
    without = emulate_campaign(scenario, [hslm_a('A8')], [250 / 3.6], [1.0],
                               SensorModel(200.0, 0.02), seed=2)
    plain = write_measured_csv(tmp_path / 'without.csv', DEFAULT_DETECTORS, without)
    assert 'displacement' not in plain.read_text() and ',disp,' not in plain.read_text()
    assert read_measured_csv(plain).displacement_m.size == 0


def test_bad_displacement_lines_are_one_line(tmp_path):
    head = '# ved-bridge measured v1\n# detector,D1,-150.0\n# detector,D2,-50.0\n'
    bad_axis = tmp_path / 'axis.csv'
    bad_axis.write_text(head + '# displacement_axis,sideways\ntime_s,source,value\n')
    with pytest.raises(ValueError, match=r'axis.csv:4: displacement_axis must be one of '
                                         r"\('up', 'down'\), got 'sideways'"):
        read_measured_csv(bad_axis)
    bad_value = tmp_path / 'value.csv'
    bad_value.write_text(head + 'time_s,source,value\n1.0,disp,inf\n')
    with pytest.raises(ValueError, match=r"value.csv:5: value must be finite, got 'inf'"):
        read_measured_csv(bad_value)
    reserved = tmp_path / 'reserved.csv'
    reserved.write_text(head + '# detector,disp,-10.0\ntime_s,source,value\n')
    with pytest.raises(ValueError, match="detector name 'disp' is reserved"):
        read_measured_csv(reserved)


def test_twin_displacement_residual_and_peaks():
    design = paper_scenario('paper_bridge_1')
    truth = changed_scenario(design, 0.7).modal_system()
    train, speed = hslm_a('A8'), 250 / 3.6
    settings = TwinSettings(DEFAULT_DETECTORS, measure_clock_offset=False)
    # the truth is the design and noise-free: the prediction is the measurement
    same = emulate_passage(design.modal_system(), train, speed,
                           SensorModel(500.0, 0.0, detector_jitter_s=0.0,
                                       displacement_noise_rms_m=0.0),
                           np.random.default_rng(0))
    data = split_passages(same.pulses_s, same.time_s, same.acceleration_m_per_s2,
                          displacement_time_s=same.displacement_time_s,
                          displacement_m=same.displacement_m)[0]
    check = Twin(design, settings).process(data).displacement
    peak = np.abs(same.displacement_m).max()
    assert check.n_samples == same.displacement_m.size
    assert check.residual_rms_m < 1e-6 * peak
    assert check.measured_peak_m == peak
    assert check.peak_ratio == pytest.approx(1.0, abs=1e-6)
    # L/600 (EN 1990 A2.4.4.2.3(1))
    assert check.limit_m == pytest.approx(design.bridge.span_m / 600.0)
    assert check.within_limit == (peak <= design.bridge.span_m / 600.0)
    # noisy and with 30 % of the damper area lost: the residual is the noise plus the model
    # error, the measured peak the truth's
    noisy = emulate_passage(truth, train, speed,
                            SensorModel(500.0, 0.02, displacement_noise_rms_m=2e-5),
                            np.random.default_rng(5))
    data = split_passages(noisy.pulses_s, noisy.time_s, noisy.acceleration_m_per_s2,
                          displacement_time_s=noisy.displacement_time_s,
                          displacement_m=noisy.displacement_m)[0]
    result = Twin(design, settings).process(data)
    exact = time_history(truth, train, speed, noisy.displacement_time_s - noisy.entry_time_s)
    true_peak = np.abs(exact.displacement_m).max()
    assert result.displacement.measured_peak_m == pytest.approx(true_peak, abs=1e-4)
    assert result.displacement.residual_rms_m > 2e-5
    # without displacement, no check
    plain = split_passages(noisy.pulses_s, noisy.time_s, noisy.acceleration_m_per_s2)[0]
    assert Twin(design, settings).process(plain).displacement is None


def test_assembler_carries_the_displacement():
    design = paper_scenario('paper_bridge_1').modal_system()
    p = emulate_passage(design, hslm_a('A8'), 250 / 3.6,
                        SensorModel(200.0, 0.01, displacement_noise_rms_m=1e-5),
                        np.random.default_rng(4))
    assembler = PassageAssembler(DEFAULT_DETECTORS, quiet_s=2.0, tail_s=5.0)
    pulses = sorted((t, d.name) for d, times in zip(DEFAULT_DETECTORS, p.pulses_s)
                    for t in times)
    events = sorted([(t, 'acc', a) for t, a in zip(p.time_s, p.acceleration_m_per_s2)]
                    + [(t, 'disp', x) for t, x in zip(p.displacement_time_s, p.displacement_m)]
                    + [(t, name, 0.0) for t, name in pulses], key=lambda e: e[0])
    ready = None
    for t, source, value in events:
        if source == 'acc':
            assembler.add_sample(t, value)
        elif source == 'disp':
            assert assembler.add_displacement(t, value)
        else:
            assembler.add_pulse(source, t)
        if assembler.closed_pulses() is not None:
            span = design.bridge.span_m
            assembler.set_exit(p.entry_time_s + (p.train.length_m + span) / p.speed_m_per_s)
        ready = ready or assembler.take_ready()
    assert ready is not None and ready.complete, ready.faults
    ready = ready.data
    keep = (p.displacement_time_s >= ready.time_s[0]) & (p.displacement_time_s
                                                         <= ready.end_time_s)
    np.testing.assert_array_equal(ready.displacement_m, p.displacement_m[keep])
    assert not assembler.add_displacement(ready.displacement_time_s[0], 0.0)   # out of order
    assert assembler.rejected['displacement out of order'] == 1


@pytest.mark.processes
@pytest.mark.slow
def test_identify_prints_and_writes_the_displacement(tmp_path):
    scenario = paper_scenario('paper_bridge_2', True, 'consistent', 1, True)
    passages = emulate_campaign(scenario, [hslm_a('A8'), hslm_a('A5')], [300 / 3.6, 250 / 3.6],
                                [1.0, 0.7], SensorModel(500.0, 0.02,
                                                        displacement_noise_rms_m=2e-5), seed=7)
    path = write_measured_csv(tmp_path / 'measured.csv', DEFAULT_DETECTORS, passages)
    result = subprocess.run([sys.executable, '-m', 'ved_bridge_sim.cli', 'identify', str(path),
                             '--bridge', 'paper_bridge_2', '--no-plots', '--no-compliance',
                             '--out', str(tmp_path / 'out')],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert 'd peak (mm) meas/pred' in result.stdout
    with (tmp_path / 'out' / 'identify_measured.csv').open(newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 2
    for row, p in zip(rows, passages):
        # the measured peak is the largest |sample| of the passage's displacement
        assert float(row['measured_peak_displacement_m']) == pytest.approx(
            np.abs(p.displacement_m).max(), rel=1e-5)
        assert float(row['displacement_limit_m']) == pytest.approx(
            scenario.bridge.span_m / 600.0)
        assert row['displacement_within_limit'] == 'true'
    # the design passage: residual near the noise; the softened one: larger
    assert float(rows[0]['displacement_residual_rms_m']) == pytest.approx(2e-5, rel=0.3)
    assert float(rows[1]['displacement_residual_rms_m']) > float(
        rows[0]['displacement_residual_rms_m'])
