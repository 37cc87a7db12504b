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
Sensor emulator: measured-like data of passages from a ground-truth scenario.

The truth is a scenario whose dampers differ from the twin's (:func:`changed_scenario`: a lost
shear area, and/or the storage modulus of Eq 3 at another temperature with coefficients the
caller gives, e.g. ``physics.dampers.EXAMPLE_EQ3_NOT_PUBLISHED``; there is no default law), or
a deck whose tuned mass damper has detuned (:func:`detuned_scenario`: its frequency ratio and
damping ratio scaled; :func:`emulate_tmd_campaign`), or a deck given by its modes (a
continuous beam, an FE export) whose first mode's frequency and damping drift
(:func:`emulate_deck_campaign`, solved exactly by
:func:`.deck_identification.deck_sensor_response`).
The response is the exact solver's (:func:`ved_bridge_sim.physics.solver.time_history`) at
the true sampling instants; the emulator only adds what a DAQ and its detectors add:
accelerometer noise (white, Gaussian), sampling jitter (the samples are taken at jittered
instants and stamped at the nominal ones), a clock offset of the accelerometer against the
detector clock, dropouts (bursts of lost samples), wheel-detector timing jitter, missed pulses
and contact bounce. Everything random comes from one ``numpy.random.Generator``: a seed gives
the same data.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .deck_identification import deck_sensor_response, deck_with_first_mode, default_sensor_m
from .detectors import Detector
from .measured_csv import write_measured_csv

from ..physics.dampers import Eq3Coefficients
from ..physics.deck_modes import DeckModes
from ..physics.modal import ModalModel
from ..physics.scenario import Scenario
from ..physics.solver import time_history
from ..physics.trains import Train

DEFAULT_DETECTORS = (Detector('D1', -150.0), Detector('D2', -50.0))
PRE_ROLL_S = 1.0


@dataclass(frozen=True)
class SensorModel:
    """
    What the measurement chain adds.

    Parameters
    ----------
    sample_rate_hz : float
        Nominal DAQ rate [Hz].
    noise_rms_m_per_s2 : float
        Accelerometer noise, white [m/s^2 RMS].
    sample_jitter_s : float
        RMS of the true sampling instant about its nominal stamp [s].
    clock_offset_s : float
        Accelerometer stamps minus detector-clock time [s].
    dropout_fraction : float
        Fraction of samples lost, in bursts of ``dropout_burst_samples`` [-].
    detector_jitter_s : float
        RMS timing error of a detector pulse [s].
    missed_pulse_probability : float
        Probability that a detector misses one axle [-].
    bounce_probability : float
        Probability of a second pulse 1 ms after an axle's pulse [-].
    displacement_noise_rms_m : float, optional
        A mid-span displacement sensor on the same DAQ (same stamps and dropouts), white noise
        of this RMS [m]; None: no displacement sensor.

    """

    sample_rate_hz: float = 500.0
    noise_rms_m_per_s2: float = 0.02
    sample_jitter_s: float = 0.0
    clock_offset_s: float = 0.0
    dropout_fraction: float = 0.0
    dropout_burst_samples: int = 5
    detector_jitter_s: float = 1.0e-4
    missed_pulse_probability: float = 0.0
    bounce_probability: float = 0.0
    displacement_noise_rms_m: Optional[float] = None

    def __post_init__(self) -> None:
        noise = self.displacement_noise_rms_m
        if noise is not None and not (isinstance(noise, (int, float)) and math.isfinite(noise)
                                      and 0.0 <= noise <= 0.1):
            raise ValueError(f'displacement_noise_rms_m must be None or in [0, 0.1] m, got '
                             f'{noise!r}')
        if not (math.isfinite(self.sample_rate_hz) and 1.0 <= self.sample_rate_hz <= 1.0e5):
            raise ValueError(f'sample_rate_hz must be in [1, 1e5] Hz, got {self.sample_rate_hz!r}')
        for name in ('noise_rms_m_per_s2', 'sample_jitter_s', 'detector_jitter_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} must be >= 0, got {value!r}')
        for name in ('dropout_fraction', 'missed_pulse_probability', 'bounce_probability'):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise ValueError(f'{name} must be in [0, 1), got {value!r}')
        if not math.isfinite(self.clock_offset_s) or abs(self.clock_offset_s) > 10.0:
            raise ValueError(f'clock_offset_s must be within +-10 s, got {self.clock_offset_s!r}')
        if self.dropout_burst_samples < 1:
            raise ValueError(f'dropout_burst_samples must be >= 1, got '
                             f'{self.dropout_burst_samples!r}')


