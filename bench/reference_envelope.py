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
A reference for speed: the shortest exact compiled envelope written here, the package's twin.

The way numpy stays the reference for correctness, this stays the one for speed
(bench/bench_envelope.py times the package against it in the same process and checks its peaks
equal the package's to 1e-12). It shares only the modal set-up with the package (exponents and
residues of a unit axle, :func:`ved_bridge_sim.physics.solver.unit_response`); the event
recursion and the peak search are its own, one numba function over every case with no Python
between them:

- the states S_je after every event by S_e = S_(e-1) exp(mu_j gap_e / v) + P_e r_kj (the decay
  factors of a speed computed once for its distinct gaps, shared by its trains);
- max |y| over the segments, y(tau) = Re sum_j c_je exp(mu_j tau), tau in [0, d_e], by a
  branch and bound. Every interval [a, b] is bounded by max |H| + M4 (b - a)^4 / 384, H the
  cubic Hermite interpolant of y and y' at a and b, M4 = sum_j |c_je| |mu_j|^4 (a bound of the
  fourth derivative for decaying terms). The first best value is the largest of y at the
  segments' ends (free: exp(0) = 1 at a start, the recursion's state before the next event at
  an end); each segment's bound is sum_j |c_je| or, up to HERMITE_SCREEN_REACH radians of its
  fastest term, its Hermite bound as one interval; the segments beyond the best value, largest
  bound first, are sampled 6 times per period of their fastest term (z <- z exp(mu h), its
  drift bounded), a Newton step on y' from every interval whose cubic peaks inside above the
  best value, and every interval halved until its bound is within 1e-12 of the best value.

