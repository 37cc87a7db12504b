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

"""ved_bridge_sim: railway bridges retrofitted with viscoelastic dampers (physics, ROS 2, MCAP)."""

__version__ = '0.1.0'

import os as _os

# One BLAS thread per process unless the user set one (read when numpy loads OpenBLAS, so set
# here, before any module of the package imports numpy): the package's matrices are small
# (modes x modes, a few thousand samples), and OpenBLAS's threads spin waiting for each other
# on a shared machine. The twin's periodogram (a 21 x few-thousand complex product) took 160 ms
# on the default threads against 1.6 ms on one (bench/bench_identification.py --only 3); a
# test of it 3.2 s against 1.4 s at load 3.6. numba's own threads are not affected.
BLAS_THREAD_VARIABLES = ('OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS')
for _name in BLAS_THREAD_VARIABLES:
    _os.environ.setdefault(_name, '1')
del _name
