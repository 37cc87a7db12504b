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
Start the train publisher, the bridge simulator and the compliance monitor.

    ros2 launch ved_bridge_sim ved_bridge_sim.launch.py
    ros2 launch ved_bridge_sim ved_bridge_sim.launch.py train:=HSLM-A2 speed_kmh:=220.0
    ros2 launch ved_bridge_sim ved_bridge_sim.launch.py use_sim_time:=true \
        params_file:=/path/to/nodes.yaml record:=true output_path:=/tmp/run.mcap
    ros2 launch ved_bridge_sim ved_bridge_sim.launch.py use_sim_time:=true foxglove:=true

With ``use_sim_time:=true`` the train publisher drives /clock (``publish_clock``) at
``real_time_factor`` and the other nodes follow it. The first passage waits for the bridge
simulator's subscription (``wait_for_nodes``) and, with ``record:=true``, for the recorder's
subscriptions to every recorded topic (``wait_for_recorder``), so that nothing is missed
whatever the start order.

The passage arguments (train, speed_kmh, passages, interval_s, scenario_file) override the
params file only when given: an omitted one (empty default) passes nothing, so the node keeps
the params file's value. They are read in an OpaqueFunction, converted to the parameter's type
(a bad value stops the launch with one line naming the argument) and passed after the params
file, which they therefore override. scenario_file goes to the simulator and the monitor (the
bridge simulated is the bridge judged).
"""

import math
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


# The passage: (argument = parameter, nodes it reaches, type, description). Empty: not given.
PASSAGE_ARGUMENTS = (
    ('train', ('train_publisher',), str,
     'HSLM-A train (HSLM-A1..A10) or a train file (.yaml/.csv)'),
    ('speed_kmh', ('train_publisher',), float, 'Train speed [km/h]'),
    ('passages', ('train_publisher',), int, 'Number of passages, 0 for no end [-]'),
    ('interval_s', ('train_publisher',), float,
     "From a passage's last axle entering to the next passage's first [s]"),
    ('scenario_file', ('bridge_simulator', 'compliance_monitor'), str,
     'Scenario YAML (bridge and dampers) of the simulator and the monitor [path]'),
)


def _typed(name, text, kind):
    """Convert a launch argument's text to the parameter's type, or ValueError naming it."""
    if kind is str:
        return text
    rule = 'a whole number' if kind is int else 'a finite number'
    try:
        value = kind(text)
    except ValueError:
        value = None
    if value is None or (kind is float and not math.isfinite(value)):
        raise ValueError(f'launch argument {name}:={text!r} must be {rule}')
    return value


def passage_overrides(configurations, node_name):
    """Return the passage arguments given (non-empty) that reach ``node_name``, typed."""
    return {name: _typed(name, configurations[name], kind)
            for name, nodes, kind, _ in PASSAGE_ARGUMENTS
            if node_name in nodes and configurations.get(name, '') != ''}


def _passage_nodes(context, params_file, sim_time):
    def parameters(node_name, own):
        # the params file, the launch's own values, then the passage arguments given
        overrides = passage_overrides(context.launch_configurations, node_name)
        return [params_file, own] + ([overrides] if overrides else [])

    return [
        Node(package='ved_bridge_sim', executable='compliance_monitor',
             name='compliance_monitor', output='screen',
             parameters=parameters('compliance_monitor', {'use_sim_time': sim_time})),
        Node(package='ved_bridge_sim', executable='bridge_simulator',
             name='bridge_simulator', output='screen',
             parameters=parameters('bridge_simulator', {'use_sim_time': sim_time})),
        Node(package='ved_bridge_sim', executable='train_publisher',
             name='train_publisher', output='screen',
             parameters=parameters('train_publisher', {
                 'publish_clock': sim_time,
                 'wait_for_recorder': ParameterValue(LaunchConfiguration('record'),
                                                     value_type=bool),
                 'real_time_factor': ParameterValue(LaunchConfiguration('real_time_factor'),
                                                    value_type=float)})),
    ]


def generate_launch_description():
    share = get_package_share_directory('ved_bridge_sim')
    params_file = LaunchConfiguration('params_file')
    use_sim_time = LaunchConfiguration('use_sim_time')
    sim_time = ParameterValue(use_sim_time, value_type=bool)
    arguments = [
        DeclareLaunchArgument('params_file',
                              default_value=os.path.join(share, 'config', 'nodes.yaml'),
                              description='ROS parameters file of the nodes'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='Run on simulated time driven by train_publisher'),
        DeclareLaunchArgument('real_time_factor', default_value='5.0',
                              description='Simulated seconds per wall second (sim time)'),
        # --- the passage (empty: the params file's value) ------------------------------------
        *(DeclareLaunchArgument(name, default_value='',
                                description=f"{text}; '' for the params file's value")
          for name, _, _, text in PASSAGE_ARGUMENTS),
        # --- MCAP recorder ------------------------------------------------------------------
        DeclareLaunchArgument('record', default_value='false',
                              description='Also start mcap_recorder'),
        DeclareLaunchArgument('output_path', default_value='ved_bridge_sim.mcap',
                              description='MCAP file written by mcap_recorder'),
        DeclareLaunchArgument('record_all_topics', default_value='false',
                              description='Record every discovered topic, not only the suite'),
        DeclareLaunchArgument('compression', default_value='',
                              description="MCAP chunk compression: '', zstd or lz4"),
        # --- Foxglove live view (docs/FOXGLOVE.md) ---------------------------------------
        DeclareLaunchArgument('foxglove', default_value='false',
                              description='Also start foxglove_server (ws://127.0.0.1:<port>)'),
        DeclareLaunchArgument('foxglove_port', default_value='8765',
                              description='TCP port of foxglove_server'),
    ]
    nodes = [
        # the three nodes, with the passage arguments given
        OpaqueFunction(function=_passage_nodes,
                       kwargs={'params_file': params_file, 'sim_time': sim_time}),
        # --- MCAP recorder (docs/RECORDING.md has all its parameters) ----------------------
        Node(package='ved_bridge_sim', executable='mcap_recorder',
             name='mcap_recorder', output='screen',
             condition=IfCondition(LaunchConfiguration('record')),
             parameters=[{'output_path': LaunchConfiguration('output_path'),
                          'all_topics': ParameterValue(LaunchConfiguration('record_all_topics'),
                                                       value_type=bool),
                          'compression': LaunchConfiguration('compression'),
                          'use_sim_time': sim_time}]),
        Node(package='ved_bridge_sim', executable='foxglove_server',
             name='foxglove_server', output='screen',
             condition=IfCondition(LaunchConfiguration('foxglove')),
             parameters=[{'port': ParameterValue(LaunchConfiguration('foxglove_port'),
                                                 value_type=int),
                          'use_sim_time': sim_time}]),
    ]
    return LaunchDescription(arguments + nodes)
