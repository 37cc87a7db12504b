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

"""A viaduct of spans against the spans run apart, a hand-computed entry time, a closed form."""

import math

import numpy as np
import pytest

from ved_bridge_sim.physics import solver
from ved_bridge_sim.physics.bridge import PAPER_BRIDGE_1, PAPER_BRIDGE_2
from ved_bridge_sim.physics.scenario import (load_scenario, paper_scenario, Scenario,
                                             scenario_from_mapping)
from ved_bridge_sim.physics.trains import hslm_a, Train
from ved_bridge_sim.physics.viaduct import (Viaduct, viaduct_envelope, viaduct_peaks,
                                            viaduct_time_histories)

SPEED_M_PER_S = 79.6


def three_spans() -> Viaduct:
    return Viaduct((paper_scenario('paper_bridge_1', True, 'paper'),
                    paper_scenario('paper_bridge_2', False),
                    paper_scenario('paper_bridge_1', False, n_modes=3)), (0.5, 1.25))


def test_starts_are_the_spans_and_gaps_added_by_hand():
    viaduct = three_spans()
    # 30 m + 0.5 m, then 9.7 m + 1.25 m: spans 2 and 3 start at 30.5 m and 41.45 m
    assert viaduct.starts_m == pytest.approx((0.0, 30.5, 41.45), abs=1e-12)
    assert viaduct.length_m == pytest.approx(71.45, abs=1e-12)
    assert viaduct.entry_delay_s(3, 50.0) == pytest.approx(41.45 / 50.0, abs=1e-15)


def test_each_span_equals_that_span_run_apart():
    viaduct = three_spans()
    train = hslm_a('A3')
    peaks = viaduct_peaks(viaduct, train, SPEED_M_PER_S)
    t = np.linspace(0.0, 6.0, 3001)
    histories = viaduct_time_histories(viaduct, train, SPEED_M_PER_S, t)
    for span, start, p, h in zip(viaduct.spans, viaduct.starts_m, peaks, histories):
        alone = solver.passage_peaks(span.solver_system(), train, SPEED_M_PER_S)
        delay = start / SPEED_M_PER_S
        assert p.peak_acceleration_m_per_s2 == pytest.approx(alone.peak_acceleration_m_per_s2,
                                                             rel=1e-12)
        assert p.peak_displacement_m == pytest.approx(alone.peak_displacement_m, rel=1e-12)
        assert p.time_of_peak_acceleration_s == pytest.approx(
            alone.time_of_peak_acceleration_s + delay, abs=1e-12)
        assert p.time_of_peak_displacement_s == pytest.approx(
            alone.time_of_peak_displacement_s + delay, abs=1e-12)
        apart = solver.time_history(span.solver_system(), train, SPEED_M_PER_S, t - delay)
        scale_a = np.max(np.abs(apart.acceleration_m_per_s2))
        scale_w = np.max(np.abs(apart.displacement_m))
        assert np.max(np.abs(h.acceleration_m_per_s2 - apart.acceleration_m_per_s2)) <= \
            1e-12 * scale_a
        assert np.max(np.abs(h.displacement_m - apart.displacement_m)) <= 1e-12 * scale_w
        assert h.last_exit_time_s == pytest.approx(apart.last_exit_time_s + delay, abs=1e-12)


def test_third_span_follows_the_closed_form_from_its_entry_time():
    # span 3 (undamped, one mode) starts 9.7 m + 2 m + 9.7 m + 3 m = 24.4 m in: at 50 m/s the
    # single load reaches it at t3 = 0.488 s. For 0 < tau = t - t3 < L / v,
    # q(tau) = P / (K (1 - r^2)) (sin W tau - r sin w tau), W = pi v / L, r = W / w
    bare = PAPER_BRIDGE_1.with_damping_ratio(0.0)
    viaduct = Viaduct((Scenario(PAPER_BRIDGE_2), Scenario(PAPER_BRIDGE_2), Scenario(bare)),
                      (2.0, 3.0))
    speed, load = 50.0, 1.0e5
    t3 = 0.488
    assert viaduct.entry_delay_s(3, speed) == pytest.approx(t3, abs=1e-15)
    tau = np.linspace(0.0, bare.span_m / speed, 1001)
    before = np.linspace(0.0, t3, 50, endpoint=False)
    h = viaduct_time_histories(viaduct, Train('one', [0.0], [load]), speed,
                               np.concatenate([before, t3 + tau]))[2]
    assert np.all(h.displacement_m[:before.size] == 0.0)
    big_w, w = math.pi * speed / bare.span_m, bare.circular_frequency_rad_per_s(1)
    r = big_w / w
    exact = load / (bare.modal_stiffness_n_per_m(1) * (1 - r**2)) * (
        np.sin(big_w * tau) - r * np.sin(w * tau))
    assert np.max(np.abs(h.displacement_m[before.size:] - exact)) < 1e-9 * np.max(np.abs(exact))


