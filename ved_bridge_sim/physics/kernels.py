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
Compiled (numba) kernels of the exact solver: event states and the certified peak search.

The algorithm is the one of :mod:`.extrema` and :mod:`.solver`, written case by case instead
of array by array, so that a batch runs in parallel over its cases (``prange``, in blocks of
cases sharing one set of work arrays: one speed's trains in a batch of trains x speeds,
BLOCK_CASES cases otherwise) with no temporaries; each case is computed
alone, in the same order whatever the thread count, so the result does not depend on it. What
is compiled:

* the event recursion S <- S exp(mu dt) + P r of :func:`.solver.event_states`, with the decay
  factors of each train's distinct gaps computed once per speed (a forced term's once for all
  speeds); a real exponent's term is Re(S_j) exp(mu_j tau), so only Re S_j is carried;
* the **sampling method** of :mod:`.extrema` with its proof, for any number of exponentials
  (one mode, several modes, the fractional model's augmented system), with the same bounds
  and the same proof but its own order and sampling:

  - the exact end values lift the lower bound; every segment's rigorous bound (the least of
    sum |c_j| and the linear-interpolation bound max |y(ends)| + M2 d^2 / 8, with the
    rounding margin) goes into a max-heap; the segment at the top gets the envelope bound of
    :func:`.extrema._envelope_bound` too (and goes back into the heap if that is lower), and
    is searched if its bound still beats the best value; the first bound at the top that
    cannot beat it ends the search, since every other is lower;
  - a searched segment is sampled at SEARCH_SAMPLES_PER_PERIOD points per period of the
    fastest exponential, in pieces of SEARCH_PIECE_SAMPLES samples whose first is exact and
    the others by the recurrence z <- z exp(mu h): the drift of that recurrence, at most
    RECURRENCE_STEP_ERROR of sum |c_j| per step, is added to the bound of every pair of
    samples; the sampled maxima that can still win are refined by Newton on y' = 0;
  - every pair of samples whose bound still beats the best value is proven by the Taylor
    zones with the Lagrange remainder (:func:`.extrema._zone`, :func:`.extrema._radius`,
    compiled here line for line): first the zones around the Newton points next to it (a
    zone proven against a lower best stays proven), then, for what is left, from its ends
    and from where Newton stops, split up to PROOF_ROUNDS times.

  An interval still open after that is counted, never dropped: the callers recompute such a
  case with the numpy reference and count it (:func:`fallbacks`; none so far in the tests and
  benches).

* a deck given by its modes (:func:`.deck_solver.deck_batch_peaks`, :func:`deck_kernel`):
  per case the forward recursion of the decaying exponents and the backward one of the
  growing exponents (Re mu > 0) once, then every sensor's two searches (the modal states times
  its phi), growing terms sized |c| exp(Re mu d) as in :func:`segment_extrema_kernel`.

The lobe method of :mod:`.extrema` (first-mode batches) is not compiled: the compiled
sampling method above is faster than it. Both are proofs to RELATIVE_TOLERANCE; the tests hold
this path to the numpy reference on random decks (one to four modes), trains and
multi-exponential responses (docs/KERNELS.md).

