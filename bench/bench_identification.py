#!/usr/bin/env python3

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
Benchmark: the twin's identification of n0 and xi_T on emulated data, and its cost.

1. Bias and spread of the free-decay fit (ved_bridge_sim.twin.identification) against noise
   (0.01-0.05 m/s^2 RMS) and DAQ rate (200-1000 Hz), over many seeds, on both paper bridges
   (paper calibration, xi_T 3.86 / 3.89 %), the linearised deck as ground truth with 20 % of
   the damper area lost (so the truth is not the twin's design), 20 us sampling jitter and 1 %
   dropouts; the train found by the detectors. Printed relative to the truth: bias (mean),
   spread (1 sigma over the seeds), the mean reported 1-sigma, the pull spread (1 = honest
   interval) and the accuracy targets (n0 0.05 %, xi_T 2 %, 1 sigma).
2. Passages to detect a 30 % loss of the added damping: a campaign of mixed HSLM-A trains at
   200-320 km/h through the whole twin (detectors, prediction, fit, Kalman, health), the
   damper area dropping to 70 % at passage 6; passages after the step until WARN and ERROR.
3. Cost per passage of each stage as the twin node's worker runs it (a spawned process with
   worker.WORKER_ENVIRONMENT), beside the previous path in its own process of the same run (the
   default BLAS threads, the Python tracking walk, the numpy offset residual, the envelope
   re-run at every passage): one passage repeated (median), then a campaign of 20 passages
   (mean, median, max per passage), the ratio previous / now and the load average.
4. The fractional damper (Eq 6, time domain) as the truth: the bias of the free-decay xi_T
   against the Eq 8 value at the identified frequency, and the n0 shift of the damper storage;
   then the model-form bias the twin measures on its own model and the corrected estimate
   (ved_bridge_sim.twin.identification.model_form_bias, what Twin.process applies).

