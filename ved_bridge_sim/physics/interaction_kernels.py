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
Compiled (numba) integrator of vehicle-bridge interaction: DOP853 between axle events.

The equations are those of :mod:`.interaction` (its module notes), the right-hand side
assembled from arrays only: the deck's modal mass (diagonal), damping and stiffness matrices,
the wave numbers n pi / L and the per-axle rows (offset, static load, m_w, m_b, m_c, k_1, c_1,
k_2, c_2). The mode shapes sin(n pi x / L) and their slopes are evaluated inside; the coupled
mass matrix M + sum m_w phi phi^T (N x N) is solved by a Cholesky factorisation; each axle's
bogie and car body only see their own wheel.

The integrator is scipy's DOP853 (Hairer, Norsett, Wanner, "Solving Ordinary Differential
Equations I", II.10; scipy.integrate._ivp.rk) written step for step: the same coefficients
(scipy's ``dop853_coefficients``), the same initial step (``select_initial_step``), the same
error norm (the 5th- and 3rd-order estimators), step control (safety 0.9, factors 0.2..10,
no growth after a rejection) and 7th-degree dense output. It runs every segment between axle
events in one call, samples the dense output on the grid of :func:`.interaction.
interaction_passage` and keeps the samples; :func:`refine_kernel` integrates the segment of a
peak again (the same steps) and runs scipy's bounded Brent search (``fminbound``) on its dense
output. The results equal scipy's to the integration tolerance, not to the last bit: the sums
are taken in another order.

Compiled code is cached next to this module (``cache=True``); a fresh install compiles it on
the first compiled passage (about 30 s here, a minute under load): :func:`ready` tells whether
that is still to come, and the offline commands say so before they start.
"""

from __future__ import annotations

import math

from numba.core.caching import NullCache
import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

from .kernels import cached_njit

N_STAGES = _dop.N_STAGES
N_STAGES_EXTENDED = _dop.N_STAGES_EXTENDED
INTERPOLATOR_POWER = _dop.INTERPOLATOR_POWER
A_FULL = np.ascontiguousarray(_dop.A, dtype=np.float64)
C_FULL = np.ascontiguousarray(_dop.C, dtype=np.float64)
B = np.ascontiguousarray(_dop.B, dtype=np.float64)
E3 = np.ascontiguousarray(_dop.E3, dtype=np.float64)
E5 = np.ascontiguousarray(_dop.E5, dtype=np.float64)
D = np.ascontiguousarray(_dop.D, dtype=np.float64)
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 8.0             # -1 / (error estimator order 7 + 1)
# rows of the per-axle parameter array
AXLE_ROWS = ('offset_m', 'load_n', 'wheel_mass_kg', 'bogie_mass_kg', 'body_mass_kg',
             'primary_stiffness_n_per_m', 'primary_damping_n_s_per_m',
             'secondary_stiffness_n_per_m', 'secondary_damping_n_s_per_m')
# which quantity :func:`refine_kernel` maximises
DISPLACEMENT, ACCELERATION, BODY = 0, 1, 2
# status of a kernel: 0 done, else the integrator's step fell below 10 ulp of t
STEP_TOO_SMALL = 1


@cached_njit(inline='always')
def _on_span(axles, speed, span, start, stop, on):
    """
    Fill ``on`` with the axles on the span in (start, stop) (at its middle).

    Returns (how many, how many have entered): the axles are sorted by offset, so those that
    have entered are the first ones; the others' states are still exactly 0.
    """
    mid = 0.5 * (start + stop)
    count = 0
    entered = 0
    for i in range(axles.shape[1]):
        x = speed * mid - axles[0, i]
        if x > 0.0:
            entered += 1
            if x < span:
                on[count] = i
                count += 1
    return count, entered


@cached_njit(inline='always')
def _rhs(t, y, out, mass, damping, stiffness, wave, speed, axles, sprung, on, n_on, n_in,
         phi, dphi, mat, vec, f1, f2):
    """
    Write y' at (t, y) into ``out`` (the equations of :mod:`.interaction`).

    State: q (N), q' (N), then per axle z_b, z_c, z_b', z_c'; only the first ``n_in`` axles
    (those that have entered) are computed, the others' states and derivatives being 0.

    (M + sum m_w phi phi^T) q'' = sum phi (P + f_1 - m_w (2 v phi'^T q' + v^2 phi''^T q))
    - C q' - K q, phi'' = -(n pi / L)^2 phi; m_b z_b'' = f_2 - f_1, m_c z_c'' = -f_2.
    """
    n = wave.size
    v = speed
    for k in range(n_on):
        x = v * t - axles[0, on[k]]
        for j in range(n):
            phi[k, j] = math.sin(wave[j] * x)
            dphi[k, j] = math.cos(wave[j] * x) * wave[j]
    for j in range(n):
        acc = 0.0
        for m in range(n):
            acc -= damping[j, m] * y[n + m] + stiffness[j, m] * y[m]
        vec[j] = acc
        out[j] = y[n + j]
    if not sprung:
        for k in range(n_on):
            load = axles[1, on[k]]
            for j in range(n):
                vec[j] += phi[k, j] * load
        for j in range(n):
            out[n + j] = vec[j] / mass[j]
        return
    base = 2 * n
    for i in range(n_in):
        zb, zc = y[base + 4 * i], y[base + 4 * i + 1]
        zbd, zcd = y[base + 4 * i + 2], y[base + 4 * i + 3]
        f1[i] = axles[5, i] * zb + axles[6, i] * zbd
        f2[i] = axles[7, i] * (zc - zb) + axles[8, i] * (zcd - zbd)
    for j in range(n):
        for m in range(n):
            mat[j, m] = 0.0
        mat[j, j] = mass[j]
    for k in range(n_on):
        i = on[k]
        zw = 0.0
        zwd = 0.0
        convective = 0.0
        for j in range(n):
            zw += phi[k, j] * y[j]
            zwd += phi[k, j] * y[n + j] + v * dphi[k, j] * y[j]
            convective += (2.0 * v * dphi[k, j] * y[n + j]
                           - v * v * phi[k, j] * wave[j] * wave[j] * y[j])
        f1[i] -= axles[5, i] * zw + axles[6, i] * zwd
        mw = axles[2, i]
        force = axles[1, i] + f1[i] - mw * convective
        for j in range(n):
            vec[j] += phi[k, j] * force
            for m in range(n):
                mat[j, m] += mw * phi[k, j] * phi[k, m]
    # Cholesky M = L L^T in place (lower triangle), then L L^T q'' = vec
    for j in range(n):
        s = mat[j, j]
        for m in range(j):
            s -= mat[j, m] * mat[j, m]
        mat[j, j] = math.sqrt(s)
        for r in range(j + 1, n):
            s = mat[r, j]
            for m in range(j):
                s -= mat[r, m] * mat[j, m]
            mat[r, j] = s / mat[j, j]
    for j in range(n):
        s = vec[j]
        for m in range(j):
            s -= mat[j, m] * vec[m]
        vec[j] = s / mat[j, j]
    for j in range(n - 1, -1, -1):
        s = vec[j]
        for m in range(j + 1, n):
            s -= mat[m, j] * vec[m]
        vec[j] = s / mat[j, j]
    for j in range(n):
        out[n + j] = vec[j]
    for i in range(n_in):
        out[base + 4 * i] = y[base + 4 * i + 2]
        out[base + 4 * i + 1] = y[base + 4 * i + 3]
        out[base + 4 * i + 2] = (f2[i] - f1[i]) / axles[3, i]
        out[base + 4 * i + 3] = -f2[i] / axles[4, i]


@cached_njit()
def _work(size, n, n_axles):
    """Allocate the work arrays of one passage."""
    rows = max(n_axles, 1)
    return (np.zeros((N_STAGES_EXTENDED, size)), np.zeros(size), np.zeros(size),
            np.zeros(size), np.zeros(size), np.zeros((INTERPOLATOR_POWER, size)),
            np.zeros((rows, n)), np.zeros((rows, n)), np.zeros((n, n)), np.zeros(n),
            np.zeros(rows), np.zeros(rows), np.zeros(rows, np.int64))


@cached_njit(inline='always')
def _ulp_above(t):
    """Return nextafter(t, inf) - t for t >= 0."""
    if t == 0.0:
        return 5e-324
    _, e = math.frexp(abs(t))
    return math.ldexp(1.0, e - 53)


@cached_njit()
def _call(t, y, out, rhs_args):
    (mass, damping, stiffness, wave, speed, axles, sprung, on, n_on, n_in,
     phi, dphi, mat, vec, g1, g2) = rhs_args
    _rhs(t, y, out, mass, damping, stiffness, wave, speed, axles, sprung, on, n_on, n_in,
         phi, dphi, mat, vec, g1, g2)


@cached_njit()
def _quantities(t, y, which, axle, midspan, rhs_args, deriv):
    """
    Return (w, w'', largest |z_c''|, its axle) at mid-span from the state y at t.

    ``which`` -1 for all three; DISPLACEMENT, ACCELERATION or BODY (of ``axle``) for one.
    """
    (mass, damping, stiffness, wave, speed, axles, sprung, on, n_on, n_in,
     phi, dphi, mat, vec, g1, g2) = rhs_args
    n = wave.size
    w = 0.0
    for j in range(n):
        w += midspan[j] * y[j]
    if which == DISPLACEMENT:
        return w, 0.0, 0.0, 0
    a = 0.0
    if which != BODY:
        _call(t, y, deriv, rhs_args)
        for j in range(n):
            a += midspan[j] * deriv[n + j]
    if which == ACCELERATION or not sprung:
        return w, a, math.nan, 0
    base = 2 * n
    best = 0.0
    best_axle = 0
    first = axle if which == BODY else 0
    last = axle + 1 if which == BODY else n_in
    for i in range(first, last):
        zb, zc = y[base + 4 * i], y[base + 4 * i + 1]
        zbd, zcd = y[base + 4 * i + 2], y[base + 4 * i + 3]
        body = abs((axles[7, i] * (zc - zb) + axles[8, i] * (zcd - zbd)) / axles[4, i])
        if body > best:
            best = body
            best_axle = i
    return w, a, best, best_axle


@cached_njit()
def _initial_step(t0, y0, f0, t_bound, rtol, atol, active, rhs_args, y1, f1):
    """Return the first step of a segment, as scipy's select_initial_step does (order 7)."""
    size = y0.size
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0
    d0 = 0.0
    d1 = 0.0
    for i in range(active):
        scale = atol[i] + abs(y0[i]) * rtol
        d0 += (y0[i] / scale) ** 2
        d1 += (f0[i] / scale) ** 2
    d0 = math.sqrt(d0 / size)
    d1 = math.sqrt(d1 / size)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    for i in range(active):
        y1[i] = y0[i] + h0 * f0[i]
    _call(t0 + h0, y1, f1, rhs_args)
    d2 = 0.0
    for i in range(active):
        scale = atol[i] + abs(y0[i]) * rtol
        d2 += ((f1[i] - f0[i]) / scale) ** 2
    d2 = math.sqrt(d2 / size) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, interval)


