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
Test isolation, and the helper modules the tests import.

Isolation: a random ROS domain for the run, a different one for every test, limited to this
host, so that a node still shutting down from one test is never heard by the next, and two
runs never hear each other.
"""

import itertools
import os
from pathlib import Path
import random
import sys

import pytest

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
_FIRST_DOMAIN = random.SystemRandom().randint(1, 101)
_NEXT = itertools.count()
os.environ['ROS_DOMAIN_ID'] = str(_FIRST_DOMAIN)


@pytest.fixture(autouse=True)
def own_ros_domain(monkeypatch):
    """ROS_DOMAIN_ID for this test (inherited by the processes it starts), 1..101."""
    domain = (_FIRST_DOMAIN + next(_NEXT)) % 101 + 1
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    return domain


@pytest.fixture
def context(own_ros_domain):
    """Yield a private rclpy context on this test's domain, shut down after it."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)
