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

"""Fractional VED model (Eq 4, 6 without Eq 8) against exact references."""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics import fractional as fr
from ved_bridge_sim.physics import fractional_reference as fr_ref
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import unit_response
from ved_bridge_sim.physics.streaming import make_streaming_engine
from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S


@pytest.fixture(scope='module')
def bridge_1():
    return fr.fractional_system(paper_scenario('paper_bridge_1', convention='consistent'))


@pytest.fixture(scope='module')
def bridge_2():
    return fr.fractional_system(paper_scenario('paper_bridge_2', convention='consistent'))


def test_kernel_fit_is_passive_and_accurate():
    kernel = fr.fit_kernel(0.6, 1.0 / 60.0, 200.0)
    assert np.all(kernel.weights > 0.0) and kernel.spring >= 0.0 and kernel.dashpot >= 0.0
    omega = np.logspace(math.log10(1.0 / 60.0), math.log10(200.0), 500)
    exact = (1j * omega) ** 0.6                                      # Eq 2: L{D^a x} = s^a X
    assert np.max(np.abs(kernel.operator(1j * omega) / exact - 1.0)) < 1e-5


@pytest.mark.parametrize('omega_rad_per_s', [5.0, 19.0, 21.0, 60.0])
def test_steady_state_amplitude_and_phase(bridge_1, omega_rad_per_s):
    # exact: w = Phi(L/2) Z(i w)^-1 f, Z = -w^2 M + i w C + K + F_c (i w)^alpha
    exact = fr_ref.steady_state_amplitude(bridge_1, omega_rad_per_s, [1.0])
    z = (-omega_rad_per_s ** 2 * bridge_1.mass_kg[0]
         + 1j * omega_rad_per_s * bridge_1.damping_n_s_per_m[0, 0]
         + bridge_1.stiffness_n_per_m[0, 0]
         + bridge_1.fractional_n_per_m[0, 0] * (1j * omega_rad_per_s) ** 0.6)
    assert exact == pytest.approx(1.0 / z, rel=1e-12)
    # the time-domain solver's forced term at exp(i w t): the exact solver's residue for a
    # load sin(w t) switched on at t = 0 (speed chosen so that pi v / L = w)
    speed = omega_rad_per_s * bridge_1.bridge.span_m / math.pi
    unit = unit_response(bridge_1, [speed])
    forced = np.argmin(np.abs(unit.exponents[0] - 1j * omega_rad_per_s))
    # Re(a e^{iwt} + b e^{-iwt}) = Im(H e^{iwt}) -> a = H / (2 i) (b its conjugate)
    residue = 2j * unit.entry[0, forced]
    assert abs(residue) == pytest.approx(abs(exact), rel=1e-4)
    assert np.angle(residue) == pytest.approx(np.angle(exact), abs=1e-4)
    # and in time, long after the switch-on, the response is |H| sin(w t + arg H)
    tau = np.linspace(60.0, 60.0 + 2 * math.pi / omega_rad_per_s, 50)
    series = (unit.entry[0][None, :] * np.exp(unit.exponents[0][None, :] * tau[:, None])
              ).sum(axis=1).real
    steady = abs(exact) * np.sin(omega_rad_per_s * tau + np.angle(exact))
    assert np.max(np.abs(series - steady)) < 2e-3 * abs(exact)


@pytest.mark.parametrize('speed_kmh', [286.5, 300.0])
@pytest.mark.slow
def test_moving_train_against_fft_reference(bridge_1, speed_kmh):
    train = hslm_a('HSLM-A8')
    speed = speed_kmh / KMH_PER_M_PER_S
    peaks = fr.fractional_batch_peaks(bridge_1, [train], [speed]).case((0, 0))
    reference = fr_ref.fft_reference(bridge_1, train, speed, pad_factor=8.0)
    acc, disp = reference.peaks()
    assert peaks.peak_acceleration_m_per_s2 == pytest.approx(acc, rel=1e-4)   # target 0.1 %
    assert peaks.peak_displacement_m == pytest.approx(disp, rel=1e-4)
    history = fr.fractional_time_history(bridge_1, train, speed, reference.time_s[::50])
    scale = np.abs(reference.displacement_m).max()
    assert np.max(np.abs(history.displacement_m - reference.displacement_m[::50])) < 1e-4 * scale


@pytest.mark.slow
def test_short_span_bridge_against_fft_reference(bridge_2):
    train = hslm_a('HSLM-A2')
    speed = 220.0 / KMH_PER_M_PER_S
    peaks = fr.fractional_batch_peaks(bridge_2, [train], [speed]).case((0, 0))
    reference = fr_ref.fft_reference(bridge_2, train, speed, pad_factor=4.0)
    acc, disp = reference.peaks()
    assert peaks.peak_acceleration_m_per_s2 == pytest.approx(acc, rel=1e-4)
    assert peaks.peak_displacement_m == pytest.approx(disp, rel=1e-4)


