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

"""Continuous beams: published eigenvalues, an independent Hermite FE, the one-span case."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
import scipy.linalg

from ved_bridge_sim.physics import continuous_beam, deck_solver, solver
from ved_bridge_sim.physics.bridge import Bridge
from ved_bridge_sim.physics.continuous_beam import (continuous_beam_modes, shape_integral,
                                                    wavenumbers_per_m)
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.trains import hslm_a, Train


def hermite_fe(spans_m, ei_n_m2, m_kg_per_m, per_span):
    """
    Return K, M (pinned supports removed), node positions and the free DOFs of a Hermite FE.

    Cubic Hermite beam elements (w, w' per node), the consistent mass m l / 420 [...]; the
    deflection of every support node is fixed (pinned), the rotations are free.
    """
    nodes, supports = [0.0], [0]
    for span in spans_m:
        for _ in range(per_span):
            nodes.append(nodes[-1] + span / per_span)
        supports.append(len(nodes) - 1)
    nodes = np.array(nodes)
    n_dof = 2 * nodes.size
    k_global, m_global = np.zeros((n_dof, n_dof)), np.zeros((n_dof, n_dof))
    for e in range(nodes.size - 1):
        h = nodes[e + 1] - nodes[e]
        k_e = ei_n_m2 / h**3 * np.array([[12, 6 * h, -12, 6 * h],
                                         [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                         [-12, -6 * h, 12, -6 * h],
                                         [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
        m_e = m_kg_per_m * h / 420.0 * np.array([[156, 22 * h, 54, -13 * h],
                                                 [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                                 [54, 13 * h, 156, -22 * h],
                                                 [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
        block = slice(2 * e, 2 * e + 4)
        k_global[block, block] += k_e
        m_global[block, block] += m_e
    free = np.setdiff1d(np.arange(n_dof), 2 * np.array(supports))
    return k_global[np.ix_(free, free)], m_global[np.ix_(free, free)], nodes, free


def fe_wavenumbers(spans_m, per_span):
    """Return beta [1/m] of the FE's modes (EI = m = 1, solved on spans scaled to L_max = 1)."""
    scale = max(spans_m)
    k, m, _, _ = hermite_fe([s / scale for s in spans_m], 1.0, 1.0, per_span)
    # the inverse problem M x = (1 / omega^2) K x: its rounding is relative to the largest
    # 1 / omega^2, so the low modes are accurate (the direct one loses them to the highest)
    inverse = scipy.linalg.eigh(m, k, eigvals_only=True)[::-1][:30]
    return np.sqrt(np.sqrt(1.0 / inverse)) / scale


def test_two_equal_spans_published_eigenvalues():
    # beta L of two equal pinned spans (Blevins, Formulas for natural frequency, Table 8-3):
    # pi, 3.9266, 2 pi, 7.0686, published to 4 decimals
    beta = wavenumbers_per_m([1.0, 1.0], 7.5)
    np.testing.assert_allclose(beta, [math.pi, 3.9266, 2 * math.pi, 7.0686], atol=6e-5)


def test_three_equal_spans_published_eigenvalues():
    # beta L of three equal pinned spans: pi, 3.5564, 4.2975, 2 pi, 6.7076 to 4 decimals; the
    # sixth is 7.42954 here and in the FE below (a brief quoted 7.4362, which the FE refutes)
    beta = wavenumbers_per_m([1.0, 1.0, 1.0], 7.5)
    np.testing.assert_allclose(beta[:5], [math.pi, 3.5564, 4.2975, 2 * math.pi, 6.7076],
                               atol=6e-5)
    np.testing.assert_allclose(beta[5], fe_wavenumbers([1.0, 1.0, 1.0], 40)[5], rtol=2e-6)


@pytest.mark.parametrize('spans', [[20.0, 30.0], [20.0, 25.0, 20.0], [12.0, 31.0, 17.0, 22.0]])
def test_unequal_spans_against_hermite_fe(spans):
    # FE of Hermite elements converges from above as h^4 in omega: 40 -> 80 elements per span
    # cut the error 16-fold; the closed form lies within the finer FE's error and below it (to
    # the rounding of the FE eigenproblem, below 2e-10 relative in beta)
    top = 5.5 * math.pi / max(spans)
    exact = wavenumbers_per_m(spans, top)
    coarse = fe_wavenumbers(spans, 40)[:exact.size]
    fine = fe_wavenumbers(spans, 80)
    # the same count of roots below the top (no root lost by the sign scan)
    assert exact.size == np.count_nonzero(fine <= top)
    error_fine = fine[:exact.size] - exact
    assert np.all(error_fine >= -2e-10 * exact)
    np.testing.assert_allclose(fine[:exact.size], exact, rtol=2e-6)
    resolved = error_fine > 1e-9 * exact
    assert np.count_nonzero(resolved) >= 3
    np.testing.assert_allclose((coarse - exact)[resolved] / error_fine[resolved], 16.0,
                               rtol=0.1)


def test_shapes_satisfy_the_support_conditions():
    spans = [20.0, 25.0, 15.0]
    deck = continuous_beam_modes(spans, 6.0e10, 15000.0, n_modes=6)
    supports = deck.breaks_m
    for shape in deck.shapes:
        beta = shape.wavenumber_per_m
        assert np.max(np.abs(shape.values(supports))) < 1e-10
        for x in supports[1:-1]:
            for k in (1, 2):
                left = shape.values([x - 1e-9], k)[0] / beta**k
                right = shape.values([x], k)[0] / beta**k
                assert abs(left - right) < 1e-7
        assert abs(shape.values([0.0], 2)[0]) < 1e-10 * beta**2
        assert abs(shape.values([supports[-1] - 1e-12], 2)[0]) < 1e-9 * beta**2
        # the Euler-Bernoulli equation phi'''' = beta^4 phi inside every span
        x = np.linspace(0.5, supports[-1] - 0.5, 97)
        x = x[np.min(np.abs(x[:, None] - supports[None, :]), axis=1) > 0.1]
        np.testing.assert_allclose(shape.values(x, 4) / beta**4, shape.values(x), atol=1e-10)
        grid = np.linspace(0.0, supports[-1], 20001)
        assert abs(np.max(np.abs(shape.values(grid))) - 1.0) < 1e-6


def test_modal_masses_against_dense_quadrature():
    deck = continuous_beam_modes([20.0, 30.0], 6.0e10, 15000.0, n_modes=5)
    grid = np.linspace(0.0, 50.0, 400001)
    for shape, mass in zip(deck.shapes, deck.modal_masses_kg):
        values = shape.values(grid) ** 2
        trapezoid = float(np.sum(0.5 * (values[1:] + values[:-1]) * np.diff(grid)))
        assert mass == pytest.approx(15000.0 * trapezoid, rel=1e-9)
        assert mass == pytest.approx(15000.0 * shape_integral(shape), rel=1e-13)


def test_one_span_equals_the_simply_supported_span():
    bridge = Bridge(name='one span', span_m=25.0, mass_per_length_kg_per_m=15000.0,
                    bending_stiffness_n_m2=6.0e10, damping_ratio=0.01)
    deck = continuous_beam_modes([25.0], 6.0e10, 15000.0, n_modes=4, damping_ratio=0.01)
    np.testing.assert_allclose(deck.frequencies_hz,
                               [bridge.natural_frequency_hz(i) for i in range(1, 5)],
                               rtol=1e-12)
    np.testing.assert_allclose(deck.modal_masses_kg, bridge.modal_mass_kg, rtol=1e-12)
    x = np.linspace(0.0, 25.0, 101)
    for i, shape in enumerate(deck.shapes, start=1):
        np.testing.assert_allclose(np.abs(shape.values(x)),
                                   np.abs(np.sin(i * math.pi * x / 25.0)), atol=1e-12)
    # and its passages: the deck solver on the one-span beam = the simply supported solver
    trains = [hslm_a(2), hslm_a(9)]
    speeds = np.array([45.0, 61.0, 83.0])
    ours = deck_solver.deck_batch_peaks(deck, trains, speeds)
    theirs = solver.batch_peaks(build_modal_system(bridge, n_modes=4), trains, speeds)
    np.testing.assert_allclose(ours.peak_acceleration_m_per_s2[:, :, 0],
                               theirs.peak_acceleration_m_per_s2, rtol=1e-10)
    np.testing.assert_allclose(ours.peak_displacement_m[:, :, 0], theirs.peak_displacement_m,
                               rtol=1e-10)


def test_eurocode_mode_count_and_default_damping():
    # two 25 m spans of prestressed concrete: n0 = 5.1 Hz, cut-off max(30, 1.5 n0, n3) Hz
    deck = continuous_beam_modes([25.0, 25.0], 6.0e10, 18000.0)
    cutoff = max(30.0, 1.5 * deck.frequencies_hz[0], deck.frequencies_hz[2])
    assert np.all(deck.frequencies_hz <= cutoff)
    more = continuous_beam_modes([25.0, 25.0], 6.0e10, 18000.0, n_modes=deck.n_modes + 1)
    assert more.frequencies_hz[-1] > cutoff
    # Table 6.6, prestressed concrete, mean span 25 m >= 20 m: 1.0 %
    np.testing.assert_allclose(deck.damping_ratios, 0.01)
    shorter = continuous_beam.deck_damping_ratio('prestressed_concrete', [15.0, 19.0, 14.0])
    assert shorter == pytest.approx((1.0 + 0.07 * (20.0 - 16.0)) / 100.0)
    np.testing.assert_allclose(deck.sensor_positions_m, [12.5, 37.5])
    assert deck.source == 'closed form, continuous'


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='span_lengths_m'):
        continuous_beam_modes([20.0, -1.0], 6.0e10, 15000.0)
    with pytest.raises(ValueError, match='n_modes'):
        continuous_beam_modes([20.0], 6.0e10, 15000.0, n_modes=0)
    with pytest.raises(ValueError, match='bending_stiffness'):
        continuous_beam_modes([20.0], float('nan'), 15000.0)


