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

"""HSLM-B and the axle load distribution of EN 1991-2 6.3.6, against closed forms."""

from dataclasses import replace
import math

import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import paper_scenario, scenario_from_mapping
from ved_bridge_sim.physics.solver import batch_peaks, passage_peaks, time_history
from ved_bridge_sim.physics.streaming import make_streaming_engine, window_peaks
from ved_bridge_sim.physics.track import LoadDistribution
from ved_bridge_sim.physics.trains import (get_train, hslm_a, hslm_b, hslm_b_trains,
                                           standard_trains, Train)


def bare_bridge_2(n_modes=3):
    return paper_scenario('paper_bridge_2', with_dampers=False, n_modes=n_modes)


# ------------------------------------------------------------------------------------ HSLM-B

def test_hslm_b_is_n_forces_of_170_kn_at_spacing_d():
    # EN 1991-2 6.4.6.1.1(4), Figure 6.13: N point forces of 170 kN at a uniform spacing d
    train = hslm_b(15, 3.0)
    assert train.name == 'HSLM-B15-3.00'
    assert train.n_axles == 15
    assert np.all(train.axle_loads_n == 170e3)
    assert np.allclose(np.diff(train.axle_offsets_m), 3.0, atol=1e-12)
    assert train.length_m == pytest.approx(14 * 3.0, abs=1e-12)
    assert get_train('HSLM-B15-3.0').name == get_train('hslm_b15-3.00').name == train.name


@pytest.mark.parametrize('n, d', [(10, 2.5), (20, 3.5), (10, 3.5), (20, 2.5)])
def test_hslm_b_accepts_the_ends_of_the_figure_axes(n, d):
    # Figure 6.13 axes: N from 10 to 20, d from 2.5 to 3.5 m (read at the axis ends, exact)
    assert hslm_b(n, d).n_axles == n


@pytest.mark.parametrize('n, d, what', [(9, 3.0, 'N must be'), (21, 3.0, 'N must be'),
                                        (15, 2.4, 'd must be'), (15, 3.6, 'd must be'),
                                        (15.0, 3.0, 'N must be'), (15, math.nan, 'd must be')])
def test_hslm_b_outside_the_figure_is_refused_with_one_line(n, d, what):
    with pytest.raises(ValueError, match=what) as error:
        hslm_b(n, d)
    assert '\n' not in str(error.value) and 'Figure 6.13' in str(error.value)


def test_hslm_b_family_covers_the_figure_axes():
    family = hslm_b_trains()
    counts = {t.n_axles for t in family}
    spacings = sorted({round(float(np.diff(t.axle_offsets_m)[0]), 9) for t in family})
    assert counts == set(range(10, 21))
    assert spacings[0] == 2.5 and spacings[-1] == 3.5
    assert np.allclose(np.diff(spacings), 0.1)
    assert len(family) == 11 * 11


@pytest.mark.parametrize('span_m, expected', [(6.99, 'HSLM-B'), (7.0, 'HSLM-A'), (9.7, 'HSLM-A'),
                                              (3.0, 'HSLM-B')])
def test_auto_selection_follows_table_6_4(span_m, expected):
    # EN 1991-2 Table 6.4: simply supported spans L >= 7 m HSLM-A, L < 7 m HSLM-B
    names = {t.name[:6] for t in standard_trains(span_m, 'auto')}
    assert names == {expected}
    assert len(standard_trains(span_m, 'both')) == 10 + 121
    with pytest.raises(ValueError, match='trains must be one of'):
        standard_trains(span_m, 'hslm-c')


# ------------------------------------------------------------- load distribution: definitions

def test_sleepers_split_each_axle_one_quarter_one_half_one_quarter():
    # EN 1991-2 6.3.6.1, Figure 6.4: Q/4, Q/2, Q/4 at -a, 0, +a
    train = Train('two', [0.0, 2.5], [100e3, 200e3])
    spread = LoadDistribution('sleepers', 0.6).apply(train)
    assert spread.axle_offsets_m == pytest.approx([0.0, 0.6, 1.2, 2.5, 3.1, 3.7])
    assert spread.axle_loads_n == pytest.approx([25e3, 50e3, 25e3, 50e3, 100e3, 50e3])
    assert spread.total_load_n == pytest.approx(train.total_load_n)
    assert spread.patch_length_m == 0.0


def test_ballast_patch_is_4_to_1_below_the_sleeper():
    # EN 1991-2 6.3.6.2, Figure 6.5: spread 1 across for 4 down on each side
    track = LoadDistribution('sleepers_ballast', 0.6, ballast_depth_m=0.4, sleeper_width_m=0.25)
    assert track.patch_length_m == pytest.approx(0.25 + 2 * 0.4 / 4)
    assert track.reach_m == pytest.approx(0.6 + 0.225)
    assert LoadDistribution('sleepers', 0.6, ballast_depth_m=0.4).patch_length_m == 0.0


