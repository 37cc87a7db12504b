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
The twin's graph end to end.

sensor_emulator -> twin -> mcap_recorder as three processes over DDS, then ``ved-bridge report``
and ``ved-bridge identify`` on the file.

Independent values: the emulator's campaign regenerated here from its seed (the samples it
must have sent, their truth), the recording read back with the ``mcap`` / ``mcap_ros2``
readers (not ours), and the library twin on those samples.
"""

import csv
import math
import shutil
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest

from ved_bridge_sim import contract as c
from ved_bridge_sim.cli import main as cli
from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.nodes.twin_graph import run_twin_graph, TwinGraphOptions
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.trains import get_train
from ved_bridge_sim.recording.report import make_report
from ved_bridge_sim.twin.emulator import DEFAULT_DETECTORS, emulate_campaign, SensorModel
from ved_bridge_sim.twin.prediction import predict_acceleration
from ved_bridge_sim.twin.twin import split_passages, Twin, TwinSettings

pytestmark = [pytest.mark.processes, pytest.mark.slow]

SCENARIO = 'bridge_2_veds.yaml'
TRAINS = ['HSLM-A8', 'HSLM-A4', 'HSLM-A2']
SPEEDS_KMH = [300.0, 280.0, 260.0]
AREAS = [1.0, 0.85, 0.7]
RATE_HZ, NOISE, OFFSET_S, SEED, GAP_S = 200.0, 0.01, 0.02, 11, 5.0


def _read(path, topic):
    """(log time ns, decoded message) of a topic, with the mcap package's own reader."""
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [(m.log_time, d) for _, _, m, d in reader.iter_decoded_messages(topics=[topic])]


def _ns(stamp):
    return stamp.sec * c.NS_PER_S + stamp.nanosec


@pytest.fixture(scope='module')
def recorded(tmp_path_factory, own_ros_domain_module):
    folder = tmp_path_factory.mktemp('twin_graph')
    path = folder / 'twin.mcap'
    recorder = [sys.executable, '-m', 'ved_bridge_sim.nodes.mcap_recorder', '--ros-args',
                '-p', f'output_path:={path}']
    run = run_twin_graph(TwinGraphOptions(
        TRAINS, SPEEDS_KMH, AREAS, scenario_file=SCENARIO, sample_rate_hz=RATE_HZ,
        noise_rms_m_per_s2=NOISE, clock_offset_s=OFFSET_S, seed=SEED, gap_s=GAP_S,
        real_time_factor=4.0, extra_processes=[recorder], log_dir=str(folder / 'logs'),
        timeout_s=300.0))
    scenario = load_scenario(resolve_config_file(SCENARIO))
    campaign = emulate_campaign(scenario, [get_train(t) for t in TRAINS],
                                [v / 3.6 for v in SPEEDS_KMH], AREAS,
                                SensorModel(RATE_HZ, NOISE, clock_offset_s=OFFSET_S), SEED,
                                gap_s=GAP_S)
    return path, run, scenario, campaign


@pytest.mark.ros
def test_no_sample_lost_while_the_twin_identifies(recorded):
    path, run, _, campaign = recorded
    sent_samples = sum(p.time_s.size for p in campaign)
    sent_pulses = sum(x.size for p in campaign for x in p.pulses_s)
    assert run.settled, (run.emulator, run.latest_health)
    assert int(run.emulator[c.SAMPLES_PUBLISHED_KEY]) == sent_samples
    assert int(run.emulator[c.PULSES_PUBLISHED_KEY]) == sent_pulses
    # everything the emulator sent reached the twin, which identified every passage meanwhile
    assert int(run.latest_health[c.SAMPLES_RECEIVED_KEY]) == sent_samples
    assert int(run.latest_health[c.PULSES_RECEIVED_KEY]) == sent_pulses
    assert run.latest_health[c.SAMPLES_REJECTED_KEY] == '0'
    assert [p[c.FIT_STATUS_KEY] for p in run.passages] == ['identified'] * len(TRAINS)
    # and the recorder: the measured samples as the emulator made them
    samples = _read(path, c.MEASURED_ACCELERATION.name)
    assert len(samples) == sent_samples
    stamps = np.array([_ns(d.header.stamp) for _, d in samples])
    values = np.array([-d.linear_acceleration.z for _, d in samples])
    expected_t = np.concatenate([p.time_s for p in campaign])
    expected_a = np.concatenate([p.acceleration_m_per_s2 for p in campaign])
    order = np.argsort(stamps, kind='stable')
    assert np.array_equal(stamps[order], np.round(expected_t * 1e9).astype(np.int64))
    assert np.allclose(values[order], expected_a, rtol=0, atol=1e-12)
    assert len(_read(path, c.WHEEL_DETECTORS.name)) == sent_pulses
    # rosbags (another independent reader) sees the twin's topics with their types and counts
    from rosbags.rosbag2 import Reader as RosbagsReader

    with RosbagsReader(path) as bag:
        by_topic = {x.topic: x for x in bag.connections}
        for topic in c.TWIN_TOPICS:
            assert by_topic[topic.name].msgtype == topic.type_name
        assert by_topic[c.MEASURED_ACCELERATION.name].msgcount == sent_samples
        assert by_topic[c.WHEEL_DETECTORS.name].msgcount == sent_pulses


