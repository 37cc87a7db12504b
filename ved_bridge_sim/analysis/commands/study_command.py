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
``ved-bridge study``: a fleet study (bridges x damper designs x temperatures) on Dask.

``ved-bridge study STUDY.yaml`` runs every case not yet in the dataset (``--out``) on a local
Dask cluster of this machine's cores, or on the cluster at ``--scheduler``; ``--resume``
continues an interrupted study; a study whose cases are all there is not run again.
``ved-bridge study --report`` summarises the dataset (``--out``) into ``--out``/report.
The study format is in docs/STUDY.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import note

from ...config_files import resolve_config_file
from ...physics.plausibility import arg_type, Bound

WORKERS = Bound('workers', 1, 1024, 'workers', integer=True)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``study``."""
    parser.add_argument('study', nargs='?', default=None,
                        help='study YAML file (a path, or a name in config/); not needed with '
                             '--report')
    parser.add_argument('--out', default='results/study',
                        help='the Parquet dataset directory (default results/study)')
    parser.add_argument('--scheduler', default=None, metavar='ADDRESS',
                        help='address of an existing Dask scheduler (tcp://host:8786); default '
                             "a local cluster on this machine's cores")
    parser.add_argument('--workers', type=arg_type(WORKERS, '--workers'), default=None,
                        help='worker processes of the local cluster (default: the cores)')
    parser.add_argument('--resume', action='store_true',
                        help='continue a study this dataset holds part of')
    parser.add_argument('--report', action='store_true',
                        help='summarise the dataset at --out (CSV, Markdown, PNG in --out/report)')
    parser.add_argument('--no-plots', action='store_true', help='--report without the PNG files')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


def run(args: argparse.Namespace) -> int:
    """Run the study, or report on its dataset; 1 when some case failed or rows were bad."""
    from ...study.study_report import summarise, write_report

    out = Path(args.out)
    if args.report:
        summary = summarise(out)
        for line in summary.lines():
            print(line)
        directory = out / 'report'
        paths = write_report(summary, directory, plots=not args.no_plots)
        for path in paths:
            note(f'wrote {path}')
        return 0
    if args.study is None:
        raise ValueError('give a study file (ved-bridge study STUDY.yaml), or --report')
    if args.scheduler is not None and args.workers is not None:
        raise ValueError('--workers sets the local cluster; with --scheduler the cluster has '
                         'its own workers')
    from ...study.inventory import load_study
    from ...study.runner import run_study

    study = load_study(resolve_config_file(args.study, 'study file'))
    result = run_study(study, out, scheduler=args.scheduler, n_workers=args.workers,
                       resume=args.resume, progress=not args.quiet, log=note)
    rate = result.n_computed / result.elapsed_s if result.elapsed_s > 0 else 0.0
    note(f'{result.n_computed} cases computed in {result.elapsed_s:.1f} s ({rate:.2f} cases/s), '
         f'{result.n_already_done} already in {out}, {result.n_rejected} rows rejected, '
         f'{len(result.failures)} failed')
    if result.complete:
        for line in summarise(out).lines():
            print(line)
    else:
        note(f'incomplete: {result.n_cases - result.n_already_done - result.n_computed} cases '
             f'missing; run again with --resume')
    return 0 if result.complete and not result.n_rejected else 1
