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
Benchmark: the full HSLM-A envelope (10 trains x 321 speeds, exact peaks), numpy vs numba.

Times, in one run and with the same inputs, the numpy reference path (``backend='numpy'``: the
array implementation, lobe method for these first-mode batches) against the compiled path
(``backend='numba'``, physics/kernels.py, parallel over cases on the threads numba has),
checks that both give the same peaks and prints best and worst of the repeats, the ratio of
the best times and the largest relative difference of the peaks. Then one passage, the
Eurocode multi-mode envelope against the single-mode one, the fractional envelope against the
linearised one, each on both paths, one sample of the live engine, the cases the compiled
proof handed to the numpy reference (kernels.fallbacks), the load average, and the cold / warm
time of a fresh process (import and one passage) with an empty numba cache and with the cache
it left.

The sweep a user runs (``sweep.envelope``, bridge 1 with VEDs, maxima refined at 0.1 km/h) is
timed as it runs: each backend in a fresh process of its own (``VED_BRIDGE_BACKEND``, the
numba cache warm), best-worst of the repeats, the load average before and after. The compiled
process also times the reference for speed (bench/reference_envelope.py, an independent
compiled exact envelope; its peaks checked equal to the package's to 1e-12 on the 3,210
cases) and prints the package's time over the reference's for the core batch (on the calling
thread and as the package chooses) and for the whole sweep, and where the sweep's time goes
(cProfile over the repeats: the core batch, the refinement, the kernels, the rest), beside the
refinement's batch of 21 cases on numba's threads (the package before, PARALLEL_MIN_CASES 16)
and on the calling thread.

    .venv/bin/python bench/bench_envelope.py [--repeat 5] [--threads N] [--no-cold] [--sweep]

``--sweep`` prints only the sweep (about 30 s).
"""

import argparse
import cProfile
import json
import os
import pstats
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

from ved_bridge_sim.physics import fractional, kernels, scenario, solver, sweep, trains
from ved_bridge_sim.physics.streaming import StreamingResponse
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S

BACKENDS = ('numpy', 'numba')
FRESH_PROCESS = """
import time
start = time.perf_counter()
from ved_bridge_sim.physics import scenario, solver
from ved_bridge_sim.physics.trains import hslm_a
system = scenario.paper_scenario('paper_bridge_1', True).modal_system()
solver.passage_peaks(system, hslm_a('A8'), 286.5 / 3.6)
print(time.perf_counter() - start)
"""


def timed(repeat, function):
    """Best and worst wall time of ``repeat`` calls [s], and the last result."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return min(times), max(times), result


def together(repeat, functions):
    """
    Time each warmed-up ``functions[key]()``: {key: (best [s], worst [s], result)}.

    The calls are interleaved (one of each per repeat): a load that comes and goes on the
    shared machine weighs on every function alike, and on the ratios less.
    """
    times = {key: [] for key in functions}
    results = {key: function() for key, function in functions.items()}
    for _ in range(repeat):
        for key, function in functions.items():
            start = time.perf_counter()
            results[key] = function()
            times[key].append(time.perf_counter() - start)
    return {key: (min(times[key]), max(times[key]), results[key]) for key in functions}


def both(repeat, function):
    """{backend: (best [s], worst [s], result)} of ``function(backend)``, interleaved."""
    return together(repeat, {backend: (lambda b=backend: function(b)) for backend in BACKENDS})


def rel_diff(a, b):
    """Largest relative difference of the peak fields of two Peaks / PassagePeaks."""
    worst = 0.0
    for name in ('peak_acceleration_m_per_s2', 'peak_displacement_m'):
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        worst = max(worst, float(np.max(np.abs(x - y) / np.abs(y))))
    return worst


