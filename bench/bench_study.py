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
Benchmark: cases per second of a 1,000-configuration fleet study on 1 and 2 local Dask workers.

The study is generated here: 50 bridges (spans 8 to 40 m, first frequencies inside the EN
1991-2 Figure 6.10 range, masses and damping of concrete decks) x 2 damper counts x 5 shear
areas x 2 temperatures = 1,000 cases (no bare deck), each a first-mode envelope over the ten
HSLM-A trains at 100..420 km/h in 1 km/h steps, maxima refined to 0.1 km/h (the default of a
study). It runs through ``run_study`` as ``ved-bridge study`` runs it (Parquet dataset written
as cases finish), on a LocalCluster started and warmed before the clock starts. Prints the
rate on 1 and 2 workers with the load average and a worker's peak memory, the scaling ratio
(target >= 1.7), the time inside the cases and the overhead per case, the CPU time of the
workers and of this process (the client, the LocalCluster's scheduler and the Parquet writer)
per case, and the estimate for 100,000 configurations on N workers with its assumptions.

    nice -n 19 .venv/bin/python bench/bench_study.py [--cases 1000] [--step-kmh 1] [--rounds 1]

``--rounds N``: N runs of each, taking turns (1 then 2 workers, then 2 then 1, ...), each
round's ratio and their range: the noise of a shared machine (here: 2 cores shared with
the host) then falls on both alike.
"""

import argparse
import math
import os
import tempfile
import time

import pyarrow.dataset as ds

from ved_bridge_sim.study.inventory import study_from_mapping
from ved_bridge_sim.study.runner import case_batches, CASES_PER_TASK, local_cluster, run_study

# Dask's own figure for the scheduler: about 1 ms of overhead per task
# (docs.dask.org, "Best practices": avoid very many tiny tasks).
SCHEDULER_S_PER_TASK = 1.0e-3


def fleet(n_bridges, step_kmh):
    """Return a study of n_bridges generated decks x 20 damper/temperature configurations."""
    bridges = []
    for k in range(n_bridges):
        span = 8.0 + 32.0 * k / max(n_bridges - 1, 1)
        lower = 80.0 / span if span <= 20.0 else 23.58 * span ** -0.592      # Fig 6.10
        upper = 94.76 * span ** -0.748
        frequency = lower + (0.25 + 0.5 * ((k * 7) % 10) / 10.0) * (upper - lower)
        bridges.append({'bridge_id': f'deck_{k:03d}', 'span_m': round(span, 3),
                        'mass_per_length_kg_per_m': 8000.0 + 600.0 * span,
                        'first_frequency_hz': round(frequency, 4),
                        'damping_ratio': 0.01 + 0.01 * (k % 3) / 2.0,
                        'track_form': 'ballasted', 'eccentricity_m': 0.3 + 0.04 * span})
    return study_from_mapping({
        'description': f'bench: {n_bridges} bridges x 20',
        'bridges': bridges,
        'material': {'storage_modulus_pa': 2.152e6, 'loss_factor': 1.14,
                     'fractional_order': 0.6, 'shear_thickness_m': 0.025},
        'temperature': {'temperatures_c': [0.0, 40.0],
                        'eq3': {'a0_pa': 0.5e6, 'mu': 3.304, 'beta_m3_per_j': 3.0303e-8,
                                'nu_j_per_m3_k': 1.65e6, 'reference_temperature_c': 20.0}},
        'dampers': {'n_dampers': [4, 8], 'shear_area_m2': [0.04, 0.06, 0.09, 0.12, 0.16],
                    'layouts': [{'name': 'best', 'position_m': 2.5,
                                 'inclination_rad': 'best'}]},
        'analysis': {'step_kmh': step_kmh, 'refine_step_kmh': 0.1, 'include_bare': False},
    })


def _peak_rss_mb():
    """Return this process's peak resident memory [MB] (Linux: ru_maxrss in KiB)."""
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _cpu_s():
    """Return this process's CPU time, all threads [s]."""
    return time.process_time()