@cached_njit(inline='always')
def _combine(stages, row, count, y, h, active, out):
    """Write y + h sum_j row[j] stages[j] (the first ``count`` stages, zeros skipped) to out."""
    for i in range(active):
        out[i] = 0.0
    for j in range(count):
        c = row[j]
        if c != 0.0:
            for i in range(active):
                out[i] += stages[j, i] * c
    for i in range(active):
        out[i] = y[i] + out[i] * h


@cached_njit()
def _step(t, y, f, h_abs, t_bound, rtol, atol, active, rhs_args, stages, y_new, stage_y):
    """
    Take one accepted DOP853 step from (t, y), f = y'(t) (scipy's RungeKutta._step_impl).

    Returns (t_new, h_abs for the next step, evaluations, ok); y_new and stages[12] =
    y'(t_new) filled. Only the first ``active`` components are computed (the others are 0).
    """
    size = y.size
    min_step = 10.0 * _ulp_above(t)
    if h_abs < min_step:
        h_abs = min_step
    rejected = False
    evaluations = 0
    while True:
        if h_abs < min_step:
            return t, h_abs, evaluations, False
        t_new = t + h_abs
        if t_new - t_bound > 0.0:
            t_new = t_bound
        h = t_new - t
        h_abs = abs(h)
        for i in range(active):
            stages[0, i] = f[i]
        for s in range(1, N_STAGES):
            _combine(stages, A_FULL[s], s, y, h, active, stage_y)
            _call(t + C_FULL[s] * h, stage_y, stages[s], rhs_args)
        _combine(stages, B, N_STAGES, y, h, active, y_new)
        _call(t + h, y_new, stages[N_STAGES], rhs_args)
        evaluations += N_STAGES
        err5 = 0.0
        err3 = 0.0
        for i in range(active):
            sc = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
            e5 = 0.0
            e3 = 0.0
            for j in range(N_STAGES + 1):
                if E5[j] != 0.0:
                    e5 += stages[j, i] * E5[j]
                if E3[j] != 0.0:
                    e3 += stages[j, i] * E3[j]
            err5 += (e5 / sc) ** 2
            err3 += (e3 / sc) ** 2
        if err5 == 0.0 and err3 == 0.0:
            error_norm = 0.0
        else:
            error_norm = abs(h) * err5 / math.sqrt((err5 + 0.01 * err3) * size)
        if error_norm < 1.0:
            if error_norm == 0.0:
                factor = MAX_FACTOR
            else:
                factor = min(MAX_FACTOR, SAFETY * error_norm ** ERROR_EXPONENT)
            if rejected:
                factor = min(1.0, factor)
            return t_new, h_abs * factor, evaluations, True
        h_abs *= max(MIN_FACTOR, SAFETY * error_norm ** ERROR_EXPONENT)
        rejected = True


