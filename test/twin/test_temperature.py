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

"""The emulator's temperature campaign (Eq 3, the caller's coefficients) and the twin on it."""

import math
import subprocess
import sys

import pytest

from ved_bridge_sim.physics.dampers import EXAMPLE_EQ3_NOT_PUBLISHED
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.trains import hslm_a
from ved_bridge_sim.twin.emulator import (changed_scenario, DEFAULT_DETECTORS, emulate_campaign,
                                          SensorModel)
from ved_bridge_sim.twin.identification import IDENTIFIED
from ved_bridge_sim.twin.measured_csv import read_measured_csv
from ved_bridge_sim.twin.twin import split_passages, Twin, TwinSettings


def _eq3_storage_modulus_pa(temperature_c):
    # Eq 3 at W = 0 with the documented example: A0 = 0.5 MPa, mu = 2.152 / 0.5 - 1 = 3.304,
    # beta nu = 0.05 /K, T0 = 20 C: G_E = A0 (1 + mu exp(-beta nu (T - T0)))
    return 0.5e6 * (1.0 + 3.304 * math.exp(-0.05 * (temperature_c - 20.0)))


@pytest.mark.parametrize('temperature_c', [0.0, 20.0, 30.0, 40.0])
def test_changed_scenario_g_e_is_eq3_closed_form(temperature_c):
    scenario = paper_scenario('paper_bridge_1')
    changed = changed_scenario(scenario, eq3=EXAMPLE_EQ3_NOT_PUBLISHED,
                               temperature_c=temperature_c)
    material = changed.retrofit.material
    assert material.storage_modulus_pa == pytest.approx(_eq3_storage_modulus_pa(temperature_c),
                                                        rel=1e-12)
    # G_C = eta G_E (Eq 3), eta and alpha kept
    assert material.loss_modulus == pytest.approx(
        scenario.retrofit.material.loss_factor * material.storage_modulus_pa, rel=1e-12)
    assert material.fractional_order == scenario.retrofit.material.fractional_order


def test_example_law_gives_the_papers_modulus_at_20_c():
    # the paper's G_E = 2.152 MPa at T0; docs/FRACTIONAL.md: 1.108 MPa at 40 C
    assert EXAMPLE_EQ3_NOT_PUBLISHED.storage_modulus_pa(0.0, 20.0) == pytest.approx(2.152e6)
    assert EXAMPLE_EQ3_NOT_PUBLISHED.storage_modulus_pa(0.0, 40.0) == pytest.approx(1.108e6,
                                                                                    abs=5e2)


def test_twin_follows_eq8_through_a_temperature_campaign():
    scenario = paper_scenario('paper_bridge_1')
    temperatures = [20.0, 30.0, 40.0, 30.0]
    passages = emulate_campaign(scenario, [hslm_a('A8')] * 4, [250 / 3.6] * 4, [1.0] * 4,
                                SensorModel(1000.0, 0.01, dropout_fraction=0.01), seed=3,
                                temperatures_c=temperatures, eq3=EXAMPLE_EQ3_NOT_PUBLISHED)
    design = scenario.modal_system()
    xi_b = scenario.bridge.damping_ratio
    twin = Twin(scenario, TwinSettings(DEFAULT_DETECTORS, measure_clock_offset=False))
    for passage, temperature in zip(passages, temperatures):
        g_e = _eq3_storage_modulus_pa(temperature)
        assert passage.temperature_c == temperature
        assert passage.storage_modulus_pa == pytest.approx(g_e, rel=1e-12)
        # Eq 8-10 (paper preset: Omega = omega_b, no damper stiffness): the added damping is
        # proportional to G_C = eta G_E, so xi_T = xi_b + (xi_T,20 - xi_b) G_E(T) / G_E(20)
        expected = xi_b + (design.total_damping_ratio - xi_b) * g_e / 2.152e6
        assert passage.total_damping_ratio == pytest.approx(expected, rel=1e-9)
        data = split_passages(passage.pulses_s, passage.time_s, passage.acceleration_m_per_s2)
        fit = twin.process(data[0]).fit
        assert fit.status == IDENTIFIED, fit.reason
        assert abs(fit.total_damping_ratio - expected) < 3.0 * fit.total_damping_sigma
        assert fit.total_damping_sigma < 0.02 * expected
    assert passages[2].total_damping_ratio < 0.7 * passages[0].total_damping_ratio


def test_a_temperature_campaign_needs_the_coefficients():
    scenario = paper_scenario('paper_bridge_1')
    args = (scenario, [hslm_a('A8')] * 2, [70.0] * 2, [1.0] * 2, SensorModel(), 1)
    with pytest.raises(ValueError, match='no default Eq 3 law'):
        emulate_campaign(*args, temperatures_c=[20.0, 40.0])
    with pytest.raises(ValueError, match='temperatures_c needs one entry a passage'):
        emulate_campaign(*args, temperatures_c=[20.0], eq3=EXAMPLE_EQ3_NOT_PUBLISHED)
    with pytest.raises(ValueError, match=r'temperatures_c must be in \[-60, 120\]'):
        emulate_campaign(*args, temperatures_c=[20.0, math.nan],
                         eq3=EXAMPLE_EQ3_NOT_PUBLISHED)


@pytest.mark.processes
@pytest.mark.slow
def test_demo_twin_softens_by_temperature_and_says_the_law_is_an_example(tmp_path):
    result = subprocess.run(
        [sys.executable, '-m', 'ved_bridge_sim.cli', 'demo', '--twin', '--no-ros', '--passages',
         '4', '--temperature-c', '20', '40', '--no-plots', '-o', str(tmp_path)],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert 'EXAMPLE law' in result.stdout and 'not a published material' in result.stdout
    rows = [line.split() for line in result.stdout.splitlines() if line[:3].strip().isdigit()]
    assert [float(r[3]) for r in rows] == pytest.approx([20.0, 26.667, 33.333, 40.0], abs=0.05)
    data = read_measured_csv(tmp_path / 'twin_demo_measured.csv')
    scenario = paper_scenario('paper_bridge_1')
    xi_b = scenario.bridge.damping_ratio
    added = scenario.modal_system().total_damping_ratio - xi_b
    assert data.truth[4][1] == pytest.approx(
        xi_b + added * _eq3_storage_modulus_pa(40.0) / 2.152e6, rel=1e-6)
    bad = subprocess.run(
        [sys.executable, '-m', 'ved_bridge_sim.cli', 'demo', '--twin', '--no-ros',
         '--temperature-c', '20', '400', '-o', str(tmp_path)], capture_output=True, text=True,
        timeout=120)
    assert bad.returncode != 0
    assert '--temperature-c needs two temperatures' in bad.stderr
    # over the ROS graph the emulator node has no temperature law: refused, not ignored
    graph = subprocess.run(
        [sys.executable, '-m', 'ved_bridge_sim.cli', 'demo', '--twin', '--temperature-c', '20',
         '40', '-o', str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert graph.returncode == 2 and graph.stderr.count('\n') == 1, graph.stderr
    assert '--temperature-c runs the library twin only: add --no-ros' in graph.stderr
