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
Test isolation and the test tiers.

Isolation: a random ROS domain for the run, a different one for every test, limited to this
host, so that a node still shutting down from one test is never heard by the next. Two runs at
once on one host can meet on a domain: give each its own range with
``VED_TEST_DOMAINS=first-last`` (e.g. 1-50 and 51-101; default 1-101). The workers of one run
(pytest-xdist, ``-n 2`` as the README's command) split its range between them.

Tiers: the markers of setup.cfg (``ros``, ``processes``, ``slow``, ``linter``) are checked
here, so that a test which needs ROS or starts processes cannot run in the fast tier unmarked:
a test that takes the ``context`` fixture or initialises an rclpy context without ``ros``, or
starts a process (a console script, ``python -c``/``-m``, a multiprocessing or Dask worker;
excepted: ``git`` queries of the provenance, and the kernels' background compilation, which
physics/kernels.py starts once per process when numba's cache is cold) without
``processes``, fails and says so. A test over ``SLOW_S`` (``SLOW_ROS_S`` if it is ros or
processes) without ``slow`` is named in the summary (timings vary with the load, so it is not
failed).
"""

import itertools
import os
from pathlib import Path
import random
import subprocess
import sys

import pytest

import ved_bridge_sim  # noqa: F401 (first, so numpy's OpenBLAS starts on one thread, as in use)

# Modules the tests import by name, found whichever test file runs first (pytest's default
# "prepend" import mode puts only each test file's own folder on sys.path, so test basenames
# are unique): the repository root (bench.independent_beam), bench/ (bench_damage_sweep) and
# every test folder (test_report, test_yamlio, ...).
ROOT = Path(__file__).resolve().parents[1]
for _folder in (ROOT, ROOT / 'bench', *sorted(p for p in (ROOT / 'test').iterdir()
                                              if p.is_dir() and p.name[0] not in '._')):
    if str(_folder) not in sys.path:
        sys.path.append(str(_folder))

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('MPLBACKEND', 'Agg')


def _domain_range() -> tuple[int, int]:
    """
    Return the first and last ROS domain this process may use (VED_TEST_DOMAINS, 1-101).

    Under pytest-xdist (``-n N``) each worker takes its own N-th of the range, so that two
    workers' tests never share a domain.
    """
    text = os.environ.get('VED_TEST_DOMAINS', '1-101')
    try:
        first, last = (int(part) for part in text.split('-'))
    except ValueError:
        raise pytest.UsageError(f'VED_TEST_DOMAINS must be first-last, got {text!r}')
    if not 1 <= first <= last <= 101:
        raise pytest.UsageError(f'VED_TEST_DOMAINS must lie in 1-101, got {text!r}')
    worker = os.environ.get('PYTEST_XDIST_WORKER', '')
    workers = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
    if worker.startswith('gw') and workers > 1:
        share = (last - first + 1) // workers
        if share < 1:
            raise pytest.UsageError(f'VED_TEST_DOMAINS {text} is too small for {workers} '
                                    'workers')
        first += int(worker[2:]) * share
        last = first + share - 1
    return first, last


_DOMAINS = _domain_range()
_DOMAIN_COUNT = _DOMAINS[1] - _DOMAINS[0] + 1
_FIRST_DOMAIN = random.SystemRandom().randrange(_DOMAIN_COUNT)
_NEXT = itertools.count()
os.environ['ROS_DOMAIN_ID'] = str(_DOMAINS[0] + _FIRST_DOMAIN)

SLOW_S = 1.5
SLOW_ROS_S = 3.0   # the bar of ros and processes tests (not in the fast tier anyway)
_UNMARKED_SLOW = []


def _next_domain() -> int:
    """Return the run's next ROS domain (cycling through its range)."""
    return _DOMAINS[0] + (_FIRST_DOMAIN + next(_NEXT)) % _DOMAIN_COUNT


@pytest.fixture(autouse=True)
def own_ros_domain(monkeypatch):
    """ROS_DOMAIN_ID for this test (inherited by the processes it starts), in the range."""
    domain = _next_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    return domain


@pytest.fixture
def spare_ros_domains():
    """Return a callable giving one more domain of the run's range a call (graphs side by side)."""
    return _next_domain


@pytest.fixture(scope='module')
def own_ros_domain_module():
    """One ROS domain for a module's graph (the per-test fixture is function-scoped)."""
    previous = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(_next_domain())
    yield
    if previous is not None:
        os.environ['ROS_DOMAIN_ID'] = previous


@pytest.fixture
def context(own_ros_domain):
    """Yield a private rclpy context on this test's domain, shut down after it."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def pytest_runtest_setup(item):
    """Fail a test that takes the ``context`` fixture without the ``ros`` marker."""
    if 'context' in item.fixturenames and item.get_closest_marker('ros') is None:
        pytest.fail(f'{item.nodeid} uses the context fixture: mark it ros '
                    '(pytestmark = pytest.mark.ros)', pytrace=False)


_SEEN = {}   # what the running test (its fixtures included) started: 'ros', 'processes'


def _watch(marker, what):
    if _SEEN and not _SEEN['marked'][marker]:
        _SEEN[marker].append(what)


def pytest_configure(config):
    """Watch, for the whole run, process starts and rclpy context inits (see _SEEN)."""
    import multiprocessing.process

    from rclpy.context import Context

    execute_child = subprocess.Popen._execute_child
    start = multiprocessing.process.BaseProcess.start
    init = Context.init

    def watched_execute_child(self, args, *rest, **kwargs):
        argv = [args] if isinstance(args, (str, bytes, os.PathLike)) else list(args)
        line = ' '.join(str(a) for a in argv)
        if os.path.basename(str(argv[0])) != 'git' and 'compile_into_cache(' not in line:
            _watch('processes', line[:200])
        return execute_child(self, args, *rest, **kwargs)

    def watched_start(self):
        _watch('processes', f'{type(self).__name__} {self.name}')
        return start(self)

    def watched_init(self, *args, **kwargs):
        _watch('ros', 'an rclpy Context.init')
        return init(self, *args, **kwargs)

    subprocess.Popen._execute_child = watched_execute_child
    multiprocessing.process.BaseProcess.start = watched_start
    Context.init = watched_init


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_protocol(item, nextitem):
    """Collect what this test starts, from the setup of its first fixture on."""
    _SEEN.clear()
    _SEEN.update(ros=[], processes=[], marked={
        m: item.get_closest_marker(m) is not None for m in ('ros', 'processes')})
    yield
    _SEEN.clear()


@pytest.fixture(autouse=True)
def _tier_markers_hold(request):
    """Fail a test that initialised rclpy or started a process without its marker."""
    yield
    missing = [f'{marker} ({_SEEN[marker][0]})' for marker in ('ros', 'processes')
               if _SEEN and _SEEN[marker]]
    if missing:
        pytest.fail(f'{request.node.nodeid} is not marked ' + ', '.join(missing)
                    + ': add the marker (setup.cfg [tool:pytest] markers)', pytrace=False)


def pytest_runtest_logreport(report):
    """Note a test whose call took over SLOW_S and that is not marked slow."""
    bar = SLOW_S if not {'ros', 'processes'} & set(report.keywords) else SLOW_ROS_S
    if report.when == 'call' and report.passed and report.duration > bar \
            and 'slow' not in report.keywords:
        _UNMARKED_SLOW.append((report.duration, report.nodeid))


def pytest_terminal_summary(terminalreporter):
    """List the tests over SLOW_S not marked slow (candidates for the marker)."""
    if _UNMARKED_SLOW:
        terminalreporter.section(f'tests over {SLOW_S:g} s ({SLOW_ROS_S:g} s with ros or '
                                 'processes) not marked slow')
        for duration, nodeid in sorted(_UNMARKED_SLOW, reverse=True):
            terminalreporter.write_line(f'{duration:6.1f} s  {nodeid}')
