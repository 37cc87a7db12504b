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
``ved-bridge demo``: the digital twin end to end, in one command.

Runs the whole graph (train publisher, bridge simulator, compliance monitor, MCAP recorder) on
the paper's bridge 1 under HSLM-A8 at its first resonance (286.5 km/h), once without and once
with the VED retrofit (paper calibration), on simulated time faster than real time; records each
run to MCAP, prints the monitor's verdicts (fail, then pass) and writes a report per recording
(table, plots, CSV) plus a comparison plot of the two runs.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import json
import math
import os
from pathlib import Path
import random
import sys
import time
from typing import Any, Optional

import yaml

from .physics.plausibility import arg_type, REAL_TIME_FACTOR, RESONANCE_ORDER, SPEED_KMH

DEFAULT_OUTPUT = Path('results') / 'demo'
CONVENTIONS = ('paper', 'consistent', 'printed')
LINGER_S = 1.0  # wall time to keep the graph up after a verdict: the tail of the passage
RECORDED_TOPICS_WAIT = {'/train/axle_events': 2, '/bridge/midspan/acceleration': 2,
                        '/bridge/midspan/displacement': 2}


@dataclass
class DemoRun:
    """One run of the demo: its label, scenario, recording and verdicts."""

    label: str
    scenario_file: Path
    recording: Path
    verdicts: list
    wall_s: float
    report_folder: Optional[Path] = None
    notes: list = field(default_factory=list)


def _resonance_speed_kmh(bridge: int, train: str, order: int) -> float:
    """v_i = n0 D / i [km/h] (EN 1991-2 6.4.4) for the bridge's first mode and the coach length."""
    from .physics.bridge import bridge_preset
    from .physics.trains import get_train
    coach = get_train(train).coach_length_m
    if not coach:
        raise ValueError(f'train {train!r} has no coach length: give --speed-kmh')
    n0 = bridge_preset(f'paper_bridge_{bridge}').natural_frequency_hz(1)
    return 3.6 * n0 * coach / order


def _scenarios(bridge: int, dampers: str, folder: Path) -> tuple[Path, Path]:
    """Get the scenario files without and with VEDs (the VED one written with the convention)."""
    from .nodes.params import resolve_config_file
    without = resolve_config_file(f'bridge_{bridge}.yaml')
    with_veds = resolve_config_file(f'bridge_{bridge}_veds.yaml')
    if dampers == 'paper':
        return without, with_veds
    from .physics.yamlio import load_yaml
    data = load_yaml(with_veds, 'scenario file')
    data.setdefault('solver', {})['convention'] = dampers
    data['description'] = f'paper bridge {bridge} with its VEDs ({dampers} convention)'
    path = folder / f'bridge_{bridge}_veds_{dampers}.yaml'
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return without, path


def _run_one(label: str, scenario: Path, args: argparse.Namespace, folder: Path,
             speed_kmh: float) -> DemoRun:
    from .nodes.graph import GraphError, GraphOptions, run_graph
    from .recording.reading import check_file
    recording = folder / f'{label}.mcap'
    if recording.exists():
        recording.unlink()
    sim_time = not args.real_time
    config = {'demo': label, 'bridge': f'paper_bridge_{args.bridge}', 'train': args.train,
              'speed_kmh': speed_kmh, 'dampers': args.dampers if 'veds' in label else 'none',
              'scenario_file': str(scenario), 'passages': args.passages,
              'sim_time': sim_time, 'real_time_factor': args.real_time_factor}
    params = folder / 'logs' / f'{label}_recorder.yaml'
    params.parent.mkdir(parents=True, exist_ok=True)
    params.write_text(yaml.safe_dump({'mcap_recorder': {'ros__parameters': {
        'output_path': str(recording), 'use_sim_time': sim_time,
        'run_config': json.dumps(config, sort_keys=True),
        'run_config_file': str(scenario)}}}))
    recorder = [sys.executable, '-m', 'ved_bridge_sim.nodes.mcap_recorder', '--ros-args',
                '--params-file', str(params)]

    collected: list = []

    def on_verdict(verdict: Any, _first_ns: int) -> None:
        collected.append(verdict)
        time.sleep(LINGER_S)  # the tail of the passage reaches the recorder

    start = time.monotonic()
    notes = []
    try:
        verdicts = run_graph(GraphOptions(
            args.passages, scenario_file=str(scenario), train=args.train, speed_kmh=speed_kmh,
            interval_s=args.interval_s, use_sim_time=sim_time, publish_clock=sim_time,
            real_time_factor=args.real_time_factor, extra_processes=[recorder],
            wait_for_subscribers=RECORDED_TOPICS_WAIT, log_dir=str(folder / 'logs' / label),
            foxglove=bool(getattr(args, 'foxglove', False))),
            on_verdict=on_verdict)
    except GraphError as err:
        # every verdict is in and the recording finished: a node that failed to stop cleanly
        # is reported, not fatal
        if len(collected) < args.passages or 'exited with' not in str(err) \
                or not check_file(recording).ok:
            raise
        verdicts = collected
        notes.append(f'{err} while stopping (logs in {folder / "logs" / label})')
    return DemoRun(label, scenario, recording, verdicts, time.monotonic() - start, notes=notes)


