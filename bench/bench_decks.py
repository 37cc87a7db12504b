#!/usr/bin/env python3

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
Benchmark: a 3-span continuous deck's envelope against a simply supported one, in one run.

The continuous deck of config/deck_three_span.yaml (20 + 25 + 20 m, its Eurocode mode count
N, three sensors) through physics/deck_solver.py, against the simply supported 25 m span
with the same EI, m, damping and N modes through physics/solver.py, over the same trains x
speeds (HSLM-A1..A10, 100..420 km/h at --step-kmh), each on the numpy reference and on the
default (compiled) path, with the ratios like for like (the target: within 5x) and per
sensor, the two continuous results held to each other to 1e-10; and the deck with its middle
sensor alone on the default path (one sensor each, its peaks the three-sensor run's there).
Both compiled paths run the event recursion and the certified searches case by case in one
kernel (kernels.deck_kernel, kernels.batch_kernel). Calls interleaved: best and worst of
the repeats, the range of the ratio over the repeats (each repeat's pair of calls), the load
average before and after, the cases the compiled proof handed back (kernels.fallbacks).
``--profile`` adds where the compiled deck path's time goes, on the calling thread (no
threads, so the figures add up): the Python preparation, the kernel's recursion alone (no
sensor), one sensor and all three, beside the simply supported compiled envelope on the
calling thread.

    .venv/bin/python bench/bench_decks.py [--repeat 3] [--step-kmh 1] [--profile]
