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
The one YAML reader of the project: scenarios, train files and the files the nodes read.

PyYAML's safe loader, with four changes so that what runs is what was written:

- numbers as YAML 1.2 reads them: ``2.152e6`` and ``1e5`` are floats (YAML 1.1, PyYAML's
  default, wants a dot and a signed exponent and reads them as strings);
- duplicate keys are an error (YAML 1.1 keeps the last one silently);
- aliases may not expand the document beyond :data:`MAX_NODES` nodes, nor refer to themselves
  (a few hundred bytes of nested aliases otherwise expand to gigabytes);
- files larger than :data:`MAX_BYTES` are refused before parsing.

Every error is a ``ValueError`` of one line naming the file (and the line and column), with
values shortened by :func:`short` so that no document or huge value reaches a log.
:func:`check_keys` refuses unknown keys and names the nearest valid one.
"""

from __future__ import annotations

import difflib
from pathlib import Path
import re
from typing import Any, Collection, Mapping

import yaml

from .plausibility import short

MAX_BYTES = 1 << 20        # 1 MiB: a 1000-axle train file is about 50 kB
MAX_NODES = 100_000        # scalars, lists and mappings after alias expansion

# YAML 1.2 core schema floats (https://yaml.org/spec/1.2.2/#1032-tag-resolution), tried after
# PyYAML's own int and float resolvers.
_FLOAT_1_2 = re.compile(r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
                            |[-+]?\.(?:inf|Inf|INF)
                            |\.(?:nan|NaN|NAN))$""", re.X)


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats (the resolver table is copied, SafeLoader is unchanged)."""


_Loader.add_implicit_resolver('tag:yaml.org,2002:float', _FLOAT_1_2,
                              list('-+.0123456789'))


def load_yaml(path: str | Path, what: str = 'file') -> Any:
    """
    Read and parse one YAML file.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What it is, for the messages: ``'scenario file'``, ``'train file'``.

    Raises
    ------
    ValueError
        One line: missing or unreadable file (with the OS reason), too large, not UTF-8, not
        valid YAML (line and column), duplicate key, aliases expanding beyond the bound.

    """
    file = Path(path)
    label = f'{what} {str(file)!r}'
    if not file.is_file():
        raise ValueError(f'{label} does not exist')
    try:
        with file.open('rb') as stream:
            raw = stream.read(MAX_BYTES + 1)
    except OSError as error:
        raise ValueError(f'{label} cannot be read: {error.strerror or error}') from None
    if len(raw) > MAX_BYTES:
        raise ValueError(f'{label} is larger than {MAX_BYTES} bytes')
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as error:
        raise ValueError(f'{label} is not UTF-8 text (byte {error.start})') from None
    return parse_yaml(text, label)


def parse_yaml(text: str, label: str = 'document') -> Any:
    """Parse YAML text with the rules of :func:`load_yaml` (``label`` names it in errors)."""
    try:
        # the reader checks every character when it is built: a control character fails here
        loader = _Loader(text)
    except yaml.reader.ReaderError as error:
        raise ValueError(f'{label} is not valid YAML: {_reader_error(text, error)}') from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_node(node, label)
        return loader.construct_document(node)
    except yaml.MarkedYAMLError as error:
        raise ValueError(f'{label} is not valid YAML: {_describe(error)}') from None
    except yaml.reader.ReaderError as error:
        raise ValueError(f'{label} is not valid YAML: {_reader_error(text, error)}') from None
    except yaml.YAMLError as error:
        raise ValueError(f'{label} is not valid YAML: {_one_line(str(error))}') from None
    except RecursionError:
        raise ValueError(f'{label} is nested too deeply') from None
    finally:
        loader.dispose()


def _reader_error(text: str, error: 'yaml.reader.ReaderError') -> str:
    """Describe a character YAML does not allow (a control character), with its line and column."""
    before = text[:error.position]
    line, column = before.count('\n') + 1, error.position - (before.rfind('\n') + 1) + 1
    character = error.character if isinstance(error.character, int) else ord(error.character)
    return (f'control or special character U+{character:04X} at line {line}, column {column} '
            '(not allowed in YAML)')


def check_keys(mapping: Mapping[Any, Any], allowed: Collection[str], where: str,
               source: str) -> None:
    """
    Refuse a key of ``mapping`` not in ``allowed``, naming it and the nearest valid key.

    ``where`` is the dotted path of the mapping in the document (``'solver'``, ``''`` for the
    top level); ``source`` the file.

    """
    names = sorted(allowed)
    for key in mapping:
        if key in allowed:
            continue
        near = difflib.get_close_matches(str(key), names, n=1)
        hint = f'did you mean {near[0]!r}?' if near else f'expected one of {", ".join(names)}'
        dotted = f'{where}.{key}' if where else str(key)
        raise ValueError(f'{source}: unknown key {short(dotted)} ({hint})')


def _describe(error: yaml.MarkedYAMLError) -> str:
    problem = _one_line(error.problem or error.context or 'syntax error')
    mark = error.problem_mark or error.context_mark
    where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark is not None else ''
    return f'{problem}{where}'


def _one_line(text: str) -> str:
    flat = ' '.join(text.split())
    return flat if len(flat) <= 200 else flat[:200] + '...'


def _check_node(root: yaml.Node, label: str) -> None:
    """Check the node: expanded size within MAX_NODES, no alias cycle, no duplicate key."""
    sizes: dict[int, int] = {}
    active: set[int] = set()

    def size(node: yaml.Node) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in active:
            raise ValueError(
                f'{label}: an alias refers to itself (line {node.start_mark.line + 1})')
        active.add(key)
        total = 1
        if isinstance(node, yaml.SequenceNode):
            for child in node.value:
                total += size(child)
                _bound(total, node, label)
        elif isinstance(node, yaml.MappingNode):
            seen: dict[tuple[str, str], int] = {}
            for key_node, value_node in node.value:
                if isinstance(key_node, yaml.ScalarNode) and key_node.tag != \
                        'tag:yaml.org,2002:merge':
                    ident = (key_node.tag, key_node.value)
                    if ident in seen:
                        raise ValueError(
                            f'{label}: duplicate key {short(key_node.value)} at line '
                            f'{key_node.start_mark.line + 1} (first at line {seen[ident]})')
                    seen[ident] = key_node.start_mark.line + 1
                total += size(key_node) + size(value_node)
                _bound(total, node, label)
        active.discard(key)
        sizes[key] = total
        return total

    size(root)


def _bound(total: int, node: yaml.Node, label: str) -> None:
    if total > MAX_NODES:
        raise ValueError(f'{label}: aliases expand the document beyond {MAX_NODES} nodes '
                         f'(at line {node.start_mark.line + 1})')


__all__ = ['MAX_BYTES', 'MAX_NODES', 'check_keys', 'load_yaml', 'parse_yaml', 'short']
