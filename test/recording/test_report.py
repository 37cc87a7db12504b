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

"""The report on a synthetic suite recording, and clear messages for every bad input."""

import csv
import errno
import json
import math
import shutil

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

from ved_bridge_sim import cli
from ved_bridge_sim.recording import suite
from ved_bridge_sim.recording.report import make_report
from ved_bridge_sim.recording.schemas import message_schema
from ved_bridge_sim.recording.writer import McapRecordingWriter

NS = 1_000_000_000
T0 = 1000 * NS
RATE_HZ = 200.0
DURATION_S = 3.0
GAP_S = 5.0
AMPLITUDES = (4.2, 2.1)  # m/s^2: the first passage fails the 3.5 limit, the second passes
DISP_LIMIT_M = 0.05


def _time(ns):
    msg = Imu().header.stamp
    msg.sec, msg.nanosec = divmod(ns, NS)
    return msg


def _status(level, values, name='compliance_monitor: passage verdict'):
    return DiagnosticStatus(level=bytes([level]), name=name, message='m', values=[
        KeyValue(key=k, value=str(v)) for k, v in values.items()])


def _acc(t):
    """Synthetic acceleration [m/s^2, z up] and displacement [m, z up] of passage k."""
    k = 0 if t < GAP_S else 1
    local = t - k * GAP_S
    a = AMPLITUDES[k] * math.sin(2 * math.pi * 2.0 * local) * math.exp(-0.1 * local)
    return a, -0.004 * (1 + k) * math.sin(math.pi * local / DURATION_S) ** 2


def write_suite_file(path, extra_topic=False, chunk_size_bytes=256 * 1024):
    writer = McapRecordingWriter(path, fsync=False, chunk_size_bytes=chunk_size_bytes)
    writer.start()
    channel = {}
    for topic, type_name in suite.TOPIC_TYPES.items():
        schema = message_schema(type_name)
        channel[topic] = writer.add_channel(topic, writer.add_schema(schema),
                                            [suite.TOPIC_QOS[topic]], schema.type_hash)

    def put(topic, stamp_ns, msg, delay_ns=1_000_000):
        writer.add_message(channel[topic], stamp_ns + delay_ns, serialize_message(msg), stamp_ns)

    for k, amplitude in enumerate(AMPLITUDES):
        entry = T0 + int(k * GAP_S * NS)
        names = [f'HSLM-A8/axle_{i}' for i in range(1, 5)]
        passage = JointState(name=names, position=[0.0, -3.0, -18.0, -21.0],
                             velocity=[79.58] * 4, effort=[170e3] * 4)
        passage.header.stamp = _time(entry)
        put(suite.PASSAGE, entry, passage)
        for i, offset in enumerate((0.0, 3.0, 18.0, 21.0)):
            if k == 1 and i == 3:
                continue  # one axle event lost in the second passage
            stamp = entry + int(offset / 79.58 * NS)
            event = JointState(name=[names[i]], position=[0.0], velocity=[79.58],
                               effort=[170e3])
            event.header.stamp = _time(stamp)
            delay = int(0.3 * NS) if (k, i) == (0, 2) else 1_000_000  # one late event
            put(suite.AXLE_EVENTS, stamp, event, delay)
        level = 2 if amplitude > 3.5 else 0
        verdict = DiagnosticArray(status=[_status(level, {
            'Train': 'HSLM-A8', 'Speed (km/h)': 286.5,
            'Peak acceleration (m/s^2)': amplitude, 'Acceleration limit (m/s^2)': 3.5,
            'Displacement limit (m)': DISP_LIMIT_M, 'Verdict': 'fail' if level else 'pass'})])
        verdict.header.stamp = _time(entry)
        peaks = DiagnosticArray(status=[_status(0, {
            'Train': 'HSLM-A8', 'Peak acceleration (m/s^2)': amplitude * 1.001,
            'Peak displacement (m)': 0.004 * (1 + k)}, 'bridge_simulator: passage peaks')])
        peaks.header.stamp = _time(entry)
        put(suite.VERDICT, entry + int(DURATION_S * NS), verdict)
        put(suite.PASSAGE_PEAKS, entry + int(DURATION_S * NS), peaks)
    n = int((GAP_S + DURATION_S) * RATE_HZ)
    for i in range(n):
        if i == 100:
            continue  # one lost sample
        t = i / RATE_HZ
        stamp = T0 + int(round(t * NS))
        a, w = _acc(t)
        imu = Imu()
        imu.header.stamp = _time(stamp)
        imu.linear_acceleration.z = a
        point = PointStamped()
        point.header.stamp = _time(stamp)
        point.point.z = w
        put(suite.ACCELERATION, stamp, imu)
        put(suite.DISPLACEMENT, stamp, point)
        if i % 100 == 0:
            simulator = _status(0, {'Samples published': i + 1 - (i > 100),
                                    'Late axles': 2 if t >= 2.0 else 0},
                                'bridge_simulator: engine')
            diag = DiagnosticArray(status=[_status(2 if abs(a) > 3.5 else 0, {},
                                                   'compliance_monitor'), simulator])
            diag.header.stamp = _time(stamp)
            put(suite.DIAGNOSTICS, stamp, diag)
    if extra_topic:
        schema = message_schema('std_msgs/msg/String')
        other = writer.add_channel('/chatter', writer.add_schema(schema), [], schema.type_hash)
        writer.add_message(other, T0, serialize_message(String(data='hi')), T0)
    writer.finish()