def fe_passage(spans_m, ei_n_m2, m_kg_per_m, damping_ratio, n_modes, per_span, train, speed,
               times, sensors_m):
    """
    Return acceleration and displacement (times, R) of the FE's first modes under the train.

    The Hermite FE above, its first ``n_modes`` mass-normalised modes, each axle's load put
    into the nodes through the element's cubic Hermite shape functions, the modal equations
    q'' + 2 xi omega q' + omega^2 q = f integrated by solve_ivp (DOP853, rtol 1e-10); the
    sensors read through the same shape functions.
    """
    k, m, nodes, free = hermite_fe(spans_m, ei_n_m2, m_kg_per_m, per_span)
    omega2, vectors = scipy.linalg.eigh(k, m, subset_by_index=[0, n_modes - 1])
    omega = np.sqrt(omega2)
    modes = np.zeros((2 * nodes.size, n_modes))
    modes[free] = vectors

    def rows(x):
        e = np.clip(np.searchsorted(nodes, x, side='right') - 1, 0, nodes.size - 2)
        h = nodes[e + 1] - nodes[e]
        s = (x - nodes[e]) / h
        n = np.stack([1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3), 3 * s**2 - 2 * s**3,
                      h * (s**3 - s**2)], axis=1)
        on = (x >= 0.0) & (x <= nodes[-1])
        dofs = 2 * e[:, None] + np.arange(4)[None, :]
        return np.einsum('ak,akn->an', n * on[:, None], modes[dofs])

    def force(t):
        return rows(speed * t - train.axle_offsets_m).T @ train.axle_loads_n

    def rhs(t, y):
        q, q_dot = y[:n_modes], y[n_modes:]
        return np.concatenate([q_dot, force(t) - 2 * damping_ratio * omega * q_dot
                               - omega**2 * q])

    sol = solve_ivp(rhs, (0.0, times[-1]), np.zeros(2 * n_modes), method='DOP853', rtol=1e-10,
                    atol=1e-16, t_eval=times)
    q, q_dot = sol.y[:n_modes], sol.y[n_modes:]
    f = np.array([force(t) for t in times]).T
    q_ddot = f - 2 * (damping_ratio * omega)[:, None] * q_dot - (omega**2)[:, None] * q
    sensor_rows = rows(np.asarray(sensors_m, dtype=float))
    return (sensor_rows @ q_ddot).T, (sensor_rows @ q).T


