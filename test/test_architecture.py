"""
The layers of docs/ARCHITECTURE.md, read from the source: who may import whom.

Imports are read with ``ast`` from every module of the package (function-level imports
included), relative imports resolved, and followed through the package, so a forbidden import
fails here whether it is written in the module or in one it imports.
"""

import ast
from pathlib import Path
import sys

import pytest

from ved_bridge_sim.contract import axle_name, split_axle_name
from ved_bridge_sim import contract
from ved_bridge_sim.live import monitor
from ved_bridge_sim.live import simulator as live_simulator
from ved_bridge_sim.nodes import bridge_simulator, compliance_monitor, topics
from ved_bridge_sim.recording import suite

PACKAGE = Path(contract.__file__).resolve().parents[1]
NAME = PACKAGE.name

# Internal imports each layer may make (a layer may always import itself). cli and demo sit on
# top and may import anything.
ALLOWED = {
    'contract': {'physics'},
    'config_files': set(),
    'provenance': set(),
    'physics': set(),
    'live': {'contract', 'physics'},
    'analysis': {'contract', 'config_files', 'physics', 'twin', 'study', 'recording'},
    'twin': {'contract', 'config_files', 'physics', 'live'},
    'study': {'contract', 'config_files', 'physics', 'provenance'},
    'nodes': {'config_files', 'contract', 'physics', 'live', 'twin'},
    'recording': {'contract', 'physics', 'nodes.params', 'provenance'},
}
# One module beyond its layer's rule: the Foxglove server serves the recorder's schemas (the
# same ros2msg text and type hashes), from recording/schemas.py (standard library only).
MODULE_ALLOWED = {'nodes.foxglove_server': {'recording.schemas'}}
# The recording modules that are ROS nodes (or their rclpy adapters); the others (writer,
# reader, recover, report, suite, qos, schemas) must work without ROS.
RECORDING_ROS_MODULES = {'recording.recorder_node', 'recording.player_node',
                         'recording.rclpy_qos', 'recording.parameters'}
# ament_index_python is plain Python (no ROS runtime): config_files asks it, when installed,
# where the package's share directory is.
ROS_PACKAGES = {'rclpy', 'rcl_interfaces', 'builtin_interfaces', 'rosgraph_msgs',
                'rosidl_runtime_py', 'rosbag2_py'}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE).with_suffix('').parts
    if parts[-1] == '__init__':
        parts = parts[:-1]
    return '.'.join(parts)


def _read_imports() -> dict[str, tuple[set[str], set[str]]]:
    """Module (relative to the package) -> (internal modules, external top-level packages)."""
    modules = {_module_name(p): p for p in PACKAGE.rglob('*.py')}
    result = {}
    for name, path in modules.items():
        package = name if path.name == '__init__.py' else name.rpartition('.')[0]
        internal, external = set(), set()

        def add(target: str) -> None:
            if target == NAME or target.startswith(NAME + '.'):
                internal.add(target[len(NAME) + 1:])
            else:
                external.add(target.split('.')[0])

        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    add(alias.name)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = [NAME] + [p for p in package.split('.') if p]
                    base = base[:len(base) - (node.level - 1)]
                    target = '.'.join(base + ([node.module] if node.module else []))
                else:
                    target = node.module
                add(target)
                for alias in node.names:  # from package import module
                    candidate = f'{target}.{alias.name}'[len(NAME) + 1:]
                    if candidate in modules:
                        internal.add(candidate)
        internal.discard('')
        result[name] = (internal, external - {'__future__'})
    return result


IMPORTS = _read_imports()


def _closure(name: str) -> set[str]:
    """The package modules ``name`` imports, directly or through others (with itself)."""
    seen, todo = set(), [name]
    while todo:
        current = todo.pop()
        if current in seen or current not in IMPORTS:
            continue
        seen.add(current)
        todo.extend(IMPORTS[current][0])
    for module in list(seen):  # importing a.b.c runs a/__init__ and a/b/__init__
        parts = module.split('.')
        seen.update('.'.join(parts[:k]) for k in range(1, len(parts)))
    return seen


def _external(name: str) -> dict[str, str]:
    """External package -> the package module that imports it, over the closure of ``name``."""
    found = {}
    for module in sorted(_closure(name)):
        for package in IMPORTS.get(module, ((), ()))[1]:
            found.setdefault(package, module)
    return found


def _is_ros(package: str) -> bool:
    return package in ROS_PACKAGES or package.endswith(('_msgs', '_srvs', '_interfaces'))


def _layer(name: str) -> str:
    return name.split('.')[0]


def test_the_import_reader_sees_the_package():
    assert 'contract.layouts' in IMPORTS['nodes.conversions'][0]
    assert 'rclpy' in IMPORTS['nodes.topics'][1]
    assert 'contract' in IMPORTS['recording.suite'][0]  # from .. import contract


