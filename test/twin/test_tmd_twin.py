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

"""The twin on a deck with a TMD: the 2-DOF inference, the two-mode fit, the detuning health."""

from dataclasses import replace
import math
from pathlib import Path

import numpy as np
import pytest

from ved_bridge_sim.physics.scenario import load_scenario, paper_scenario
from ved_bridge_sim.physics.tmd import TunedMassDamper
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import (DEFAULT_DETECTORS, detuned_scenario,
                                          emulate_tmd_campaign, SensorModel)
from ved_bridge_sim.twin.health import (detuning_at_rise, detuning_envelope, HealthState,
                                        TmdHealth, TmdHealthOptions)
from ved_bridge_sim.twin.identification import IDENTIFIED, NOT_IDENTIFIED
from ved_bridge_sim.twin.tmd_identification import (coupled_modes, design_two_dof,
                                                    effective_mass_ratio, fit_tmd_decay,
                                                    infer_two_dof)
from ved_bridge_sim.twin.twin import check_tracked_scenario, PassageData, Twin, TwinSettings

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def _scenario():
    return load_scenario(CONFIG / 'bridge_1_tmd.yaml')


def _last_exit_s(passage, span_m):
    return passage.entry_time_s + (passage.train.length_m + span_m) / passage.speed_m_per_s


@pytest.mark.parametrize('frequency_factor', [0.9, 0.95, 1.0, 1.05, 1.1])
@pytest.mark.parametrize('damping_factor', [0.5, 1.0, 1.5])
def test_the_2dof_inference_returns_the_tmd_behind_the_systems_own_eigenvalues(
        frequency_factor, damping_factor):
    scenario = _scenario()
    design = scenario.modal_system()
    truth = detuned_scenario(scenario, frequency_factor, damping_factor).modal_system()
    got = infer_two_dof(coupled_modes(truth), effective_mass_ratio(design),
                        design_two_dof(design))
    # independent: k_t, c_t, m_t of the truth and the bare deck's omega_1 = pi^2 / L^2 sqrt(EI/m)
    omega_t = math.sqrt(truth.tmd_stiffness_n_per_m / truth.tmd_mass_kg)
    assert got.tmd_circular_frequency_rad_per_s == pytest.approx(omega_t, rel=1e-9)
    assert got.tmd_damping_ratio == pytest.approx(
        truth.tmd_damping_n_s_per_m / (2.0 * truth.tmd_mass_kg * omega_t), rel=1e-7)
    assert got.deck_circular_frequency_rad_per_s == pytest.approx(
        scenario.bridge.circular_frequency_rad_per_s(1), rel=1e-9)
    assert got.deck_damping_ratio == pytest.approx(scenario.bridge.damping_ratio, rel=1e-6)
    assert np.all(got.covariance == 0.0)


def test_the_characteristic_quartic_t1_has_the_tmd_systems_eigenvalues():
    # T1 written out from the physical parameters, its roots by numpy: the state matrix's
    system = detuned_scenario(_scenario(), 0.93, 1.2).modal_system()
    m, c, k = (float(system.host.mass_kg[0]), float(system.host.damping_n_s_per_m[0, 0]),
               float(system.host.stiffness_n_per_m[0, 0]))
    mt, ct, kt = system.tmd_mass_kg, system.tmd_damping_n_s_per_m, system.tmd_stiffness_n_per_m
    mu = mt / m                                                         # station at mid-span
    quartic = np.polyadd(np.polymul([1.0, c / m, k / m], [1.0, ct / mt, kt / mt]),
                         mu * np.array([ct / mt, kt / mt, 0.0, 0.0]))
    roots = np.sort_complex(np.roots(quartic))
    assert np.allclose(roots, np.sort_complex(system.eigen()[0]), rtol=1e-10)


def test_the_inference_finds_the_host_with_veds_and_a_tmd():
    host = paper_scenario('paper_bridge_1', True, 'consistent', 1, True)
    scenario = replace(host, tmd=TunedMassDamper(0.5 * host.bridge.span_m, mass_ratio=0.02))
    system = scenario.modal_system()
    got = infer_two_dof(coupled_modes(system), effective_mass_ratio(system),
                        design_two_dof(system))
    deck = host.modal_system()          # the decay's xi: C_11 / (2 sqrt(K_11 M_11))
    assert got.deck_damping_ratio == pytest.approx(
        deck.damping_n_s_per_m[0, 0] / (2.0 * math.sqrt(deck.stiffness_n_per_m[0, 0]
                                                        * deck.mass_kg[0])), rel=1e-6)
    assert got.deck_circular_frequency_rad_per_s == pytest.approx(
        deck.first_circular_frequency_rad_per_s, rel=1e-9)
    assert got.tmd_damping_ratio == pytest.approx(system.tmd_damping_ratio, rel=1e-6)


