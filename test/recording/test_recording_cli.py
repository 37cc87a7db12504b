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

"""The recording commands as real processes: recover, play, report exit codes and messages."""

import os
from pathlib import Path
import subprocess
import sys

from mcap.reader import make_reader
import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
from test_report import write_suite_file  # pytest puts test/recording/ on sys.path

from ved_bridge_sim.recording.reading import check_file

pytestmark = pytest.mark.processes

BIN = Path(sys.executable).parent


def _run(*argv, timeout=60):
    done = subprocess.run([str(a) for a in argv], env=dict(os.environ), capture_output=True,
                          text=True, timeout=timeout)
    assert 'Traceback' not in done.stdout + done.stderr
    return done


def test_recover_command(tmp_path):
    good = tmp_path / 'run.mcap'
    write_suite_file(good)
    done = _run(BIN / 'ved-bridge', 'recover', good)
    assert done.returncode == 0 and 'nothing to recover' in done.stdout
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(good.read_bytes()[:good.stat().st_size * 3 // 4])
    done = _run(BIN / 'ved-bridge', 'recover', cut, '-o', tmp_path / 'fixed.mcap')
    assert done.returncode == 0, done.stderr
    assert 'recovered' in done.stdout and str(tmp_path / 'fixed.mcap') in done.stdout
    assert check_file(tmp_path / 'fixed.mcap').ok
    with RosbagsReader(tmp_path / 'fixed.mcap') as bag:
        assert bag.message_count > 1000
    # footer and summary intact, one chunk damaged inside: found and recovered without --force
    data = bytearray(good.read_bytes())
    offset = 8                                              # walk the records to a Chunk
    while data[offset] != 0x06:
        offset += 9 + int.from_bytes(data[offset + 1:offset + 9], 'little')
    length = int.from_bytes(data[offset + 1:offset + 9], 'little')
    for i in range(offset + length - 24, offset + length):  # inside its compressed data
        data[i] ^= 0x5A
    inner = tmp_path / 'inner.mcap'
    inner.write_bytes(bytes(data))
    assert check_file(inner).ok
    done = _run(BIN / 'ved-bridge', 'recover', inner)
    assert done.returncode == 0, done.stderr
    assert 'damaged record(s) inside: recovering' in done.stdout
    assert 'found 1 damaged record(s)' in done.stdout
    text = tmp_path / 'notes.mcap'
    text.write_text('not a recording')
    done = _run(BIN / 'ved-bridge', 'recover', text)
    assert done.returncode == 1 and 'not an MCAP file' in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def test_player_console_script_and_play_command(tmp_path):
    path = tmp_path / 'run.mcap'
    write_suite_file(path)
    done = _run(BIN / 'mcap_player', path, '--rate', '50', '--topics', '/train/passage',
                '/bridge/midspan/acceleration')
    assert done.returncode == 0, done.stderr
    assert 'published 1601 messages' in done.stdout  # 2 passages + 1599 samples
    # a window of recorded time: far fewer samples, the latched passage still first
    done = _run(BIN / 'ved-bridge', 'play', path, '--rate', '50', '--duration', '0.5',
                '--start-offset', '0.1', '--topics', '/train/passage',
                '/bridge/midspan/acceleration')
    assert done.returncode == 0, done.stderr
    count = int(done.stdout.split('published ')[1].split()[0])
    assert 2 < count < 1601 / 4
    done = _run(BIN / 'ved-bridge', 'play', path, '--start-offset', '-1')
    assert done.returncode == 1 and 'start_offset_s must be finite and >= 0' in done.stderr
    done = _run(BIN / 'ved-bridge', 'play', tmp_path / 'missing.mcap')
    assert done.returncode == 1 and 'no such file' in done.stderr


def test_report_command_on_an_empty_file(tmp_path):
    path = tmp_path / 'empty.mcap'
    path.write_bytes(b'')
    done = _run(BIN / 'ved-bridge', 'report', path)
    assert done.returncode == 1 and 'empty file' in done.stderr


def test_play_refuses_bad_rates_and_unknown_topics(tmp_path):
    path = tmp_path / 'run.mcap'
    write_suite_file(path)
    for argv, expected in ((['--rate', 'inf'], 'rate must be finite and > 0, got inf'),
                           (['--rate', '0'], 'rate must be finite and > 0, got 0.0'),
                           (['--clock', '--clock-frequency', '1e9'],
                            'clock_frequency_hz must be finite and in [1, 10000] Hz, got 1000'),
                           (['--topics', '/nonexistent'], "topics ['/nonexistent'] are not in")):
        done = _run(BIN / 'ved-bridge', 'play', path, *argv)
        assert done.returncode == 1 and expected in done.stderr, done.stderr
        assert len(done.stderr.strip().splitlines()) == 1
        assert 'published' not in done.stdout


def test_play_of_a_damaged_file_skips_the_chunk_and_says_so(tmp_path):
    from test_integrity import _damage
    good, damaged, in_chunk = _damage(tmp_path, 'flip')
    with open(good, 'rb') as stream:
        total = make_reader(stream).get_summary().statistics.message_count
    done = _run(BIN / 'ved-bridge', 'play', damaged, '--rate', '50')
    assert done.returncode == 3, done.stderr
    (line,) = [ln for ln in done.stderr.splitlines() if 'DAMAGED' in ln]
    assert f'{in_chunk} messages' in line and 'recover' in line
    assert f'published {total - in_chunk} messages' in done.stdout
