"""
Start the train publisher, the bridge simulator and the compliance monitor.

    ros2 launch ved_bridge_sim ved_bridge_sim.launch.py
    ros2 launch ved_bridge_sim ved_bridge_sim.launch.py use_sim_time:=true \
        params_file:=/path/to/nodes.yaml record:=true output_path:=/tmp/run.mcap
    ros2 launch ved_bridge_sim ved_bridge_sim.launch.py use_sim_time:=true foxglove:=true

With ``use_sim_time:=true`` the train publisher drives /clock (``publish_clock``) at
``real_time_factor`` and the other nodes follow it. The first passage waits for the bridge
simulator's subscription (``wait_for_nodes``) and, with ``record:=true``, for the recorder's
subscriptions to every recorded topic (``wait_for_recorder``), so that nothing is missed
whatever the start order.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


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
        Node(package='ved_bridge_sim', executable='compliance_monitor',
             name='compliance_monitor', output='screen',
             parameters=[params_file, {'use_sim_time': sim_time}]),
        Node(package='ved_bridge_sim', executable='bridge_simulator',
             name='bridge_simulator', output='screen',
             parameters=[params_file, {'use_sim_time': sim_time}]),
        Node(package='ved_bridge_sim', executable='train_publisher',
             name='train_publisher', output='screen',
             parameters=[params_file, {
                 'publish_clock': sim_time,
                 'wait_for_recorder': ParameterValue(LaunchConfiguration('record'),
                                                     value_type=bool),
                 'real_time_factor': ParameterValue(LaunchConfiguration('real_time_factor'),
                                                    value_type=float)}]),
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