"""

import argparse
import dataclasses
import os
import time

import numpy as np

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.physics import deck_solver, kernels, solver, trains
from ved_bridge_sim.physics.bridge import Bridge
from ved_bridge_sim.physics.continuous_beam import load_deck_file
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.sweep import default_speeds_kmh
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S


def main() -> None:
    """Time both envelopes and print times, ratios and the backend."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--step-kmh', type=float, default=1.0)
    parser.add_argument('--profile', action='store_true',
                        help="where the compiled deck path's time goes (calling thread)")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    spec = load_deck_file(resolve_config_file('deck_three_span.yaml'))
    deck = spec.deck_modes()
    bridge = Bridge(name='simply supported 25 m', span_m=25.0,
                    mass_per_length_kg_per_m=spec.mass_per_length_kg_per_m,
                    bending_stiffness_n_m2=spec.bending_stiffness_n_m2,
                    damping_ratio=float(deck.damping_ratios[0]))
    system = build_modal_system(bridge, n_modes=deck.n_modes)
    chosen = trains.hslm_a_trains()
    speeds = default_speeds_kmh(100.0, 420.0, args.step_kmh) / KMH_PER_M_PER_S
    default = kernels.DEFAULT_BACKEND
    # like for like with the simply supported span's one sensor: the deck's middle sensor alone
    middle = dataclasses.replace(deck, sensor_positions_m=deck.sensor_positions_m[
        deck.sensor_positions_m.size // 2:][:1])
    runs = {
        'continuous (numpy)': lambda: deck_solver.deck_batch_peaks(deck, chosen, speeds,
                                                                   backend='numpy'),
        f'continuous ({default})': lambda: deck_solver.deck_batch_peaks(deck, chosen, speeds),
        f'continuous, 1 sensor ({default})':
            lambda: deck_solver.deck_batch_peaks(middle, chosen, speeds),
        'simply supported (numpy)': lambda: solver.batch_peaks(system, chosen, speeds,
                                                               'numpy'),
        f'simply supported ({default})': lambda: solver.batch_peaks(system, chosen, speeds),
    }
    results = {key: f() for key, f in runs.items()}            # warm-up (numba compiles)
    times = {key: [] for key in runs}
    for _ in range(args.repeat):
        for key, f in runs.items():
            start = time.perf_counter()
            results[key] = f()
            times[key].append(time.perf_counter() - start)
    sensors = deck.sensor_positions_m.size
    events = sum((deck.breaks_m.size) * t.n_axles for t in chosen) / len(chosen)
    frequencies = ', '.join(f'{f:.2f}' for f in deck.frequencies_hz)
    print(f'# {deck.name}: {deck.n_modes} modes ({frequencies} Hz), {sensors} sensors, '
          f'{deck.breaks_m.size} events per axle (mean {events:.0f} per train); simply '
          f'supported 25 m: {deck.n_modes} modes, 1 sensor, 2 events per axle')
    print(f'# {len(chosen)} trains x {speeds.size} speeds, {args.repeat} repeats; default '
          f'backend {kernels.DEFAULT_BACKEND}; load average {load_before:.2f} before, '
          f'{os.getloadavg()[0]:.2f} after')
    for key, values in times.items():
        print(f'{key:28s} best {min(values):7.3f} s  worst {max(values):7.3f} s')
    for backend in dict.fromkeys(('numpy', default)):
        best, low, high = _ratio(times, f'continuous ({backend})',
                                 f'simply supported ({backend})')
        print(f'ratio continuous / simply supported, both {backend}: best to best '
              f'{best:.2f}, repeats {low:.2f}-{high:.2f} ({best / sensors:.2f} per sensor; '
              f'target within 5x)')
    best, low, high = _ratio(times, f'continuous, 1 sensor ({default})',
                             f'simply supported ({default})')
    print(f'ratio continuous with its {middle.sensor_positions_m[0]:g} m sensor alone / simply '
          f'supported, both {default} (one sensor each): best to best {best:.2f}, repeats '
          f'{low:.2f}-{high:.2f}')
    np.testing.assert_array_equal(
        results[f'continuous, 1 sensor ({default})'].peak_acceleration_m_per_s2[..., 0],
        results[f'continuous ({default})'].peak_acceleration_m_per_s2[
            ..., deck.sensor_positions_m.size // 2])
    np.testing.assert_allclose(results[f'continuous ({default})'].peak_acceleration_m_per_s2,
                               results['continuous (numpy)'].peak_acceleration_m_per_s2,
                               rtol=1e-10)
    np.testing.assert_allclose(results[f'continuous ({default})'].peak_displacement_m,
                               results['continuous (numpy)'].peak_displacement_m, rtol=1e-10)
    worst = results['continuous (numpy)'].peak_acceleration_m_per_s2.max(axis=(0, 1))
    print('envelope maxima per sensor [m/s^2]: '
          + ', '.join(f'{x:g} m: {a:.3f}' for x, a in zip(deck.sensor_positions_m, worst))
          + f'; simply supported mid-span: '
          f'{results["simply supported (numpy)"].peak_acceleration_m_per_s2.max():.3f}')
    print(f'kernels fallbacks: {kernels.fallbacks()}')
    np.testing.assert_allclose(results['simply supported (numpy)'].peak_acceleration_m_per_s2,
                               results[f'simply supported ({kernels.DEFAULT_BACKEND})']
                               .peak_acceleration_m_per_s2, rtol=1e-10)
    if args.profile:
        profile(deck, system, chosen, speeds, args.repeat)


def _ratio(times: dict, ours: str, base: str) -> tuple:
    """Return the ratio of two runs' times best to best and its range over the repeats."""
    each = np.array(times[ours]) / np.array(times[base])
    return min(times[ours]) / min(times[base]), each.min(), each.max()


def profile(deck, system, chosen, speeds, repeat: int) -> None:
    """Print where the compiled deck path's time goes, all on the calling thread."""
    deck_system = deck_solver.DeckSystem(deck)

    def prepare():
        stacked = deck_solver._stack([deck_solver.deck_events(deck, t) for t in chosen])
        return deck_solver.kernel_arguments(deck, deck_system, speeds, *stacked)

    arguments = prepare()
    weights = arguments[-1]
    parts = {
        'preparation (events, residues, gaps)': prepare,
        'kernel, recursion alone (0 sensors)':
            lambda: kernels.deck_kernel_serial(*arguments[:-1], weights[:0]),
        'kernel, 1 sensor': lambda: kernels.deck_kernel_serial(*arguments[:-1], weights[:1]),
        f'kernel, {weights.shape[0]} sensors': lambda: kernels.deck_kernel_serial(*arguments),
        'simply supported (compiled)': lambda: solver.batch_peaks(system, chosen, speeds),
    }
    times = {key: [] for key in parts}
    with kernels.on_calling_thread():
        for f in parts.values():
            f()
        for _ in range(repeat):
            for key, f in parts.items():
                start = time.perf_counter()
                f()
                times[key].append(time.perf_counter() - start)
    print(f'# where the compiled deck path goes, calling thread, best of {repeat}; load average '
          f'{os.getloadavg()[0]:.2f}')
    base = min(times['simply supported (compiled)'])
    for key, values in times.items():
        print(f'{key:40s} {min(values):7.3f} s  ({min(values) / base:5.2f} x simply supported)')
    one = min(times['kernel, 1 sensor']) - min(times['kernel, recursion alone (0 sensors)'])
    print(f"one sensor's two certified searches: {one:.3f} s "
          f'({one / base:.2f} x the whole simply supported envelope)')


if __name__ == '__main__':
    main()