@pytest.mark.slow
def test_report_table_plots_and_csv(tmp_path):
    path = tmp_path / 'run.mcap'
    write_suite_file(path, extra_topic=True)
    result = make_report(path)
    assert result.folder == tmp_path / 'run_report'
    first, second = result.rows
    times = [i / RATE_HZ for i in range(int((GAP_S + DURATION_S) * RATE_HZ)) if i != 100]
    for row, lo, hi in ((first, 0.0, GAP_S), (second, GAP_S, 1e9)):
        window = [t for t in times if lo <= t < hi]
        peak_t = max(window, key=lambda t: abs(_acc(t)[0]))
        assert row.peak_acceleration_m_per_s2 == pytest.approx(abs(_acc(peak_t)[0]), rel=1e-12)
        assert row.time_of_peak_acceleration_s == pytest.approx(T0 / NS + peak_t, abs=1e-6)
        assert row.peak_displacement_m == pytest.approx(
            max(abs(_acc(t)[1]) for t in window), rel=1e-12)
        assert row.train == 'HSLM-A8' and row.speed_kmh == pytest.approx(79.58 * 3.6)
    # one sample lost in the first passage: the streams do not cover it, so not judged
    assert (first.monitor_verdict, first.stream_verdict) == ('fail', 'incomplete')
    assert first.stream_incomplete_reason == ('acceleration: 1 samples lost (1 lost in gaps); '
                                              'displacement: 1 samples lost (1 lost in gaps)')
    # one axle event lost in the second: its streams cover the window, but they are no
    # evidence that the whole train crossed
    assert (second.monitor_verdict, second.stream_verdict) == ('pass', 'incomplete')
    assert second.stream_incomplete_reason == '3 of 4 axles recorded'
    assert (second.axles_received, second.axles_announced) == (3, 4)
    assert first.acceleration_margin_m_per_s2 == pytest.approx(
        3.5 - first.peak_acceleration_m_per_s2)
    assert first.displacement_limit_m == DISP_LIMIT_M
    assert (first.axles_announced, first.axles_received, first.axles_late) == (4, 4, 1)
    assert (second.axles_announced, second.axles_received, second.axles_late) == (4, 3, 0)
    assert first.missing_samples == 1 and second.missing_samples == 0
    assert (first.simulator_late_axles, second.simulator_late_axles) == (2, 0)
    assert any('samples published' in note and '(0 missing from the file)' in note
               for note in result.notes), result.notes
    assert first.exact_peak_acceleration_m_per_s2 == pytest.approx(AMPLITUDES[0] * 1.001)
    assert any('/chatter' in note for note in result.notes)
    names = {p.name for p in result.files}
    assert {'passage_1.png', 'passage_2.png', 'peaks.png', 'summary.md', 'summary.csv',
            'acceleration.csv', 'displacement.csv', 'axle_events.csv'} <= names
    for png in ('passage_1.png', 'peaks.png'):
        assert (result.folder / png).read_bytes()[:4] == b'\x89PNG'
    with open(result.folder / 'acceleration.csv') as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == len(times)
    assert float(rows[7]['acceleration_z_m_per_s2']) == pytest.approx(_acc(times[7])[0])
    with open(result.folder / 'summary.csv') as stream:
        summary = list(csv.DictReader(stream))
    assert [r['monitor_verdict'] for r in summary] == ['fail', 'pass']


def test_report_command_prints_the_table(tmp_path, capsys):
    path = tmp_path / 'run.mcap'
    write_suite_file(path)
    assert cli.main(['report', str(path), '--no-plots']) == 0
    out = capsys.readouterr().out
    assert '| 1 | HSLM-A8 |' in out and 'fail' in out and 'pass' in out
    assert str(tmp_path / 'run_report') in out


def _unknown_only(path):
    writer = McapRecordingWriter(path, fsync=False)
    writer.start()
    schema = message_schema('std_msgs/msg/String')
    channel = writer.add_channel('/chatter', writer.add_schema(schema), [], schema.type_hash)
    writer.add_message(channel, 1, serialize_message(String(data='x')), 1)
    # a suite topic name with the wrong type
    wrong = writer.add_channel(suite.ACCELERATION, writer.add_schema(schema), [], '')
    writer.add_message(wrong, 2, serialize_message(String(data='y')), 2)
    writer.finish()


