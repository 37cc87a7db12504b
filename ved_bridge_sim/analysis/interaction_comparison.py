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
Vehicle-bridge interaction on the paper's bridges at resonance.

The interaction peak beside the moving-force peak and beside EN 1991-2's additional damping
Delta zeta that stands in for it (6.4.6.3.1(3), Figure 6.15), and the convergence of the
integrator (docs/VALIDATION.md).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import time
from typing import Optional

import numpy as np

from ..physics import eurocode
from ..physics.comfort import comfort_level
from ..physics.interaction import AxleVehicle, ICE3_COACH, interaction_passage
from ..physics.scenario import paper_scenario
from ..physics.solver import batch_peaks
from ..physics.trains import hslm_a
from ..physics.units import KMH_PER_M_PER_S

# The paper's resonances (Table 4): bridge 1 HSLM-A8 near 286.5 km/h, bridge 2 HSLM-A2 near
# 219 km/h (the i = 4 sub-harmonic, shared/reference/EUROCODE.md section 5).
RESONANCES = (('paper_bridge_1', 'A8', 286.5), ('paper_bridge_2', 'A2', 219.2))
WINDOW = 0.03            # +-3 % of the speed around the resonance
STEP_KMH = 0.5
REFINE_KMH = 0.1


@dataclass(frozen=True)
class ResonanceComparison:
    """
    Peak deck accelerations [m/s^2] over the resonance window of one bridge, by model.

    ``moving_force`` with the bridge's damping ratio; ``delta_zeta`` with zeta + Delta zeta
    (EN 1991-2 Figure 6.15, 0 for L >= 30 m); ``interaction`` with the vehicle model; each at
    its own speed of maximum [km/h]. ``body_acceleration_m_per_s2`` the car body's peak at the
    interaction maximum.

    """

    bridge: str
    train: str
    damping_ratio: float
    additional_damping_ratio: float
    moving_force_m_per_s2: float
    moving_force_speed_kmh: float
    delta_zeta_m_per_s2: float
    delta_zeta_speed_kmh: float
    interaction_m_per_s2: float
    interaction_speed_kmh: float
    interaction_displacement_m: float
    moving_force_displacement_m: float
    body_acceleration_m_per_s2: float
    seconds: float

    @property
    def interaction_change(self) -> float:
        """Interaction peak / moving-force peak - 1."""
        return self.interaction_m_per_s2 / self.moving_force_m_per_s2 - 1.0

    @property
    def delta_zeta_change(self) -> float:
        """(zeta + Delta zeta) peak / moving-force peak - 1."""
        return self.delta_zeta_m_per_s2 / self.moving_force_m_per_s2 - 1.0


def _window(centre_kmh: float, step_kmh: float, window: float) -> np.ndarray:
    low, high = centre_kmh * (1.0 - window), centre_kmh * (1.0 + window)
    return np.arange(low, high + 0.5 * step_kmh, step_kmh)


