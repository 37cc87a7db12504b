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
The Dask runner on a real LocalCluster (2 worker processes, 1 thread each).

A worker killed mid-study, an interrupted study resumed, a repeated study skipped, half-written
files never read, every case exactly once; the dataset read back by pyarrow's own readers.
"""

import json
import math
import os
import signal
import subprocess
import sys
import time

import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from ved_bridge_sim import __version__
from ved_bridge_sim.study import runner
from ved_bridge_sim.study.cases import run_case, study_cases
from ved_bridge_sim.study.inventory import study_from_mapping
from ved_bridge_sim.study.runner import case_batches, case_label, CaseError, run_cases, run_study
from ved_bridge_sim.study.study_report import NONE_IN_GRID, NONE_NEEDED, summarise, write_report

TIMEOUT_S = 240


def _bridge(name, span_m, frequency_hz, mass, eccentricity_m=1.0):
    return {'bridge_id': name, 'span_m': span_m, 'mass_per_length_kg_per_m': mass,
            'first_frequency_hz': frequency_hz, 'damping_ratio': 0.015,
            'track_form': 'ballasted', 'eccentricity_m': eccentricity_m}


STUDY = {
    'description': 'runner test',
    'bridges': [_bridge('b1', 30.0, 3.1831, 25000.0, 1.5), _bridge('b2', 9.7, 12.8, 9754.0, 0.36),
                _bridge('b3', 20.0, 5.0, 18000.0), 'not a row'],
    'material': {'storage_modulus_pa': 2.152e6, 'loss_factor': 1.14, 'fractional_order': 0.6,
                 'shear_thickness_m': 0.025},
    'temperature': {'temperatures_c': [10.0, 40.0],
                    'eq3': {'a0_pa': 0.5e6, 'mu': 3.304, 'beta_m3_per_j': 3.0303e-8,
                            'nu_j_per_m3_k': 1.65e6, 'reference_temperature_c': 20.0}},
    'dampers': {'n_dampers': [4, 8], 'shear_area_m2': [0.12],
                'layouts': [{'name': 'best', 'position_m': 2.5, 'inclination_rad': 'best'}]},
    'analysis': {'trains': ['HSLM-A1', 'HSLM-A4', 'HSLM-A8', 'HSLM-A10'],
                 'min_speed_kmh': 150.0, 'max_speed_kmh': 420.0, 'step_kmh': 2.0,
                 'refine_step_kmh': None},
}


@pytest.fixture(autouse=True)
def no_hang():
    """Make a hang fail the test instead of blocking the suite."""
    def fail(signum, frame):
        raise TimeoutError(f'study test still running after {TIMEOUT_S} s')

    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(TIMEOUT_S)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


@pytest.fixture(scope='module')
def cluster():
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=':0', silence_logs=40) as local:
        yield local


def _keys_in(out):
    # pyarrow's dataset reader, without our schema: every file complete and readable
    table = ds.dataset(out, format='parquet', partitioning='hive').to_table(
        columns=['key', 'bridge_id'])
    return table.column('key').to_pylist(), table.column('bridge_id').to_pylist()


@pytest.mark.processes
def test_a_worker_killed_mid_study_loses_and_duplicates_no_case(cluster, tmp_path):
    study = study_from_mapping(STUDY)
    cases, _ = study_cases(study)
    assert len(cases) == 15                         # 3 bridges x (bare + 2 designs x 2 T)
    killed = {}

    def kill_one(done, client):
        logged.append(f'result {done}')
        if killed or done < 2:
            return
        holding = {w: ts for w, ts in client.processing().items() if ts}
        if not holding:
            return                                  # kill one that holds a case: next time
        worker = sorted(holding)[0]
        pids = client.run(os.getpid)
        killed.update(worker=worker, pid=pids[worker], held=len(holding[worker]),
                      done=done)
        os.kill(pids[worker], signal.SIGKILL)

    out = tmp_path / 'dataset'
    logged = []
    result = run_study(study, out, scheduler=cluster.scheduler_address, progress=False,
                       on_result=kill_one, flush_interval_s=0.0, log=logged.append)
    assert killed and killed['held'] >= 1 and killed['done'] < len(cases)
    # the loss left a trace: one log line naming the worker and the cases it held, which the
    # dataset then holds once each; the same in _workers_lost.json and in the report
    (lost,) = result.workers_lost
    assert lost.worker == killed['worker'] and not lost.expected
    # what the scheduler says it was processing (the client saw it hold cases just before)
    by_key = {c.key: c for c in cases}
    held = {key: by_key[key] for key in lost.keys}
    lines = [line for line in logged if line.startswith(f'worker {killed["worker"]} ')]
    assert len(lines) == 1, logged
    assert ' lost mid-study at ' in lines[0]
    assert f'its {len(held)} case(s) run again on another worker: ' in lines[0]
    for key, case in held.items():
        assert f'{case_label(case)} (key {key[:12]})' in lines[0]
    # logged as it happened (the subscription), not only from the event log at the end
    assert logged.index(lines[0]) < logged.index(f'result {len(cases)}')
    assert json.loads((out / '_workers_lost.json').read_text()) == [{
        'worker': lost.worker, 'name': lost.name, 'lost_at_utc': lost.lost_at_utc,
        'expected': False, 'cases': list(lost.cases), 'keys': list(lost.keys)}]
    summary = summarise(out)
    assert [w['worker'] for w in summary.workers_lost] == [killed['worker']]
    assert any(killed['worker'] in line and f'{len(held)} case(s) recomputed on another '
               f'worker ({len(held)} of them in the dataset)' in line for line in summary.lines())
    write_report(summary, tmp_path / 'report', plots=False)
    text = (tmp_path / 'report' / 'summary.md').read_text()
    assert '## Workers lost during the study' in text
    assert killed['worker'] in text and all(case_label(c) in text for c in held.values())
    with pytest.raises(ProcessLookupError):
        os.kill(killed['pid'], 0)                   # the worker process is really gone
    assert result.complete and result.n_computed == len(cases) and not result.failures
    assert result.n_rejected == 1
    keys, bridges = _keys_in(out)
    assert sorted(keys) == sorted(c.key for c in cases)       # each case exactly once
    assert sorted(set(bridges)) == ['b1', 'b2', 'b3']
    # every file is a Parquet file of one bridge's cases
    for path in out.glob('bridge_id=*/*.parquet'):
        assert set(pq.read_table(path).column('key').to_pylist()) <= {
            c.key for c in cases if f'bridge_id={c.bridge.bridge_id}' == path.parent.name}
    # a row computed on a worker equals the same case computed here
    table = ds.dataset(out, format='parquet', partitioning='hive').to_table()
    by_key = {r['key']: r for r in table.to_pylist()}
    here = run_case(cases[3])
    assert by_key[cases[3].key]['peak_acceleration_m_per_s2'] == here[
        'peak_acceleration_m_per_s2']
    rejected = json.loads((out / '_rejected.json').read_text())
    assert [r['row'] for r in rejected] == [4] and 'expected a mapping' in rejected[0]['reason']


def test_cases_go_in_batches_in_order_and_a_small_study_keeps_one_case_a_task():
    cases = list(range(1000))
    batches = case_batches(cases, workers=2)
    assert {len(b) for b in batches[:-1]} == {runner.CASES_PER_TASK}
    assert [c for b in batches for c in b] == cases                 # each once, in order
    assert len(batches) >= runner.TASKS_PER_WORKER * 2
    assert [len(b) for b in case_batches(cases[:15], workers=2)] == [1] * 15
    assert {len(b) for b in case_batches(cases[:100], workers=4)} == {3, 1}
    assert case_batches([], workers=2) == []


def test_a_batch_keeps_each_cases_error_and_runs_the_rest():
    cases, _ = study_cases(study_from_mapping(STUDY))
    results = run_cases((cases[0], None, cases[1]))
    assert [r['key'] for r in (results[0], results[2])] == [cases[0].key, cases[1].key]
    assert isinstance(results[1], CaseError) and results[1].type_name == 'AttributeError'
    assert _row_text(results[2]) == _row_text(run_case(cases[1]))


def _row_text(row):
    """Return a result row as text without its compute time (NaN equal to NaN)."""
    return json.dumps({k: v for k, v in row.items() if k != 'compute_s'}, sort_keys=True)


@pytest.mark.processes
def test_a_study_in_batches_writes_what_one_case_a_task_writes(cluster, tmp_path, monkeypatch):
    study = study_from_mapping(STUDY)
    sizes = []

    def spy(cases, workers):
        batches = case_batches(cases, workers)
        sizes.extend(len(b) for b in batches)
        return batches

    monkeypatch.setattr(runner, 'case_batches', spy)
    single = run_study(study, tmp_path / 'single', scheduler=cluster.scheduler_address,
                       progress=False, log=lambda line: None)
    assert set(sizes) == {1}
    sizes.clear()
    monkeypatch.setattr(runner, 'TASKS_PER_WORKER', 1)               # 15 cases: 7 a task
    batched = run_study(study, tmp_path / 'batched', scheduler=cluster.scheduler_address,
                        progress=False, log=lambda line: None)
    assert sizes == [7, 7, 1]
    assert single.complete and batched.complete and not batched.failures
    rows = [[_row_text(r) for r in ds.dataset(tmp_path / name, format='parquet',
                                              partitioning='hive').to_table()
             .sort_by('key').to_pylist()] for name in ('single', 'batched')]
    assert len(rows[0]) == 15 and rows[0] == rows[1]


@pytest.mark.processes
def test_an_interrupted_study_resumes_and_a_repeated_one_is_skipped(cluster, tmp_path):
    study = study_from_mapping(STUDY)
    cases, _ = study_cases(study)
    out = tmp_path / 'dataset'

    def stop(done, client):
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(study, out, scheduler=cluster.scheduler_address, progress=False,
                  on_result=stop, log=lambda line: None)
    keys, _ = _keys_in(out)
    assert len(keys) == len(set(keys)) == 5         # what finished was written, once
    # a half-written file a killed run could leave is never read, and is cleared
    stale = out / 'bridge_id=b1' / '.part-0-dead.parquet.tmp'
    stale.write_bytes(b'PAR1 half')
    assert sorted(_keys_in(out)[0]) == sorted(keys)    # pyarrow's reader skips it
    with pytest.raises(ValueError, match='holds 5 of the 15 cases.*--resume'):
        run_study(study, out, scheduler=cluster.scheduler_address, progress=False,
                  log=lambda line: None)
    resumed = run_study(study, out, scheduler=cluster.scheduler_address, progress=False,
                        resume=True, log=lambda line: None)
    assert (resumed.n_already_done, resumed.n_computed) == (5, 10) and resumed.complete
    assert not stale.exists()
    keys, _ = _keys_in(out)
    assert sorted(keys) == sorted(c.key for c in cases)
    lines = []
    again = run_study(study, out, scheduler=cluster.scheduler_address, log=lines.append)
    assert (again.n_already_done, again.n_computed) == (15, 0)
    assert any('nothing to run' in line for line in lines)
    # another study's dataset is refused
    other = study_from_mapping(dict(STUDY, dampers=dict(STUDY['dampers'], n_dampers=[4])))
    with pytest.raises(ValueError, match='another study'):
        run_study(other, out, scheduler=cluster.scheduler_address, log=lambda line: None)

    # the summary: smallest passing design from the rows, recomputed here by its definition
    summary = summarise(out)
    rows = ds.dataset(out, format='parquet', partitioning='hive').to_table().to_pylist()
    for bridge in summary.bridges:
        mine = [r for r in rows if r['bridge_id'] == bridge.bridge_id]
        bare = [r for r in mine if r['n_dampers'] == 0][0]
        designs = {}
        for r in mine:
            if r['n_dampers']:
                designs.setdefault(r['design_id'], []).append(r)
        passing = sorted((rs[0]['n_dampers'] * rs[0]['shear_area_m2'], rs[0]['n_dampers'],
                          max(r['peak_acceleration_m_per_s2'] for r in rs), d)
                         for d, rs in designs.items() if all(r['verdict'] == 'pass'
                                                             for r in rs))
        expected = (NONE_NEEDED if bare['verdict'] == 'pass'
                    else passing[0][-1] if passing else NONE_IN_GRID)
        assert bridge.smallest_design == expected, bridge.bridge_id
        assert bridge.complete and bridge.n_found == 5
        assert bridge.utilisation == pytest.approx(bare['peak_acceleration_m_per_s2'] / 3.5)
    assert {b.smallest_design for b in summary.bridges} - {NONE_IN_GRID, NONE_NEEDED}

    # the command's report on the same dataset, as a user runs it
    done = subprocess.run([sys.executable, '-m', 'ved_bridge_sim.cli', 'study', '--report',
                           '--out', str(out)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    for name in ('summary.csv', 'summary.md', 'pass_fail_map.png', 'worst_bridges.png'):
        assert (out / 'report' / name).stat().st_size > 0
    assert (out / 'report' / 'pass_fail_map.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'rejected row 4' in done.stdout


@pytest.mark.processes
def test_a_partial_dataset_reports_incomplete_bridges_not_verdicts(cluster, tmp_path):
    study = study_from_mapping(STUDY)
    out = tmp_path / 'dataset'

    def stop(done, client):
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(study, out, scheduler=cluster.scheduler_address, progress=False,
                  on_result=stop, log=lambda line: None)
    summary = summarise(out)
    assert summary.n_found == 3
    assert all(b.smallest_design == 'incomplete' for b in summary.bridges if not b.complete)
    assert sum(b.n_found for b in summary.bridges) == 3


@pytest.mark.processes
def test_the_command_refuses_a_bad_study_file_in_one_line(tmp_path):
    path = tmp_path / 'study.yaml'
    path.write_text('bridges: []\nmaterial: {}\ndampers: {}\nanalyses: {}\n')
    done = subprocess.run([sys.executable, '-m', 'ved_bridge_sim.cli', 'study', str(path),
                           '--out', str(tmp_path / 'o')], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2
    assert done.stderr.count('\n') == 1 and "unknown key 'analyses'" in done.stderr
    assert "did you mean 'analysis'" in done.stderr


@pytest.mark.processes
@pytest.mark.slow
def test_the_command_runs_a_study_on_its_own_local_cluster(tmp_path):
    (tmp_path / 'decks.csv').write_text(
        '# two decks and a bad one\n'
        'bridge_id,span_m,mass_per_length_kg_per_m,first_frequency_hz,damping_ratio,'
        'track_form,eccentricity_m,max_line_speed_kmh\n'
        'p1,30.0,25000,3.1831,0.01,ballasted,1.5,250\n'
        'p2,9.7,9754,12.8,0.02,direct_fastening,0.36,200\n'
        'p3,9.7,9754,12.8,0.02,ballast,0.36,200\n')
    (tmp_path / 'study.yaml').write_text(
        'description: command test\n'
        'bridges: decks.csv\n'
        'material: {storage_modulus_pa: 2.152e6, loss_factor: 1.14, fractional_order: 0.6,\n'
        '           shear_thickness_m: 0.025}\n'
        'dampers: {n_dampers: [4], shear_area_m2: [0.12],\n'
        '          layouts: [{name: paper, position_m: 2.4, inclination_rad: 1.05}]}\n'
        'analysis: {trains: [HSLM-A8], step_kmh: 5.0, refine_step_kmh: null}\n')
    out = tmp_path / 'out'
    command = [sys.executable, '-m', 'ved_bridge_sim.cli', 'study', str(tmp_path / 'study.yaml'),
               '--out', str(out), '--workers', '1']
    done = subprocess.run(command, capture_output=True, text=True, timeout=180)
    assert done.returncode == 1, done.stderr                 # a row was rejected
    assert 'rejected row 3 (p3): track_form must be one of ballasted, direct_fastening, ' \
           "got 'ballast'" in done.stderr
    assert '4 cases computed' in done.stderr
    assert 'p1: bare' in done.stdout and 'p2: bare' in done.stdout
    table = ds.dataset(out, format='parquet', partitioning='hive').to_table().to_pylist()
    assert sorted((r['bridge_id'], r['design_id']) for r in table) == [
        ('p1', '4x0.12m2@paper'), ('p1', 'none'), ('p2', '4x0.12m2@paper'), ('p2', 'none')]
    p2 = [r for r in table if r['bridge_id'] == 'p2'][0]
    assert p2['acceleration_limit_m_per_s2'] == 5.0         # direct fastening
    assert p2['max_speed_kmh'] == pytest.approx(240.0)      # 1.2 x 200 km/h
    again = subprocess.run(command, capture_output=True, text=True, timeout=180)
    assert 'nothing to run' in again.stderr and '0 cases computed' in again.stderr


def _set_case_version(version):
    from ved_bridge_sim.study import cases

    previous = cases.__version__
    cases.__version__ = version
    return previous


@pytest.mark.processes
def test_workers_of_another_package_version_write_nothing(cluster, tmp_path):
    from dask.distributed import Client

    study = study_from_mapping(dict(STUDY, bridges=STUDY['bridges'][:1]))
    with Client(cluster.scheduler_address) as client:
        client.run(_set_case_version, '0.0.0-other')
        try:
            result = run_study(study, tmp_path / 'dataset', scheduler=cluster.scheduler_address,
                               progress=False, log=lambda line: None)
        finally:
            client.run(_set_case_version, __version__)
    assert result.n_computed == 0 and len(result.failures) == 5 and not result.complete
    assert all('package version 0.0.0-other' in line for line in result.failures)
    assert not list((tmp_path / 'dataset').glob('bridge_id=*/*.parquet'))


def _numba_threads_started():
    """Whether numba's threads have been started in this process."""
    from numba.np.ufunc import parallel
    return parallel._is_initialized


