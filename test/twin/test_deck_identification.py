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

"""The twin on a continuous deck: its first mode from emulated passages, refusals, health."""

from dataclasses import replace
import math
from pathlib import Path

import numpy as np
import pytest

from ved_bridge_sim.physics.bridge import Bridge
from ved_bridge_sim.physics.continuous_beam import load_deck_file
from ved_bridge_sim.physics.deck_modes import simply_supported_modes
from ved_bridge_sim.physics.deck_solver import deck_time_history
from ved_bridge_sim.physics.modal import build_modal_system
from ved_bridge_sim.physics.sweep import envelope
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.deck_identification import (deck_compliance, deck_sensor_response,
                                                     deck_with_first_mode,
                                                     DeckTwin, DeckTwinSettings,
                                                     default_sensor_m, fit_deck_decay,
                                                     load_deck_modes)
from ved_bridge_sim.twin.emulator import (DEFAULT_DETECTORS, emulate_deck_campaign,
                                          SensorModel)
from ved_bridge_sim.twin.health import ERROR, OK, WARN
from ved_bridge_sim.twin.identification import DecayOptions, IDENTIFIED, NOT_IDENTIFIED
from ved_bridge_sim.twin.twin import split_passages

CONFIG = Path(__file__).resolve().parents[2] / 'config'
TWO_SPAN = CONFIG / 'deck_two_span.yaml'
THREE_SPAN = CONFIG / 'deck_three_span.yaml'
SENSOR = SensorModel(200.0, 0.02, sample_jitter_s=2e-5, clock_offset_s=0.012,
                     dropout_fraction=0.01)


def _deck(path):
    return load_deck_file(path).deck_modes()


def _damped(t, n_hz, xi, amp_a, amp_b):
    # closed form of one free mode: exp(-xi w t)(A cos w_d t + B sin w_d t)
    omega = 2 * math.pi * n_hz
    omega_d = omega * math.sqrt(1 - xi * xi)
    return np.exp(-xi * omega * t) * (amp_a * np.cos(omega_d * t) + amp_b * np.sin(omega_d * t))


def test_default_sensor_is_the_longest_spans_mid_span():
    assert default_sensor_m(_deck(TWO_SPAN)) == 12.5            # 25 + 25: the first of equals
    assert default_sensor_m(_deck(THREE_SPAN)) == 32.5          # 20 + 25 + 20: 20 + 25 / 2


def test_the_sensor_response_is_the_solvers_and_stays_finite_long_after():
    # the free vibration itself is held against its closed form in
    # test/physics/test_deck_solver.py (the solver gave nan long after the last axle)
    deck = deck_with_first_mode(_deck(TWO_SPAN), sensor_positions_m=[12.5])
    train, speed = hslm_a('A8'), 250 / 3.6
    last = deck_time_history(deck, train, speed, np.zeros(1)).last_event_time_s
    far = np.linspace(0.0, last + 40.0, 4001)
    acc, disp = deck_sensor_response(deck, train, speed, far)
    exact = deck_time_history(deck, train, speed, far)
    assert np.array_equal(acc, exact.acceleration_m_per_s2[:, 0])
    assert np.array_equal(disp, exact.displacement_m[:, 0])
    assert np.all(np.isfinite(acc))
    # 40 s after: every mode decayed at least by exp(-xi w_1 40) of the first
    scale = np.abs(acc).max()
    late = np.abs(acc[far > last + 35.0]).max()
    assert late < math.exp(-0.01 * 2 * math.pi * deck.frequencies_hz[0] * 30.0) * scale


