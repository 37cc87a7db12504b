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

"""config/nodes.yaml, the launch file and docs/TOPICS.md agree with the nodes."""

import importlib.util
from pathlib import Path
import sys
import types

import pytest
import rclpy
import rclpy.parameter

from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.bridge_simulator import BridgeSimulator
from ved_bridge_sim.nodes.compliance_monitor import ComplianceMonitor
from ved_bridge_sim.nodes.params import config_dir
from ved_bridge_sim.nodes.train_publisher import TrainPublisher
from ved_bridge_sim.physics.units import kmh_to_m_per_s

import yaml

ROOT = Path(__file__).resolve().parents[2]
NODES = {'train_publisher': TrainPublisher, 'bridge_simulator': BridgeSimulator,
         'compliance_monitor': ComplianceMonitor}
AUTOMATIC = {'use_sim_time', 'start_type_description_service'}


@pytest.mark.ros
@pytest.mark.parametrize('name', list(NODES))
def test_params_file_loads_in_every_node(context, name):
    path = config_dir() / 'nodes.yaml'
    assert path == ROOT / 'config' / 'nodes.yaml'
    values = yaml.safe_load(path.read_text())[name]['ros__parameters']
    node = NODES[name](context=context,
                       cli_args=['--ros-args', '--params-file', str(path)])
    try:
        for key, value in values.items():
            assert node.get_parameter(key).value == value, key
        declared = set(node._parameters) - AUTOMATIC
        commented = {'schedule_trains', 'schedule_speeds_kmh'}
        assert declared - commented == set(values)
    finally:
        node.destroy_node()


def _fake_launch_modules(monkeypatch):
    """Minimal stand-ins for launch / launch_ros (not installable here) that record calls."""
    made = []

    def recorder(kind):
        def make(*args, **kwargs):
            made.append((kind, args, kwargs))
            return (kind, args, kwargs)
        return make

    modules = {
        'launch': {'LaunchDescription': recorder('LaunchDescription')},
        'launch.actions': {'DeclareLaunchArgument': recorder('DeclareLaunchArgument'),
                           'OpaqueFunction': recorder('OpaqueFunction')},
        'launch.conditions': {'IfCondition': recorder('IfCondition')},
        'launch.substitutions': {'LaunchConfiguration': recorder('LaunchConfiguration')},
        'launch_ros': {},
        'launch_ros.actions': {'Node': recorder('Node')},
        'launch_ros.parameter_descriptions': {'ParameterValue': recorder('ParameterValue')},
        'ament_index_python.packages': {
            'get_package_share_directory': lambda name: '/opt/share/' + name},
    }
    for name, attrs in modules.items():
        module = types.ModuleType(name)
        for key, value in attrs.items():
            setattr(module, key, value)
        monkeypatch.setitem(sys.modules, name, module)
    return made


def test_launch_file_starts_the_nodes_and_an_optional_recorder(monkeypatch):
    made = _fake_launch_modules(monkeypatch)
    spec = importlib.util.spec_from_file_location(
        'ved_launch', ROOT / 'launch' / 'ved_bridge_sim.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.generate_launch_description()
    for kind, _, kw in list(made):   # the nodes made at launch time (no argument given)
        if kind == 'OpaqueFunction':
            kw['function'](types.SimpleNamespace(launch_configurations={}), **kw['kwargs'])
    nodes = {kw['executable']: kw for kind, _, kw in made if kind == 'Node'}
    assert set(nodes) == set(NODES) | {'mcap_recorder', 'foxglove_server'}
    assert all(kw['package'] == 'ved_bridge_sim' for kw in nodes.values())
    assert 'condition' in nodes['mcap_recorder']
    assert 'output_path' in nodes['mcap_recorder']['parameters'][0]
    arguments = {args[0]: kw for kind, args, kw in made if kind == 'DeclareLaunchArgument'}
    assert arguments['record']['default_value'] == 'false'
    assert {'params_file', 'use_sim_time', 'output_path'} <= set(arguments)
    assert arguments['params_file']['default_value'] == (
        '/opt/share/ved_bridge_sim/config/nodes.yaml')


@pytest.mark.ros
def test_topics_doc_lists_every_topic_and_parameter(context):
    text = (ROOT / 'docs' / 'TOPICS.md').read_text()
    for topic in topics.ALL_TOPICS:
        assert f'`{topic.name}`' in text, topic.name
    for name, factory in NODES.items():
        node = factory(context=context)
        try:
            for parameter in set(node._parameters) - AUTOMATIC:
                assert f'`{parameter}`' in text, (name, parameter)
        finally:
            node.destroy_node()


@pytest.mark.ros
@pytest.mark.parametrize('path', sorted((ROOT / 'config').glob('bridge_*.yaml')),
                         ids=lambda p: p.name)
def test_every_scenario_preset_starts_the_simulator(context, path):
    node = BridgeSimulator(context=context,
                           parameter_overrides=[rclpy.parameter.Parameter(
                               'scenario_file', value=path.name)])
    try:
        assert node.scenario.bridge.name.startswith('paper_bridge_')
        assert (node.scenario.retrofit is not None) == ('veds' in path.name)
    finally:
        node.destroy_node()


@pytest.mark.ros
def test_the_example_train_file_is_found_in_config(context):
    node = TrainPublisher(context=context, parameter_overrides=[
        rclpy.parameter.Parameter('train', value='train_example.yaml')])
    try:
        (train, speed_m_per_s), = node._schedule       # converted once, from km/h
        assert train.name == 'example_emu' and train.n_axles == 8
        assert speed_m_per_s == kmh_to_m_per_s(286.5)
    finally:
        node.destroy_node()


@pytest.mark.ros
@pytest.mark.parametrize('name', list(NODES))
def test_get_parameters_service_answers_every_parameter(context, name):
    # what `ros2 param dump` asks: one unset parameter would empty the whole answer
    from rcl_interfaces.srv import GetParameters, ListParameters
    from rclpy.executors import SingleThreadedExecutor

    node = NODES[name](context=context)
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)

    def call(kind, service, request):
        client = probe.create_client(kind, f'/{node.get_name()}/{service}')
        assert client.wait_for_service(timeout_sec=5.0)
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=5.0)
        return future.result()

    try:
        names = call(ListParameters, 'list_parameters', ListParameters.Request()).result.names
        values = call(GetParameters, 'get_parameters', GetParameters.Request(names=names)).values
        assert len(values) == len(names) > 10
        assert all(value.type != 0 for value in values)         # none PARAMETER_NOT_SET
        if name == 'train_publisher':
            typed = dict(zip(names, values))
            assert typed['schedule_trains'].type == rclpy.Parameter.Type.STRING_ARRAY.value
            assert list(typed['schedule_speeds_kmh'].double_array_value) == []
            result = node.set_parameters([rclpy.Parameter(
                'schedule_trains', rclpy.Parameter.Type.STRING_ARRAY, ['HSLM-A1'])])[0]
            assert not result.successful and 'restart' in result.reason
    finally:
        executor.shutdown()
        probe.destroy_node()
        node.destroy_node()