def _comparison_plot(runs: list[DemoRun], path: Path) -> Optional[Path]:
    """Acceleration and displacement of the first passage of each run on one figure."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from .recording.reading import open_recording
    from .contract import NS_PER_S as NS
    from .recording.decoding import load_run
    fig, (ax_a, ax_w) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    limits = None
    for run, colour in zip(runs, ('#e4572e', '#1f4e79')):
        with open_recording(run.recording) as recording:
            data = load_run(recording)
        if not data.passages:
            continue
        origin = data.passages[0].first_entry_ns
        for ax, stream, scale in ((ax_a, data.acceleration, 1.0),
                                  (ax_w, data.displacement, 1e3)):
            t, v = stream.arrays()
            ax.plot((t - origin) / NS, v * scale, lw=0.8, color=colour,
                    label='without VEDs' if 'no_veds' in run.label else 'with VEDs')
        if run.verdicts:
            v = run.verdicts[0]
            limits = (v.acceleration_limit_m_per_s2, v.displacement_limit_m * 1e3)
    if limits:
        for ax, limit in zip((ax_a, ax_w), limits):
            for sign in (1, -1):
                ax.axhline(sign * limit, color='k', ls='--', lw=0.8)
    ax_a.set_ylabel('acceleration z (m/s$^2$)')
    ax_w.set_ylabel('displacement z (mm)')
    ax_w.set_xlabel('time after first axle entry (s)')
    for ax in (ax_a, ax_w):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    ax_a.set_title('mid-span response without and with VEDs (dashed: EN 1990 A2 limits)',
                   fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _verdict_line(label: str, verdict: Any) -> str:
    word = verdict.outcome.upper()
    return (f'  {label:<10} {word}  peak acceleration {verdict.peak_acceleration_m_per_s2:.3f} '
            f'm/s^2 (limit {verdict.acceleration_limit_m_per_s2:g}, margin '
            f'{verdict.acceleration_limit_m_per_s2 - verdict.peak_acceleration_m_per_s2:+.3f})'
            f', peak displacement {1e3 * verdict.peak_displacement_m:.2f} mm (limit '
            f'{1e3 * verdict.displacement_limit_m:.2f}) [{verdict.peak_source}]'
            + ('' if verdict.complete else f': {verdict.incomplete_reason}'))


# ------------------------------------------------------------------------------------ command

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``ved-bridge demo``."""
    parser.add_argument('--bridge', type=int, choices=(1, 2), default=1,
                        help="the paper's bridge (default 1)")
    parser.add_argument('--train', default='HSLM-A8', help='HSLM-A name or train file')
    parser.add_argument('--speed-kmh', type=arg_type(SPEED_KMH), default=None,
                        help='train speed in km/h (default: resonance n0 D / i)')
    parser.add_argument('--resonance-order', type=arg_type(RESONANCE_ORDER), default=1,
                        help='i of the default resonance speed (default 1)')
    parser.add_argument('--dampers', choices=CONVENTIONS, default='paper',
                        help='damper convention of the VED run (default: paper calibration)')
    parser.add_argument('--passages', type=int, default=1, help='passages per run')
    parser.add_argument('--interval-s', type=float, default=2.0,
                        help='time between passages (s)')
    parser.add_argument('--real-time', action='store_true',
                        help='run on wall time (default: simulated time, faster)')
    parser.add_argument('--real-time-factor', type=arg_type(REAL_TIME_FACTOR), default=None,
                        help='simulated seconds per wall second (default 3; --twin: 8)')
    parser.add_argument('-o', '--output-dir', type=Path, default=DEFAULT_OUTPUT,
                        help=f'folder for recordings and reports (default {DEFAULT_OUTPUT})')
    parser.add_argument('--no-plots', action='store_true', help='reports without PNG plots')
    parser.add_argument('--foxglove', action='store_true',
                        help='watch each run live in Foxglove on ws://127.0.0.1:8765')
    from .analysis.commands.twin_demo_command import add_twin_argument
    add_twin_argument(parser)