@pytest.mark.processes
def test_study_workers_run_the_kernels_on_their_own_thread(cluster, tmp_path):
    # the cases are batches of 4 trains x 136 speeds, past kernels.PARALLEL_MIN_CASES: without
    # run_case's kernels.on_calling_thread every worker would start numba's threads (2-3x
    # slower cases with two workers on two cores, docs/STUDY.md)
    from dask.distributed import Client

    study = study_from_mapping(dict(STUDY, bridges=STUDY['bridges'][:2]))
    result = run_study(study, tmp_path / 'dataset', scheduler=cluster.scheduler_address,
                       progress=False, log=lambda line: None)
    assert result.complete and result.n_computed == 10
    with Client(cluster.scheduler_address) as client:
        started = client.run(_numba_threads_started)
    assert len(started) == 2 and not any(started.values()), started


def test_the_calling_thread_switch_is_scoped_and_counts_nested_uses(monkeypatch):
    from ved_bridge_sim.physics import kernels
    # the machine counted idle whatever its load (a busy one runs every batch on the calling
    # thread too: test/physics/test_kernels.py)
    monkeypatch.setattr(kernels, 'BUSY_LOAD_PER_THREAD', math.inf)
    monkeypatch.setitem(kernels._LOAD, 'read_at_s', -math.inf)
    many = 10 * kernels.PARALLEL_MIN_CASES
    assert kernels.parallel(many) and not kernels.parallel(kernels.PARALLEL_MIN_CASES - 1)
    with kernels.on_calling_thread():
        with kernels.on_calling_thread():
            assert not kernels.parallel(many)
        assert not kernels.parallel(many)
    assert kernels.parallel(many)
    with pytest.raises(ZeroDivisionError):        # left on an exception too
        with kernels.on_calling_thread():
            1 / 0
    assert kernels.parallel(many)