def test_envelope_per_span_is_the_span_alone():
    viaduct = three_spans()
    trains = [hslm_a('A1'), hslm_a('A8')]
    speeds = np.array([60.0, 79.6, 95.0])
    env = viaduct_envelope(viaduct, trains, speeds)
    for k, (span, start) in enumerate(zip(viaduct.spans, viaduct.starts_m)):
        alone = solver.batch_peaks(span.solver_system(), trains, speeds)
        np.testing.assert_allclose(env.spans[k].peak_acceleration_m_per_s2,
                                   alone.peak_acceleration_m_per_s2, rtol=1e-12)
        np.testing.assert_allclose(env.spans[k].time_of_peak_displacement_s,
                                   alone.time_of_peak_displacement_s + start / speeds,
                                   rtol=0, atol=1e-12)
    worst = np.max([p.peak_acceleration_m_per_s2.max(axis=0) for p in env.spans], axis=0)
    np.testing.assert_array_equal(env.peak_acceleration_m_per_s2, worst)
    for s, k in enumerate(env.governing_span):
        assert env.spans[k - 1].peak_acceleration_m_per_s2[:, s].max() == worst[s]


def test_viaduct_refuses_wrong_gaps():
    spans = three_spans().spans
    with pytest.raises(ValueError, match='gaps_m must hold 2'):
        Viaduct(spans, (0.5,))
    with pytest.raises(ValueError, match='gaps_m'):
        Viaduct(spans, (0.5, -1.0))
    assert Viaduct(spans[:2]).gaps_m == (0.0,)


def test_scenario_viaduct_section():
    scenario = load_scenario('config/viaduct_three_spans.yaml')
    names = [s.bridge.name for s in scenario.spans]
    assert names == ['paper_bridge_1', 'paper_bridge_2', 'paper_bridge_1']
    assert [s.retrofit is not None for s in scenario.spans] == [True, False, False]
    assert scenario.span_starts_m == pytest.approx((0.0, 30.5, 30.5 + 9.7 + 0.5), abs=1e-12)
    # span 1 is the scenario itself (with the viaduct): every single-span reader sees span 1
    assert scenario.bridge == scenario.spans[0].bridge
    assert scenario.spans[0].retrofit == paper_scenario('paper_bridge_1', True, 'paper').retrofit


def test_single_span_scenario_is_unchanged():
    scenario = load_scenario('config/bridge_1_veds.yaml')
    assert scenario.viaduct is None
    assert scenario.spans == (scenario,) and scenario.span_starts_m == (0.0,)


@pytest.mark.parametrize('mapping, message', [
    ({'bridge': 'paper_bridge_1', 'viaduct': {'spans': ['paper_bridge_1']}}, 'bridge is per'),
    ({'viaduct': {'spans': ['paper_bridge_1', 'paper_bridge_2'], 'gaps_m': []}},
     'gaps_m must be a list of 1'),
    ({'viaduct': {'spans': []}}, 'spans must be a list'),
    ({'viaduct': {'spans': [{'brige': 'paper_bridge_1'}]}}, 'bridge'),
    ({'viaduct': {'spans': ['paper_bridge_9']}}, r'spans\[0\]'),
])
def test_scenario_viaduct_refusals(mapping, message):
    with pytest.raises(ValueError, match=message):
        scenario_from_mapping(mapping, 'test')


def test_offline_commands_refuse_a_viaduct_rather_than_judge_span_1():
    import argparse

    from ved_bridge_sim.analysis.commands.common import add_scenario_arguments, scenario_from_args

    parser = argparse.ArgumentParser()
    add_scenario_arguments(parser)
    args = parser.parse_args(['--bridge', 'viaduct_three_spans.yaml'])
    with pytest.raises(ValueError, match='a viaduct of 3 spans: the offline commands take one'):
        scenario_from_args(args)
    one = scenario_from_args(parser.parse_args(['--bridge', 'bridge_1_veds.yaml']))
    assert one.scenario.viaduct is None