@cached_njit()
def _dense(t_old, h, y_old, y_new, active, rhs_args, stages, stage_y, F):
    """Fill F (7, size), DOP853's interpolant of the step just taken (3 more stages)."""
    for s in range(N_STAGES + 1, N_STAGES_EXTENDED):
        _combine(stages, A_FULL[s], s, y_old, h, active, stage_y)
        _call(t_old + C_FULL[s] * h, stage_y, stages[s], rhs_args)
    for i in range(active):
        delta = y_new[i] - y_old[i]
        F[0, i] = delta
        F[1, i] = h * stages[0, i] - delta
        F[2, i] = 2.0 * delta - h * (stages[N_STAGES, i] + stages[0, i])
    for r in range(INTERPOLATOR_POWER - 3):
        for i in range(active):
            F[3 + r, i] = 0.0
        for j in range(N_STAGES_EXTENDED):
            c = D[r, j]
            if c != 0.0:
                for i in range(active):
                    F[3 + r, i] += c * stages[j, i]
        for i in range(active):
            F[3 + r, i] *= h
    return N_STAGES_EXTENDED - N_STAGES - 1


@cached_njit(inline='always')
def _interpolate(x, F, y_old, active, out):
    """DOP853's dense output at x = (t - t_old) / h (scipy's Dop853DenseOutput)."""
    # the same operations per component as scipy's loop, in passes over the components
    for i in range(active):
        out[i] = F[INTERPOLATOR_POWER - 1, i] * x
    for k in range(1, INTERPOLATOR_POWER):
        factor = x if k % 2 == 0 else 1.0 - x
        row = INTERPOLATOR_POWER - 1 - k
        for i in range(active):
            out[i] = (out[i] + F[row, i]) * factor
    for i in range(active):
        out[i] += y_old[i]


