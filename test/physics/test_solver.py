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

"""The exact moving-load solver against closed forms, solve_ivp and conservation of energy."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ved_bridge_sim.physics import extrema, solver, streaming
from ved_bridge_sim.physics.bridge import Bridge, PAPER_BRIDGE_1
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.scenario import paper_retrofit, paper_scenario
from ved_bridge_sim.physics.sweep import (compliance, default_speeds_kmh, efficiency_indicators,
                                          envelope)
from ved_bridge_sim.physics.trains import hslm_a, hslm_a_trains, Train

KMH = 3.6


def single_load(load_n=1.0e5):
    return Train('one', [0.0], [load_n])


def test_single_load_undamped_closed_form():
    # M q'' + K q = P sin(W t) for 0 < t < L / v; with r = W / w, q(0) = q'(0) = 0:
    # q(t) = P / (K (1 - r^2)) (sin W t - r sin w t)
    bridge = PAPER_BRIDGE_1.with_damping_ratio(0.0)
    system = build_modal_system(bridge)
    speed = 40.0
    big_w, w = math.pi * speed / 30.0, 20.0
    stiffness = bridge.modal_stiffness_n_per_m(1)
    t = np.linspace(0.0, 30.0 / speed, 2001)
    r = big_w / w
    exact = 1e5 / (stiffness * (1 - r**2)) * (np.sin(big_w * t) - r * np.sin(w * t))
    history = solver.time_history(system, single_load(), speed, times_s=t)
    assert np.max(np.abs(history.displacement_m - exact)) < 1e-12 * np.max(np.abs(exact))
    amplitude = 1e5 / (stiffness * (1 - r**2))
    exact_acc = amplitude * (-big_w**2 * np.sin(big_w * t) + r * w**2 * np.sin(w * t))
    assert np.max(np.abs(history.acceleration_m_per_s2 - exact_acc)) < 1e-11 * np.max(
        np.abs(exact_acc))


def test_slow_load_gives_the_static_first_mode_deflection():
    # a crawling load: w_max -> P / K_1 = 2 P / (m L omega^2) at mid-span (first mode)
    system = build_modal_system(PAPER_BRIDGE_1)
    peaks = solver.passage_peaks(system, single_load(), 0.05)
    static = 2 * 1e5 / (25000.0 * 30.0 * 20.0**2)
    assert peaks.peak_displacement_m == pytest.approx(static, rel=1e-4)
    assert peaks.time_of_peak_displacement_s == pytest.approx(15.0 / 0.05, rel=1e-3)


def test_free_decay_logarithmic_decrement():
    # after the last axle leaves: q = A exp(-xi w t) cos(w_d t + phi); successive maxima of q
    # are a factor exp(2 pi xi / sqrt(1 - xi^2)) apart
    bridge = PAPER_BRIDGE_1.with_damping_ratio(0.03)
    system = build_modal_system(bridge)
    train = hslm_a('A8')
    speed = 250.0 / KMH
    t_exit = (train.length_m + 30.0) / speed
    period = 2 * math.pi / (20.0 * math.sqrt(1 - 0.03**2))
    t = t_exit + np.linspace(0.0, 4 * period, 40001)
    q = solver.time_history(system, train, speed, times_s=t).displacement_m
    inner = np.flatnonzero((q[1:-1] > q[:-2]) & (q[1:-1] >= q[2:])) + 1
    ratios = q[inner[:-1]] / q[inner[1:]]
    assert ratios == pytest.approx(math.exp(2 * math.pi * 0.03 / math.sqrt(1 - 0.03**2)),
                                   rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize('n_modes', [1, 3])
def test_against_solve_ivp_with_coupled_dampers(n_modes):
    # an independent integration of the same ODE: x' = A x + B F(t), F from Eq 5f
    scenario = paper_scenario('paper_bridge_2', True, 'consistent', n_modes=n_modes,
                              include_damper_stiffness=True)
    system = scenario.modal_system()
    train = hslm_a('A2')
    speed = 219.0 / KMH
    a, b = system.state_matrices()
    span = system.bridge.span_m
    modes = np.arange(1, n_modes + 1)

    def rhs(t, x):
        position = speed * t - train.axle_offsets_m
        on = (position > 0.0) & (position < span)
        force = (train.axle_loads_n[on, None]
                 * np.sin(modes[None, :] * math.pi * position[on, None] / span)).sum(axis=0)
        return a @ x + b @ force

    end = (train.length_m + span) / speed + 0.3
    t = np.linspace(0.0, end, 4000)
    events = np.sort(np.concatenate([train.axle_offsets_m, train.axle_offsets_m + span])) / speed
    x = np.zeros(2 * n_modes)
    reference = []
    edges = np.unique(np.concatenate([[0.0], events[events < end], [end]]))
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = t[(t >= lo) & (t < hi)]
        sol = solve_ivp(rhs, (lo, hi), x, t_eval=inside, rtol=1e-11, atol=1e-15,
                        method='DOP853')
        reference.append(sol.y)
        x = solve_ivp(rhs, (lo, hi), x, rtol=1e-11, atol=1e-15, method='DOP853').y[:, -1]
    q = np.concatenate(reference, axis=1)[:n_modes]
    shapes = solver.mode_shapes_at(n_modes, span / 2, span)
    reference_w = shapes @ q
    ours = solver.time_history(system, train, speed, times_s=t[t < end]).displacement_m
    assert np.max(np.abs(ours - reference_w[:ours.size])) < 1e-7 * np.max(np.abs(reference_w))


@pytest.mark.slow
def test_energy_balance():
    # work of the moving loads = kinetic + strain energy + dissipated energy at every instant
    scenario = paper_scenario('paper_bridge_1', True, 'consistent', n_modes=1)
    system = scenario.modal_system()
    train = hslm_a('A8')
    speed = 286.5 / KMH
    t = np.linspace(0.0, 6.0, 600001)
    history = solver.time_history(system, train, speed, times_s=t)
    q, v = history.displacement_m, history.velocity_m_per_s     # one mode: w(L/2) = q_1
    position = speed * t[:, None] - train.axle_offsets_m[None, :]
    on = (position > 0) & (position < 30.0)
    force = np.where(on, train.axle_loads_n * np.sin(math.pi * position / 30.0), 0.0).sum(axis=1)
    mass = system.mass_kg[0]
    stiffness = system.stiffness_n_per_m[0, 0]
    damping = system.damping_n_s_per_m[0, 0]
    power_in = force * v
    dissipated = damping * v**2
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power_in[1:] + power_in[:-1]) * np.diff(t))])
    lost = np.concatenate([[0.0], np.cumsum(0.5 * (dissipated[1:] + dissipated[:-1])
                                            * np.diff(t))])
    energy = 0.5 * mass * v**2 + 0.5 * stiffness * q**2
    assert np.max(np.abs(work - lost - energy)) < 1e-6 * np.max(work)


def test_exact_peaks_bound_every_dense_sample_and_are_attained():
    system = paper_scenario('paper_bridge_2', True).modal_system()
    for train_name, speed_kmh in (('A2', 219.2), ('A7', 300.0), ('A1', 123.4)):
        train = hslm_a(train_name)
        peaks = solver.passage_peaks(system, train, speed_kmh / KMH)
        dense = solver.time_history(system, train, speed_kmh / KMH, sample_rate_hz=50000.0)
        a = np.abs(dense.acceleration_m_per_s2).max()
        d = np.abs(dense.displacement_m).max()
        assert a <= peaks.peak_acceleration_m_per_s2 <= a * (1 + 2e-5)
        assert d <= peaks.peak_displacement_m <= d * (1 + 2e-5)
        # the reported instant really has that value, and the companion is the other quantity
        at = solver.time_history(system, train, speed_kmh / KMH,
                                 times_s=[peaks.time_of_peak_acceleration_s])
        assert abs(at.acceleration_m_per_s2[0]) == pytest.approx(
            peaks.peak_acceleration_m_per_s2, rel=1e-12)
        assert at.displacement_m[0] == pytest.approx(
            peaks.displacement_at_peak_acceleration_m, rel=1e-9, abs=1e-15)


def test_peak_in_free_vibration_and_corner_peaks_are_found():
    # a single short fast load: the acceleration peak comes after it has left the span
    system = build_modal_system(PAPER_BRIDGE_1)
    speed = 300.0 / KMH
    peaks = solver.passage_peaks(system, single_load(), speed)
    assert peaks.time_of_peak_acceleration_s > 30.0 / speed
    dense = solver.time_history(system, single_load(), speed, sample_rate_hz=100000.0)
    assert peaks.peak_acceleration_m_per_s2 == pytest.approx(
        np.abs(dense.acceleration_m_per_s2).max(), rel=1e-6)
    # q'' has a kink at an entry: an undamped deck at rest hit by a load has |q''| maximal at
    # the exit corner when the passage is very short against the period
    stiff = Bridge('stiff', 30.0, 1e12, 1e3, 0.0)
    system = build_modal_system(stiff)
    peaks = solver.passage_peaks(system, single_load(), 1000.0)
    dense = solver.time_history(system, single_load(), 1000.0, sample_rate_hz=1e6)
    assert peaks.peak_acceleration_m_per_s2 >= np.abs(dense.acceleration_m_per_s2).max()


@pytest.mark.parametrize('bridge', ['paper_bridge_1', 'paper_bridge_2'])
def test_batch_equals_single_cases(bridge):
    # a sweep-sized batch takes the lobe method, one passage the sampling method
    system = paper_scenario(bridge, True).modal_system()
    trains = hslm_a_trains()[::3]
    speeds = np.linspace(120.0, 410.0, 25) / KMH
    assert len(trains) * speeds.size >= extrema.LOBE_MIN_CASES
    batch = solver.batch_peaks(system, trains, speeds)
    for i, train in enumerate(trains):
        for j in range(i, speeds.size, 6):
            one = solver.passage_peaks(system, train, speeds[j])
            got = batch.case((i, j))
            assert got.peak_acceleration_m_per_s2 == pytest.approx(
                one.peak_acceleration_m_per_s2, rel=1e-11)
            assert got.peak_displacement_m == pytest.approx(one.peak_displacement_m, rel=1e-11)
            # the times and companions are those of the peak (a flat maximum's time is
            # only defined to about sqrt(eps))
            at = solver.time_history(system, train, speeds[j], times_s=[
                got.time_of_peak_acceleration_s, got.time_of_peak_displacement_s])
            assert abs(at.acceleration_m_per_s2[0]) == pytest.approx(
                got.peak_acceleration_m_per_s2, rel=1e-10)
            assert at.displacement_m[0] == pytest.approx(
                got.displacement_at_peak_acceleration_m, rel=1e-9, abs=1e-12)
            assert abs(at.displacement_m[1]) == pytest.approx(got.peak_displacement_m, rel=1e-10)


def test_streaming_equals_offline_with_late_and_shuffled_axles():
    system = paper_scenario('paper_bridge_1', True, n_modes=3).modal_system()
    train = hslm_a('A8')
    speed = 286.5 / KMH
    t = np.arange(0.0, solver.passage_duration_s(system, train, speed), 1.0 / 400.0)
    offline = solver.time_history(system, train, speed, times_s=t)
    stream = streaming.StreamingResponse(system)
    order = np.random.default_rng(3).permutation(train.n_axles)
    late = []
    out = []
    for k, instant in enumerate(t):
        if k == 700:       # 1.75 s: the remaining axles arrive late, some already passed
            late = [stream.add_axle(train.axle_offsets_m[i] / speed, train.axle_loads_n[i], speed)
                    for i in order[20:]]
        if k == 0:
            for i in order[:20]:
                stream.add_axle(train.axle_offsets_m[i] / speed, train.axle_loads_n[i], speed)
        out.append(stream.evaluate(instant))
    out = np.array(out)
    assert any(late) and not all(late)
    peak = np.abs(offline.acceleration_m_per_s2).max()
    assert np.max(np.abs(out[700:, 2] - offline.acceleration_m_per_s2[700:])) < 1e-9 * peak
    assert np.max(np.abs(out[700:, 0] - offline.displacement_m[700:])) < 1e-9 * np.abs(
        offline.displacement_m).max()
    with pytest.raises(ValueError, match='back in time'):
        stream.evaluate(1.0)
    with pytest.raises(ValueError, match='load_n'):
        stream.add_axle(1.0, float('nan'), speed)
    stream.reset(0.5)
    assert stream.evaluate(0.6) == (0.0, 0.0, 0.0)


def test_higher_modes_raise_bridge_1_acceleration_about_5_percent():
    # EUROCODE.md section 3: modes 1 + 3 add +4.9 % (bridge 1, A8, 286.5 km/h)
    train, speed = hslm_a('A8'), 286.5 / KMH
    one = solver.passage_peaks(paper_scenario('paper_bridge_1', False).modal_system(), train,
                               speed)
    three = solver.passage_peaks(
        paper_scenario('paper_bridge_1', False, n_modes=3).modal_system(), train, speed)
    ratio = three.peak_acceleration_m_per_s2 / one.peak_acceleration_m_per_s2
    assert ratio == pytest.approx(1.049, abs=0.003)
    assert three.peak_displacement_m == pytest.approx(one.peak_displacement_m, rel=0.01)


def test_envelope_resonances_and_checks():
    system = paper_scenario('paper_bridge_2', False).modal_system()
    result = envelope(system, [hslm_a('A2')], default_speeds_kmh(150.0, 300.0))
    top = result.maximum('HSLM-A2')
    # EUROCODE.md section 5: a 0.1 km/h sweep puts the i = 4 peak at 219.2 km/h
    assert top.speed_kmh == pytest.approx(219.2, abs=0.051)
    assert result.resonance_speeds_kmh['HSLM-A2'][3] == pytest.approx(218.9, abs=0.05)
    row = compliance(result, 9.7)[0]
    assert not row.acceleration_ok and row.displacement_ok and not row.passes
    retro = envelope(paper_scenario('paper_bridge_2', True).modal_system(), [hslm_a('A2')],
                     default_speeds_kmh(150.0, 300.0))
    assert compliance(retro, 9.7)[0].passes
    j1, j2 = efficiency_indicators(retro.worst().value, result.worst().value,
                                   retro.worst('displacement').value,
                                   result.worst('displacement').value)
    assert 0.3 < j1 < 0.6 and 0.1 < j2 < 0.4
    with pytest.raises(ValueError, match='speeds'):
        envelope(system, [hslm_a('A2')], [-1.0])


def test_retrofit_layout_phi_enters_damping():
    system = build_modal_system(PAPER_BRIDGE_1, paper_retrofit('paper_bridge_1'))
    assert system.damping_n_s_per_m[0, 0] > 2 * 0.01 * 20.0 * system.mass_kg[0]


def test_streaming_lone_late_axle_is_superposed_exactly():
    # the first axle of a passage arrives after its entry instant, alone on the deck at its
    # speed: it must be superposed (entry now, exit later), not lost or crash
    system = paper_scenario('paper_bridge_2', True).modal_system()
    speed = 200.0 / KMH
    load = single_load()
    t = np.arange(0.0, 1.0, 1.0 / 500.0)
    offline = solver.time_history(system, load, speed, times_s=t)
    stream = streaming.StreamingResponse(system)
    out = [stream.evaluate(x) for x in t[:25]]
    assert stream.add_axle(0.0, 1e5, speed)          # late: entered at t = 0
    out += [stream.evaluate(x) for x in t[25:]]
    acc = np.array(out)[:, 2]
    assert np.max(np.abs(acc[25:] - offline.acceleration_m_per_s2[25:])) < 1e-9 * np.abs(
        offline.acceleration_m_per_s2).max()
    # an axle whose exit is already past too: applied whole, then the deck rings freely
    stream = streaming.StreamingResponse(system)
    stream.evaluate(0.5)
    assert stream.add_axle(0.0, 1e5, speed)
    assert stream.evaluate(0.6)[0] == pytest.approx(
        solver.time_history(system, load, speed, times_s=[0.6]).displacement_m[0], rel=1e-9)


def test_window_peaks_include_what_still_rings_from_the_previous_passage():
    # two HSLM-A8 passages 2 s apart on the lightly damped bridge 1: the second passage's
    # window peak is that of the total response, not of the deck at rest
    system = paper_scenario('paper_bridge_1', False).modal_system()
    train, speed = hslm_a('A8'), 286.5 / KMH
    start_2 = (train.length_m + 30.0) / speed + 2.0
    engine = streaming.StreamingResponse(system)
    for x, load in zip(train.axle_offsets_m, train.axle_loads_n):
        engine.add_axle(x / speed, load, speed)
    engine.advance(start_2 - 0.3)
    snapshot = engine.snapshot()
    second = [(start_2 + x / speed, load, speed)
              for x, load in zip(train.axle_offsets_m, train.axle_loads_n)]
    end = start_2 + (train.length_m + 30.0) / speed + solver.free_vibration_duration_s(system)
    peaks = streaming.window_peaks(system, snapshot, second, end, from_time_s=start_2)
    # independent: both passages as one long train, densely sampled over the same window
    both = Train('two', np.r_[train.axle_offsets_m, train.axle_offsets_m + start_2 * speed],
                 np.r_[train.axle_loads_n, train.axle_loads_n])
    t = np.linspace(start_2, end, 400001)
    dense = solver.time_history(system, both, speed, times_s=t)
    a = np.abs(dense.acceleration_m_per_s2).max()
    assert a <= peaks.peak_acceleration_m_per_s2 <= a * (1 + 1e-6)
    w = np.abs(dense.displacement_m).max()
    assert w <= peaks.peak_displacement_m <= w * (1 + 1e-6)
    alone = solver.passage_peaks(system, train, speed)
    assert peaks.peak_acceleration_m_per_s2 > 1.15 * alone.peak_acceleration_m_per_s2
    # an axle of the window that arrived late (entry before the snapshot) is superposed too
    late = [(snapshot.time_s - 0.1, 1e5, speed)]
    with_late = streaming.window_peaks(system, snapshot, late, end)
    reference = Train('late', [0.0], [1e5])
    t = np.linspace(snapshot.time_s, end, 200001)
    one = solver.time_history(system, train, speed, times_s=t).acceleration_m_per_s2
    two = solver.time_history(system, reference, speed,
                              times_s=t - snapshot.time_s + 0.1).acceleration_m_per_s2
    expected = np.abs(one + two).max()
    assert with_late.peak_acceleration_m_per_s2 == pytest.approx(expected, rel=1e-5)


def test_streaming_engine_keeps_a_bounded_cache_of_speeds_and_stays_exact():
    # a stream of distinct speeds (one axle each) would grow the unit-response cache without
    # end; beyond SPEED_MEMORY the speeds of no open axle are dropped and rebuilt exactly
    system = paper_scenario('paper_bridge_2', False).modal_system()
    engine = streaming.StreamingResponse(system)
    span_m = system.bridge.span_m
    for k, speed in enumerate(np.linspace(40.0, 80.0, 2 * streaming.SPEED_MEMORY)):
        engine.add_axle(k * 0.5, 1e3, float(speed))
        engine.evaluate(k * 0.5 + span_m / speed + 0.01)   # that axle has left
        assert engine.cached_speeds <= streaming.SPEED_MEMORY
        assert not engine.speeds_on_deck
    # after the churn the engine is still the exact solution: one train on the deck at rest
    # equals the offline solver
    train, speed = hslm_a('A2'), 60.0
    start = 1e4
    engine.reset(start)
    for offset_m, load_n in zip(train.axle_offsets_m, train.axle_loads_n):
        engine.add_axle(start + offset_m / speed, load_n, speed)
    history = solver.time_history(system, train, speed, sample_rate_hz=200.0)
    for t, w in zip(history.time_s[::50], history.displacement_m[::50]):
        assert engine.evaluate(start + t)[0] == pytest.approx(w, rel=1e-9, abs=1e-12)
