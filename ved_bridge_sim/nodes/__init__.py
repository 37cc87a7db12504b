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
The rclpy nodes: thin adapters between parameters, messages and the ROS-free layers.

Every module that imports rclpy or a message package lives here. ``params`` declares
parameters with descriptors and starts every node the same way (``run_node``); ``topics``
gives the contract's topics their rclpy types and QoS; ``conversions`` makes rclpy messages
for the contract's layouts. The nodes: ``train_publisher``, ``bridge_simulator``,
``compliance_monitor``, ``foxglove_server``, ``twin``, ``sensor_emulator`` and the MCAP
recorder and player; ``graph`` and ``twin_graph`` start them as processes (``probe``
observes a graph in tests and benchmarks).
"""