@pytest.mark.processes
@pytest.mark.slow
def test_the_command_runs_a_study_on_an_existing_cluster_given_by_its_address(tmp_path):
    """`ved-bridge study --scheduler ADDRESS` on a cluster started by Dask's own commands."""
    scheduler_file = tmp_path / 'scheduler.json'
    env = dict(os.environ, NUMBA_NUM_THREADS='1')
    processes = [subprocess.Popen(
        [sys.executable, '-m', 'distributed.cli.dask_scheduler', '--host', '127.0.0.1',
         '--port', '0', '--dashboard-address', ':0', '--scheduler-file', str(scheduler_file)],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60.0
        while not scheduler_file.exists() or not scheduler_file.read_text().strip():
            assert time.monotonic() < deadline, 'the Dask scheduler did not start'
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())['address']
        processes.append(subprocess.Popen(
            [sys.executable, '-m', 'distributed.cli.dask_worker', address, '--nworkers', '2',
             '--nthreads', '1', '--no-dashboard'],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        (tmp_path / 'study.yaml').write_text(
            'description: existing cluster\n'
            'bridges:\n'
            '  - {bridge_id: q1, span_m: 30.0, mass_per_length_kg_per_m: 25000,\n'
            '     first_frequency_hz: 3.1831, damping_ratio: 0.01, track_form: ballasted,\n'
            '     eccentricity_m: 1.5}\n'
            'material: {storage_modulus_pa: 2.152e6, loss_factor: 1.14, fractional_order: 0.6,\n'
            '           shear_thickness_m: 0.025}\n'
            'dampers: {n_dampers: [4, 8], shear_area_m2: [0.12],\n'
            '          layouts: [{name: paper, position_m: 2.4, inclination_rad: 1.05}]}\n'
            'analysis: {trains: [HSLM-A8], step_kmh: 5.0, refine_step_kmh: null}\n')
        out = tmp_path / 'out'
        done = subprocess.run(
            [sys.executable, '-m', 'ved_bridge_sim.cli', 'study', str(tmp_path / 'study.yaml'),
             '--out', str(out), '--scheduler', address], capture_output=True, text=True,
            timeout=180)
        assert done.returncode == 0, done.stderr
        assert '3 cases computed' in done.stderr
        keys, bridges = _keys_in(out)
        assert len(keys) == len(set(keys)) == 3 and set(bridges) == {'q1'}
        # the cases ran on this cluster (its scheduler saw them), not on one of the command's
        from dask.distributed import Client
        from dask.utils import key_split

        with Client(address, timeout=30) as client:
            assert len(client.scheduler_info()['workers']) == 2
            prefixes = client.run_on_scheduler(
                lambda dask_scheduler: list(dask_scheduler.task_prefixes))
        assert key_split(f'ved-case-{keys[0]}') in prefixes, prefixes
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            process.wait(timeout=30)


@pytest.mark.processes
@pytest.mark.slow
def test_the_local_clusters_workers_run_without_dasks_stack_sampler():
    # distributed.worker.profile samples a worker's stacks every 10 ms: 14-16 % of a case here
    from dask.distributed import Client

    from ved_bridge_sim.study.runner import local_cluster

    with local_cluster(1, dashboard_address=':0', silence_logs=40) as cluster, \
            Client(cluster) as client:
        def on_worker(dask_worker):
            import dask
            return (dask.config.get('distributed.worker.profile.enabled'),
                    len(dask_worker.profile_history),
                    len(dask_worker.profile_recent.get('children', {})))

        time.sleep(1.5)                       # a profile cycle (1 s) would have run by now
        (enabled, history, recent), = client.run(on_worker).values()
    assert enabled is False
    assert history == 0 and recent == 0
