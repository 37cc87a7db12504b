"""
Compiled (numba) kernels of the exact solver: event states and the certified peak search.

The algorithm is the one of :mod:`.extrema` and :mod:`.solver`, written case by case instead
of array by array, so that a batch runs in parallel over its cases (``prange``, in blocks of
BLOCK_CASES cases sharing one set of work arrays) with no temporaries; each case is computed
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

import cmath
import math
import os

import numba
import numpy as np

from .extrema import (NEWTON_ITERATIONS, PROOF_GROWTH,
                      PROOF_ROUNDS, RELATIVE_TOLERANCE, ROUNDING_MARGIN)

BACKENDS = ('numba', 'numpy')
# below this many cases a batch runs on the calling thread: starting the worker threads costs
# more than they save (one passage, the live engine's windows)
PARALLEL_MIN_CASES = 16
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
# cases computed in a row with one set of work arrays (allocations amortised over them)
BLOCK_CASES = 8
# the backend used when a caller gives none (environment VED_BRIDGE_BACKEND, e.g. for a CLI
# call on the numpy reference); tests and benches switch it to compare
DEFAULT_BACKEND = os.environ.get('VED_BRIDGE_BACKEND', 'numba')


# cases in which the compiled proof left an interval open and that the numpy reference
# recomputed, since the process started (:func:`fallbacks`; none so far in tests and benches)
_FALLBACKS = {'cases': 0}


# set by :func:`run_on_calling_thread`: every batch of this process on the calling thread
_CALLING_THREAD_ONLY = {'on': False}


def run_on_calling_thread() -> None:
    """
    From now on every batch of this process runs on the calling thread: numba's threads are
    never started (the serial kernels, the same results).

    For a process whose parallelism is elsewhere: a Dask worker running one study case per
    thread (:func:`..study.cases.run_case` calls it). There, numba's threaded kernels made
    every case 2-3x slower as soon as two workers shared the cores (docs/STUDY.md), and a
    worker whose ``NUMBA_NUM_THREADS`` changed after numba started its threads could not
    compile a kernel any more. Not undone: the process is the worker's.
    """
    _CALLING_THREAD_ONLY['on'] = True


def parallel(n_cases: int) -> bool:
    """Whether a batch of ``n_cases`` cases runs on numba's threads (the parallel kernels)."""
    return n_cases >= PARALLEL_MIN_CASES and not _CALLING_THREAD_ONLY['on']


def fallbacks() -> int:
    """How many cases the compiled path has handed to the numpy reference in this process."""
    return _FALLBACKS['cases']


def count_fallbacks(cases: int) -> None:
    """Add ``cases`` recomputed by the numpy reference (the callers of the kernels)."""
    _FALLBACKS['cases'] += int(cases)


def resolve_backend(backend: str | None) -> str:
    """The backend to use: ``backend``, or DEFAULT_BACKEND when None."""
    chosen = DEFAULT_BACKEND if backend is None else backend
    if chosen not in BACKENDS:
        source = 'backend' if backend is not None else 'VED_BRIDGE_BACKEND'
        raise ValueError(f'{source} must be one of {BACKENDS}, got {chosen!r}')
    return chosen


def _jit(**options):
    """numba.njit with a disk cache when one can be written, else without (same code)."""
    def decorate(function):
        try:
            return numba.njit(cache=True, error_model='numpy', **options)(function)
        except RuntimeError:              # numba: 'cannot cache function ...: no locator'
            return numba.njit(cache=False, error_model='numpy', **options)(function)
    return decorate


@_jit(inline='always')
def _nmin(a, b):
    """np.minimum of two floats (NaN propagates)."""
    if a != a or b != b:
        return math.nan
    return a if a < b else b


@_jit(inline='always')
def _nmax(a, b):
    """np.maximum of two floats (NaN propagates)."""
    if a != a or b != b:
        return math.nan
    return a if a > b else b


@_jit(inline='always')
def _finite_or(value, nan, posinf, neginf):
    """np.nan_to_num of one float."""
    if value != value:
        return nan
    if value == math.inf:
        return posinf
    if value == -math.inf:
        return neginf
    return value


@_jit(inline='always')
def _modulus(z):
    """|z| of a complex number (no overflow guard: the responses are far from it)."""
    return math.sqrt(z.real * z.real + z.imag * z.imag)


@_jit(inline='always')
def _limit(best, margin):
    """:func:`.extrema._limit`: what a bound must exceed to be pursued."""
    return max(best * (1.0 + RELATIVE_TOLERANCE), best + 2.0 * margin)


@_jit(inline='always')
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


@_jit(inline='always')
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


