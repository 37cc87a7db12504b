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
The layers of docs/ARCHITECTURE.md, checked on the source: who may import whom.

:func:`check_package` reads every module of a package directory with ``ast`` (imports at any
level of a function included, literal dynamic imports followed) and returns what breaks the
rules below: a module in no layer, an arrow from a layer up to a higher one (or across to one
of its level it may not import), a ROS or matplotlib import where the rules do not allow one,
a dynamic import whose argument is not a literal, an import cycle between modules and a module
basename used twice. The rules are the tables of docs/ARCHITECTURE.md (a test holds the two
equal); the checker runs on the package and on copies of it with one violation planted each.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path
import re
import shutil
import sys
from typing import Iterable, Optional

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'ved_bridge_sim'
DOC = ROOT / 'docs' / 'ARCHITECTURE.md'


@dataclass(frozen=True)
class Layer:
    """
    One layer: its modules, what beside the layers below it it may import, what it may use.

    ``modules`` are module names relative to the package (``'cli'``) or folders (``'physics/'``:
    the folder's package and every module in it). A layer may import itself and every layer of a
    lower ``level``; of its own level only the layers in ``also``. ``ros`` and ``matplotlib``
    say where those may be imported: ``('*',)`` the whole layer, else the modules named. A
    ``standard_library_only`` layer imports no other package (but those EXTERNAL_ALLOWED names).

    """

    level: int
    name: str
    modules: tuple[str, ...]
    also: tuple[str, ...] = ()
    ros: tuple[str, ...] = ()
    matplotlib: tuple[str, ...] = ()
    standard_library_only: bool = False


# bottom to top: docs/ARCHITECTURE.md's table "Layers" (test_the_doc_shows_the_rules_checked)
LAYERS = (
    Layer(0, 'base', ('__init__', 'config_files', 'provenance'), standard_library_only=True),
    Layer(1, 'physics', ('physics/',)),
    Layer(2, 'contract', ('contract', 'contract/')),
    Layer(3, 'live', ('live/',)),
    Layer(3, 'twin', ('twin/',)),
    Layer(3, 'study', ('study/',), matplotlib=('study.study_report',)),
    Layer(3, 'recording', ('recording/',),
          matplotlib=('recording.report_plots', 'recording.twin_summary')),
    Layer(4, 'analysis', ('analysis/',), matplotlib=('analysis.plots',)),
    Layer(4, 'nodes', ('nodes/',), ros=('*',)),
    Layer(5, 'top', ('cli', 'demo', 'demo_twin', '__main__'), matplotlib=('demo',)),
)
# external packages a module may import beyond its layer's rule (docs/ARCHITECTURE.md's table
# "Finer rules")
EXTERNAL_ALLOWED = {'config_files': ('ament_index_python',)}
# dynamic imports whose argument is not a literal, by module, with the reason
DYNAMIC_ALLOWED = {
    'cli': 'subcommands imported lazily by their module path, from the SUBCOMMANDS table',
    'nodes.rclpy_qos': "a recorded type's message class by its package name (ROS messages)",
}
ROS_PACKAGES = ('rclpy', 'rcl_interfaces', 'rcutils', 'rmw', 'rosidl', 'rosbag2', 'rosgraph_msgs',
                'launch', 'launch_ros', 'ament_index_python', 'rpyutils', 'tf2')
ROS_SUFFIXES = ('_msgs', '_srvs', '_interfaces')
# calls that import a module by name (their first argument; spec_from_file_location's is the
# module name it gives the file)
DYNAMIC_CALLS = ('import_module', '__import__', 'spec_from_file_location')


def is_ros(package: str) -> bool:
    """Tell whether a package is ROS 2 Python (the runtime, its messages, its tooling)."""
    return (package in ROS_PACKAGES or package.startswith(('rosidl', 'rosbag2', 'rclpy'))
            or package.endswith(ROS_SUFFIXES))


@dataclass(frozen=True)
class Violation:
    """One broken rule: its kind, the module it is in, and what it is."""

    # 'no layer', 'arrow up', 'arrow across', 'ros', 'matplotlib', 'external',
    # 'dynamic import', 'cycle' or 'duplicate name'
    kind: str
    module: str
    detail: str

    def __str__(self) -> str:
        return f'{self.kind}: {self.module}: {self.detail}'