@cached_njit(inline='always')
def _segment_setup(axles, speed, span, start, stop, on, sprung, n):
    """Return (axles on the span, axles entered, active state components) of one segment."""
    n_on, n_in = _on_span(axles, speed, span, start, stop, on)
    active = 2 * n + 4 * n_in if sprung else 2 * n
    return n_on, n_in, active


@cached_njit()
def passage_kernel(bounds, counts, mass, damping, stiffness, wave, midspan, speed, span, axles,
                   sprung, rtol, atol, segment_starts, segment_steps, sample_t, sample_w,
                   sample_a, sample_b, sample_axle):
    """
    Integrate one passage over its segments between axle events and sample its dense output.

    ``bounds`` (S + 1,) [s]; ``counts`` (S,) samples per segment (0: an empty segment), the
    samples linspace(start, stop, count) written in order to sample_* (w [m], w'' [m/s^2],
    the largest |z_c''| [m/s^2] and its axle). Axles sorted by offset (rows AXLE_ROWS), the
    state q, q', then z_b, z_c, z_b', z_c' axle by axle, atol in that order. Each segment's
    initial state goes to segment_starts (S, size) and its accepted steps to segment_steps.
    Returns (status, failed segment, rhs evaluations).
    """
    n = wave.size
    n_axles = axles.shape[1]
    size = segment_starts.shape[1]
    work = _work(size, n, n_axles)
    (stages, y, y_new, stage_y, f, F, phi, dphi, mat, vec, g1, g2, on) = work
    deriv = np.zeros(size)
    dense = np.zeros(size)
    y_old = np.zeros(size)
    evaluations = 0
    position = 0
    t_old = 0.0
    h = 1.0
    for s in range(bounds.size - 1):
        start, stop = bounds[s], bounds[s + 1]
        if not stop > start:
            continue
        n_on, n_in, active = _segment_setup(axles, speed, span, start, stop, on, sprung, n)
        rhs_args = (mass, damping, stiffness, wave, speed, axles, sprung, on, n_on, n_in,
                    phi, dphi, mat, vec, g1, g2)
        for i in range(size):
            segment_starts[s, i] = y[i]
        _call(start, y, f, rhs_args)
        h_abs = _initial_step(start, y, f, stop, rtol, atol, active, rhs_args, stage_y, deriv)
        evaluations += 2
        count = counts[s]
        div = count - 1
        step_t = (stop - start) / div
        index = 0
        t = start
        steps = 0
        while index < count:
            sample = start + index * step_t if index < div else stop
            if sample <= t:
                if index == 0:
                    for i in range(active):
                        dense[i] = y[i]
                else:
                    _interpolate((sample - t_old) / h, F, y_old, active, dense)
                w, a, b, axle = _quantities(sample, dense, -1, 0, midspan, rhs_args, deriv)
                sample_t[position] = sample
                sample_w[position] = w
                sample_a[position] = a
                sample_b[position] = b
                sample_axle[position] = axle
                position += 1
                index += 1
                continue
            t_new, h_abs, used, ok = _step(t, y, f, h_abs, stop, rtol, atol, active, rhs_args,
                                           stages, y_new, stage_y)
            evaluations += used
            if not ok:
                return STEP_TOO_SMALL, s, evaluations
            h = t_new - t
            t_old = t
            evaluations += _dense(t_old, h, y, y_new, active, rhs_args, stages, stage_y, F)
            for i in range(active):
                y_old[i] = y[i]
                y[i] = y_new[i]
                f[i] = stages[N_STAGES, i]
            t = t_new
            steps += 1
        segment_steps[s] = steps
    return 0, -1, evaluations


