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
A process that imports the package runs OpenBLAS on one thread, unless the user set a count.

Asked of OpenBLAS itself (its ``openblas_get_num_threads``, through ctypes, from the library
numpy loaded), in fresh processes: the package's default, a user's count, and a node's
console script's import path.
"""

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.processes

PROBE = r"""
import ctypes, glob, os, sys
{first}
import numpy
libs = glob.glob(os.path.join(os.path.dirname(numpy.__file__) + '.libs', '*openblas*'))
if not libs:
    print('no-openblas')
    sys.exit(0)
lib = ctypes.CDLL(libs[0])
for name in ('scipy_openblas_get_num_threads64_', 'openblas_get_num_threads64_',
             'openblas_get_num_threads'):
    if hasattr(lib, name):
        print(getattr(lib, name)())
        break
else:
    print('no-symbol')
"""


def _threads(first: str, **env) -> str:
    # every variable OpenBLAS reads for its count (OpenBLAS's, GotoBLAS's, OpenMP's), unset
    environment = {k: v for k, v in os.environ.items() if k not in (
        'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS', 'GOTO_NUM_THREADS', 'OMP_NUM_THREADS')}
    environment.update(env)
    done = subprocess.run([sys.executable, '-c', PROBE.format(first=first)], env=environment,
                          capture_output=True, text=True, timeout=120, check=True)
    return done.stdout.strip()


def test_the_package_sets_one_blas_thread_and_a_users_count_stands():
    without = _threads('')
    # the pinned numpy wheel bundles OpenBLAS (numpy.libs): a probe that cannot ask it fails
    assert without not in ('no-openblas', 'no-symbol'), without
    if os.cpu_count() > 1:
        assert int(without) > 1          # OpenBLAS's own default: a thread per core
    assert _threads('import ved_bridge_sim') == '1'
    assert _threads('from ved_bridge_sim.nodes.bridge_simulator import main') == '1'
    assert _threads('import ved_bridge_sim', OPENBLAS_NUM_THREADS='2') == '2'
