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
Settings of the certified peak search, shared by its two implementations.

The numpy reference (:mod:`.extrema`) and the compiled sampling method (:mod:`.kernels`)
prove the same bounds with the same tolerances and limits: both read them from here, so that
neither has to import the other for them.
"""

NEWTON_ITERATIONS = 6
RELATIVE_TOLERANCE = 1e-12     # bounds within this of the best value found are not pursued
# every bound that prunes is raised by this fraction of the segment's sum |c_j| (>= |y|): the
# rounding of y, of the bounds and of the Taylor terms over a lobe is a few 1e-15 of it
ROUNDING_MARGIN = 1e-14
PROOF_ROUNDS = 40              # rounds of splitting of the sampling method's proof, and at
PROOF_GROWTH = 16              # most this many times the intervals it started with