@_jit(inline='always')
def _term(cj, mj, s):
    """c exp(mu s); a real exponent (a diffusive term) by one real exp (Re is all that counts)."""
    if mj.imag == 0.0:
        return complex(cj.real * math.exp(mj.real * s), 0.0)
    return cj * cmath.exp(mj * s)


@_jit()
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


@_jit()
def _value(c, mu, e, s):
    """y at tau = s in segment e."""
    y = 0.0
    for j in range(mu.size):
        y += _term(c[j, e], mu[j], s).real
    return y


@_jit()
def _prove(c, mu, e, origin, lo0, hi0, second, third, margin, best, stack):
    """
    :func:`.extrema._prove_intervals` for one interval [lo0, hi0] of segment e (tau from the
    segment's start), depth first: zones of the Taylor bound from both ends are cut off, the
    interpolation bound drops what cannot beat best, the rest is split where Newton from its
    middle stops and the zones from there are cut off too. best = (value, time) is lifted by
    every exact value met. Returns the number of pieces left open after PROOF_ROUNDS splits
    (or PROOF_GROWTH * PROOF_ROUNDS pieces looked at).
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


@_jit()
def _search_segment(c, sizes, mu, abs_mu, e, start, d, omega_max, best, samples, newton, zj,
                    pending, pending_count):
    """
    The sampling method on segment e of length d [s]: samples (by the recurrence
    z(tau + h) = z(tau) exp(mu h) within pieces of SEARCH_PIECE_SAMPLES, each piece's first
    sample exact), Newton from the sampled maxima that can still win, then the proof of every
    pair of samples whose bound beats best: what the Taylor zones around the Newton points do
    not already prove of each pair is appended to ``pending`` (rows e, lo, hi, M2, M3, margin,
    pair bound; ``pending_count`` of them) for :func:`case_extrema` to prove, which leaves
    room for every pair the segment can add before calling. ``abs_mu`` (3, J) holds |mu_j|,
    |mu_j|^2, |mu_j|^3; ``samples`` (4, SEARCH_PIECE_SAMPLES: |y| refined, |y| sampled, tau,
    pair bound), ``newton`` (6, SEARCH_PIECE_SAMPLES: Newton point, y, y', y'' there, its
    zones) and ``zj`` (2, J: the terms, their ratio from one sample to the next) are work
    arrays. Returns the number of intervals left open.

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


@_jit()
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
        grow = max(1.0, math.exp(rel.real * d))
        spread += sizes[j, e] * _nmin(_modulus(rel) * d * grow, 1.0 + grow)
    return max(1.0, math.exp(mu0.real * d)) * (_modulus(total) + spread)


@_jit()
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


