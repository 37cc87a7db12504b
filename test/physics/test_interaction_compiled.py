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
The compiled interaction integrator against scipy's DOP853 and the exact moving-load solver.

The references: solve_ivp's DOP853 on the same equations (interaction_passage's 'scipy'
backend, the reference path), the exact solver of :mod:`.solver` (no time step) for the
massless vehicle, and the compiled path's own convergence as rtol falls.
"""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics import interaction_kernels
from ved_bridge_sim.physics.bridge import Bridge
from ved_bridge_sim.physics.interaction import (AxleVehicle, compile_notice, ICE3_COACH,
                                                interaction_passage, MOVING_FORCE)
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.trains import hslm_a, Train

KMH = 3.6
PEAKS = ('peak_acceleration_m_per_s2', 'peak_displacement_m', 'peak_body_acceleration_m_per_s2')
# compiled against scipy at rtol 1e-9: the same method and steps, the sums in another order;
# measured up to 1e-12 relative on these cases, while rtol 1e-9 itself is within 1e-7 of the
# converged peak (test_convergence_of_the_compiled_path): 1e-6 is the integration tolerance
SAME_PEAKS_REL = 1e-6


def _random_case(seed):
    """Draw a random deck (1-3 modes), train (1-8 axles), speed and vehicle."""
    rng = np.random.default_rng(seed)
    span = rng.uniform(8.0, 40.0)
    bridge = Bridge(name=f'random{seed}', span_m=span,
                    bending_stiffness_n_m2=rng.uniform(2e9, 1e11),
                    mass_per_length_kg_per_m=rng.uniform(5e3, 3e4),
                    damping_ratio=rng.uniform(0.005, 0.03))
    system = build_modal_system(bridge, n_modes=int(rng.integers(1, 4)))
    n_axles = int(rng.integers(1, 9))
    offsets = np.concatenate([[0.0], np.cumsum(rng.uniform(2.0, 25.0, n_axles - 1))])
    train = Train(f'random{seed}', offsets.tolist(), rng.uniform(80e3, 220e3, n_axles).tolist())
    vehicle = AxleVehicle(f'random{seed}', wheel_mass_kg=rng.uniform(500.0, 3000.0),
                          bogie_mass_kg=rng.uniform(1000.0, 4000.0),
                          body_mass_kg=rng.uniform(5000.0, 20000.0),
                          primary_stiffness_n_per_m=rng.uniform(5e5, 5e6),
                          primary_damping_n_s_per_m=rng.uniform(5e3, 5e4),
                          secondary_stiffness_n_per_m=rng.uniform(1e5, 1e6),
                          secondary_damping_n_s_per_m=rng.uniform(5e3, 5e4))
    return system, train, rng.uniform(20.0, 100.0), vehicle


def _assert_same_passage(compiled, reference):
    for name in PEAKS:
        expected = getattr(reference, name)
        if math.isnan(expected):
            assert math.isnan(getattr(compiled, name))
        else:
            assert getattr(compiled, name) == pytest.approx(expected, rel=SAME_PEAKS_REL), name
    # the times of the peaks: the refined maxima of the same interpolant (1e-6 s)
    for name in ('time_of_peak_acceleration_s', 'time_of_peak_displacement_s'):
        assert getattr(compiled, name) == pytest.approx(getattr(reference, name), abs=1e-6)
    assert compiled.axle_of_peak_body_acceleration == reference.axle_of_peak_body_acceleration
    # the same output grid, the sampled response equal to the same tolerance
    np.testing.assert_array_equal(compiled.samples_time_s, reference.samples_time_s)
    for name in ('samples_displacement_m', 'samples_acceleration_m_per_s2'):
        ours, theirs = getattr(compiled, name), getattr(reference, name)
        assert np.max(np.abs(ours - theirs)) <= SAME_PEAKS_REL * np.max(np.abs(theirs))


def test_one_sprung_axle_equals_scipy_dop853():
    system = build_modal_system(paper_scenario('paper_bridge_2').bridge)
    train, speed = Train('one', [0.0], [170e3]), 200.0 / KMH
    reference = interaction_passage(system, train, speed, ICE3_COACH, rtol=1e-9,
                                    backend='scipy')
    compiled = interaction_passage(system, train, speed, ICE3_COACH, rtol=1e-9, backend='numba')
    _assert_same_passage(compiled, reference)
    # the same algorithm step for step (DOP853's step control written out): the same steps
    assert compiled.steps == reference.steps


@pytest.mark.slow
@pytest.mark.parametrize('seed', range(8))
def test_random_cases_equal_scipy_dop853(seed):
    system, train, speed, vehicle = _random_case(seed)
    if seed % 4 == 3:
        vehicle = MOVING_FORCE
    reference = interaction_passage(system, train, speed, vehicle, rtol=1e-9, backend='scipy')
    compiled = interaction_passage(system, train, speed, vehicle, rtol=1e-9, backend='numba')
    _assert_same_passage(compiled, reference)


def test_axles_side_by_side_equal_scipy_dop853():
    # axles at the same offset (trains are non-decreasing) enter and leave together: one event,
    # two vehicles; the kernel leaves out the axles not yet entered
    system, _, speed, vehicle = _random_case(11)
    train = Train('pairs', [0.0, 0.0, 3.0, 3.0, 11.0], [150e3, 210e3, 90e3, 180e3, 120e3])
    reference = interaction_passage(system, train, speed, vehicle, rtol=1e-9, backend='scipy')
    compiled = interaction_passage(system, train, speed, vehicle, rtol=1e-9, backend='numba')
    _assert_same_passage(compiled, reference)


@pytest.mark.slow
def test_paper_trains_with_dampers_and_three_modes_equal_scipy_dop853():
    # a full HSLM train (38 axles), the VEDs' coupled damping matrix, 3 modes
    system = paper_scenario('paper_bridge_1', with_dampers=True, n_modes=3).modal_system()
    train, speed = hslm_a('A8'), 286.5 / KMH
    reference = interaction_passage(system, train, speed, ICE3_COACH, rtol=1e-9,
                                    backend='scipy')
    compiled = interaction_passage(system, train, speed, ICE3_COACH, rtol=1e-9)
    _assert_same_passage(compiled, reference)


@pytest.mark.parametrize('seed', range(4))
def test_massless_vehicle_is_the_exact_moving_force_solution(seed):
    # the massless vehicle leaves F = P: the compiled peaks equal the exact solver's (no time
    # step, Eq 5f) to the integration tolerance (rtol 1e-10: 1e-6 relative)
    system, train, speed, _ = _random_case(100 + seed)
    exact = passage_peaks(system, train, speed)
    result = interaction_passage(system, train, speed, MOVING_FORCE, rtol=1e-10)
    assert result.peak_acceleration_m_per_s2 == pytest.approx(
        exact.peak_acceleration_m_per_s2, rel=1e-6)
    assert result.peak_displacement_m == pytest.approx(exact.peak_displacement_m, rel=1e-6)
    assert math.isnan(result.peak_body_acceleration_m_per_s2)


@pytest.mark.slow
def test_convergence_of_the_compiled_path():
    # the compiled peaks converge as rtol falls: the error against rtol = 1e-12 shrinks
    system = paper_scenario('paper_bridge_2', with_dampers=False).modal_system()
    train, speed = hslm_a('A2'), 219.2 / KMH
    peaks = {rtol: interaction_passage(system, train, speed, ICE3_COACH, rtol=rtol)
             for rtol in (1e-5, 1e-7, 1e-9, 1e-12)}
    best = peaks[1e-12]
    for name in ('peak_acceleration_m_per_s2', 'peak_body_acceleration_m_per_s2'):
        errors = [abs(getattr(peaks[r], name) / getattr(best, name) - 1)
                  for r in (1e-5, 1e-7, 1e-9)]
        assert errors[2] < 1e-7 and errors[1] < 1e-5, (name, errors)
        assert errors[2] <= errors[1] <= errors[0] + 1e-12, (name, errors)


def test_backend_is_checked():
    system = build_modal_system(paper_scenario('paper_bridge_2').bridge)
    with pytest.raises(ValueError, match='backend must be one of'):
        interaction_passage(system, Train('one', [0.0], [1e5]), 50.0, backend='fortran')


def test_compile_notice_only_while_the_compiled_integrator_is_to_come():
    # after a compiled passage this process holds both kernels: nothing left to announce
    interaction_passage(build_modal_system(paper_scenario('paper_bridge_2').bridge),
                        Train('one', [0.0], [1e5]), 50.0, backend='numba')
    assert interaction_kernels.ready()
    assert compile_notice() is None and compile_notice('numba') is None
    assert compile_notice('scipy') is None