def span(entry):
    return f'{entry[0] * 1e3:7.1f}-{entry[1] * 1e3:<7.1f}'


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--repeat', type=int, default=5, help='timed repetitions')
    parser.add_argument('--threads', type=int, default=None,
                        help='numba threads (default all); 1 is the least sensitive to the load '
                        'of a shared machine')
    parser.add_argument('--no-cold', action='store_true',
                        help='skip the cold / warm fresh-process timing (compiles ~20-30 s)')
    parser.add_argument('--sweep', action='store_true',
                        help='only the sweep as a user runs it, each backend in its process')
    parser.add_argument('--sweep-child', choices=BACKENDS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.threads:
        numba.set_num_threads(args.threads)
    if args.sweep_child:
        print(json.dumps(_sweep_child(args.sweep_child, args.repeat)))
        return
    if args.sweep:
        sweep_in_fresh_processes(args.repeat, args.threads)
        return

    all_trains = trains.hslm_a_trains()
    speeds = sweep.default_speeds_kmh() / KMH_PER_M_PER_S
    n_cases = len(all_trains) * speeds.size
    print(f'envelope: {len(all_trains)} HSLM-A trains x {speeds.size} speeds = {n_cases} cases, '
          f'exact peaks of acceleration and displacement; numba threads: '
          f'{numba.get_num_threads()}, {args.repeat} repeats (best-worst); load average '
          f'{os.getloadavg()[0]:.1f}\n')
    header = (f'{"case":<26} {"numpy [ms]":>15} {"numba [ms]":>15} {"speed-up":>8} '
              f'{"max rel diff":>12}')
    print(header)
    print('-' * len(header))
    for name in ('paper_bridge_1', 'paper_bridge_2'):
        for with_dampers in (False, True):
            system = scenario.paper_scenario(name, with_dampers).modal_system()
            runs = both(args.repeat,
                        lambda backend: solver.batch_peaks(system, all_trains, speeds, backend))
            label = f'{name} {"with VEDs" if with_dampers else "bare"}'
            print(f'{label:<26} {span(runs["numpy"])} {span(runs["numba"])} '
                  f'{runs["numpy"][0] / runs["numba"][0]:8.1f} '
                  f'{rel_diff(runs["numba"][2], runs["numpy"][2]):12.1e}')

    print()
    system = scenario.paper_scenario('paper_bridge_1', True).modal_system()
    a8 = trains.hslm_a('A8')
    one = {}                # one backend after the other (an absolute target, no ratio)
    for backend in BACKENDS:
        one.update(together(args.repeat * 20, {backend: lambda b=backend: solver.passage_peaks(
            system, a8, 286.5 / KMH_PER_M_PER_S, b)}))
    print(f'one passage (bridge 1 with VEDs, A8, 286.5 km/h), exact peaks: numpy '
          f'{one["numpy"][0] * 1e3:.2f} ms, numba {one["numba"][0] * 1e3:.3f} ms '
          f'(target <= 0.2 ms), max rel diff {rel_diff(one["numba"][2], one["numpy"][2]):.1e}')

    for name in ('paper_bridge_1', 'paper_bridge_2'):
        base = scenario.paper_scenario(name, True)
        n_modes = base.bridge.eurocode_mode_count()
        multi = scenario.paper_scenario(name, True, n_modes=n_modes).modal_system()
        single_system = base.modal_system()
        runs = together(max(1, args.repeat // 2), {
            (b, n): (lambda b=b, s=s: solver.batch_peaks(s, all_trains, speeds, b))
            for b in BACKENDS for n, s in ((n_modes, multi), (1, single_system))})
        ratios = ', '.join(
            f'{b} {runs[b, n_modes][0] * 1e3:.0f} ms = '
            f'{runs[b, n_modes][0] / runs[b, 1][0]:.1f}x' for b in BACKENDS)
        print(f'multi-mode envelope {name} with VEDs ({n_modes} modes, cut-off '
              f'{base.bridge.eurocode_cutoff_frequency_hz():.1f} Hz) vs 1 mode: {ratios} '
              f'(target <= 4x, each ratio against the 1-mode envelope timed with it), max rel '
              f'diff {rel_diff(runs["numba", n_modes][2], runs["numpy", n_modes][2]):.1e}')

    case = scenario.paper_scenario('paper_bridge_1', convention='consistent')
    linear = case.modal_system()
    frac = fractional.fractional_system(case)
    frac.eigen()
    runs = together(max(1, args.repeat // 2), {
        **{('linear', b): (lambda b=b: solver.batch_peaks(linear, all_trains, speeds, b))
           for b in BACKENDS},
        **{('fractional', b): (lambda b=b: fractional.fractional_batch_peaks(
            frac, all_trains, speeds, backend=b)) for b in BACKENDS}})
    lin = {b: runs['linear', b] for b in BACKENDS}
    fr = {b: runs['fractional', b] for b in BACKENDS}
    ratios = ', '.join(f'{b} {fr[b][0] * 1e3:.0f} ms = {fr[b][0] / lin[b][0]:.1f}x'
                       for b in BACKENDS)
    print(f'fractional envelope bridge 1 ({frac.kernel.rates_per_s.size} diffusive terms) vs '
          f'linearised: {ratios} (target <= 3x), max rel diff '
          f'{rel_diff(fr["numba"][2], fr["numpy"][2]):.1e}')

    live = {}
    for backend in BACKENDS:
        for _ in range(2):                            # the first run loads the kernels
            engine = StreamingResponse(system, backend=backend)
            for offset, load in zip(a8.axle_offsets_m, a8.axle_loads_n):
                engine.add_axle(offset * KMH_PER_M_PER_S / 286.5, load, 286.5 / KMH_PER_M_PER_S)
            samples = np.arange(0.0, 3.0, 1e-3)
            start = time.perf_counter()
            for t in samples:
                engine.evaluate(t)
            live[backend] = (time.perf_counter() - start) / samples.size
    print(f'live engine, one sample (bridge 1 with VEDs, A8 on the deck, 1 kHz): numpy '
          f'{live["numpy"] * 1e6:.1f} us, numba {live["numba"] * 1e6:.1f} us')
    print()
    sweep_in_fresh_processes(args.repeat, args.threads)
    print()
    print(f'cases the compiled proof left open, recomputed by the numpy reference: '
          f'{kernels.fallbacks()}; load average {os.getloadavg()[0]:.1f}')

    if not args.no_cold:
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            times = []
            for _ in range(3):
                done = subprocess.run([sys.executable, '-c', FRESH_PROCESS], env=env,
                                      capture_output=True, text=True, check=True)
                times.append(float(done.stdout.split()[-1]))
        print(f'fresh process, import + one passage: cold (empty numba cache, compiles) '
              f'{times[0]:.1f} s, warm (cache reused) {times[1]:.2f} s, {times[2]:.2f} s')


SWEEP_SCENARIO = ('paper_bridge_1', True)
# where the sweep's time goes: (label, functions, the caller they count under or None)
SWEEP_PARTS = (
    ('core batch (batch_peaks, 10 x 321)', ('batch_peaks',), 'envelope'),
    ('refinement (case_peaks, one batch)', ('case_peaks',), 'envelope'),
    ('kernels: recursion + search', ('batch_kernel', 'batch_kernel_serial',
                                     'pairs_kernel_serial'), None),
    ('kernels: decay factors', ('decay_factors', 'decay_factors_serial'), None),
    ('numpy: extrema (segment_extrema)', ('segment_extrema',), None),
    ('numpy: event states (_event_states)', ('_event_states',), None),
    ('modal set-up (unit_response)', ('unit_response',), None),
    ('events (event_sequence)', ('event_sequence',), None),
)


def _cumulative(stats, names, caller):
    """Return the cumulative time [s] in pstats ``stats`` of ``names`` (called by ``caller``)."""
    total = 0.0
    for (_, _, function), row in stats.stats.items():
        if function not in names:
            continue
        if caller is None:
            total += row[3]
        else:
            total += sum(ct for (_, _, name), (_, _, _, ct) in row[4].items() if name == caller)
    return total


def _sweep_child(backend, repeat):
    """Time the sweep in this process (VED_BRIDGE_BACKEND=backend); return a dict of figures."""
    load_before = os.getloadavg()[0]
    system = scenario.paper_scenario(*SWEEP_SCENARIO).modal_system()
    all_trains = trains.hslm_a_trains()
    speeds = sweep.default_speeds_kmh() / KMH_PER_M_PER_S
    figures = {'backend': kernels.resolve_backend(None)}
    runs = together(repeat, {'sweep': lambda: sweep.envelope(system),
                             'core': lambda: solver.batch_peaks(system, all_trains, speeds)})
    figures.update({key: runs[key][:2] for key in runs})
    profile = cProfile.Profile()
    profile.enable()
    for _ in range(repeat):
        sweep.envelope(system)
    profile.disable()
    stats = pstats.Stats(profile)
    figures['profile'] = [(label, _cumulative(stats, names, caller) / repeat)
                          for label, names, caller in SWEEP_PARTS]
    figures['profile_total'] = stats.total_tt / repeat
    if backend == 'numba':
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import reference_envelope as reference
        result = runs['sweep'][2]
        ref = reference.reference_peaks(system, all_trains, speeds)
        core = runs['core'][2]
        figures['reference_diff'] = max(
            float(np.max(np.abs(ref[:, :, c] - getattr(core, f)) / getattr(core, f)))
            for c, f in ((0, 'peak_acceleration_m_per_s2'), (3, 'peak_displacement_m')))
        figures['reference_open'] = int(ref[:, :, 6].sum())
        maxima = reference.reference_envelope(system, all_trains, sweep.default_speeds_kmh())
        figures['reference_sweep_diff'] = max(
            abs(maxima[m.train, m.quantity][1] - m.value) / m.value for m in result.maxima)
        with kernels.on_calling_thread():
            serial = together(repeat, {
                'core_serial': lambda: solver.batch_peaks(system, all_trains, speeds),
                'sweep_serial': lambda: sweep.envelope(system)})
        figures.update({key: serial[key][:2] for key in serial})
        refs = together(repeat, {
            'reference_core': lambda: reference.reference_peaks(system, all_trains, speeds),
            'reference_sweep': lambda: reference.reference_envelope(
                system, all_trains, sweep.default_speeds_kmh())})
        figures.update({key: refs[key][:2] for key in refs})
        fine = np.arange(279.0, 281.05, 0.1) / KMH_PER_M_PER_S
        threshold = kernels.PARALLEL_MIN_CASES
        kernels.PARALLEL_MIN_CASES = 16              # the package before: 21 cases threaded
        try:
            figures['refine_parallel'] = timed(repeat * 4, lambda: solver.batch_peaks(
                system, all_trains[:1], fine))[:2]
        finally:
            kernels.PARALLEL_MIN_CASES = threshold
        figures['refine_serial'] = timed(repeat * 4, lambda: solver.batch_peaks(
            system, all_trains[:1], fine))[:2]
    figures['load'] = (load_before, os.getloadavg()[0])
    return figures


def sweep_in_fresh_processes(repeat, threads=None):
    """Print the sweep as a user runs it, each backend in a fresh process of its own."""
    print(f'sweep.envelope {SWEEP_SCENARIO[0]} with VEDs (10 HSLM-A trains x 321 speeds, every '
          f'maximum refined at 0.1 km/h), each backend in a fresh process, {repeat} repeats '
          f'(best-worst):')
    figures = {}
    for backend in BACKENDS:
        env = dict(os.environ, VED_BRIDGE_BACKEND=backend)
        command = [sys.executable, os.path.abspath(__file__), '--sweep-child', backend,
                   '--repeat', str(repeat)] + (['--threads', str(threads)] if threads else [])
        done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
        figures[backend] = json.loads(done.stdout.strip().splitlines()[-1])
    numpy_, numba_ = figures['numpy'], figures['numba']
    for backend in BACKENDS:
        f = figures[backend]
        assert f['backend'] == backend, f
        print(f'  {backend:<6} sweep {span(f["sweep"])} ms, core batch {span(f["core"])} ms '
              f'(load average {f["load"][0]:.1f} -> {f["load"][1]:.1f})')
    print(f'  numba on the calling thread (kernels.on_calling_thread): sweep '
          f'{span(numba_["sweep_serial"])} ms, core batch {span(numba_["core_serial"])} ms')
    ratio = numpy_['sweep'][0] / numba_['sweep'][0]
    print(f'  speed-up of the sweep, numpy / numba: {ratio:.1f}x')
    print(f'  reference (bench/reference_envelope.py, peaks vs the package: core '
          f'{numba_["reference_diff"]:.1e}, sweep maxima {numba_["reference_sweep_diff"]:.1e}, '
          f'{numba_["reference_open"]} cases left open): core {span(numba_["reference_core"])} '
          f'ms, sweep {span(numba_["reference_sweep"])} ms')
    for label, key, ref in (('core batch, calling thread', 'core_serial', 'reference_core'),
                            ('core batch, as the package runs it', 'core', 'reference_core'),
                            ('sweep, calling thread', 'sweep_serial', 'reference_sweep'),
                            ('sweep, as the package runs it', 'sweep', 'reference_sweep')):
        print(f'  package / reference, {label:<36} {numba_[key][0] / numba_[ref][0]:.2f}x '
              f'(best), {numba_[key][1] / numba_[ref][1]:.2f}x (worst) (target <= 1.3x)')
    print(f"  the refinement's batch of 21 cases: numba's threads (the package before) "
          f'{span(numba_["refine_parallel"])} ms, the calling thread (now) '
          f'{span(numba_["refine_serial"])} ms')
    for backend in BACKENDS:
        f = figures[backend]
        parts = ', '.join(f'{label.strip()} {seconds * 1e3:.1f}' for label, seconds in
                          f['profile'])
        print(f"  where a sweep's time goes, {backend} (cProfile, ms of "
              f'{f["profile_total"] * 1e3:.1f}): {parts}')


if __name__ == '__main__':
    main()
