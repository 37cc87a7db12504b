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
Benchmark: what a study case's mode-convergence check costs beside the case itself.

One process, one thread, no Dask: cases of bench_study's generated fleet (and a TMD and a
fluid-damper design on the same decks) are run with ``run_case`` (which holds the check: the
worst passage solved again with max(2 N, N + 2) modes), and the check alone is timed on the
same case right after, interleaved, so that both see the same load. Prints the median time of
a case, of its check, and the ratio check / (case - check): how much slower a case is than
one without the check (the brief's budget: 10 %).

    nice -n 19 .venv/bin/python bench/bench_study_convergence.py [--cases 40] [--repeats 3]
"""

import argparse
import os
import statistics
import time

from bench_study import fleet

from ved_bridge_sim.physics import kernels
from ved_bridge_sim.physics.convergence import more_modes_count
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.units import KMH_PER_M_PER_S
from ved_bridge_sim.study.cases import CaseSpec, run_case, study_cases
from ved_bridge_sim.study.inventory import DamperDesign, Layout


def check_only(case, row):
    """Time the check alone: the worst passage with more modes [s]."""
    from ved_bridge_sim.physics.trains import get_train

    start = time.perf_counter()
    with kernels.on_calling_thread():
        system = case.system(more_modes_count(case.analysis.n_modes))
        passage_peaks(system, get_train(row['critical_train']),
                      row['critical_speed_kmh'] / KMH_PER_M_PER_S)
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cases', type=int, default=40, help='VED cases (plus 2 per deck)')
    parser.add_argument('--repeats', type=int, default=3, help='runs of each case')
    args = parser.parse_args()
    study = fleet(50, 1.0)
    cases, _ = study_cases(study)
    cases = cases[:args.cases]
    layout = Layout('best', 2.5, None)
    for deck in {c.bridge.bridge_id: c.bridge for c in cases}.values():
        for design in (DamperDesign(1, 0.0, None, 'tmd', 0.02, 0.5),
                       DamperDesign(4, 0.0, layout, 'fluid',
                                    fluid_damping_coefficient_n_s_per_m=2.0e6)):
            cases.append(CaseSpec(deck, design, None, study.material, study.shear_thickness_m,
                                  study.eq3, study.analysis))
    run_case(cases[0])                                           # compile, not timed
    load = os.getloadavg()
    totals, checks = {}, {}
    for _ in range(args.repeats):
        for k, case in enumerate(cases):
            row = run_case(case)
            totals.setdefault(k, []).append(row['compute_s'])
            checks.setdefault(k, []).append(check_only(case, row))
    by_family = {}
    for k, case in enumerate(cases):
        family = case.design.damper_family
        by_family.setdefault(family, []).append((min(totals[k]), min(checks[k])))
    print(f'{len(cases)} cases x {args.repeats} runs (the fastest of each kept); load average '
          f'before {load[0]:.2f}, after {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores')
    for family, pairs in by_family.items():
        case_s = statistics.median(p[0] for p in pairs)
        check_s = statistics.median(p[1] for p in pairs)
        print(f'{family:6s} {len(pairs):3d} cases: a case {1e3 * case_s:7.1f} ms, its check '
              f'{1e3 * check_s:6.2f} ms, ratio check / (case - check) '
              f'{100 * check_s / (case_s - check_s):5.2f} %')


if __name__ == '__main__':
    main()
