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
The launch file's passage arguments.

Declared with a description, reaching the right nodes after the params file when given, absent
when omitted.

launch / launch_ros are not installable here, so the launch file runs over a small stand-in
module tree that records what it declares and the parameters each Node gets (the
OpaqueFunction is called with a context holding the launch configurations, as launch does).
The parameters are then given to the real nodes the way launch_ros gives them: each entry a
``--params-file`` in order (a dict written as a ``/**: ros__parameters`` YAML file), so rcl's
"later file wins" decides, as in a real launch.
"""

import importlib.util
import math
from pathlib import Path
import sys
import types

import pytest

from ved_bridge_sim.nodes.bridge_simulator import BridgeSimulator
from ved_bridge_sim.nodes.compliance_monitor import ComplianceMonitor
from ved_bridge_sim.nodes.train_publisher import TrainPublisher
from ved_bridge_sim.physics.scenario import load_scenario
from ved_bridge_sim.physics.units import kmh_to_m_per_s

import yaml

ROOT = Path(__file__).resolve().parents[1]
PARAMS_FILE = ROOT / 'config' / 'nodes.yaml'
PASSAGE = {'train': 'train_publisher', 'speed_kmh': 'train_publisher',
           'passages': 'train_publisher', 'interval_s': 'train_publisher',
           'scenario_file': 'bridge_simulator compliance_monitor'}
NODE_CLASSES = {'train_publisher': TrainPublisher, 'bridge_simulator': BridgeSimulator,
                'compliance_monitor': ComplianceMonitor}


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class LaunchConfiguration(_Recorded):
    """Stands for a substitution: evaluated against the configurations by ``_evaluate``."""


class OpaqueFunction(_Recorded):
    def execute(self, context):
        return self.kwargs['function'](context, *self.kwargs.get('args', ()),
                                       **self.kwargs.get('kwargs', {}))


@pytest.fixture
def launch_file(monkeypatch):
    modules = {
        'launch': {'LaunchDescription': lambda entities: list(entities)},
        'launch.actions': {'DeclareLaunchArgument': type('DeclareLaunchArgument', (_Recorded,),
                                                         {}),
                           'OpaqueFunction': OpaqueFunction},
        'launch.conditions': {'IfCondition': type('IfCondition', (_Recorded,), {})},
        'launch.substitutions': {'LaunchConfiguration': LaunchConfiguration},
        'launch_ros': {},
        'launch_ros.actions': {'Node': type('Node', (_Recorded,), {})},
        'launch_ros.parameter_descriptions': {
            'ParameterValue': type('ParameterValue', (_Recorded,), {})},
        'ament_index_python.packages': {
            'get_package_share_directory': lambda name: str(ROOT)},
    }
    for name, attrs in modules.items():
        module = types.ModuleType(name)
        for key, value in attrs.items():
            setattr(module, key, value)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location(
        'ved_launch_passage', ROOT / 'launch' / 'ved_bridge_sim.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _launch(module, **given):
    """Return the declared arguments by name and the Node kwargs by node for ``name:=value``s."""
    entities = module.generate_launch_description()
    declared = {e.args[0]: e.kwargs for e in entities
                if type(e).__name__ == 'DeclareLaunchArgument'}
    unknown = set(given) - set(declared)
    assert not unknown, f'not declared: {unknown}'   # ros2 launch would ignore them silently
    configurations = {name: kw['default_value'] for name, kw in declared.items()}
    configurations.update(given)
    context = types.SimpleNamespace(launch_configurations=configurations)
    nodes = {}
    for entity in entities:
        made = entity.execute(context) if isinstance(entity, OpaqueFunction) else [entity]
        for node in made:
            if type(node).__name__ == 'Node':
                nodes[node.kwargs['name']] = node.kwargs
    return declared, nodes, configurations


def _evaluate(value, configurations):
    if isinstance(value, LaunchConfiguration):
        return configurations[value.args[0]]
    if type(value).__name__ == 'ParameterValue':
        text = _evaluate(value.args[0], configurations)
        return yaml.safe_load(text) if value.kwargs['value_type'] is not str else text
    return value


def _params_files(parameters, configurations, folder):
    """Each parameters entry as launch_ros passes it: a path, or a dict as a YAML file."""
    files = []
    folder.mkdir(parents=True, exist_ok=True)
    for k, entry in enumerate(parameters):
        if isinstance(entry, dict):
            path = folder / f'entry_{k}.yaml'
            values = {name: _evaluate(v, configurations) for name, v in entry.items()}
            path.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
            files.append(str(path))
        else:
            files.append(_evaluate(entry, configurations))
    return files


def _start(context, node_name, parameters, configurations, folder):
    files = _params_files(parameters, configurations, folder)
    args = ['--ros-args'] + [a for f in files for a in ('--params-file', f)]
    return NODE_CLASSES[node_name](context=context, cli_args=args)


def test_every_passage_argument_is_declared_with_a_description(launch_file):
    declared, _, _ = _launch(launch_file)
    for name in PASSAGE:
        assert declared[name]['default_value'] == '', name
        description = declared[name]['description']
        assert description.endswith("; '' for the params file's value"), name
        assert len(description) > 30, name
    assert 'km/h' in declared['speed_kmh']['description']
    assert '[s]' in declared['interval_s']['description']


def test_given_arguments_come_after_the_params_file_omitted_ones_are_absent(launch_file):
    _, nodes, configurations = _launch(launch_file, train='HSLM-A2', speed_kmh='220')
    train = nodes['train_publisher']['parameters']
    assert _evaluate(train[0], configurations) == str(PARAMS_FILE)
    assert train[-1] == {'train': 'HSLM-A2', 'speed_kmh': 220.0}   # last: it wins
    assert type(train[-1]['speed_kmh']) is float                   # rclpy: 220 is no double
    for name in ('bridge_simulator', 'compliance_monitor', 'mcap_recorder'):
        entries = nodes[name]['parameters']
        assert not any(set(e) & set(PASSAGE) for e in entries if isinstance(e, dict)), name
    # nothing given: no passage parameter anywhere, the params file decides
    _, nodes, _ = _launch(launch_file)
    for name, kwargs in nodes.items():
        assert not any(set(e) & set(PASSAGE) for e in kwargs['parameters']
                       if isinstance(e, dict)), name


def test_each_argument_reaches_its_nodes_typed(launch_file):
    given = {'train': 'HSLM-A2', 'speed_kmh': '218.9', 'passages': '3', 'interval_s': '5',
             'scenario_file': 'bridge_2.yaml'}
    _, nodes, _ = _launch(launch_file, **given)
    for name, targets in PASSAGE.items():
        for node_name in ('train_publisher', 'bridge_simulator', 'compliance_monitor'):
            last = nodes[node_name]['parameters'][-1]
            assert (name in last) == (node_name in targets.split()), (name, node_name)
    assert nodes['train_publisher']['parameters'][-1] == {
        'train': 'HSLM-A2', 'speed_kmh': 218.9, 'passages': 3, 'interval_s': 5.0}
    assert nodes['bridge_simulator']['parameters'][-1] == {'scenario_file': 'bridge_2.yaml'}
    assert nodes['compliance_monitor']['parameters'][-1] == {'scenario_file': 'bridge_2.yaml'}


@pytest.mark.parametrize('name, text, rule', [
    ('speed_kmh', 'fast', 'a finite number'), ('speed_kmh', 'nan', 'a finite number'),
    ('passages', '2.5', 'a whole number'), ('interval_s', 'inf', 'a finite number')])
def test_a_bad_value_stops_the_launch_with_one_line_naming_it(launch_file, name, text, rule):
    with pytest.raises(ValueError) as error:
        _launch(launch_file, **{name: text})
    assert str(error.value) == f'launch argument {name}:={text!r} must be {rule}'


@pytest.mark.ros
def test_the_nodes_take_the_given_values_over_the_params_file(launch_file, context, tmp_path):
    given = {'train': 'HSLM-A2', 'speed_kmh': '220', 'passages': '4', 'interval_s': '7.5',
             'scenario_file': 'bridge_2.yaml'}
    _, nodes, configurations = _launch(launch_file, **given)
    params = yaml.safe_load(PARAMS_FILE.read_text())
    started = {}
    try:
        for node_name in NODE_CLASSES:
            started[node_name] = _start(context, node_name, nodes[node_name]['parameters'],
                                        configurations, tmp_path / node_name)
        train = started['train_publisher']
        simulator, monitor = started['bridge_simulator'], started['compliance_monitor']
        assert train.get_parameter('train').value == 'HSLM-A2'
        assert train.get_parameter('speed_kmh').value == 220.0
        assert train.get_parameter('passages').value == 4
        assert train.get_parameter('interval_s').value == 7.5
        (hslm, speed_m_per_s), = train._schedule       # converted once, from km/h
        assert hslm.name == 'HSLM-A2' and speed_m_per_s == kmh_to_m_per_s(220.0)
        # the params file still gives the rest
        assert train.get_parameter('start_delay_s').value == (
            params['train_publisher']['ros__parameters']['start_delay_s'])
        assert simulator.get_parameter('scenario_file').value == 'bridge_2.yaml'
        assert simulator.scenario.bridge.name == 'paper_bridge_2'
        bridge_2 = load_scenario(ROOT / 'config' / 'bridge_2.yaml').bridge
        assert math.isclose(monitor.get_parameter('span_m').value, bridge_2.span_m)
    finally:
        for node in started.values():
            node.destroy_node()


@pytest.mark.ros
def test_omitted_arguments_leave_the_params_file_values(launch_file, context, tmp_path):
    _, nodes, configurations = _launch(launch_file)
    params = yaml.safe_load(PARAMS_FILE.read_text())
    train = _start(context, 'train_publisher', nodes['train_publisher']['parameters'],
                   configurations, tmp_path)
    try:
        for name in ('train', 'speed_kmh', 'passages', 'interval_s'):
            assert train.get_parameter(name).value == (
                params['train_publisher']['ros__parameters'][name]), name
    finally:
        train.destroy_node()