def resonance_comparison(bridge_name: str, train_name: str, speed_kmh: float,
                         vehicle: AxleVehicle = ICE3_COACH, n_modes: int = 1,
                         rtol: Optional[float] = None, window: float = WINDOW,
                         step_kmh: float = STEP_KMH,
                         refine_kmh: float = REFINE_KMH) -> ResonanceComparison:
    """
    Compare moving force, zeta + Delta zeta and interaction over +-``window`` of ``speed_kmh``.

    The exact solver at ``refine_kmh`` over the whole window; interaction at ``step_kmh``,
    then at ``refine_kmh`` around its maximum (interaction moves the resonance: added mass).

    """
    started = time.perf_counter()
    scenario = paper_scenario(bridge_name, with_dampers=False, n_modes=n_modes)
    bridge = scenario.bridge
    train = hslm_a(train_name)
    extra = eurocode.additional_damping_ratio(bridge.span_m)      # EN 1991-2 Figure 6.15
    exact = {}
    for key, deck in (('mf', bridge), ('dz', bridge.with_damping_ratio(
            bridge.damping_ratio + extra))):
        system = replace(scenario, bridge=deck).modal_system()
        speeds = _window(speed_kmh, refine_kmh, window)
        peaks = batch_peaks(system, [train], speeds / KMH_PER_M_PER_S)
        j = int(np.argmax(peaks.peak_acceleration_m_per_s2[0]))
        exact[key] = (float(peaks.peak_acceleration_m_per_s2[0, j]), float(speeds[j]),
                      float(peaks.peak_displacement_m[0].max()))
    system = scenario.modal_system()
    options = {} if rtol is None else {'rtol': rtol}

    def run(speed: float):
        return interaction_passage(system, train, speed / KMH_PER_M_PER_S, vehicle, **options)

    coarse = {float(v): run(float(v)) for v in _window(speed_kmh, step_kmh, window)}
    best = max(coarse, key=lambda v: coarse[v].peak_acceleration_m_per_s2)
    fine = dict(coarse)
    for v in np.arange(best - step_kmh + refine_kmh, best + step_kmh - 0.5 * refine_kmh,
                       refine_kmh):
        if round(float(v), 6) not in {round(k, 6) for k in fine}:
            fine[float(v)] = run(float(v))
    best = max(fine, key=lambda v: fine[v].peak_acceleration_m_per_s2)
    top = fine[best]
    return ResonanceComparison(
        bridge_name, train.name, bridge.damping_ratio, extra, exact['mf'][0], exact['mf'][1],
        exact['dz'][0], exact['dz'][1], top.peak_acceleration_m_per_s2, best,
        max(r.peak_displacement_m for r in fine.values()), exact['mf'][2],
        top.peak_body_acceleration_m_per_s2, time.perf_counter() - started)


def comparison_table(rows: list[ResonanceComparison]) -> list[str]:
    """Markdown lines of the comparison (docs/VALIDATION.md)."""
    lines = [
        '| bridge, train | zeta | Delta zeta | moving force a_max [m/s^2] (km/h) | '
        'zeta + Delta zeta | interaction (km/h) | interaction vs moving force | '
        'Delta zeta vs moving force | car body b_v [m/s^2] |',
        '|---|---:|---:|---:|---:|---:|---:|---:|---:|',
    ]
    for r in rows:
        lines.append(
            f'| {r.bridge}, {r.train} | {100 * r.damping_ratio:.2f} % | '
            f'{100 * r.additional_damping_ratio:.2f} % | {r.moving_force_m_per_s2:.3f} '
            f'({r.moving_force_speed_kmh:.1f}) | {r.delta_zeta_m_per_s2:.3f} '
            f'({r.delta_zeta_speed_kmh:.1f}) | {r.interaction_m_per_s2:.3f} '
            f'({r.interaction_speed_kmh:.1f}) | {100 * r.interaction_change:+.1f} % | '
            f'{100 * r.delta_zeta_change:+.1f} % | {r.body_acceleration_m_per_s2:.3f} '
            f'({comfort_level(r.body_acceleration_m_per_s2)}) |')
    return lines


@dataclass(frozen=True)
class ConvergenceRow:
    """Peaks of one passage at one rtol, with the integrator's steps and the wall time [s]."""

    rtol: float
    peak_acceleration_m_per_s2: float
    peak_body_acceleration_m_per_s2: float
    peak_displacement_m: float
    steps: int
    seconds: float


def convergence(bridge_name: str, train_name: str, speed_kmh: float,
                rtols: tuple[float, ...] = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11),
                vehicle: AxleVehicle = ICE3_COACH) -> list[ConvergenceRow]:
    """Return the interaction peaks of one passage as rtol shrinks."""
    system = paper_scenario(bridge_name, with_dampers=False).modal_system()
    rows = []
    for rtol in rtols:
        started = time.perf_counter()
        r = interaction_passage(system, hslm_a(train_name), speed_kmh / KMH_PER_M_PER_S,
                                vehicle, rtol=rtol)
        rows.append(ConvergenceRow(rtol, r.peak_acceleration_m_per_s2,
                                   r.peak_body_acceleration_m_per_s2, r.peak_displacement_m,
                                   r.steps, time.perf_counter() - started))
    return rows


