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

"""The independent emulator of the twin's tests (bench/independent_beam.py) against solve_ivp."""

import math

from bench.independent_beam import beam, midspan_acceleration
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ved_bridge_sim.physics.trains import hslm_a

pytestmark = pytest.mark.slow


def _integrated(deck, train, speed, t):
    """Integrate the modal equations numerically (RK45, tight tolerances)."""
    offsets, loads = np.asarray(train.axle_offsets_m), np.asarray(train.axle_loads_n)
    total = np.zeros_like(t)
    for mode in deck.modes:
        omega, xi = 2 * math.pi * mode.frequency_hz, mode.damping_ratio

        def force(tt):
            x = speed * tt - offsets
            on = (x >= 0.0) & (x <= deck.span_m)
            return float(np.sum(loads[on] * np.sin(mode.number * math.pi * x[on] / deck.span_m)))

        def rhs(tt, y):
            return [y[1], force(tt) / deck.modal_mass_kg - 2 * xi * omega * y[1]
                    - omega ** 2 * y[0]]

        sol = solve_ivp(rhs, (t[0], t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-14,
                        max_step=0.2 / mode.frequency_hz)
        acc = np.array([rhs(tt, y)[1] for tt, y in zip(sol.t, sol.y.T)])
        total += math.sin(mode.number * math.pi / 2) * acc
    return total


def test_closed_form_equals_the_integrated_modal_equations():
    deck = beam(30.0, 25000.0, 3.2, 0.06, ((2, 4.0, 0.02), (3, 9.0, 0.02)))
    train = hslm_a('A1')
    speed = 250 / 3.6
    t = np.linspace(-0.5, 6.0, 1301)
    exact = midspan_acceleration(deck, train, speed, t)
    reference = _integrated(deck, train, speed, t)
    assert np.abs(exact - reference).max() < 1e-5 * np.abs(reference).max()
    # mode 3 is in the mid-span response (mode 2 has a node there)
    one = midspan_acceleration(beam(30.0, 25000.0, 3.2, 0.06), train, speed, t)
    assert np.abs(exact - one).max() > 0.05 * np.abs(one).max()
