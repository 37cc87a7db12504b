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
Vehicle-bridge interaction against the exact moving-force solver and independent references.

The references: an independent assembly of the coupled matrices, the two-mass closed form and
its own convergence.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import eigh

from ved_bridge_sim.physics import interaction
from ved_bridge_sim.physics.bridge import PAPER_BRIDGE_2
from ved_bridge_sim.physics.interaction import (AxleVehicle, event_times_s, ICE3_COACH,
                                                interaction_passage, MOVING_FORCE)
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.trains import hslm_a, Train

KMH = 3.6


@pytest.mark.parametrize('bridge, train, speed_kmh, n_modes, dampers', [
    ('paper_bridge_1', 'A8', 286.5, 1, False),
    ('paper_bridge_2', 'A2', 219.2, 1, False),
    ('paper_bridge_1', 'A8', 286.5, 3, True),
])
def test_massless_vehicle_is_the_exact_moving_force_solution(
        bridge, train, speed_kmh, n_modes, dampers):
    # the massless vehicle leaves F = P: the integrated peaks equal the exact solver's (no time
    # step, Eq 5f) to 1e-6
    system = paper_scenario(bridge, with_dampers=dampers, n_modes=n_modes).modal_system()
    speed = speed_kmh / KMH
    exact = passage_peaks(system, hslm_a(train), speed)
    result = interaction_passage(system, hslm_a(train), speed, MOVING_FORCE, rtol=1e-10)
    assert result.peak_acceleration_m_per_s2 == pytest.approx(
        exact.peak_acceleration_m_per_s2, rel=1e-6)
    assert result.peak_displacement_m == pytest.approx(exact.peak_displacement_m, rel=1e-6)
    assert result.time_of_peak_acceleration_s == pytest.approx(
        exact.time_of_peak_acceleration_s, abs=1e-4)
    assert math.isnan(result.peak_body_acceleration_m_per_s2)
    # at the default rtol (1e-7) too: measured 1.4e-7, 8.6e-8, 7.3e-7
    default = interaction_passage(system, hslm_a(train), speed, MOVING_FORCE)
    assert default.peak_acceleration_m_per_s2 == pytest.approx(
        exact.peak_acceleration_m_per_s2, rel=1e-6)


def test_vehicle_frequencies_closed_form_and_scaling():
    # two-mass chain on a rigid track: generalised eigenproblem K x = w^2 M x
    v = ICE3_COACH
    k1, k2 = v.primary_stiffness_n_per_m, v.secondary_stiffness_n_per_m
    stiffness = np.array([[k1 + k2, -k2], [-k2, k2]])
    mass = np.diag([v.bogie_mass_kg, v.body_mass_kg])
    expected = np.sqrt(eigh(stiffness, mass, eigvals_only=True)) / (2 * math.pi)
    assert v.natural_frequencies_hz() == pytest.approx(tuple(expected), rel=1e-12)
    # the coach's body bounce near 0.8 Hz and bogie bounce near 6.3 Hz (from the cited data)
    assert 0.7 < expected[0] < 0.9 and 5.5 < expected[1] < 7.0
    scaled = v.scaled_to(190e3)
    assert scaled.total_mass_kg * interaction.GRAVITY_M_PER_S2 == pytest.approx(190e3)
    assert scaled.natural_frequencies_hz() == pytest.approx(v.natural_frequencies_hz())


def _reference_one_axle(bridge, vehicle, load_n, speed, t_end):
    """
    Solve one axle on one mode with the textbook coupled matrices, Radau at tight tolerances.

    M(t) y'' + C(t) y' + K(t) y = F(t), y = [q, z_b, z_c] (z_w = phi q).
    """
    m = bridge.modal_mass_kg
    k = bridge.modal_stiffness_n_per_m(1)
    c = bridge.modal_damping_n_s_per_m(1)
    v = vehicle.scaled_to(load_n)
    mw, mb, mc = v.wheel_mass_kg, v.bogie_mass_kg, v.body_mass_kg
    k1, c1 = v.primary_stiffness_n_per_m, v.primary_damping_n_s_per_m
    k2, c2 = v.secondary_stiffness_n_per_m, v.secondary_damping_n_s_per_m
    span = bridge.span_m
    wave = math.pi / span

    def matrices(t):
        on = 0.0 < speed * t < span
        phi = math.sin(wave * speed * t) if on else 0.0
        dphi = wave * math.cos(wave * speed * t) if on else 0.0
        ddphi = -wave**2 * phi
        big_m = np.diag([m + mw * phi**2, mb, mc])
        big_c = np.array([[c + c1 * phi**2 + 2 * mw * speed * phi * dphi, -c1 * phi, 0.0],
                          [-c1 * phi, c1 + c2, -c2],
                          [0.0, -c2, c2]])
        big_k = np.array([[k + k1 * phi**2 + c1 * speed * phi * dphi
                           + mw * speed**2 * phi * ddphi, -k1 * phi, 0.0],
                          [-k1 * phi - c1 * speed * dphi, k1 + k2, -k2],
                          [0.0, -k2, k2]])
        return big_m, big_c, big_k, np.array([phi * load_n, 0.0, 0.0])

    def rhs(t, y):
        big_m, big_c, big_k, f = matrices(t)
        acc = np.linalg.solve(big_m, f - big_c @ y[3:] - big_k @ y[:3])
        return np.concatenate([y[3:], acc])

    t_on = span / speed
    grid = []
    y = np.zeros(6)
    for start, stop in ((0.0, t_on), (t_on, t_end)):
        sol = solve_ivp(rhs, (start, stop), y, method='Radau', rtol=1e-11, atol=1e-14,
                        dense_output=True)
        ts = np.linspace(start, stop, 20001)
        ys = sol.sol(ts)
        accs = np.array([rhs(t, ys[:, i])[3:] for i, t in enumerate(ts)]).T
        grid.append((ts, ys, accs))
        y = sol.y[:, -1]
    deck_acc = np.concatenate([g[2][0] for g in grid])
    body_acc = np.concatenate([g[2][2] for g in grid])
    return np.abs(deck_acc).max(), np.abs(body_acc).max()


