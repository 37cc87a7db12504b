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
Run a study's cases on Dask and write them, as they finish, to a Parquet dataset.

The dataset (``OUT/``) is partitioned by bridge (``OUT/bridge_id=<id>/part-*.parquet``, hive
style, read by :func:`pyarrow.dataset.dataset`). Only this process writes: the cases run on
the Dask workers (a ``LocalCluster`` of this machine's cores, or the cluster at ``scheduler``),
the rows come back through ``as_completed`` and are buffered per bridge and written every
``flush_interval_s`` seconds, to a hidden temporary name (``.part-*.tmp``, which a dataset
reader ignores) renamed into place, so a file either is complete or is not there. Each row
carries its case key; the keys already in the dataset are skipped (``--resume``, or a
repeated study: nothing to do), and a key is never written twice.

The cases go to Dask in batches (:func:`case_batches`: up to ``CASES_PER_TASK`` cases a
task, run in a row by :func:`run_cases`, each case's own error kept as its result): Dask's
messages and the client's work per task, 7-11 ms of CPU a case with one case a task here
(bench/bench_study.py), are spread over the batch, and the scheduler's rate of about 1,000
tasks a second caps a cluster's rate of cases that much higher.

A worker lost mid-study (killed, out of memory) is Dask's to handle: the scheduler runs its
tasks again on another worker; a result arrives once per future, and the writer refuses a key
it has written. The loss leaves a trace: the scheduler's ``remove-worker`` event (its topic
``all``: the worker, the tasks it was processing, the results lost with it) is followed with
``Client.subscribe_topic`` and read again from ``Client.get_events`` at the end (an event
before the subscription took effect is not missed); each loss that touched this study's cases
is logged (``worker ... lost mid-study ...: its 2 case(s) run again on another worker: ...``)
and kept in ``OUT/_workers_lost.json`` for the report. ``OUT/_study.json`` names the study the
dataset belongs to (the hash of its case keys) and the cases expected of each bridge;
``OUT/_rejected.json`` the rows set aside.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from datetime import datetime, timezone
import hashlib
import importlib.util
import json
import math
import os
from pathlib import Path
import sys
import threading
import time
from typing import Any, Callable, Iterable, Optional
import uuid

import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from .case_provenance import file_metadata, is_legacy_study_hash, legacy_dataset_message
from .cases import CaseSpec, RESULT_FIELDS, run_case, study_cases
from .inventory import MAX_CASES, RejectedRow, Study

from .. import __version__

MANIFEST = '_study.json'
_TASK_PREFIX = 'ved-case-'
# cases a task runs in a row, at most, and the tasks each worker gets at least before a batch
# grows past one case (a small study keeps one case a task, so its cases spread)
CASES_PER_TASK = 8
TASKS_PER_WORKER = 8
REJECTED = '_rejected.json'
WORKERS_LOST = '_workers_lost.json'
# how often the workers' names are read again (for the log line of one lost later) [s]
NOTE_WORKERS_S = 10.0
PARTITION = 'bridge_id'
_KINDS = {'str': pa.string(), 'float': pa.float64(), 'int': pa.int64(), 'bool': pa.bool_(),
          'list_str': pa.list_(pa.string()), 'list_float': pa.list_(pa.float64())}
SCHEMA = pa.schema([(name, _KINDS[kind]) for name, kind in RESULT_FIELDS])
PARTITIONING = ds.partitioning(pa.schema([(PARTITION, pa.string())]), flavor='hive')


@dataclass(frozen=True)
class LostWorker:
    """
    A worker that left the cluster while it held cases of this study.

    ``worker`` is its address (``name`` Dask's name of it, '' when unknown), ``lost_at_utc``
    the scheduler's time of the removal, ``expected`` True when it was retired on purpose
    (False: killed, crashed, out of memory); ``cases`` the labels (bridge / design /
    temperature) and ``keys`` the case keys of what it was processing or held unfetched,
    which the scheduler runs again on another worker.
    """

    worker: str
    name: str
    lost_at_utc: str
    expected: bool
    cases: tuple[str, ...]
    keys: tuple[str, ...]

    def line(self) -> str:
        """Return the log line."""
        how = 'retired' if self.expected else 'lost mid-study'
        name = f' ({self.name})' if self.name else ''
        return (f'worker {self.worker}{name} {how} at {self.lost_at_utc}: its '
                f'{len(self.cases)} case(s) run again on another worker: '
                + ', '.join(f'{c} (key {k[:12]})' for c, k in zip(self.cases, self.keys)))


class WorkerLossWatch:
    """
    The scheduler's worker removals that touched this study's tasks (see the module docstring).

    :meth:`start` notes the last event already logged and subscribes to the topic ``all``;
    :meth:`take` returns the removals seen since (each once), :meth:`finish` reads the
    scheduler's event log again and unsubscribes.
    """

    def __init__(self, client: Any, cases_by_task: dict[str, tuple[CaseSpec, ...]]) -> None:
        self._client = client
        self._cases = cases_by_task
        self._names: dict[str, str] = {}
        self._since = -math.inf
        self._events: list[tuple[float, dict]] = []
        self._lock = threading.Lock()
        self._seen: set = set()

    def start(self) -> None:
        """Subscribe; a removal logged before this call is not this study's."""
        self._since = max((t for t, _ in self._client.get_events('all')), default=-math.inf)
        self.note_workers()
        self._client.subscribe_topic('all', self._on_event)

    def note_workers(self) -> None:
        """Remember the workers' names (a lost worker is no longer in the scheduler's list)."""
        try:
            workers = self._client.scheduler_info().get('workers', {})
        except Exception:                       # a foreign scheduler: addresses only
            return
        self._names.update({address: str(info.get('name', ''))
                            for address, info in workers.items()})

    def _on_event(self, event: tuple[float, dict]) -> None:        # the client's loop thread
        with self._lock:
            self._events.append(event)

    def take(self) -> list[LostWorker]:
        """Take the removals of workers holding this study's tasks seen since the last call."""
        with self._lock:
            events, self._events = self._events, []
        return self._lost(events)

    def finish(self) -> list[LostWorker]:
        """
        Take the removals not yet taken and unsubscribe.

        The scheduler's event log is read once more.
        """
        try:
            logged = list(self._client.get_events('all'))
        except Exception:                       # the scheduler already gone: what was seen
            logged = []
        try:
            self._client.unsubscribe_topic('all')
        except Exception:
            pass
        return self.take() + self._lost(logged)

    def _lost(self, events: Iterable[tuple[float, dict]]) -> list[LostWorker]:
        lost = []
        for stamp, message in events:
            if (not isinstance(message, dict) or message.get('action') != 'remove-worker'
                    or stamp <= self._since):
                continue
            worker = str(message.get('worker', ''))
            identity = (worker, message.get('stimulus_id'), stamp)
            if identity in self._seen:
                continue
            self._seen.add(identity)
            tasks = sorted({str(k) for part in ('processing-tasks', 'lost-computed-tasks')
                            for k in message.get(part, ()) if str(k) in self._cases})
            if not tasks:
                continue                        # held none of this study's cases
            cases = [case for t in tasks for case in self._cases[t]]
            lost.append(LostWorker(
                worker, self._names.get(worker, ''),
                datetime.fromtimestamp(stamp, timezone.utc).isoformat(timespec='seconds'),
                bool(message.get('expected', False)), tuple(case_label(c) for c in cases),
                tuple(c.key for c in cases)))
        return lost


@dataclass(frozen=True)
class CaseError:
    """What a case raised on its worker (:func:`run_cases`): the exception's type and text."""

    type_name: str
    message: str


def case_batches(cases: list[CaseSpec], workers: int) -> list[tuple[CaseSpec, ...]]:
    """
    Split ``cases`` into the batches of one task each, in order.

    ``CASES_PER_TASK`` cases at most, fewer where ``workers`` would otherwise get fewer than
    ``TASKS_PER_WORKER`` tasks each (one case a task for a small study).
    """
    size = max(1, min(CASES_PER_TASK, len(cases) // (TASKS_PER_WORKER * max(workers, 1))))
    return [tuple(cases[at:at + size]) for at in range(0, len(cases), size)]


def run_cases(cases: tuple[CaseSpec, ...]) -> list[dict[str, Any] | CaseError]:
    """Run the cases of one task in a row: each its row, or the error it raised."""
    results: list[dict[str, Any] | CaseError] = []
    for case in cases:
        try:
            results.append(run_case(case))
        except Exception as error:              # a case's own failure: the batch goes on
            results.append(CaseError(type(error).__name__, str(error)))
    return results


def _task_key(batch: tuple[CaseSpec, ...]) -> str:
    """Return the Dask key of a batch's task (its first case's key and its size)."""
    return f'{_TASK_PREFIX}{batch[0].key}-{len(batch)}'


def case_label(case: CaseSpec) -> str:
    """Return bridge / design / temperature of a case, for people."""
    temperature = ('nominal' if case.temperature_c is None
                   else f'{case.temperature_c:g} degC')
    return f'{case.bridge.bridge_id} / {case.design.design_id} / {temperature}'


@dataclass(frozen=True)
class StudyRun:
    """
    What a run did.

    Cases of the study, already there, computed now, rejected, failed, and the workers lost
    while they held its cases.
    """

    n_cases: int
    n_already_done: int
    n_computed: int
    n_rejected: int
    failures: tuple[str, ...]
    elapsed_s: float
    dashboard_link: Optional[str]
    workers_lost: tuple[LostWorker, ...] = ()

    @property
    def complete(self) -> bool:
        """Every case of the study is in the dataset."""
        return self.n_already_done + self.n_computed == self.n_cases


class ResultWriter:
    """
    Buffers rows per bridge and writes them as atomic Parquet files; each key at most once.

    Parameters
    ----------
    out_dir : Path
        The dataset directory.
    written : iterable of str
        Keys already in the dataset.
    flush_interval_s : float
        Buffered rows are written at least this often [s] (and at :meth:`flush`).
    metadata : dict of str to str, optional
        The key-value metadata of every file (``provenance.file_metadata``).

    """

    def __init__(self, out_dir: Path, written: Iterable[str],
                 flush_interval_s: float = 2.0,
                 metadata: Optional[dict[str, str]] = None) -> None:
        self.out_dir = out_dir
        self.metadata = metadata
        self.written = set(written)
        self.flush_interval_s = flush_interval_s
        self.duplicates = 0
        self._buffer: dict[str, list[dict[str, Any]]] = {}
        self._last_flush = time.monotonic()

    def add(self, bridge_id: str, row: dict[str, Any]) -> bool:
        """Queue one row; False (and counted) if its key was written or queued before."""
        key = row['key']
        if key in self.written:
            self.duplicates += 1
            return False
        self.written.add(key)
        self._buffer.setdefault(bridge_id, []).append(row)
        if time.monotonic() - self._last_flush >= self.flush_interval_s:
            self.flush()
        return True

    def flush(self) -> None:
        """Write every buffered bridge to its own new file (temporary name, then rename)."""
        for bridge_id, rows in list(self._buffer.items()):
            if rows:
                write_part(self.out_dir, bridge_id, rows, self.metadata)
            del self._buffer[bridge_id]
        self._last_flush = time.monotonic()


def write_part(out_dir: Path, bridge_id: str, rows: list[dict[str, Any]],
               metadata: Optional[dict[str, str]] = None) -> Path:
    """One Parquet file of rows for one bridge (with ``metadata``), written atomically."""
    directory = out_dir / f'{PARTITION}={bridge_id}'
    directory.mkdir(parents=True, exist_ok=True)
    name = f'part-{time.time_ns():d}-{uuid.uuid4().hex[:8]}.parquet'
    temporary = directory / f'.{name}.tmp'
    table = pa.Table.from_pylist(rows, schema=SCHEMA.with_metadata(metadata or {}))
    with temporary.open('wb') as stream:
        pq.write_table(table, stream)
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(temporary, directory / name)
    return directory / name


def read_dataset(out_dir: Path, columns: Optional[list[str]] = None) -> pa.Table:
    """Read the dataset as one table (with ``bridge_id`` from the partition); empty if none."""
    if not any(out_dir.glob(f'{PARTITION}=*/part-*.parquet')):
        fields = [SCHEMA.field(c) for c in columns] if columns else list(SCHEMA)
        return pa.schema(fields + [pa.field(PARTITION, pa.string())]).empty_table()
    # the report's directory (OUT/report, study_report) is no part of the dataset: without
    # ignoring it a second --report failed on its summary.csv
    dataset = ds.dataset(out_dir, format='parquet', partitioning=PARTITIONING,
                         schema=SCHEMA.append(pa.field(PARTITION, pa.string())),
                         ignore_prefixes=['.', '_', 'report'])
    return dataset.to_table(columns=columns)


def study_hash(cases: list[CaseSpec]) -> str:
    """SHA-256 of the sorted case keys: the identity of a study's inputs."""
    return hashlib.sha256('\n'.join(sorted(c.key for c in cases)).encode()).hexdigest()


def prepare(study: Study) -> tuple[list[CaseSpec], list[RejectedRow]]:
    """
    Prepare the study's cases and every row set aside.

    Rows set aside: bad bridge rows, designs that do not fit.
    """
    cases, bad_designs = study_cases(study)
    rejected = list(study.rejected) + [RejectedRow(row, bridge, reason)
                                       for row, bridge, reason in bad_designs]
    if len(cases) > MAX_CASES:
        raise ValueError(f'{study.source}: {len(cases)} cases, at most {MAX_CASES}: fewer '
                         f'bridges or a smaller damper grid')
    return cases, rejected


# Dask's workers sample their own stacks every 10 ms for the dashboard's profile page
# (distributed.worker.profile): it made every case 14-16 % slower here (bench/bench_study.py
# --cases 400: 131 -> 113 ms a case on 1 worker, 139 -> 120 ms on 2). The local cluster runs
# without it; on a cluster of your own, set it on the workers (docs/STUDY.md).
LOCAL_CLUSTER_CONFIG = {'distributed.worker.profile.enabled': False}


def local_cluster(n_workers: int, **kwargs: Any) -> Any:
    """
    Start the LocalCluster of a study: ``n_workers`` processes of one thread each.

    With :data:`LOCAL_CLUSTER_CONFIG` (the workers take the config they are started with);
    ``kwargs`` go to ``LocalCluster`` (e.g. ``dashboard_address``).
    """
    import dask
    from dask.distributed import LocalCluster

    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                            **kwargs)


def run_study(study: Study, out_dir: str | Path, scheduler: Optional[str] = None,
              n_workers: Optional[int] = None, resume: bool = False, progress: bool = True,
              on_result: Optional[Callable[[int, Any], None]] = None,
              flush_interval_s: float = 2.0, log: Callable[[str], None] = print) -> StudyRun:
    """
    Run every case of ``study`` not yet in the dataset at ``out_dir``.

    Parameters
    ----------
    study : Study
        The study whose cases are run.
    out_dir : str or Path
        The Parquet dataset (created if absent).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``); default a
        ``LocalCluster`` of ``n_workers`` processes (default: the cores), one thread each.
    n_workers : int, optional
        Worker processes of the ``LocalCluster`` (default: the cores); unused with
        ``scheduler``.
    resume : bool
        Continue a dataset this study started; without it a partial dataset is an error.
    progress : bool
        Show a progress bar (tqdm) on stderr; in a log file, one update each 10 s.
    on_result : callable (n_done, client), optional
        Called after each finished case (tests use it to kill a worker).
    flush_interval_s : float
        Buffered rows are written at least this often [s].
    log : callable
        Where the lines (rejected rows, dashboard, summary) go.

    Raises
    ------
    ValueError
        The dataset belongs to another study, or is partial and ``resume`` is off.

    """
    started = time.monotonic()
    out = Path(out_dir)
    cases, rejected = prepare(study)
    for item in rejected:
        log(f'rejected {item.line()}')
    digest = study_hash(cases)
    manifest_path = out / MANIFEST
    if manifest_path.exists():
        manifest = json.loads(manifest_path.read_text())
        if is_legacy_study_hash(manifest.get('study_hash')):
            raise ValueError(legacy_dataset_message(out))
        if manifest.get('study_hash') != digest:
            raise ValueError(f'{out} holds the results of another study '
                             f'({manifest.get("description")!r}, {manifest.get("source")}, '
                             f'or this study under another package version): give another '
                             f'--out')
    for stale in out.glob(f'{PARTITION}=*/.part-*.tmp'):
        stale.unlink()            # a file a killed run left half-written: never a result
    done = set(read_dataset(out, ['key']).column('key').to_pylist()) if out.exists() else set()
    pending = [c for c in cases if c.key not in done]
    n_done = len(cases) - len(pending)
    if not pending:
        log(f'study {study.description!r}: all {len(cases)} cases are already in {out}: '
            f'nothing to run')
        return StudyRun(len(cases), n_done, 0, len(rejected), (), time.monotonic() - started,
                        None)
    if n_done and not resume:
        raise ValueError(f'{out} holds {n_done} of the {len(cases)} cases of this study: '
                         f'--resume to compute the other {len(pending)}, or give another --out')
    out.mkdir(parents=True, exist_ok=True)
    per_bridge: dict[str, int] = {}
    for case in cases:
        per_bridge[case.bridge.bridge_id] = per_bridge.get(case.bridge.bridge_id, 0) + 1
    _write_json(manifest_path, {
        'study_hash': digest, 'description': study.description, 'source': study.source,
        'n_cases': len(cases), 'cases_per_bridge': per_bridge,
        'bridges': [r.bridge_id for r in study.bridges],
        'designs': [d.design_id for d in study.designs],
        'temperatures_c': list(study.temperatures_c)})
    _write_json(out / REJECTED, [item.__dict__ for item in rejected])
    if n_done:
        log(f'resuming: {n_done} of {len(cases)} cases already in {out}')

    from dask.distributed import as_completed, Client

    cluster = None
    if scheduler is None:
        cluster = local_cluster(n_workers or os.cpu_count() or 1)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    link = _dashboard(client)
    if link and cluster is not None and importlib.util.find_spec('bokeh') is None:
        log('no Dask dashboard: the local cluster needs bokeh for it (not installed)')
        link = None
    elif link:
        log(f'Dask dashboard: {link}')
    bridge_of = {c.key: c.bridge.bridge_id for c in pending}
    writer = ResultWriter(out, done, flush_interval_s,
                          file_metadata(study.source, digest, study.description, __version__))
    failures: list[str] = []
    computed = 0
    bar = None
    workers = sum(client.nthreads().values()) or 1
    batches = {_task_key(batch): batch for batch in case_batches(pending, workers)}
    watch = WorkerLossWatch(client, batches)
    lost_path = out / WORKERS_LOST
    lost_before = json.loads(lost_path.read_text()) if lost_path.is_file() else []
    lost: list[LostWorker] = []

    def record(found: list[LostWorker]) -> None:
        for item in found:
            log(item.line())
        if found:
            lost.extend(found)
            _write_json(lost_path, lost_before + [asdict(item) for item in lost])

    try:
        watch.start()
        noted_s = time.monotonic()
        futures = client.map(run_cases, list(batches.values()), key=list(batches), pure=False)
        if progress:
            from tqdm import tqdm

            interactive = sys.stderr.isatty()    # in a log file: one update each 10 s
            bar = tqdm(total=len(cases), initial=n_done, unit='case', file=sys.stderr,
                       smoothing=0.1, dynamic_ncols=True, mininterval=0.1 if interactive
                       else 10.0)
        for future in as_completed(futures):
            batch = batches[str(future.key)]
            try:
                results = future.result()
            except Exception as error:          # the task itself (e.g. its workers lost)
                results = [CaseError(type(error).__name__, str(error))] * len(batch)
            future.release()
            for case, row in zip(batch, results):
                task = f'{_TASK_PREFIX}{case.key}'
                if isinstance(row, CaseError):  # a case's own failure: the rest runs
                    failures.append(f'{task}: {row.type_name}: {row.message}')
                    row = None
                if row is not None and row['key'] != case.key:
                    failures.append(f'{task}: the worker computed key {row["key"]} with '
                                    f'package version {row["package_version"]}, this client '
                                    f'{__version__}: install the same version on the workers')
                    row = None
                if row is not None and writer.add(bridge_of[row['key']], row):
                    computed += 1
                if bar is not None:
                    bar.update(1)
                record(watch.take())
                if time.monotonic() - noted_s >= NOTE_WORKERS_S:
                    watch.note_workers()        # the names of workers started since
                    noted_s = time.monotonic()
                if on_result is not None:
                    on_result(computed, client)
        record(watch.finish())
    finally:
        writer.flush()
        if bar is not None:
            bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    for line in failures:
        log(f'failed {line}')
    return StudyRun(len(cases), n_done, computed, len(rejected), tuple(failures),
                    time.monotonic() - started, link, tuple(lost))


def _dashboard(client: Any) -> Optional[str]:
    """Return the dashboard link when the scheduler serves one (it needs bokeh)."""
    try:
        services = client.scheduler_info().get('services', {})
    except Exception:                           # an old or foreign scheduler: no link
        return None
    return client.dashboard_link if 'dashboard' in services else None


def _write_json(path: Path, data: Any) -> None:
    temporary = path.with_name(f'.{path.name}.tmp')
    temporary.write_text(json.dumps(data, indent=1, default=str) + '\n')
    os.replace(temporary, path)


__all__ = ['case_batches', 'case_label', 'CaseError', 'LostWorker', 'PARTITION', 'read_dataset',
           'ResultWriter', 'run_cases', 'run_study', 'SCHEMA', 'StudyRun', 'study_hash',
           'WorkerLossWatch', 'WORKERS_LOST', 'write_part']
