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
Randomised differential test of the certified peaks with growing terms (Re mu > 0).

Random sums of exponentials, some growing (as a continuous deck's exp(+beta v t) terms), cut
into consecutive segments (coefficients re-referenced at each start, so y is continuous),
against a dense evaluation of the same closed form: the certified peak is reached where
it says, no dense sample exceeds it, and it exceeds the dense maximum by no more than the
grid's interpolation error. The compiled path (growing terms' sizes |c| exp(Re mu d)) equals
the numpy one on random batches.
"""

import numpy as np
import pytest

from ved_bridge_sim.physics import extrema, kernels


def random_cases(rng, n_cases, n_segments, n_terms):
    """Return coef (J, K, E), mu (J, K), starts, durations (K, E) and the total coefficients."""
    mu = (rng.uniform(-6.0, 4.0, (n_terms, n_cases))
          + 1j * rng.uniform(-120.0, 120.0, (n_terms, n_cases)))
    mu[0] = np.abs(mu[0].real) + 1j * mu[0].imag                 # at least one growing term
    mu[1] = mu[1].real                                           # and one real one
    total = rng.normal(size=(n_terms, n_cases)) + 1j * rng.normal(size=(n_terms, n_cases))
    cuts = np.sort(rng.uniform(0.0, 1.0, (n_cases, n_segments - 1)), axis=1)
    starts = np.concatenate([np.zeros((n_cases, 1)), cuts], axis=1)
    durations = np.diff(starts, axis=1, append=np.ones((n_cases, 1)))
    coef = total[:, :, None] * np.exp(mu[:, :, None] * starts[None, :, :])
    return coef, mu, starts, durations, total


def dense(total, mu, times):
    """|y(t)| of Re sum_j total_j exp(mu_j t) at the times, (K, n)."""
    return np.abs((total[:, :, None] * np.exp(mu[:, :, None] * times[None, None, :]))
                  .real.sum(axis=0))


@pytest.mark.parametrize('seed', range(4))
def test_growing_terms_against_dense_evaluation(seed):
    rng = np.random.default_rng(100 + seed)
    n_segments, n_terms = int(rng.integers(1, 12)), int(rng.integers(2, 9))
    coef, mu, starts, durations, total = random_cases(rng, 16, n_segments, n_terms)
    peak, time = extrema.segment_extrema(coef, mu, starts, durations, 'numpy')
    tally = {}
    again = extrema._sampled_extrema(coef, mu, starts, durations, tally)
    np.testing.assert_array_equal(again[0], peak)
    assert tally['intervals open'] == 0                  # every interval left out is proven
    grid = np.linspace(0.0, 1.0, 20001)
    values = dense(total, mu, grid)
    best = values.max(axis=1)
    at_time = np.array([dense(total[:, [k]], mu[:, [k]], np.array([time[k]]))[0, 0]
                        for k in range(peak.size)])
    np.testing.assert_allclose(at_time, peak, rtol=1e-12)
    assert np.all(best <= peak * (1.0 + 1e-12))
    # interpolation error of the grid: M2 h^2 / 8 with M2 <= sum |c| |mu|^2 max(1, e^Re mu)
    curvature = (np.abs(total) * np.abs(mu) ** 2 * np.maximum(1.0, np.exp(mu.real))).sum(axis=0)
    assert np.all(peak <= best + curvature * (grid[1] - grid[0]) ** 2 / 8.0 + 1e-12 * best)


@pytest.mark.parametrize('seed', range(3))
def test_compiled_path_equals_numpy_with_growing_terms(seed):
    # the compiled sampling method with sizes |c| exp(Re mu d): the same peaks to 1e-12, no
    # case handed back to numpy (every interval proven)
    pytest.importorskip('numba')
    rng = np.random.default_rng(200 + seed)
    coef, mu, starts, durations, _ = random_cases(rng, 64, int(rng.integers(1, 12)),
                                                  int(rng.integers(2, 9)))
    numpy_peak, numpy_time = extrema.segment_extrema(coef, mu, starts, durations, 'numpy')
    before = kernels.fallbacks()
    peak, time = extrema.segment_extrema(coef, mu, starts, durations, 'numba')
    assert kernels.fallbacks() == before
    np.testing.assert_allclose(peak, numpy_peak, rtol=1e-12)
