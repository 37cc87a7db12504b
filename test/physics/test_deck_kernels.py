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
The compiled deck path (kernels.deck_kernel) against the numpy reference of deck_solver.

Both recursions (forward for decaying, backward for growing exponents) and every sensor's
certified searches are compiled per case; the numpy path computes the same peaks array by
array. Held to each other on random continuous decks, trains and speeds, on an FE export, and
where the growing terms are largest (HSLM-A10 at 420 km/h on 3 x 20 m with 9 modes: there the
certified peak is also checked against a dense evaluation of the exact response).
"""

import numpy as np
import pytest

from ved_bridge_sim.config_files import resolve_config_file
from ved_bridge_sim.physics import deck_solver, kernels
from ved_bridge_sim.physics.continuous_beam import continuous_beam_modes
from ved_bridge_sim.physics.trains import hslm_a

from test_deck_solver import random_train, superposed_history  # noqa: I100 (test helpers)

pytest.importorskip('numba')

PEAKS = ('peak_acceleration_m_per_s2', 'peak_displacement_m')


def random_continuous_deck(rng):
    """Return 2 or 3 unequal spans of 10-35 m, 2-9 modes, three sensors anywhere."""
    spans = rng.uniform(10.0, 35.0, int(rng.integers(2, 4)))
    return continuous_beam_modes(spans, float(10 ** rng.uniform(9.8, 11.0)),
                                 float(rng.uniform(6e3, 2.5e4)),
                                 n_modes=int(rng.integers(2, 10)),
                                 damping_ratio=float(rng.uniform(0.005, 0.04)),
                                 sensor_positions_m=rng.uniform(0.0, spans.sum(), 3))


def assert_same_peaks(compiled, reference):
    """Peaks to 1e-12 relative, their times and the values there to 1e-9 of the largest."""
    for name in PEAKS:
        np.testing.assert_allclose(getattr(compiled, name), getattr(reference, name),
                                   rtol=1e-12)
    for name in ('time_of_peak_acceleration_s', 'time_of_peak_displacement_s',
                 'displacement_at_peak_acceleration_m',
                 'acceleration_at_peak_displacement_m_per_s2'):
        ours, theirs = getattr(compiled, name), getattr(reference, name)
        np.testing.assert_allclose(ours, theirs, atol=1e-9 * np.abs(theirs).max())


@pytest.mark.slow
@pytest.mark.parametrize('seed', range(3))
def test_compiled_deck_equals_numpy_on_random_decks(seed):
    # 2 trains x 90 speeds x 3 sensors = 540 sensor cases: the parallel kernel on a quiet
    # machine (kernels.parallel), the same bits as the serial one (test below)
    rng = np.random.default_rng(100 + seed)
    deck = random_continuous_deck(rng)
    trains = [random_train(rng) for _ in range(2)]
    speeds = rng.uniform(20.0, 117.0, 90)
    before = kernels.fallbacks()
    compiled = deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numba')
    reference = deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numpy')
    assert_same_peaks(compiled, reference)
    assert kernels.fallbacks() == before


def test_compiled_deck_equals_numpy_on_small_batches():
    # the serial kernel (below PARALLEL_MIN_CASES), one train at a time
    rng = np.random.default_rng(11)
    for _ in range(3):
        deck = random_continuous_deck(rng)
        trains = [random_train(rng)]
        speeds = rng.uniform(20.0, 117.0, 4)
        assert_same_peaks(deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numba'),
                          deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numpy'))


def test_growing_terms_at_their_largest():
    # HSLM-A10 (388.5 m, 36 axles) at 420 km/h on 3 x 20 m with 9 modes (to 88.9 Hz): the
    # growing terms exp(+beta v tau) reach exp(beta_9 v dt) over the longest gaps
    deck = continuous_beam_modes([20.0, 20.0, 20.0], 6.0e10, 15000.0, n_modes=9,
                                 damping_ratio=0.01)
    train = hslm_a(10)
    speeds = np.array([300.0, 360.0, 420.0]) / 3.6
    system = deck_solver.DeckSystem(deck)
    exponents, residues, _ = deck_solver.unit_residues(system, speeds)
    growing = exponents.real > 0.0
    assert growing.any(axis=0).sum() == 9 and np.abs(residues[:, :, growing[0]]).max() > 0.0
    gaps = np.diff(deck_solver.deck_events(deck, train).positions_m)
    assert (exponents.real.max() / speeds[-1]) * gaps.max() > 5.0     # e^5 growth and more
    compiled = deck_solver.deck_batch_peaks(deck, [train], speeds, system, backend='numba')
    reference = deck_solver.deck_batch_peaks(deck, [train], speeds, system, backend='numpy')
    assert_same_peaks(compiled, reference)
    # at 420 km/h: the peak is the response's value where reported (an independent
    # superposition of every axle's SDOF response on every piece) and no dense sample is above
    speed = speeds[-1]
    end = (train.length_m + deck.length_m) / speed
    times = np.linspace(0.0, end + deck_solver.free_vibration_duration_s(deck), 1500)
    dense = np.abs(deck_solver.deck_time_history(deck, train, speed, times)
                   .acceleration_m_per_s2)
    for r in range(3):
        peak = compiled.peak_acceleration_m_per_s2[0, -1, r]
        at = superposed_history(deck, train, speed,
                                [compiled.time_of_peak_acceleration_s[0, -1, r]])[0, r]
        assert abs(at) == pytest.approx(peak, rel=1e-9)
        assert dense[:, r].max() <= peak * (1.0 + 1e-12)


def test_fe_export_compiled_equals_numpy():
    # config/fe_export_example: 40 pieces, 41 events per axle
    from ved_bridge_sim.physics.fe_modes import load_fe_modes
    deck = load_fe_modes(resolve_config_file('fe_export_example/deck.yaml')).deck_modes
    trains = [hslm_a(2), hslm_a(9)]
    speeds = np.array([45.0, 80.0, 110.0])
    assert_same_peaks(deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numba'),
                      deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numpy'))


def kernel_arguments(deck, trains, speeds):
    """Return the arguments of kernels.deck_kernel as deck_solver builds them."""
    stacked = deck_solver._stack([deck_solver.deck_events(deck, t) for t in trains])
    return deck_solver.kernel_arguments(deck, deck_solver.DeckSystem(deck), speeds, *stacked)


def test_parallel_and_serial_kernels_give_the_same_bits():
    # each case is computed alone: the threads do not change a bit of the result
    rng = np.random.default_rng(5)
    deck = random_continuous_deck(rng)
    arguments = kernel_arguments(deck, [random_train(rng), random_train(rng)],
                                 rng.uniform(20.0, 117.0, 12))
    parallel = kernels.deck_kernel(*arguments)
    serial = kernels.deck_kernel_serial(*arguments)
    assert np.array_equal(parallel, serial)
    assert np.all(parallel[:, :, 6] == 0.0)


def test_a_case_left_open_is_recomputed_by_numpy(monkeypatch):
    # a case whose proof left an interval open (forced here) is handed to the numpy path,
    # counted, and its result is the reference's
    rng = np.random.default_rng(8)
    deck = random_continuous_deck(rng)
    trains = [random_train(rng), random_train(rng)]
    speeds = rng.uniform(20.0, 117.0, 3)
    serial = kernels.deck_kernel_serial

    def leaves_case_4_open(*arguments):
        out = serial(*arguments)
        out[4, :, :6] = -1.0                 # garbage the fallback must replace
        out[4, 1, 6] = 2.0
        return out

    monkeypatch.setattr(kernels, 'deck_kernel_serial', leaves_case_4_open)
    before = kernels.fallbacks()
    compiled = deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numba')
    assert kernels.fallbacks() == before + 1
    reference = deck_solver.deck_batch_peaks(deck, trains, speeds, backend='numpy')
    for name in compiled.__dataclass_fields__:
        np.testing.assert_allclose(getattr(compiled, name)[1, 1], getattr(reference, name)[1, 1],
                                   rtol=1e-12)
    assert_same_peaks(compiled, reference)


def test_warm_up_holds_the_deck_kernels_a_live_deck_uses():
    # kernels.warm_up (the live nodes' start) compiles the signatures deck_batch_peaks calls:
    # a live deck's passage peaks (one train, one speed, one sensor) and an envelope compile
    # nothing more
    kernels.warm_up()
    before = {k: len(k.signatures) for k in (kernels.deck_kernel, kernels.deck_kernel_serial)}
    assert all(before.values())
    deck = continuous_beam_modes([15.0, 22.0], 3.0e10, 12000.0, n_modes=3,
                                 sensor_positions_m=[7.0])
    from ved_bridge_sim.physics.deck_streaming import deck_passage_peaks
    deck_passage_peaks(deck, hslm_a(4), 70.0)
    arguments = kernel_arguments(deck, [hslm_a(1), hslm_a(2)], np.linspace(30.0, 90.0, 7))
    kernels.deck_kernel(*arguments)
    kernels.deck_kernel_serial(*arguments)
    assert {k: len(k.signatures) for k in before} == before