@pytest.mark.slow
def test_fit_of_two_close_modes_written_in_closed_form():
    deck = _deck(TWO_SPAN)                   # n1 4.956, n2 7.743 Hz, both seen at 12.5 m
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 12.0, 1 / 200)
    truth = (4.80, 0.0070)
    y = (_damped(t, *truth, 0.6, -0.2) + _damped(t, 7.70, 0.012, 0.5, 0.3)
         + rng.normal(0, 0.02, t.size) + 0.003)
    # the window starts one design period after the exit: put the exit there
    exit_s = -1 / deck.frequencies_hz[0]
    fit = fit_deck_decay(t, y, exit_s, deck, 12.5)
    assert fit.status == IDENTIFIED, fit.reason
    assert fit.fitted_modes[:2] == (1, 2)
    assert abs(fit.first_frequency_hz - truth[0]) < 3 * fit.first_frequency_sigma_hz
    assert abs(fit.damping_ratio - truth[1]) < 3 * fit.damping_sigma
    assert 'fitted beside it' in fit.method()
    # the same first mode alone (the second has decayed): the criterion fits one mode
    alone = fit_deck_decay(t, _damped(t, *truth, 0.6, -0.2) + rng.normal(0, 0.02, t.size),
                           exit_s, deck, 12.5)
    assert alone.status == IDENTIFIED and alone.fitted_modes == (1,)
    assert alone.method().startswith('first mode alone')
    assert abs(alone.damping_ratio - truth[1]) < 3 * alone.damping_sigma


@pytest.mark.slow
@pytest.mark.parametrize('path', [TWO_SPAN, THREE_SPAN], ids=['two_span', 'three_span'])
def test_first_mode_of_emulated_passages_within_three_sigma(path):
    deck = _deck(path)
    design_hz = float(deck.frequencies_hz[0])
    cases = [(xi, shift) for xi in (0.005, 0.01, 0.02) for shift in (-0.05, 0.0, 0.05)]
    for k, (xi, shift) in enumerate(cases):
        [passage] = emulate_deck_campaign(deck, [hslm_a('A8')], [250 / 3.6], SENSOR, 40 + k,
                                          frequency_factors=[1 + shift], damping_ratios=[xi])
        assert passage.first_frequency_hz == pytest.approx(design_hz * (1 + shift), rel=1e-12)
        twin = DeckTwin(deck, DeckTwinSettings(DEFAULT_DETECTORS, clock_offset_s=0.012))
        [data] = split_passages(passage.pulses_s, passage.time_s,
                                passage.acceleration_m_per_s2)
        fit = twin.process(data).fit
        assert fit.status == IDENTIFIED, (xi, shift, fit.reason)
        assert fit.fitted_modes[0] == 1 and len(fit.fitted_modes) >= 2   # the next mode seen
        truth_hz = design_hz * (1 + shift)
        assert abs(fit.first_frequency_hz - truth_hz) < 3 * fit.first_frequency_sigma_hz, (
            xi, shift, fit)
        assert abs(fit.damping_ratio - xi) < 3 * fit.damping_sigma, (xi, shift, fit)
        # useful: xi_1 to better than 6 % of itself (bench: 4.6 % at worst), n1 0.1 %
        assert fit.damping_sigma < 0.06 * xi
        assert fit.first_frequency_sigma_hz < 1e-3 * truth_hz


@pytest.mark.slow
def test_a_window_too_short_to_separate_the_first_mode_is_refused():
    deck = _deck(TWO_SPAN)
    [passage] = emulate_deck_campaign(deck, [hslm_a('A8')], [250 / 3.6], SENSOR, 5)
    [data] = split_passages(passage.pulses_s, passage.time_s, passage.acceleration_m_per_s2)
    twin = DeckTwin(deck, DeckTwinSettings(DEFAULT_DETECTORS, clock_offset_s=0.012))
    exit_s = twin.process(data).train.last_exit_time_s
    # 0.8 s: 4 first-mode periods (enough for one mode) but under 3 / (7.743 - 4.956) = 1.08 s
    xi_omega = 0.01 * 2 * math.pi * deck.frequencies_hz[0]
    short = fit_deck_decay(passage.time_s, passage.acceleration_m_per_s2, exit_s, deck, 12.5,
                           DecayOptions(time_constants=0.8 * xi_omega, clock_offset_s=0.012))
    assert short.status == NOT_IDENTIFIED
    assert 'cannot separate the first mode' in short.reason and 'mode 2' in short.reason
    shorter = fit_deck_decay(passage.time_s, passage.acceleration_m_per_s2, exit_s, deck, 12.5,
                             DecayOptions(time_constants=0.4 * xi_omega, clock_offset_s=0.012))
    assert shorter.status == NOT_IDENTIFIED and 'too short' in shorter.reason
    # at the middle support (25 m) the first mode (antisymmetric) has its node
    node = fit_deck_decay(passage.time_s, passage.acceleration_m_per_s2, exit_s, deck, 25.0,
                          DecayOptions(clock_offset_s=0.012))
    assert node.status == NOT_IDENTIFIED and 'node of the first mode' in node.reason


