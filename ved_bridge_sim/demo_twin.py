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
``ved-bridge demo --twin``: the digital twin through the ROS graph, recorded and reported.

``sensor_emulator`` publishes an emulated campaign (twenty passages of random HSLM-A trains at
200-320 km/h while the damper shear area falls linearly from 100 % to ``--final-area``: the
softening, configurable) as the measured Imu and the wheel-detector pulses; the ``twin`` node
identifies each passage, tracks n0 and xi_T, re-runs the envelope at the identified damping
and publishes its passage status, its prediction and the damper health; the MCAP recorder
records every topic of the suite (nodes/twin_graph.py: the machinery of ``ved_bridge_graph``);
``ved-bridge report`` then writes the twin's table per passage and the trend plot with the
design value and the emulator's truth (from the run configuration in the recording). The data
clock runs ``--real-time-factor`` times real time (the emulator's; stamps are the sensors'
clocks). ``--no-ros`` runs the library twin on an emulated CSV instead
(analysis/commands/twin_demo_command.py).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import random
import re
import sys
import time

import numpy as np
import yaml

from . import contract as c
from .physics.trains import HSLM_A_NAMES

DEFAULT_REAL_TIME_FACTOR = 8.0
SAMPLE_RATE_HZ = 200.0          # the emulator's and the twin's default rate
_EXCEEDS = re.compile(r'(HSLM-A\d+) exceeds ([\d.]+) m/s\^2 above (\d+) km/h')


def campaign(passages: int, final_area: float,
             seed: int) -> tuple[list[str], list[float], list[float]]:
    """Trains, speeds [km/h] and remaining damper areas [-], one a passage (seeded)."""
    rng = np.random.default_rng(seed)
    trains = [HSLM_A_NAMES[k] for k in rng.integers(0, len(HSLM_A_NAMES), passages)]
    speeds = [float(v) for v in rng.uniform(200.0, 320.0, passages)]
    factors = [float(f) for f in np.linspace(1.0, final_area, passages)]
    return trains, speeds, factors


def truth(scenario_file: Path, factors: list[float]) -> list[dict[str, float]]:
    """Return the emulator's truth per passage: n0 and xi_T of the changed scenario."""
    from .physics.scenario import load_scenario
    from .twin.emulator import changed_scenario

    scenario = load_scenario(scenario_file)
    out = []
    for k, factor in enumerate(factors, start=1):
        system = changed_scenario(scenario, factor).modal_system()
        out.append({'passage': k, 'shear_area_factor': factor,
                    'n0_hz': float(system.first_frequency_hz),
                    'xi_total': float(system.total_damping_ratio)})
    return out


def _critical(sentence: str) -> str:
    found = _EXCEEDS.search(sentence)
    if found:
        return f'{found.group(1)} exceeds {found.group(2)} m/s^2 above {found.group(3)} km/h'
    return 'every HSLM-A train below the limit' if 'stays below' in sentence else sentence[:40]