def run(args: argparse.Namespace) -> int:
    """Run the demo; 0 when both runs gave their verdicts and reports."""
    if getattr(args, 'twin', False):
        passages = args.passages if args.passages > 1 else 20
        if args.no_ros:
            from .analysis.commands.twin_demo_command import run_twin_demo
            return run_twin_demo(args.bridge, args.output_dir, passages, args.final_area,
                                 plots=not args.no_plots, temperatures_c=args.temperature_c)
        if args.temperature_c is not None:
            raise ValueError('--temperature-c runs the library twin only: add --no-ros (the '
                             'sensor_emulator node softens the dampers by area, not by '
                             'temperature)')
        from .demo_twin import DEFAULT_REAL_TIME_FACTOR, run_twin_graph_demo
        return run_twin_graph_demo(args.bridge, args.output_dir, passages,
                                   0.55 if args.final_area is None else args.final_area,
                                   args.real_time_factor or DEFAULT_REAL_TIME_FACTOR,
                                   plots=not args.no_plots)
    if args.real_time_factor is None:
        args.real_time_factor = 3.0
    if args.passages < 1:
        raise ValueError(f'--passages must be >= 1, got {args.passages}')
    if not (args.real_time_factor > 0.0 and math.isfinite(args.real_time_factor)):
        raise ValueError(f'--real-time-factor must be positive, got {args.real_time_factor}')
    speed = args.speed_kmh if args.speed_kmh is not None else _resonance_speed_kmh(
        args.bridge, args.train, args.resonance_order)
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f'--speed-kmh must be positive, got {speed}')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 101))
    from .nodes.graph import GraphError
    from .recording.reading import RecordingInputError
    from .recording.report import make_report
    folder = args.output_dir
    folder.mkdir(parents=True, exist_ok=True)
    without, with_veds = _scenarios(args.bridge, args.dampers, folder)
    mode = ('wall time' if args.real_time
            else f'simulated time at {args.real_time_factor:g}x real time')
    print(f'ved-bridge demo: paper bridge {args.bridge}, {args.train} at {speed:.1f} km/h, '
          f'{args.passages} passage(s) per run, {mode} (ROS_DOMAIN_ID '
          f'{os.environ["ROS_DOMAIN_ID"]})')
    runs = []
    started = time.monotonic()
    for label, scenario in ((f'bridge_{args.bridge}_no_veds', without),
                            (f'bridge_{args.bridge}_veds', with_veds)):
        print(f'- running {label} ({scenario.name}) ...', flush=True)
        try:
            runs.append(_run_one(label, scenario, args, folder, speed))
        except GraphError as err:
            print(f'demo: the graph failed in {label}: {err} (logs in '
                  f'{folder / "logs" / label})', file=sys.stderr)
            return 1
    for demo_run in runs:
        for note in demo_run.notes:
            print(f'warning: {demo_run.label}: {note}')
    print('verdicts:')
    for demo_run in runs:
        for verdict in demo_run.verdicts:
            print(_verdict_line('no VEDs' if 'no_veds' in demo_run.label else 'with VEDs',
                                verdict))
    print('recordings and reports:')
    for demo_run in runs:
        try:
            result = make_report(demo_run.recording, plots=not args.no_plots)
        except RecordingInputError as err:
            print(f'demo: cannot report {demo_run.recording}: {err}', file=sys.stderr)
            return 1
        demo_run.report_folder = result.folder
        size_kib = demo_run.recording.stat().st_size / 1024
        print(f'  {demo_run.recording} ({size_kib:.0f} KiB, {demo_run.wall_s:.1f} s)')
        print(f'    report {result.folder / "summary.md"}')
        for path in result.files:
            if path.suffix == '.png':
                print(f'    plot   {path}')
    if not args.no_plots:
        comparison = _comparison_plot(runs, folder / 'comparison.png')
        print(f'  comparison plot {comparison}')
    print(f'done in {time.monotonic() - started:.1f} s; open a recording in Foxglove with '
          'config/foxglove_layout.json')
    return 0


def main(argv: Optional[list[str]] = None) -> int:
    """Stand-alone entry point (``python -m ved_bridge_sim.demo``)."""
    parser = argparse.ArgumentParser(prog='ved-bridge demo', description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
