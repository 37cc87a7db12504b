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
An independent emulator of measured passages: a simply supported beam under moving axle loads.

Written apart from the project's solver and emulator (``ved_bridge_sim.physics.solver``,
``ved_bridge_sim.twin.emulator``) so that the twin can be checked against something it does
not share code with: only the trains' axle tables (``physics.trains``, data) and the deck's
span and mass are taken from the package.

Model. Modal superposition with the shapes sin(k pi x / L); each mode k a damped oscillator
of modal mass M = m L / 2, frequency n_k and damping ratio xi_k (given directly, not from
dampers), driven by every axle j on the span with the force P_j sin(k pi v (t - t_j) / L),
t_j its entry. The response of each (mode, axle) is the closed form of a damped oscillator
to a switched sinusoid (the steady-state part plus the free part that meets zero initial
conditions at the entry), then the free vibration from its state at the exit: exact, no
time stepping (the analytic Duhamel integral; ``test/twin/test_independent_beam.py`` checks it
against ``scipy.integrate.solve_ivp``). The mid-span acceleration is
sum_k sin(k pi / 2) q_k''(t), positive downwards (the library's sign), plus white Gaussian
noise; the wheel detectors give t_j + chainage / v exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from ved_bridge_sim.physics.trains import Train

DETECTOR_CHAINAGES_M = (-150.0, -50.0)     # the twin's DEFAULT_DETECTORS D1, D2
PRE_ROLL_S = 1.0


@dataclass(frozen=True)
class Mode:
    """One bending mode: its number k, frequency [Hz] and damping ratio [-]."""

    number: int
    frequency_hz: float
    damping_ratio: float


@dataclass(frozen=True)
class Beam:
    """A simply supported deck as modes: span [m], mass per length [kg/m], the modes."""

    span_m: float
    mass_per_length_kg_per_m: float
    modes: tuple[Mode, ...]

    @property
    def modal_mass_kg(self) -> float:
        """Modal mass m L / 2 [kg] (every mode of a uniform simply supported beam)."""
        return 0.5 * self.mass_per_length_kg_per_m * self.span_m


def beam(span_m: float, mass_per_length_kg_per_m: float, first_frequency_hz: float,
         first_damping_ratio: float, higher: Sequence[tuple[int, float, float]] = ()) -> Beam:
    """
    Return a beam with mode 1 at (n0 [Hz], xi [-]) and ``higher`` modes (k, n_k / n0, xi_k).

    E.g. ``higher=((2, 4.0, 0.02), (3, 9.0, 0.02))``: modes 2 and 3 at 4 and 9 n0, 2 %.

    """
    modes = [Mode(1, first_frequency_hz, first_damping_ratio)]
    modes += [Mode(int(k), ratio * first_frequency_hz, xi) for k, ratio, xi in higher]
    return Beam(span_m, mass_per_length_kg_per_m, tuple(modes))


def _mode_acceleration(mode: Mode, beam_: Beam, loads_n: NDArray, entries_s: NDArray,
                       speed_m_per_s: float, t: NDArray) -> NDArray:
    """q_k''(t) of one mode [m/s^2], summed over the axles (closed form)."""
    omega = 2.0 * math.pi * mode.frequency_hz
    xi = mode.damping_ratio
    omega_d = omega * math.sqrt(1.0 - xi * xi)
    big_omega = mode.number * math.pi * speed_m_per_s / beam_.span_m
    crossing = beam_.span_m / speed_m_per_s
    mass = beam_.modal_mass_kg
    h = 1.0 / (mass * (omega ** 2 - big_omega ** 2 + 2j * xi * omega * big_omega))
    out = np.zeros_like(t)
    for load, entry in zip(loads_n, entries_s):
        tau = t - entry
        on = (tau >= 0.0) & (tau <= crossing)
        after = tau > crossing
        # on the span: particular (steady-state) + homogeneous with q(0) = q'(0) = 0
        qp0, vp0 = load * h.imag, load * big_omega * h.real
        a = -qp0
        b = (-vp0 + xi * omega * a) / omega_d

        def state(s: NDArray) -> tuple[NDArray, NDArray]:
            decay = np.exp(-xi * omega * s)
            cos, sin = np.cos(omega_d * s), np.sin(omega_d * s)
            q = (load * (h.real * np.sin(big_omega * s) + h.imag * np.cos(big_omega * s))
                 + decay * (a * cos + b * sin))
            v = (load * big_omega * (h.real * np.cos(big_omega * s)
                                     - h.imag * np.sin(big_omega * s))
                 + decay * ((-xi * omega * a + omega_d * b) * cos
                            + (-xi * omega * b - omega_d * a) * sin))
            return q, v

        if np.any(on):
            s = tau[on]
            q, v = state(s)
            force = load * np.sin(big_omega * s)
            out[on] += force / mass - 2.0 * xi * omega * v - omega ** 2 * q
        if np.any(after):
            q_exit, v_exit = state(np.array([crossing]))
            amp_a = q_exit[0]
            amp_b = (v_exit[0] + xi * omega * amp_a) / omega_d
            s = tau[after] - crossing
            decay = np.exp(-xi * omega * s)
            cos, sin = np.cos(omega_d * s), np.sin(omega_d * s)
            q = decay * (amp_a * cos + amp_b * sin)
            v = decay * ((-xi * omega * amp_a + omega_d * amp_b) * cos
                         + (-xi * omega * amp_b - omega_d * amp_a) * sin)
            out[after] += -2.0 * xi * omega * v - omega ** 2 * q
    return out


def midspan_acceleration(beam_: Beam, train: Train, speed_m_per_s: float,
                         time_s: NDArray, entry_time_s: float = 0.0) -> NDArray:
    """
    Exact mid-span acceleration [m/s^2, positive downwards] at ``time_s`` [s].

    ``entry_time_s``: the first axle reaches the span's entrance (x = 0) [s].

    """
    t = np.asarray(time_s, dtype=float)
    entries = entry_time_s + np.asarray(train.axle_offsets_m, float) / speed_m_per_s
    loads = np.asarray(train.axle_loads_n, float)
    total = np.zeros_like(t)
    for mode in beam_.modes:
        shape = math.sin(mode.number * math.pi / 2.0)
        if abs(shape) < 1e-12:
            continue                  # an even mode has a node at mid-span
        total += shape * _mode_acceleration(mode, beam_, loads, entries, speed_m_per_s, t)
    return total


@dataclass(frozen=True, eq=False)
class MeasuredPassage:
    """One emulated passage: stamps [s], acceleration [m/s^2, down], pulses per detector [s]."""

    time_s: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    pulses_s: tuple[NDArray[np.float64], ...]
    first_frequency_hz: float
    total_damping_ratio: float
    # no displacement sensor (the fields the measured CSV writer reads)
    displacement_time_s: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    displacement_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))


