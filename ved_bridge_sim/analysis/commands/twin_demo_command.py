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
``ved-bridge demo --twin``: twenty passages of mixed HSLM-A trains while the dampers soften.

The truth softens by losing damper shear area linearly from 100 % to ``--final-area`` over the
passages, or by temperature (``--temperature-c 20 40``: G_E of Eq 3 from the first to the
second temperature, linearly over the passages) with the EXAMPLE Eq 3 law
(``physics.dampers.EXAMPLE_EQ3_NOT_PUBLISHED``: the paper does not print its coefficients, so
the demo says, every time, that the law is an example and not a published material); both can
be combined. The emulator writes a measured CSV; the twin (the same
:class:`~ved_bridge_sim.twin.twin.Twin` the ``twin`` node runs) identifies each passage,
tracks n0 and xi_T and re-runs the envelope at the identified damping after every passage;
the table shows health going WARN then ERROR and the critical speed falling. Output: the CSV
input, the per-passage CSV, the trend plot. It runs the library, not the ROS graph (no MCAP
recording).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import time
from typing import Optional, Sequence

import numpy as np

from .identify_command import plot_trend

from ...physics.dampers import EXAMPLE_EQ3_NOT_PUBLISHED
from ...physics.scenario import paper_scenario
from ...physics.trains import hslm_a, HSLM_A_NAMES
from ...twin.emulator import DEFAULT_DETECTORS, emulate_campaign, SensorModel
from ...twin.measured_csv import read_measured_csv, write_measured_csv
from ...twin.twin import split_passages, Twin, TwinSettings


DEFAULT_FINAL_AREA = 0.55
TEMPERATURE_RANGE_C = (-30.0, 70.0)