@pytest.mark.slow
def test_one_axle_against_an_independent_assembly_of_the_coupled_matrices():
    # a heavy, stiff-wheeled axle on bridge 2 (9.7 m) at 200 km/h: strong coupling
    bridge = PAPER_BRIDGE_2
    system = build_modal_system(bridge)
    speed = 200.0 / KMH
    load = 200e3
    tail = 0.5
    deck_ref, body_ref = _reference_one_axle(bridge, ICE3_COACH, load, speed,
                                             bridge.span_m / speed + tail)
    result = interaction_passage(system, Train('one', [0.0], [load]), speed, ICE3_COACH,
                                 rtol=1e-10, tail_s=tail)
    # the reference's peaks are sampled on a 20 001-point grid per segment: 1e-5 covers it
    assert result.peak_acceleration_m_per_s2 == pytest.approx(deck_ref, rel=1e-5)
    assert result.peak_body_acceleration_m_per_s2 == pytest.approx(body_ref, rel=1e-5)
    moving_force = passage_peaks(system, Train('one', [0.0], [load]), speed)
    assert result.peak_acceleration_m_per_s2 != pytest.approx(
        moving_force.peak_acceleration_m_per_s2, rel=1e-3)


@pytest.mark.slow
def test_convergence_in_rtol():
    # scipy's DOP853 (the reference backend): the peaks converge as rtol shrinks, the error
    # against rtol = 1e-11 falls with rtol (the compiled path: test_interaction_compiled.py)
    system = paper_scenario('paper_bridge_2', with_dampers=False).modal_system()
    train, speed = hslm_a('A2'), 219.2 / KMH
    peaks = {rtol: interaction_passage(system, train, speed, ICE3_COACH, rtol=rtol,
                                       backend='scipy')
             for rtol in (1e-5, 1e-7, 1e-9, 1e-11)}
    best = peaks[1e-11]
    errors = [abs(peaks[r].peak_acceleration_m_per_s2 / best.peak_acceleration_m_per_s2 - 1)
              for r in (1e-5, 1e-7, 1e-9)]
    assert errors[2] < 1e-7 and errors[1] < 1e-5
    assert errors[2] <= errors[1] <= errors[0] + 1e-12
    body = [abs(peaks[r].peak_body_acceleration_m_per_s2
                / best.peak_body_acceleration_m_per_s2 - 1) for r in (1e-7, 1e-9)]
    assert body[1] < 1e-6


def test_events_and_refusals():
    train = Train('two', [0.0, 2.5], [1e5, 1e5])
    # entries at 0 and 2.5 m, exits at 10 and 12.5 m, at 10 m/s
    assert event_times_s(train, 10.0, 10.0).tolist() == [0.0, 0.25, 1.0, 1.25]
    system = build_modal_system(PAPER_BRIDGE_2)
    with pytest.raises(ValueError, match='rtol must be in'):
        interaction_passage(system, train, 50.0, rtol=0.1)
    fractional = paper_scenario('paper_bridge_2')
    from dataclasses import replace
    with pytest.raises(ValueError, match='linearised'):
        interaction_passage(replace(fractional, model='fractional').solver_system(), train, 50.0)
    with pytest.raises(ValueError, match='both positive'):
        AxleVehicle('x', 1.0, 0.0, 5.0, 1e6, 0.0, 1e5, 0.0)
    with pytest.raises(ValueError, match=r'body_mass_kg must be finite and in \[0, 1e\+06\] kg'):
        AxleVehicle('x', 1.0, 5.0, 5e7, 1e6, 0.0, 1e5, 0.0)


def test_interaction_lowers_the_resonant_peak_of_bridge_1():
    # the sprung masses take energy out of the resonant deck: below the moving force, and
    # the car body (0.8 Hz) feels a fraction of the deck's 3.2 Hz acceleration
    system = paper_scenario('paper_bridge_1', with_dampers=False).modal_system()
    train, speed = hslm_a('A8'), 286.5 / KMH
    result = interaction_passage(system, train, speed)
    exact = passage_peaks(system, train, speed)
    assert result.peak_acceleration_m_per_s2 < 0.95 * exact.peak_acceleration_m_per_s2
    assert 0.0 < result.peak_body_acceleration_m_per_s2 < 0.3 * result.peak_acceleration_m_per_s2
