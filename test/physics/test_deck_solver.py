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
The exact solver of any deck by its modes.

* A simply supported span through :mod:`.deck_solver` equals :mod:`.solver` (events at entry
  and exit only) on random trains, speeds, 1 to 6 modes and sensors anywhere, to 1e-10.
* The growing terms exp(+beta v t) of a continuous beam's shapes are stable: a long train on
  3 x 20 m with 9 modes equals a superposition of every axle's SDOF response on every piece
  written here (no recursion); the all-forward recursion of the same residues is wrong by
  more than 1e20 times the response.
"""

import math

import numpy as np
import pytest

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.physics import deck_solver, extrema, solver
from ved_bridge_sim.physics.bridge import Bridge
from ved_bridge_sim.physics.continuous_beam import continuous_beam_modes
from ved_bridge_sim.physics.deck_modes import simply_supported_modes
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.trains import hslm_a, hslm_b, Train


def random_train(rng):
    """Return an HSLM-A, an HSLM-B or a random axle table (5-30 axles, 50-250 kN)."""
    pick = rng.integers(3)
    if pick == 0:
        return hslm_a(int(rng.integers(1, 11)))
    if pick == 1:
        return hslm_b(int(rng.integers(10, 21)), float(rng.uniform(2.5, 3.5)))
    n = int(rng.integers(5, 31))
    offsets = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 20.0, n - 1))])
    return Train('random', offsets, rng.uniform(5e4, 2.5e5, n))


def solver_peaks_at(system, train, speeds, position_m):
    """Peaks of solver's own events and residues read at ``position_m`` (numpy search)."""
    unit = solver.conjugate_half(solver.unit_response(system, speeds, position_m))
    seq = solver.event_sequence(train, system.bridge.span_m)
    positions = seq.positions_m[None, :]
    entry = np.where(seq.is_exit, 0.0, seq.loads_n)[None, :]
    leave = np.where(seq.is_exit, seq.loads_n, 0.0)[None, :]
    times, states = solver.event_states(unit, positions, entry, leave, speeds)
    n_j, _, n_s, n_e = states.shape
    durations = np.diff(times, axis=2,
                        append=times[:, :, -1:] + solver.free_vibration_duration_s(system))
    mu = unit.exponents.T
    flat = states.reshape(n_j, n_s, n_e)
    acc = extrema.segment_extrema(flat * (mu ** 2)[:, :, None], mu, times[0], durations[0],
                                  'numpy')[0]
    disp = extrema.segment_extrema(flat, mu, times[0], durations[0], 'numpy')[0]
    return acc, disp


@pytest.mark.parametrize('seed', range(6))
def test_simply_supported_equals_the_solver(seed):
    rng = np.random.default_rng(seed)
    span = float(rng.uniform(8.0, 40.0))
    bridge = Bridge(name='random', span_m=span, mass_per_length_kg_per_m=float(
        rng.uniform(5e3, 3e4)), bending_stiffness_n_m2=float(10 ** rng.uniform(9.5, 11.5)),
        damping_ratio=float(rng.uniform(0.005, 0.05)))
    n_modes = seed + 1
    train = random_train(rng)
    speeds = rng.uniform(20.0, 115.0, 3)
    sensors = np.concatenate([[0.5 * span], rng.uniform(0.0, span, 2)])
    deck = simply_supported_modes(bridge, n_modes, sensors)
    system = build_modal_system(bridge, n_modes=n_modes)
    ours = deck_solver.deck_batch_peaks(deck, [train], speeds)
    mid = solver.batch_peaks(system, [train], speeds, 'numpy')
    for name in solver.Peaks.__annotations__:
        if name.startswith('time'):
            continue
        np.testing.assert_allclose(getattr(ours, name)[0, :, 0], getattr(mid, name)[0],
                                   rtol=1e-10, atol=1e-10 * np.abs(getattr(mid, name)).max())
    for r, x in enumerate(sensors[1:], start=1):
        acc, disp = solver_peaks_at(system, train, speeds, float(x))
        np.testing.assert_allclose(ours.peak_acceleration_m_per_s2[0, :, r], acc, rtol=1e-10)
        np.testing.assert_allclose(ours.peak_displacement_m[0, :, r], disp, rtol=1e-10)