@pytest.mark.parametrize('name', sorted(n for n in IMPORTS if _layer(n) in ALLOWED))
def test_layers_import_only_below_them(name):
    layer = _layer(name)
    allowed = ALLOWED[layer] | {layer} | MODULE_ALLOWED.get(name, set())
    for target in IMPORTS[name][0]:
        ok = any(target == a or target.startswith(a + '.') for a in allowed)
        assert ok, f'{name} imports {target}: {layer} may import only {sorted(allowed)}'


@pytest.mark.parametrize('name', sorted(
    n for n in IMPORTS if _layer(n) in ('contract', 'config_files', 'provenance', 'physics',
                                        'live', 'analysis', 'twin', 'study')
    or (_layer(n) == 'recording' and n not in RECORDING_ROS_MODULES)))
def test_ros_free_modules_import_no_ros(name):
    ros = {p: m for p, m in _external(name).items() if _is_ros(p)}
    assert not ros, f'{name} imports ROS packages {ros} (package -> the module importing it)'


@pytest.mark.parametrize('name', sorted(
    n for n in IMPORTS if _layer(n) in ('contract', 'physics', 'live', 'nodes', 'twin')))
def test_models_and_nodes_import_no_matplotlib(name):
    found = _external(name)
    assert 'matplotlib' not in found, f'{name} imports matplotlib via {found["matplotlib"]}'


@pytest.mark.parametrize('name', sorted(
    n for n in IMPORTS if _layer(n) == 'study' and n != 'study.report'))
def test_study_imports_matplotlib_only_in_its_report(name):
    found = _external(name)
    assert 'matplotlib' not in found, f'{name} imports matplotlib via {found["matplotlib"]}'


def test_contract_is_standard_library_only():
    assert IMPORTS['contract'] == (set(), {'dataclasses', 'typing'})


def test_provenance_is_standard_library_only():
    internal, external = IMPORTS['provenance']
    assert not internal and external and external <= set(sys.stdlib_module_names), external


# ----------------------------------------------------------------- the contract, in step

def test_recording_reads_the_contract():
    assert suite.TOPIC_TYPES == {t.name: t.type_name for t in contract.ALL_TOPICS}
    assert suite.TOPIC_QOS == {t.name: t.qos for t in contract.ALL_TOPICS}


def test_node_topics_match_the_contract():
    # nodes/topics.py builds its rclpy profiles from the contract's plain ones
    assert [t.name for t in topics.ALL_TOPICS] == [t.name for t in contract.ALL_TOPICS]
    for ours, theirs in zip(contract.ALL_TOPICS, topics.ALL_TOPICS):
        module = theirs.msg_type.__module__.split('.')[0]
        assert ours.type_name == f'{module}/msg/{theirs.msg_type.__name__}'
        assert ours.qos.depth == theirs.qos.depth
        assert ours.qos.history == theirs.qos.history.name.lower()
        assert ours.qos.reliability == theirs.qos.reliability.name.lower()
        assert ours.qos.durability == theirs.qos.durability.name.lower()
    assert (topics.ENTRANCE_FRAME, topics.MIDSPAN_FRAME) == (
        contract.ENTRANCE_FRAME, contract.MIDSPAN_FRAME)
    assert (topics.STREAM_DEPTH, topics.DIAGNOSTICS_DEPTH) == (
        contract.STREAM_DEPTH, contract.DIAGNOSTICS_DEPTH)


def test_node_keys_match_the_contract():
    # nodes/conversions.py and live/monitor.py import them from the contract; the simulator
    # writes the counters the report reads under the contract's keys
    for name in ('NS_PER_S', 'AXLE_SEPARATOR', 'PEAK_KEYS', 'VERDICT_KEYS', 'PEAK_SOURCE_KEY',
                 'AXLES_SEEN_KEY', 'AXLES_EXPECTED_KEY', 'COMPLETE_KEY',
                 'INCOMPLETE_REASON_KEY', 'REJECTED_SAMPLES_KEY', 'PEAKS_STATUS_NAME',
                 'VERDICT_STATUS_NAME'):
        assert hasattr(contract, name), name
    assert monitor.NS_PER_S == contract.NS_PER_S
    assert monitor.RULE_KEYS == contract.MONITOR_RULE_KEYS
    assert compliance_monitor.STATUS_NAME == contract.MONITOR_STATUS_NAME
    assert bridge_simulator.STATUS_NAME == contract.SIMULATOR_STATUS_NAME
    source = Path(live_simulator.__file__).read_text()
    for key in (contract.SAMPLES_PUBLISHED_KEY,) + contract.SIMULATOR_EVENT_KEYS:
        assert f"('{key}'," in source, key
    assert axle_name('HSLM-A1', 3) == contract.axle_name('HSLM-A1', 3)
    assert contract.split_axle_name('a/axle_b/axle_2') == split_axle_name(
        'a/axle_b/axle_2') == ('a/axle_b', 2)
