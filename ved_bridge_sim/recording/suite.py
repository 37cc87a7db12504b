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
The suite's topics as the recorder, the player and the report use them: names as strings.

Everything here is read from :mod:`ved_bridge_sim.contract`; :mod:`ved_bridge_sim.nodes.topics`
still holds the same names with rclpy types and QoS, and a test keeps the two in step.
"""

from __future__ import annotations

from .. import contract
from ..contract import CLOCK_QOS, DIAGNOSTICS_QOS, LATCHED_QOS, PARAMETER_EVENTS  # noqa: F401
from ..contract import QosProfile, STREAM_QOS  # noqa: F401

AXLE_EVENTS = contract.AXLE_EVENTS.name
PASSAGE = contract.PASSAGE.name
ACCELERATION = contract.ACCELERATION.name
DISPLACEMENT = contract.DISPLACEMENT.name
PASSAGE_PEAKS = contract.PASSAGE_PEAKS.name
VERDICT = contract.VERDICT.name
DIAGNOSTICS = contract.DIAGNOSTICS.name
CLOCK = contract.CLOCK.name
MEASURED_ACCELERATION = contract.MEASURED_ACCELERATION.name
WHEEL_DETECTORS = contract.WHEEL_DETECTORS.name
PREDICTED_ACCELERATION = contract.PREDICTED_ACCELERATION.name
TWIN_PASSAGE = contract.TWIN_PASSAGE.name

# the simulator's streams: the recorder subscribes them once it knows their publisher
DISCOVERED_STREAMS = (ACCELERATION, DISPLACEMENT)

TOPIC_TYPES: dict[str, str] = {t.name: t.type_name for t in contract.ALL_TOPICS}
SUITE_TOPICS = tuple(TOPIC_TYPES)
# What the recorder records by default: the suite, the parameter changes of every node and a
# viaduct's span topics (contract.VIADUCT_TOPICS, recorded once their publisher appears).
DEFAULT_RECORDED_TOPICS = SUITE_TOPICS + (PARAMETER_EVENTS,) + tuple(
    t.name for t in contract.VIADUCT_TOPICS)
TOPIC_QOS: dict[str, QosProfile] = {t.name: t.qos for t in contract.ALL_TOPICS}

# Metadata record names written by the recorder.
PROVENANCE_RECORD = 'ved_bridge_sim.provenance'
NODE_PARAMETERS_RECORD = 'ved_bridge_sim.node_parameters'
RUN_END_RECORD = 'ved_bridge_sim.run_end'