5. The joint fit of the whole passage (fit_passage_joint: forced and free response through the
   exact solver, mode 1's n0 and xi_T, a load factor, a speed factor, a time shift and a bias
   free) beside the free decay, on the same passages; then with modes in the truth that the
   model has or lacks (its bias when the model's form is wrong).

    PYTHONPATH=$PWD .venv/bin/python bench/bench_identification.py [--seeds 30]
"""

import argparse
from dataclasses import replace
import math
import os
import time

import numpy as np

from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import time_history
from ved_bridge_sim.physics.trains import hslm_a, HSLM_A_NAMES
from ved_bridge_sim.twin import prediction as prediction_module
from ved_bridge_sim.twin import worker
from ved_bridge_sim.twin.detectors import identify_train
from ved_bridge_sim.twin.emulator import (changed_scenario, DEFAULT_DETECTORS, emulate_campaign,
                                          emulate_passage, SensorModel)
from ved_bridge_sim.twin.health import ERROR, predicted_compliance, WARN
from ved_bridge_sim.twin.identification import (eq8_total_damping_ratio, fit_free_decay,
                                                fit_passage_joint, IDENTIFIED, model_form_bias,
                                                with_model_form_bias)
from ved_bridge_sim.twin.twin import split_passages, Twin, TwinSettings

CASES = {'paper_bridge_1': ('HSLM-A8', 250.0), 'paper_bridge_2': ('HSLM-A8', 300.0)}
NOISES = (0.01, 0.02, 0.05)
RATES = (200.0, 500.0, 1000.0)


def spread_table(seeds):
    print('1. free-decay fit against the truth (relative, %): bias, spread (1 sigma over '
          f'{seeds} seeds), mean reported sigma, pull spread\n')
    print(f'{"bridge":<15} {"noise":>5} {"Hz":>5} | {"n0 bias":>8} {"spread":>7} '
          f'{"sigma":>7} {"pull":>5} {"<0.05":>5} | {"xi bias":>8} {"spread":>7} '
          f'{"sigma":>7} {"pull":>5} {"<2":>4} | {"fails":>5}')
    for bridge, (train, speed_kmh) in CASES.items():
        design = paper_scenario(bridge).modal_system()
        truth = changed_scenario(paper_scenario(bridge), 0.8).modal_system()
        for noise in NOISES:
            for rate in RATES:
                rows, fails = [], 0
                for seed in range(seeds):
                    data = emulate_passage(
                        truth, hslm_a(train), speed_kmh / 3.6,
                        SensorModel(rate, noise, sample_jitter_s=2e-5, dropout_fraction=0.01),
                        np.random.default_rng(seed))
                    ident = identify_train(DEFAULT_DETECTORS, data.pulses_s,
                                           truth.bridge.span_m)
                    fit = fit_free_decay(data.time_s, data.acceleration_m_per_s2,
                                         ident.last_exit_time_s, design.first_frequency_hz,
                                         design.total_damping_ratio)
                    if fit.status != IDENTIFIED:
                        fails += 1
                        continue
                    rows.append((fit.first_frequency_hz, fit.first_frequency_sigma_hz,
                                 fit.total_damping_ratio, fit.total_damping_sigma))
                r = np.array(rows)
                f0, x0 = truth.first_frequency_hz, truth.total_damping_ratio
                ef, ex = (r[:, 0] - f0) / f0, (r[:, 2] - x0) / x0
                pf, px = (r[:, 0] - f0) / r[:, 1], (r[:, 2] - x0) / r[:, 3]
                sf, sx = ef.std(ddof=1), ex.std(ddof=1)
                print(f'{bridge:<15} {noise:>5.2f} {rate:>5.0f} | {100 * ef.mean():>+8.4f} '
                      f'{100 * sf:>7.4f} {100 * np.mean(r[:, 1]) / f0:>7.4f} '
                      f'{pf.std(ddof=1):>5.2f} {"yes" if sf < 5e-4 else "no":>5} | '
                      f'{100 * ex.mean():>+8.3f} {100 * sx:>7.3f} '
                      f'{100 * np.mean(r[:, 3]) / x0:>7.3f} {px.std(ddof=1):>5.2f} '
                      f'{"yes" if sx < 0.02 else "no":>4} | {fails:>5}')
        peak = np.abs(emulate_passage(truth, hslm_a(train), speed_kmh / 3.6,
                                      SensorModel(1000.0, 0.0),
                                      np.random.default_rng(0)).acceleration_m_per_s2).max()
        print(f'   ({bridge}: {train} at {speed_kmh:g} km/h, peak {peak:.2f} m/s^2; truth n0 '
              f'{truth.first_frequency_hz:.4f} Hz, xi_T {100 * truth.total_damping_ratio:.3f} '
              f'%, design {100 * design.total_damping_ratio:.3f} %)')
    print()


def detection(seeds):
    print('2. passages to detect a 30 % loss of the added damping (area 100 % -> 70 % after '
          'passage 5), mixed HSLM-A at 200-320 km/h, 0.02 m/s^2 at 500 Hz\n')
    print(f'{"bridge":<15} {"to WARN":>14} {"to ERROR":>14} {"loss at the end":>16}')
    for bridge in CASES:
        scenario = paper_scenario(bridge)
        to_warn, to_error, final = [], [], []
        for seed in range(seeds):
            rng = np.random.default_rng(1000 + seed)
            n = 20
            trains = [hslm_a(HSLM_A_NAMES[k]) for k in rng.integers(0, 10, n)]
            speeds = rng.uniform(200.0, 320.0, n) / 3.6
            factors = [1.0] * 5 + [0.7] * (n - 5)
            passages = emulate_campaign(scenario, trains, speeds, factors,
                                        SensorModel(500.0, 0.02, dropout_fraction=0.01,
                                                    missed_pulse_probability=0.1),
                                        seed=seed)
            twin = Twin(scenario, TwinSettings(DEFAULT_DETECTORS, measure_clock_offset=False))
            levels = []
            for p in passages:
                data = split_passages(p.pulses_s, p.time_s, p.acceleration_m_per_s2)[0]
                levels.append(twin.process(data).health.level)
            after = levels[5:]
            to_warn.append(next((k + 1 for k, v in enumerate(after) if v in (WARN, ERROR)),
                                np.inf))
            to_error.append(next((k + 1 for k, v in enumerate(after) if v == ERROR), np.inf))
            final.append(twin.health.state().added_damping_loss)

        def describe(values):
            v = np.array(values, float)
            done = v[np.isfinite(v)]
            if not done.size:
                return 'never'
            mark = '*' if done.size < v.size else ''
            return f'{np.median(done):.0f} ({done.min():.0f}-{done.max():.0f}){mark}'

        print(f'{bridge:<15} {describe(to_warn):>14} {describe(to_error):>14} '
              f'{100 * np.mean(final):>9.1f} +- {100 * np.std(final):.1f} %')
    print('   median (min-max) over the seeds; * = not reached in every seed within 15 '
          'passages\n')


def cost(repeats):
    print("3. cost per passage [ms] as the twin node's worker runs it (a spawned process, "
          'worker.WORKER_ENVIRONMENT: one BLAS thread), beside the previous path in the same '
          "run (its own process: OpenBLAS's default threads, one a core, the Python tracking "
          'walk, the numpy '
          'residual of the offset search, the envelope at every passage), the two processes '
          'taking turns\n')
    # the previous path with OpenBLAS's own default (a thread a core): the package now sets
    # one thread in every process that imports it, this bench's included, unless told
    cores = str(os.cpu_count() or 1)
    previous = {'OPENBLAS_NUM_THREADS': cores, 'MKL_NUM_THREADS': cores}
    pools = {name: _pool(environment) for name, environment in
             (('previous', previous), ('now', worker.WORKER_ENVIRONMENT))}
    try:
        single = {(bridge, name): [] for bridge in CASES for name in pools}
        for _ in range(repeats):
            for bridge in CASES:
                for name, pool in pools.items():
                    single[bridge, name].append(
                        pool.submit(_stage_times, bridge, name == 'previous').result())
        campaign = {(bridge, name): pool.submit(_campaign_times, bridge,
                                                name == 'previous').result()
                    for bridge in CASES for name, pool in pools.items()}
    finally:
        for pool in pools.values():
            worker.stop(pool)
    stages = ('detectors', '+offset', 'fit', 'process', 'envelope', 'passage')
    print(f'{"bridge":<15} {"path":<8} {"samples":>7} {"history":>8} '
          + ' '.join(f'{s:>9}' for s in stages) + f' {"ratio":>6}')
    for bridge in CASES:
        median = {name: {key: float(np.median([row[key] for row in single[bridge, name]]))
                         for key in single[bridge, name][0]} for name in pools}
        for name, row in median.items():
            ratio = median['previous']['passage'] / row['passage']
            print(f'{bridge:<15} {name:<8} {row["samples"]:>7.0f} {row["history"]:>8.2f} '
                  + ' '.join(f'{row[s]:>9.2f}' for s in stages)
                  + (f' {ratio:>6.1f}' if name == 'now' else ''))
    print(f'   median of {repeats} repeats of one passage (HSLM-A8, 500 Hz, 0.02 m/s^2); history: '
          'one exact time history of it; +offset: the prediction with the clock-offset search;\n'
          '   fit: the free decay; process: Twin.process (detectors, prediction, fit, model '
          'check, health); envelope: the predicted compliance, 10 HSLM-A x 321 speeds at the '
          'identified damping\n   (now: the grid of envelopes, its nodes computed); passage: '
          'process + envelope')
    print('\n   a campaign of 20 passages (mixed HSLM-A, 200-320 km/h, the damper area at 70 % '
          'from passage 6): Twin.process + Twin.compliance per passage [ms]\n')
    print(f'{"bridge":<15} {"path":<8} {"mean":>7} {"median":>7} {"max":>7} {"envelopes":>9} '
          f'{"direct":>6} {"between":>8} {"ratio":>6}')
    for bridge in CASES:
        for name in pools:
            row = campaign[bridge, name]
            ratio = campaign[bridge, 'previous']['mean'] / row['mean']
            print(f'{bridge:<15} {name:<8} {row["mean"]:>7.2f} {row["median"]:>7.2f} '
                  f'{row["max"]:>7.2f} {row["envelopes"]:>9} {row["direct"]:>6} '
                  f'{row["between"]:>8.1f} '
                  + (f'{ratio:>6.1f}' if name == 'now' else ''))
    print(f'   envelopes: compiled envelopes run over the campaign (previous: one a passage; now: '
          f"the grid nodes, 0.25 km/h apart, the design's before the first passage as the "
          f"worker's warm-up computes them, and the direct envelopes);\n   direct: the "
          f'passages whose nodes were not kept, answered by the direct envelope at the estimate '
          f'(its nodes left to the prefetch);\n   between: the mean time between two passages '
          f"spent computing the nodes around the new estimate (the worker's prefetch, not in "
          f"the passage's time); load average "
          f'{" ".join(f"{x:.1f}" for x in os.getloadavg())}')


def _pool(environment):
    """Return a spawned process started with ``environment`` (as worker.start does)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context('spawn'))
    with worker.worker_environment(environment):
        pool.submit(int).result()
    return pool