@pytest.mark.ros
def test_passages_find_the_truth_and_the_prediction_is_the_exact_model(recorded):
    path, run, scenario, campaign = recorded
    for values, truth in zip(run.passages, campaign):
        assert values[c.TRAIN_KEY] == truth.train.name
        n0, n0_sigma = (float(values[c.FIRST_FREQUENCY_KEY]),
                        float(values[c.FIRST_FREQUENCY_SIGMA_KEY]))
        xi, xi_sigma = (float(values[c.DAMPING_RATIO_KEY]),
                        float(values[c.DAMPING_RATIO_SIGMA_KEY]))
        assert abs(n0 - truth.first_frequency_hz) < 4 * n0_sigma
        assert abs(xi - truth.total_damping_ratio) < 4 * xi_sigma
        assert float(values[c.TIMING_OFFSET_KEY]) == pytest.approx(OFFSET_S, abs=3e-3)
    # the predicted topic: the exact solver for the identified train at the measured stamps
    predicted = _read(path, c.PREDICTED_ACCELERATION.name)
    assert len(predicted) == sum(int(p[c.PREDICTED_SAMPLES_KEY]) for p in run.passages)
    stamps = np.array([_ns(d.header.stamp) for _, d in predicted]) / c.NS_PER_S
    values = np.array([-d.linear_acceleration.z for _, d in predicted])
    offline = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    for passage in campaign:
        data = split_passages(tuple(np.round(x * 1e9) / 1e9 for x in passage.pulses_s),
                              np.round(passage.time_s * 1e9) / 1e9,
                              passage.acceleration_m_per_s2)[0]
        result = offline.process(data)
        inside = (stamps >= data.time_s[0] - 1.5) & (stamps <= data.time_s[-1])
        exact = predict_acceleration(offline.system, result.train, stamps[inside], 0.0)
        peak = np.max(np.abs(exact))
        assert inside.sum() > 100 and np.max(np.abs(values[inside] - exact)) < 1e-9 * peak