@_jit()
def case_extrema(c, sizes, mu, starts, durations, best, work, heap, abs_mu, stack, samples,
                 newton, zj, pending, pending_count):
    """
    Exact max |y| of one case, y = Re sum_j c[j, e] exp(mu_j (t - starts[e])) on segment e.

    ``sizes`` (J, E) holds |c| (computed once by the caller). ``best`` (2,) receives
    (max |y|, its time [s]). Work arrays (:func:`_case_work`): ``work`` (5, E + 1), ``heap``
    (E,), ``abs_mu`` (3, J), ``stack``, ``samples`` (4, SEARCH_PIECE_SAMPLES), ``newton`` (6,
    SEARCH_PIECE_SAMPLES), ``zj`` (2, J), ``pending``
    (PENDING_INTERVALS, 7), ``pending_count`` (1,). Segments are searched in the order of
    their bound, highest first (a max-heap; the envelope bound is taken when a segment reaches
    the top), and the search stops at the first bound that cannot beat the best value: every
    bound left is lower.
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
            # room for every pair of samples the segment can set aside: the pairs set aside
            # so far are proven first when it is short (against a lower best: still proven)
            room = int(math.ceil(durations[e] * omega_max / (2.0 * math.pi)
                                 * SEARCH_SAMPLES_PER_PERIOD)) + 3
            if pending_count[0] + room > pending.shape[0]:
                left_open += _prove_pending(c, mu, starts, best, stack, pending, pending_count)
                if room > pending.shape[0]:
                    pending = np.empty((room, 7))
            left_open += _search_segment(c, sizes, mu, abs_mu, e, starts[e], durations[e],
                                         omega_max, best, samples, newton, zj, pending,
                                         pending_count)
    # the pairs of samples set aside: what the final best still leaves open is proven
    left_open += _prove_pending(c, mu, starts, best, stack, pending, pending_count)
    return left_open


@_jit()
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


@_jit()
def _case_work(n_j, n_e):
    """The work arrays of :func:`case_extrema` for J exponents and E segments."""
    return (np.empty(2), np.empty((5, n_e + 1)), np.empty(n_e, np.int64), np.empty((3, n_j)),
            np.empty((2 * PROOF_ROUNDS + 8, 3)), np.empty((4, SEARCH_PIECE_SAMPLES)),
            np.empty((6, SEARCH_PIECE_SAMPLES)),
            np.empty((2, n_j), np.complex128),
            np.empty((PENDING_INTERVALS, 7)), np.zeros(1, np.int64))


@_jit()
def _segment_block(block, coef, mu, starts, durations, peak, time, left_open):
    """
    Cases block, block + B, block + 2 B, ... (B blocks) of :func:`segment_extrema_kernel`,
    with one set of work arrays: every thread's share of the blocks spans the whole batch.
    """
    n_j, n_k, n_e = coef.shape
    (best, work, heap, abs_mu, stack, samples, newton, zj, pending,
     pending_count) = _case_work(n_j, n_e)
    c = np.empty((n_j, n_e), np.complex128)
    sizes = np.empty((n_j, n_e))
    m = np.empty(n_j, np.complex128)
    n_blocks = -(-n_k // BLOCK_CASES)
    for k in range(block, n_k, n_blocks):
        c[:, :] = coef[:, k, :]
        for j in range(n_j):
            for e in range(n_e):
                sizes[j, e] = _modulus(c[j, e])
        m[:] = mu[:, k]
        left_open[k] = case_extrema(c, sizes, m, starts[k], durations[k], best, work, heap,
                                    abs_mu, stack, samples, newton, zj, pending, pending_count)
        peak[k], time[k] = best[0], best[1]


@_jit(parallel=True)
def segment_extrema_kernel(coef, mu, starts, durations):
    """
    :func:`.extrema.segment_extrema` compiled: coef (J, K, E), mu (J, K), starts and
    durations (K, E). Returns peak (K,), time (K,) and the intervals left open (K,). Blocks of
    BLOCK_CASES cases in parallel.
    """
    n_k = coef.shape[1]
    peak, time, left_open = np.empty(n_k), np.empty(n_k), np.zeros(n_k, np.int64)
    for block in numba.prange(-(-n_k // BLOCK_CASES)):
        _segment_block(block, coef, mu, starts, durations, peak, time, left_open)
    return peak, time, left_open


@_jit()
def segment_extrema_kernel_serial(coef, mu, starts, durations):
    """:func:`segment_extrema_kernel` on the calling thread."""
    n_k = coef.shape[1]
    peak, time, left_open = np.empty(n_k), np.empty(n_k), np.zeros(n_k, np.int64)
    for block in range(-(-n_k // BLOCK_CASES)):
        _segment_block(block, coef, mu, starts, durations, peak, time, left_open)
    return peak, time, left_open


@_jit()
def _value_at(c, mu, times, t, order):
    """:func:`.solver._value_at` for one case: y^(order)(t), c the states (J, E)."""
    seg = -1
    for e in range(times.size):
        if times[e] <= t:
            seg += 1
    if t < times[0]:
        return 0.0
    seg = max(seg, 0)
    total = 0j
    for j in range(mu.size):
        total += c[j, seg] * mu[j] ** order * cmath.exp(mu[j] * (t - times[seg]))
    return total.real


@_jit()
def _batch_block(block, out, positions, loads, kind, which, decay, residues, exponents, speeds,
                 tail):
    """
    Cases block, block + B, block + 2 B, ... (B blocks) of :func:`batch_kernel` (one train x
    speed each, case = train * S + speed), with one set of work arrays: the states, then both
    searches. Strided, so that every thread's share of the blocks spans all trains and speeds.
    """
    n_t, n_e = positions.shape
    n_s, n_j = exponents.shape
    states = np.empty((n_j, n_e), np.complex128)
    acc = np.empty((n_j, n_e), np.complex128)
    sizes = np.empty((n_j, n_e))
    acc_sizes = np.empty((n_j, n_e))
    current = np.empty(n_j, np.complex128)
    mu2 = np.empty(n_j, np.complex128)
    abs_mu2 = np.empty(n_j)
    times = np.empty(n_e)
    durations = np.empty(n_e)
    (best, work, heap, abs_mu, stack, samples, newton, zj, pending,
     pending_count) = _case_work(n_j, n_e)
    n_blocks = -(-(n_t * n_s) // BLOCK_CASES)
    for case in range(block, n_t * n_s, n_blocks):
        i = case // n_s
        s = case % n_s
        mu = exponents[s]
        for j in range(n_j):
            mu2[j] = mu[j] * mu[j]
            abs_mu2[j] = _modulus(mu2[j])
        current[:] = 0.0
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
        left = case_extrema(acc, acc_sizes, mu, times, durations, best, work, heap, abs_mu,
                            stack, samples, newton, zj, pending, pending_count)
        out[case, 0], out[case, 1] = best[0], best[1]
        out[case, 2] = _value_at(states, mu, times, best[1], 0)
        left += case_extrema(states, sizes, mu, times, durations, best, work, heap, abs_mu, stack,
                             samples, newton, zj, pending, pending_count)
        out[case, 3], out[case, 4] = best[0], best[1]
        out[case, 5] = _value_at(states, mu, times, best[1], 2)
        out[case, 6] = left


@_jit(parallel=True)
def batch_kernel(positions, loads, kind, which, decay, residues, exponents, speeds, tail):
    """
    Event states and exact peaks of every train x speed (:func:`.solver.batch_peaks`).

    positions, loads (T, E) [m], [N]; kind (T, E) the index of each event's residues (0 entry,
    1 exit of a point load; the four events of a patch, :func:`.solver.patch_residues`);
    which (T, E) the index of each event's gap in ``decay`` (S, G, J) = exp(mu gap / v);
    residues (S, K, J) of one unit event of each kind; exponents (S, J); speeds (S,) [m/s];
    tail the free vibration followed [s].
    Returns (T * S, 7): peak acceleration, its time, displacement there, peak displacement,
    its time, acceleration there, intervals left open. Blocks of BLOCK_CASES cases in
    parallel; each case is computed alone (the result does not depend on the threads).
    """
    n_cases = positions.shape[0] * exponents.shape[0]
    out = np.empty((n_cases, 7))
    for block in numba.prange(-(-n_cases // BLOCK_CASES)):
        _batch_block(block, out, positions, loads, kind, which, decay, residues, exponents,
                     speeds, tail)
    return out


@_jit()
def batch_kernel_serial(positions, loads, kind, which, decay, residues, exponents, speeds,
                        tail):
    """:func:`batch_kernel` on the calling thread (small batches: no thread start-up)."""
    n_cases = positions.shape[0] * exponents.shape[0]
    out = np.empty((n_cases, 7))
    for block in range(-(-n_cases // BLOCK_CASES)):
        _batch_block(block, out, positions, loads, kind, which, decay, residues, exponents,
                     speeds, tail)
    return out


@_jit(parallel=True)
def decay_factors(gaps, per_metre):
    """
    exp(per_metre[s, j] gaps[g]) as (S, G, J) [-]: the event recursion's decay factors for
    each speed s, distinct gap g [m] and exponent j [1/m]; a real exponent by the real
    exponential, a forced one (the same at every speed) computed once. Speeds in parallel.
    """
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
    for s in numba.prange(n_s):
        for g in range(gaps.size):
            for j in range(n_j):
                out[s, g, j] = (out[0, g, j] if same[j]
                                else _term(1.0 + 0j, per_metre[s, j], gaps[g]))
    return out


@_jit()
def propagate(state, mu, dt):
    """state *= exp(mu dt) in place (the live engine between samples)."""
    for j in range(state.size):
        state[j] *= cmath.exp(mu[j] * dt)


@_jit()
def response_sums(state, mu, out):
    """out += Re sum_j state_j mu_j^d for d = 0, 1, 2 (one pass; the live engine's sample)."""
    for j in range(state.size):
        z = state[j]
        out[0] += z.real
        z = z * mu[j]
        out[1] += z.real
        z = z * mu[j]
        out[2] += z.real


def warm_up() -> None:
    """
    Load (or, with an empty cache, compile) every kernel now, on tiny inputs.

    For a process that must not stall on its first envelope or live window (a node at
    start-up): compiling takes 10-30 s here, loading from the cache well under a second.
    """
    mu = np.array([-1.0 + 20.0j, 5.0j])
    coef = np.ones((2, 1, 2), np.complex128)
    coef[1] = -1.0
    starts = np.array([[0.0, 0.1]])
    durations = np.array([[0.1, 0.1]])
    for kernel in (segment_extrema_kernel, segment_extrema_kernel_serial):
        kernel(coef, np.ascontiguousarray(mu[:, None]), starts, durations)
    decay = np.exp(np.array([0.0, 0.1])[None, :, None] * mu[None, None, :])
    residues = np.ones((1, 2, 2), np.complex128)
    decay_factors(np.array([0.0, 0.1]), mu[None, :] / 10.0)
    for kernel in (batch_kernel, batch_kernel_serial):
        kernel(np.array([[0.0, 1.0]]), np.array([[1.0, 1.0]]), np.array([[0, 1]]),
               np.array([[0, 1]]), decay, residues, mu[None, :].copy(), np.array([10.0]), 0.1)
    state = np.ones(2, np.complex128)
    propagate(state, mu, 0.01)
    response_sums(state, mu, np.zeros(3))