def _use_previous_path():
    """Put the previous path's pieces back in this process (the bench's child only)."""
    from ved_bridge_sim.twin import detectors, prediction, twin

    detectors._track = _loop_track
    prediction.predict_passage = _previous_predict_passage
    twin.predict_passage = _previous_predict_passage


def _loop_track(ref_times, other, lag_s, tolerance_s):
    """Walk as the detectors did before the walk was compiled (test_fast_paths holds it)."""
    from ved_bridge_sim.twin.detectors import LAG_SMOOTHING

    order = np.argsort(ref_times)
    gaps = np.abs(other[None, :] - ref_times[order][:, None] - lag_s)
    anchor = int(np.unravel_index(np.argmin(gaps), gaps.shape)[0])
    pairs = {}
    used = np.zeros(other.size, bool)
    for walk in (order[anchor:], order[:anchor][::-1]):
        lag = lag_s
        for i in walk:
            for trial in (lag, lag_s):
                distance = np.where(used, np.inf, np.abs(other - ref_times[i] - trial))
                k = int(np.argmin(distance))
                if distance[k] < tolerance_s:
                    pairs[int(i)] = k
                    used[k] = True
                    lag += LAG_SMOOTHING * (other[k] - ref_times[i] - lag)
                    break
    return pairs


class _NumpyShiftedResidual(prediction_module.ShiftedResidual):
    """The residual in numpy (its sums and its moving samples), as before it was compiled."""

    def __init__(self, response, time_s, measured, low_s, high_s):
        events = response.event_times_s
        mu = response.exponents
        earliest = np.searchsorted(events, time_s - high_s, side='right') - 1
        latest = np.searchsorted(events, time_s - low_s, side='right') - 1
        fixed = earliest == latest
        on = fixed & (earliest >= 0)
        seg = earliest[on]
        amplitude = (response.states[seg] * mu ** 2
                     * np.exp(mu * (time_s[on] - events[seg])[:, None]))
        self._low_s, self._high_s = float(low_s), float(high_s)
        self._mu = mu
        self._squares = float(measured @ measured)
        self._cross = measured[on] @ amplitude
        self._gram = amplitude.T @ amplitude
        self._hermitian = amplitude.T @ np.conj(amplitude)
        moving = ~fixed
        self._moving_t, self._moving_a = time_s[moving], measured[moving]
        first = earliest[moving]
        width = int((latest[moving] - first).max(initial=0)) + 1
        segments = first[:, None] + np.arange(width)[None, :]
        inside = (segments >= 0) & (segments <= latest[moving][:, None])
        clipped = np.clip(segments, 0, events.size - 1)
        moving_amplitude = (response.states[clipped] * mu ** 2 * np.exp(
            mu * (self._moving_t[:, None] - events[clipped])[..., None]))
        moving_amplitude[~inside] = 0.0
        self._moving_amplitude = moving_amplitude
        self._crossings = np.where(inside[:, 1:], events[clipped[:, 1:]], np.inf)

    def __call__(self, shifts_s):
        s = np.atleast_1d(np.asarray(shifts_s, dtype=float))
        w = np.exp(-self._mu[None, :] * s[:, None])
        fixed = (-2.0 * (w @ self._cross).real
                 + 0.5 * (np.einsum('sj,jk,sk->s', w, self._gram, w).real
                          + np.einsum('sj,jk,sk->s', w, self._hermitian, np.conj(w)).real))
        if not self._moving_t.size:
            return self._squares + fixed
        instant = self._moving_t[None, :] - s[:, None]
        offset = (self._crossings[None, :, :] <= instant[:, :, None]).sum(axis=2)
        rows = np.arange(self._moving_t.size)[None, :]
        predicted = np.einsum('smj,sj->sm', self._moving_amplitude[rows, offset], w).real
        moving = (predicted * (predicted - 2.0 * self._moving_a[None, :])).sum(axis=1)
        return self._squares + fixed + moving


