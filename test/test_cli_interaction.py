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
``ved-bridge passage/sweep --interaction`` and a scenario's vehicle section, end to end.

The resonance comparison with EN 1991-2's Delta zeta (analysis/interaction_comparison.py).
"""

import csv
import json
import math
import subprocess
import sys

import pytest

from ved_bridge_sim import cli
from ved_bridge_sim.analysis.interaction_comparison import resonance_comparison
from ved_bridge_sim.physics import eurocode
from ved_bridge_sim.physics.interaction import interaction_passage
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.trains import hslm_a


def test_passage_with_interaction_writes_its_peaks_and_comfort(tmp_path, capsys):
    assert cli.main(['passage', '--bridge', 'paper_bridge_2', '--no-dampers', '--train', 'A2',
                     '--speed-kmh', '219.2', '--interaction', '--no-plots',
                     '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    stem = 'passage_paper_bridge_2_HSLM-A2_219.2kmh'
    data = json.loads((tmp_path / f'{stem}.json').read_text())
    coupled = data['interaction']
    system = paper_scenario('paper_bridge_2', with_dampers=False).modal_system()
    direct = interaction_passage(system, hslm_a('A2'), 219.2 / 3.6)
    assert coupled['peak_acceleration_m_per_s2'] == pytest.approx(
        direct.peak_acceleration_m_per_s2, rel=1e-12)
    assert coupled['vehicle']['name'] == 'ice3' and coupled['method'] == 'DOP853'
    assert coupled['comfort_level'] == 'very_good'
    # Figure A2.3 at 9.7 m, 219.2 km/h: L/delta = 0.7 x 1192 (test/physics/test_comfort.py)
    assert coupled['deflection_comfort']['required_span_to_deflection'] == pytest.approx(834.4)
    assert 'car-body acceleration' in out and 'deflection comfort (very_good, Figure A2.3): pass'\
        in out
    with (tmp_path / f'{stem}_interaction.csv').open() as stream:
        rows = list(csv.DictReader(stream))
    assert max(abs(float(r['acceleration_m_per_s2'])) for r in rows) == pytest.approx(
        direct.peak_acceleration_m_per_s2, rel=1e-3)          # samples vs refined peak


def test_scenario_vehicle_section_turns_interaction_on(tmp_path, capsys):
    scenario = tmp_path / 'vbi.yaml'
    scenario.write_text('bridge: paper_bridge_1\nvehicle: {model: moving_force}\n')
    assert cli.main(['passage', '--bridge', str(scenario), '--no-dampers', '--train', 'A8',
                     '--speed-kmh', '286.5', '--no-plots', '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'interaction (moving_force' in out
    assert 'car-body acceleration: not computed' in out
    assert 'n/a (Figure A2.3 not read above 220 km/h)' in out
    data = json.loads((tmp_path / 'passage_paper_bridge_1_HSLM-A8_286.5kmh.json').read_text())
    # the massless vehicle is the exact solution
    assert data['interaction']['peak_acceleration_m_per_s2'] == pytest.approx(
        data['peaks']['peak_acceleration_m_per_s2'], rel=1e-5)


def test_the_shipped_interaction_scenario_is_found_in_config():
    from ved_bridge_sim.config_files import resolve_config_file
    from ved_bridge_sim.physics.interaction import ICE3_COACH
    from ved_bridge_sim.physics.scenario import load_scenario

    scenario = load_scenario(resolve_config_file('interaction_bridge_2.yaml', 'scenario file'))
    assert scenario.vehicle == ICE3_COACH and scenario.bridge.name == 'paper_bridge_2'


@pytest.mark.parametrize('argv, message', [
    (['passage', '--speed-kmh', '200', '--vehicle', 'ice3'], '--vehicle applies with'),
    (['passage', '--speed-kmh', '200', '--vehicle', 'tgv', '--interaction'], 'invalid choice'),
    (['passage', '--speed-kmh', '200', '--interaction', '--model', 'fractional'],
     'interaction needs the linearised damper model'),
    (['sweep', '--interaction', '--step-kmh', '0.5'],
     '--interaction: 10 trains x 641 speeds (+ refinement) is 6520 passages (about 5 ms each '
     'compiled, 0.5 s on scipy); the limit is 4000'),
])
def test_bad_interaction_options_are_one_line(argv, message, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


@pytest.mark.slow
def test_sweep_with_interaction_reports_comfort_beside_the_deck_verdict(tmp_path, capsys):
    assert cli.main(['sweep', '--bridge', 'paper_bridge_2', '--no-dampers', '--train', 'A2',
                     '--min-kmh', '214', '--max-kmh', '222', '--step-kmh', '4',
                     '--refine-step-kmh', '1', '--interaction', '--quiet',
                     '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'time per envelope:' in out and 'with interaction' in out
    line = next(x for x in out.splitlines() if x.startswith('HSLM-A2') and 'very_good' in x)
    assert 'FAIL (acceleration)' in line and line.rstrip().endswith('pass')
    data = json.loads((tmp_path / 'sweep_paper_bridge_2_bare.json').read_text())
    coupled = data['interaction']
    assert coupled['passages'] == 3 + 3        # 214, 218, 222, then +-1 km/h around the max
    acc = [m for m in coupled['maxima'] if m['quantity'] == 'acceleration'][0]
    system = paper_scenario('paper_bridge_2', with_dampers=False).modal_system()
    again = interaction_passage(system, hslm_a('A2'), acc['speed_kmh'] / 3.6)
    assert acc['value'] == pytest.approx(again.peak_acceleration_m_per_s2, rel=1e-12)
    assert coupled['comfort'][0]['level'] == 'very_good'
    with (tmp_path / 'sweep_paper_bridge_2_bare_interaction.csv').open() as stream:
        assert len(list(csv.DictReader(stream))) == 3
    assert (tmp_path / 'sweep_paper_bridge_2_bare_acceleration.png').stat().st_size > 10_000


@pytest.mark.slow
def test_resonance_comparison_of_bridge_2():
    # +-1 % at 1 km/h, then 0.5 km/h around the maximum (the bench runs +-3 %, 0.5, 0.1)
    row = resonance_comparison('paper_bridge_2', 'A2', 219.2, window=0.01, step_kmh=1.0,
                               refine_kmh=0.5)
    # EN 1991-2 Figure 6.15 at 9.7 m: 0.31 % (shared/reference/EUROCODE.md section 2)
    assert row.additional_damping_ratio == pytest.approx(
        eurocode.additional_damping_ratio(9.7)) and 100 * row.additional_damping_ratio == \
        pytest.approx(0.31, abs=0.006)
    system = paper_scenario('paper_bridge_2', with_dampers=False).modal_system()
    exact = passage_peaks(system, hslm_a('A2'), row.moving_force_speed_kmh / 3.6)
    assert row.moving_force_m_per_s2 == pytest.approx(exact.peak_acceleration_m_per_s2,
                                                      rel=1e-12)
    # more damping lowers the resonant peak; so does interaction (by 9.9 % at +-3 %)
    assert row.delta_zeta_m_per_s2 < row.moving_force_m_per_s2
    assert row.interaction_m_per_s2 < 0.95 * row.moving_force_m_per_s2
    assert row.interaction_speed_kmh < row.moving_force_speed_kmh     # the added mass
    assert not math.isnan(row.body_acceleration_m_per_s2)


@pytest.mark.processes
def test_a_vehicle_with_a_load_distribution_is_refused_in_one_line(tmp_path):
    # the wheels are point contacts: spread loads and interaction do not combine silently
    from ved_bridge_sim.physics.scenario import scenario_from_mapping

    data = {'bridge': 'paper_bridge_2', 'damping': {'source': 'given'}, 'dampers': None,
            'solver': {'n_modes': 1, 'model': 'linearised'}, 'vehicle': {'model': 'ice3'},
            'track': {'load_distribution': 'sleepers', 'sleeper_spacing_m': 0.6}}
    with pytest.raises(ValueError) as caught:
        scenario_from_mapping(data, 'deck.yaml')
    assert str(caught.value) == (
        'deck.yaml: vehicle needs track.load_distribution none (the interaction model has '
        "point wheel contacts), got 'sleepers'")
    scenario_from_mapping(dict(data, track={'load_distribution': 'none'}), 'deck.yaml')
    done = subprocess.run(
        [sys.executable, '-m', 'ved_bridge_sim.cli', 'passage', '--bridge', 'paper_bridge_2',
         '--no-dampers', '--train', 'A2', '--speed-kmh', '219.2', '--interaction',
         '--load-distribution', 'sleepers', '--out', str(tmp_path)],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stderr.count('\n') == 1, done.stderr
    assert '--interaction needs point axle loads' in done.stderr
    assert 'got --load-distribution sleepers' in done.stderr