def test_a_pair_no_deck_and_tmd_can_have_is_refused():
    # mu = 0.02 splits the pair by ~ sqrt(mu) omega at least: two modes 0.05 % apart cannot be
    # a deck and a TMD of that mass (T3 has no admissible root)
    design = design_two_dof(_scenario().modal_system())
    with pytest.raises(ValueError, match='no admissible 2-DOF system'):
        infer_two_dof([complex(-0.1, 20.0), complex(-0.1, 20.01)], 0.02, design)


@pytest.mark.slow
def test_the_identified_tmd_frequency_is_within_3_sigma_of_a_detuned_truth():
    scenario = _scenario()
    factors = [1.0, 0.95, 1.05, 0.9, 1.1]
    sensor = SensorModel(200.0, 0.02)
    passages = emulate_tmd_campaign(scenario, [hslm_a('A8')] * 5, [270 / 3.6] * 5, factors,
                                    sensor, seed=7)
    design = scenario.modal_system()
    z = []
    for passage, factor in zip(passages, factors):
        fit = fit_tmd_decay(passage.time_s, passage.acceleration_m_per_s2,
                            _last_exit_s(passage, scenario.bridge.span_m), design)
        assert fit.status == IDENTIFIED, fit.reason
        z.append((fit.frequency_ratio - factor) / fit.frequency_ratio_sigma)
        assert 0.0 < fit.frequency_ratio_sigma < 0.02
        assert abs(fit.tmd_damping_ratio / design.tmd_damping_ratio - 1.0) < \
            3.0 * fit.tmd_damping_sigma / design.tmd_damping_ratio
    assert np.all(np.abs(z) < 3.0), z
    assert np.sum(np.abs(z) < 1.0) >= 2, z            # not a uselessly wide interval


def test_a_passage_too_short_for_the_beat_is_refused_with_its_reason():
    scenario = _scenario()
    passage = emulate_tmd_campaign(scenario, [hslm_a('A8')], [270 / 3.6], [1.0],
                                   SensorModel(200.0, 0.02), seed=3)[0]
    exit_s = _last_exit_s(passage, scenario.bridge.span_m)
    lam = coupled_modes(scenario.modal_system())
    beat_s = 2.0 * math.pi / (lam[1].imag - lam[0].imag)            # 2.7 s for mu = 0.02
    fit = fit_tmd_decay(passage.time_s, passage.acceleration_m_per_s2, exit_s,
                        scenario.modal_system(), end_time_s=exit_s + 0.3 + 0.5 * beat_s)
    assert fit.status == NOT_IDENTIFIED
    assert 'too short to separate the deck and TMD modes' in fit.reason
    assert 'beat period' in fit.reason


@pytest.mark.slow
@pytest.mark.parametrize('noise_m_per_s2, why', [(0.5, 'not resolved'), (1.0, 'at its bound')])
def test_a_passage_buried_in_noise_is_refused_with_its_reason(noise_m_per_s2, why):
    scenario = _scenario()
    passage = emulate_tmd_campaign(scenario, [hslm_a('A8')], [270 / 3.6], [1.0],
                                   SensorModel(200.0, noise_m_per_s2), seed=4)[0]
    fit = fit_tmd_decay(passage.time_s, passage.acceleration_m_per_s2,
                        _last_exit_s(passage, scenario.bridge.span_m), scenario.modal_system())
    assert fit.status == NOT_IDENTIFIED
    assert why in fit.reason
    assert math.isnan(fit.frequency_ratio)


def test_the_tmd_health_levels_follow_the_detuning_thresholds():
    options = TmdHealthOptions()
    health = TmdHealth(0.084, options)
    assert health.state().level == 'STALE'
    # a tight measurement moves the filter to it: the level is the value's against 1.4 % / 3.3 %
    for ratio, level in ((1.0, 'OK'), (0.99, 'OK'), (0.98, 'WARN'), (0.96, 'ERROR'),
                         (0.97, 'ERROR'), (0.98, 'WARN'), (0.995, 'OK')):
        health.ratio.estimate, health.ratio.variance = ratio, 1e-8
        health.damping.estimate, health.damping.variance = 0.084, 1e-8
        state = health.state()
        assert state.level == level, (ratio, state.message)
        assert state.detuning == pytest.approx(abs(ratio - 1.0))
    # 0.97 is 3 % from the design: below 3.3 % but not by the 0.5 % hysteresis: still ERROR


def test_detuning_at_rise_against_a_v_shaped_closed_form():
    d = np.linspace(-0.1, 0.1, 21)
    peaks = 2.0 * (1.0 + np.where(d < 0.0, 8.0, 4.0) * np.abs(d))   # rise 8 |d| / 4 |d|
    assert detuning_at_rise(d, peaks, 0.10) == pytest.approx(0.10 / 8.0)
    assert detuning_at_rise(d[d >= 0], peaks[d >= 0], 0.10) == pytest.approx(0.10 / 4.0)
    assert math.isnan(detuning_at_rise(d, peaks, 5.0))