def test_full_memory_grunwald_letnikov_check(bridge_1):
    train = Train('four axles', [0.0, 3.0, 25.0, 28.0], [190e3] * 4)
    speed = 80.0
    gl = fr_ref.grunwald_letnikov_history(bridge_1, train, speed, step_s=5e-4, duration_s=1.5)
    exact = fr.fractional_time_history(bridge_1, train, speed, gl.time_s)
    scale_d = np.abs(exact.displacement_m).max()
    scale_a = np.abs(exact.acceleration_m_per_s2).max()
    assert np.max(np.abs(gl.displacement_m - exact.displacement_m)) < 1e-3 * scale_d
    assert np.max(np.abs(gl.acceleration_m_per_s2 - exact.acceleration_m_per_s2)) < 3e-3 * scale_a


def test_streaming_engine_matches_offline_solver():
    scenario = paper_scenario('paper_bridge_1', convention='consistent')
    from dataclasses import replace
    scenario = replace(scenario, model='fractional')
    engine = make_streaming_engine(scenario)
    assert isinstance(engine.system, fr.FractionalModalSystem)
    train = hslm_a('HSLM-A8')
    speed = 286.5 / KMH_PER_M_PER_S
    for offset, load in zip(train.axle_offsets_m, train.axle_loads_n):
        engine.add_axle(offset / speed, load, speed)
    times = np.arange(0.0, 6.0, 0.01)
    live = np.array([engine.evaluate(t) for t in times])
    offline = fr.fractional_time_history(fr.fractional_system(scenario), train, speed, times)
    assert np.max(np.abs(live[:, 0] - offline.displacement_m)) < 1e-12
    assert np.max(np.abs(live[:, 2] - offline.acceleration_m_per_s2)) < 1e-9


def test_deck_without_dampers_falls_back_to_the_exact_modal_model():
    from dataclasses import replace
    bare = replace(paper_scenario('paper_bridge_1', with_dampers=False), model='fractional')
    engine = make_streaming_engine(bare)
    engine.add_axle(0.0, 190e3, 80.0)
    assert engine.evaluate(0.2)[0] > 0.0
    peaks = fr.fractional_envelope(bare, [hslm_a('HSLM-A8')], [286.5])
    assert peaks.peak_acceleration_m_per_s2[0, 0] == pytest.approx(7.54, rel=0.01)  # paper 7.50


@pytest.mark.slow
def test_three_modes_against_fft_reference():
    system = fr.fractional_system(paper_scenario('paper_bridge_1', convention='consistent',
                                                 n_modes=3))
    assert system.n_modes == 3 and system.fractional_n_per_m.shape == (3, 3)
    train = hslm_a('HSLM-A8')
    speed = 286.5 / KMH_PER_M_PER_S
    peaks = fr.fractional_batch_peaks(system, [train], [speed]).case((0, 0))
    reference = fr_ref.fft_reference(system, train, speed, step_s=1e-3, pad_factor=4.0)
    acc, disp = reference.peaks()
    assert peaks.peak_acceleration_m_per_s2 == pytest.approx(acc, rel=1e-4)
    assert peaks.peak_displacement_m == pytest.approx(disp, rel=1e-4)


def test_first_mode_frequency_and_damping_with_the_storage_part(bridge_1):
    # M w^2 = K + F_c w^alpha cos(alpha pi / 2): the stiffness Eq 8 drops
    omega = bridge_1.first_circular_frequency_rad_per_s
    m, k, f = bridge_1.mass_kg[0], bridge_1.stiffness_n_per_m[0, 0], \
        bridge_1.fractional_n_per_m[0, 0]
    assert m * omega ** 2 == pytest.approx(k + f * omega ** 0.6 * math.cos(0.3 * math.pi),
                                           rel=1e-12)
    assert bridge_1.first_frequency_hz == pytest.approx(3.334, abs=1e-3)   # 3.183 Hz bare
    # xi = xi_b + F_c w^(alpha - 1) sin(alpha pi / 2) / (2 M w)
    xi = 0.01 * 20.0 / omega + f * omega ** -0.4 * math.sin(0.3 * math.pi) / (2 * m * omega)
    assert bridge_1.total_damping_ratio == pytest.approx(xi, rel=1e-12)
    assert bridge_1.added_damping_ratio == pytest.approx(xi - 0.01 * 20.0 / omega, rel=1e-12)