@dataclass
class Module:
    """What one module imports: package modules (with the line) and external packages."""

    path: Path
    internal: dict[str, int]
    external: dict[str, int]
    dynamic: list[tuple[int, str]]       # non-literal dynamic imports: (line, source text)


def module_names(package_dir: Path) -> dict[str, Path]:
    """Map each module name relative to the package ('' for its __init__) to its file."""
    names = {}
    for path in sorted(package_dir.rglob('*.py')):
        parts = path.relative_to(package_dir).with_suffix('').parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        names['.'.join(parts)] = path
    return names


def _call_name(func: ast.expr) -> str:
    if isinstance(func, ast.Attribute):
        return func.attr
    return func.id if isinstance(func, ast.Name) else ''


def read_imports(package_dir: Path) -> dict[str, Module]:
    """Every module's imports (relative ones resolved; ``from pkg import module`` too)."""
    top = package_dir.name
    names = module_names(package_dir)
    modules = {}
    for name, path in names.items():
        package = name if path.name == '__init__.py' else name.rpartition('.')[0]
        module = Module(path, {}, {}, [])

        def add(target: str, line: int, imported: Iterable[str] = ()) -> None:
            if not (target == top or target.startswith(top + '.')):
                if target != '__future__':
                    module.external.setdefault(target.split('.')[0], line)
                return
            inner = target[len(top) + 1:]
            imported = list(imported)
            submodules = [f'{inner}.{a}' if inner else a for a in imported]
            submodules = [s for s in submodules if s in names]   # from package import module
            for submodule in submodules:
                module.internal.setdefault(submodule, line)
            if len(submodules) < len(imported) or not imported:  # a module, or its names
                while inner and inner not in names:
                    inner = inner.rpartition('.')[0]
                module.internal.setdefault(inner, line)

        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    add(alias.name, node.lineno)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = [top] + [p for p in package.split('.') if p]
                    base = base[:len(base) - (node.level - 1)]
                    target = '.'.join(base + ([node.module] if node.module else []))
                else:
                    target = node.module
                add(target, node.lineno, [a.name for a in node.names])
            elif isinstance(node, ast.Call) and _call_name(node.func) in DYNAMIC_CALLS:
                argument = node.args[0] if node.args else None
                if isinstance(argument, ast.Constant) and isinstance(argument.value, str):
                    add(argument.value, node.lineno)
                else:
                    module.dynamic.append((node.lineno, ast.unparse(node)))
        module.internal.pop(name, None)
        modules[name] = module
    return modules


def layer_of(name: str, layers: tuple[Layer, ...] = LAYERS) -> Optional[Layer]:
    """Return the layer a module belongs to (None: in no layer)."""
    for layer in layers:
        for pattern in layer.modules:
            folder = pattern.rstrip('/')
            if name == pattern or (pattern.endswith('/') and (
                    name == folder or name.startswith(folder + '.'))):
                return layer
    return None


def _allows(rule: tuple[str, ...], name: str) -> bool:
    return '*' in rule or name in rule


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Find the strongly connected components of more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for successor in sorted(graph.get(node, ())):
            if successor not in index:
                visit(successor)
                low[node] = min(low[node], low[successor])
            elif successor in on_stack:
                low[node] = min(low[node], index[successor])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(components)