@pytest.mark.slow
def test_the_default_thresholds_are_the_envelopes_10_and_25_percent_rise():
    d = np.round(np.arange(-0.05, 0.0601, 0.005), 4)
    peaks = detuning_envelope(_scenario(), d)
    options = TmdHealthOptions()
    assert detuning_at_rise(d, peaks, 0.10) == pytest.approx(options.warn_detuning, abs=1e-3)
    assert detuning_at_rise(d, peaks, 0.25) == pytest.approx(options.error_detuning, abs=1e-3)
    # the TMD's whole point: bare deck above 3.5 m/s^2, tuned TMD at the limit, 10 % off far above
    assert peaks[d == 0.0][0] < 1.05 * 3.5 < peaks[d == -0.05][0]


@pytest.mark.slow
def test_the_twin_goes_warn_then_error_as_the_tmd_detunes_over_a_campaign():
    scenario = _scenario()
    check_tracked_scenario(scenario)
    factors = [1.0, 1.0, 1.0, 0.98, 0.98, 0.98, 0.95, 0.95, 0.95, 0.95]
    names = ['A1', 'A3', 'A5', 'A8', 'A10', 'A2', 'A4', 'A6', 'A7', 'A9']
    speeds_kmh = [280, 300, 260, 310, 290, 270, 300, 250, 320, 280]
    sensor = SensorModel(200.0, 0.02, sample_jitter_s=2e-5, clock_offset_s=0.012,
                         dropout_fraction=0.01)
    passages = emulate_tmd_campaign(scenario, [hslm_a(n) for n in names],
                                    [v / 3.6 for v in speeds_kmh], factors, sensor, seed=5)
    twin = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    levels = []
    for passage in passages:
        result = twin.process(PassageData(passage.pulses_s, passage.time_s,
                                          passage.acceleration_m_per_s2, passage.time_s[-1]))
        assert result.fit.method == 'two-mode (TMD)'
        assert result.assessment is None
        levels.append(result.health.level)
    assert levels[:3] == ['OK'] * 3
    assert 'WARN' in levels[3:6]
    assert levels[-1] == 'ERROR'
    final = twin.tmd_health.state()
    assert abs(final.frequency_ratio - 0.95) < 3.0 * final.frequency_ratio_sigma + 0.005
    compliance = twin.compliance()
    assert compliance is not None and compliance.worst_peak_m_per_s2 > 3.5


def test_a_tmd_scenario_is_tracked_but_not_with_the_joint_estimator():
    scenario = _scenario()
    check_tracked_scenario(scenario)
    twin = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    assert twin.health is twin.tmd_health and twin.health.state().level == 'STALE'
    assert twin.compliance() is None
    # a passage without a train is refused; its health is a HealthState like a VED twin's
    result = twin.process(PassageData((np.zeros(0), np.zeros(0)), np.arange(0.0, 5.0, 0.005),
                                      np.zeros(1000), 5.0))
    assert isinstance(result.health, HealthState) and result.health.level == 'STALE'
    assert result.fit.status == NOT_IDENTIFIED and result.tmd is None
    with pytest.raises(ValueError, match='two-mode free decay'):
        Twin(scenario, TwinSettings(DEFAULT_DETECTORS, estimator='joint'))
    veds = Twin(paper_scenario('paper_bridge_1', with_dampers=True),
                TwinSettings(DEFAULT_DETECTORS))
    assert veds.tmd_health is None


@pytest.mark.slow
def test_a_deck_with_veds_and_a_tmd_tracks_both():
    host = paper_scenario('paper_bridge_1', True, 'consistent', 1, True)
    scenario = replace(host, tmd=TunedMassDamper(0.5 * host.bridge.span_m, mass_ratio=0.02))
    factors = [1.0, 1.0, 0.95, 0.95]
    passages = emulate_tmd_campaign(scenario, [hslm_a('A8')] * 4, [270 / 3.6] * 4, factors,
                                    SensorModel(200.0, 0.02), seed=3)
    twin = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    assert twin.health is not twin.tmd_health
    deck = host.modal_system()          # the VEDs are intact: the deck alone is the host
    xi_host = deck.damping_n_s_per_m[0, 0] / (2.0 * math.sqrt(deck.stiffness_n_per_m[0, 0]
                                                              * deck.mass_kg[0]))
    for passage, factor in zip(passages, factors):
        result = twin.process(PassageData(passage.pulses_s, passage.time_s,
                                          passage.acceleration_m_per_s2, passage.time_s[-1]))
        tmd, fit = result.tmd, result.fit
        assert tmd.status == IDENTIFIED, tmd.reason
        assert abs(tmd.frequency_ratio - factor) < 3.0 * tmd.frequency_ratio_sigma
        assert abs(fit.total_damping_ratio - xi_host) < 3.0 * fit.total_damping_sigma
        assert 'added damping lost' in result.health.message
        assert 'TMD detuned' in result.health.message
        levels = {'OK': 0, 'WARN': 1, 'ERROR': 2}
        assert levels[result.health.level] >= levels[result.tmd_health.level]