def run_twin_graph_demo(bridge: int, output_dir: Path, passages: int = 20,
                        final_area: float = 0.55, real_time_factor: float = 8.0,
                        seed: int = 2026, plots: bool = True) -> int:
    """Emulator -> twin -> recorder, then the report; 0 when every passage and sample came."""
    from .config_files import resolve_config_file
    from .nodes.graph import GraphError
    from .nodes.twin_graph import run_twin_graph, TwinGraphOptions
    from .recording.errors import RecordingInputError
    from .recording.report import make_report

    if not 2 <= passages <= 200:
        raise ValueError(f'--passages must be in [2, 200] for the twin demo, got {passages}')
    if not 0.05 <= final_area <= 1.0:
        raise ValueError(f'--final-area must be in [0.05, 1], got {final_area}')
    if not (math.isfinite(real_time_factor) and 0.1 <= real_time_factor <= 50.0):
        raise ValueError(f'--real-time-factor must be in [0.1, 50] for the twin demo, got '
                         f'{real_time_factor}')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 101))
    started = time.monotonic()
    output_dir.mkdir(parents=True, exist_ok=True)
    scenario_file = resolve_config_file(f'bridge_{bridge}_veds.yaml')
    trains, speeds, factors = campaign(passages, final_area, seed)
    expected = truth(scenario_file, factors)
    recording = output_dir / 'twin_demo.mcap'
    recording.unlink(missing_ok=True)
    config = {'demo': 'twin', 'bridge': f'paper_bridge_{bridge}', 'trains': trains,
              'speeds_kmh': speeds, 'shear_area_factors': factors, 'seed': seed,
              'sample_rate_hz': SAMPLE_RATE_HZ, 'real_time_factor': real_time_factor,
              c.TRUTH_CONFIG_KEY: expected}
    logs = output_dir / 'logs' / 'twin_demo'
    logs.mkdir(parents=True, exist_ok=True)
    params = logs / 'recorder.yaml'
    params.write_text(yaml.safe_dump({'mcap_recorder': {'ros__parameters': {
        'output_path': str(recording), 'run_config': json.dumps(config, sort_keys=True),
        'run_config_file': str(scenario_file)}}}))
    recorder = [sys.executable, '-m', 'ved_bridge_sim.nodes.mcap_recorder', '--ros-args',
                '--params-file', str(params)]
    print(f'ved-bridge demo --twin: paper bridge {bridge} ({scenario_file.name}), {passages} '
          f'passages, damper area 100 -> {100 * final_area:.0f} %, {SAMPLE_RATE_HZ:g} Hz, data '
          f'at {real_time_factor:g}x real time; sensor_emulator -> twin -> mcap_recorder '
          f'(ROS_DOMAIN_ID {os.environ["ROS_DOMAIN_ID"]})', flush=True)

    def on_passage(values: dict[str, str], level: str) -> None:
        k = int(values.get(c.TWIN_PASSAGE_KEY, '0'))
        true_xi = expected[k - 1]['xi_total'] if 0 < k <= len(expected) else math.nan
        fit = values.get(c.FIT_STATUS_KEY) == 'identified'
        xi = (f'{100 * float(values[c.DAMPING_RATIO_KEY]):.2f} +- '
              f'{100 * float(values[c.DAMPING_RATIO_SIGMA_KEY]):.2f} %' if fit
              else 'not identified')
        print(f'  passage {k:>2}/{passages}: {values.get(c.TRAIN_KEY, "?"):<9} '
              f'{float(values.get(c.SPEED_KEY, "nan")):5.0f} km/h  xi_T {xi} (truth '
              f'{100 * true_xi:.2f} %)', flush=True)

    try:
        run = run_twin_graph(TwinGraphOptions(
            trains, speeds, factors, scenario_file=str(scenario_file),
            sample_rate_hz=SAMPLE_RATE_HZ, noise_rms_m_per_s2=0.02, sample_jitter_s=2e-5,
            dropout_fraction=0.01, missed_pulse_probability=0.1, bounce_probability=0.05,
            clock_offset_s=0.015, seed=seed, gap_s=5.0, real_time_factor=real_time_factor,
            node_parameters={c.TWIN_NODE: {'poll_period_s': 0.01}},
            extra_processes=[recorder], log_dir=str(logs)), on_passage)
    except GraphError as err:
        print(f'demo --twin: the graph failed: {err} (logs in {logs})', file=sys.stderr)
        return 1
    print(f'{"#":>3} {"train":<9} {"km/h":>5} {"xi_T true":>9} {"tracked":>7} {"loss":>5} '
          f'{"health":>6}  predicted compliance')
    for k, values in enumerate(run.passages, start=1):
        after = run.health_after(k)
        level, health = (after[0], after[2]) if after else ('?', {})
        loss = float(health.get(c.ADDED_DAMPING_LOSS_KEY, 'nan'))
        true_xi = expected[k - 1]['xi_total'] if k <= len(expected) else math.nan
        print(f'{k:>3} {values.get(c.TRAIN_KEY, "?"):<9} '
              f'{float(values.get(c.SPEED_KEY, "nan")):>5.0f} '
              f'{100 * true_xi:>9.2f} '
              f'{100 * float(health.get(c.DAMPING_RATIO_KEY, "nan")):>7.2f} {100 * loss:>4.0f}% '
              f'{level:>6}  {_critical(health.get(c.PREDICTED_COMPLIANCE_KEY, ""))}')
    final = run.health_after(len(run.passages))
    if final:
        print(f'health {final[0]}: {final[1]}')
        print(final[2].get(c.PREDICTED_COMPLIANCE_KEY, ''))
    latest = run.latest_health
    print(f'samples: {run.emulator.get(c.SAMPLES_PUBLISHED_KEY, "?")} sent by the emulator, '
          f'{latest.get(c.SAMPLES_RECEIVED_KEY, "?")} received by the twin; pulses '
          f'{run.emulator.get(c.PULSES_PUBLISHED_KEY, "?")} sent, '
          f'{latest.get(c.PULSES_RECEIVED_KEY, "?")} received; twin longest callback '
          f'{1e3 * float(latest.get(c.LONGEST_CALLBACK_KEY, "nan")):.1f} ms (CPU '
          f'{1e3 * float(latest.get(c.LONGEST_CALLBACK_CPU_KEY, "nan")):.1f} ms), largest '
          f'sample lag {1e3 * float(latest.get(c.LARGEST_SAMPLE_LAG_KEY, "nan")):.0f} ms '
          f'(sample period {1e3 / SAMPLE_RATE_HZ:g} ms)')
    try:
        result = make_report(recording, plots=plots)
    except RecordingInputError as err:
        print(f'demo --twin: cannot report {recording}: {err}', file=sys.stderr)
        return 1
    print(f'recording {recording} ({recording.stat().st_size / 2 ** 20:.1f} MiB)')
    print(f'report    {result.folder / "summary.md"}')
    for path in result.files:
        if path.suffix == '.png':
            print(f'plot      {path}')
    print(f'done in {time.monotonic() - started:.1f} s')
    problems = []
    if len(run.passages) != passages:
        problems.append(f'the twin reported {len(run.passages)} passages for {passages} '
                        f'trains')
    if not run.counts_agree():
        problems.append('the twin did not receive every sample and pulse the emulator sent')
    incomplete = [k for k, level in enumerate(run.passage_levels, start=1) if level != 'OK']
    if incomplete:
        # said, not failed: a passage that could not be used says why (its Reasons)
        print(f'passages not identified or incomplete: {incomplete} (see their reasons in '
              f'{result.folder / "summary.md"})')
    if problems:
        print(f'demo --twin: {"; ".join(problems)} (logs in {logs})', file=sys.stderr)
    return 1 if problems else 0


__all__ = ['campaign', 'run_twin_graph_demo', 'truth']