def _previous_predict_passage(system, identification, time_s, measured_m_per_s2,
                              clock_offset_s=0.0, measure_offset=True):
    """Predict as before: the grid on one numpy residual, Brent on a second, narrower one."""
    from scipy.optimize import minimize_scalar

    from ved_bridge_sim.physics.solver import passage_response
    from ved_bridge_sim.twin.prediction import OFFSET_GRID, OFFSET_SEARCH_S, Prediction

    t = np.asarray(time_s, dtype=float)
    measured = np.asarray(measured_m_per_s2, dtype=float)
    response = passage_response(system, identification.train, identification.speed_m_per_s)
    model_t = t - clock_offset_s - identification.entry_time_s
    predicted = response.evaluate(model_t, 2)
    offset = 0.0
    if measure_offset and t.size:
        grid = np.linspace(-OFFSET_SEARCH_S, OFFSET_SEARCH_S, OFFSET_GRID)
        costs = _NumpyShiftedResidual(response, model_t, measured, grid[0], grid[-1])(grid)
        k = int(np.argmin(costs))
        step = grid[1] - grid[0]
        bounds = (grid[k] - step, grid[k] + step)
        near = _NumpyShiftedResidual(response, model_t, measured, *bounds)
        offset = float(minimize_scalar(lambda shift: float(near(shift)[0]), bounds=bounds,
                                       method='bounded', options={'xatol': 1e-6}).x)
    measured_peak = float(np.max(np.abs(measured)))
    predicted_peak = float(np.max(np.abs(predicted)))
    rms = float(np.sqrt(np.mean((measured - predicted) ** 2)))
    return Prediction(t, predicted, rms, measured_peak, predicted_peak,
                      measured_peak / predicted_peak, offset)