@cached_njit()
def refine_kernel(which, axle, start, stop, low, high, xatol, y_start, capacity, mass, damping,
                  stiffness, wave, midspan, speed, span, axles, sprung, rtol, atol):
    """
    Maximise |quantity| on [low, high] within one segment (start, stop) from its state y_start.

    The segment is integrated again (the same steps as :func:`passage_kernel`), the dense
    output of the steps that meet [low, high] kept (at most ``capacity``), and scipy's
    bounded Brent search (``fminbound``, maxiter 500) run on -|quantity|. Returns (status,
    largest |quantity|, its time [s]).
    """
    n = wave.size
    n_axles = axles.shape[1]
    size = y_start.size
    work = _work(size, n, n_axles)
    (stages, y, y_new, stage_y, f, F, phi, dphi, mat, vec, g1, g2, on) = work
    deriv = np.zeros(size)
    dense = np.zeros(size)
    kept_t = np.zeros(capacity)
    kept_h = np.zeros(capacity)
    kept_y = np.zeros((capacity, size))
    kept_F = np.zeros((capacity, INTERPOLATOR_POWER, size))
    n_on, n_in, active = _segment_setup(axles, speed, span, start, stop, on, sprung, n)
    rhs_args = (mass, damping, stiffness, wave, speed, axles, sprung, on, n_on, n_in,
                phi, dphi, mat, vec, g1, g2)
    for i in range(size):
        y[i] = y_start[i]
    _call(start, y, f, rhs_args)
    h_abs = _initial_step(start, y, f, stop, rtol, atol, active, rhs_args, stage_y, deriv)
    t = start
    kept = 0
    while t < stop and t < high:
        t_new, h_abs, _, ok = _step(t, y, f, h_abs, stop, rtol, atol, active, rhs_args, stages,
                                    y_new, stage_y)
        if not ok:
            return STEP_TOO_SMALL, math.nan, math.nan
        if t_new >= low and kept < capacity:
            _dense(t, t_new - t, y, y_new, active, rhs_args, stages, stage_y, F)
            kept_t[kept] = t
            kept_h[kept] = t_new - t
            for i in range(active):
                kept_y[kept, i] = y[i]
                for r in range(INTERPOLATOR_POWER):
                    kept_F[kept, r, i] = F[r, i]
            kept += 1
        for i in range(active):
            y[i] = y_new[i]
            f[i] = stages[N_STAGES, i]
        t = t_new

    def negative(x):
        k = 0
        while k < kept - 1 and x > kept_t[k] + kept_h[k]:
            k += 1
        _interpolate((x - kept_t[k]) / kept_h[k], kept_F[k], kept_y[k], active, dense)
        w, a, b, _ = _quantities(x, dense, which, axle, midspan, rhs_args, deriv)
        if which == DISPLACEMENT:
            return -abs(w)
        if which == ACCELERATION:
            return -abs(a)
        return -b

    # scipy.optimize._optimize._minimize_scalar_bounded, line for line
    sqrt_eps = math.sqrt(2.2e-16)
    golden_mean = 0.5 * (3.0 - math.sqrt(5.0))
    a, b = low, high
    fulc = a + golden_mean * (b - a)
    nfc, xf = fulc, fulc
    rat = e = 0.0
    x = xf
    fx = negative(x)
    num = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = True
        if abs(e) > tol1:
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r = e
            e = rat
            if abs(p) < abs(0.5 * q * r) and p > q * (a - xf) and p < q * (b - xf):
                rat = (p + 0.0) / q
                x = xf + rat
                if (x - a) < tol2 or (b - x) < tol2:
                    rat = tol1 * (1.0 if xm - xf >= 0.0 else -1.0)
            else:
                golden = True
        if golden:
            if xf >= xm:
                e = a - xf
            else:
                e = b - xf
            rat = golden_mean * e
        x = xf + (1.0 if rat >= 0.0 else -1.0) * max(abs(rat), tol1)
        fu = negative(x)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if fu <= fnfc or nfc == xf:
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif fu <= ffulc or fulc == xf or fulc == nfc:
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= 500:
            break
    return 0, -fx, xf


