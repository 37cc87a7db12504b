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
Exact maxima of |y| for responses that are sums of exponentials on consecutive segments.

Between two events the solver's output is y(tau) = Re sum_j c_j exp(mu_j tau), tau the time since
the segment's start; Re mu_j <= 0 for a simply supported span, while a deck with hyperbolic shape
terms (:mod:`.deck_solver`) also has growing terms, Re mu_j > 0, whose size over a segment of
duration d is bounded by |c_j| max(1, exp(Re mu_j d)) in every bound below and in the compiled
path's (the lobe method takes decaying terms only). :func:`segment_extrema` gives, for many
independent cases at once, the largest |y| over all their segments and where it is reached. y is
continuous at events (every transient starts with y = y' = y'' = 0), so the exact values at segment
ends are a first lower bound, and corner maxima (q'' has a kink at every entry and exit) are kept.
Two methods, one answer (exact to about 1e-12 relative; the tests hold them to each other and to
dense sampling):

* **Lobes**, for two exponentials (the first-mode deck: one free pair and one forced pair
  after conjugate halving) in batches of at least LOBE_MIN_CASES cases (envelope sweeps).
  Segments are first bounded by sum |c_j| and by the end values plus the linear-interpolation
  error M2 d^2 / 8. The faster term is a damped cosine: between two of its zeros (a lobe) it
  keeps one sign and peaks at its damped crest, while the slower term's range on the lobe
  follows from its phase interval, which bounds each lobe closely. A first pass over the two
  most promising segments of each case lifts the lower bound; then the lobes still above it
  are refined by Newton on y' = 0 from their crests. Newton is only a way to a good value:
  the proof is a Taylor bound with the Lagrange remainder (|y'''| <= sum |c_j| |mu_j|^3)
  around wherever it stopped, which excludes a zone of the lobe only where that cubic bound
  stays below the best value, then the same from the ends of what is left, then the lobe
  bound again; a piece still not ruled out is split where Newton from its middle stops and
  settled the same way, for up to SETTLE_ROUNDS rounds, and only then goes to the sampling
  method (bench/bench_extrema_random.py counts such pieces). Every bound that prunes carries
  a rounding margin (ROUNDING_MARGIN of sum |c_j|), and nothing is pruned that could exceed
  the best value found by more than RELATIVE_TOLERANCE of it (or, where the terms cancel to
  a value below 2 ROUNDING_MARGIN / RELATIVE_TOLERANCE of sum |c_j|, by more than twice the
  margin, the floor of what their rounding can decide): every interval the lobe method
  excludes is proven, and what it cannot exclude is left to the sampling method.
* **Sampling**, for any number of exponentials (several modes, the fractional model's
  diffusive terms) and for small batches (one passage): segments whose rigorous bound cannot
  beat the best value are skipped, the others are sampled at SAMPLES_PER_PERIOD points per
  period of the fastest exponential and their sampled maxima refined by Newton; then every
  pair of samples whose interpolation bound still beats the best value is proven the same way
  (zones of the Taylor bound from its ends, splits where Newton stops), so that this method,
  too, excludes nothing it has not proven (the tests and bench/bench_extrema_random.py count
  any interval it would leave open after PROOF_ROUNDS rounds: none so far).

This module is the numpy reference (``backend='numpy'``). The default path runs the sampling
method, with the same bounds and the same proof, compiled case by case (:mod:`.kernels`,
docs/KERNELS.md: segments in the order of their bound, fewer samples per period, longer
pieces with their recurrence's drift bounded); the tests hold the two to each other to 1e-12
on random cases.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from . import kernels
from .peak_proof import (NEWTON_ITERATIONS, PROOF_GROWTH, PROOF_ROUNDS,
                         RELATIVE_TOLERANCE, ROUNDING_MARGIN)

SAMPLES_PER_PERIOD = 16
FIRST_PASS_SEGMENTS = 2
PIECE_SAMPLES = 8
NEWTON_PHASE_TOLERANCE = 1e-9  # [rad] of the fast term: Newton stops below this step
# NEWTON_ITERATIONS, RELATIVE_TOLERANCE, ROUNDING_MARGIN, PROOF_ROUNDS and PROOF_GROWTH: the
# proof's settings, the same for the compiled path (peak_proof.py)
SETTLE_ROUNDS = 6              # rounds of splitting before a piece goes to the sampling method
LOBE_MIN_CASES = 80            # below this many cases sampling costs less (bench/bench_envelope)


def segment_extrema(coef: NDArray, mu: NDArray, starts: NDArray, durations: NDArray,
                    backend: Optional[str] = None) -> tuple[NDArray, NDArray]:
    """
    Exact max |y| over consecutive segments, y(t) = Re sum_j coef[j, k, e] exp(mu_j (t - t_e)).

    Parameters
    ----------
    coef : ndarray (J, K, E) complex
        Coefficients of K independent cases, E segments each (exponent-major).
    mu : ndarray (J, K) complex
        Exponents. Re mu > 0 (the growing terms of a deck's hyperbolic shapes,
        :mod:`.deck_solver`) is allowed: every bound then uses |c_j| max(1, exp(Re mu_j d))
        over a segment of duration d (sampling method; the lobe method is not used).
    starts, durations : ndarray (K, E)
        Segment start times and lengths [s] (zero-length segments are allowed). y must be
        continuous: each segment ends where the next starts, as the solver's responses do.
    backend : {'numba', 'numpy'}, optional
        'numba': the compiled sampling method of :mod:`.kernels`, parallel over cases (a case
        it leaves an interval open in goes to the numpy path; growing terms enter its bounds
        by |c| exp(Re mu d), as here); 'numpy': the reference below.
        Default :data:`.kernels.DEFAULT_BACKEND`.

    Returns
    -------
    peak : ndarray (K,)
        max over the cases' segments of |y|.
    time : ndarray (K,)
        Where it is reached [s].

    """
    growing = bool(np.any(mu.real > 0.0))
    if kernels.resolve_backend(backend) == 'numba':
        compiled = (kernels.segment_extrema_kernel if kernels.parallel(coef.shape[1])
                    else kernels.segment_extrema_kernel_serial)
        peak, time, left_open = compiled(
            np.ascontiguousarray(coef, dtype=complex), np.ascontiguousarray(mu, dtype=complex),
            np.ascontiguousarray(starts, dtype=float),
            np.ascontiguousarray(durations, dtype=float))
        again = np.flatnonzero(left_open)
        kernels.count_fallbacks(again.size)
        if again.size:
            peak[again], time[again] = segment_extrema(
                coef[:, again], mu[:, again], starts[again], durations[again], 'numpy')
        return peak, time
    if (not growing and coef.shape[0] == 2 and coef.shape[1] >= LOBE_MIN_CASES
            and np.all(np.abs(mu.imag).max(axis=0) > 0.0)):
        return _lobe_extrema(coef, mu, starts, durations)
    return _sampled_extrema(coef, mu, starts, durations)


def _raise_best(best: NDArray, best_time: NDArray, case: NDArray, value: NDArray,
                time: NDArray) -> None:
    """best[k] = max(best[k], value[i] for case[i] == k), with the time of the winner."""
    np.maximum.at(best, case, value)
    hit = value >= best[case]
    best_time[case[hit]] = time[hit]


def _limit(best: NDArray, margin: NDArray) -> NDArray:
    """
    Return what a bound must exceed to be pursued.

    Best (1 + RELATIVE_TOLERANCE), and at least best + 2 margin where the terms cancel so much
    that their rounding (margin, added to every bound) is above the relative tolerance: the
    floor of what double precision can decide.
    """
    return np.maximum(best * (1.0 + RELATIVE_TOLERANCE), best + 2.0 * margin)


def _start_values(coef: NDArray, mu: NDArray, starts: NDArray, durations: NDArray,
                  ) -> tuple[NDArray, NDArray, NDArray]:
    """
    Largest |y| at the segment ends, with its time, and |y| at both ends of every segment.

    Returns best (K,), best_time (K,) and ends (2, K, E): |y| at each segment's start and end
    (y is continuous, so an end is the next start; the last one is evaluated).
    """
    n_k = coef.shape[1]
    ends = np.empty((2,) + durations.shape)
    np.abs(coef.real.sum(axis=0), out=ends[0])
    ends[1, :, :-1] = ends[0, :, 1:]
    ends[1, :, -1] = np.abs((coef[:, :, -1] * np.exp(mu * durations[None, :, -1])).real.sum(
        axis=0))
    at = np.argmax(ends[0], axis=1)
    rows = np.arange(n_k)
    best = ends[0, rows, at]
    best_time = starts[rows, at]
    last = ends[1, :, -1]
    tail_wins = last > best
    best = np.where(tail_wins, last, best)
    best_time = np.where(tail_wins, starts[:, -1] + durations[:, -1], best_time)
    return best, best_time, ends


def _cos_range(low: NDArray, high: NDArray) -> tuple[NDArray, NDArray]:
    """Return min and max of cos over the phase intervals [low, high] [rad] (high >= low)."""
    at_low, at_high = np.cos(low), np.cos(high)
    top = np.where(np.ceil(low / (2.0 * math.pi)) * 2.0 * math.pi <= high, 1.0,
                   np.maximum(at_low, at_high))
    bottom = np.where(np.ceil((low - math.pi) / (2.0 * math.pi)) * 2.0 * math.pi + math.pi
                      <= high, -1.0, np.minimum(at_low, at_high))
    return bottom, top


def _derivatives(z: NDArray, mu: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """y, y', y'' of Re sum_j z_j exp(mu_j s) at s = 0 (z, mu (J, P))."""
    w = z * mu
    return z.real.sum(axis=0), w.real.sum(axis=0), (w * mu).real.sum(axis=0)


def _lobe_extrema(coef: NDArray, mu: NDArray, starts: NDArray, durations: NDArray,
                  tally: Optional[dict] = None) -> tuple[NDArray, NDArray]:
    """
    Run the lobe method for two exponentials (see the module docstring).

    ``tally``, when given, counts into 'lobes refined', 'pieces sampled' (the pieces no proof
    settled, handed to the sampling method) and 'cases sampled' (cases with such a piece).
    """
    best, best_time, ends = _start_values(coef, mu, starts, durations)
    terms = _TwoTerms(coef, mu, starts, durations)
    # |y| <= sum |c_j| (Re mu <= 0), and |y| <= max(|y(0)|, |y(d)|) + M2 d^2 / 8 (linear
    # interpolation error, M2 = sum |c_j| |mu_j|^2 >= |y''|): the second is tight on short
    # segments
    size_fast = terms.size_fast.reshape(durations.shape)
    size_slow = terms.size_slow.reshape(durations.shape)
    rows = np.arange(durations.shape[0])
    square = durations * durations / 8.0
    bound = size_slow * (np.abs(terms.mu_slow(rows)) ** 2)[..., None]
    bound += size_fast * (np.abs(terms.mu_fast(rows)) ** 2)[..., None]
    bound *= square
    bound += np.maximum(ends[0], ends[1])
    np.minimum(bound, size_fast + size_slow, out=bound)   # zero-length: at most the ends
    bound += ROUNDING_MARGIN * (size_fast + size_slow)
    # first pass: the segments of each case with the largest bound usually hold the peak, and
    # their crests lift the lower bound before the whole record is searched
    ranked = bound.copy()
    tops = []
    for _ in range(min(FIRST_PASS_SEGMENTS, durations.shape[1])):
        tops.append(rows * durations.shape[1] + np.argmax(ranked, axis=1))
        ranked.reshape(-1)[tops[-1]] = -1.0
    if tops:
        terms.crests(terms.lobes(np.concatenate(tops), best), best, best_time)
    flat = np.flatnonzero(bound > _limit(best[:, None],
                                         ROUNDING_MARGIN * (size_fast + size_slow)))
    terms.refine(terms.lobes(flat, best), best, best_time, tally)
    return best, best_time


@dataclass
class _Lobes:
    """Lobes in the running: case, flat segment index, lobe number k, interval [lo, hi] [s]."""

    case: NDArray
    flat: NDArray
    k: NDArray
    lo: NDArray
    hi: NDArray
    upper: NDArray

    def keep(self, mask: NDArray) -> '_Lobes':
        return _Lobes(self.case[mask], self.flat[mask], self.k[mask], self.lo[mask],
                      self.hi[mask], self.upper[mask])


def _per_case(values: NDArray):
    """values[case] as a function of case; one scalar when every case has the same value."""
    if values.size and np.all(values == values[0]):
        return lambda case, one=values[0]: one
    return values.__getitem__


class _TwoTerms:
    """
    The two exponentials of every segment as a fast and a slow damped cosine.

    Segments are addressed by their flat index case * E + segment. The fast term is
    |c| exp(-sigma tau) cos(theta + omega tau); between two of its zeros, the lobe
    theta + omega tau in [(k - 1/2) pi, (k + 1/2) pi], it has the sign (-1)^k and its modulus
    peaks at the damped crest, phase k pi - delta with tan(delta) = sigma / omega.
    """

    def __init__(self, coef: NDArray, mu: NDArray, starts: NDArray, durations: NDArray,
                 ) -> None:
        n_k, n_e = durations.shape
        swap = np.abs(mu[1].imag) > np.abs(mu[0].imag)        # per case: is term 1 the fast one
        mu_fast = np.where(swap, mu[1], mu[0])
        mu_slow = np.where(swap, mu[0], mu[1])
        c_fast, c_slow = coef[0], coef[1]
        if swap.any():
            c_fast = np.where(swap[:, None], coef[1], coef[0])
            c_slow = np.where(swap[:, None], coef[0], coef[1])
        # both terms with positive frequencies (Re z = Re conj(z))
        if np.any(mu_fast.imag < 0.0):
            c_fast = np.where((mu_fast.imag < 0.0)[:, None], np.conj(c_fast), c_fast)
            mu_fast = np.where(mu_fast.imag < 0.0, np.conj(mu_fast), mu_fast)
        if np.any(mu_slow.imag < 0.0):
            c_slow = np.where((mu_slow.imag < 0.0)[:, None], np.conj(c_slow), c_slow)
            mu_slow = np.where(mu_slow.imag < 0.0, np.conj(mu_slow), mu_slow)
        self.n_e = n_e
        self.c_fast = c_fast.reshape(-1)
        self.c_slow = c_slow.reshape(-1)
        self.size_fast = np.abs(self.c_fast)
        self.size_slow = np.abs(self.c_slow)
        self.margin = ROUNDING_MARGIN * (self.size_fast + self.size_slow)
        self.mu_fast, self.mu_slow = _per_case(mu_fast), _per_case(mu_slow)
        self.omega, self.sigma = _per_case(mu_fast.imag), _per_case(np.abs(mu_fast.real))
        self.delta = _per_case(np.arctan2(np.abs(mu_fast.real), mu_fast.imag))
        self.starts = starts.reshape(-1)
        self.durations = durations.reshape(-1)

    def exponents(self, case: NDArray) -> NDArray:
        """(2, n) fast and slow exponents of the given cases [1/s]."""
        return np.stack([np.broadcast_to(self.mu_fast(case), case.shape),
                         np.broadcast_to(self.mu_slow(case), case.shape)])

    def lobes(self, flat: NDArray, best: NDArray) -> _Lobes:
        """Return the lobes of segments ``flat`` whose bound exceeds ``best`` of their case."""
        case = flat // self.n_e
        c_fast = self.c_fast[flat]
        omega = self.omega(case)
        theta = np.angle(c_fast)
        length = self.durations[flat]
        size = self.size_fast[flat]
        sigma = self.sigma(case)
        # |y| <= |c_fast| exp(-sigma tau) + |c_slow|: lobes starting after `reach` cannot win
        slack = best[case] - self.size_slow[flat] - self.margin[flat]
        with np.errstate(divide='ignore', invalid='ignore'):
            reach = np.where((slack > 0.0) & (sigma > 0.0), np.log(size / slack) / sigma, np.inf)
        reach = np.clip(np.nan_to_num(reach, nan=np.inf), -1.0, length)
        k_first = np.floor(theta / math.pi + 0.5)
        counts = (np.floor((theta + omega * reach) / math.pi + 0.5) - k_first).astype(np.intp) + 1
        counts[(length <= 0.0) | (reach < 0.0)] = 0
        of = np.repeat(np.arange(flat.size), counts)
        rank = np.arange(of.size) - np.repeat(np.cumsum(counts) - counts, counts)
        k = k_first[of].astype(np.intp) + rank
        th, dl = theta[of], length[of]
        om = omega if np.ndim(omega) == 0 else omega[of]
        lo = np.maximum(((k - 0.5) * math.pi - th) / om, 0.0)
        hi = np.minimum(((k + 0.5) * math.pi - th) / om, dl)
        # |fast| / |c_fast| at the lobe's ends: zero at its own zeros, else at the segment's ends
        at_start = np.abs(c_fast.real) / np.where(size > 0.0, size, 1.0)
        at_end = np.exp(-sigma * length) * np.abs(np.cos(theta + omega * length))
        edge = np.maximum(np.where(lo <= 0.0, at_start[of], 0.0),
                          np.where(hi >= dl, at_end[of], 0.0))
        lobe = _Lobes(case[of], flat[of], k, lo, hi, np.empty(0))
        limit = _limit(best[lobe.case], self.margin[lobe.flat])
        lobe.upper = self.bound(lobe, limit, theta=th, edge=edge)
        return lobe.keep(lobe.upper > limit)

    def bound(self, lobe: _Lobes, limit: NDArray, theta: Optional[NDArray] = None,
              edge: Optional[NDArray] = None) -> NDArray:
        """
        Rigorous bound of |y| on [lo, hi] inside lobe k of each segment.

        On the lobe the fast term lies between 0 and its largest modulus (the damped crest if
        it falls inside, else the larger end), with the sign (-1)^k; the slow term between the
        extremes of its cosine over its phase interval. That last, signed step is only taken
        where |fast| + |c_slow| exceeds ``limit``. ``theta`` and ``edge`` (|cos| factors at the
        ends) may be given when known. The bound includes the rounding margin.
        """
        case, flat, k, lo, hi = lobe.case, lobe.flat, lobe.k, lobe.lo, lobe.hi
        omega, sigma, delta = self.omega(case), self.sigma(case), self.delta(case)
        if theta is None:
            theta = np.angle(self.c_fast[flat])
        if edge is None:
            edge = np.maximum(np.exp(-sigma * lo) * np.abs(np.cos(theta + omega * lo)),
                              np.exp(-sigma * hi) * np.abs(np.cos(theta + omega * hi)))
        crest = (k * math.pi - theta - delta) / omega
        inside = (crest >= lo) & (crest <= hi)
        fast = self.size_fast[flat] * np.where(
            inside, np.exp(-sigma * np.clip(crest, lo, hi)) * np.cos(delta), edge)
        size = self.size_slow[flat]
        margin = self.margin[flat]
        upper = fast + size + margin
        near = np.flatnonzero(upper > limit)
        flat, k, lo, hi, fast, size = (a[near] for a in (flat, k, lo, hi, fast, size))
        mu_slow = self.mu_slow(case[near])
        phase = np.angle(self.c_slow[flat])
        bottom, top = _cos_range(phase + mu_slow.imag * lo, phase + mu_slow.imag * hi)
        if np.all(mu_slow.real == 0.0):            # the forced term: no decay
            slow_top, slow_bottom = size * top, size * bottom
        else:
            decay_lo, decay_hi = np.exp(mu_slow.real * lo), np.exp(mu_slow.real * hi)
            slow_top = size * top * np.where(top >= 0.0, decay_lo, decay_hi)
            slow_bottom = size * bottom * np.where(bottom <= 0.0, decay_lo, decay_hi)
        upper[near] = margin[near] + np.where(
            (k & 1) == 0, np.maximum(np.abs(slow_top + fast), np.abs(slow_bottom)),
            np.maximum(np.abs(slow_bottom - fast), np.abs(slow_top)))
        return upper

    def crests(self, lobe: _Lobes, best: NDArray, best_time: NDArray) -> tuple:
        """
        y, y', y'' at each lobe's damped crest (clamped to the lobe); lifts best with them.

        Returns case, z (2, n) coefficients at the segment start, exponents (2, n), the crest
        times tau [s] and y, y', y'' there.
        """
        case = lobe.case
        z = np.stack([self.c_fast[lobe.flat], self.c_slow[lobe.flat]])
        m = self.exponents(case)
        theta = np.angle(z[0])
        tau = np.clip((lobe.k * math.pi - theta - self.delta(case)) / self.omega(case),
                      lobe.lo, lobe.hi)
        y, slope, curvature = _derivatives(z * np.exp(m * tau), m)
        _raise_best(best, best_time, case, np.abs(y), self.starts[lobe.flat] + tau)
        return case, z, m, tau, y, slope, curvature

    def refine(self, lobe: _Lobes, best: NDArray, best_time: NDArray,
               tally: Optional[dict] = None) -> None:
        """
        Newton on y' = 0 from each lobe's damped crest, then a proof per lobe.

        The proof: with Y = sign(y) y at the Newton point, Taylor with the Lagrange remainder
        gives Y(tau + s) - Y <= Y' s + Y'' s^2 / 2 + M3 |s|^3 / 6, M3 = sum |z_j| |mu_j|^3 >=
        |y'''| on the lobe (Re mu <= 0); where that cubic stays <= best - Y and
        |y'| |s| + |y''| s^2 / 2 + M3 |s|^3 / 6 <= Y + best (y cannot reach -best either),
        nothing beats best (:func:`_zone`, :func:`_radius`). Newton need not have converged:
        the zone is proven from wherever it stopped and is only smaller when it did not. What
        is left of the lobe on either side goes to :meth:`settle`. Nothing is excluded on any
        other ground.
        """
        tally = {} if tally is None else tally
        for key in ('lobes refined', 'pieces sampled', 'cases sampled'):
            tally.setdefault(key, 0)
        tally['lobes refined'] += lobe.flat.size
        if lobe.flat.size == 0:
            return
        case, z, m, tau, y, slope, curvature = self.crests(lobe, best, best_time)
        # the crest values lift the lower bound: drop the lobes that can no longer win
        alive = lobe.upper > _limit(best[case], self.margin[lobe.flat])
        lobe = lobe.keep(alive)
        case, z, m, tau = case[alive], z[:, alive], m[:, alive], tau[alive]
        y, slope, curvature = y[alive], slope[alive], curvature[alive]
        top, top_tau = np.abs(y), tau.copy()          # the best value met on each lobe
        moving = np.arange(case.size)
        for _ in range(NEWTON_ITERATIONS):
            with np.errstate(divide='ignore', invalid='ignore'):
                step = slope[moving] / curvature[moving]
            new_tau = np.clip(np.where(np.isfinite(step), tau[moving] - step, tau[moving]),
                              lobe.lo[moving], lobe.hi[moving])
            moved = np.abs(new_tau - tau[moving]) > NEWTON_PHASE_TOLERANCE / self.omega(
                case[moving])
            moving = moving[moved]
            if moving.size == 0:
                break
            tau[moving] = new_tau[moved]
            mz, mm = z[:, moving], m[:, moving]
            y[moving], slope[moving], curvature[moving] = _derivatives(
                mz * np.exp(mm * tau[moving]), mm)
            higher = moving[np.abs(y[moving]) > top[moving]]
            top[higher], top_tau[higher] = np.abs(y[higher]), tau[higher]
        _raise_best(best, best_time, case, top, self.starts[lobe.flat] + top_tau)
        third = (np.abs(z) * np.exp(m.real * lobe.lo) * np.abs(m) ** 3).sum(axis=0)
        margin = self.margin[lobe.flat]
        limit = _limit(best[case], margin)
        right = _zone(y, slope, curvature, third, limit, margin, 1.0, lobe.hi - tau)
        left = _zone(y, slope, curvature, third, limit, margin, -1.0, tau - lobe.lo)
        # what the Newton point leaves: [lo, tau - left] and [tau + right, hi]
        lo = np.concatenate([lobe.lo, tau + right])
        hi = np.concatenate([tau - left, lobe.hi])
        pieces = _Lobes(np.tile(lobe.case, 2), np.tile(lobe.flat, 2), np.tile(lobe.k, 2), lo, hi,
                        np.tile(lobe.upper, 2))
        third = np.tile(third, 2)[lo < hi]      # the lobe's bound of |y^(3)| holds on its pieces
        self.settle(pieces.keep(lo < hi), third, best, best_time, tally)

    def settle(self, pieces: _Lobes, third: NDArray, best: NDArray, best_time: NDArray,
               tally: dict) -> None:
        """
        Prove what pieces of lobes can hold, splitting them where the proof does not close.

        Each round: the exact values at both ends of every piece lift best, the zones of
        :func:`_zone` from both ends are cut off, and the lobe bound drops what can no longer
        beat best; every piece still left is split at the point Newton reaches from its middle
        (whose values lift best too), so that the next round proves zones from it. After
        SETTLE_ROUNDS rounds whatever is still left goes to the sampling method.
        """
        for settle_round in range(SETTLE_ROUNDS + 1):
            if pieces.flat.size == 0:
                return
            case = pieces.case
            z = np.stack([self.c_fast[pieces.flat], self.c_slow[pieces.flat]])
            m = self.exponents(case)
            at_lo = _derivatives(z * np.exp(m * pieces.lo), m)
            at_hi = _derivatives(z * np.exp(m * pieces.hi), m)
            start = self.starts[pieces.flat]
            _raise_best(best, best_time, case, np.abs(at_lo[0]), start + pieces.lo)
            _raise_best(best, best_time, case, np.abs(at_hi[0]), start + pieces.hi)
            margin = self.margin[pieces.flat]
            limit = _limit(best[case], margin)
            length = pieces.hi - pieces.lo
            pieces.lo = pieces.lo + _zone(*at_lo, third, limit, margin, 1.0, length)
            pieces.hi = pieces.hi - _zone(*at_hi, third, limit, margin, -1.0, length)
            left = pieces.lo < pieces.hi
            pieces, third = pieces.keep(left), third[left]
            limit = _limit(best[pieces.case], self.margin[pieces.flat])
            left = self.bound(pieces, limit) > limit
            pieces, third = pieces.keep(left), third[left]
            if pieces.flat.size == 0 or settle_round == SETTLE_ROUNDS:
                break
            case = pieces.case
            z = np.stack([self.c_fast[pieces.flat], self.c_slow[pieces.flat]])
            m = self.exponents(case)
            tau = 0.5 * (pieces.lo + pieces.hi)
            for _ in range(NEWTON_ITERATIONS):
                y, slope, curvature = _derivatives(z * np.exp(m * tau), m)
                _raise_best(best, best_time, case, np.abs(y), self.starts[pieces.flat] + tau)
                with np.errstate(divide='ignore', invalid='ignore'):
                    step = slope / curvature
                tau = np.clip(np.where(np.isfinite(step), tau - step, tau), pieces.lo, pieces.hi)
            # a split at an end would leave the piece whole: split in the middle then
            inner = (tau > pieces.lo) & (tau < pieces.hi)
            tau = np.where(inner, tau, 0.5 * (pieces.lo + pieces.hi))
            lo = np.concatenate([pieces.lo, tau])
            hi = np.concatenate([tau, pieces.hi])
            pieces = _Lobes(np.tile(pieces.case, 2), np.tile(pieces.flat, 2),
                            np.tile(pieces.k, 2), lo, hi, np.tile(pieces.upper, 2))
            third = np.tile(third, 2)
        if pieces.flat.size == 0:
            return
        tally['pieces sampled'] += pieces.flat.size
        tally['cases sampled'] += np.unique(pieces.case).size
        case = pieces.case
        m = self.exponents(case)
        z = np.stack([self.c_fast[pieces.flat], self.c_slow[pieces.flat]]) * np.exp(m * pieces.lo)
        peak, where = _sampled_extrema(z[:, :, None], m, pieces.lo[:, None],
                                       (pieces.hi - pieces.lo)[:, None])
        _raise_best(best, best_time, case, peak, self.starts[pieces.flat] + where)


def _zone(y: NDArray, slope: NDArray, curvature: NDArray, third: NDArray, limit: NDArray,
          margin: NDArray, direction: float | NDArray, reach: NDArray) -> NDArray:
    """
    How far from a point, in ``direction`` (+1 later, -1 earlier.

    One per point or one for all) and at most ``reach`` [s], |y| provably stays <= limit, from
    y, y', y'' there and ``third`` >= |y'''| around it.

    With Y = sign(y) y, Taylor with the Lagrange remainder gives
    Y(tau + d s) - Y <= d Y' s + Y'' s^2 / 2 + third s^3 / 6 (kept <= limit - |y| by
    :func:`_radius`), and -Y(tau + d s) <= -Y + |y'| s + |y''| s^2 / 2 + third s^3 / 6, which
    grows with s: checked at the radius, else kept <= limit term by term. ``margin`` [same
    unit as y] is taken off both sides for the rounding of y, y', y'' and of the comparison;
    a point already above limit - margin gets no zone.
    """
    sign = np.where(y >= 0.0, 1.0, -1.0)
    value = np.abs(y)
    room = value + limit - margin
    radius = np.minimum(
        _radius(direction * sign * slope, sign * curvature, third, limit - margin - value),
        reach)
    swing = radius * (np.abs(slope) + radius * (np.abs(curvature) / 2.0 + radius * third / 6.0))
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        other = np.minimum.reduce([room / (3.0 * np.abs(slope)),
                                   np.sqrt(2.0 * room / (3.0 * np.abs(curvature))),
                                   np.cbrt(2.0 * room / third)])
    other = np.nan_to_num(other, nan=0.0)
    return np.maximum(np.where(swing <= room, radius, np.minimum(radius, other)), 0.0)


def _radius(slope: NDArray, curvature: NDArray, third: NDArray, slack: NDArray) -> NDArray:
    """
    Return a u >= 0 with p(s) = slope s + curvature s^2 / 2 + third s^3 / 6 <= slack on [0, u].

    third >= 0; u = 0 where slack < 0. p(s) = s q(s), q(s) = a s^2 + b s + c with
    a = third / 6, b = curvature / 2, c = slope (q convex). Each candidate below is proven on
    its own and the largest is taken:

    * c <= 0: q <= 0, so p <= 0 <= slack, up to the positive root s2 of q;
    * c > 0: a s^2 + b s <= 0 for s <= -b / a (b < 0), so p(s) <= c s <= slack up to
      min(slack / c, -b / a); when q has real roots 0 < s1 <= s2 (b < 0, b^2 >= 4 a c) and
      c s1 <= slack, p <= c s1 on [0, s1] (s1 <= -b / (2 a)) and p <= 0 on [s1, s2]: up to s2;
    * always: each positive term of p kept <= slack / 3.
    """
    a, b, c = third / 6.0, curvature / 2.0, slope
    slack = np.maximum(slack, 0.0)
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        # the larger root of q, and the smaller one where both are positive (c > 0, b < 0)
        s2 = np.where(b < 0.0, (root - b) / (2.0 * a), -2.0 * c / (b + root))
        s1 = 2.0 * c / (root - b)
        linear = np.minimum(slack / c, np.where(b < 0.0, -b / a, 0.0))
        two_roots = (disc >= 0.0) & (b < 0.0) & (c * s1 <= slack)
        rising = np.where(two_roots, np.maximum(s2, linear), linear)
        terms = np.minimum.reduce([slack / (3.0 * np.abs(c)),
                                   np.sqrt(slack / (3.0 * np.maximum(b, 0.0))),
                                   np.cbrt(slack / (3.0 * a))])
        radius = np.where(c <= 0.0, s2, rising)
    radius = np.nan_to_num(radius, nan=0.0, posinf=np.inf, neginf=0.0)
    terms = np.nan_to_num(terms, nan=0.0, posinf=np.inf, neginf=0.0)
    return np.maximum(np.maximum(radius, terms), 0.0)


def _envelope_bound(coef: NDArray, mu: NDArray, durations: NDArray) -> NDArray:
    """
    Rigorous bound of |y| over segments (exponent-major: coef (J, M), mu (J, M), durations (M,)).

    With mu_0 the exponent of the largest coefficient, |Re z| <= |z| and
    z = exp(mu_0 tau) [sum_j c_j + sum_j c_j (exp((mu_j - mu_0) tau) - 1)], with
    |exp(x) - 1| <= min(|x| max(1, exp(Re x)), 1 + max(1, exp(Re x))). Near resonance the
    forced and free terms turn together and the bound is close to the local envelope.
    """
    amplitude = np.abs(coef)
    mu0 = np.take_along_axis(mu, np.argmax(amplitude, axis=0)[None, :], axis=0)[0]
    total = coef.sum(axis=0)
    spread_sum = np.zeros(durations.shape)
    for j in range(coef.shape[0]):
        rel = mu[j] - mu0
        grow_rel = np.maximum(1.0, np.exp(rel.real * durations))
        spread_sum += amplitude[j] * np.minimum(np.abs(rel) * durations * grow_rel,
                                                1.0 + grow_rel)
    return np.maximum(1.0, np.exp(mu0.real * durations)) * (np.abs(total) + spread_sum)


def _segment_amplitude(c: NDArray, m: NDArray, durations: NDArray) -> NDArray:
    """
    Return max over each segment of |c_j exp(mu_j tau)|: |c_j| max(1, exp(Re mu_j d)).

    For Re mu_j <= 0 this is |c_j|; every bound of the sampling method (sum |c_j|, the
    curvature M2, the third-derivative bound, the rounding margin) is built on it, so it holds
    for growing terms too. A zero coefficient stays 0 however large the growth.
    """
    amplitude = np.abs(c)
    growing = m.real > 0.0                                       # (J, K)
    if not growing.any():
        return amplitude
    with np.errstate(over='ignore', invalid='ignore'):
        growth = np.exp(np.maximum(m.real, 0.0)[:, :, None] * durations[None, :, :])
        grown = amplitude * growth
    return np.where(amplitude > 0.0, grown, 0.0)


def _sampled_extrema(c: NDArray, m: NDArray, starts: NDArray, durations: NDArray,
                     tally: Optional[dict] = None) -> tuple[NDArray, NDArray]:
    """
    Run the sampling method (see the module docstring); arguments as :func:`segment_extrema`.

    Segments whose rigorous bound (sum |c_j|, then the envelope bound) cannot beat the best
    value are skipped; the others are sampled at SAMPLES_PER_PERIOD points per period of the
    fastest exponential (in pieces of PIECE_SAMPLES samples, by the recurrence
    z(tau + h) = z(tau) exp(mu h)), and sampled maxima that the linear-interpolation error
    bound M2 h^2 / 8 leaves in the running are refined by Newton on y' = 0, clamped to their
    piece so that corner maxima are kept. Newton only finds values: every pair of samples
    whose bound still beats the best value at the end is then proven by
    :func:`_prove_intervals`. ``tally``, when given, counts 'intervals proven' and
    'intervals open' (left unproven after PROOF_ROUNDS rounds; none in the tests and benches).
    """
    n_j, n_k, n_e = c.shape
    rows = np.arange(n_k)
    best, best_time, _ = _start_values(c, m, starts, durations)
    amplitude = _segment_amplitude(c, m, durations)              # (J, K, E)
    bound = amplitude.sum(axis=0)                                # |y| <= sum_j max |c_j e^mu t|
    rounding = ROUNDING_MARGIN * bound
    bound[durations <= 0.0] = 0.0
    omega_max = np.abs(m.imag).max(axis=0)                       # (K,)
    abs_mu = np.abs(m)

    # Two passes: the most promising segments of each case first (they usually hold the peak
    # and raise the lower bound), then every other segment whose bound still exceeds it.
    first = np.zeros((n_k, n_e), bool)
    ranked = bound.copy()
    for _ in range(min(FIRST_PASS_SEGMENTS, n_e)):
        pick = np.argmax(ranked, axis=1)
        first[rows, pick] = True
        ranked[rows, pick] = -1.0
    pending = []
    for mask in (first, ~first):
        if mask is not first:
            loose = (bound > best[:, None]) & mask
            lk, le = np.nonzero(loose)
            bound[lk, le] = _envelope_bound(c[:, lk, le], m[:, lk], durations[lk, le])
        ks, es = np.nonzero((bound + rounding > _limit(best[:, None], rounding)) & mask)
        if ks.size == 0:
            continue
        dur = durations[ks, es]
        counts = np.maximum(
            3, np.ceil(dur * omega_max[ks] / (2.0 * math.pi) * SAMPLES_PER_PERIOD).astype(int) + 1)
        step = dur / (counts - 1)
        # long segments are cut into pieces of PIECE_SAMPLES samples (shared end points)
        n_pieces = -(-(counts - 1) // (PIECE_SAMPLES - 1))
        seg_of = np.repeat(np.arange(ks.size), n_pieces)
        piece = np.arange(seg_of.size) - np.repeat(np.cumsum(n_pieces) - n_pieces, n_pieces)
        h = step[seg_of]
        offset = piece * (PIECE_SAMPLES - 1) * h
        n_samples = np.minimum(PIECE_SAMPLES, counts[seg_of] - piece * (PIECE_SAMPLES - 1))
        piece_length = (n_samples - 1) * h
        case_p = ks[seg_of]
        mu_p = m[:, case_p]                                      # (J, P)
        z = c[:, case_p, es[seg_of]] * np.exp(mu_p * offset)     # (J, P)
        ratio = np.exp(mu_p * h)
        values = np.empty((PIECE_SAMPLES, seg_of.size))          # sample-major
        for k in range(PIECE_SAMPLES):
            values[k] = np.abs(z.real.sum(axis=0))
            z *= ratio
        for k in range(2, PIECE_SAMPLES):
            values[k][n_samples <= k] = -np.inf
        sampled = values.copy()
        is_max = np.ones(values.shape, bool)
        is_max[1:] &= values[1:] >= values[:-1]
        is_max[:-1] &= values[:-1] >= values[1:]
        # rigorous: between samples k, k+1, |y| <= max(|y_k|, |y_k+1|) + M2 h^2 / 8, with
        # M2 >= |y''| on the segment; refine only maxima that can still win
        curvature = (amplitude[:, ks, es] * abs_mu[:, ks] ** 2).sum(axis=0)[seg_of]
        piece_best = values.max(axis=0)
        case_best = np.maximum(best[case_p], piece_best)
        slack = curvature * h * h / 8.0 - case_best
        open_pair = np.zeros(values.shape, bool)
        open_pair[:-1] = np.maximum(values[:-1], values[1:]) + slack > 0.0
        open_pair[1:] |= open_pair[:-1]
        sample_c, p_c = np.nonzero(is_max & open_pair)
        refined_tau = np.full(values.shape, np.nan)
        if p_c.size:
            t = sample_c * h[p_c]
            c_c = c[:, case_p[p_c], es[seg_of[p_c]]] * np.exp(mu_p[:, p_c] * offset[p_c])
            mu_c = mu_p[:, p_c]
            lo = np.maximum(0.0, t - h[p_c])
            hi = np.minimum(piece_length[p_c], t + h[p_c])
            for _ in range(NEWTON_ITERATIONS):
                terms = c_c * np.exp(mu_c * t) * mu_c
                d1 = terms.real.sum(axis=0)
                d2 = (terms * mu_c).real.sum(axis=0)
                with np.errstate(divide='ignore', invalid='ignore'):
                    t_new = t - d1 / d2
                t = np.clip(np.where(np.isfinite(t_new), t_new, t), lo, hi)
            refined = np.abs((c_c * np.exp(mu_c * t)).real.sum(axis=0))
            keep = refined >= values[sample_c, p_c]
            values[sample_c[keep], p_c[keep]] = refined[keep]
            refined_tau[sample_c[keep], p_c[keep]] = t[keep]
        piece_best = values.max(axis=0)
        arg = np.argmax(values == piece_best[None, :], axis=0)
        columns = np.arange(seg_of.size)
        tau_best = refined_tau[arg, columns]
        tau_best = np.where(np.isnan(tau_best), arg * h, tau_best)
        origin = starts[case_p, es[seg_of]] + offset
        _raise_best(best, best_time, case_p, piece_best, origin + tau_best)
        # the pairs of samples whose bound still beats best: to be proven at the end
        margin = rounding[ks, es][seg_of]
        interpolation = curvature * h * h / 8.0 + margin
        limit = _limit(best[case_p], margin)
        near = np.flatnonzero(sampled.max(axis=0) + interpolation > limit)   # pieces in play
        pair_bound = np.maximum(sampled[:-1, near], sampled[1:, near]) + interpolation[near]
        pair = pair_bound > limit[near]
        pair &= np.arange(1, PIECE_SAMPLES)[:, None] < n_samples[near][None, :]
        k_o, p_o = np.nonzero(pair)
        pair_bound, p_o = pair_bound[k_o, p_o], near[p_o]
        if p_o.size:
            segment = (case_p[p_o], es[seg_of[p_o]])
            pending.append((pair_bound,
                            c[(slice(None),) + segment] * np.exp(mu_p[:, p_o] * offset[p_o]),
                            mu_p[:, p_o], k_o * h[p_o], (k_o + 1) * h[p_o], curvature[p_o],
                            (amplitude[(slice(None),) + segment]
                             * abs_mu[:, case_p[p_o]] ** 3).sum(axis=0),
                            margin[p_o], case_p[p_o], origin[p_o]))
    if pending:
        pair_bound, *intervals = (np.concatenate(parts, axis=-1) for parts in zip(*pending))
        # the second pass lifted best: what the pairs' own bounds now rule out is done
        keep = pair_bound > _limit(best[intervals[7]], intervals[6])
        left = _prove_intervals(*(a[..., keep] for a in intervals), best, best_time)
        if tally is not None:
            tally['intervals proven'] = tally.get('intervals proven', 0) + int(keep.sum())
            tally['intervals open'] = tally.get('intervals open', 0) + left
    return best, best_time


def _prove_intervals(z: NDArray, mu: NDArray, lo: NDArray, hi: NDArray, second: NDArray,
                     third: NDArray, margin: NDArray, case: NDArray, origin: NDArray,
                     best: NDArray, best_time: NDArray) -> int:
    """
    Prove |y| <= best (1 + RELATIVE_TOLERANCE) on intervals, lifting best where it is not.

    y(s) = Re sum_j z_j exp(mu_j s) on [lo, hi] of each interval (z, mu (J, P)); ``second``
    and ``third`` bound |y''| and |y'''| there, ``margin`` the rounding, ``origin`` is the
    time of s = 0 [s] and ``case`` the case of each. Each round: the exact values at both
    ends lift best; the zones of :func:`_zone` from both ends are cut off; the linear-
    interpolation bound max |y(new ends)| + second length^2 / 8 drops what is left when it
    cannot beat best; the rest is split where Newton from its middle stops (in the middle if
    it stops at an end), whose value lifts best, and the zones proven from that point are cut
    off too. Returns how many intervals are still open after PROOF_ROUNDS rounds, or once
    they grew PROOF_GROWTH-fold.
    """
    cap = PROOF_GROWTH * lo.size
    for _ in range(PROOF_ROUNDS):
        if lo.size == 0:
            return 0
        if lo.size > cap:
            break
        at_lo = _derivatives(z * np.exp(mu * lo), mu)
        at_hi = _derivatives(z * np.exp(mu * hi), mu)
        _raise_best(best, best_time, case, np.abs(at_lo[0]), origin + lo)
        _raise_best(best, best_time, case, np.abs(at_hi[0]), origin + hi)
        n = lo.size
        zones = _zone(*(np.concatenate(pair) for pair in zip(at_lo, at_hi)), np.tile(third, 2),
                      np.tile(_limit(best[case], margin), 2), np.tile(margin, 2),
                      np.repeat([1.0, -1.0], n), np.tile(hi - lo, 2))
        lo, hi = lo + zones[:n], hi - zones[n:]
        keep = lo < hi
        z, mu, lo, hi, second, third, margin, case, origin = (
            a[..., keep] for a in (z, mu, lo, hi, second, third, margin, case, origin))
        ends = np.maximum(np.abs((z * np.exp(mu * lo)).real.sum(axis=0)),
                          np.abs((z * np.exp(mu * hi)).real.sum(axis=0)))
        keep = ends + second * (hi - lo) ** 2 / 8.0 + margin > _limit(best[case], margin)
        z, mu, lo, hi, second, third, margin, case, origin = (
            a[..., keep] for a in (z, mu, lo, hi, second, third, margin, case, origin))
        if lo.size == 0:
            return 0
        tau = 0.5 * (lo + hi)
        moving = np.arange(lo.size)
        for _ in range(NEWTON_ITERATIONS):
            zm, mm = z[:, moving], mu[:, moving]
            _, slope, curvature = _derivatives(zm * np.exp(mm * tau[moving]), mm)
            with np.errstate(divide='ignore', invalid='ignore'):
                step = slope / curvature
            new_tau = np.clip(np.where(np.isfinite(step), tau[moving] - step, tau[moving]),
                              lo[moving], hi[moving])
            moved = np.abs(new_tau - tau[moving]) > 1e-9 * (hi[moving] - lo[moving])
            tau[moving] = new_tau
            moving = moving[moved]
            if moving.size == 0:
                break
        # split where Newton stopped (in the middle if that is an end), and cut off the
        # zones proven from there
        inner = (tau > lo + 1e-3 * (hi - lo)) & (tau < hi - 1e-3 * (hi - lo))
        tau = np.where(inner, tau, 0.5 * (lo + hi))
        at_tau = _derivatives(z * np.exp(mu * tau), mu)
        _raise_best(best, best_time, case, np.abs(at_tau[0]), origin + tau)
        n = lo.size
        zones = _zone(*(np.tile(a, 2) for a in at_tau), np.tile(third, 2),
                      np.tile(_limit(best[case], margin), 2), np.tile(margin, 2),
                      np.repeat([-1.0, 1.0], n), np.concatenate([tau - lo, hi - tau]))
        left, right = tau - zones[:n], tau + zones[n:]
        lo, hi = np.concatenate([lo, right]), np.concatenate([left, hi])
        keep = lo < hi
        z, mu = np.concatenate([z, z], axis=1)[:, keep], np.concatenate([mu, mu], axis=1)[:, keep]
        second, third, margin, case, origin = (
            np.tile(a, 2)[keep] for a in (second, third, margin, case, origin))
        lo, hi = lo[keep], hi[keep]
    return int(lo.size)
