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
The live deck engine against the offline exact solver of any deck (deck_solver).

Independent values: :func:`deck_time_history` (event residues in the state-space eigenbasis,
growing terms by a backward recursion) and :func:`deck_batch_peaks`; the engine evaluates
each axle's particular solution on its piece and propagates only the free vibration.
"""

from pathlib import Path

import numpy as np
import pytest

from ved_bridge_sim.physics.continuous_beam import continuous_beam_modes
from ved_bridge_sim.physics.deck_solver import (deck_batch_peaks, deck_time_history,
                                                free_vibration_duration_s)
from ved_bridge_sim.physics.deck_streaming import (deck_passage_peaks, deck_window_peaks,
                                                   DeckStreamingResponse)
from ved_bridge_sim.physics.fe_modes import load_fe_modes
from ved_bridge_sim.physics.trains import hslm_a, Train

CONFIG = Path(__file__).resolve().parents[2] / 'config'
FIELDS = ('displacement_m', 'velocity_m_per_s', 'acceleration_m_per_s2')


def _random_deck(rng, n_spans):
    spans = rng.uniform(10.0, 30.0, n_spans)
    return continuous_beam_modes(spans, rng.uniform(1e10, 8e10), rng.uniform(8e3, 2e4),
                                 int(rng.integers(2, 7)), float(rng.uniform(0.005, 0.03)))


def _random_train(rng):
    n = int(rng.integers(2, 12))
    offsets = np.concatenate([[0.0], np.cumsum(rng.uniform(2.0, 20.0, n - 1))])
    return Train('random', offsets, rng.uniform(1e5, 2.2e5, n))


def _relative_error(got, ref):
    return np.max(np.abs(got - ref)) / np.max(np.abs(ref))


def _stream(deck, sensor, axles, times, late_from=None):
    """Evaluate the engine at ``times``; axles from index ``late_from`` added half-way."""
    engine = DeckStreamingResponse(deck, sensor)
    early = axles if late_from is None else axles[:late_from]
    for entry, load, speed in early:
        engine.add_axle(entry, load, speed)
    half = times.size // 2
    out = [engine.evaluate(t) for t in times[:half]]
    lates = []
    if late_from is not None:
        lates = [engine.add_axle(*axle) for axle in axles[late_from:]]
    out += [engine.evaluate(t) for t in times[half:]]
    return np.array(out), lates, half


@pytest.mark.parametrize('seed', range(6))
def test_engine_is_the_offline_solution_on_random_continuous_decks(seed):
    rng = np.random.default_rng(seed)
    deck = _random_deck(rng, 2 + seed % 2)
    train = _random_train(rng)
    speed = float(rng.uniform(20.0, 110.0))
    end = (train.axle_offsets_m[-1] + deck.length_m) / speed + 1.0
    times = np.linspace(0.0, end, 801)
    ref = deck_time_history(deck, train, speed, times)
    axles = [(x / speed, p, speed) for x, p in zip(train.axle_offsets_m, train.axle_loads_n)]
    for r, sensor in enumerate(deck.sensor_positions_m):
        out, _, _ = _stream(deck, sensor, axles, times)
        for k, name in enumerate(FIELDS):
            assert _relative_error(out[:, k], getattr(ref, name)[:, r]) < 1e-10, (r, name)


@pytest.mark.parametrize('seed', range(4))
def test_late_axles_are_superposed_exactly_from_then_on(seed):
    rng = np.random.default_rng(100 + seed)
    deck = _random_deck(rng, 3)
    train = _random_train(rng)
    speed = float(rng.uniform(30.0, 90.0))
    end = (train.axle_offsets_m[-1] + deck.length_m) / speed + 0.5
    times = np.linspace(0.0, end, 601)
    ref = deck_time_history(deck, train, speed, times)
    axles = [(x / speed, p, speed) for x, p in zip(train.axle_offsets_m, train.axle_loads_n)]
    order = rng.permutation(len(axles))             # any arrival order
    late_from = max(1, len(axles) // 2)
    out, lates, half = _stream(deck, deck.sensor_positions_m[-1],
                               [axles[i] for i in order], times, late_from)
    entries = [axles[i][0] for i in order[late_from:]]
    assert lates == [e < times[half - 1] for e in entries]
    assert any(lates) or not entries or min(entries) >= times[half - 1]
    for k, name in enumerate(FIELDS):
        assert _relative_error(out[half:, k], getattr(ref, name)[half:, -1]) < 1e-10


def test_fe_export_deck_streams_the_offline_solution():
    deck = load_fe_modes(CONFIG / 'fe_export_example' / 'deck.yaml').deck_modes
    assert deck.shapes[0].n_pieces > 2              # stations, not spans
    train = hslm_a(3)
    speed = 300.0 / 3.6
    end = (train.axle_offsets_m[-1] + deck.length_m) / speed + 0.5
    times = np.linspace(0.0, end, 1201)
    ref = deck_time_history(deck, train, speed, times)
    axles = [(x / speed, p, speed) for x, p in zip(train.axle_offsets_m, train.axle_loads_n)]
    for r, sensor in enumerate(deck.sensor_positions_m):
        out, lates, half = _stream(deck, sensor, axles, times, late_from=len(axles) // 3)
        assert any(lates)
        for k, name in enumerate(FIELDS):
            assert _relative_error(out[half:, k], getattr(ref, name)[half:, r]) < 1e-10


def test_long_train_stays_stable_where_a_forward_recursion_blows_up():
    # 3 x 20 m, 9 modes, HSLM-A10 at 420 km/h: the forward exp(+beta v t) recursion is
    # off by orders of magnitude beyond the response (about 1e107 here), the engine is not
    deck = continuous_beam_modes([20.0, 20.0, 20.0], 3e10, 15000.0, 9)
    train = hslm_a(10)
    speed = 420.0 / 3.6
    end = (train.axle_offsets_m[-1] + deck.length_m) / speed + 1.0
    times = np.linspace(0.0, end, 1001)
    ref = deck_time_history(deck, train, speed, times)
    forward = deck_time_history(deck, train, speed, times, backward_growing=False)
    assert _relative_error(forward.acceleration_m_per_s2, ref.acceleration_m_per_s2) > 1e3
    axles = [(x / speed, p, speed) for x, p in zip(train.axle_offsets_m, train.axle_loads_n)]
    for r, sensor in enumerate(deck.sensor_positions_m):
        out, _, _ = _stream(deck, sensor, axles, times)
        for k, name in enumerate(FIELDS):
            assert _relative_error(out[:, k], getattr(ref, name)[:, r]) < 1e-10


def test_eurocode_modes_long_train_and_window_peaks_from_rest_are_the_batch_peaks():
    deck = continuous_beam_modes([20.0, 20.0, 20.0], 3e10, 15000.0, 'eurocode')
    train = hslm_a(10)
    speed = 420.0 / 3.6
    batch = deck_batch_peaks(deck, [train], [speed])
    axles = [(x / speed, p, speed) for x, p in zip(train.axle_offsets_m, train.axle_loads_n)]
    end = (train.axle_offsets_m[-1] + deck.length_m) / speed + free_vibration_duration_s(deck)
    for r, sensor in enumerate(deck.sensor_positions_m):
        rest = DeckStreamingResponse(deck, sensor).snapshot()
        peaks = deck_window_peaks(deck, rest, axles, end, sensor_position_m=sensor)
        alone = deck_passage_peaks(deck, train, speed, sensor)
        for got in (peaks, alone):
            assert got.peak_acceleration_m_per_s2 == pytest.approx(
                batch.peak_acceleration_m_per_s2[0, 0, r], rel=1e-9)
            assert got.peak_displacement_m == pytest.approx(
                batch.peak_displacement_m[0, 0, r], rel=1e-9)
            assert got.time_of_peak_acceleration_s == pytest.approx(
                batch.time_of_peak_acceleration_s[0, 0, r], abs=1e-9)


def test_window_peaks_from_a_ringing_snapshot_bound_the_offline_history():
    # train 2 enters while train 1 still rings: the window from the snapshot taken at its
    # entry against a dense offline history of both trains as one
    rng = np.random.default_rng(7)
    deck = _random_deck(rng, 3)
    sensor = float(deck.sensor_positions_m[1])
    speed = 60.0
    first, second = _random_train(rng), _random_train(rng)
    gap_m = first.axle_offsets_m[-1] + 0.5 * deck.length_m
    both = Train('both', np.concatenate([first.axle_offsets_m, gap_m + second.axle_offsets_m]),
                 np.concatenate([first.axle_loads_n, second.axle_loads_n]))
    engine = DeckStreamingResponse(deck, sensor)
    for x, p in zip(first.axle_offsets_m, first.axle_loads_n):
        engine.add_axle(x / speed, p, speed)
    t_entry = gap_m / speed
    engine.evaluate(t_entry)
    snap = engine.snapshot()
    later = [((gap_m + x) / speed, p, speed)
             for x, p in zip(second.axle_offsets_m, second.axle_loads_n)]
    end = (both.axle_offsets_m[-1] + deck.length_m) / speed + free_vibration_duration_s(deck)
    peaks = deck_window_peaks(deck, snap, later, end, sensor_position_m=sensor)
    r = 1
    times = np.linspace(t_entry, end, 20001)
    dense = deck_time_history(deck, both, speed, times)
    acc, disp = dense.acceleration_m_per_s2[:, r], dense.displacement_m[:, r]
    assert peaks.peak_acceleration_m_per_s2 >= np.max(np.abs(acc)) * (1.0 - 1e-12)
    assert peaks.peak_acceleration_m_per_s2 <= np.max(np.abs(acc)) * 1.01
    assert peaks.peak_displacement_m >= np.max(np.abs(disp)) * (1.0 - 1e-12)
    at = deck_time_history(deck, both, speed, [peaks.time_of_peak_acceleration_s,
                                               peaks.time_of_peak_displacement_s])
    assert abs(at.acceleration_m_per_s2[0, r]) == pytest.approx(
        peaks.peak_acceleration_m_per_s2, rel=1e-9)
    assert at.displacement_m[0, r] == pytest.approx(
        peaks.displacement_at_peak_acceleration_m, rel=1e-8, abs=1e-12)
    assert abs(at.displacement_m[1, r]) == pytest.approx(peaks.peak_displacement_m, rel=1e-9)


def test_engine_state_and_refusals():
    deck = continuous_beam_modes([15.0, 15.0], 2e10, 1e4, 3, 0.02)
    engine = DeckStreamingResponse(deck)
    assert engine.sensor_position_m == deck.sensor_positions_m[0]
    assert engine.add_axle(0.1, 1e5, 50.0) is False
    assert engine.axles_pending == 3                 # entry, interior support, exit
    assert engine.speeds_on_deck == frozenset({50.0})
    engine.evaluate(0.2)
    assert engine.axles_pending == 2
    engine.evaluate(0.1 + 30.0 / 50.0)               # the exit, exactly
    assert engine.axles_pending == 0 and engine.speeds_on_deck == frozenset()
    with pytest.raises(ValueError, match='back in time'):
        engine.evaluate(0.0)
    for bad in ((0.0, -1.0, 50.0), (0.0, 1e5, 0.0), (float('nan'), 1e5, 50.0)):
        with pytest.raises(ValueError):
            engine.add_axle(*bad)
    engine.reset(5.0)
    assert engine.time_s == 5.0 and engine.evaluate(6.0) == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match='sensor_position_m'):
        DeckStreamingResponse(deck, 31.0)
    undamped = continuous_beam_modes([15.0, 15.0], 2e10, 1e4, 2, 0.0)
    with pytest.raises(ValueError, match='damping ratio'):
        DeckStreamingResponse(undamped)