def changed_scenario(scenario: Scenario, shear_area_factor: float = 1.0,
                     eq3: Optional[Eq3Coefficients] = None,
                     temperature_c: Optional[float] = None) -> Scenario:
    """
    Return the scenario with its dampers changed: area lost, or G_E of Eq 3 at a temperature.

    Parameters
    ----------
    scenario : Scenario
        The scenario whose dampers change (ValueError if it has none); it is not modified.
    shear_area_factor : float
        Remaining fraction of the shear area A of every damper, in (0, 1] (debonding, tearing).
    eq3, temperature_c : optional
        With both, G_E = A0 {1 + mu exp(-beta nu (T - T0))} at W = 0 (Eq 3), G_C = eta G_E.

    """
    if scenario.retrofit is None:
        raise ValueError('the scenario has no dampers to change')
    if not 0.0 < shear_area_factor <= 1.0:
        raise ValueError(f'shear_area_factor must be in (0, 1], got {shear_area_factor!r}')
    retrofit = replace(scenario.retrofit,
                       shear_area_m2=scenario.retrofit.shear_area_m2 * shear_area_factor)
    if (eq3 is None) != (temperature_c is None):
        raise ValueError('give both eq3 coefficients and temperature_c, or neither')
    if eq3 is not None:
        material = scenario.retrofit.material
        retrofit = replace(retrofit, material=eq3.material(
            material.loss_factor, material.fractional_order, 0.0, temperature_c))
    return replace(scenario, retrofit=retrofit,
                   description=f'{scenario.description} (changed dampers)')


def detuned_scenario(scenario: Scenario, frequency_factor: float = 1.0,
                     damping_factor: float = 1.0) -> Scenario:
    """
    Return the scenario with its TMD detuned: f_tmd and zeta_t scaled by the factors.

    Parameters
    ----------
    scenario : Scenario
        A scenario with a ``tmd`` (ValueError otherwise); it is not modified.
    frequency_factor : float
        f_tmd / f_design of the truth, in [0.5, 1.5] (mass gained: below 1; springs
        stiffened: above) [-].
    damping_factor : float
        zeta_t / zeta_design of the truth, in (0, 5] (a leaking damper: below 1) [-].

    """
    if scenario.tmd is None:
        raise ValueError('the scenario has no tmd to detune')
    if not (math.isfinite(frequency_factor) and 0.5 <= frequency_factor <= 1.5):
        raise ValueError(f'frequency_factor must be in [0.5, 1.5], got {frequency_factor!r}')
    if not (math.isfinite(damping_factor) and 0.0 < damping_factor <= 5.0):
        raise ValueError(f'damping_factor must be in (0, 5], got {damping_factor!r}')
    f, zeta = scenario.tmd.ratios(scenario.bridge)
    tmd = scenario.tmd.with_tuning(f * frequency_factor, min(zeta * damping_factor, 0.99))
    return replace(scenario, tmd=tmd, description=f'{scenario.description} (TMD detuned '
                                                  f'{100 * (frequency_factor - 1):+.1f} %)')