@pytest.mark.parametrize('track, rule', [
    ({'load_distribution': 'sleepers', 'sleeper_spacing_m': 0.1}, r'in \[0.3, 1.2\] m, got 0.1'),
    ({'load_distribution': 'sleepers_ballast', 'ballast_depth_m': 3.0}, r'in \[0.05, 1.5\] m'),
    ({'load_distribution': 'sleepers_ballast'}, 'ballast_depth_m is missing'),
    ({'load_distribution': 'sleeper'}, 'must be one of none, sleepers, sleepers_ballast'),
    ({'load_distribution': 'sleepers', 'ballast_depth_m': 0.3}, 'needs load_distribution'),
    ({'sleeper_spacing': 0.6}, "did you mean 'sleeper_spacing_m'"),
    ({'load_distribution': 'sleepers', 'sleeper_spacing_m': '0.6'}, 'must be a number'),
])
def test_implausible_track_is_refused_with_one_line_naming_the_key(track, rule):
    with pytest.raises(ValueError, match=rule) as error:
        scenario_from_mapping({'bridge': 'paper_bridge_2', 'track': track}, 'deck.yaml')
    text = str(error.value)
    assert '\n' not in text and text.startswith('deck.yaml: ')


def test_scenario_track_reaches_the_deck_loads():
    scenario = scenario_from_mapping({'bridge': 'paper_bridge_2', 'track': {
        'load_distribution': 'sleepers_ballast', 'sleeper_spacing_m': 0.65,
        'ballast_depth_m': 0.3}})
    deck = scenario.deck_loads(hslm_a('A1'))
    assert deck.n_axles == 3 * hslm_a('A1').n_axles
    assert deck.patch_length_m == pytest.approx(0.15)


# ----------------------------------------------- load distribution: exact, three independent paths

def _static_midspan_m(system, offsets_m, loads_n, patch_m, front_m):
    """
    Return the mid-span deflection of the truncated modal series under static loads.

    The loads stand at ``front_m`` + x_k (each a point load, or a uniform patch [x, x + b] with
    its modal integral in closed form): w = sum_i 2 F_i sin(i pi / 2) / (m L omega_i^2),
    F_i = sum_k P_k phi_i(x_k) or P_k / b int phi_i dx (omega_i of the deck: Table 1's omega_1
    times i^2).
    """
    bridge = system.bridge
    span, mass = bridge.span_m, bridge.mass_per_length_kg_per_m
    total = 0.0
    for i in range(1, system.n_modes + 1):
        k = i * math.pi / span
        omega2 = bridge.circular_frequency_rad_per_s(i) ** 2
        x = front_m + offsets_m
        if patch_m == 0.0:
            on = (x >= 0.0) & (x <= span)
            force = np.sum(loads_n[on] * np.sin(k * x[on]))
        else:
            lo, hi = np.clip(x, 0.0, span), np.clip(x + patch_m, 0.0, span)
            force = np.sum(loads_n / patch_m * (np.cos(k * lo) - np.cos(k * hi)) / k)
        total += 2.0 * force * math.sin(i * math.pi / 2.0) / (mass * span * omega2)
    return total


@pytest.mark.parametrize('track', [LoadDistribution('sleepers', 0.6),
                                   LoadDistribution('sleepers_ballast', 0.6, 0.45, 0.3)])
def test_quasi_static_peak_equals_the_static_closed_form(track):
    # one axle of 200 kN at 1 m/s (3.6 km/h) on bridge 2, three modes: the entry transients
    # have died out (exp(-xi omega t) < 1e-3) long before the load is at mid-span, and the
    # inertia term is (Omega / omega_1)^2 ~ 2e-5 of the static one
    system = bare_bridge_2().modal_system()
    deck = track.apply(Train('one', [0.0], [200e3]))
    peak = passage_peaks(system, deck, 1.0).peak_displacement_m
    fronts = np.linspace(0.0, system.bridge.span_m, 19401)        # 0.5 mm steps
    static = max(_static_midspan_m(system, deck.axle_offsets_m, deck.axle_loads_n,
                                   deck.patch_length_m, f) for f in fronts)
    assert peak == pytest.approx(static, rel=2e-4)


@pytest.mark.parametrize('speed_kmh', [220.0, 300.0])
def test_patch_equals_the_limit_of_point_loads_across_it(speed_kmh):
    # a uniform patch is the mean of point loads over its length: the midpoint rule with M
    # loads converges to it as M^-2 (the exact solution is the limit, not a sample of it)
    system = bare_bridge_2().modal_system()
    track = LoadDistribution('sleepers_ballast', 0.6, ballast_depth_m=0.4)
    deck = track.apply(hslm_a('A2'))
    b = deck.patch_length_m
    v = speed_kmh / 3.6
    exact = batch_peaks(system, [deck], [v], 'numpy').peak_acceleration_m_per_s2[0, 0]
    errors = []
    for m in (8, 32, 128):
        u = (np.arange(m) + 0.5) / m * b
        offsets = (deck.axle_offsets_m[:, None] + u[None, :]).ravel()
        loads = np.repeat(deck.axle_loads_n / m, m)
        order = np.argsort(offsets, kind='stable')
        quad = batch_peaks(system, [Train('q', offsets[order], loads[order])], [v], 'numpy')
        errors.append(abs(quad.peak_acceleration_m_per_s2[0, 0] - exact) / exact)
    assert errors[2] < 2e-5
    assert errors[1] / errors[2] == pytest.approx(16.0, rel=0.25)      # M^-2
    assert errors[0] / errors[1] == pytest.approx(16.0, rel=0.25)