def _median_ms(call, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def _stage_times(bridge, previous, repeats=1):
    """Time each stage of one passage of ``bridge`` (in the bench's child process)."""
    from ved_bridge_sim.twin import prediction

    if previous:
        _use_previous_path()
    train, speed_kmh = CASES[bridge]
    scenario = paper_scenario(bridge)
    system = scenario.modal_system()
    data = emulate_passage(system, hslm_a(train), speed_kmh / 3.6, SensorModel(500.0, 0.02),
                           np.random.default_rng(0))
    passage = split_passages(data.pulses_s, data.time_s, data.acceleration_m_per_s2)[0]
    ident = identify_train(DEFAULT_DETECTORS, data.pulses_s, system.bridge.span_m)
    twin = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    twin.process(passage)          # the compiled code loaded
    row = {'samples': data.time_s.size}
    row['history'] = _median_ms(lambda: time_history(
        system, hslm_a(train), speed_kmh / 3.6, data.time_s - data.entry_time_s), repeats)
    row['detectors'] = _median_ms(lambda: identify_train(
        DEFAULT_DETECTORS, data.pulses_s, system.bridge.span_m), repeats)
    row['+offset'] = _median_ms(lambda: prediction.predict_passage(
        system, ident, data.time_s, data.acceleration_m_per_s2), repeats)
    row['fit'] = _median_ms(lambda: fit_free_decay(
        data.time_s, data.acceleration_m_per_s2, ident.last_exit_time_s,
        system.first_frequency_hz, system.total_damping_ratio), repeats)

    row['process'] = _median_ms(lambda: twin.process(passage), repeats)
    state = twin.health.state()
    if previous:
        row['envelope'] = _median_ms(lambda: predicted_compliance(
            scenario, state.total_damping_ratio, state.first_frequency_hz), repeats)
    else:
        while twin.prefetch_compliance():   # the nodes around the estimate, as the worker
            pass
        row['envelope'] = _median_ms(twin.compliance, repeats)
    row['passage'] = row['process'] + row['envelope']
    return row


def _campaign_times(bridge, previous):
    """Time Twin.process + compliance per passage over a campaign (the bench's child)."""
    if previous:
        _use_previous_path()
    scenario = paper_scenario(bridge)
    rng = np.random.default_rng(2000)
    n = 20
    trains = [hslm_a(HSLM_A_NAMES[k]) for k in rng.integers(0, 10, n)]
    speeds = rng.uniform(200.0, 320.0, n) / 3.6
    passages = emulate_campaign(scenario, trains, speeds, [1.0] * 5 + [0.7] * (n - 5),
                                SensorModel(500.0, 0.02), seed=3)
    data = [split_passages(p.pulses_s, p.time_s, p.acceleration_m_per_s2)[0]
            for p in passages]
    warm = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    warm.process(data[0])            # the compiled code loaded, not timed
    twin = Twin(scenario, TwinSettings(DEFAULT_DETECTORS))
    if not previous:                 # the design's nodes, as worker.warm_up computes them
        twin.compliance_grid.interpolated_peaks(twin.design_damping_ratio,
                                                twin.design_frequency_hz)
    times, between = [], []
    for passage in data:
        start = time.perf_counter()
        twin.process(passage)
        if previous:
            state = twin.health.state()
            if math.isfinite(state.total_damping_ratio):
                predicted_compliance(scenario, state.total_damping_ratio,
                                     state.first_frequency_hz)
        else:
            twin.compliance()
        times.append(time.perf_counter() - start)
        if not previous:             # between passages, as the node's worker does
            start = time.perf_counter()
            while twin.prefetch_compliance():
                pass
            between.append(time.perf_counter() - start)
    ms = 1e3 * np.array(times)
    envelopes = n if previous else twin.compliance_grid.envelopes_run
    return {'mean': float(ms.mean()), 'median': float(np.median(ms)),
            'max': float(ms.max()), 'envelopes': envelopes,
            'direct': 0 if previous else twin.compliance_grid.direct_envelopes,
            'between': 1e3 * float(np.mean(between)) if between else math.nan}


def fractional_bias(seeds):
    print('\n4. fractional damper (Eq 6 in the time domain) as the truth, 500 Hz, 0.02 m/s^2, '
          '20 us jitter, 1 % dropouts: the free-decay fit against Eq 8 at the identified '
          'frequency\n')
    print(f'{"bridge":<15} {"n0 fit":>8} {"n0 lin":>8} {"xi fit %":>9} {"spread":>7} '
          f'{"sigma":>7} {"Eq 8 at n0 fit":>14} {"bias %":>7} {"bias/SE":>7} | '
          f'{"model %":>7} {"corr. %":>7} {"bias/SE":>7} {"cover":>5} {"raw":>4}')
    for bridge, (train, speed_kmh) in CASES.items():
        scenario = replace(paper_scenario(bridge), model='fractional')
        truth = scenario.solver_system()
        lin = scenario.modal_system()
        tail = 8.0 / (lin.total_damping_ratio * lin.first_circular_frequency_rad_per_s)
        rows = []
        for seed in range(seeds):
            data = emulate_passage(truth, hslm_a(train), speed_kmh / 3.6,
                                   SensorModel(500.0, 0.02, sample_jitter_s=2e-5,
                                               dropout_fraction=0.01),
                                   np.random.default_rng(seed), tail_s=tail)
            ident = identify_train(DEFAULT_DETECTORS, data.pulses_s, lin.bridge.span_m)
            fit = fit_free_decay(data.time_s, data.acceleration_m_per_s2,
                                 ident.last_exit_time_s, lin.first_frequency_hz,
                                 lin.total_damping_ratio)
            bias, why = model_form_bias(scenario, truth, ident, data.time_s,
                                        lin.first_frequency_hz, lin.total_damping_ratio)
            corrected = with_model_form_bias(fit, bias, 'correct', why)
            ref = eq8_total_damping_ratio(scenario, fit.first_frequency_hz)
            rows.append((fit.first_frequency_hz, fit.total_damping_ratio,
                         fit.total_damping_sigma, bias, corrected.total_damping_ratio,
                         abs(corrected.total_damping_ratio - ref)
                         <= corrected.total_damping_sigma,
                         abs(fit.total_damping_ratio - ref) <= fit.total_damping_sigma))
        r = np.array(rows, dtype=float)
        n0 = float(r[:, 0].mean())
        eq8 = replace(scenario, linearisation=replace(
            scenario.linearisation,
            excitation_frequency_rad_per_s=2.0 * math.pi * n0)).modal_system()
        xi, spread = float(r[:, 1].mean()), float(r[:, 1].std(ddof=1))
        bias = xi / eq8.total_damping_ratio - 1.0
        corr, corr_se = float(r[:, 4].mean()), float(r[:, 4].std(ddof=1)) / math.sqrt(seeds)
        print(f'{bridge:<15} {n0:>8.4f} {lin.first_frequency_hz:>8.4f} {100 * xi:>9.4f} '
              f'{100 * spread:>7.4f} {100 * r[:, 2].mean():>7.4f} '
              f'{100 * eq8.total_damping_ratio:>14.4f} {100 * bias:>+7.2f} '
              f'{(xi - eq8.total_damping_ratio) / (spread / math.sqrt(seeds)):>+7.1f} | '
              f'{100 * r[:, 3].mean():>+7.2f} {100 * (corr / eq8.total_damping_ratio - 1):>+7.2f} '
              f'{(corr - eq8.total_damping_ratio) / corr_se:>+7.1f} '
              f'{100 * r[:, 5].mean():>4.0f}% {100 * r[:, 6].mean():>3.0f}%')
    print("   n0 lin: the linearised model's sqrt(K/M) (damper storage left out, as the paper's "
          'tables); bias relative to Eq 8')
    print('   model: the bias the twin measures on its own model (noise-free, same window and '
          "stamps); corr.: the corrected estimate's bias;\n   cover: seeds whose corrected "
          "1-sigma interval holds Eq 8 at their own n0 (68 % expected), raw: the fit's own")


JOINT_CELLS = ((0.02, 500.0), (0.05, 200.0), (0.05, 500.0))


def joint_table(seeds):
    print('\n5. joint fit of the whole passage vs the free decay (same passages, 20 us jitter, '
          '1 % dropouts, 20 % of the area lost), relative to the truth, %\n')
    print(f'{"bridge":<15} {"truth/model":>11} {"noise":>5} {"Hz":>5} | {"free n0":>7} '
          f'{"xi":>6} | {"joint n0 bias":>13} {"spread":>7} {"sigma":>7} {"<0.05":>5} | '
          f'{"xi bias":>7} {"spread":>7} {"sigma":>7} {"<2":>4} | {"fails":>5} {"s/fit":>5}')
    rows = [(bridge, 1, 1, noise, rate) for bridge in CASES for noise, rate in JOINT_CELLS]
    rows += [('paper_bridge_2', 3, 1, 0.02, 500.0), ('paper_bridge_2', 3, 3, 0.02, 500.0)]
    for bridge, truth_modes, model_modes, noise, rate in rows:
        train, speed_kmh = CASES[bridge]
        base = paper_scenario(bridge)
        model = replace(base, n_modes=model_modes).modal_system()
        truth = changed_scenario(replace(base, n_modes=truth_modes), 0.8).modal_system()
        free, joint, fails, spent = [], [], 0, 0.0
        for seed in range(seeds):
            data = emulate_passage(
                truth, hslm_a(train), speed_kmh / 3.6,
                SensorModel(rate, noise, sample_jitter_s=2e-5, dropout_fraction=0.01),
                np.random.default_rng(seed))
            ident = identify_train(DEFAULT_DETECTORS, data.pulses_s, truth.bridge.span_m)
            fit = fit_free_decay(data.time_s, data.acceleration_m_per_s2,
                                 ident.last_exit_time_s, model.first_frequency_hz,
                                 model.total_damping_ratio)
            started = time.perf_counter()
            both = fit_passage_joint(model, ident, data.time_s, data.acceleration_m_per_s2,
                                     model.first_frequency_hz, model.total_damping_ratio,
                                     start=fit)
            spent += time.perf_counter() - started
            if fit.status != IDENTIFIED or both.status != IDENTIFIED:
                fails += 1
                continue
            free.append((fit.first_frequency_hz, fit.total_damping_ratio))
            joint.append((both.first_frequency_hz, both.first_frequency_sigma_hz,
                          both.total_damping_ratio, both.total_damping_sigma))
        f, j = np.array(free), np.array(joint)
        f0, x0 = truth.first_frequency_hz, truth.total_damping_ratio
        sf, sx = j[:, 0].std(ddof=1) / f0, j[:, 2].std(ddof=1) / x0
        bf, bx = j[:, 0].mean() / f0 - 1.0, j[:, 2].mean() / x0 - 1.0
        ok_f = 'yes' if math.hypot(bf, sf) < 5e-4 else 'no'
        ok_x = 'yes' if math.hypot(bx, sx) < 0.02 else 'no'
        print(f'{bridge:<15} {f"{truth_modes}/{model_modes} modes":>11} {noise:>5.2f} '
              f'{rate:>5.0f} | {100 * f[:, 0].std(ddof=1) / f0:>7.4f} '
              f'{100 * f[:, 1].std(ddof=1) / x0:>6.2f} | '
              f'{100 * bf:>+13.4f} {100 * sf:>7.4f} '
              f'{100 * j[:, 1].mean() / f0:>7.4f} {ok_f:>5} | '
              f'{100 * bx:>+7.2f} {100 * sx:>7.2f} '
              f'{100 * j[:, 3].mean() / x0:>7.2f} {ok_x:>4} | '
              f'{fails:>5} {spent / seeds:>5.2f}')
    print(f"   free: the free decay's spread (n0, xi) on the same passages; {seeds} seeds; the "
          "truth's xi_T is its first mode's (Eq 10);\n   <0.05, <2: the joint fit's "
          'sqrt(bias^2 + spread^2) against the targets; s/fit: seconds per joint fit')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seeds', type=int, default=30, help='seeds per cell of table 1')
    parser.add_argument('--campaigns', type=int, default=6, help='seeds of table 2')
    parser.add_argument('--fractional-seeds', type=int, default=30, help='seeds of table 4')
    parser.add_argument('--joint-seeds', type=int, default=20, help='seeds of table 5')
    parser.add_argument('--repeats', type=int, default=7, help='repeats of table 3')
    parser.add_argument('--only', type=int, choices=(1, 2, 3, 4, 5), default=None,
                        help='run one table only')
    args = parser.parse_args()
    tables = {1: lambda: spread_table(args.seeds), 2: lambda: detection(args.campaigns),
              3: lambda: cost(args.repeats), 4: lambda: fractional_bias(args.fractional_seeds),
              5: lambda: joint_table(args.joint_seeds)}
    for number, table in tables.items():
        if args.only in (None, number):
            table()


if __name__ == '__main__':
    main()