@dataclass(frozen=True, eq=False)
class EmulatedPassage:
    """
    One passage as a DAQ would record it, with its truth.

    Attributes
    ----------
    time_s : ndarray
        Accelerometer stamps (accelerometer clock) [s].
    acceleration_m_per_s2 : ndarray
        Mid-span acceleration, positive downwards (the library's sign) [m/s^2].
    pulses_s : tuple of ndarray
        Pulse times of each detector (detector clock) [s].
    train, speed_m_per_s, entry_time_s
        The truth: the train, its speed and the first axle's entry (detector clock).
    first_frequency_hz, total_damping_ratio
        The truth of the modal model.
    temperature_c : float
        The dampers' temperature of an Eq 3 campaign [deg C] (nan: not a temperature campaign).
    storage_modulus_pa : float
        The true dampers' G_E [Pa] (nan when the system carries no dampers' description).
    displacement_time_s, displacement_m : ndarray
        Mid-span displacement stamps (accelerometer clock) [s] and samples, positive downwards
        [m]; empty without a displacement sensor.

    """

    time_s: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    pulses_s: tuple[NDArray[np.float64], ...]
    train: Train
    speed_m_per_s: float
    entry_time_s: float
    first_frequency_hz: float
    total_damping_ratio: float
    temperature_c: float = math.nan
    storage_modulus_pa: float = math.nan
    displacement_time_s: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    displacement_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))


def detector_pulses(train: Train, detectors: Sequence[Detector], speed_m_per_s: float,
                    entry_time_s: float) -> tuple[NDArray[np.float64], ...]:
    """Exact pulse times at constant speed: t = t_entry + (d_j + chainage) / v [s]."""
    return tuple(entry_time_s + (train.axle_offsets_m + d.chainage_m) / speed_m_per_s
                 for d in detectors)


def tail_duration_s(system: ModalModel) -> float:
    """Free vibration recorded after the last axle leaves: 8 decay time constants [s]."""
    return 8.0 / (system.total_damping_ratio * system.first_circular_frequency_rad_per_s)