def check_package(package_dir: Path, layers: tuple[Layer, ...] = LAYERS) -> list[Violation]:
    """Every violation of the layer rules in the package at ``package_dir``."""
    modules = read_imports(package_dir)
    found = []
    for name, module in sorted(modules.items()):
        shown = name or '__init__'
        layer = layer_of(shown, layers)
        if layer is None:
            found.append(Violation('no layer', shown, f'{module.path.name} is in no layer'))
            continue
        for target, line in sorted(module.internal.items()):
            other = layer_of(target or '__init__', layers)
            if other is None or other is layer:
                continue
            if other.level > layer.level:
                found.append(Violation('arrow up', shown, f'line {line} imports {target} '
                                       f'({layer.name} -> {other.name}, a higher layer)'))
            elif other.level == layer.level and other.name not in layer.also:
                found.append(Violation('arrow across', shown, f'line {line} imports {target} '
                                       f'({layer.name} -> {other.name}, not allowed)'))
        for package, line in sorted(module.external.items()):
            if is_ros(package) and not (_allows(layer.ros, shown)
                                        or package in EXTERNAL_ALLOWED.get(shown, ())):
                found.append(Violation('ros', shown, f'line {line} imports {package} '
                                       f'(ROS outside the ROS layers)'))
            elif package == 'matplotlib' and not _allows(layer.matplotlib, shown):
                found.append(Violation('matplotlib', shown, f'line {line} imports matplotlib'))
            elif (layer.standard_library_only and not is_ros(package)
                  and package not in sys.stdlib_module_names
                  and package not in EXTERNAL_ALLOWED.get(shown, ())):
                found.append(Violation('external', shown, f'line {line} imports {package} '
                                       f'(standard library only)'))
        for line, text in module.dynamic:
            if shown not in DYNAMIC_ALLOWED:
                found.append(Violation('dynamic import', shown,
                                       f'line {line}: {text} (argument not a literal)'))
    graph = {name: set(m.internal) & set(modules) for name, m in modules.items()}
    for component in find_cycles(graph):
        found.append(Violation('cycle', component[0], ' <-> '.join(component)))
    basenames: dict[str, list[str]] = {}
    for name, path in module_names(package_dir).items():
        if path.name != '__init__.py':
            basenames.setdefault(path.name, []).append(name)
    for basename, names in sorted(basenames.items()):
        if len(names) > 1:
            found.append(Violation('duplicate name', names[0],
                                   f'{basename} is also {", ".join(names[1:])}'))
    return found


# ------------------------------------------------------------------------- the package itself

def test_the_package_keeps_its_layers():
    found = check_package(PACKAGE)
    assert not found, '\n'.join(map(str, found))


def test_the_import_reader_sees_the_package():
    modules = read_imports(PACKAGE)
    assert 'recording.suite' in modules['nodes.mcap_recorder'].internal   # from ..recording
    assert 'rclpy' in modules['nodes.topics'].external
    assert 'contract' in modules['recording.suite'].internal              # from .. import
    assert 'physics.kernels' in modules['physics.extrema'].internal
    assert modules['cli'].dynamic and modules['nodes.rclpy_qos'].dynamic
    assert '' in modules['recording.writer'].internal                     # __version__
    # a function-level import counts (identify reads a recording only when given one)
    assert 'recording.measured_topics' in modules['analysis.commands.identify_command'].internal
    assert 'matplotlib' in modules['analysis.plots'].external


def test_every_module_is_in_exactly_one_layer():
    for name in module_names(PACKAGE):
        name = name or '__init__'
        matches = [layer.name for layer in LAYERS if layer_of(name, (layer,)) is not None]
        assert len(matches) == 1, (name, matches)


def test_nothing_under_recording_imports_ros_or_the_nodes():
    for name, module in read_imports(PACKAGE).items():
        if layer_of(name) is not None and layer_of(name).name == 'recording':
            assert not [p for p in module.external if is_ros(p)], name
            assert not [t for t in module.internal if t.startswith('nodes')], name


# ------------------------------------------------------------------------------- the doc

def _doc_table(heading: str) -> list[list[str]]:
    """Read the rows of the first markdown table after ``heading`` in docs/ARCHITECTURE.md."""
    text = DOC.read_text()
    start = text.index(heading)
    rows = []
    for line in text[start:].splitlines()[1:]:
        if line.startswith('|'):
            rows.append([cell.strip() for cell in line.strip().strip('|').split('|')])
        elif rows:
            break
    assert rows and set(rows[1][0]) <= set('-: '), heading
    return rows[2:]


def _names(cell: str) -> tuple[str, ...]:
    """Return the backquoted names of a cell ('all of it' -> '*', nothing -> ())."""
    if cell.strip() == 'all of it':
        return ('*',)
    return tuple(re.findall(r'`([^`]+)`', cell))