def measure(study, workers):
    """
    Run the study on a warmed LocalCluster of ``workers``; return what it took.

    (elapsed s, cases, time inside the cases s, largest worker peak RSS MB, CPU of this
    process s (the client, the scheduler, the Parquet writer), CPU of the workers s).
    """
    from dask.distributed import Client

    with local_cluster(workers, dashboard_address=':0', silence_logs=40) as cluster, \
            Client(cluster) as client, tempfile.TemporaryDirectory() as out:
        client.run(lambda: __import__('ved_bridge_sim.study.cases'))     # imports, not timed
        workers_before = client.run(_cpu_s)
        start, client_before = time.perf_counter(), _cpu_s()
        result = run_study(study, out, scheduler=cluster.scheduler_address, progress=False,
                           log=lambda line: None)
        elapsed, client_cpu = time.perf_counter() - start, _cpu_s() - client_before
        workers_cpu = sum(client.run(_cpu_s).values()) - sum(workers_before.values())
        memory_mb = max(client.run(_peak_rss_mb).values())
        table = ds.dataset(out, format='parquet', partitioning='hive').to_table(
            columns=['key', 'compute_s'])
        assert result.complete and table.num_rows == len(set(table.column('key').to_pylist()))
        return (elapsed, table.num_rows, sum(table.column('compute_s').to_pylist()),
                memory_mb, client_cpu, workers_cpu)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cases', type=int, default=1000, help='configurations (x 20)')
    parser.add_argument('--step-kmh', type=float, default=1.0, help='speed step [km/h]')
    parser.add_argument('--rounds', type=int, default=1,
                        help='1- and 2-worker runs taking turns (the order alternates)')
    args = parser.parse_args()
    study = fleet(max(1, args.cases // 20), args.step_kmh)
    runs = {1: [], 2: []}
    print(f'{os.cpu_count()} cores; load average before: '
          f'{" ".join(f"{v:.2f}" for v in os.getloadavg())} (other processes share the cores)')
    for round_ in range(args.rounds):
        for workers in ((1, 2) if round_ % 2 == 0 else (2, 1)):
            elapsed, cases, inside, memory_mb, client_cpu, workers_cpu = measure(study,
                                                                                 workers)
            overhead = (workers * elapsed - inside) / cases
            runs[workers].append((cases / elapsed, inside / cases, overhead))
            print(f'{workers} worker(s): {cases} cases in {elapsed:.1f} s = '
                  f'{cases / elapsed:.2f} cases/s; inside the cases {1e3 * inside / cases:.1f} '
                  f'ms/case, overhead (scheduling, transfer, Parquet) {1e3 * overhead:.1f} '
                  f'ms/case; load average {os.getloadavg()[0]:.2f}; peak memory of a worker '
                  f'{memory_mb:.0f} MB')
            print(f'  CPU: the workers {1e3 * workers_cpu / cases:.1f} ms/case; this process '
                  f'(client, scheduler, writer) {1e3 * client_cpu / cases:.1f} ms/case, '
                  f'{100 * client_cpu / elapsed:.0f} % of a core; the cores busy '
                  f'{(workers_cpu + client_cpu) / elapsed:.2f} of {os.cpu_count()} with ours')
        if args.rounds > 1:
            print(f'  round {round_ + 1}: 1 -> 2 workers '
                  f'{runs[2][-1][0] / runs[1][-1][0]:.2f}x')
    # the median run of each (the rates of the rounds next to one another)
    rates = {n: sorted(r[0] for r in runs[n])[len(runs[n]) // 2] for n in runs}
    per_case = {n: sorted(runs[n])[len(runs[n]) // 2][1:] for n in runs}
    if args.rounds > 1:
        ratios = sorted(b[0] / a[0] for a, b in zip(runs[1], runs[2]))
        print(f"the rounds' ratios {ratios[0]:.2f}-{ratios[-1]:.2f}x; below: the median "
              f'rate of each')
    ratio = rates[2] / rates[1]
    print(f'scaling 1 -> 2 workers: {ratio:.2f}x (target >= 1.7x)')
    measured = ratio / 2.0
    # on cores of their own the workers lose only the overhead: inside / (inside + overhead)
    bound = per_case[1][0] / (per_case[1][0] + per_case[2][1])
    print(f'parallel efficiency: measured {measured:.2f}; from the overhead alone (free cores) '
          f'{bound:.2f}')
    print('estimate for 100,000 configurations (assumptions below), with the measured / the '
          'overhead-only efficiency:')
    for n in (1, 2, 8, 32, 128, 512):
        text = []
        # the cases of a task as the runner batches them (runner.case_batches)
        batch = len(case_batches(range(100_000), n)[0])
        for efficiency in (measured, bound):
            rate = min(n * rates[1] * (efficiency if n > 1 else 1.0),
                       batch / SCHEDULER_S_PER_TASK)
            text.append(f'{100_000 / rate / 3600.0:7.2f} h ({rate:7.1f} cases/s)')
        print(f'  {n:4d} workers: {text[0]}  /  {text[1]}')
    print('assumptions: one worker process per core, one thread each, cores as fast as this '
          'one; the measured 2-worker efficiency holds at N workers (cases are independent, '
          'the same size, and far longer than the scheduling); the scheduler caps the rate at '
          f'about {1 / SCHEDULER_S_PER_TASK:.0f} tasks/s (Dask: ~1 ms per task), each task '
          f'up to {CASES_PER_TASK} cases (runner.case_batches); the one '
          'writer keeps up (rows are written every 2 s in one file per bridge); cluster start '
          'and worker imports not counted; memory: each worker needs its peak above (the '
          'library, numba and one case; it does not grow with the number of cases).')
    if not math.isfinite(ratio):
        raise SystemExit(1)


if __name__ == '__main__':
    main()
