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
Fleet studies: a table of bridges times a grid of damper designs and temperatures, run on Dask.

``inventory`` reads and checks the study (one reason per bad row), ``cases`` computes one case
(a first-mode envelope with its Eurocode verdicts), ``runner`` runs the cases on a Dask cluster
and writes them to a Parquet dataset partitioned by bridge, ``report`` summarises a dataset
(matplotlib is imported there only).
"""