def measured_passage(beam_: Beam, train: Train, speed_m_per_s: float, sample_rate_hz: float,
                     noise_rms_m_per_s2: float, rng: np.random.Generator,
                     entry_time_s: float = 10.0, tail_s: float | None = None,
                     chainages_m: Sequence[float] = DETECTOR_CHAINAGES_M) -> MeasuredPassage:
    """
    Return a passage as the DAQ records it.

    Samples from 1 s before the first pulse to ``tail_s`` (default 8 first-mode decay time
    constants) after the last axle leaves, white noise.
    """
    first = beam_.modes[0]
    tail = (8.0 / (first.damping_ratio * 2.0 * math.pi * first.frequency_hz)
            if tail_s is None else tail_s)
    start = entry_time_s + min(chainages_m) / speed_m_per_s - PRE_ROLL_S
    end = entry_time_s + (float(train.axle_offsets_m[-1]) + beam_.span_m) / speed_m_per_s + tail
    step = 1.0 / sample_rate_hz
    t = start + step * np.arange(int((end - start) / step) + 1)
    acceleration = midspan_acceleration(beam_, train, speed_m_per_s, t, entry_time_s)
    if noise_rms_m_per_s2 > 0.0:
        acceleration = acceleration + rng.normal(0.0, noise_rms_m_per_s2, t.size)
    offsets = np.asarray(train.axle_offsets_m, float)
    pulses = tuple(entry_time_s + (offsets + c) / speed_m_per_s for c in chainages_m)
    return MeasuredPassage(t, acceleration, pulses, first.frequency_hz, first.damping_ratio)