Compiled code is cached next to this module (``cache=True``, numba's ``__pycache__``): a fresh
process loads it instead of compiling. Where that directory is not writable numba uses its
user cache directory; where no cache can be written at all the kernels are compiled in each
process (slower to start, same results).
"""

from __future__ import annotations

import atexit
import cmath
import contextlib
import math
import os
import subprocess
import sys
import threading
import time
from typing import Callable, Iterator

import numba
from numba.core.caching import NullCache
import numpy as np

from .peak_proof import (NEWTON_ITERATIONS, PROOF_GROWTH, PROOF_ROUNDS, RELATIVE_TOLERANCE,
                         ROUNDING_MARGIN)

BACKENDS = ('numba', 'numpy')
# below this many cases a batch runs on the calling thread: starting the worker threads costs
# more than they save (one passage, the live engine's windows, an envelope's refinement: its
# 21 cases took 16-28 ms on the threads at load 3.5-4, 0.4 ms on the calling thread)
PARALLEL_MIN_CASES = 512
# below this many decay factors (speeds x gaps x exponents) they are computed on the calling
# thread: an envelope's 321 x 97 x 2 took 1.5-2.8 ms there, 4-26 ms on numba's threads at
# load 4 (the fractional model's, 10x more, stay in parallel)
PARALLEL_MIN_DECAY_FACTORS = 500_000
# pairs of samples a case sets aside to prove once all its segments are searched (more are
# proven at once)
PENDING_INTERVALS = 256
# samples per period of the fastest exponential in a searched segment: half the numpy
# reference's SAMPLES_PER_PERIOD; what the looser interpolation bound leaves is proven all the
# same (bench/bench_envelope.py: 8 is the fastest here with several modes, no slower with one)
SEARCH_SAMPLES_PER_PERIOD = 8
# samples of one piece of a searched segment: the first exact, the others by the recurrence
# z <- z exp(mu h) (fewer complex exponentials than PIECE_SAMPLES, with the drift bounded)
SEARCH_PIECE_SAMPLES = 64
# bound of the relative error one step of that recurrence adds to a term (the complex product
# and the rounding of exp(mu h): about 3.6e-16, taken with a factor of almost 3)
RECURRENCE_STEP_ERROR = 1e-15
# points per period of the fastest exponential at which :func:`_screened` tries to prove a
# segment cannot beat the best value before it is searched (cubic Hermite bound)
SCREEN_SAMPLES_PER_PERIOD = 4
# ... unless the interpolation error there exceeds this fraction of the value to prove (terms
# far faster than the oscillation, e.g. the fractional model's diffusive ones)
SCREEN_MAX_ERROR = 0.05
# cases computed in a row with one set of work arrays (allocations amortised over them)
BLOCK_CASES = 8
# the backend used when a caller gives none (environment VED_BRIDGE_BACKEND, e.g. for a CLI
# call on the numpy reference); tests and benches switch it to compare
DEFAULT_BACKEND = os.environ.get('VED_BRIDGE_BACKEND', 'numba')


# cases in which the compiled proof left an interval open and that the numpy reference
# recomputed, since the process started (:func:`fallbacks`; none so far in tests and benches)
_FALLBACKS = {'cases': 0}


# cases running inside :func:`on_calling_thread` in this process (any: no batch in parallel)
_CALLING_THREAD = {'depth': 0}
_CALLING_THREAD_LOCK = threading.Lock()


@contextlib.contextmanager
def on_calling_thread() -> Iterator[None]:
    """
    While inside, every batch of this process runs on the calling thread.

    numba's threads are not started (the serial kernels, the same results).

    For work whose parallelism is elsewhere: a Dask worker running one study case per thread
    (:func:`..study.cases.run_case` runs in it). There, numba's threaded kernels made every
    case 2-3x slower as soon as two workers shared the cores (docs/STUDY.md). Nested and
    concurrent uses count: batches are parallel again once the last one has left.
    """
    with _CALLING_THREAD_LOCK:
        _CALLING_THREAD['depth'] += 1
    try:
        yield
    finally:
        with _CALLING_THREAD_LOCK:
            _CALLING_THREAD['depth'] -= 1


def parallel(n_cases: int) -> bool:
    """
    Whether a batch of ``n_cases`` cases runs on numba's threads (the parallel kernels).

    Not when the machine is busy (:func:`machine_busy`): the same kernels, the same results,
    on the calling thread.

    """
    return (n_cases >= PARALLEL_MIN_CASES and _CALLING_THREAD['depth'] == 0
            and not machine_busy())


# the load average (1 min) per numba thread from which the machine counts as busy: every core
# has a runnable process, so a parallel batch waits for its slowest thread to get one. At load
# 4.4-4.8 on 2 cores the envelope's core batch took 0.76-1.57x the serial reference on the
# threads, 0.68-0.95x on the calling thread (bench/bench_envelope.py --sweep)
BUSY_LOAD_PER_THREAD = 1.0
# the load average is read at most this often [s]
LOAD_READ_PERIOD_S = 1.0
_LOAD = {'read_at_s': -math.inf, 'busy': False}


def machine_busy() -> bool:
    """
    Tell whether the 1-minute load average leaves no idle core for numba's threads.

    Busy when it is at least BUSY_LOAD_PER_THREAD x numba's thread count; read at most every
    LOAD_READ_PERIOD_S (``os.getloadavg``; where there is none, never busy).

    """
    now = time.monotonic()
    if now - _LOAD['read_at_s'] >= LOAD_READ_PERIOD_S:
        try:
            load = os.getloadavg()[0]
        except OSError:
            load = 0.0
        _LOAD['busy'] = load >= BUSY_LOAD_PER_THREAD * numba.get_num_threads()
        _LOAD['read_at_s'] = now
    return _LOAD['busy']


def fallbacks() -> int:
    """How many cases the compiled path has handed to the numpy reference in this process."""
    return _FALLBACKS['cases']


def count_fallbacks(cases: int) -> None:
    """Add ``cases`` recomputed by the numpy reference (the callers of the kernels)."""
    _FALLBACKS['cases'] += int(cases)


def resolve_backend(backend: str | None) -> str:
    """
    Resolve the backend to use.

    ``backend``, or DEFAULT_BACKEND when None; 'numpy' for None while this process prepares its
    compiled kernels in the background (:func:`warm_up_in_background`).
    """
    chosen = DEFAULT_BACKEND if backend is None else backend
    if chosen not in BACKENDS:
        source = 'backend' if backend is not None else 'VED_BRIDGE_BACKEND'
        raise ValueError(f'{source} must be one of {BACKENDS}, got {chosen!r}')
    if backend is None and _BACKGROUND['state'] == 'compiling':
        return 'numpy'
    return chosen


def cached_njit(**options):
    """numba.njit with a disk cache when one can be written, else without (same code)."""
    def decorate(function):
        # nogil: the kernels touch no Python object, so threads of one process (a Dask worker
        # with several threads) run them at once
        try:
            return numba.njit(cache=True, error_model='numpy', nogil=True, **options)(function)
        except RuntimeError:              # numba: 'cannot cache function ...: no locator'
            return numba.njit(cache=False, error_model='numpy', nogil=True,
                              **options)(function)
    return decorate


@cached_njit(inline='always')
def _nmin(a, b):
    """np.minimum of two floats (NaN propagates)."""
    if a != a or b != b:
        return math.nan
    return a if a < b else b


@cached_njit(inline='always')
def _nmax(a, b):
    """np.maximum of two floats (NaN propagates)."""
    if a != a or b != b:
        return math.nan
    return a if a > b else b


@cached_njit(inline='always')
def _finite_or(value, nan, posinf, neginf):
    """np.nan_to_num of one float."""
    if value != value:
        return nan
    if value == math.inf:
        return posinf
    if value == -math.inf:
        return neginf
    return value


@cached_njit(inline='always')
def _modulus(z):
    """|z| of a complex number (no overflow guard: the responses are far from it)."""
    return math.sqrt(z.real * z.real + z.imag * z.imag)


@cached_njit(inline='always')
def _limit(best, margin):
    """:func:`.extrema._limit`: what a bound must exceed to be pursued."""
    return max(best * (1.0 + RELATIVE_TOLERANCE), best + 2.0 * margin)


@cached_njit(inline='always')
def _radius(slope, curvature, third, slack):
    """:func:`.extrema._radius` for one point (see its proof)."""
    a, b, c = third / 6.0, curvature / 2.0, slope
    slack = max(slack, 0.0)
    disc = b * b - 4.0 * a * c
    root = math.sqrt(max(disc, 0.0))
    if b < 0.0:
        s2 = (root - b) / (2.0 * a)
    else:
        s2 = -2.0 * c / (b + root)
    s1 = 2.0 * c / (root - b)
    linear = _nmin(slack / c, -b / a if b < 0.0 else 0.0)
    two_roots = disc >= 0.0 and b < 0.0 and c * s1 <= slack
    rising = _nmax(s2, linear) if two_roots else linear
    terms = _nmin(_nmin(slack / (3.0 * abs(c)), np.sqrt(slack / (3.0 * max(b, 0.0)))),
                  np.cbrt(slack / (3.0 * a)))
    radius = s2 if c <= 0.0 else rising
    radius = _finite_or(radius, 0.0, math.inf, 0.0)
    terms = _finite_or(terms, 0.0, math.inf, 0.0)
    return max(max(radius, terms), 0.0)


@cached_njit(inline='always')
def _zone(y, slope, curvature, third, limit, margin, direction, reach):
    """:func:`.extrema._zone` for one point (see its proof)."""
    sign = 1.0 if y >= 0.0 else -1.0
    value = abs(y)
    room = value + limit - margin
    radius = _nmin(_radius(direction * sign * slope, sign * curvature, third,
                           limit - margin - value), reach)
    swing = radius * (abs(slope) + radius * (abs(curvature) / 2.0 + radius * third / 6.0))
    if swing <= room:
        return _nmax(radius, 0.0)
    other = _nmin(_nmin(room / (3.0 * abs(slope)), np.sqrt(2.0 * room / (3.0 * abs(curvature)))),
                  np.cbrt(2.0 * room / third))
    other = _finite_or(other, 0.0, math.inf, -math.inf)
    zone = radius if swing <= room else _nmin(radius, other)
    return _nmax(zone, 0.0)


@cached_njit(inline='always')
def _term(cj, mj, s):
    """
    Evaluate c exp(mu s).

    A real exponent (a diffusive term) by one real exp (Re is all that counts).
    """
    if mj.imag == 0.0:
        return complex(cj.real * math.exp(mj.real * s), 0.0)
    # exp(mu s) as exp(Re) (cos Im + i sin Im): cmath.exp is the same for finite arguments,
    # but an opaque call, which costs every caller's array arguments their reference counts
    return cj * (math.exp(mj.real * s) * complex(math.cos(mj.imag * s), math.sin(mj.imag * s)))


@cached_njit()
def _derivatives(c, mu, e, s):
    """y, y', y'' at tau = s in segment e: y = Re sum_j c[j, e] exp(mu_j tau)."""
    y = 0.0
    d1 = 0.0
    d2 = 0.0
    for j in range(mu.size):
        w = _term(c[j, e], mu[j], s)
        wm = w * mu[j]
        y += w.real
        d1 += wm.real
        d2 += (wm * mu[j]).real
    return y, d1, d2


@cached_njit()
def _value(c, mu, e, s):
    """Evaluate y at tau = s in segment e."""
    y = 0.0
    for j in range(mu.size):
        y += _term(c[j, e], mu[j], s).real
    return y


@cached_njit()
def _prove(c, mu, e, origin, lo0, hi0, second, third, margin, best, stack):
    """
    Run :func:`.extrema._prove_intervals` for one interval [lo0, hi0] of segment e.

    Tau from the segment's start, depth first: zones of the Taylor bound from both ends are
    cut off, the interpolation bound drops what cannot beat best, the rest is split where
    Newton from its middle stops and the zones from there are cut off too. best = (value,
    time) is lifted by every exact value met. Returns the number of pieces left open after
    PROOF_ROUNDS splits (or PROOF_GROWTH * PROOF_ROUNDS pieces looked at).
    """
    top = 0
    stack[0, 0], stack[0, 1], stack[0, 2] = lo0, hi0, 0.0
    top = 1
    looked = 0
    left_open = 0
    while top > 0:
        top -= 1
        lo, hi, depth = stack[top, 0], stack[top, 1], stack[top, 2]
        looked += 1
        if looked > PROOF_GROWTH * PROOF_ROUNDS:
            left_open += top + 1
            break
        y_lo, s_lo, c_lo = _derivatives(c, mu, e, lo)
        y_hi, s_hi, c_hi = _derivatives(c, mu, e, hi)
        if abs(y_lo) >= best[0]:
            best[0], best[1] = abs(y_lo), origin + lo
        if abs(y_hi) >= best[0]:
            best[0], best[1] = abs(y_hi), origin + hi
        limit = _limit(best[0], margin)
        length = hi - lo
        lo, hi = (lo + _zone(y_lo, s_lo, c_lo, third, limit, margin, 1.0, length),
                  hi - _zone(y_hi, s_hi, c_hi, third, limit, margin, -1.0, length))
        if not lo < hi:
            continue
        ends = max(abs(_value(c, mu, e, lo)), abs(_value(c, mu, e, hi)))
        if not ends + second * (hi - lo) ** 2 / 8.0 + margin > _limit(best[0], margin):
            continue
        if depth >= PROOF_ROUNDS:
            left_open += 1
            continue
        tau = 0.5 * (lo + hi)
        for _ in range(NEWTON_ITERATIONS):
            _, slope, curvature = _derivatives(c, mu, e, tau)
            step = slope / curvature
            new_tau = tau - step if math.isfinite(step) else tau
            new_tau = min(max(new_tau, lo), hi)
            moved = abs(new_tau - tau) > 1e-9 * (hi - lo)
            tau = new_tau
            if not moved:
                break
        if not (tau > lo + 1e-3 * (hi - lo) and tau < hi - 1e-3 * (hi - lo)):
            tau = 0.5 * (lo + hi)
        y, slope, curvature = _derivatives(c, mu, e, tau)
        if abs(y) >= best[0]:
            best[0], best[1] = abs(y), origin + tau
        limit = _limit(best[0], margin)
        left = tau - _zone(y, slope, curvature, third, limit, margin, -1.0, tau - lo)
        right = tau + _zone(y, slope, curvature, third, limit, margin, 1.0, hi - tau)
        for a, b in ((lo, left), (right, hi)):
            if a < b:
                stack[top, 0], stack[top, 1], stack[top, 2] = a, b, depth + 1.0
                top += 1
    return left_open


@cached_njit(inline='always')
def _fast(m, step):
    """Whether :func:`_screened` bounds a term by its decay (a real exponent, fast on step)."""
    return m.imag == 0.0 and -m.real * step > 1.0


@cached_njit()
def _screened(c, sizes, mu, abs_mu, e, d, omega_max, limit, zj, ratios, known):
    """
    Whether |y| <= limit is proven on all of segment e (length d [s]) before any search.

    Most segments whose bound beats the best value cannot beat it (bench/bench_envelope.py).

    y and y' are taken at SCREEN_SAMPLES_PER_PERIOD points per period of the fastest
    exponential (the recurrence z <- z exp(mu step) from the exact start). On each step the
    cubic Hermite interpolant p of y, y' at its ends is within M4 step^4 / 384 of y
    (M4 = sum |c_j| |mu_j|^4 >= |y''''|, Re mu <= 0), and |p| is at most the largest of its
    Bernstein coefficients (y0, y0 + step y0' / 3, y1 - step y1' / 3, y1), and at most the
    largest |p| at the ends and at the roots of p' (taken when the first does not prove the
    step). The computed y and y' are within dy = margin + drift and
    dy' = (ROUNDING_MARGIN + drift rate) sum |c_j| |mu_j| of theirs, which moves p by at
    most dy + (8 / 27) step dy' (the Hermite basis: |h00| + |h01| <= 1, |h10|, |h11| <=
    4 / 27); p is evaluated within 4e-15 of the sum of its coefficients' moduli. A real
    exponent faster than one step (:func:`_fast`: the fractional model's fast diffusive
    terms) is left out of p: together they are at most sum |c| exp(-r t) at the step's
    start, r the slowest of their rates. Each product of the recurrence adds at most
    2 RECURRENCE_STEP_ERROR of the terms' size (twice the search's allowance). ``zj`` (3, J)
    is a work array; ``ratios`` (J, E) and ``known`` (E,) keep exp(mu step) of each segment
    screened for the next output of the same exponents and segments (a deck's sensors and
    quantities, :func:`_deck_case`; ``known`` of size 0: not kept).
    """
    n_j = mu.size
    n_screen = max(1, int(math.ceil(d * omega_max / (2.0 * math.pi)
                                    * SCREEN_SAMPLES_PER_PERIOD)))
    step = d / n_screen
    amplitude = 0.0
    first = 0.0
    fourth = 0.0
    fast0 = 0.0                 # the fast terms' sum of |c|, falling at least as the slowest
    slowest = math.inf
    for j in range(n_j):
        size = sizes[j, e]
        amplitude += size
        if _fast(mu[j], step):
            fast0 += size
            slowest = min(slowest, -mu[j].real)
        else:
            first += size * abs_mu[0, j]
            fourth += size * abs_mu[1, j] * abs_mu[1, j]
    fade = math.exp(-slowest * step) * (1.0 + 1e-15) if fast0 > 0.0 else 0.0
    margin = ROUNDING_MARGIN * amplitude
    drift = 2.0 * n_screen * RECURRENCE_STEP_ERROR
    slack = (margin + drift * amplitude
             + (8.0 / 27.0) * step * (ROUNDING_MARGIN + drift) * first)
    error = fourth * step ** 4 / 384.0 + slack
    if error > SCREEN_MAX_ERROR * limit:    # fast terms (diffusive ones): left to the search
        return False
    kept = known.size > 0
    if kept and not known[e]:
        for j in range(n_j):
            if not _fast(mu[j], step):
                ratios[j, e] = _term(1.0 + 0j, mu[j], step)
        known[e] = True
    y0 = 0.0
    slope0 = 0.0
    for j in range(n_j):
        if not _fast(mu[j], step):
            zj[0, j] = c[j, e]
            zj[2, j] = ratios[j, e] if kept else _term(1.0 + 0j, mu[j], step)
            y0 += zj[0, j].real
            slope0 += (zj[0, j] * mu[j]).real
    for _ in range(n_screen):
        y1 = 0.0
        slope1 = 0.0
        fast1 = fast0 * fade
        for j in range(n_j):
            if not _fast(mu[j], step):
                zj[0, j] *= zj[2, j]
                y1 += zj[0, j].real
                slope1 += (zj[0, j] * mu[j]).real
        # p(s) = a + b s + q s^2 + r s^3 on s in [0, 1]
        a = y0
        b = step * slope0
        q = 3.0 * (y1 - y0) - step * (2.0 * slope0 + slope1)
        r = 2.0 * (y0 - y1) + step * (slope0 + slope1)
        # the fast terms, each |c| exp(-r tau) falling: their largest on the step at its start
        rounding = 4e-15 * (abs(a) + abs(b) + abs(q) + abs(r)) + fast0
        top = max(abs(y0), abs(y1))
        # first the Bernstein coefficients of p (|p| <= the largest), no root needed
        hull = max(top, max(abs(y0 + b / 3.0), abs(y1 - step * slope1 / 3.0)))
        if not hull + error + rounding > limit:
            y0 = y1
            slope0 = slope1
            fast0 = fast1
            continue
        # roots of p'(s) = b + 2 q s + 3 r s^2
        if r != 0.0:
            disc = q * q - 3.0 * r * b
            if disc >= 0.0:
                root = -(q + math.copysign(math.sqrt(disc), q))
                s1 = root / (3.0 * r)
                if 0.0 < s1 and s1 < 1.0:
                    top = max(top, abs(a + s1 * (b + s1 * (q + s1 * r))))
                if root != 0.0:
                    s2 = b / root
                    if 0.0 < s2 and s2 < 1.0:
                        top = max(top, abs(a + s2 * (b + s2 * (q + s2 * r))))
        elif q != 0.0:
            s1 = -b / (2.0 * q)
            if 0.0 < s1 and s1 < 1.0:
                top = max(top, abs(a + s1 * (b + s1 * q)))
        if top + error + rounding > limit:
            return False
        y0 = y1
        slope0 = slope1
        fast0 = fast1
    return True


@cached_njit()
def _search_segment(c, sizes, mu, abs_mu, e, start, d, omega_max, best, samples, newton, zj,
                    pending, pending_count):
    """
    Run the sampling method on segment e of length d [s].

    Samples (by the recurrence z(tau + h) = z(tau) exp(mu h) within pieces of
    SEARCH_PIECE_SAMPLES, each piece's first sample exact), Newton from the sampled maxima that
    can still win, then the proof of every pair of samples whose bound beats best: what the
    Taylor zones around the Newton points do not already prove of each pair is appended to
    ``pending`` (rows e, lo, hi, M2, M3, margin, pair bound; ``pending_count`` of them) for
    :func:`case_extrema` to prove, which leaves room for every pair the segment can add before
    calling. ``abs_mu`` (3, J) holds |mu_j|, |mu_j|^2, |mu_j|^3; ``samples`` (4,
    SEARCH_PIECE_SAMPLES: |y| refined, |y| sampled, tau, pair bound), ``newton`` (6,
    SEARCH_PIECE_SAMPLES: Newton point, y, y', y'' there, its zones) and ``zj`` (3, J: the
    terms, their ratio exp(mu h) from one sample to the next) are work arrays. Returns the
    number of intervals left open.

    Calls nothing that is not inlined: numba increments and decrements the reference count
    of every array argument of a function that makes an opaque call (an atomic operation
    each, 28 % of the envelope's time when _prove and _zone were called from here).
    """
    n_j = mu.size
    amplitude = 0.0
    second = 0.0
    third = 0.0
    for j in range(n_j):
        size = sizes[j, e]
        amplitude += size
        second += size * abs_mu[1, j]
        third += size * abs_mu[2, j]
    margin = ROUNDING_MARGIN * amplitude
    periods = d * omega_max / (2.0 * math.pi)
    counts = max(3, int(math.ceil(periods * SEARCH_SAMPLES_PER_PERIOD)) + 1)
    h = d / (counts - 1)
    n_pieces = -(-(counts - 1) // (SEARCH_PIECE_SAMPLES - 1))
    interpolation = second * h * h / 8.0
    for j in range(n_j):
        zj[1, j] = _term(1.0 + 0j, mu[j], h)
    left_open = 0
    for piece in range(n_pieces):
        offset = piece * (SEARCH_PIECE_SAMPLES - 1) * h
        n_samples = min(SEARCH_PIECE_SAMPLES, counts - piece * (SEARCH_PIECE_SAMPLES - 1))
        piece_length = (n_samples - 1) * h
        for j in range(n_j):
            zj[0, j] = c[j, e] if piece == 0 else _term(c[j, e], mu[j], offset)
        # sample k is k products away from its piece's exact first sample: each adds at most
        # RECURRENCE_STEP_ERROR of |z_j| <= |c_j| (|exp(mu h)| <= 1)
        drift = (n_samples - 1) * RECURRENCE_STEP_ERROR * amplitude
        piece_best = 0.0
        for k in range(n_samples):
            y = 0.0
            for j in range(n_j):
                y += zj[0, j].real
                zj[0, j] *= zj[1, j]
            samples[0, k] = abs(y)
            samples[1, k] = samples[0, k]
            samples[2, k] = k * h
            newton[0, k] = -1.0                    # no Newton point from this sample
            newton[4, k] = math.nan                # its zones: not taken yet
            piece_best = max(piece_best, samples[0, k])
        case_best = max(best[0], piece_best)
        # rigorous bound of |y| between samples k and k + 1: linear interpolation (M2 h^2 / 8)
        for k in range(n_samples - 1):
            samples[3, k] = max(samples[1, k], samples[1, k + 1]) + interpolation + margin + drift
        for k in range(n_samples):
            is_max = ((k == 0 or samples[0, k] >= samples[0, k - 1])
                      and (k == n_samples - 1 or samples[0, k] >= samples[0, k + 1]))
            if not is_max:
                continue
            open_pair = ((k + 1 < n_samples and samples[3, k] > case_best)
                         or (k > 0 and samples[3, k - 1] > case_best))
            if not open_pair:
                continue
            t = k * h
            lo = max(0.0, t - h)
            hi = min(piece_length, t + h)
            settled = False
            y = 0.0
            d1 = 0.0
            d2 = 0.0
            for _ in range(NEWTON_ITERATIONS):
                y, d1, d2 = _derivatives(c, mu, e, offset + t)
                t_new = t - d1 / d2
                if not math.isfinite(t_new):
                    t_new = t
                t_new = min(max(t_new, lo), hi)
                if abs(t_new - t) <= 1e-9 * h:    # converged: y is the value at t (reported)
                    settled = True
                    break
                t = t_new
            if settled:                              # y, y', y'' at t: zones proven from it
                newton[0, k], newton[1, k], newton[2, k], newton[3, k] = t, y, d1, d2
            refined = abs(y) if settled else abs(_value(c, mu, e, offset + t))
            if refined >= samples[0, k]:
                samples[0, k] = refined
                samples[2, k] = t
        for k in range(n_samples):
            if samples[0, k] >= best[0]:
                best[0], best[1] = samples[0, k], start + offset + samples[2, k]
        limit = _limit(best[0], margin)
        for k in range(n_samples - 1):
            pair_bound = samples[3, k]
            if pair_bound > limit:
                lo = k * h
                hi = (k + 1) * h
                # what the Taylor zones around the Newton points prove (|y| <= limit there;
                # limit only grows): Newton from sample q stays within [q - 1, q + 1] samples
                for q in range(max(0, k - 1), min(n_samples, k + 3)):
                    if newton[0, q] < 0.0:
                        continue
                    if newton[4, q] != newton[4, q]:        # not yet taken (NaN)
                        t = newton[0, q]
                        newton[4, q] = t - _zone(newton[1, q], newton[2, q], newton[3, q], third,
                                                 limit, margin, -1.0, t)
                        newton[5, q] = t + _zone(newton[1, q], newton[2, q], newton[3, q], third,
                                                 limit, margin, 1.0, piece_length - t)
                    if newton[4, q] <= lo and lo < newton[5, q]:
                        lo = newton[5, q]
                    if newton[4, q] < hi and hi <= newton[5, q]:
                        hi = newton[4, q]
                if not lo < hi:
                    continue
                at = int(pending_count[0])
                if at < pending.shape[0]:      # proven once every segment has been searched
                    pending[at, 0], pending[at, 1], pending[at, 2] = e, offset + lo, offset + hi
                    pending[at, 3], pending[at, 4], pending[at, 5] = second, third, margin
                    pending[at, 6] = pair_bound
                    pending_count[0] += 1
                else:          # never: case_extrema makes room first (else counted open)
                    left_open += 1
    return left_open


@cached_njit()
def _envelope_bound(c, sizes, mu, e, d):
    """:func:`.extrema._envelope_bound` of segment e (length d [s]; sizes = |c|)."""
    at = 0
    for j in range(mu.size):
        if sizes[j, e] > sizes[at, e]:
            at = j
    mu0 = mu[at]
    total = 0j
    spread = 0.0
    for j in range(mu.size):
        total += c[j, e]
        rel = mu[j] - mu0
        # max(1, exp(x)) is 1 for x <= 0: no exponential to take
        grow = math.exp(rel.real * d) if rel.real > 0.0 else 1.0
        spread += sizes[j, e] * _nmin(_modulus(rel) * d * grow, 1.0 + grow)
    return (math.exp(mu0.real * d) if mu0.real > 0.0 else 1.0) * (_modulus(total) + spread)


@cached_njit()
def _sift_down(work, heap, at, size):
    """Restore the max-heap ``heap`` (indices into the keys ``work[3]``) below position ``at``."""
    while True:
        child = 2 * at + 1
        if child >= size:
            return
        if child + 1 < size and work[3, heap[child + 1]] > work[3, heap[child]]:
            child += 1
        if not work[3, heap[child]] > work[3, heap[at]]:
            return
        heap[at], heap[child] = heap[child], heap[at]
        at = child


@cached_njit(inline='always')
def _room(d, omega_max):
    """Count the most pairs of samples :func:`_search_segment` sets aside on a segment of d [s]."""
    return int(math.ceil(d * omega_max / (2.0 * math.pi) * SEARCH_SAMPLES_PER_PERIOD)) + 3


@cached_njit()
def case_extrema(c, sizes, mu, starts, durations, best, work, heap, abs_mu, stack, samples,
                 newton, zj, pending, pending_count):
    """
    Return :func:`kept_case_extrema` with nothing kept from one call to the next.

    The exact max |y| of one case into ``best``; arguments as there.
    """
    return kept_case_extrema(c, sizes, mu, starts, durations, best, work, heap, abs_mu, stack,
                             samples, newton, zj, pending, pending_count,
                             np.empty((0, 0), np.complex128), np.empty(0, np.bool_))


@cached_njit()
def kept_case_extrema(c, sizes, mu, starts, durations, best, work, heap, abs_mu, stack,
                      samples, newton, zj, pending, pending_count, ratios, known):
    """
    Exact max |y| of one case, y = Re sum_j c[j, e] exp(mu_j (t - starts[e])) on segment e.

    ``sizes`` (J, E) holds |c| (computed once by the caller), or for a growing term
    (Re mu > 0) its largest modulus on the segment, |c| exp(Re mu d): every bound below is
    built on sizes, so it then holds for growing terms too. ``best`` (2,) receives
    (max |y|, its time [s]). Work arrays (:func:`_case_work`): ``work`` (5, E + 1), ``heap``
    (E,), ``abs_mu`` (3, J), ``stack``, ``samples`` (4, SEARCH_PIECE_SAMPLES), ``newton`` (6,
    SEARCH_PIECE_SAMPLES), ``zj`` (3, J), ``pending``
    (PENDING_INTERVALS, 7), ``pending_count`` (1,). Segments are searched in the order of
    their bound, highest first (a max-heap; the envelope bound is taken when a segment reaches
    the top), and the search stops at the first bound that cannot beat the best value: every
    bound left is lower. ``ratios`` (J, E) and ``known`` (E,): the screen's factors kept for
    the next call with the same ``mu`` and ``durations`` (:func:`_screened`; the caller sets
    ``known`` False when they change; size 0: none kept).
    Returns the number of intervals the proof left open (0: the value is proven).
    """
    n_j, n_e = c.shape
    omega_max = 0.0
    for j in range(n_j):
        omega_max = max(omega_max, abs(mu[j].imag))
        abs_mu[0, j] = _modulus(mu[j])
        abs_mu[1, j] = abs_mu[0, j] * abs_mu[0, j]
        abs_mu[2, j] = abs_mu[1, j] * abs_mu[0, j]
    best[0], best[1] = -1.0, starts[0]
    for e in range(n_e):
        y = 0.0
        for j in range(n_j):
            y += c[j, e].real
        work[1, e] = abs(y)
        if work[1, e] > best[0]:
            best[0], best[1] = work[1, e], starts[e]
    work[1, n_e] = abs(_value(c, mu, n_e - 1, durations[n_e - 1]))
    if work[1, n_e] > best[0]:
        best[0], best[1] = work[1, n_e], starts[n_e - 1] + durations[n_e - 1]
    size = 0
    for e in range(n_e):
        d = durations[e]
        if d <= 0.0:
            continue
        amplitude = 0.0
        second = 0.0
        for j in range(n_j):
            magnitude = sizes[j, e]
            amplitude += magnitude
            second += magnitude * abs_mu[1, j]
        work[2, e] = amplitude
        # |y| <= sum |c_j| (Re mu <= 0); |y| <= max |y(ends)| + M2 d^2 / 8 (M2 >= |y''|)
        work[0, e] = min(amplitude, max(work[1, e], work[1, e + 1]) + second * d * d / 8.0)
        work[3, e] = work[0, e] + ROUNDING_MARGIN * amplitude
        work[4, e] = 0.0
        if work[3, e] > best[0] * (1.0 + RELATIVE_TOLERANCE):     # else never searched
            heap[size] = e
            size += 1
    for at in range(size // 2 - 1, -1, -1):
        _sift_down(work, heap, at, size)
    pending_count[0] = 0
    longest = 0
    for e in range(n_e):
        longest = max(longest, _room(durations[e], omega_max))
    if longest > pending.shape[0]:      # rare (a long free vibration): once, before the search
        pending = np.empty((longest, 7))
    left_open = 0
    while size > 0:
        e = heap[0]
        # every other segment's bound is at most work[3, e]: none can beat the best value
        if not work[3, e] > best[0] * (1.0 + RELATIVE_TOLERANCE):
            break
        margin = ROUNDING_MARGIN * work[2, e]
        if work[4, e] == 0.0:                 # first time at the top: the envelope bound too
            work[4, e] = 1.0
            tighter = _envelope_bound(c, sizes, mu, e, durations[e])
            if tighter < work[0, e]:
                work[0, e] = tighter
                work[3, e] = tighter + margin
                _sift_down(work, heap, 0, size)
                continue
        size -= 1
        heap[0] = heap[size]
        _sift_down(work, heap, 0, size)
        if work[0, e] + margin > _limit(best[0], margin):
            # most such segments cannot beat the best value: the screen proves it cheaply
            if _screened(c, sizes, mu, abs_mu, e, durations[e], omega_max,
                         _limit(best[0], margin), zj, ratios, known):
                continue
            # room for every pair of samples the segment can set aside: the pairs set aside
            # so far are proven first when it is short (against a lower best: still proven)
            if pending_count[0] + _room(durations[e], omega_max) > pending.shape[0]:
                left_open += _prove_pending(c, mu, starts, best, stack, pending, pending_count)
            left_open += _search_segment(c, sizes, mu, abs_mu, e, starts[e], durations[e],
                                         omega_max, best, samples, newton, zj, pending,
                                         pending_count)
    # the pairs of samples set aside: what the final best still leaves open is proven
    left_open += _prove_pending(c, mu, starts, best, stack, pending, pending_count)
    return left_open


@cached_njit()
def _prove_pending(c, mu, starts, best, stack, pending, pending_count):
    """Prove the pairs of samples set aside whose bound still beats best; empty the list."""
    left_open = 0
    for p in range(pending_count[0]):
        margin = pending[p, 5]
        if pending[p, 6] > _limit(best[0], margin):
            e = int(pending[p, 0])
            left_open += _prove(c, mu, e, starts[e], pending[p, 1], pending[p, 2],
                                pending[p, 3], pending[p, 4], margin, best, stack)
    pending_count[0] = 0
    return left_open


@cached_njit()
def _case_work(n_j, n_e):
    """Allocate the work arrays of :func:`case_extrema` for J exponents and E segments."""
    return (np.empty(2), np.empty((5, n_e + 1)), np.empty(n_e, np.int64), np.empty((3, n_j)),
            np.empty((2 * PROOF_ROUNDS + 8, 3)), np.empty((4, SEARCH_PIECE_SAMPLES)),
            np.empty((6, SEARCH_PIECE_SAMPLES)),
            np.empty((3, n_j), np.complex128),
            np.empty((PENDING_INTERVALS, 7)), np.zeros(1, np.int64))


@cached_njit()
def _segment_block(block, coef, mu, starts, durations, peak, time, left_open):
    """
    Cases block, block + B, block + 2 B, ..

    (B blocks) of :func:`segment_extrema_kernel`, with one set of work arrays: every thread's
    share of the blocks spans the whole batch.
    """
    n_j, n_k, n_e = coef.shape
    (best, work, heap, abs_mu, stack, samples, newton, zj, pending,
     pending_count) = _case_work(n_j, n_e)
    c = np.empty((n_j, n_e), np.complex128)
    sizes = np.empty((n_j, n_e))
    m = np.empty(n_j, np.complex128)
    case_starts = np.empty(n_e)
    case_durations = np.empty(n_e)
    n_blocks = -(-n_k // BLOCK_CASES)
    for k in range(block, n_k, n_blocks):
        # copied element by element into this thread's arrays: a view of the shared inputs
        # would have every thread increment one reference count (an atomic, contended)
        for j in range(n_j):
            m[j] = mu[j, k]
            for e in range(n_e):
                if m[j].imag == 0.0:
                    # a real exponent's term is Re(c) exp(mu tau): Re c is all that counts
                    # (as in _batch_block), and |Re c| bounds it
                    c[j, e] = coef[j, k, e].real
                    sizes[j, e] = abs(c[j, e].real)
                else:
                    c[j, e] = coef[j, k, e]
                    sizes[j, e] = _modulus(c[j, e])
                if m[j].real > 0.0 and sizes[j, e] > 0.0:
                    # a growing term (a deck's exp(+beta v t)): its largest modulus on the
                    # segment, |c| exp(Re mu d), is the size every bound is built on
                    sizes[j, e] *= math.exp(m[j].real * durations[k, e])
        for e in range(n_e):
            case_starts[e] = starts[k, e]
            case_durations[e] = durations[k, e]
        left_open[k] = case_extrema(c, sizes, m, case_starts, case_durations, best, work, heap,
                                    abs_mu, stack, samples, newton, zj, pending, pending_count)
        peak[k], time[k] = best[0], best[1]


@cached_njit(parallel=True)
def segment_extrema_kernel(coef, mu, starts, durations):
    """
    :func:`.extrema.segment_extrema` compiled.

    Coef (J, K, E), mu (J, K), starts and durations (K, E). Returns peak (K,), time (K,) and the
    intervals left open (K,). Blocks of BLOCK_CASES cases in parallel.
    """
    n_k = coef.shape[1]
    peak, time, left_open = np.empty(n_k), np.empty(n_k), np.zeros(n_k, np.int64)
    for block in numba.prange(-(-n_k // BLOCK_CASES)):
        _segment_block(block, coef, mu, starts, durations, peak, time, left_open)
    return peak, time, left_open


@cached_njit()
def segment_extrema_kernel_serial(coef, mu, starts, durations):
    """:func:`segment_extrema_kernel` on the calling thread."""
    n_k = coef.shape[1]
    peak, time, left_open = np.empty(n_k), np.empty(n_k), np.zeros(n_k, np.int64)
    for block in range(-(-n_k // BLOCK_CASES)):
        _segment_block(block, coef, mu, starts, durations, peak, time, left_open)
    return peak, time, left_open


@cached_njit()
def _value_at(c, mu, times, t, order):
    """:func:`.solver._value_at` for one case: y^(order)(t), c the states (J, E)."""
    seg = -1
    for e in range(times.size):
        if times[e] <= t:
            seg += 1
    if t < times[0]:
        return 0.0
    seg = max(seg, 0)
    tau = t - times[seg]
    total = 0.0
    for j in range(mu.size):
        factor = 1.0 + 0j
        for _ in range(order):          # mu^order by products (a complex power is a call)
            factor *= mu[j]
        total += (_term(c[j, seg], mu[j], tau) * factor).real
    return total


@cached_njit(inline='always')
def _spread(n):
    """
    Return a step coprime with n near 0.618 n.

    Blocks b -> b * step mod n visits 0..n-1 once each, so that a thread's contiguous share of
    blocks is spread over the whole range.
    """
    step = max(1, int(0.618 * n))
    while True:
        a, b = step, n
        while b:
            a, b = b, a % b
        if a == 1:
            return step
        step += 1


@cached_njit(inline='always')
def _case_arrays(n_j, n_e):
    """Allocate the work arrays of :func:`_batch_case` for J exponents and E events."""
    return (np.empty((n_j, n_e), np.complex128), np.empty((n_j, n_e), np.complex128),
            np.empty((n_j, n_e)), np.empty((n_j, n_e)), np.empty(n_j, np.complex128),
            np.empty(n_j, np.complex128), np.empty(n_j, np.complex128), np.empty(n_j),
            np.empty(n_e), np.empty(n_e))


@cached_njit()
def _batch_case(i, s, case, out, positions, loads, kind, which, decay, residues, exponents,
                speeds, tail, arrays, work):
    """
    Compute one case of :func:`batch_kernel`: train i at speed s into ``out[case]``.

    ``arrays`` from :func:`_case_arrays`, ``work`` from :func:`_case_work`: the states, then
    both searches.
    """
    states, acc, sizes, acc_sizes, mu, current, mu2, abs_mu2, times, durations = arrays
    (best, work_, heap, abs_mu, stack, samples, newton, zj, pending, pending_count) = work
    n_e = positions.shape[1]
    n_j = exponents.shape[1]
    for j in range(n_j):         # this thread's copy (see _segment_block)
        mu[j] = exponents[s, j]
    for j in range(n_j):
        mu2[j] = mu[j] * mu[j]
        abs_mu2[j] = _modulus(mu2[j])
    # the events in order, every exponent's state at each (independent recursions)
    for j in range(n_j):
        current[j] = 0.0
    for e in range(n_e):
        gap, load, which_residue = which[i, e], loads[i, e], kind[i, e]
        for j in range(n_j):
            if mu[j].imag == 0.0:
                # a real exponent's term is Re(S_j) exp(mu_j tau): only Re S_j is carried
                # (exp(mu_j gap / v) is real), which also tightens the bounds from |S_j|
                real = (current[j].real * decay[s, gap, j].real
                        + load * residues[s, which_residue, j].real)
                current[j] = real
                states[j, e] = real
                acc[j, e] = real * mu2[j].real
                sizes[j, e] = abs(real)
            else:
                current[j] = (current[j] * decay[s, gap, j]
                              + load * residues[s, which_residue, j])
                states[j, e] = current[j]
                acc[j, e] = current[j] * mu2[j]
                sizes[j, e] = _modulus(current[j])
            acc_sizes[j, e] = sizes[j, e] * abs_mu2[j]
    for e in range(n_e):
        times[e] = positions[i, e] / speeds[s]
    for e in range(n_e - 1):
        durations[e] = times[e + 1] - times[e]
    durations[n_e - 1] = tail
    left = case_extrema(acc, acc_sizes, mu, times, durations, best, work_, heap, abs_mu,
                        stack, samples, newton, zj, pending, pending_count)
    out[case, 0], out[case, 1] = best[0], best[1]
    out[case, 2] = _value_at(states, mu, times, best[1], 0)
    left += case_extrema(states, sizes, mu, times, durations, best, work_, heap, abs_mu, stack,
                         samples, newton, zj, pending, pending_count)
    out[case, 3], out[case, 4] = best[0], best[1]
    out[case, 5] = _value_at(states, mu, times, best[1], 2)
    out[case, 6] = left


@cached_njit()
def _batch_block(block, out, positions, loads, kind, which, decay, residues, exponents, speeds,
                 tail):
    """
    Compute the cases of one speed of :func:`batch_kernel` (every train, case = train * S + speed).

    With one set of work arrays (:func:`_batch_case`). Block b is speed b * _spread(S) mod S,
    so that every thread's contiguous share of the blocks spans all speeds, and the speed's
    decay factors stay in cache for all its trains (with the fractional model's exponents
    they are 11 MB for the whole envelope).
    """
    n_t, n_e = positions.shape
    n_s, n_j = exponents.shape
    arrays = _case_arrays(n_j, n_e)
    work = _case_work(n_j, n_e)
    s = (block * _spread(n_s)) % n_s
    for i in range(n_t):
        _batch_case(i, s, i * n_s + s, out, positions, loads, kind, which, decay, residues,
                    exponents, speeds, tail, arrays, work)


@cached_njit(parallel=True)
def batch_kernel(positions, loads, kind, which, decay, residues, exponents, speeds, tail):
    """
    Event states and exact peaks of every train x speed (:func:`.solver.batch_peaks`).

    positions, loads (T, E) [m], [N]; kind (T, E) the index of each event's residues (0 entry,
    1 exit of a point load; the four events of a patch, :func:`.solver.patch_residues`);
    which (T, E) the index of each event's gap in ``decay`` (S, G, J) = exp(mu gap / v);
    residues (S, K, J) of one unit event of each kind; exponents (S, J); speeds (S,) [m/s];
    tail the free vibration followed [s].
    Returns (T * S, 7): peak acceleration, its time, displacement there, peak displacement,
    its time, acceleration there, intervals left open. The speeds in parallel (one block
    each, :func:`_batch_block`); each case is computed alone (the result does not depend on
    the threads).
    """
    n_cases = positions.shape[0] * exponents.shape[0]
    out = np.empty((n_cases, 7))
    for block in numba.prange(exponents.shape[0]):
        _batch_block(block, out, positions, loads, kind, which, decay, residues, exponents,
                     speeds, tail)
    return out


@cached_njit()
def batch_kernel_serial(positions, loads, kind, which, decay, residues, exponents, speeds,
                        tail):
    """:func:`batch_kernel` on the calling thread (small batches: no thread start-up)."""
    n_cases = positions.shape[0] * exponents.shape[0]
    out = np.empty((n_cases, 7))
    for block in range(exponents.shape[0]):
        _batch_block(block, out, positions, loads, kind, which, decay, residues, exponents,
                     speeds, tail)
    return out


@cached_njit()
def pairs_kernel_serial(positions, loads, kind, which, decay, residues, exponents, speeds,
                        tail, case_train, case_speed):
    """
    :func:`batch_kernel` for a list of cases on the calling thread (train, speed) pairs.

    Case c is train ``case_train[c]`` at speed ``case_speed[c]`` (indices into the first axes
    of ``positions`` and ``exponents``): every train's own speeds in one call (the refinement
    of an envelope's maxima, :func:`..sweep.envelope`). Returns (C, 7) as batch_kernel; each
    case is computed as there (the same result as in a batch of its own).
    """
    out = np.empty((case_train.size, 7))
    arrays = _case_arrays(exponents.shape[1], positions.shape[1])
    work = _case_work(exponents.shape[1], positions.shape[1])
    for c in range(case_train.size):
        _batch_case(case_train[c], case_speed[c], c, out, positions, loads, kind, which, decay,
                    residues, exponents, speeds, tail, arrays, work)
    return out


@cached_njit(inline='always')
def _decay_factors(gaps, per_metre):
    """Allocate :func:`decay_factors`' output, the forced terms' (same at every speed) set."""
    n_s, n_j = per_metre.shape
    out = np.empty((n_s, gaps.size, n_j), np.complex128)
    same = np.empty(n_j, np.bool_)
    for j in range(n_j):
        same[j] = True
        for s in range(n_s):
            same[j] = same[j] and abs(per_metre[s, j] - per_metre[0, j]) <= (
                1e-15 * _modulus(per_metre[0, j]))
    for g in range(gaps.size):
        for j in range(n_j):
            if same[j]:
                out[0, g, j] = _term(1.0 + 0j, per_metre[0, j], gaps[g])
    return out, same


@cached_njit(parallel=True)
def decay_factors(gaps, per_metre):
    """
    exp(per_metre[s, j] gaps[g]) as (S, G, J) [-].

    The event recursion's decay factors for each speed s, distinct gap g [m] and exponent j
    [1/m]; a real exponent by the real exponential, a forced one (the same at every speed)
    computed once. Speeds in parallel.
    """
    out, same = _decay_factors(gaps, per_metre)
    for s in numba.prange(per_metre.shape[0]):
        for g in range(gaps.size):
            for j in range(per_metre.shape[1]):
                out[s, g, j] = (out[0, g, j] if same[j]
                                else _term(1.0 + 0j, per_metre[s, j], gaps[g]))
    return out


@cached_njit()
def decay_factors_serial(gaps, per_metre):
    """:func:`decay_factors` on the calling thread (the same values)."""
    out, same = _decay_factors(gaps, per_metre)
    for s in range(per_metre.shape[0]):
        for g in range(gaps.size):
            for j in range(per_metre.shape[1]):
                out[s, g, j] = (out[0, g, j] if same[j]
                                else _term(1.0 + 0j, per_metre[s, j], gaps[g]))
    return out


@cached_njit()
def propagate(state, mu, dt):
    """Advance the state: state *= exp(mu dt) in place (the live engine between samples)."""
    for j in range(state.size):
        state[j] *= cmath.exp(mu[j] * dt)


@cached_njit()
def response_sums(state, mu, out):
    """
    Add the response sums to out (the live engine's sample).

    out += Re sum_j state_j mu_j^d for d = 0, 1, 2 (one pass).
    """
    for j in range(state.size):
        z = state[j]
        out[0] += z.real
        z = z * mu[j]
        out[1] += z.real
        z = z * mu[j]
        out[2] += z.real


# ------------------------------------------------------------------ a deck given by its modes
#
# :func:`.deck_solver.deck_batch_peaks` compiled, case by case: the event recursion of
# :func:`.deck_solver.event_states` (Re mu <= 0 forwards from 0 before the first event,
# Re mu > 0 backwards from 0 after the last one), once per case for every sensor (the modal
# states; a sensor's are phi(x) times them), then each sensor's two certified searches
# (:func:`case_extrema`, growing terms sized |c| exp(Re mu d) as :func:`_segment_block`).


@cached_njit()
def _deck_shared(gaps, per_metre):
    """
    Return the decay factors the same at every speed (G, J) and which exponents they are (J,).

    exp(per_metre[0, j] gaps[g]) for the exponents whose per_metre [1/m] is the same at every
    speed (a deck's forced terms: i beta, -beta, +beta), as :func:`_decay_factors`.
    """
    n_s, n_j = per_metre.shape
    same = np.empty(n_j, np.bool_)
    for j in range(n_j):
        same[j] = True
        for s in range(n_s):
            same[j] = same[j] and abs(per_metre[s, j] - per_metre[0, j]) <= (
                1e-15 * _modulus(per_metre[0, j]))
    shared = np.empty((gaps.size, n_j), np.complex128)
    for g in range(gaps.size):
        for j in range(n_j):
            shared[g, j] = _term(1.0 + 0j, per_metre[0, j], gaps[g]) if same[j] else 0j
    return shared, same


@cached_njit(inline='always')
def _deck_arrays(n_j, n_e):
    """Allocate the work arrays of :func:`_deck_case` for J exponents and E events."""
    return (np.empty((n_j, n_e), np.complex128), np.empty((n_j, n_e), np.complex128),
            np.empty((n_j, n_e), np.complex128), np.empty((n_j, n_e)), np.empty((n_j, n_e)),
            np.empty(n_j, np.complex128), np.empty(n_j, np.complex128),
            np.empty(n_j, np.complex128), np.empty(n_j), np.empty(n_e), np.empty(n_e),
            np.empty((n_j, n_e), np.complex128), np.empty((n_j, n_e)),
            np.empty((n_j, n_e), np.complex128), np.empty(n_e, np.bool_))


@cached_njit()
def _deck_case(i, s, case, n_e, out, positions, loads, kind, which, decay, residues,
               exponents, backward, speeds, tail, weights, arrays, work):
    """
    Compute one case of :func:`deck_kernel`: train i at speed s into ``out[case]`` (R, 7).

    Its first ``n_e`` events (the arrays' size), the last one followed by ``tail`` [s].
    ``decay`` (G, J) this speed's factors, exp(-mu gap / v) for the exponents run
    ``backward``; ``arrays`` from :func:`_deck_arrays`, ``work`` from :func:`_case_work`.
    """
    (unit, states, acc, sizes, acc_sizes, mu, current, mu2, abs_mu2, times, durations,
     unit_acc, unit_sizes, ratios, known) = arrays
    (best, work_, heap, abs_mu, stack, samples, newton, zj, pending, pending_count) = work
    n_j = exponents.shape[1]
    for j in range(n_j):         # this thread's copy (see _segment_block)
        mu[j] = exponents[s, j]
        mu2[j] = mu[j] * mu[j]
        abs_mu2[j] = _modulus(mu2[j])
        current[j] = 0.0
    # forwards: S_e = S_{e-1} exp(mu dt_e) + P_e r_e (a real exponent: Re S only, as
    # _batch_case)
    for e in range(n_e):
        gap, load, which_residue = which[i, e], loads[i, e], kind[i, e]
        for j in range(n_j):
            if backward[j]:
                continue
            if mu[j].imag == 0.0:
                current[j] = (current[j].real * decay[gap, j].real
                              + load * residues[s, which_residue, j].real)
            else:
                current[j] = current[j] * decay[gap, j] + load * residues[s, which_residue, j]
            unit[j, e] = current[j]
    # backwards: S_e = (S_{e+1} - P_{e+1} r_{e+1}) exp(-mu dt_{e+1}) from 0 after the last
    for j in range(n_j):
        if backward[j]:
            unit[j, n_e - 1] = 0.0
    for e in range(n_e - 2, -1, -1):
        gap, load, which_residue = which[i, e + 1], loads[i, e + 1], kind[i, e + 1]
        for j in range(n_j):
            if not backward[j]:
                continue
            if mu[j].imag == 0.0:
                current[j] = ((current[j].real - load * residues[s, which_residue, j].real)
                              * decay[gap, j].real)
            else:
                current[j] = (current[j] - load * residues[s, which_residue, j]) * decay[gap, j]
            unit[j, e] = current[j]
    for e in range(n_e):
        times[e] = positions[i, e] / speeds[s]
    for e in range(n_e - 1):
        durations[e] = times[e + 1] - times[e]
    durations[n_e - 1] = tail
    for e in range(n_e):
        known[e] = False        # the screen's factors: kept for all of this case's outputs
    # what every sensor shares: the states' second derivatives and sizes (a growing term's
    # largest modulus on the segment, |c| exp(Re mu d), as _segment_block), phi times these
    for j in range(n_j):
        growing = mu[j].real > 0.0
        for e in range(n_e):
            if mu[j].imag == 0.0:
                unit_acc[j, e] = unit[j, e].real * mu2[j].real
                size = abs(unit[j, e].real)
            else:
                unit_acc[j, e] = unit[j, e] * mu2[j]
                size = _modulus(unit[j, e])
            if growing and size > 0.0:
                size *= math.exp(mu[j].real * durations[e])
            unit_sizes[j, e] = size
    for r in range(weights.shape[0]):
        for j in range(n_j):
            w = weights[r, j]
            scale = abs(w)
            scale_acc = scale * abs_mu2[j]
            for e in range(n_e):
                states[j, e] = unit[j, e] * w
                acc[j, e] = unit_acc[j, e] * w
                sizes[j, e] = unit_sizes[j, e] * scale
                acc_sizes[j, e] = unit_sizes[j, e] * scale_acc
        left = kept_case_extrema(acc, acc_sizes, mu, times, durations, best, work_, heap,
                                 abs_mu, stack, samples, newton, zj, pending, pending_count,
                                 ratios, known)
        out[case, r, 0], out[case, r, 1] = best[0], best[1]
        out[case, r, 2] = _value_at(states, mu, times, best[1], 0)
        left += kept_case_extrema(states, sizes, mu, times, durations, best, work_, heap,
                                  abs_mu, stack, samples, newton, zj, pending, pending_count,
                                  ratios, known)
        out[case, r, 3], out[case, r, 4] = best[0], best[1]
        out[case, r, 5] = _value_at(states, mu, times, best[1], 2)
        out[case, r, 6] = left


@cached_njit()
def _deck_block(block, out, positions, loads, kind, which, gaps, per_metre, shared, same,
                residues, exponents, backward, speeds, tail, weights):
    """
    Compute the cases of one speed of :func:`deck_kernel` (every train, case train * S + s).

    The speed's decay factors first (G, J), then its trains, each with work arrays of its
    own events; block b is speed b * _spread(S) mod S (as :func:`_batch_block`).
    """
    n_t, n_e = positions.shape
    n_s, n_j = exponents.shape
    s = (block * _spread(n_s)) % n_s
    decay = np.empty((gaps.size, n_j), np.complex128)
    for g in range(gaps.size):
        for j in range(n_j):
            decay[g, j] = (shared[g, j] if same[j]
                           else _term(1.0 + 0j, per_metre[s, j], gaps[g]))
    for i in range(n_t):
        # a shorter train's padding (zero loads at its last position, :func:`.deck_solver.
        # _stack`) changes no state and only splits a segment of zero length: left out
        count = n_e
        while (count > 1 and loads[i, count - 1] == 0.0
               and positions[i, count - 1] == positions[i, count - 2]):
            count -= 1
        _deck_case(i, s, i * n_s + s, count, out, positions, loads, kind, which, decay,
                   residues, exponents, backward, speeds, tail, weights,
                   _deck_arrays(n_j, count), _case_work(n_j, count))


@cached_njit(parallel=True)
def deck_kernel(positions, loads, kind, which, gaps, per_metre, residues, exponents, backward,
                speeds, tail, weights):
    """
    Event states and exact peaks at every sensor of every train x speed (a DeckModes deck).

    :func:`.deck_solver.deck_batch_peaks` compiled. positions, loads (T, E) [m], [N]; kind
    (T, E) the break each event crosses; which (T, E) the index of each event's gap in
    ``gaps`` (G,) [m]; per_metre (S, J) [1/m] mu / v, negated for the exponents run
    ``backward`` (J,) (Re mu > 0); residues (S, K, J) of a unit axle crossing each break;
    exponents (S, J); speeds (S,) [m/s]; tail the free vibration followed [s]; weights (R, J)
    each sensor's phi of each exponent's mode. Returns (T * S, R, 7): per sensor the fields of
    :func:`batch_kernel`. The speeds in parallel (one block each, :func:`_deck_block`); each
    case is computed alone (the result does not depend on the threads).
    """
    out = np.empty((positions.shape[0] * exponents.shape[0], weights.shape[0], 7))
    shared, same = _deck_shared(gaps, per_metre)
    for block in numba.prange(exponents.shape[0]):
        _deck_block(block, out, positions, loads, kind, which, gaps, per_metre, shared, same,
                    residues, exponents, backward, speeds, tail, weights)
    return out


@cached_njit()
def deck_kernel_serial(positions, loads, kind, which, gaps, per_metre, residues, exponents,
                       backward, speeds, tail, weights):
    """:func:`deck_kernel` on the calling thread (small batches: no thread start-up)."""
    out = np.empty((positions.shape[0] * exponents.shape[0], weights.shape[0], 7))
    shared, same = _deck_shared(gaps, per_metre)
    for block in range(exponents.shape[0]):
        _deck_block(block, out, positions, loads, kind, which, gaps, per_metre, shared, same,
                    residues, exponents, backward, speeds, tail, weights)
    return out


def _warm_up_calls() -> list:
    """
    List (kernel, arguments) of every kernel on tiny inputs.

    With the signatures the solver and the live engine use (:func:`warm_up` runs them,
    :func:`cached` looks them up).
    """
    mu = np.array([-1.0 + 20.0j, 5.0j])
    coef = np.ones((2, 1, 2), np.complex128)
    coef[1] = -1.0
    segments = (coef, np.ascontiguousarray(mu[:, None]), np.array([[0.0, 0.1]]),
                np.array([[0.1, 0.1]]))
    decay = np.exp(np.array([0.0, 0.1])[None, :, None] * mu[None, None, :])
    batch = (np.array([[0.0, 1.0]]), np.array([[1.0, 1.0]]), np.array([[0, 1]]),
             np.array([[0, 1]]), decay, np.ones((1, 2, 2), np.complex128), mu[None, :].copy(),
             np.array([10.0]), 0.1)
    state = np.ones(2, np.complex128)
    # a deck of one mode (J = 4: lambda, +i beta v, -beta v, +beta v), one train of 2 events,
    # one sensor (the live deck's passage peaks, :func:`.deck_solver.deck_batch_peaks`)
    deck_mu = np.array([[-1.0 + 20.0j, 2.0j, -2.0 + 0j, 2.0 + 0j]])
    deck = (np.array([[0.0, 1.0]]), np.array([[1.0, 1.0]]), np.array([[0, 1]]),
            np.array([[0, 1]]), np.array([0.0, 1.0]),
            deck_mu * np.array([1.0, 1.0, 1.0, -1.0]) / 10.0,
            np.ones((1, 2, 4), np.complex128), deck_mu,
            np.array([False, False, False, True]), np.array([10.0]), 0.1, np.ones((1, 4)))
    return [(segment_extrema_kernel, segments), (segment_extrema_kernel_serial, segments),
            (deck_kernel, deck), (deck_kernel_serial, deck),
            (decay_factors, (np.array([0.0, 0.1]), mu[None, :] / 10.0)),
            (decay_factors_serial, (np.array([0.0, 0.1]), mu[None, :] / 10.0)),
            (batch_kernel, batch), (batch_kernel_serial, batch),
            (pairs_kernel_serial, batch + (np.array([0, 0]), np.array([0, 0]))),
            (propagate, (state, mu, 0.01)), (response_sums, (state, mu, np.zeros(3)))]


def warm_up() -> None:
    """
    Load (or, with an empty cache, compile) every kernel now, on tiny inputs.

    For a process that must not stall on its first envelope or live window: compiling takes
    25-100 s here, loading from the cache about 0.4 s. A live node that must answer at once
    uses :func:`warm_up_in_background` instead.
    """
    for kernel, arguments in _warm_up_calls():
        kernel(*arguments)


# ------------------------------------------------------------------ start-up without a stall
#
# A live node must answer within its first second whatever the state of numba's cache: on a
# fresh install (a colcon install tree, a Debian package, a read-only tree: no cache beside
# the modules) compiling the kernels takes 25-100 s. :func:`warm_up_in_background` loads them
# when numba's cache holds them (:func:`cached`, about 0.4 s), else runs this process on the
# numpy reference (the default backend answers 'numpy', the results equal to 1e-12) while a
# child process compiles them into the cache, then loads them from there and switches. A
# child process, not a thread: a thread compiling holds the GIL in stretches of up to 0.17 s
# (a 10 ms loop beside it, load average 7: 23 % of its ticks lost over the 25 s of
# compilation), loading from the cache in a thread at most 0.05 s.

_BACKGROUND_LOCK = threading.Lock()
# 'idle' (nothing asked), 'compiling' (the child runs; the default backend is numpy),
# 'ready' (compiled kernels loaded), 'numpy' (staying on the reference: chosen, no cache, or
# the child failed)
_BACKGROUND = {'state': 'idle', 'started_s': 0.0, 'child': None, 'sinks': []}


def deferred() -> bool:
    """
    Tell whether the default backend is held on 'numpy'.

    It is, while the compiled kernels are prepared in the background
    (:func:`warm_up_in_background`).
    """
    return _BACKGROUND['state'] == 'compiling'


def _signature(kernel, arguments) -> tuple:
    return tuple(kernel.typeof_pyval(a) for a in arguments)


def loaded() -> bool:
    """
    Tell whether this process holds every kernel of :func:`warm_up` compiled.

    No load, no compilation left on the first call.
    """
    return all(_signature(kernel, arguments) in kernel.overloads
               for kernel, arguments in _warm_up_calls())


def can_cache() -> bool:
    """Whether numba can keep the compiled kernels on disk here (a cache locator applies)."""
    return not isinstance(batch_kernel._cache, NullCache)


def cache_path() -> str:
    """Where numba keeps the kernels' compiled code ('' when no cache can be written)."""
    return batch_kernel._cache.cache_path if can_cache() else ''


def cached() -> bool:
    """
    Tell whether every kernel of :func:`warm_up` would be loaded from numba's disk cache.

    Without compiling: its signature is in the kernel's cache index for this source (numba's own
    index, stamped with the source file's time and size, the numba version and this CPU) and
    the data file it names is there. Nothing is loaded or compiled.
    """
    if not can_cache():
        return False
    try:
        for kernel, arguments in _warm_up_calls():
            signature = _signature(kernel, arguments)
            if signature in kernel.overloads:
                continue
            cache = kernel._cache
            key = cache._index_key(signature, kernel.targetctx.codegen())
            name = cache._cache_file._load_index().get(key)
            if name is None or not os.path.isfile(os.path.join(cache.cache_path, name)):
                return False
    except Exception:               # numba's index unreadable or changed: compile it aside
        return False
    return True


def _tell(text: str, severity: str = 'info') -> None:
    for sink in list(_BACKGROUND['sinks']):
        try:
            sink(severity, text)
        except Exception:           # a sink of an object gone since (a node destroyed)
            pass


def _start_child() -> subprocess.Popen:
    """Start the child that compiles the kernels into the cache (:func:`compile_into_cache`)."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [root] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    return subprocess.Popen(
        [sys.executable, '-c', f'import {__name__} as kernels; '
                               f'kernels.compile_into_cache({os.getpid()})'],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        text=True, env=env, start_new_session=True)


# a child that ended well but left the cache without every kernel (another process rewrote
# numba's index at the same moment) is started again this many times
CHILD_RETRIES = 1


def _switch_when_compiled(child: subprocess.Popen) -> None:
    """Watch the child (the watcher thread): wait, load its kernels from the cache, switch."""
    for attempt in range(CHILD_RETRIES + 1):
        _, err = child.communicate()
        if child.returncode != 0 or cached() or attempt == CHILD_RETRIES:
            break
        with _BACKGROUND_LOCK:
            if _BACKGROUND['state'] != 'compiling':
                return                  # this process is ending (_stop_child)
            child = _BACKGROUND['child'] = _start_child()
    elapsed_s = time.monotonic() - _BACKGROUND['started_s']
    if child.returncode == 0 and cached():
        warm_up()                   # from the cache: about 0.4 s, the GIL held 0.05 s at most
        with _BACKGROUND_LOCK:
            _BACKGROUND['state'] = 'ready'
        _tell(f'compiled kernels ready after {elapsed_s:.1f} s: switching from the numpy path')
        return
    with _BACKGROUND_LOCK:
        stopped = _BACKGROUND['state'] != 'compiling'
        _BACKGROUND['state'] = 'numpy'
    if stopped:
        return                      # this process is ending (_stop_child)
    if child.returncode == 0:
        why = f'the cache at {cache_path()} still lacks some of them'
    else:
        last = (err or '').strip().splitlines()[-1:] or ['no output']
        why = f'exit {child.returncode}: {last[0][:300]}'
    _tell(f'compiling the kernels in the background failed after {elapsed_s:.1f} s ({why}): '
          f'staying on the numpy path', 'warning')


def _stop_child() -> None:
    """At exit: end a child still compiling (it ends by itself if this process is killed)."""
    with _BACKGROUND_LOCK:
        child = _BACKGROUND['child']
        if _BACKGROUND['state'] == 'compiling':
            _BACKGROUND['state'] = 'numpy'
    if child is not None and child.poll() is None:
        child.terminate()
        try:
            child.wait(5.0)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def compile_into_cache(parent_pid: int) -> None:
    """
    Run the child process of :func:`warm_up_in_background`.

    Compile every kernel into numba's cache, and end as soon as ``parent_pid`` is no longer its
    parent (the node was killed).
    """
    def watch_parent() -> None:
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os._exit(3)
    threading.Thread(target=watch_parent, daemon=True).start()
    warm_up()


def warm_up_in_background(log: Callable[[str, str], None]) -> str:
    """
    Make the compiled kernels ready without making the caller wait for a compilation.

    Returns the path this process runs now, 'numba' or 'numpy', after one line to ``log``
    (severity, text) saying which and why:

    * already loaded in this process, or in numba's cache (:func:`cached`): loaded now (about
      0.4 s), 'numba';
    * VED_BRIDGE_BACKEND=numpy (DEFAULT_BACKEND), or no cache can be written (a read-only
      tree without a writable user cache: a child's compilation could not be handed over):
      'numpy', for good;
    * else 'numpy' while a child process compiles the kernels into the cache; then this
      process loads them from there, switches (the default backend answers 'numba' again:
      :func:`resolve_backend`) and logs ``compiled kernels ready after 41.2 s: switching from
      the numpy path``. Results are the same either way (the numpy path is the reference,
      held to 1e-12). A second call while the child runs adds its ``log`` to those told.
    """
    with _BACKGROUND_LOCK:
        state = _BACKGROUND['state']
        if state == 'compiling':
            _BACKGROUND['sinks'].append(log)
            log('info', 'kernels: numpy path while the compiled kernels are compiled in the '
                        'background (already started)')
            return 'numpy'
        if DEFAULT_BACKEND == 'numpy':
            log('info', 'kernels: numpy path (VED_BRIDGE_BACKEND=numpy)')
            return 'numpy'
        if state == 'ready' or loaded():
            _BACKGROUND['state'] = 'ready'
            log('info', 'kernels: numba path (compiled kernels already loaded)')
            return 'numba'
        if cached():
            started_s = time.monotonic()
            warm_up()
            _BACKGROUND['state'] = 'ready'
            log('info', f'kernels: numba path (compiled kernels loaded from the cache in '
                        f'{time.monotonic() - started_s:.2f} s)')
            return 'numba'
        if not can_cache():
            _BACKGROUND['state'] = 'numpy'
            log('info', 'kernels: numpy path, the reference, for this process: no numba cache '
                        'can be written here, so compiled kernels would have to be compiled in '
                        'it (set NUMBA_CACHE_DIR to a writable directory)')
            return 'numpy'
        child = _start_child()
        _BACKGROUND.update(state='compiling', started_s=time.monotonic(), child=child,
                           sinks=[log])
        if not _BACKGROUND.get('at_exit'):
            atexit.register(_stop_child)
            _BACKGROUND['at_exit'] = True
        threading.Thread(target=_switch_when_compiled, args=(child,), daemon=True,
                         name='kernels-compiling').start()
        log('info', f'kernels: numpy path (the reference, same results to 1e-12) while a '
                    f'background process (pid {child.pid}) compiles the numba kernels into '
                    f'{cache_path()}: they are not in its cache')
        return 'numpy'