@pytest.mark.slow
def test_passage_against_hermite_fe_with_the_same_modes():
    # 15 + 20 m, 3 modes, two bogies at 45 m/s: the FE's error falls as h^4 (20 -> 40
    # elements per span: about 16-fold); at 40 per span it is below 2e-5 of the peak
    # acceleration and 2e-7 of the peak displacement, at every sensor and at the certified
    # peak's time
    spans, ei, m, xi = [15.0, 20.0], 6.0e10, 15000.0, 0.02
    train = Train('two bogies', [0.0, 2.5, 18.0, 20.5], [1.7e5] * 4)
    speed = 45.0
    deck = continuous_beam_modes(spans, ei, m, n_modes=3, damping_ratio=xi)
    peaks = deck_solver.deck_batch_peaks(deck, [train], [speed])
    grid = np.linspace(0.0, (train.length_m + 35.0) / speed + 0.5, 1201)
    times = np.unique(np.concatenate([grid, peaks.time_of_peak_acceleration_s[0, 0]]))
    exact = deck_solver.deck_time_history(deck, train, speed, times)
    errors = []
    for per_span in (20, 40):
        acc, disp = fe_passage(spans, ei, m, xi, 3, per_span, train, speed, times,
                               deck.sensor_positions_m)
        scale = np.abs(acc).max()
        errors.append(np.abs(acc - exact.acceleration_m_per_s2).max() / scale)
        assert np.abs(disp - exact.displacement_m).max() < 2e-5 * np.abs(disp).max()
    assert errors[1] < 2e-5
    assert errors[0] / errors[1] > 8.0
    for r in range(2):
        at = np.flatnonzero(times == peaks.time_of_peak_acceleration_s[0, 0, r])[0]
        assert abs(acc[at, r]) == pytest.approx(peaks.peak_acceleration_m_per_s2[0, 0, r],
                                                rel=2e-5)
        assert np.abs(exact.acceleration_m_per_s2[:, r]).max() <= (
            peaks.peak_acceleration_m_per_s2[0, 0, r] * (1.0 + 1e-12))
    assert np.abs(disp - exact.displacement_m).max() < 2e-7 * np.abs(disp).max()