def _warm_up_arguments() -> tuple[tuple, tuple]:
    """Tiny inputs of :func:`passage_kernel` and :func:`refine_kernel` (their signatures)."""
    n, n_axles = 1, 1
    size = 2 * n + 4 * n_axles
    deck = (np.ones(n), np.zeros((n, n)), np.ones((n, n)), np.ones(n), np.ones(n))
    axles = np.ones((len(AXLE_ROWS), n_axles))
    axles[0] = 0.0
    passage = (np.array([0.0, 1.0, 2.0]), np.array([2, 2], np.int64)) + deck + (
        1.0, 1.0, axles, True, 1e-6, np.full(size, 1e-9), np.zeros((2, size)),
        np.zeros(2, np.int64), np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4),
        np.zeros(4, np.int64))
    refine = (1, 0, 0.0, 1.0, 0.2, 0.4, 1e-12, np.zeros(size), 4) + deck + (
        1.0, 1.0, axles, True, 1e-6, np.full(size, 1e-9))
    return passage, refine


def warm_up() -> None:
    """Load (or, with an empty cache, compile: about 30 s here) both kernels now."""
    passage, refine = _warm_up_arguments()
    passage_kernel(*passage)
    refine_kernel(*refine)


def _signature(kernel, arguments) -> tuple:
    return tuple(kernel.typeof_pyval(a) for a in arguments)


def ready() -> bool:
    """
    Tell whether the first compiled passage starts at once (no compilation left).

    True when this process holds both kernels, or numba's disk cache has them for this source
    (numba's own index); nothing is loaded or compiled.
    """
    passage, refine = _warm_up_arguments()
    for kernel, arguments in ((passage_kernel, passage), (refine_kernel, refine)):
        signature = _signature(kernel, arguments)
        if signature in kernel.overloads:
            continue
        cache = kernel._cache
        if isinstance(cache, NullCache):
            return False
        try:
            key = cache._index_key(signature, kernel.targetctx.codegen())
            if cache._cache_file._load_index().get(key) is None:
                return False
        except Exception:               # numba's index unreadable or changed
            return False
    return True
