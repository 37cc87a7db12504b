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
The trains sections of docs/VALIDATION.md (HSLM-B, axle load distribution, real trains).

They are computed here so that their numbers stay true (:func:`trains_markdown`).
"""

from __future__ import annotations

from typing import Callable, Optional

from ..physics.scenario import paper_scenario
from ..physics.sweep import default_speeds_kmh, envelope, hslm_coverage
from ..physics.track import LoadDistribution
from ..physics.trains import (hslm_a_trains, HSLM_B_COUNTS, HSLM_B_POINT_FORCE_N,
                              HSLM_B_SPACING_RANGE_M, HSLM_B_SPACING_STEP_M, real_train,
                              real_train_names)

TRACKS = (('point loads', LoadDistribution()),
          ('sleepers, a = 0.6 m', LoadDistribution('sleepers', 0.6)),
          ('sleepers + 0.4 m ballast (b = 0.2 m)', LoadDistribution('sleepers_ballast', 0.6, 0.4)))


def distribution_rows(progress: Optional[Callable[[str], None]] = None) -> list[tuple]:
    """(deck, modes, loads, a_max, train, speed, w_max, change of a_max) on bridge 2."""
    speeds = default_speeds_kmh()
    bare = paper_scenario('paper_bridge_2', with_dampers=False)
    cases = (('bare', bare, 1), ('bare', bare, bare.bridge.eurocode_mode_count()),
             ('4 VEDs (paper)', paper_scenario('paper_bridge_2', True, 'paper'), 1))
    rows = []
    for deck, scenario, modes in cases:
        system = paper_scenario('paper_bridge_2', scenario.retrofit is not None, 'paper',
                                n_modes=modes).modal_system()
        base = None
        for label, track in TRACKS:
            if progress:
                progress(f'bridge 2 {deck}, {modes} mode(s), {label}')
            result = envelope(system, [track.apply(t) for t in hslm_a_trains()], speeds)
            top, disp = result.worst('acceleration'), result.worst('displacement')
            base = base or top.value
            rows.append((deck, modes, label, top.value, top.train, top.speed_kmh, disp.value,
                         top.value / base - 1.0))
    return rows


def trains_markdown(progress: Optional[Callable[[str], None]] = None) -> str:
    """Return the three sections, markdown."""
    out = []
    add = out.append
    low, high = HSLM_B_SPACING_RANGE_M
    add('## HSLM-B (EN 1991-2 6.4.6.1.1(4), Figure 6.13)\n')
    add(f'HSLM-B is N point forces of {HSLM_B_POINT_FORCE_N / 1e3:g} kN at a uniform spacing d; '
        'Figure 6.13 gives N and d as functions of the span L < 7 m. **Values used**: P = 170 kN '
        f'and the axes of the figure, N = {HSLM_B_COUNTS[0]}..{HSLM_B_COUNTS[-1]} and '
        f'd = {low:g}..{high:g} m, read at their ends (exact). **Values not used**: the curves '
        'N(L), d(L) inside the figure. No text or table of the figure was available to us to '
        'read them from with a stated tolerance (the one transcription found, a table of '
        '"labelled span points" in a third-party repository, is not monotonic in L and could '
        'not be checked), so the sweeps cover the whole family of the axes instead: '
        f'`--trains auto` (Table 6.4: L < 7 m) runs N = 10..20 x d = {low:g}..{high:g} m at '
        f"{HSLM_B_SPACING_STEP_M:g} m, 121 trains. The figure's train for any span has its N "
        f'in this family and its d within {HSLM_B_SPACING_STEP_M / 2:g} m of one of the '
        "family's, so the family's envelope is at least that of the figure's train at the "
        'grid d (a conservative answer, never a lower one); a figure value read by the user is '
        'run exactly by name, `--train HSLM-B<N>-<d>` (e.g. `HSLM-B15-3.00`). Tests '
        '(`test/physics/test_track.py`): N forces of 170 kN at d, the axis ends accepted, '
        'values outside refused with one line citing Figure 6.13, the family covers both axes, '
        'Table 6.4 selection at 6.99 m / 7.0 m.\n')
    add('## Axle load distribution (EN 1991-2 6.3.6)\n')
    add('`track: {load_distribution: sleepers | sleepers_ballast, sleeper_spacing_m, '
        'ballast_depth_m, sleeper_width_m}` in a scenario, or `--load-distribution` and its '
        'options. **sleepers** (6.3.6.1, Figure 6.4): each axle Q becomes Q/4, Q/2, Q/4 at '
        '-a, 0, +a, three point loads, exact in the existing event recursion. '
        '**sleepers_ballast** (6.3.6.2, Figure 6.5): each sleeper load is also spread 4:1 '
        'through the ballast depth h to the deck, a uniform patch b = sleeper width + h / 2. '
        'A patch is the mean of point loads entering over dt = b / v, so with one entry '
        'w = Re sum r_j exp(mu_j t) the patch gives exactly r_j / (mu_j dt) at its first edge, '
        '-r_j / (mu_j dt) at its last and the constant -Re sum r_j / (mu_j dt) between '
        '(exponent 0): four events per load, still a sum of exponentials between events, so '
        'the certified peak search and its proof are unchanged (`solver.patch_residues`). '
        'Checks: the peak at 1 m/s against the static modal series of the spread loads with '
        "the patch's modal integral in closed form (2e-4); the patch against M point loads "
        'across it, whose midpoint error falls as M^-2 (ratio 16 +- 25 % per 4x, 2e-5 at '
        'M = 128); compiled and numpy paths (1e-9); the live engine and its window peaks '
        'against the offline solution (1e-9), and through a real rclpy graph '
        '(`test/nodes/test_real_train_passage.py`).\n')
    add("Effect on the paper's bridge 2 (9.7 m), HSLM-A1..A10 envelope over 100..420 km/h "
        '(1 km/h, maxima refined to 0.1 km/h):\n')
    add('| deck | modes | loads | a_max [m/s^2] | train, km/h | w_max [mm] | a_max change |')
    add('|---|---:|---|---:|---|---:|---:|')
    for deck, modes, label, acc, train, speed, disp, change in distribution_rows(progress):
        add(f'| {deck} | {modes} | {label} | {acc:.3f} | {train}, {speed:.1f} | '
            f'{1e3 * disp:.3f} | {100 * change:+.1f} % |')
    add('\nThe reduction is the smoothing of the highest harmonics of the axle sequence: '
        'small at the first-mode resonances of a 9.7 m deck (sleeper spacing and patch are '
        'short against the 4.9 m half wave of mode 1), larger for the third mode. Cost per '
        'envelope: `bench/bench_trains.py`.\n')
    add('## Real trains and the HSLM-A coverage check\n')
    add('Shipped in `ved_bridge_sim/data/trains/`, selectable by name (`--train AVE_S103`, '
        "`train: AVE_S103` in a study or the publisher's `train` parameter):\n")
    for name in real_train_names():
        train = real_train(name)
        add(f'- **{name}**: {train.n_axles} axles, {train.length_m:.1f} m first to last axle, '
            f'{train.total_load_n / 1e3:.0f} kN; source: {train.source}. Axle positions from '
            "the source's geometry, axle loads from its masses by rigid-body statics "
            '(derived values, not measured axle loads; the file header says how; '
            '`test/physics/test_trains_data.py` re-derives them).')
    add('\nNot included: ICE 2, Eurostar, Thalys, Talgo AV, ETR-Y, Virgin (the ERRI D214 '
        'trains). Their axle geometries are published (ERRI D214 RP9; Museros, Goicolea et '
        'al.), but we found no copy we could read and cite here. TTB-2D also ships a Eurostar '
        'model; its coach ends do not reproduce the articulated bogies of the real train '
        '(two bogies 3.8 m apart where the train has one), so it is not used.\n')
    add('Coverage (EN 1991-2 E.1: the HSLM-A trains are to envelope the interoperable '
        'trains): each real train against the envelope of A1..A10 on the same deck and '
        'speeds (100..420 km/h at 1 km/h, first mode, point loads). "max/max": ratio of the '
        'maxima over the speeds; "at v": the largest ratio at one speed.\n')
    add('| deck | train | a max/max | a at v (km/h) | w max/max | w at v (km/h) | verdict |')
    add('|---|---|---:|---:|---:|---:|---|')
    speeds = default_speeds_kmh()
    reals = [real_train(name) for name in real_train_names()]
    for bridge in ('paper_bridge_1', 'paper_bridge_2'):
        for dampers in (False, True):
            system = paper_scenario(bridge, dampers, 'paper').modal_system()
            for row in hslm_coverage(system, reals, speeds, hslm_a_trains()):
                verdict = ('covered' if row.covered else 'NOT covered') + (
                    ' at every speed' if row.covered_at_every_speed else
                    ', not at every speed')
                add(f'| {bridge}{", 4 VEDs" if dampers else ""} | {row.train} | '
                    f'{row.acceleration_ratio_of_maxima:.3f} | '
                    f'{row.acceleration_ratio_at_speed:.3f} '
                    f'({row.speed_of_acceleration_ratio_kmh:.0f}) | '
                    f'{row.displacement_ratio_of_maxima:.3f} | '
                    f'{row.displacement_ratio_at_speed:.3f} '
                    f'({row.speed_of_displacement_ratio_kmh:.0f}) | {verdict} |')
    add('\nThe maxima are covered on both decks; speed by speed the AVE S-103 exceeds the '
        'envelope on bridge 2 away from resonance (about 114 km/h, where every response is '
        'small) and, on the bare deck, in displacement at 379 km/h: n0 D / 3 of its 24.775 m '
        'coaches (380 km/h) falls between those of A7 (24 m, 369 km/h) and A8 (25 m, '
        '384 km/h). `ved-bridge coverage` prints this table for any deck.\n')
    return '\n'.join(out) + '\n'


__all__ = ['distribution_rows', 'trains_markdown', 'TRACKS']