@pytest.mark.ros
def test_identify_on_the_recording_equals_the_library_twin(recorded, tmp_path, capsys):
    path, run, scenario, _ = recorded
    assert cli(['identify', str(path), '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'every record checked' in out and f'{len(TRAINS)} passages' in out
    with open(tmp_path / 'identify_twin.csv') as stream:
        rows = list(csv.DictReader(stream))
    # the library twin on the samples as the mcap package reads them from the file
    samples = _read(path, c.MEASURED_ACCELERATION.name)
    t = np.array([_ns(d.header.stamp) for _, d in samples]) / c.NS_PER_S
    a = np.array([-d.linear_acceleration.z for _, d in samples])
    order = np.argsort(t, kind='stable')
    pulses = {}
    for _, d in _read(path, c.WHEEL_DETECTORS.name):
        pulses.setdefault(d.source, []).append(_ns(d.time_ref) / c.NS_PER_S)
    offline = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    library = [offline.process(p) for p in split_passages(
        tuple(np.sort(pulses[d.name]) for d in DEFAULT_DETECTORS), t[order], a[order], 2.0)]
    assert len(rows) == len(library) == len(TRAINS)
    for row, result, live in zip(rows, library, run.passages):
        assert row['train'] == result.train.matched == live[c.TRAIN_KEY]
        assert float(row['n0_hz']) == pytest.approx(result.fit.first_frequency_hz, rel=1e-9)
        assert float(row['xi_total']) == pytest.approx(result.fit.total_damping_ratio,
                                                       rel=1e-9)
        assert row['health'] == result.health.level
        # (the CSV's 10 significant digits)
        # the live twin cut its passages by itself (its own windows): the same fit, closely
        assert float(row['n0_hz']) == pytest.approx(float(live[c.FIRST_FREQUENCY_KEY]),
                                                    rel=1e-4)
        assert float(row['xi_total']) == pytest.approx(float(live[c.DAMPING_RATIO_KEY]),
                                                       rel=2e-2)


@pytest.mark.ros
def test_report_shows_the_twin_passages_and_a_damaged_copy_is_refused(recorded, tmp_path,
                                                                      capsys):
    path, run, _, campaign = recorded
    result = make_report(path, tmp_path / 'report')
    assert '## Twin passages' in result.table
    for train in TRAINS:
        assert f'| {train} |' in result.table
    names = {p.name for p in result.files}
    assert {'twin_trend.png', 'twin_passages.csv', 'twin.md', 'predicted.csv'} <= names
    with open(tmp_path / 'report' / 'twin_passages.csv') as stream:
        rows = list(csv.DictReader(stream))
    for row, truth in zip(rows, campaign):
        # the truth column comes from the run configuration (absent here: not a demo run)
        assert math.isnan(float(row['truth_xi_total']))
        assert row['fit_status'] == 'identified'
    assert any('received by the twin' in n and 'DIFFER' not in n for n in result.notes)
    # one flipped byte at a third of the file: identify refuses the file, naming the damage
    damaged = tmp_path / 'damaged.mcap'
    shutil.copy(path, damaged)
    data = bytearray(damaged.read_bytes())
    data[len(data) // 3] ^= 0xFF
    damaged.write_bytes(bytes(data))
    capsys.readouterr()
    assert cli(['identify', str(damaged), '--out', str(tmp_path / 'id')]) == 2
    error = capsys.readouterr().err
    assert 'identify refuses a damaged file' in error and 'DAMAGED' in error
    assert not (tmp_path / 'id').exists()


def test_demo_twin_through_the_graph_goes_warn_then_error_and_is_reported(tmp_path):
    import os
    import signal
    import subprocess

    # its own session: on a timeout the demo and the nodes it started are stopped together
    demo = subprocess.Popen(
        [sys.executable, '-m', 'ved_bridge_sim.cli', 'demo', '--twin', '--passages', '8',
         '--final-area', '0.4', '-o', str(tmp_path)], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = demo.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        os.killpg(demo.pid, signal.SIGINT)
        stdout, stderr = demo.communicate(timeout=30)
        pytest.fail(f'demo --twin did not finish in 300 s: {stdout} {stderr}')
    assert demo.returncode == 0, stdout + stderr
    rows = [line.split() for line in stdout.splitlines()
            if line[:3].strip().isdigit()]
    assert len(rows) == 8
    levels = [r[6] for r in rows]
    assert levels[0] == 'OK' and 'WARN' in levels and 'ERROR' in levels
    assert levels.index('WARN') < levels.index('ERROR')
    speeds = [float(line.rsplit('above ', 1)[1].split()[0]) for line in
              stdout.splitlines() if line[:3].strip().isdigit() and 'above' in line]
    assert speeds[-1] < speeds[0]
    # the report of the recording: one row per passage with the emulator's truth beside it
    report = tmp_path / 'twin_demo_report'
    assert (report / 'twin_trend.png').read_bytes()[:4] == b'\x89PNG'
    with open(report / 'twin_passages.csv') as stream:
        table = list(csv.DictReader(stream))
    assert [int(r['passage']) for r in table] == list(range(1, 9))
    truth = [float(r['truth_xi_total']) for r in table]
    assert truth[-1] < truth[0]
    for r in table:
        assert abs(float(r['xi_total']) - float(r['truth_xi_total'])) < 4 * float(
            r['xi_total_sigma']) + 1e-3
    assert 'sent by the emulator' in (report / 'summary.md').read_text()