def superposed_history(deck, train, speed, times):
    """
    Return the acceleration (times, R) by superposing every axle's every piece, no recursion.

    M q'' + C q' + K q = P phi(v t - x_k) on one piece, switched on at t_on and off at
    t_off = t_on + h / v: each force term g exp(nu tau) gives the particular solution
    g / (M (nu - l1) (nu - l2)) exp(nu tau) on [t_on, t_off] (the growing one written from
    t_off, exp(-nu (t_off - t)), so nothing is large) and the free terms
    A exp(l1 tau) + B exp(l2 tau) with q(0) = q'(0) = 0 from t_on, minus the same from t_off
    for the force's value there; l1, l2 the SDOF's roots. Closed form per mode, in double
    precision, independent of the solver's eigenbasis and recursion.
    """
    t = np.asarray(times, dtype=float)[:, None]
    breaks = deck.breaks_m - deck.breaks_m[0]
    q_dd = np.zeros((t.size, deck.n_modes))
    for i, shape in enumerate(deck.shapes):
        beta = shape.wavenumber_per_m
        omega = 2.0 * math.pi * deck.frequencies_hz[i]
        xi = deck.damping_ratios[i]
        root = omega * math.sqrt(1.0 - xi * xi)
        l1, l2 = complex(-xi * omega, root), complex(-xi * omega, -root)
        nus = np.array([1j * beta * speed, -1j * beta * speed, -beta * speed, beta * speed])
        for p in range(shape.n_pieces):
            a, b, c, d = shape.coefficients[p]
            h = breaks[p + 1] - breaks[p]
            far = math.exp(-beta * h)
            turn = np.exp(1j * beta * h)
            g_on = np.array([a / 2j + b / 2, -a / 2j + b / 2, c, d * far])
            g_off = np.array([(a / 2j + b / 2) * turn, (-a / 2j + b / 2) / turn, c * far, d])
            t_on = (train.axle_offsets_m[None, :] + breaks[p]) / speed           # (1, K)
            t_off = t_on + h / speed
            loads = train.axle_loads_n[None, :]
            for nu, on, off in zip(nus, g_on, g_off):
                scale = 1.0 / (deck.modal_masses_kg[i] * (nu - l1) * (nu - l2))
                inside = (t >= t_on) & (t < t_off)
                if nu.real > 0.0:
                    particular = off * scale * np.exp(-nu * np.where(inside, t_off - t, 0.0))
                else:
                    particular = on * scale * np.exp(nu * np.where(inside, t - t_on, 0.0))
                total = np.where(inside, nu ** 2 * particular, 0.0)
                for gain, t_e in ((on, t_on), (-off, t_off)):
                    k = gain * scale
                    a1, a2 = -k * (nu - l2) / (l1 - l2), k * (nu - l1) / (l1 - l2)
                    tau = np.where(t >= t_e, t - t_e, 0.0)
                    total = total + np.where(t >= t_e, a1 * l1 ** 2 * np.exp(l1 * tau)
                                             + a2 * l2 ** 2 * np.exp(l2 * tau), 0.0)
                q_dd[:, i] += (loads * total).sum(axis=1).real
    return q_dd @ deck.shape_matrix(deck.sensor_positions_m).T


def test_growing_terms_are_stable_on_a_long_train():
    deck = continuous_beam_modes([20.0, 20.0, 20.0], 6.0e10, 15000.0, n_modes=9,
                                 damping_ratio=0.01)
    train = hslm_a(10)                               # 388.5 m, 36 axles
    speed = 300.0 / 3.6
    end = (train.length_m + deck.length_m) / speed
    rng = np.random.default_rng(7)
    times = np.sort(np.concatenate([rng.uniform(0.0, end + 0.2, 400), [end - 0.01]]))
    reference = superposed_history(deck, train, speed, times)
    exact = deck_solver.deck_time_history(deck, train, speed, times)
    scale = np.abs(reference).max()
    assert scale > 0.1
    np.testing.assert_allclose(exact.acceleration_m_per_s2, reference, atol=1e-10 * scale)
    forward = deck_solver.deck_time_history(deck, train, speed, times, backward_growing=False)
    assert np.abs(forward.acceleration_m_per_s2 - reference).max() > 1e20 * scale
    # the certified peak is reached where the reference says so, and no sample beats it
    peaks = deck_solver.deck_batch_peaks(deck, [train], [speed])
    for r in range(3):
        peak = peaks.peak_acceleration_m_per_s2[0, 0, r]
        at = superposed_history(deck, train, speed,
                                [peaks.time_of_peak_acceleration_s[0, 0, r]])[0, r]
        assert abs(at) == pytest.approx(peak, rel=1e-9)
        assert np.all(np.abs(reference[:, r]) <= peak * (1.0 + 1e-12))


