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
Differential test of the lobe method on randomised decks and irregular trains.

Batches of at least LOBE_MIN_CASES cases go through ``solver.batch_peaks`` (the lobe method)
and are held to the sampling method on the same batch and to a dense evaluation of an
independent closed form of the response (the first-mode Duhamel solution of each axle,
superposed), on a grid of every case refined around its maxima.
"""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics import extrema, kernels, solver
from ved_bridge_sim.physics.bridge import Bridge
from ved_bridge_sim.physics.modal import build_modal_system, ModalSystem
from ved_bridge_sim.physics.trains import Train
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S

pytestmark = pytest.mark.slow

DAMPING_RATIOS = (0.005, 0.20)
FREQUENCIES_HZ = (1.5, 30.0)
SPANS_M = (5.0, 50.0)
SPEEDS_KMH = (60.0, 420.0)


@pytest.fixture(autouse=True)
def numpy_reference(monkeypatch):
    """
    Hold these tests to the numpy reference (lobes, sampling).

    physics/test_kernels*.py hold the compiled path to it.
    """
    monkeypatch.setattr(kernels, 'DEFAULT_BACKEND', 'numpy')


def random_deck(rng: np.random.Generator) -> ModalSystem:
    """Draw a bare first-mode deck: damping 0.5-20 %, first frequency 1.5-30 Hz, span 5-50 m."""
    span_m = rng.uniform(*SPANS_M)
    frequency_hz = math.exp(rng.uniform(*np.log(FREQUENCIES_HZ)))
    omega = 2.0 * math.pi * frequency_hz
    mass_kg_per_m = rng.uniform(5e3, 4e4)
    # omega_1 = (pi / L)^2 sqrt(EI / m)
    stiffness = mass_kg_per_m * (omega * span_m**2 / math.pi**2) ** 2
    bridge = Bridge('random', span_m, stiffness, mass_kg_per_m,
                    float(rng.uniform(*DAMPING_RATIOS)), first_circular_frequency_rad_per_s=omega)
    return build_modal_system(bridge)


def random_train(rng: np.random.Generator, max_axles: int = 30) -> Train:
    """Irregular train: 1..max_axles axles, spacings 0-25 m (some coincident), 20-250 kN."""
    n_axles = int(rng.integers(1, max_axles + 1))
    spacings = rng.uniform(0.0, 25.0, n_axles - 1) * (rng.random(n_axles - 1) > 0.05)
    offsets = np.concatenate([[0.0], np.cumsum(spacings)])
    return Train('irregular', offsets, rng.uniform(20e3, 250e3, n_axles))


def random_speeds_m_per_s(rng: np.random.Generator, n_speeds: int) -> np.ndarray:
    return rng.uniform(*SPEEDS_KMH, n_speeds) / KMH_PER_M_PER_S


def closed_form(system: ModalSystem, train: Train, speed_m_per_s: float,
                times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Mid-span displacement and acceleration, superposed over axles, Duhamel in closed form.

    Each axle P loads the first mode with F sin(Omega tau) for 0 < tau < L / v (F = P / M,
    M = m L / 2, Omega = pi v / L): q'' + 2 xi omega q' + omega^2 q = F sin(Omega tau), at rest
    at entry, then free vibration from its state at exit; mid-span w = q sin(pi / 2).
    """
    bridge = system.bridge
    omega = bridge.circular_frequency_rad_per_s(1)
    xi = bridge.damping_ratio
    a, omega_d = xi * omega, omega * math.sqrt(1.0 - xi * xi)
    big = math.pi * speed_m_per_s / bridge.span_m
    on_span = bridge.span_m / speed_m_per_s
    denominator = (omega**2 - big**2) ** 2 + (2.0 * xi * omega * big) ** 2
    w = np.zeros(times_s.size)
    acc = np.zeros(times_s.size)
    for offset, load in zip(train.axle_offsets_m, train.axle_loads_n):
        force = load / bridge.modal_mass_kg
        sin_part = force * (omega**2 - big**2) / denominator
        cos_part = -2.0 * xi * omega * big * force / denominator
        c1 = -cos_part
        c2 = (a * c1 - sin_part * big) / omega_d

        def forced(tau):
            decay = np.exp(-a * tau)
            cos_d, sin_d = np.cos(omega_d * tau), np.sin(omega_d * tau)
            q = (sin_part * np.sin(big * tau) + cos_part * np.cos(big * tau)
                 + decay * (c1 * cos_d + c2 * sin_d))
            dq = (sin_part * big * np.cos(big * tau) - cos_part * big * np.sin(big * tau)
                  + decay * ((omega_d * c2 - a * c1) * cos_d - (a * c2 + omega_d * c1) * sin_d))
            return q, dq, force * np.sin(big * tau) - 2.0 * a * dq - omega**2 * q

        tau = times_s - offset / speed_m_per_s
        inside = (tau > 0.0) & (tau <= on_span)
        q, dq, ddq = forced(tau[inside])
        w[inside] += q
        acc[inside] += ddq
        after = tau > on_span
        if np.any(after):
            q_exit, v_exit, _ = forced(np.array([on_span]))
            s = tau[after] - on_span
            decay = np.exp(-a * s)
            cos_d, sin_d = np.cos(omega_d * s), np.sin(omega_d * s)
            q = decay * (q_exit * cos_d + (v_exit + a * q_exit) / omega_d * sin_d)
            dq = decay * (v_exit * cos_d - (a * v_exit + omega**2 * q_exit) / omega_d * sin_d)
            w[after] += q
            acc[after] += -2.0 * a * dq - omega**2 * q
    return w, acc


