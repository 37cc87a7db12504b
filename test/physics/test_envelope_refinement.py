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

"""The envelope's refinement in one batch of cases against one batch per train and quantity."""

import numpy as np
import pytest

from ved_bridge_sim.physics import kernels, solver, sweep
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.trains import hslm_a_trains, Train
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S

FIELDS = {'acceleration': ('peak_acceleration_m_per_s2', 'time_of_peak_acceleration_s',
                           'displacement_at_peak_acceleration_m'),
          'displacement': ('peak_displacement_m', 'time_of_peak_displacement_s',
                           'acceleration_at_peak_displacement_m_per_s2')}


def _one_batch_each(system, trains, speeds_kmh, step_kmh, backend):
    """Return the envelope's maxima as before: a grid, then one batch per train and quantity."""
    grid = solver.batch_peaks(system, trains, speeds_kmh / KMH_PER_M_PER_S, backend)
    maxima = []
    for k, train in enumerate(trains):
        for quantity, names in FIELDS.items():
            j = int(np.argmax(getattr(grid, names[0])[k]))
            best = (speeds_kmh[j], *(getattr(grid, n)[k, j] for n in names))
            fine = np.arange(speeds_kmh[j] - sweep.REFINE_HALF_WIDTH_KMH,
                             speeds_kmh[j] + sweep.REFINE_HALF_WIDTH_KMH + 0.5 * step_kmh,
                             step_kmh)
            fine = fine[(fine >= speeds_kmh.min()) & (fine <= speeds_kmh.max())]
            local = solver.batch_peaks(system, [train], fine / KMH_PER_M_PER_S, backend)
            i = int(np.argmax(getattr(local, names[0])[0]))
            if getattr(local, names[0])[0, i] > best[1]:
                best = (fine[i], *(getattr(local, n)[0, i] for n in names))
            maxima.append((train.name, quantity, *best))
    return maxima


def _random_trains(rng, count):
    trains = []
    for n in range(count):
        axles = int(rng.integers(2, 30))
        offsets = np.cumsum(np.concatenate([[0.0], rng.uniform(2.0, 20.0, axles - 1)]))
        trains.append(Train(f'R{n}', offsets, rng.uniform(5e4, 2e5, axles)))
    return trains


@pytest.mark.parametrize('seed', [0, 1])
def test_refinement_in_one_batch_equals_one_batch_per_train_and_quantity(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    system = paper_scenario('paper_bridge_1' if seed == 0 else 'paper_bridge_2',
                            True).modal_system()
    trains = _random_trains(rng, 4) + list(rng.choice(hslm_a_trains(), 2, replace=False))
    speeds_kmh = np.arange(rng.uniform(100.0, 150.0), rng.uniform(250.0, 330.0), 3.0)
    step_kmh = float(rng.choice([0.1, 0.25]))
    for backend in ('numba', 'numpy'):
        monkeypatch.setattr(kernels, 'DEFAULT_BACKEND', backend)
        result = sweep.envelope(system, trains, speeds_kmh, step_kmh)
        before = _one_batch_each(system, trains, speeds_kmh, step_kmh, backend)
        assert len(before) == len(result.maxima)
        for old, new in zip(before, result.maxima):
            assert (old[0], old[1]) == (new.train, new.quantity)
            assert new.speed_kmh == pytest.approx(old[2], abs=1e-9)
            for a, b in zip(old[3:], (new.value, new.time_s, new.companion_value)):
                assert b == pytest.approx(a, rel=1e-12, abs=1e-12 * abs(old[3]))


def test_case_peaks_equal_batch_peaks_case_by_case():
    rng = np.random.default_rng(7)
    system = paper_scenario('paper_bridge_1', True).modal_system()
    trains = _random_trains(rng, 3)
    index = rng.integers(0, len(trains), 40)
    speeds = rng.uniform(20.0, 110.0, index.size)
    speeds[5] = speeds[4]                                  # a speed shared by two cases
    for backend in ('numba', 'numpy'):
        peaks = solver.case_peaks(system, trains, index, speeds, backend)
        for c in range(index.size):
            one = solver.batch_peaks(system, [trains[index[c]]], speeds[c:c + 1], backend)
            scale = {'acceleration': one.peak_acceleration_m_per_s2[0, 0],
                     'displacement': one.peak_displacement_m[0, 0], 'time': 1.0}
            for name in solver.Peaks.__annotations__:
                unit = ('displacement' if name.endswith('_m') else 'acceleration'
                        if name.endswith('_per_s2') else 'time')
                assert getattr(peaks, name)[c] == pytest.approx(
                    getattr(one, name)[0, 0], rel=1e-12, abs=1e-12 * scale[unit]), name
    with pytest.raises(ValueError, match='train_index'):
        solver.case_peaks(system, trains, [0, 3], [30.0, 40.0])


def test_case_peaks_compiled_equal_the_numpy_reference():
    rng = np.random.default_rng(11)
    system = paper_scenario('paper_bridge_2', True).modal_system()
    trains = _random_trains(rng, 5)
    index = rng.integers(0, len(trains), 60)
    speeds = rng.uniform(25.0, 120.0, index.size)
    compiled = solver.case_peaks(system, trains, index, speeds, 'numba')
    reference = solver.case_peaks(system, trains, index, speeds, 'numpy')
    for name in ('peak_acceleration_m_per_s2', 'peak_displacement_m'):
        np.testing.assert_allclose(getattr(compiled, name), getattr(reference, name),
                                   rtol=1e-12)