def run_twin_demo(bridge: int, output_dir: Path, passages: int = 20,
                  final_area: Optional[float] = None, seed: int = 2026, plots: bool = True,
                  temperatures_c: Optional[Sequence[float]] = None) -> int:
    """
    Emulate, identify, track and report; 0 when every passage was processed.

    ``final_area``: damper area left at the last passage (default 0.55 without a temperature
    campaign, 1 with one); ``temperatures_c``: (first, last) dampers' temperature [deg C] of
    a campaign with the EXAMPLE Eq 3 law.

    """
    if not 2 <= passages <= 200:
        raise ValueError(f'--passages must be in [2, 200] for the twin demo, got {passages}')
    if final_area is None:
        final_area = DEFAULT_FINAL_AREA if temperatures_c is None else 1.0
    if not (math.isfinite(final_area) and 0.05 <= final_area <= 1.0):
        raise ValueError(f'--final-area must be in [0.05, 1], got {final_area}')
    temperatures = None
    if temperatures_c is not None:
        low, high = TEMPERATURE_RANGE_C
        if len(temperatures_c) != 2 or not all(
                math.isfinite(t) and low <= t <= high for t in temperatures_c):
            raise ValueError(f'--temperature-c needs two temperatures (first, last passage) '
                             f'in [{low:g}, {high:g}] deg C, got {list(temperatures_c)}')
        temperatures = np.linspace(temperatures_c[0], temperatures_c[1], passages)
    started = time.monotonic()
    name = f'paper_bridge_{bridge}'
    scenario = paper_scenario(name)
    rng = np.random.default_rng(seed)
    trains = [hslm_a(HSLM_A_NAMES[k]) for k in rng.integers(0, len(HSLM_A_NAMES), passages)]
    speeds = rng.uniform(200.0, 320.0, passages) / 3.6
    factors = np.linspace(1.0, final_area, passages)
    sensor = SensorModel(500.0, 0.02, sample_jitter_s=2e-5, clock_offset_s=0.015,
                         dropout_fraction=0.01, missed_pulse_probability=0.1,
                         bounce_probability=0.05)
    output_dir.mkdir(parents=True, exist_ok=True)
    emulated = emulate_campaign(
        scenario, trains, speeds, factors, sensor, seed, temperatures_c=temperatures,
        eq3=None if temperatures is None else EXAMPLE_EQ3_NOT_PUBLISHED)
    measured = write_measured_csv(output_dir / 'twin_demo_measured.csv', DEFAULT_DETECTORS,
                                  emulated)
    data = read_measured_csv(measured)
    twin = Twin(scenario, TwinSettings(data.detectors))
    softening = f'damper area 100 -> {100 * final_area:.0f} %'
    if temperatures is not None:
        eq3 = EXAMPLE_EQ3_NOT_PUBLISHED
        softening = (f'dampers {temperatures[0]:g} -> {temperatures[-1]:g} C, G_E '
                     f'{emulated[0].storage_modulus_pa / 1e6:.3f} -> '
                     f'{emulated[-1].storage_modulus_pa / 1e6:.3f} MPa by Eq 3 with the EXAMPLE '
                     f'law (A0 {eq3.a0_pa / 1e6:g} MPa, mu {eq3.mu:.4g}, beta nu '
                     f'{eq3.beta_m3_per_j * eq3.nu_j_per_m3_k:.3g} /K, T0 '
                     f'{eq3.reference_temperature_c:g} C: not a published material)'
                     + ('' if final_area == 1.0 else f', area 100 -> {100 * final_area:.0f} %'))
    print(f'ved-bridge demo --twin: {name} ({scenario.description}), {passages} passages, '
          f'{softening}; design n0 {twin.design_frequency_hz:.4f} Hz, xi_T '
          f'{100 * twin.design_damping_ratio:.2f} %')
    temperature_header = '' if temperatures is None else f' {"T (C)":>5}'
    print(f'{"#":>3} {"train":<9} {"km/h":>5}{temperature_header} {"xi_T true":>9} '
          f'{"xi_T fit":>15} {"tracked":>7} {"loss":>5} {"health":>6}  predicted compliance')
    rows = []
    for passage in split_passages(data.pulses_s, data.time_s, data.acceleration_m_per_s2):
        result = twin.process(passage)
        truth = data.truth.get(result.index, (float('nan'), float('nan')))
        fit, health = result.fit, result.health
        compliance = twin.compliance()
        if compliance is None:
            verdict = '-'
        elif compliance.exceeding:
            train, speed = min(compliance.exceeding, key=lambda e: e[1])
            verdict = f'{train} exceeds 3.5 m/s^2 above {speed:.0f} km/h'
        else:
            verdict = 'all HSLM-A below 3.5 m/s^2'
        fitted = (f'{100 * fit.total_damping_ratio:.2f} +- {100 * fit.total_damping_sigma:.2f}'
                  if fit.status == 'identified' else 'not identified')
        temperature = ('' if temperatures is None
                       else f' {temperatures[min(result.index, passages) - 1]:>5.1f}')
        print(f'{result.index:>3} {(result.train.matched or "-"):<9} '
              f'{result.train.speed_m_per_s * 3.6:>5.0f}{temperature} {100 * truth[1]:>9.2f} '
              f'{fitted:>15} '
              f'{100 * health.total_damping_ratio:>7.2f} {100 * health.added_damping_loss:>4.0f}%'
              f' {health.level:>6}  {verdict}')
        rows.append((result.index, result.train.matched or '-', result.train.status,
                     result.train.speed_m_per_s * 3.6, fit.first_frequency_hz,
                     fit.first_frequency_sigma_hz, fit.total_damping_ratio,
                     fit.total_damping_sigma, fit.status, float('nan'), float('nan'),
                     float('nan'), health.level, health.first_frequency_hz,
                     health.total_damping_ratio, health.added_damping_loss, truth[0], truth[1],
                     ''))
    final = twin.compliance()
    print(f'health {twin.health.state().level}: {twin.health.state().message}')
    if final is not None:
        print(final.sentence())
    print(f'input  {measured}')
    if plots:
        trend = plot_trend(rows, twin.design_frequency_hz, twin.design_damping_ratio,
                           output_dir / 'twin_demo_trend.png')
        print(f'trend  {trend}')
    print(f'done in {time.monotonic() - started:.1f} s')
    return 0


def add_twin_argument(parser: argparse.ArgumentParser) -> None:
    """``--twin`` and its options for ``ved-bridge demo``."""
    parser.add_argument('--twin', action='store_true',
                        help='the digital twin demo instead: 20 emulated passages while the '
                             'dampers soften, sensor_emulator -> twin over ROS, recorded to '
                             'MCAP and reported; identification, health, predicted compliance')
    parser.add_argument('--final-area', type=float, default=None,
                        help='--twin: damper area left at the last passage (default 0.55; '
                             '1 with --temperature-c)')
    parser.add_argument('--no-ros', action='store_true',
                        help='--twin: the library twin on an emulated CSV instead of the ROS '
                             'graph (no recording)')
    parser.add_argument('--temperature-c', type=float, nargs=2, default=None,
                        metavar=('FIRST', 'LAST'),
                        help='--twin --no-ros: soften by temperature instead, G_E of Eq 3 from '
                             'FIRST to LAST deg C over the passages, with the EXAMPLE Eq 3 law '
                             '(not a published material; the paper does not print its '
                             'coefficients)')