@pytest.mark.slow
def test_health_levels_follow_the_simply_supported_twins_rule():
    deck = _deck(THREE_SPAN)

    def level(xi, shift):
        passages = emulate_deck_campaign(deck, [hslm_a('A8')] * 3, [250 / 3.6] * 3, SENSOR, 9,
                                         frequency_factors=[1 + shift] * 3,
                                         damping_ratios=[xi] * 3)
        twin = DeckTwin(deck, DeckTwinSettings(DEFAULT_DETECTORS, clock_offset_s=0.012))
        for data in split_passages(*_record(passages)):
            twin.process(data)
        return twin.health_state()

    # loss = 1 - xi / xi_design (xi_b = 0): 0.5 % of 1 % is 50 % > error_loss 30 %
    assert level(0.005, 0.0).level == ERROR
    # a 5 % frequency shift: above warn (3 %), below error (6 %); the damping as designed
    state = level(0.01, -0.05)
    assert state.level == WARN and state.frequency_shift == pytest.approx(0.05, abs=0.002)
    assert level(0.01, 0.0).level == OK


@pytest.mark.slow
def test_the_design_deck_predicts_a_passage_over_the_design_to_the_noise():
    deck = _deck(TWO_SPAN)
    [passage] = emulate_deck_campaign(deck, [hslm_a('A3')], [300 / 3.6], SENSOR, 8)
    twin = DeckTwin(deck, DeckTwinSettings(DEFAULT_DETECTORS, clock_offset_s=0.012))
    [data] = split_passages(passage.pulses_s, passage.time_s, passage.acceleration_m_per_s2)
    prediction = twin.process(data).prediction
    # the truth is the design: what is left is the white noise (0.02 m/s^2) and the detector
    # timing (0.1 ms jitter, a speed from two detectors)
    assert prediction.residual_rms_m_per_s2 == pytest.approx(0.02, rel=0.15)
    assert prediction.peak_ratio == pytest.approx(1.0, abs=0.03)
    # half the damping: the deck rings more and longer than the design predicts (A3 at 300
    # km/h is off resonance: a 4 % higher peak, a residual above the noise alone)
    [softer] = emulate_deck_campaign(deck, [hslm_a('A3')], [300 / 3.6], SENSOR, 8,
                                     damping_ratios=[0.005])
    [data] = split_passages(softer.pulses_s, softer.time_s, softer.acceleration_m_per_s2)
    worse = DeckTwin(deck, DeckTwinSettings(DEFAULT_DETECTORS,
                                            clock_offset_s=0.012)).process(data).prediction
    assert worse.residual_rms_m_per_s2 > 1.1 * prediction.residual_rms_m_per_s2
    assert worse.peak_ratio > prediction.peak_ratio + 0.02


def _record(passages):
    time_s = np.concatenate([p.time_s for p in passages])
    acc = np.concatenate([p.acceleration_m_per_s2 for p in passages])
    pulses = [np.concatenate([p.pulses_s[j] for p in passages]) for j in range(2)]
    return pulses, time_s, acc