def test_forcing_changes_are_continuous_for_a_continuous_beam():
    # a load crossing an interior support: the force it puts into each mode is continuous
    # (phi(x_p) = 0), so the change g of its force's value at the crossing is 0
    deck = continuous_beam_modes([20.0, 25.0, 20.0], 6.0e10, 15000.0, n_modes=6)
    g = deck_solver.forcing_coefficients(deck)
    np.testing.assert_allclose(g.sum(axis=2).real, 0.0, atol=1e-12)
    assert np.abs(g).max() < 2.0                         # no large terms (decaying basis)


def test_patch_loads_are_refused():
    deck = continuous_beam_modes([20.0, 20.0], 6.0e10, 15000.0, n_modes=2)
    train = Train('patch', [0.0, 3.0], [1e5, 1e5], patch_length_m=0.5)
    with pytest.raises(ValueError, match='patches'):
        deck_solver.deck_batch_peaks(deck, [train], [50.0])


def test_first_mode_resonance_of_two_equal_spans_is_the_simply_supported_one():
    # the first mode of two equal spans is the simply supported span's on each (beta L = pi,
    # antisymmetric), with twice the modal mass: at mid-span of span 1 its one-mode response
    # to a train is the simply supported span's one-mode response to that train on span 1
    # alone, minus its response to the same train on span 2 (by superposition)
    bridge = Bridge(name='25 m', span_m=25.0, mass_per_length_kg_per_m=15000.0,
                    bending_stiffness_n_m2=6.0e10, damping_ratio=0.01)
    deck = continuous_beam_modes([25.0, 25.0], 6.0e10, 15000.0, n_modes=1, damping_ratio=0.01,
                                 sensor_positions_m=[12.5])
    train = hslm_a(3)
    speed = 70.0
    times = np.linspace(0.0, 8.0, 401)
    ours = deck_solver.deck_time_history(deck, train, speed, times).acceleration_m_per_s2[:, 0]
    one = build_modal_system(bridge, n_modes=1)
    on_first = solver.time_history(one, train, speed, times).acceleration_m_per_s2
    on_second = solver.time_history(one, train, speed, times - 25.0 / speed
                                    ).acceleration_m_per_s2
    # the two-span mode has modal mass 2 M and the shape -sin on span 2: halve the sum
    expected = 0.5 * (on_first - on_second)
    np.testing.assert_allclose(ours, expected, atol=1e-10 * np.abs(expected).max())
    assert math.isfinite(float(np.abs(ours).max()))


@pytest.mark.parametrize('seed', range(3))
def test_compiled_peaks_equal_numpy_on_random_continuous_decks(seed):
    # 1 to 4 spans of 8-35 m, 1 to 6 modes, sensors anywhere, random trains and speeds: the
    # compiled peak search (growing terms' sizes |c| exp(Re mu d)) = the numpy reference
    pytest.importorskip('numba')
    rng = np.random.default_rng(seed)
    spans = rng.uniform(8.0, 35.0, int(rng.integers(1, 5)))
    deck = continuous_beam_modes(spans, float(10 ** rng.uniform(9.8, 11.0)),
                                 float(rng.uniform(6e3, 2.5e4)), n_modes=int(rng.integers(1, 7)),
                                 damping_ratio=float(rng.uniform(0.005, 0.04)),
                                 sensor_positions_m=rng.uniform(0.0, spans.sum(), 3))
    trains = [random_train(rng) for _ in range(2)]
    speeds = rng.uniform(20.0, 115.0, 8)
    reference = deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numpy')
    compiled = deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numba')
    for name in ('peak_acceleration_m_per_s2', 'peak_displacement_m'):
        np.testing.assert_allclose(getattr(compiled, name), getattr(reference, name),
                                   rtol=1e-12)