def test_the_doc_shows_the_rules_checked():
    shown = tuple(Layer(int(level), name.strip('`'), _names(modules), _names(also),
                        _names(ros), _names(matplotlib), {'yes': True, '': False}[stdlib])
                  for level, name, modules, also, ros, matplotlib, stdlib in
                  _doc_table('### Layers (the rules test/test_architecture.py checks)'))
    assert shown == LAYERS
    finer = _doc_table('### Finer rules')
    assert {module.strip('`'): _names(rule) for module, rule, _ in finer
            if rule != 'dynamic import'} == EXTERNAL_ALLOWED
    assert {module.strip('`'): why for module, rule, why in finer
            if rule == 'dynamic import'} == DYNAMIC_ALLOWED


# ------------------------------------------------------------------- planted violations

@pytest.fixture
def planted(tmp_path):
    """Copy the package to plant one violation in (no caches)."""
    copy = tmp_path / PACKAGE.name
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns('__pycache__', '*.pyc'))
    assert check_package(copy) == []
    return copy


def _plant(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open('a') as stream:
        stream.write(text)


def _only(found: list[Violation]) -> Violation:
    assert len(found) == 1, '\n'.join(map(str, found))
    return found[0]


def test_planted_arrow_up_is_found(planted):
    # recording/errors.py imports nothing of the package: the arrow closes no cycle
    _plant(planted / 'physics' / 'units.py',
           '\n\ndef _late():\n    from ..recording import errors\n')
    found = _only(check_package(planted))
    assert (found.kind, found.module) == ('arrow up', 'physics.units')
    assert 'imports recording.errors (physics -> recording' in found.detail


def test_planted_arrow_across_is_found(planted):
    _plant(planted / 'analysis' / 'paper.py', '\nfrom ..nodes import topics  # noqa\n')
    found = _only(check_package(planted))
    assert (found.kind, found.module) == ('arrow across', 'analysis.paper')


def test_planted_ros_import_is_found(planted):
    _plant(planted / 'recording' / 'writer.py', '\nimport sensor_msgs.msg  # noqa\n')
    found = _only(check_package(planted))
    assert (found.kind, found.module) == ('ros', 'recording.writer')
    assert 'sensor_msgs' in found.detail


def test_planted_matplotlib_import_is_found(planted):
    _plant(planted / 'twin' / 'health.py', '\n\ndef _plot():\n    import matplotlib\n')
    found = _only(check_package(planted))
    assert (found.kind, found.module) == ('matplotlib', 'twin.health')


def test_planted_module_in_no_layer_is_found(planted):
    _plant(planted / 'extras' / '__init__.py', '')
    _plant(planted / 'loose.py', 'X = 1\n')
    found = check_package(planted)
    assert [(v.kind, v.module) for v in found] == [('no layer', 'extras'),
                                                   ('no layer', 'loose')]


def test_planted_non_literal_dynamic_import_is_found(planted):
    _plant(planted / 'live' / 'readiness.py',
           '\n\ndef _load(name):\n    import importlib\n'
           '    return importlib.import_module(name)\n')
    found = _only(check_package(planted))
    assert (found.kind, found.module) == ('dynamic import', 'live.readiness')
    assert 'importlib.import_module(name)' in found.detail


def test_planted_literal_dynamic_import_is_followed(planted):
    _plant(planted / 'physics' / 'units.py',
           "\n\ndef _late():\n    return __import__('ved_bridge_sim.recording.errors')\n")
    found = _only(check_package(planted))
    assert (found.kind, found.module) == ('arrow up', 'physics.units')
    assert 'recording.errors' in found.detail


def test_planted_cycle_is_found(planted):
    # twin/detectors.py is imported by twin/measured_csv.py; the way back closes a cycle
    _plant(planted / 'twin' / 'detectors.py',
           '\n\ndef _late():\n    from .measured_csv import MAGIC\n    return MAGIC\n')
    found = _only(check_package(planted))
    assert found.kind == 'cycle'
    assert found.detail == 'twin.detectors <-> twin.measured_csv'


def test_planted_duplicate_basename_is_found(planted):
    _plant(planted / 'study' / 'units.py', 'X = 1\n')
    found = _only(check_package(planted))
    assert (found.kind, found.module) == ('duplicate name', 'physics.units')
    assert found.detail == 'units.py is also study.units'


def test_planted_external_package_in_the_base_layer_is_found(planted):
    _plant(planted / 'provenance.py', '\nimport numpy  # noqa\n')
    found = _only(check_package(planted))
    assert (found.kind, found.module) == ('external', 'provenance')
