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
Table 6 (every HSLM-A train at its associated critical speed) against our exact response.

"Associated critical speed": the largest peak within +-5 % of v_i = n0 D / i, i = 1 for bridge 1
and i = 4 for bridge 2 (the orders of the paper's 286.5 and 220 km/h); see analysis.reproduce.
"""

import pytest

from ved_bridge_sim.analysis import reproduce

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def cells():
    return {c.row: c for c in reproduce.table_6('paper')}


def test_the_design_trains_match(cells):
    assert abs(cells['bridge 1, before, HSLM-A8'].relative_error) < 0.01
    assert abs(cells['bridge 1, with 4 VEDs, HSLM-A8'].relative_error) < 0.01
    assert abs(cells['bridge 2, before, HSLM-A2'].relative_error) < 0.01
    assert abs(cells['bridge 2, with 4 VEDs, HSLM-A2'].relative_error) < 0.01


def test_bridge_1_resonant_trains_match(cells):
    # The trains with a strong first resonance (A1, A5-A10, peaks above 3 m/s^2 bare) are within
    # 4 %; A10 (-3.8 %) is the paper's own worst train. A2-A4 are near a cancellation of the
    # first mode (L / D close to 1.5 for A3: D = 20 m, L = 30 m), where the peak is small and
    # changes steeply with speed and with the bogie spacing d; we allow 30 % there.
    for k in (1, 5, 6, 7, 8, 9, 10):
        assert abs(cells[f'bridge 1, before, HSLM-A{k}'].relative_error) < 0.04
    for k in (2, 3, 4):
        assert abs(cells[f'bridge 1, before, HSLM-A{k}'].relative_error) < 0.30
    # With VEDs the ordering of the paper holds: A10 is the worst, A9 and A10 fail 3.5 m/s^2.
    with_veds = {k: cells[f'bridge 1, with 4 VEDs, HSLM-A{k}'].ours for k in range(1, 11)}
    assert max(with_veds, key=with_veds.get) == 10
    assert with_veds[9] > 3.5 and with_veds[10] > 3.5 and with_veds[8] < 3.5


def test_bridge_2_claim_that_all_trains_pass_holds_only_near_v_4(cells):
    # Near v_4 every train passes 3.5 m/s^2 with VEDs except the long-coach trains, as the paper
    # says for A1-A8; A9 and A10 are 3.7 and 4.2 against the paper's 1.95 and 2.50 (there is no
    # clear v_4 peak for D = 26, 27 m: the maximum of the window sits on the rise towards v_3).
    for k in range(1, 9):
        assert cells[f'bridge 2, with 4 VEDs, HSLM-A{k}'].ours < 3.5
    # Over the whole 100-420 km/h sweep the retrofitted bridge 2 fails badly (A1 about
    # 13.8 m/s^2 near 416 km/h, the v_2 resonance): the paper's "all the HSLM train loads
    # pass after retrofitting" holds only below about 300 km/h.
    note = cells['bridge 2, with 4 VEDs, HSLM-A1'].note
    envelope_value = float(note.split('envelope 100-420 km/h: ')[1].split(' m/s^2')[0])
    assert envelope_value > 10.0
