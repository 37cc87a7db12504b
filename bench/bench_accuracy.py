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
Benchmark: the twin's accuracy as a user meets it, against an independent emulator.

The passages come from bench/independent_beam.py (closed-form modal superposition of a simply
supported beam under the moving axles; no code shared with the twin's solver or emulator):
one mode at the truth's n0 and xi_T (the scenario with 20 % of its damper area lost), or
with ``--higher-modes`` modes 2 and 3 at 4 and 9 n0 with 2 % damping (the model check's
case). Each bridge in both readings (``paper``: the paper's xi_T, damper stiffness off;
``consistent``: the CLI default, damper stiffness on), a train and speed that leave a small
free vibration (the identification benchmark's: HSLM-A8 at 250 / 300 km/h) and one that
leaves a large one (HSLM-A10 near resonance), 0.005 / 0.02 / 0.05 m/s^2 of white noise at
200 Hz (the twin node's default rate), seeds 0 .. N-1 (``--seeds``, default 20; the
joint fit on the first ``--joint-seeds``, default 6, of the same passages). Each passage
goes through the detectors, the free-decay fit and the joint fit, and the model check and
the informativeness of :mod:`ved_bridge_sim.twin.model_check` (what ``Twin.process`` runs;
the clock offset is not searched: the emulated clocks agree).

Printed per cell, relative to the truth, %: bias (mean), spread (1 sigma over the seeds),
the mean reported 1-sigma, whether sqrt(bias^2 + spread^2) meets the documented targets
(n0 0.05 %, xi_T 2 %), how many passages fail the model check and how many are informative.

    PYTHONPATH=$PWD .venv/bin/python bench/bench_accuracy.py [--seeds 8] [--joint-seeds 6]
"""

import argparse
import math
from pathlib import Path
import sys
import time

import numpy as np

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.detectors import identify_train
from ved_bridge_sim.twin.emulator import changed_scenario, DEFAULT_DETECTORS
from ved_bridge_sim.twin.identification import (fit_free_decay, fit_passage_joint, IDENTIFIED,
                                                joint_as_decay_fit)
from ved_bridge_sim.twin.model_check import assess_passage

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench.independent_beam import beam, measured_passage  # noqa: E402,I100 (after sys.path)

CASES = {
    # bridge: (small free vibration, large free vibration): (train, km/h)
    'paper_bridge_1': (('A8', 250.0), ('A10', 310.0)),
    'paper_bridge_2': (('A8', 300.0), ('A10', 210.0)),
}
NOISES = (0.005, 0.02, 0.05)
THREE_MODES = ((2, 4.0, 0.02), (3, 9.0, 0.02))


def _cells(values, sigmas, truth, target):
    rel = (np.asarray(values) - truth) / truth
    bias, spread = float(rel.mean()), float(rel.std(ddof=1)) if rel.size > 1 else math.nan
    ok = 'yes' if math.hypot(bias, spread) < target else 'no'
    return (f'{100 * bias:>+7.3f} {100 * spread:>6.3f} '
            f'{100 * float(np.mean(sigmas)) / truth:>6.3f} {ok:>3}')


def _row(records, f0, x0):
    if not records:
        return f'{"(none identified)":>58}'
    r = np.array([x[:4] for x in records])
    fails = sum(1 for x in records if not x[4])
    informative = sum(1 for x in records if x[5])
    return (f'{_cells(r[:, 0], r[:, 1], f0, 5e-4)} | {_cells(r[:, 2], r[:, 3], x0, 0.02)} | '
            f'{fails:>2}/{len(records):<2} {informative:>2}')


def run(seeds, joint_seeds, rate, higher):
    deck = 'modes 1-3: 2 and 3 at 4 and 9 n0, 2 %' if higher else 'one mode'
    print(f'accuracy against the independent beam ({deck}), '
          f'{rate:g} Hz, truth: 20 % of the damper area lost; relative to the truth, %; '
          f'seeds 0-{seeds - 1} (joint 0-{joint_seeds - 1})\n')
    head = (f'{"n0 bias":>7} {"spread":>6} {"sigma":>6} {"ok":>3} | {"xi bias":>7} '
            f'{"spread":>6} {"sigma":>6} {"ok":>3} | {"chk":>5} {"inf":>2}')
    print(f'{"bridge":<14} {"reading":<10} {"train":<5} {"km/h":>4} {"a free":>6} '
          f'{"noise":>5} | {"free decay: " + head} | {"joint: " + head}')
    started = time.perf_counter()
    for bridge, cases in CASES.items():
        for reading in ('paper', 'consistent'):
            scenario = paper_scenario(bridge, True, reading, 1, reading == 'consistent')
            design = scenario.modal_system()
            truth = changed_scenario(scenario, 0.8).modal_system()
            f0, x0 = truth.first_frequency_hz, truth.total_damping_ratio
            deck = beam(scenario.bridge.span_m, scenario.bridge.mass_per_length_kg_per_m, f0,
                        x0, THREE_MODES if higher else ())
            for train_name, kmh in cases:
                train = hslm_a(train_name)
                clean = measured_passage(deck, train, kmh / 3.6, rate, 0.0,
                                         np.random.default_rng(0))
                for noise in NOISES:
                    free, joint = [], []
                    amplitude = math.nan
                    for seed in range(seeds):
                        p = measured_passage(deck, train, kmh / 3.6, rate, noise,
                                             np.random.default_rng(seed))
                        ident = identify_train(DEFAULT_DETECTORS, p.pulses_s,
                                               scenario.bridge.span_m)
                        fit = fit_free_decay(p.time_s, p.acceleration_m_per_s2,
                                             ident.last_exit_time_s, design.first_frequency_hz,
                                             design.total_damping_ratio)
                        if fit.status != IDENTIFIED:
                            continue
                        if math.isnan(amplitude):
                            window = ((clean.time_s >= fit.window_start_s)
                                      & (clean.time_s <= fit.window_start_s + 1.0 / f0))
                            amplitude = float(np.abs(clean.acceleration_m_per_s2[window]).max())
                        check = assess_passage(scenario, ident, p.time_s,
                                               p.acceleration_m_per_s2, fit, None,
                                               design.first_frequency_hz,
                                               design.total_damping_ratio, math.inf, 0.0)
                        free.append(_record(fit, check))
                        if seed >= joint_seeds:
                            continue
                        both = fit_passage_joint(design, ident, p.time_s,
                                                 p.acceleration_m_per_s2,
                                                 design.first_frequency_hz,
                                                 design.total_damping_ratio, start=fit)
                        as_fit = joint_as_decay_fit(fit, both)
                        if as_fit.status != IDENTIFIED:
                            continue
                        check = assess_passage(scenario, ident, p.time_s,
                                               p.acceleration_m_per_s2, as_fit, both,
                                               design.first_frequency_hz,
                                               design.total_damping_ratio, math.inf, 0.0)
                        joint.append(_record(as_fit, check))
                    print(f'{bridge:<14} {reading:<10} {train_name:<5} {kmh:>4.0f} '
                          f'{amplitude:>6.3f} {noise:>5.3f} | {_row(free, f0, x0)} | '
                          f'{_row(joint, f0, x0)}', flush=True)
    print(f'   a free: the noise-free free vibration at the start of the fitted window [m/s^2]; '
          f'ok: sqrt(bias^2 + spread^2) within\n   the target (n0 0.05 %, xi_T 2 %); chk: '
          f'passages failing the model check / identified; inf: informative passages (both\n'
          f'   sigmas within the targets); {time.perf_counter() - started:.0f} s')


def _record(fit, assessment):
    info = assessment.information
    return (fit.first_frequency_hz, fit.first_frequency_sigma_hz, fit.total_damping_ratio,
            fit.total_damping_sigma, assessment.model.passed,
            bool(info is not None and info.informative))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seeds', type=int, default=20)
    parser.add_argument('--joint-seeds', type=int, default=6)
    parser.add_argument('--rate', type=float, default=200.0, help='sample rate [Hz]')
    parser.add_argument('--higher-modes', action='store_true',
                        help='the deck with modes 2 and 3 at 4 and 9 n0, 2 %% damping')
    args = parser.parse_args()
    run(args.seeds, min(args.joint_seeds, args.seeds), args.rate, args.higher_modes)


if __name__ == '__main__':
    main()