def test_patch_compiled_and_numpy_paths_agree_and_time_history_matches():
    system = bare_bridge_2().modal_system()
    deck = LoadDistribution('sleepers_ballast', 0.6, 0.35, 0.25).apply(hslm_a('A7'))
    speeds = np.array([180.0, 250.0, 333.3]) / 3.6
    compiled = batch_peaks(system, [deck], speeds, 'numba')
    reference = batch_peaks(system, [deck], speeds, 'numpy')
    for name in ('peak_acceleration_m_per_s2', 'peak_displacement_m'):
        assert getattr(compiled, name) == pytest.approx(getattr(reference, name), rel=1e-9)
    # the sampled exact history never exceeds the certified peak, and comes within sampling
    history = time_history(system, deck, speeds[1], sample_rate_hz=20000.0)
    peak = reference.peak_acceleration_m_per_s2[0, 1]
    sampled = np.abs(history.acceleration_m_per_s2).max()
    assert sampled <= peak * (1 + 1e-9)
    assert sampled == pytest.approx(peak, rel=2e-3)


def test_load_distribution_lowers_the_bridge_2_resonance_peak():
    # smoothing the loads removes the highest harmonics of the axle sequence: at the A2
    # resonance of bridge 2 the peak drops with each refinement (values in docs/VALIDATION.md)
    system = bare_bridge_2().modal_system()
    v = 220.0 / 3.6
    tracks = [LoadDistribution(), LoadDistribution('sleepers', 0.6),
              LoadDistribution('sleepers_ballast', 0.6, 0.4)]
    peaks = [passage_peaks(system, t.apply(hslm_a('A2')), v).peak_acceleration_m_per_s2
             for t in tracks]
    assert peaks[0] > peaks[1] > peaks[2]


def test_mixed_patch_lengths_in_one_batch_are_solved_per_group():
    system = bare_bridge_2(1).modal_system()
    trains = [hslm_a('A3'), LoadDistribution('sleepers_ballast', 0.6, 0.4).apply(hslm_a('A3')),
              LoadDistribution('sleepers', 0.6).apply(hslm_a('A3'))]
    together = batch_peaks(system, trains, [70.0, 80.0])
    for k, train in enumerate(trains):
        alone = batch_peaks(system, [train], [70.0, 80.0])
        assert together.peak_acceleration_m_per_s2[k] == pytest.approx(
            alone.peak_acceleration_m_per_s2[0], rel=1e-12)


@pytest.mark.parametrize('track', [LoadDistribution('sleepers', 0.6),
                                   LoadDistribution('sleepers_ballast', 0.6, 0.4, 0.2)])
def test_live_engine_with_a_track_equals_the_offline_solution(track):
    # the streaming engine fed the real axles (their stamps) spreads them itself
    scenario = replace(paper_scenario('paper_bridge_2', True, 'consistent', 2), track=track)
    system = scenario.solver_system()
    train, v = hslm_a('A4'), 250.0 / 3.6
    deck = scenario.deck_loads(train)
    history = time_history(system, deck, v, sample_rate_hz=2000.0)
    lead_s = track.reach_m / v              # the first spread load leads the first axle
    engine = make_streaming_engine(scenario)
    for x, load in zip(train.axle_offsets_m, train.axle_loads_n):
        engine.add_axle(x / v + lead_s, load, v)
    samples = np.array([engine.evaluate(t) for t in history.time_s])
    scale = np.abs(history.acceleration_m_per_s2).max()
    assert np.abs(samples[:, 2] - history.acceleration_m_per_s2).max() < 1e-9 * scale
    first = make_streaming_engine(scenario)
    first.add_axle(lead_s, train.axle_loads_n[0], v)
    later = [(x / v + lead_s, p, v) for x, p in zip(train.axle_offsets_m[1:],
                                                    train.axle_loads_n[1:])]
    window = window_peaks(system, first.snapshot(), later, history.time_s[-1] + 1.0, 0.0,
                          track=track)
    offline = passage_peaks(system, deck, v)
    assert window.peak_acceleration_m_per_s2 == pytest.approx(
        offline.peak_acceleration_m_per_s2, rel=1e-9)
    assert window.time_of_peak_acceleration_s == pytest.approx(
        offline.time_of_peak_acceleration_s, abs=1e-9)