@pytest.mark.parametrize('case,expected', [
    ('empty', 'empty file'),
    ('text', 'not an MCAP file'),
    ('truncated', 'recover'),
    ('no_summary', 'no summary'),
    ('unknown', 'type std_msgs/msg/String, expected sensor_msgs/msg/Imu'),
    ('missing', 'no such file'),
])
def test_bad_input_gives_one_clear_line(tmp_path, capsys, case, expected):
    path = tmp_path / 'bad.mcap'
    if case == 'empty':
        path.write_bytes(b'')
    elif case == 'text':
        path.write_text('time,acceleration\n0,1\n')
    elif case in ('truncated', 'no_summary'):
        write_suite_file(tmp_path / 'good.mcap')
        shutil.copy(tmp_path / 'good.mcap', path)
        data = path.read_bytes()
        if case == 'truncated':
            path.write_bytes(data[:len(data) * 2 // 3])
        else:  # keep the data section, end it with a footer that points to no summary
            with open(path, 'wb') as stream:
                stream.write(data[:len(data) - 8 - 29])
                stream.write(bytes([0x02]) + (20).to_bytes(8, 'little') + bytes(20)
                             + b'\x89MCAP0\r\n')
    elif case == 'unknown':
        _unknown_only(path)
    code = cli.main(['report', str(path)])
    err = capsys.readouterr().err
    assert code == 1
    assert expected in err and 'Traceback' not in err
    assert len(err.strip().splitlines()) == 1


def test_report_on_a_file_written_by_mcap_ros2(tmp_path):
    """A zstd-chunked file from another writer, without QoS metadata or provenance."""
    from mcap_ros2.writer import Writer

    from ved_bridge_sim.recording.schemas import message_definition
    path = tmp_path / 'foreign.mcap'
    with open(path, 'wb') as stream:
        writer = Writer(stream)
        imu = writer.register_msgdef('sensor_msgs/msg/Imu',
                                     message_definition('sensor_msgs/msg/Imu'))
        point = writer.register_msgdef('geometry_msgs/msg/PointStamped',
                                       message_definition('geometry_msgs/msg/PointStamped'))
        for i in range(500):
            stamp = T0 + i * 5_000_000
            header = {'stamp': {'sec': stamp // NS, 'nanosec': stamp % NS}, 'frame_id': 'x'}
            a, w = _acc(i * 0.005)
            writer.write_message(suite.ACCELERATION, imu, {
                'header': header, 'linear_acceleration': {'x': 0.0, 'y': 0.0, 'z': a}},
                log_time=stamp, publish_time=stamp)
            writer.write_message(suite.DISPLACEMENT, point, {
                'header': header, 'point': {'x': 0.0, 'y': 0.0, 'z': w}},
                log_time=stamp, publish_time=stamp)
        writer.finish()
    result = make_report(path, plots=False)
    (row,) = result.rows
    expected = max(abs(_acc(i * 0.005)[0]) for i in range(500))
    assert row.peak_acceleration_m_per_s2 == pytest.approx(expected, rel=1e-12)
    assert row.monitor_verdict == 'none' and row.stream_verdict == 'fail'  # 4.2 > 3.5 m/s^2
    assert row.samples == 500 and row.missing_samples == 0


SPAN_M, N0_HZ = 20.0, 4.0          # the monitor's recorded span and first frequency
SPEED_M_PER_S = 79.58
OFFSETS_M = (0.0, 3.0, 18.0, 21.0)


def _covering_file(path, first_s, last_s, monitor_values=None):
    """One passage at T0; both streams at 200 Hz from T0 + first_s to T0 + last_s only."""
    writer = McapRecordingWriter(path, fsync=False)
    writer.start()
    writer.add_metadata(suite.NODE_PARAMETERS_RECORD, {
        'node': '/compliance_monitor', 'parameters_json': json.dumps(
            {'span_m': SPAN_M, 'first_frequency_hz': N0_HZ, 'scenario_file': ''})})
    channel = {}
    for topic in (suite.PASSAGE, suite.ACCELERATION, suite.DISPLACEMENT, suite.VERDICT):
        schema = message_schema(suite.TOPIC_TYPES[topic])
        channel[topic] = writer.add_channel(topic, writer.add_schema(schema),
                                            [suite.TOPIC_QOS[topic]], schema.type_hash)
    passage = JointState(name=[f'HSLM-A8/axle_{i}' for i in range(1, 5)],
                         position=[-x for x in OFFSETS_M], velocity=[SPEED_M_PER_S] * 4,
                         effort=[170e3] * 4)
    passage.header.stamp = _time(T0)
    writer.add_message(channel[suite.PASSAGE], T0, serialize_message(passage), T0)
    if monitor_values is not None:
        verdict = DiagnosticArray(status=[_status(1, monitor_values)])
        verdict.header.stamp = _time(T0)
        writer.add_message(channel[suite.VERDICT], T0 + 2 * NS, serialize_message(verdict), T0)
    for k in range(int(round(first_s * RATE_HZ)), int(round(last_s * RATE_HZ)) + 1):
        stamp = T0 + k * 5_000_000
        imu = Imu()
        imu.header.stamp = _time(stamp)
        imu.linear_acceleration.z = 0.5
        point = PointStamped()
        point.header.stamp = _time(stamp)
        point.point.z = -0.001
        writer.add_message(channel[suite.ACCELERATION], stamp, serialize_message(imu), stamp)
        writer.add_message(channel[suite.DISPLACEMENT], stamp, serialize_message(point), stamp)
    writer.finish()


def test_lost_samples_cover_the_start_and_end_of_the_passage(tmp_path):
    path = tmp_path / 'late_start.mcap'
    _covering_file(path, 0.2, 0.6)      # starts 0.2 s late, stops 0.6 s after the entry
    (row,) = make_report(path, plots=False).rows
    # the passage lasts from the first entry to the last axle's exit plus 2 / n0 (the
    # monitor's free vibration): (21 + 20) m / 79.58 m/s + 0.5 s = 1.01521 s, i.e. the grid
    # slots k = 0..203 of 5 ms; the streams hold k = 40..120 (81 samples): 123 are lost
    duration_s = (OFFSETS_M[-1] + SPAN_M) / SPEED_M_PER_S + 2.0 / N0_HZ
    assert row.covered_until_s == pytest.approx(T0 / NS + duration_s, abs=1e-8)
    assert row.samples == 81
    assert row.missing_samples == math.ceil(duration_s * RATE_HZ) - 81 == 123
    assert row.stream_verdict == 'incomplete'       # 0.5 m/s^2 would otherwise pass
    assert 'starts 0.200 s after the first entry' in row.stream_incomplete_reason
    assert 'ends 0.415 s before the passage does' in row.stream_incomplete_reason


def test_a_stream_missing_during_the_passage_and_the_monitors_incomplete_verdict(tmp_path):
    path = tmp_path / 'missing.mcap'
    reason = 'acceleration stream stopped 0.4 s into the passage'
    _covering_file(path, 3.0, 4.0, monitor_values={
        'Train': 'HSLM-A8', 'Speed (km/h)': 286.5, 'Peak acceleration (m/s^2)': 0.5,
        'Acceleration limit (m/s^2)': 3.5, 'Displacement limit (m)': DISP_LIMIT_M,
        'Verdict': 'incomplete', 'Complete': 'false', 'Incomplete reason': reason})
    result = make_report(path, plots=False)
    (row,) = result.rows
    assert row.stream_verdict == 'incomplete'
    assert 'acceleration: no sample during the passage (203 samples lost)' in \
        row.stream_incomplete_reason
    assert (row.monitor_verdict, row.monitor_incomplete_reason) == ('incomplete', reason)
    assert any(reason in note for note in result.notes)


@pytest.mark.parametrize('option,value', [
    ('--acceleration-limit', 'nan'), ('--acceleration-limit', '0'),
    ('--acceleration-limit', '-3.5'), ('--acceleration-limit', 'inf'),
    ('--displacement-limit', 'nan'), ('--displacement-limit', '0'),
    ('--late-threshold', '-1'), ('--late-threshold', 'nan')])
def test_bad_limits_are_refused_with_one_line(tmp_path, capsys, option, value):
    path = tmp_path / 'run.mcap'
    write_suite_file(path)
    assert cli.main(['report', str(path), '--no-plots', option, value]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert option[2:].replace('-', ' ') in line and value in line and 'must be finite' in line
    assert not (tmp_path / 'run_report').exists()


def test_a_full_disk_leaves_no_partial_report(tmp_path, capsys, monkeypatch):
    from ved_bridge_sim.recording import report

    path = tmp_path / 'run.mcap'
    write_suite_file(path)
    written = []
    real = report._write_csv

    def write_then_fill(target, header, rows):
        if len(written) == 3:  # the fourth CSV: a partial file, then no space
            target.write_text('stamp_s,')
            raise OSError(errno.ENOSPC, 'No space left on device', str(target))
        written.append(target)
        real(target, header, rows)

    monkeypatch.setattr(report, '_write_csv', write_then_fill)
    assert cli.main(['report', str(path), '--no-plots']) == 1
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert 'No space left on device' in line and 'passages.csv' in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ['run.mcap', 'run_report']
    assert list((tmp_path / 'run_report').iterdir()) == []