def test_example_deck_files_load_with_first_frequencies_in_en1991_range():
    from ved_bridge_sim.config_files import resolve_config_file
    from ved_bridge_sim.physics import eurocode
    for name, main_span in (('deck_two_span.yaml', 25.0), ('deck_three_span.yaml', 25.0)):
        spec = continuous_beam.load_deck_file(resolve_config_file(name))
        deck = spec.deck_modes()
        low, high = eurocode.first_frequency_limits_hz(main_span)
        assert low <= deck.frequencies_hz[0] <= high
        assert deck.frequencies_hz[-1] <= max(30.0, 1.5 * deck.frequencies_hz[0],
                                              deck.frequencies_hz[2])


@pytest.mark.parametrize('text, message', [
    ('spans_m: [20.0]\nbending_stiffness_n_m2: 4.0e10\n', 'mass_per_length_kg_per_m is required'),
    ('spans_m: [20.0, -3]\nbending_stiffness_n_m2: 4.0e10\nmass_per_length_kg_per_m: 1.0e4\n',
     'spans_m must be a positive number'),
    ('spans_m: [20.0]\nbending_stiffness_n_m2: 4.0e10\nmass_per_length_kg_per_m: 1.0e4\n'
     'modes: many\n', 'modes must be'),
    ('spans_m: [20.0]\nbending_stiffness_n_m2: 4.0e10\nmass_per_length_kg_per_m: 1.0e4\n'
     'sensors_m: [25.0]\n', 'sensors_m must be'),
    ('spans_m: [20.0]\nbending_stiffness_n_m2: 4.0e10\nmass_per_length_kg_per_m: 1.0e4\n'
     'deck_typ: steel_composite\n', "did you mean 'deck_type'"),
])
def test_bad_deck_files_are_refused(tmp_path, text, message):
    path = tmp_path / 'deck.yaml'
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        continuous_beam.load_deck_file(path)