def emulate_passage(system: ModalModel, train: Train, speed_m_per_s: float,
                    sensor: SensorModel, rng: np.random.Generator,
                    entry_time_s: float = 10.0,
                    detectors: Sequence[Detector] = DEFAULT_DETECTORS,
                    tail_s: Optional[float] = None) -> EmulatedPassage:
    """
    Measured-like data of one passage of ``train`` over the ground-truth ``system``.

    Samples run from ``PRE_ROLL_S`` before the first detector pulse to ``tail_s`` (default
    :func:`tail_duration_s`) after the last axle leaves.

    """
    tail = tail_duration_s(system) if tail_s is None else tail_s

    def respond(times_s: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        response = time_history(system, train, speed_m_per_s, times_s)
        return response.acceleration_m_per_s2, response.displacement_m

    return _measured(respond, system.bridge.span_m, train, speed_m_per_s, sensor, rng,
                     entry_time_s, detectors, tail, system.first_frequency_hz,
                     system.total_damping_ratio)


def _measured(respond, deck_length_m: float, train: Train, speed_m_per_s: float,
              sensor: SensorModel, rng: np.random.Generator, entry_time_s: float,
              detectors: Sequence[Detector], tail_s: float, first_frequency_hz: float,
              damping_ratio: float) -> EmulatedPassage:
    """
    Return one passage as measured; ``respond(t)`` gives the truth's (acceleration, displacement).

    ``t`` from the first axle's entry [s]; what the DAQ and the detectors add, drawn from
    ``rng`` always in the same order (jitter, noise, dropouts, pulses, displacement noise).
    """
    first = min(d.chainage_m for d in detectors)
    start = entry_time_s + first / speed_m_per_s - PRE_ROLL_S
    end = entry_time_s + (train.length_m + deck_length_m) / speed_m_per_s + tail_s
    step = 1.0 / sensor.sample_rate_hz
    # nominal stamps on the detector clock, then the true instants they were taken at
    nominal = start + step * np.arange(int((end - start) / step) + 1)
    true_instants = nominal + (rng.normal(0.0, sensor.sample_jitter_s, nominal.size)
                               if sensor.sample_jitter_s > 0.0 else 0.0)
    true_acceleration, true_displacement = respond(true_instants - entry_time_s)
    acceleration = np.array(true_acceleration, dtype=float)
    if sensor.noise_rms_m_per_s2 > 0.0:
        acceleration += rng.normal(0.0, sensor.noise_rms_m_per_s2, acceleration.size)
    keep = np.ones(nominal.size, bool)
    if sensor.dropout_fraction > 0.0:
        bursts = int(round(sensor.dropout_fraction * nominal.size / sensor.dropout_burst_samples))
        for s in rng.integers(0, nominal.size, bursts):
            keep[s:s + sensor.dropout_burst_samples] = False
    pulses = []
    for times in detector_pulses(train, detectors, speed_m_per_s, entry_time_s):
        measured = times + (rng.normal(0.0, sensor.detector_jitter_s, times.size)
                            if sensor.detector_jitter_s > 0.0 else 0.0)
        if sensor.missed_pulse_probability > 0.0 and (
                rng.random() < sensor.missed_pulse_probability):
            measured = np.delete(measured, rng.integers(0, measured.size))
        if sensor.bounce_probability > 0.0 and rng.random() < sensor.bounce_probability:
            measured = np.sort(np.append(measured, measured[rng.integers(0, measured.size)]
                                         + 1.0e-3))
        pulses.append(measured)
    stamps = nominal[keep] + sensor.clock_offset_s
    displacement_time, displacement = np.zeros(0), np.zeros(0)
    if sensor.displacement_noise_rms_m is not None:
        # drawn last, so that a sensor without displacement gives the same data as before
        displacement_time = stamps
        displacement = np.asarray(true_displacement)[keep] + (
            rng.normal(0.0, sensor.displacement_noise_rms_m, stamps.size)
            if sensor.displacement_noise_rms_m > 0.0 else 0.0)
    return EmulatedPassage(stamps, acceleration[keep], tuple(pulses), train, speed_m_per_s,
                           entry_time_s, first_frequency_hz, damping_ratio,
                           displacement_time_s=displacement_time, displacement_m=displacement)


def emulate_campaign(scenario: Scenario, trains: Sequence[Train],
                     speeds_m_per_s: Sequence[float], shear_area_factors: Sequence[float],
                     sensor: SensorModel, seed: int,
                     detectors: Sequence[Detector] = DEFAULT_DETECTORS,
                     gap_s: float = 30.0, temperatures_c: Optional[Sequence[float]] = None,
                     eq3: Optional[Eq3Coefficients] = None) -> list[EmulatedPassage]:
    """
    Passages one after another (``gap_s`` between the end of one and the next's first pulse).

    Passage k runs over the truth :func:`changed_scenario` (``shear_area_factors[k]`` and, for
    a temperature campaign, G_E of Eq 3 at ``temperatures_c[k]`` with the caller's ``eq3``
    coefficients: there is no default law), solved with the scenario's ``model`` (its
    ``solver_system()``: linearised or fractional).

    """
    if not (len(trains) == len(speeds_m_per_s) == len(shear_area_factors)):
        raise ValueError('trains, speeds_m_per_s and shear_area_factors need one entry a '
                         f'passage, got {len(trains)}, {len(speeds_m_per_s)}, '
                         f'{len(shear_area_factors)}')
    if (temperatures_c is None) != (eq3 is None):
        raise ValueError('a temperature campaign needs both temperatures_c and the eq3 '
                         'coefficients (there is no default Eq 3 law), or neither')
    if temperatures_c is not None:
        if len(temperatures_c) != len(trains):
            raise ValueError(f'temperatures_c needs one entry a passage, got '
                             f'{len(temperatures_c)} for {len(trains)} passages')
        for value in temperatures_c:
            if not (math.isfinite(value) and -60.0 <= value <= 120.0):
                raise ValueError(f'temperatures_c must be in [-60, 120] deg C, got {value!r}')
    rng = np.random.default_rng(seed)
    passages = []
    entry = 10.0
    first = min(d.chainage_m for d in detectors)
    temperatures = [None] * len(trains) if temperatures_c is None else list(temperatures_c)
    for train, speed, factor, temperature in zip(trains, speeds_m_per_s, shear_area_factors,
                                                 temperatures):
        truth_scenario = changed_scenario(scenario, factor, eq3, temperature)
        truth = truth_scenario.solver_system()
        passage = emulate_passage(truth, train, speed, sensor, rng, entry, detectors)
        passage = replace(
            passage, storage_modulus_pa=truth_scenario.retrofit.material.storage_modulus_pa,
            temperature_c=math.nan if temperature is None else float(temperature))
        passages.append(passage)
        next_start = passage.time_s[-1] - sensor.clock_offset_s + gap_s
        entry = next_start - first / max(speeds_m_per_s) + PRE_ROLL_S
    return passages


def emulate_tmd_campaign(scenario: Scenario, trains: Sequence[Train],
                         speeds_m_per_s: Sequence[float], frequency_factors: Sequence[float],
                         sensor: SensorModel, seed: int,
                         damping_factors: Optional[Sequence[float]] = None,
                         detectors: Sequence[Detector] = DEFAULT_DETECTORS,
                         gap_s: float = 30.0) -> list[EmulatedPassage]:
    """
    Passages one after another over a deck whose TMD detunes (:func:`detuned_scenario`).

    Passage k runs over the truth with f_tmd / f_design = ``frequency_factors[k]`` and zeta_t /
    zeta_design = ``damping_factors[k]`` (default 1), solved exactly (its ``solver_system()``).

    """
    damping = [1.0] * len(trains) if damping_factors is None else list(damping_factors)
    if not (len(trains) == len(speeds_m_per_s) == len(frequency_factors) == len(damping)):
        raise ValueError('trains, speeds_m_per_s, frequency_factors and damping_factors need '
                         f'one entry a passage, got {len(trains)}, {len(speeds_m_per_s)}, '
                         f'{len(frequency_factors)}, {len(damping)}')
    rng = np.random.default_rng(seed)
    passages = []
    entry = 10.0
    first = min(d.chainage_m for d in detectors)
    for train, speed, factor, damping_factor in zip(trains, speeds_m_per_s, frequency_factors,
                                                    damping):
        truth = detuned_scenario(scenario, factor, damping_factor).solver_system()
        passage = emulate_passage(truth, train, speed, sensor, rng, entry, detectors)
        passages.append(passage)
        next_start = passage.time_s[-1] - sensor.clock_offset_s + gap_s
        entry = next_start - first / max(speeds_m_per_s) + PRE_ROLL_S
    return passages


def emulate_deck_passage(deck: DeckModes, sensor_m: float, train: Train, speed_m_per_s: float,
                         sensor: SensorModel, rng: np.random.Generator,
                         entry_time_s: float = 10.0,
                         detectors: Sequence[Detector] = DEFAULT_DETECTORS,
                         tail_s: Optional[float] = None) -> EmulatedPassage:
    """
    Measured-like data of one passage over a deck given by its modes, at ``sensor_m`` [m].

    The truth is :func:`.deck_identification.deck_sensor_response` (exact: the deck solver)
    at the true sampling instants,
    with the measurement chain of :func:`emulate_passage`; the deck's entrance is chainage 0.
    ``tail_s``: free vibration after the last axle leaves the deck [s], default 8 first-mode
    decay time constants. The truth fields are the first mode's n_1 and xi_1.
    """
    at = deck_with_first_mode(deck, sensor_positions_m=[sensor_m])
    omega = float(at.circular_frequencies_rad_per_s[0])
    tail = 8.0 / (float(at.damping_ratios[0]) * omega) if tail_s is None else tail_s

    def respond(times_s: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        return deck_sensor_response(at, train, speed_m_per_s, times_s)

    return _measured(respond, at.length_m, train, speed_m_per_s, sensor, rng, entry_time_s,
                     detectors, tail, float(at.frequencies_hz[0]), float(at.damping_ratios[0]))


def emulate_deck_campaign(deck: DeckModes, trains: Sequence[Train],
                          speeds_m_per_s: Sequence[float], sensor: SensorModel, seed: int,
                          sensor_m: Optional[float] = None,
                          frequency_factors: Optional[Sequence[float]] = None,
                          damping_ratios: Optional[Sequence[float]] = None,
                          detectors: Sequence[Detector] = DEFAULT_DETECTORS,
                          gap_s: float = 30.0) -> list[EmulatedPassage]:
    """
    Passages one after another over a deck whose first mode drifts.

    Passage k runs over the deck with its first mode's frequency times
    ``frequency_factors[k]`` (default 1) and its damping ratio ``damping_ratios[k]`` (default
    the design's) (:func:`.deck_identification.deck_with_first_mode`), recorded at
    ``sensor_m`` [m] (default the longest span's mid-span); ``gap_s`` [s] between the end of
    one passage and the next's first pulse.
    """
    count = len(trains)
    factors = [1.0] * count if frequency_factors is None else list(frequency_factors)
    dampings = ([float(deck.damping_ratios[0])] * count if damping_ratios is None
                else list(damping_ratios))
    if not (len(speeds_m_per_s) == len(factors) == len(dampings) == count):
        raise ValueError('trains, speeds_m_per_s, frequency_factors and damping_ratios need '
                         f'one entry a passage, got {count}, {len(speeds_m_per_s)}, '
                         f'{len(factors)}, {len(dampings)}')
    for factor in factors:
        if not (math.isfinite(factor) and 0.5 <= factor <= 1.5):
            raise ValueError(f'frequency_factors must be in [0.5, 1.5], got {factor!r}')
    where = default_sensor_m(deck) if sensor_m is None else float(sensor_m)
    rng = np.random.default_rng(seed)
    passages = []
    entry = 10.0
    first = min(d.chainage_m for d in detectors)
    for train, speed, factor, damping in zip(trains, speeds_m_per_s, factors, dampings):
        truth = deck_with_first_mode(deck, float(deck.frequencies_hz[0]) * factor, damping)
        passage = emulate_deck_passage(truth, where, train, speed, sensor, rng, entry, detectors)
        passages.append(passage)
        next_start = passage.time_s[-1] - sensor.clock_offset_s + gap_s
        entry = next_start - first / max(speeds_m_per_s) + PRE_ROLL_S
    return passages


def _numbers(text: Optional[str]) -> Optional[list[float]]:
    return None if text is None else [float(v) for v in text.split(',')]


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Write config/measured_example.csv: ``python -m ved_bridge_sim.twin.emulator PATH``."""
    import argparse

    from ..physics.scenario import paper_scenario
    from ..physics.trains import hslm_a

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument('path')
    parser.add_argument('--seed', type=int, default=12)
    parser.add_argument('--displacement-noise-m', type=float, default=None,
                        help='add a mid-span displacement sensor with this white noise [m RMS] '
                             '(default: none, as config/measured_example.csv)')
    parser.add_argument('--tmd-detunings', default=None, metavar='D1,D2,...',
                        help='instead: config/bridge_1_tmd.yaml with its TMD detuned by each '
                             'value in turn (f_tmd / f_design - 1, e.g. 0,0,-0.02,-0.05), one '
                             'passage each (HSLM-A8 at 270 km/h, then A3 at 300, A10 at 280)')
    parser.add_argument('--deck', default=None, metavar='FILE',
                        help='instead: passages over this deck file (as ved-bridge deck reads '
                             'it, e.g. deck_two_span.yaml, or an FE export, docs/FE_EXPORT.md), '
                             'exact (deck_solver), HSLM-A8 at '
                             '250 km/h, then A3 at 300, A10 at 280, one passage a value of '
                             '--first-mode-damping / --first-mode-shifts (default 3)')
    parser.add_argument('--sensor-m', type=float, default=None,
                        help='--deck: the accelerometer [m along the deck] (default the '
                             "longest span's mid-span)")
    parser.add_argument('--first-mode-damping', default=None, metavar='XI1,XI2,...',
                        help="--deck: the first mode's true damping ratio in each passage "
                             "(default the deck's)")
    parser.add_argument('--first-mode-shifts', default=None, metavar='S1,S2,...',
                        help="--deck: the first mode's true frequency shift in each passage, "
                             'n1 / n1,design - 1 (default 0)')
    args = parser.parse_args(argv)
    if args.deck is not None:
        return _deck_main(args)
    if args.tmd_detunings is not None:
        from ..config_files import resolve_config_file
        from ..physics.scenario import load_scenario

        detunings = [float(v) for v in args.tmd_detunings.split(',')]
        config = resolve_config_file('bridge_1_tmd.yaml', 'scenario')
        runs = [(hslm_a('A8'), 270.0), (hslm_a('A3'), 300.0), (hslm_a('A10'), 280.0)]
        picked = [runs[k % len(runs)] for k in range(len(detunings))]
        sensor = SensorModel(200.0, 0.02, sample_jitter_s=2e-5, clock_offset_s=0.012,
                             dropout_fraction=0.01)
        passages = emulate_tmd_campaign(load_scenario(config), [t for t, _ in picked],
                                        [v / 3.6 for _, v in picked],
                                        [1.0 + d for d in detunings], sensor, args.seed)
        write_measured_csv(args.path, DEFAULT_DETECTORS, passages)
        return 0
    # the ved-bridge default scenario (consistent reading, damper stiffness included)
    scenario = paper_scenario('paper_bridge_1', True, 'consistent', 1, True)
    sensor = SensorModel(200.0, 0.02, sample_jitter_s=2e-5, clock_offset_s=0.012,
                         dropout_fraction=0.01, missed_pulse_probability=0.3,
                         displacement_noise_rms_m=args.displacement_noise_m)
    passages = emulate_campaign(scenario, [hslm_a('A8'), hslm_a('A3'), hslm_a('A10')],
                                [250 / 3.6, 300 / 3.6, 280 / 3.6], [1.0, 0.85, 0.7],
                                sensor, args.seed)
    write_measured_csv(args.path, DEFAULT_DETECTORS, passages)
    return 0


def _deck_main(args) -> int:
    """Write the --deck campaign (``main``)."""
    from ..config_files import resolve_config_file
    from ..physics.trains import hslm_a
    from .deck_identification import load_deck_modes

    deck = load_deck_modes(resolve_config_file(args.deck, 'deck file'))
    damping, shifts = _numbers(args.first_mode_damping), _numbers(args.first_mode_shifts)
    count = max(len(damping or []), len(shifts or []), 1 if damping or shifts else 3)
    damping = damping or [float(deck.damping_ratios[0])]
    shifts = shifts or [0.0]
    if len(damping) not in (1, count) or len(shifts) not in (1, count):
        raise SystemExit('--first-mode-damping and --first-mode-shifts need one value, or the '
                         'same number of values (one a passage)')
    runs = [(hslm_a('A8'), 250.0), (hslm_a('A3'), 300.0), (hslm_a('A10'), 280.0)]
    picked = [runs[k % len(runs)] for k in range(count)]
    sensor = SensorModel(200.0, 0.02, sample_jitter_s=2e-5, clock_offset_s=0.012,
                         dropout_fraction=0.01, missed_pulse_probability=0.3)
    passages = emulate_deck_campaign(
        deck, [t for t, _ in picked], [v / 3.6 for _, v in picked], sensor, args.seed,
        args.sensor_m, [1.0 + shifts[k % len(shifts)] for k in range(count)],
        [damping[k % len(damping)] for k in range(count)])
    write_measured_csv(args.path, DEFAULT_DETECTORS, passages)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