def dense_peaks(system: ModalSystem, train: Train, speed_m_per_s: float,
                points_per_period: int = 16) -> tuple[float, float]:
    """
    Return max |w| and max |w''| of the closed form on a grid, refined around its maxima.

    The grid has points_per_period points per period of the faster of the deck and the
    forcing; every grid maximum within 5 % of the largest is refined by three nested grids
    of 33 points each, +-1 grid step, then +-1/16 of that, and so on.
    """
    omega = system.bridge.circular_frequency_rad_per_s(1)
    big = math.pi * speed_m_per_s / system.bridge.span_m
    step = 2.0 * math.pi / max(omega, big) / points_per_period
    end = solver.passage_duration_s(system, train, speed_m_per_s)
    grid = np.arange(0.0, end + step, step)
    peaks = []
    for which, values in enumerate(closed_form(system, train, speed_m_per_s, grid)):
        size = np.abs(values)
        local = np.flatnonzero((size >= np.roll(size, 1)) & (size >= np.roll(size, -1))
                               & (size >= 0.95 * size.max()))
        centres, width, best = grid[local], step, size.max()
        for _ in range(3):
            t = np.clip(centres[:, None] + width * np.linspace(-1.0, 1.0, 33)[None, :], 0.0, end)
            fine = np.abs(closed_form(system, train, speed_m_per_s, t.ravel())[which]).reshape(
                t.shape)
            best = max(best, fine.max())
            centres = t[np.arange(t.shape[0]), np.argmax(fine, axis=1)]
            width /= 16.0
        peaks.append(best)
    return peaks[0], peaks[1]


def sampled_batch(system, trains, speeds, monkeypatch):
    left_open = []
    prove = extrema._prove_intervals
    with monkeypatch.context() as patch:
        patch.setattr(extrema, 'LOBE_MIN_CASES', 10**12)
        patch.setattr(extrema, '_prove_intervals',
                      lambda *a: left_open.append(prove(*a)) or left_open[-1])
        peaks = solver.batch_peaks(system, trains, speeds)
    assert sum(left_open) == 0                   # the sampling method proved every interval
    return peaks


def lobe_batch(system, trains, speeds, monkeypatch):
    calls = []
    lobes = extrema._lobe_extrema
    with monkeypatch.context() as patch:
        patch.setattr(extrema, '_lobe_extrema', lambda *a: calls.append(1) or lobes(*a))
        peaks = solver.batch_peaks(system, trains, speeds)
    assert len(calls) == 2                  # acceleration and displacement, by the lobe method
    return peaks


DECKS_PER_SEED = 50        # x 2 trains x 50 speeds: 5000 cases a seed, 20000 in all
DENSE_EVERY = 8            # every 8th case also against the dense closed form (2500 cases)


@pytest.mark.parametrize('seed', [1, 2, 3, 4])
def test_lobe_method_on_random_decks_and_trains(seed, monkeypatch):
    # with these seeds the certificate before the proofs were rigorous had 2 cases low by
    # more than 1e-9
    # (seed 2 deck 14: 0.21 % low; seed 4 deck 1: 7.5e-7 low)
    rng = np.random.default_rng(seed)
    worst = 0.0
    dense_cases = 0
    for deck in range(DECKS_PER_SEED):
        system = random_deck(rng)
        trains = [random_train(rng), random_train(rng)]
        speeds = random_speeds_m_per_s(rng, 50)
        lobes = lobe_batch(system, trains, speeds, monkeypatch)
        sampled = sampled_batch(system, trains, speeds, monkeypatch)
        for name in ('peak_displacement_m', 'peak_acceleration_m_per_s2'):
            lobe, sample = getattr(lobes, name), getattr(sampled, name)
            worst = max(worst, float(np.max(np.abs(lobe - sample) / sample)))
            np.testing.assert_allclose(lobe, sample, rtol=1e-9, err_msg=f'{name}, deck {deck}')
        for i, train in enumerate(trains):
            for j in range((deck + i) % DENSE_EVERY, speeds.size, DENSE_EVERY):
                dense_cases += 1
                w_dense, a_dense = dense_peaks(system, train, speeds[j])
                # the lobe peak is a value the response takes (at its reported time) ...
                for time, peak, which in (
                        (lobes.time_of_peak_displacement_s, lobes.peak_displacement_m, 0),
                        (lobes.time_of_peak_acceleration_s, lobes.peak_acceleration_m_per_s2,
                         1)):
                    at = closed_form(system, train, speeds[j], np.array([time[i, j]]))[which]
                    assert abs(at[0]) == pytest.approx(peak[i, j], rel=1e-9)
                # ... and no dense value of the independent closed form is above it
                assert lobes.peak_displacement_m[i, j] >= w_dense * (1.0 - 1e-10)
                assert lobes.peak_acceleration_m_per_s2[i, j] >= a_dense * (1.0 - 1e-10)
                assert lobes.peak_displacement_m[i, j] <= w_dense * (1.0 + 1e-7)
    assert dense_cases >= 600
    assert worst < 1e-11
