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
Linearised (Eq 8) vs fractional (Eq 6) VED model for the paper's two bridges: tables and plots.

Prints the Markdown tables of docs/FRACTIONAL.md and writes its figures to docs/img/:
envelopes over all HSLM-A trains at 100..420 km/h (peak acceleration, the speed of the peak,
displacement), the resonance speed with and without the storage stiffness that Eq 8 drops, and
the 20 vs 40 C comparison with an EXAMPLE set of Eq 3 coefficients (the paper does not print
them and we found no published set; see EXAMPLE_EQ3 below).

    .venv/bin/python bench/fractional_comparison.py [--out docs/img]
"""

import argparse
from dataclasses import replace
import math
from pathlib import Path

import numpy as np

from ved_bridge_sim.physics import fractional, scenario, solver, trains
from ved_bridge_sim.physics import fractional_eq3 as fr_eq3
from ved_bridge_sim.physics.dampers import EXAMPLE_EQ3_NOT_PUBLISHED
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S

SPEEDS_KMH = np.arange(100.0, 420.5, 1.0)
# the paper's train of each bridge and the resonance order i it studies (v_i = n0 D / i)
PAPER_TRAIN = {'paper_bridge_1': ('HSLM-A8', 1), 'paper_bridge_2': ('HSLM-A2', 4)}

# EXAMPLE ONLY, not a published material (its numbers and reasons: physics/dampers.py).
EXAMPLE_EQ3 = EXAMPLE_EQ3_NOT_PUBLISHED


def peaks_of(system, train_list, speeds_kmh):
    """Peaks (T, S) with the solver that fits the system."""
    speeds = np.asarray(speeds_kmh) / KMH_PER_M_PER_S
    if isinstance(system, fractional.FractionalModalSystem):
        return fractional.fractional_batch_peaks(system, train_list, speeds)
    return solver.batch_peaks(system, train_list, speeds)


def summary(system, train_list):
    """Worst train and speed (refined to 0.1 km/h) of acceleration and displacement."""
    peaks = peaks_of(system, train_list, SPEEDS_KMH)
    out = {'peaks': peaks}
    for key, field in (('acc', 'peak_acceleration_m_per_s2'), ('disp', 'peak_displacement_m')):
        grid = getattr(peaks, field)
        k, j = np.unravel_index(np.argmax(grid), grid.shape)
        fine = np.arange(SPEEDS_KMH[j] - 1.0, SPEEDS_KMH[j] + 1.05, 0.1)
        fine = fine[(fine >= SPEEDS_KMH[0]) & (fine <= SPEEDS_KMH[-1])]
        local = getattr(peaks_of(system, [train_list[k]], fine), field)[0]
        i = int(np.argmax(local))
        out[key] = (train_list[k].name, float(fine[i]), float(local[i]))
    return out


def models(name):
    """Return the compared models of one bridge: (label, system)."""
    base = scenario.paper_scenario(name, convention='consistent')
    storage = replace(base, linearisation=replace(base.linearisation,
                                                  include_fractional_storage=True))
    paper = scenario.paper_scenario(name, convention='paper')
    return [
        ('no VEDs', base.without_dampers().modal_system()),
        ('linearised Eq 8 (consistent reading)', base.modal_system()),
        ('linearised Eq 8 + dropped storage stiffness', storage.modal_system()),
        ('fractional Eq 6 (this work)', fractional.fractional_system(base)),
        ('linearised, paper calibration', paper.modal_system()),
        ('fractional, paper calibration', fractional.fractional_system(paper)),
    ]


def damping_ratio(system):
    """First-mode total damping ratio (for the fractional model at its resonance)."""
    if isinstance(system, fractional.FractionalModalSystem):
        return system.first_mode_damping_ratio()
    return system.total_damping_ratio


def comparison(out_dir, plt):
    """Table 1 and the envelope figures."""
    all_trains = trains.hslm_a_trains()
    print('| bridge | model | n0 [Hz] | xi_1 [%] | v_i = n0 D / i [km/h] '
          '| paper train near v_i: max acc [m/s2] (km/h) '
          '| all HSLM-A: max acc [m/s2] (train, km/h) | max disp [mm] (train, km/h) |')
    print('|---|---|---|---|---|---|---|---|')
    for name in ('paper_bridge_1', 'paper_bridge_2'):
        paper_train = trains.hslm_a(PAPER_TRAIN[name][0])
        order = PAPER_TRAIN[name][1]
        fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
        for label, system in models(name):
            s = summary(system, all_trains)
            n0 = system.first_frequency_hz
            v_res = n0 * paper_train.coach_length_m / order * KMH_PER_M_PER_S
            near = np.arange(round(0.85 * v_res), round(1.15 * v_res), 0.1)
            local = peaks_of(system, [paper_train], near).peak_acceleration_m_per_s2[0]
            acc, disp = s['acc'], s['disp']
            print(f'| {name[-1]} | {label} | {n0:.3f} | {100 * damping_ratio(system):.2f} | '
                  f'{v_res:.1f} (i = {order}) | {local.max():.3f} ({near[np.argmax(local)]:.1f})'
                  f' | {acc[2]:.3f} ({acc[0]}, {acc[1]:.1f}) | '
                  f'{1e3 * disp[2]:.3f} ({disp[0]}, {disp[1]:.1f}) |')
            if label == 'no VEDs' or 'paper' in label:
                continue
            index = [t.name for t in all_trains].index(paper_train.name)
            peaks = s['peaks']
            style = '-' if 'fractional' in label else ('--' if 'storage' in label else ':')
            axes[0, 0].plot(SPEEDS_KMH, peaks.peak_acceleration_m_per_s2.max(axis=0), style,
                            label=label)
            axes[0, 1].plot(SPEEDS_KMH, 1e3 * peaks.peak_displacement_m.max(axis=0), style)
            axes[1, 0].plot(SPEEDS_KMH, peaks.peak_acceleration_m_per_s2[index], style)
            axes[1, 1].plot(SPEEDS_KMH, 1e3 * peaks.peak_displacement_m[index], style)
        axes[0, 0].set_ylabel('max over HSLM-A: acceleration [m/s2]')
        axes[0, 1].set_ylabel('max over HSLM-A: displacement [mm]')
        axes[1, 0].set_ylabel(f'{paper_train.name}: acceleration [m/s2]')
        axes[1, 1].set_ylabel(f'{paper_train.name}: displacement [mm]')
        for ax in axes[1]:
            ax.set_xlabel('speed [km/h]')
        for ax in axes.ravel():
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(f'{name}: 4 VEDs, linearised (Eq 8) vs fractional (Eq 6)')
        fig.tight_layout()
        path = out_dir / f'fractional_vs_linearised_{name}.png'
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print(f'<!-- wrote {path} -->')


def temperature(out_dir, plt):
    """Table 2: 20 vs 40 C with the example Eq 3 coefficients, and its figure."""
    all_trains = trains.hslm_a_trains()
    print('\n| bridge | T [C] | G_E(W=0) [MPa] | model | max acc [m/s2] (train, km/h) '
          '| max disp [mm] | with W(t): max acc [m/s2] | G_E end [MPa] | W end [kJ/m3] |')
    print('|---|---|---|---|---|---|---|---|---|')
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for col, name in enumerate(('paper_bridge_1', 'paper_bridge_2')):
        base = scenario.paper_scenario(name, convention='consistent')
        eta = base.retrofit.material.loss_factor
        alpha = base.retrofit.material.fractional_order
        for temperature_c in (20.0, 40.0):
            material = EXAMPLE_EQ3.material(eta, alpha, 0.0, temperature_c)
            case = replace(base, retrofit=replace(base.retrofit, material=material))
            for label, system in (('linearised', case.modal_system()),
                                  ('fractional', fractional.fractional_system(case))):
                s = summary(system, all_trains)
                acc, disp = s['acc'], s['disp']
                extra = '| - | - | -'
                if label == 'fractional':
                    train = trains.hslm_a(acc[0])
                    near = np.arange(acc[1] - 15.0, acc[1] + 15.5, 1.0)
                    near = near[(near >= SPEEDS_KMH[0]) & (near <= SPEEDS_KMH[-1])]
                    period = 2.0 * math.pi / system.first_circular_frequency_rad_per_s
                    run = fr_eq3.state_dependent_history(
                        system, EXAMPLE_EQ3, temperature_c, train, near / KMH_PER_M_PER_S,
                        step_s=period / 100.0)
                    i = int(np.argmax(run.peak_acceleration_m_per_s2))
                    g_end = 1e-6 * run.storage_modulus_pa[i, -1, 0]
                    extra = (f'| {run.peak_acceleration_m_per_s2[i]:.3f} ({near[i]:.1f} km/h) '
                             f'| {g_end:.3f} | {1e-3 * run.energy_j_per_m3[i, -1, 0]:.0f}')
                colour = 'tab:blue' if temperature_c < 30.0 else 'tab:red'
                axes[col].plot(SPEEDS_KMH, s['peaks'].peak_acceleration_m_per_s2.max(axis=0),
                               '-' if label == 'fractional' else ':', color=colour,
                               label=f'{label}, {temperature_c:.0f} C')
                print(f'| {name[-1]} | {temperature_c:.0f} | '
                      f'{1e-6 * material.storage_modulus_pa:.3f} | {label} | '
                      f'{acc[2]:.3f} ({acc[0]}, {acc[1]:.1f}) | {1e3 * disp[2]:.3f} {extra} |')
        axes[col].set_title(f'{name} (EXAMPLE Eq 3 coefficients)')
        axes[col].set_xlabel('speed [km/h]')
        axes[col].set_ylabel('max over HSLM-A: acceleration [m/s2]')
        axes[col].grid(alpha=0.3)
        axes[col].legend(fontsize=8)
    fig.tight_layout()
    path = out_dir / 'fractional_temperature.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f'<!-- wrote {path} -->')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', default='docs/img', help='directory of the PNG files')
    args = parser.parse_args()
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    comparison(out_dir, plt)
    temperature(out_dir, plt)


if __name__ == '__main__':
    main()
