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
Physics of the retrofitted deck, free of ROS (numpy, scipy, numba).

The model (``trains``, ``track``, ``bridge``, ``dampers``, ``tmd``, ``fluid_dampers``,
``modal``, ``fractional``, ``fractional_eq3``, ``interaction``), its exact solution
(``solver``, ``extrema``, ``peak_proof``, ``kernels``, ``streaming``, ``outputs``), what is
computed from it (``sweep``, ``optimise``, ``retrofit_comparison``, ``compliance``,
``comfort``, ``eurocode``), and what every layer checks its inputs against
(``plausibility``, ``stamps``, ``yamlio``, ``scenario``). docs/ARCHITECTURE.md has one line
per module.
"""