Not used by the package (it lives in bench/), so it may stay simple: decaying terms only
(Re mu <= 0), point loads, the flag of a case its proof left open counted, not recomputed.
"""

import cmath
import math

import numba
import numpy as np

from ved_bridge_sim.physics import solver

SAMPLES_PER_PERIOD = 6
RELATIVE_TOLERANCE = 1e-12
# a segment up to this many radians of its fastest term is screened as one Hermite interval
# (longer ones by sum_j |c_j|); 4 was the fastest of 2, 3, 4, 6 here
HERMITE_SCREEN_REACH = 4.0
NEWTON_STEPS = 6
MAX_HALVINGS = 40
# bound of the relative error one step z <- z exp(mu h) adds to a term (as the package's)
RECURRENCE_ERROR = 1e-15
STACK = 512


@numba.njit(inline='always', cache=True)
def _eval(c, mu, e, tau, order):
    """Re sum_j c[j, e] mu_j^order exp(mu_j tau)."""
    total = 0.0
    for j in range(mu.size):
        z = c[j, e] * cmath.exp(mu[j] * tau)
        for _ in range(order):
            z *= mu[j]
        total += z.real
    return total


@numba.njit(inline='always', cache=True)
def _newton(c, mu, e, tau, d):
    """Newton on y' from tau, kept in [0, d] (y, y', y'' from one exponential a term)."""
    for _ in range(NEWTON_STEPS):
        slope, curvature = 0.0, 0.0
        for j in range(mu.size):
            z = c[j, e] * cmath.exp(mu[j] * tau) * mu[j]
            slope += z.real
            curvature += (z * mu[j]).real
        if curvature == 0.0:
            break
        step = slope / curvature
        tau = min(max(tau - step, 0.0), d)
        if abs(step) <= 1e-15 * d:
            break
    return abs(_eval(c, mu, e, tau, 0)), tau


@numba.njit(inline='always', cache=True)
def _pair(c, mu, e, tau):
    """(y, y') at tau: one exponential a term."""
    y, p = 0.0, 0.0
    for j in range(mu.size):
        z = c[j, e] * cmath.exp(mu[j] * tau)
        y += z.real
        p += (z * mu[j]).real
    return y, p


@numba.njit(inline='always', cache=True)
def _cubic(ya, pa, yb, pb, w):
    """Return (max |H|, where in [0, 1]) of the cubic Hermite interpolant on an interval w."""
    c1 = w * pa
    c2 = -3.0 * ya - 2.0 * w * pa + 3.0 * yb - w * pb
    c3 = 2.0 * ya + w * pa - 2.0 * yb + w * pb
    top, where = abs(ya), 0.0
    if abs(yb) > top:
        top, where = abs(yb), 1.0
    # H'(s) = c1 + 2 c2 s + 3 c3 s^2
    qa, qb, qc = 3.0 * c3, 2.0 * c2, c1
    if qa == 0.0:
        if qb != 0.0:
            r = -qc / qb
            if 0.0 < r < 1.0:
                v = abs(ya + r * (c1 + r * (c2 + r * c3)))
                if v > top:
                    top, where = v, r
        return top, where
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return top, where
    root = math.sqrt(disc)
    for r in ((-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)):
        if 0.0 < r < 1.0:
            v = abs(ya + r * (c1 + r * (c2 + r * c3)))
            if v > top:
                top, where = v, r
    return top, where


@numba.njit(cache=True)
def _search(c, sizes, ends, mu, times, durations, stack, screen):
    """
    Return (max |y|, its time, 1 if an interval was left open).

    ``sizes`` the moduli of ``c``; ``ends[:, e]`` the coefficients of segment e - 1 at its end
    (the recursion's state before event e's load): y and y' at a segment's two ends without
    an exponential.

    Every interval [a, b] is bounded by max |H| + M4 (b - a)^4 / 384, H the cubic Hermite
    interpolant of y and its slope at a and b, M4 = sum_j |c_j| |mu_j|^4, a bound of the
    fourth derivative (decaying terms).
    """
    n_j, n_e = c.shape
    fastest = 0.0
    mu4 = np.empty(n_j)
    for j in range(n_j):
        fastest = max(fastest, abs(mu[j]))
        mu4[j] = (mu[j].real ** 2 + mu[j].imag ** 2) ** 2
    best, best_t, left = 0.0, 0.0, 0
    z = np.empty(n_j, np.complex128)
    step = np.empty(n_j, np.complex128)
    limit = 1.0 + RELATIVE_TOLERANCE
    # the values at the segments' starts (free: exp(0) = 1) and ends (the states before the
    # next event) first, the best of them a first best value
    for e in range(n_e):
        y0, y1 = 0.0, 0.0
        for j in range(n_j):
            y0 += c[j, e].real
        if abs(y0) > best:
            best, best_t = abs(y0), times[e]
        if e + 1 < n_e:
            for j in range(n_j):
                y1 += ends[j, e + 1].real
            if abs(y1) > best:
                best, best_t = abs(y1), times[e + 1]
    # screen: each segment as one interval, its bound sum_j |c_j| when that is enough
    for e in range(n_e):
        d = durations[e]
        total, m4 = 0.0, 0.0
        for j in range(n_j):
            total += sizes[j, e]
            m4 += sizes[j, e] * mu4[j]
        screen[e, 1] = m4
        if d <= 0.0 or total <= best * limit:
            screen[e, 0] = -1.0
            continue
        screen[e, 0] = total
        if d * fastest <= HERMITE_SCREEN_REACH:
            y0, p0, y1, p1 = 0.0, 0.0, 0.0, 0.0
            if e + 1 < n_e:
                for j in range(n_j):
                    y0 += c[j, e].real
                    p0 += (c[j, e] * mu[j]).real
                    y1 += ends[j, e + 1].real
                    p1 += (ends[j, e + 1] * mu[j]).real
            else:
                for j in range(n_j):
                    y0 += c[j, e].real
                    p0 += (c[j, e] * mu[j]).real
                y1, p1 = _pair(c, mu, e, d)
            top, _ = _cubic(y0, p0, y1, p1, d)
            screen[e, 0] = min(total, top + m4 * d ** 4 / 384.0)
    for _ in range(n_e):
        # the segment of the largest bound next (a scan: few are searched, a sort costs more)
        e, top = 0, -1.0
        for k in range(n_e):
            if screen[k, 0] > top:
                e, top = k, screen[k, 0]
        if top <= best * limit:
            break
        screen[e, 0] = -1.0
        d = durations[e]
        m4 = screen[e, 1]
        n = max(1, int(math.ceil(d * fastest / (2.0 * math.pi) * SAMPLES_PER_PERIOD)))
        h = d / n
        size = 0
        total = 0.0
        for j in range(n_j):
            z[j] = c[j, e]
            step[j] = cmath.exp(mu[j] * h)
            total += sizes[j, e]
        ya, pa = 0.0, 0.0
        for j in range(n_j):
            ya += z[j].real
            pa += (z[j] * mu[j]).real
        for k in range(n):
            # the samples by z <- z exp(mu h): each step adds at most RECURRENCE_ERROR of |c|
            yb, pb = 0.0, 0.0
            for j in range(n_j):
                z[j] *= step[j]
                yb += z[j].real
                pb += (z[j] * mu[j]).real
            drift = (k + 1) * RECURRENCE_ERROR * total
            if abs(yb) - drift > best:
                best, best_t = abs(_pair(c, mu, e, (k + 1) * h)[0]), times[e] + (k + 1) * h
            if size + 1 > STACK:
                left = 1
            else:
                stack[size, 0], stack[size, 1], stack[size, 2] = k * h, ya, pa
                stack[size, 3], stack[size, 4], stack[size, 5] = (k + 1) * h, yb, pb
                stack[size, 6], stack[size, 7] = 0.0, drift
                size += 1
            ya, pa = yb, pb
        while size:
            size -= 1
            a, ya, pa = stack[size, 0], stack[size, 1], stack[size, 2]
            b, yb, pb = stack[size, 3], stack[size, 4], stack[size, 5]
            level, drift = stack[size, 6], stack[size, 7]
            w = b - a
            top, where = _cubic(ya, pa, yb, pb, w)
            # the drift of y and of w y' in H: at most 2 drift (|mu| w <= 2 pi / 6 here)
            bound = top + m4 * w ** 4 / 384.0 + 2.0 * drift
            if bound <= best * limit:
                continue
            if 0.0 < where < 1.0 and top > best:      # a maximum inside: Newton from there
                value, tau = _newton(c, mu, e, a + where * w, d)
                if value > best:
                    best, best_t = value, times[e] + tau
                if bound <= best * limit:
                    continue
            if level >= MAX_HALVINGS or size + 2 > STACK:
                left = 1
                continue
            m = 0.5 * (a + b)
            ym, pm = _pair(c, mu, e, m)
            if abs(ym) > best:
                best, best_t = abs(ym), times[e] + m
            stack[size, 0], stack[size, 1], stack[size, 2] = a, ya, pa
            stack[size, 3], stack[size, 4], stack[size, 5] = m, ym, pm
            stack[size, 6], stack[size, 7] = level + 1, drift
            stack[size + 1, 0], stack[size + 1, 1], stack[size + 1, 2] = m, ym, pm
            stack[size + 1, 3], stack[size + 1, 4], stack[size + 1, 5] = b, yb, pb
            stack[size + 1, 6], stack[size + 1, 7] = level + 1, drift
            size += 2
    return best, best_t, left


@numba.njit(inline='always', cache=True)
def _at(states, mu, times, t, order):
    """y^(order)(t) of the states (the segment that holds t)."""
    e = 0
    while e + 1 < times.size and times[e + 1] <= t:
        e += 1
    return _eval(states, mu, e, t - times[e], order)


@numba.njit(inline='always', cache=True)
def _one_speed(s, out, positions, loads, kind, which, distinct, residues, exponents, speeds,
               tail, stack):
    n_t, n_e = positions.shape
    n_j = exponents.shape[1]
    mu = exponents[s].copy()
    decay = np.empty((distinct.size, n_j), np.complex128)
    for g in range(distinct.size):
        for j in range(n_j):
            decay[g, j] = cmath.exp(mu[j] * distinct[g] / speeds[s])
    states = np.empty((n_j, n_e), np.complex128)
    acc = np.empty((n_j, n_e), np.complex128)
    ends = np.empty((n_j, n_e), np.complex128)
    sizes = np.empty((n_j, n_e))
    acc_sizes = np.empty((n_j, n_e))
    acc_ends = np.empty((n_j, n_e), np.complex128)
    times = np.empty(n_e)
    durations = np.empty(n_e)
    screen = np.empty((n_e, 2))
    for i in range(n_t):
        for j in range(n_j):
            current = 0.0 + 0.0j
            mu2 = mu[j] * mu[j]
            abs_mu2 = abs(mu2)
            for e in range(n_e):
                current = current * decay[which[i, e], j]
                ends[j, e] = current
                acc_ends[j, e] = current * mu2
                current += loads[i, e] * residues[s, kind[i, e], j]
                states[j, e] = current
                acc[j, e] = current * mu2
                sizes[j, e] = abs(current)
                acc_sizes[j, e] = sizes[j, e] * abs_mu2
        for e in range(n_e):
            times[e] = positions[i, e] / speeds[s]
        for e in range(n_e - 1):
            durations[e] = times[e + 1] - times[e]
        durations[n_e - 1] = tail
        case = i * speeds.size + s
        peak, t, left = _search(acc, acc_sizes, acc_ends, mu, times, durations, stack, screen)
        out[case, 0], out[case, 1] = peak, t
        out[case, 2] = _at(states, mu, times, t, 0)
        peak, t, left2 = _search(states, sizes, ends, mu, times, durations, stack, screen)
        out[case, 3], out[case, 4] = peak, t
        out[case, 5] = _at(states, mu, times, t, 2)
        out[case, 6] = left + left2


@numba.njit(cache=True)
def reference_kernel(positions, loads, kind, which, distinct, residues, exponents, speeds,
                     tail):
    """Every train x speed on the calling thread: (T * S, 7) as the package's batch_kernel."""
    out = np.empty((positions.shape[0] * speeds.size, 7))
    stack = np.empty((STACK, 8))
    for s in range(speeds.size):
        _one_speed(s, out, positions, loads, kind, which, distinct, residues, exponents,
                   speeds, tail, stack)
    return out


@numba.njit(parallel=True, cache=True)
def reference_kernel_parallel(positions, loads, kind, which, distinct, residues, exponents,
                              speeds, tail):
    """:func:`reference_kernel` with the speeds on numba's threads."""
    out = np.empty((positions.shape[0] * speeds.size, 7))
    for s in numba.prange(speeds.size):
        stack = np.empty((STACK, 8))
        _one_speed(s, out, positions, loads, kind, which, distinct, residues, exponents,
                   speeds, tail, stack)
    return out


def reference_peaks(system, trains, speeds_m_per_s, parallel=False):
    """
    Return (T, S, 7): the package's six peak fields of every case, and the open flag.

    ``system`` a ModalSystem of decaying terms, ``trains`` of point loads, speeds [m/s].
    """
    speeds = np.asarray(speeds_m_per_s, dtype=float)
    unit = solver.conjugate_half(solver.unit_response(system, speeds))
    residues = np.ascontiguousarray(np.stack([unit.entry, unit.exit], axis=1))
    sequences = [solver.event_sequence(t, system.bridge.span_m) for t in trains]
    count = max(s.n_events for s in sequences)
    positions = np.empty((len(trains), count))
    loads = np.zeros((len(trains), count))
    kinds = np.zeros((len(trains), count), np.int64)
    for k, sequence in enumerate(sequences):
        positions[k, :sequence.n_events] = sequence.positions_m
        positions[k, sequence.n_events:] = sequence.positions_m[-1]
        loads[k, :sequence.n_events] = sequence.loads_n
        kinds[k, :sequence.n_events] = sequence.kinds
    gaps = np.diff(positions, axis=1, prepend=positions[:, :1])
    distinct, which = np.unique(gaps, return_inverse=True)
    kernel = reference_kernel_parallel if parallel else reference_kernel
    out = kernel(positions, loads, kinds, which.reshape(gaps.shape).astype(np.int64),
                 distinct, residues, np.ascontiguousarray(unit.exponents), speeds,
                 solver.free_vibration_duration_s(system))
    return out.reshape(len(trains), speeds.size, 7)


def reference_envelope(system, trains, speeds_kmh, refine_step_kmh=0.1, half_width_kmh=1.0,
                       parallel=False):
    """
    Return {(train, quantity): (speed [km/h], peak)} as sweep.envelope's maxima.

    The grid, then every train's and quantity's refinement in one batch per train (its two
    quantities' speeds together).
    """
    speeds_kmh = np.asarray(speeds_kmh, dtype=float)
    grid = reference_peaks(system, trains, speeds_kmh / 3.6, parallel)
    maxima = {}
    for k, train in enumerate(trains):
        fine = []
        for column in (0, 3):
            j = int(np.argmax(grid[k, :, column]))
            maxima[train.name, column] = (speeds_kmh[j], grid[k, j, column])
            f = np.arange(speeds_kmh[j] - half_width_kmh,
                          speeds_kmh[j] + half_width_kmh + 0.5 * refine_step_kmh,
                          refine_step_kmh)
            fine.append(f[(f >= speeds_kmh.min()) & (f <= speeds_kmh.max())])
        both = np.concatenate(fine)
        local = reference_peaks(system, [train], both / 3.6)[0]
        start = 0
        for column, f in zip((0, 3), fine):
            values = local[start:start + f.size, column]
            start += f.size
            i = int(np.argmax(values))
            if values[i] > maxima[train.name, column][1]:
                maxima[train.name, column] = (f[i], values[i])
    return {(name, 'acceleration' if column == 0 else 'displacement'): value
            for (name, column), value in maxima.items()}
