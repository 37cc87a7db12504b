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
Benchmark: the live engine of a DeckModes deck, its accuracy and its cost per sample.

Accuracy: physics/deck_streaming.py's DeckStreamingResponse against the offline exact solver
(deck_solver.deck_time_history) at every sensor, worst |engine - offline| / max |offline| of
displacement, velocity and acceleration, on 3 x 20 m with 9 modes and with its Eurocode
modes (HSLM-A10 at 420 km/h), the shipped 3-span deck and the FE export example; beside it,
how far the all-forward recursion is off on the first. Cost: one sample at one sensor of the
3-span deck (its Eurocode modes) against StreamingResponse of the simply supported 25 m span
with the same EI, m, damping and mode count, both on numpy, over a HSLM-A10 passage at 300
km/h sampled at 200 Hz; calls interleaved, best of the repeats, the load average.

    .venv/bin/python bench/bench_deck_streaming.py [--repeat 3]
"""

import argparse
import os
import time

import numpy as np

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.physics.bridge import Bridge
from ved_bridge_sim.physics.continuous_beam import continuous_beam_modes, load_deck_file
from ved_bridge_sim.physics.deck_solver import deck_time_history
from ved_bridge_sim.physics.deck_streaming import DeckStreamingResponse
from ved_bridge_sim.physics.fe_modes import load_fe_modes
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.streaming import StreamingResponse
from ved_bridge_sim.physics.trains import hslm_a

FIELDS = ('displacement_m', 'velocity_m_per_s', 'acceleration_m_per_s2')


def _axles(train, speed):
    return [(x / speed, p, speed) for x, p in zip(train.axle_offsets_m, train.axle_loads_n)]


def accuracy(name, deck, train, speed, forward=False):
    """Print the engine's worst relative error against deck_time_history at every sensor."""
    end = (train.axle_offsets_m[-1] + deck.length_m) / speed + 1.0
    times = np.linspace(0.0, end, 2001)
    ref = deck_time_history(deck, train, speed, times)
    worst = 0.0
    for r, sensor in enumerate(deck.sensor_positions_m):
        engine = DeckStreamingResponse(deck, sensor)
        for axle in _axles(train, speed):
            engine.add_axle(*axle)
        out = np.array([engine.evaluate(t) for t in times])
        for k, field in enumerate(FIELDS):
            want = getattr(ref, field)[:, r]
            worst = max(worst, np.max(np.abs(out[:, k] - want)) / np.max(np.abs(want)))
    line = (f'{name}: {deck.n_modes} modes, {deck.sensor_positions_m.size} sensors, '
            f'{deck.shapes[0].n_pieces} pieces: worst {worst:.1e} of the peak')
    if forward:
        fwd = deck_time_history(deck, train, speed, times, backward_growing=False)
        off = np.max(np.abs(fwd.acceleration_m_per_s2 - ref.acceleration_m_per_s2)) / np.max(
            np.abs(ref.acceleration_m_per_s2))
        line += f'; the all-forward recursion {off:.1e}'
    print(line)


def _run(engine, axles, times):
    engine.reset(0.0)
    for axle in axles:
        engine.add_axle(*axle)
    start = time.perf_counter()
    for t in times:
        engine.evaluate(t)
    return time.perf_counter() - start


def main() -> None:
    """Print the accuracy figures, then the cost per sample and its ratio."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()
    a10, v420 = hslm_a(10), 420.0 / 3.6
    accuracy('3 x 20 m, HSLM-A10 420 km/h',
             continuous_beam_modes([20.0] * 3, 3e10, 15000.0, 9), a10, v420, forward=True)
    accuracy('3 x 20 m (Eurocode modes), HSLM-A10 420 km/h',
             continuous_beam_modes([20.0] * 3, 3e10, 15000.0, 'eurocode'), a10, v420)
    spec = load_deck_file(resolve_config_file('deck_three_span.yaml'))
    deck = spec.deck_modes()
    accuracy('deck_three_span.yaml, HSLM-A10 420 km/h', deck, a10, v420)
    fe = load_fe_modes(resolve_config_file('fe_export_example/deck.yaml')).deck_modes
    accuracy('fe_export_example, HSLM-A3 300 km/h', fe, hslm_a(3), 300.0 / 3.6)

    bridge = Bridge(name='simply supported 25 m', span_m=25.0,
                    mass_per_length_kg_per_m=spec.mass_per_length_kg_per_m,
                    bending_stiffness_n_m2=spec.bending_stiffness_n_m2,
                    damping_ratio=float(deck.damping_ratios[0]))
    simple = StreamingResponse(build_modal_system(bridge, n_modes=deck.n_modes),
                               backend='numpy')
    live = DeckStreamingResponse(deck, float(deck.sensor_positions_m[1]))
    speed = 300.0 / 3.6
    axles = _axles(a10, speed)
    times = np.arange(0.0, (a10.axle_offsets_m[-1] + deck.length_m) / speed + 1.0, 1 / 200.0)
    best = {'deck': np.inf, 'simple': np.inf}
    for _ in range(args.repeat):
        best['deck'] = min(best['deck'], _run(live, axles, times))
        best['simple'] = min(best['simple'], _run(simple, axles, times))
    per = {k: 1e6 * v / times.size for k, v in best.items()}
    print(f'one sample, one sensor ({times.size} samples at 200 Hz, HSLM-A10 300 km/h, best of '
          f'{args.repeat}, load {os.getloadavg()[0]:.1f}): 3-span deck {per["deck"]:.1f} us, '
          f'simply supported 25 m (numpy) {per["simple"]:.1f} us, ratio '
          f'{per["deck"] / per["simple"]:.1f}; {deck.n_modes} modes each')


if __name__ == '__main__':
    main()