@pytest.mark.slow
def test_deck_compliance_of_a_simply_supported_span_is_the_simply_supported_envelope():
    bridge = Bridge('15 m', 15.0, 2.0e10, 15_000.0, 0.015,
                    first_circular_frequency_rad_per_s=2 * math.pi * 5.0)
    speeds = np.arange(200.0, 300.0 + 1e-9, 10.0)
    trains = [hslm_a('A1'), hslm_a('A5')]
    deck = simply_supported_modes(bridge, 1)
    result = deck_compliance(deck, 5.2, 0.01, trains, speeds)
    # the independent path: the simply supported solver (physics/solver.py) at 5.2 Hz, 1 %
    other = replace(bridge, first_circular_frequency_rad_per_s=2 * math.pi * 5.2,
                    damping_ratio=0.01)
    reference = envelope(build_modal_system(other, n_modes=1), trains, speeds,
                         refine_step_kmh=None).worst('acceleration')
    [(x, c)] = result.sensors
    assert x == 7.5
    assert c.worst_peak_m_per_s2 == pytest.approx(reference.value, rel=1e-6)
    assert c.worst_train == reference.train and c.worst_speed_kmh == reference.speed_kmh


@pytest.mark.slow
def test_an_fe_export_is_a_deck_for_the_twin():
    fe = load_deck_modes(CONFIG / 'fe_export_example' / 'deck.yaml')
    assert fe.source.startswith('FE export')
    # the same reader gives a continuous deck file's modes
    assert np.array_equal(load_deck_modes(TWO_SPAN).frequencies_hz,
                          _deck(TWO_SPAN).frequencies_hz)
    xi, factor = 0.008, 0.97
    [passage] = emulate_deck_campaign(fe, [hslm_a('A8')], [250 / 3.6], SENSOR, 21,
                                      frequency_factors=[factor], damping_ratios=[xi])
    twin = DeckTwin(fe, DeckTwinSettings(DEFAULT_DETECTORS, clock_offset_s=0.012))
    assert twin.sensor_m == 10.0                      # 20 + 20 m: the first span's mid-span
    [data] = split_passages(passage.pulses_s, passage.time_s, passage.acceleration_m_per_s2)
    result = twin.process(data)
    fit = result.fit
    truth_hz = float(fe.frequencies_hz[0]) * factor
    assert fit.status == IDENTIFIED, fit.reason
    assert abs(fit.first_frequency_hz - truth_hz) < 3 * fit.first_frequency_sigma_hz
    assert abs(fit.damping_ratio - xi) < 3 * fit.damping_sigma
    # a 3 % shift is the WARN threshold's edge; 20 % of the damping lost is above 15 %: WARN
    assert result.health.level == WARN


@pytest.mark.slow
def test_a_gap_in_the_stamps_is_refused_not_fitted_across():
    deck = _deck(TWO_SPAN)
    [passage] = emulate_deck_campaign(deck, [hslm_a('A8')], [250 / 3.6], SENSOR, 6)
    t, a = passage.time_s, passage.acceleration_m_per_s2
    # two seconds of samples lost inside the free decay (200 Hz: 400 samples)
    lost = (t > t[-1] - 10.0) & (t < t[-1] - 8.0)
    [data] = split_passages(passage.pulses_s, t[~lost], a[~lost])
    twin = DeckTwin(deck, DeckTwinSettings(DEFAULT_DETECTORS, clock_offset_s=0.012))
    result = twin.process(data)
    assert result.fit.status == NOT_IDENTIFIED
    assert 'not fitted across it' in result.fit.reason
    assert result.health.level == 'STALE'          # nothing folded into the health


def test_the_emulator_records_at_the_sensor_asked_for():
    deck = _deck(TWO_SPAN)
    exact = SensorModel(200.0, 0.0, detector_jitter_s=0.0)
    [passage] = emulate_deck_campaign(deck, [hslm_a('A1')], [200 / 3.6], exact, 1,
                                      sensor_m=37.5, damping_ratios=[0.02])
    truth = deck_with_first_mode(deck, damping_ratio=0.02, sensor_positions_m=[37.5])
    t = passage.time_s - passage.entry_time_s          # no clock offset, no jitter
    history = deck_time_history(truth, hslm_a('A1'), 200 / 3.6, t)
    forced = t <= history.last_event_time_s
    assert forced.sum() > 1000
    assert np.allclose(passage.acceleration_m_per_s2[forced],
                       history.acceleration_m_per_s2[forced, 0], rtol=0, atol=1e-9)
    assert passage.total_damping_ratio == 0.02