def convergence_table(rows: list[ConvergenceRow]) -> list[str]:
    """Markdown lines: each peak and its difference from the tightest rtol."""
    best = rows[-1]
    lines = ['| rtol | deck a_max [m/s^2] | vs tightest | car body b_v [m/s^2] | vs tightest '
             '| steps | s |', '|---:|---:|---:|---:|---:|---:|---:|']
    for r in rows:
        lines.append(
            f'| {r.rtol:.0e} | {r.peak_acceleration_m_per_s2:.9f} | '
            f'{r.peak_acceleration_m_per_s2 / best.peak_acceleration_m_per_s2 - 1:+.1e} | '
            f'{r.peak_body_acceleration_m_per_s2:.9f} | '
            f'{r.peak_body_acceleration_m_per_s2 / best.peak_body_acceleration_m_per_s2 - 1:+.1e}'
            f' | {r.steps} | {r.seconds:.2f} |')
    return lines


def interaction_markdown(convergences: dict[str, list[ConvergenceRow]],
                         comparisons: list[ResonanceComparison]) -> str:
    """Return the VALIDATION.md sections on vehicle-bridge interaction and passenger comfort."""
    v = ICE3_COACH
    body_hz, bogie_hz = v.natural_frequencies_hz()
    out = [
        '## Vehicle-bridge interaction',
        '',
        'Model (`physics/interaction.py`): every axle is a wheelset m_w that follows the deck '
        'on the span, a bogie share m_b on the primary suspension (k_1, c_1) and a car-body '
        'share m_c on the secondary (k_2, c_2), coupled to the deck modes through the contact '
        "force P + f_1 - m_w z_w'' at x = v t (the per-axle simplified interaction model of "
        'ERRI D214 with both suspension stages; no pitch, no shared articulated bogies, no '
        'track irregularity). Reference vehicle `ice3`: the AVE S-103 / ICE 3 Velaro E '
        'intermediate coach of Goicolea (2014, UPM, oa.upm.es/43946), in the plane form of '
        'TTB-2D (`TrainProp_AVE_S103_ICE3_Velaro_E_C2367.m`): body 47.8 t, bogie 3.5 t, '
        'wheelset 1.8 t, primary 2 x 1200 kN/m and 2 x 10 kN s/m per wheelset, secondary '
        '2 x 350 kN/m and 2 x 20 kN s/m per bogie; per axle a quarter body, half a bogie. '
        "Each axle's share is scaled to its HSLM load P (masses, stiffnesses and dampings by "
        'P / (g m_total), so the frequencies and damping ratios stay: body bounce '
        f'{body_hz:.2f} Hz, bogie {bogie_hz:.2f} Hz on a rigid track).',
        '',
        'Integrator: scipy `solve_ivp` DOP853 (explicit Runge-Kutta of order 8, embedded '
        'error estimators of orders 5 and 3, adaptive step on rtol and atol = rtol x the '
        "heaviest axle's static mode-1 deflection, times omega_1 for velocities), integrated "
        'segment by segment between the instants an axle enters or leaves the span, so no '
        'step crosses a discontinuity; peaks from its 8th-order dense output sampled at 24 '
        'points per period of the fastest deck or vehicle frequency, refined by bounded Brent '
        'search. Default rtol 1e-7.',
        '',
        'Checks (`test/physics/test_interaction.py`): the massless vehicle (`moving_force`) '
        'reproduces the exact moving-force peaks of `physics/solver.py` to 1e-6 (measured '
        'within 1e-10 at rtol 1e-10: bridge 1 HSLM-A8 286.5 km/h with 1 mode, bridge 1 with '
        'VEDs and 3 modes, bridge 2 HSLM-A2 219.2 km/h); one sprung axle agrees within 1e-5 with '
        'an independent assembly of the textbook coupled matrices M(t), C(t), K(t) solved '
        'with Radau; the vehicle frequencies equal the two-mass closed form; the peaks '
        'converge as rtol shrinks:',
        '',
    ]
    for name, rows in convergences.items():
        out += [f'**{name}** (`ice3`):', '', *convergence_table(rows), '']
    out += [
        'At resonance, bare decks, first mode, HSLM-A (the maximum over +-3 % of the speed: '
        'the interaction resonance sits lower, the axles add mass), moving force with the '
        "deck's zeta, with zeta + Delta zeta of EN 1991-2 6.4.6.3.1(3) Figure 6.15 (which "
        'stands in for interaction on spans below 30 m), and with interaction:',
        '',
        *comparison_table(comparisons),
        '',
        'Bridge 1 (30 m) gets no Delta zeta, while interaction lowers its peak by '
        f'{-100 * comparisons[0].interaction_change:.0f} %: the code is conservative there. '
        'On bridge 2 (9.7 m) Delta zeta lowers the peak more than this interaction model does '
        f'({100 * comparisons[1].delta_zeta_change:+.1f} % against '
        f'{100 * comparisons[1].interaction_change:+.1f} %): with this per-axle model, EN '
        "1991-2's allowance is not conservative on this deck. It is one model of one vehicle "
        '(no pitch, no articulated sharing); Figure 6.15 is a lower bound fitted by ERRI D214 '
        'to other trains, so this is a reason to look closer, not a verdict on the clause. '
        '`bench/bench_interaction.py` prints these tables.',
        '',
        '## Passenger comfort',
        '',
        'EN 1990 A2.4.4.3.1 Table A2.9: vertical car-body acceleration b_v 1.0 (very good), '
        '1.3 (good), 2.0 m/s^2 (acceptable) (`physics/comfort.py`, `comfort_level`; the '
        "car-body share's bounce acceleration of every axle, the largest over the passage). "
        'In the table above the car body of bridge 1 reaches '
        f"{comparisons[0].body_acceleration_m_per_s2:.2f} m/s^2 at the deck's resonance "
        f'({comfort_level(comparisons[0].body_acceleration_m_per_s2)}), bridge 2 '
        f'{comparisons[1].body_acceleration_m_per_s2:.2f} m/s^2.',
        '',
        'A2.4.4.3.2, Figure A2.3 (deck deflection): L/delta for b_v = 1 m/s^2, divided by '
        'b_v for the other levels, times 0.7 for a single span (our decks), never below 600. '
        'The figure is a chart; its curves come from one public reading, the bacadra package '
        '(`ecode.dz_comfort`), for V = 120, 160, 200 and 220 km/h as polylines (we read its '
        '"170" at 40 m, 220 km/h, as 1700: a dropped digit, below the 600 floor otherwise). '
        'Its reading tolerance is not stated; we take +-50 in L/delta (one minor grid step). '
        'Between curves L/delta is linear in V, below 120 km/h the 120 km/h curve. The '
        '250-350 km/h curves were not found in any source we could check, so above 220 km/h, '
        'and beyond 120 m spans, the deflection criterion is reported `n/a` with that reason, '
        'never guessed. The clause asks for the deflection under LM71 x Phi; like the paper '
        'with L/600, we check the peak dynamic mid-span deflection of each passage. '
        'Bridge 2 at 219.2 km/h: Figure 1000 + 200 x 19.2 / 20 = 1192, x 0.7 = 834, so delta '
        '<= 11.6 mm (very good); its peaks, about 2 mm, pass. Bridge 1 at 286.5 km/h: n/a. '
        '(`test/physics/test_comfort.py` pins the table, the curve nodes, the interpolation, '
        'the floor and the refusals.)',
        '',
    ]
    return '\n'.join(out)