def test_fe_export_example_through_the_deck_solver_equals_the_closed_form():
    # config/fe_export_example: two continuous 20 m spans exported at 41 stations and fitted
    # piece by piece (physics/fe_modes.py): 40 pieces, so 41 events per axle; the same
    # passages as the closed-form beam of 2 pieces (its shapes scaled to max |phi| = 1 on the
    # exporter's grid, its masses with them: the responses are the same)
    from ved_bridge_sim.physics.fe_modes import load_fe_modes
    fitted = load_fe_modes(resolve_config_file('fe_export_example/deck.yaml')).deck_modes
    closed = continuous_beam_modes([20.0, 20.0], 3.0e10, 15000.0, n_modes=4,
                                   damping_ratio=0.01, sensor_positions_m=[10.0, 30.0])
    assert fitted.breaks_m.size == 41
    trains = [hslm_a(3), hslm_a(7)]
    speeds = np.array([50.0, 75.0, 100.0])
    ours = deck_solver.deck_batch_peaks(fitted, trains, speeds)
    reference = deck_solver.deck_batch_peaks(closed, trains, speeds)
    for name in ('peak_acceleration_m_per_s2', 'peak_displacement_m'):
        np.testing.assert_allclose(getattr(ours, name), getattr(reference, name), rtol=1e-8)


def _free_continuation(deck, train, speed, tau):
    """Every mode free after the last event, in closed form from its y_0, v_0 there."""
    last = deck_solver.deck_time_history(deck, train, speed, np.zeros(1)).last_event_time_s
    y = np.zeros((tau.size, deck.sensor_positions_m.size))
    acc = np.zeros_like(y)
    phi = deck.shape_matrix(deck.sensor_positions_m)                   # (R, N)
    for i in range(deck.n_modes):
        alone = type(deck)(deck.name, deck.frequencies_hz[i:i + 1],
                           deck.modal_masses_kg[i:i + 1], deck.damping_ratios[i:i + 1],
                           deck.shapes[i:i + 1], deck.sensor_positions_m,
                           deck.span_lengths_m, deck.source)
        at = deck_solver.deck_time_history(alone, train, speed, np.array([last]))
        # the mode's q_i, q_i' from its part at a sensor where phi_i(x) is largest
        r = int(np.argmax(np.abs(phi[:, i])))
        q0 = at.displacement_m[0, r] / phi[r, i]
        v0 = at.velocity_m_per_s[0, r] / phi[r, i]
        omega = 2.0 * math.pi * deck.frequencies_hz[i]
        xi = deck.damping_ratios[i]
        wd = omega * math.sqrt(1.0 - xi * xi)
        decay, cos, sin = np.exp(-xi * omega * tau), np.cos(wd * tau), np.sin(wd * tau)
        q = decay * (q0 * cos + (v0 + xi * omega * q0) / wd * sin)
        rate = decay * (v0 * cos - (omega * omega * q0 + xi * omega * v0) / wd * sin)
        y += np.outer(q, phi[:, i])
        acc += np.outer(-2.0 * xi * omega * rate - omega * omega * q, phi[:, i])
    return last, y, acc


@pytest.mark.parametrize('modes', [4, 30])
def test_the_history_long_after_the_last_axle_is_the_free_vibration(modes):
    # Before: nan once exp(+beta v tau) of a growing term (state exactly 0 after the last
    # event) overflowed: 1,236 of 3,001 samples with the Eurocode modes, 6,645 with 30 modes
    # (HSLM-A10, 420 km/h, 30 s)
    spans = (20.0, 25.0, 20.0)
    deck = continuous_beam_modes(spans, 6.0e10, 16000.0, modes, 0.01, 'prestressed_concrete')
    train, speed = hslm_a('A10'), 420.0 / 3.6
    last, y, acc = _free_continuation(deck, train, speed, np.linspace(0.0, 25.0, 2501))
    history = deck_solver.deck_time_history(deck, train, speed, last + np.linspace(0.0, 25.0,
                                                                                   2501))
    assert np.all(np.isfinite(history.acceleration_m_per_s2))
    np.testing.assert_allclose(history.displacement_m, y, rtol=0,
                               atol=1e-9 * np.abs(y).max())
    np.testing.assert_allclose(history.acceleration_m_per_s2, acc, rtol=0,
                               atol=1e-9 * np.abs(acc).max())
