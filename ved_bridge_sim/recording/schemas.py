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

r"""
ROS 2 message schemas for MCAP, from the installed ``.msg`` files (no rclpy import).

A schema is ``pkg/msg/Type`` with encoding ``ros2msg`` and, as data, the type's ``.msg`` text
followed, for every nested type, by a line of 80 ``=``, a line ``MSG: pkg/Type`` and that
type's text: the concatenated definition rosbag2 and Foxglove read. The text is byte for byte
what rosbag2 Jazzy writes (rosbag2_cpp ``LocalMessageDefinitionSource::get_full_text``): each
type's dependencies in sorted order (rosbag2 keeps them in a ``std::set``), depth first, each
type once where it is first reached, the ``.msg`` files' text as they are (no newline added
or removed) and ``"\n"`` before each delimiter. The type hash (``RIHS01_...``) comes from the
``.json`` file next to the ``.msg``.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import json
import os
from pathlib import Path
import re
import sys
from typing import Optional

from .errors import SchemaError  # noqa: F401

DELIMITER = '=' * 80
PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring', 'time', 'duration',
})
_ARRAY = re.compile(r'\[[^\]]*\]$')
_BOUND = re.compile(r'<=\d+$')


@dataclass(frozen=True)
class MessageSchema:
    """The MCAP schema of one ROS 2 message type."""

    name: str
    encoding: str
    data: bytes
    type_hash: str


def split_type_name(type_name: str) -> tuple[str, str]:
    """``'sensor_msgs/msg/Imu'`` (or ``'sensor_msgs/Imu'``) -> ``('sensor_msgs', 'Imu')``."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg' and all(parts):
        return parts[0], parts[2]
    if len(parts) == 2 and all(parts):
        return parts[0], parts[1]
    raise SchemaError(f'not a ROS 2 message type name: {type_name!r} (expected pkg/msg/Type)')


def share_directories() -> list[Path]:
    """Install prefixes' ``share`` folders: AMENT_PREFIX_PATH, then this interpreter's prefix."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes += [sys.prefix, sys.base_prefix, '/opt/ros/jazzy']
    seen: list[Path] = []
    for prefix in prefixes:
        share = Path(prefix) / 'share'
        if share.is_dir() and share not in seen:
            seen.append(share)
    return seen


@functools.lru_cache(maxsize=None)
def _msg_file(package: str, type_short: str, suffix: str) -> Path:
    for share in share_directories():
        candidate = share / package / 'msg' / f'{type_short}{suffix}'
        if candidate.is_file():
            return candidate
    raise SchemaError(f'no {package}/msg/{type_short}{suffix} under '
                      f'{[str(s) for s in share_directories()]} (is the package installed?)')


def _field_types(package: str, text: str) -> list[str]:
    """Nested (non-primitive) types used by the fields of a .msg text, as ``pkg/Type``."""
    nested = []
    for raw_line in text.splitlines():
        line = raw_line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2 or '=' in tokens[1] or '=' in tokens[0]:
            continue  # a constant (TYPE NAME=VALUE) or not a field
        field_type = _BOUND.sub('', _ARRAY.sub('', tokens[0]))
        if field_type in PRIMITIVE_TYPES:
            continue
        if field_type == 'Header':
            nested.append('std_msgs/Header')
        elif '/' in field_type:
            pkg, short = split_type_name(field_type)
            nested.append(f'{pkg}/{short}')
        else:
            nested.append(f'{package}/{field_type}')
    return nested


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """Concatenate the ``ros2msg`` definition of a type and all its nested types (rosbag2's)."""
    package, short = split_type_name(type_name)
    seen: set[str] = set()

    def text_with_dependencies(pkg: str, text: str) -> str:
        result = text
        for nested in sorted(set(_field_types(pkg, text))):   # rosbag2's std::set order
            if nested in seen:
                continue
            seen.add(nested)
            nested_pkg, nested_short = split_type_name(nested)
            nested_text = _msg_text(nested_pkg, nested_short)
            result += f'\n{DELIMITER}\nMSG: {nested}\n'
            result += text_with_dependencies(nested_pkg, nested_text)
        return result

    return text_with_dependencies(package, _msg_text(package, short))


def _msg_text(package: str, type_short: str) -> str:
    """Return a ``.msg`` file's text as stored (bytes decoded, line endings not translated)."""
    return _msg_file(package, type_short, '.msg').read_bytes().decode('utf-8')


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """Return the ``RIHS01_...`` hash of a type, from its ``.json`` type description."""
    package, short = split_type_name(type_name)
    try:
        data = json.loads(_msg_file(package, short, '.json').read_text())
    except (OSError, ValueError) as err:
        raise SchemaError(f'cannot read the type description of {type_name}: {err}') from None
    full_name = f'{package}/msg/{short}'
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == full_name:
            return str(entry['hash_string'])
    raise SchemaError(f'no hash for {full_name} in its type description')


def message_schema(type_name: str, hash_override: Optional[str] = None) -> MessageSchema:
    """Get the schema record content for a type (``hash_override``: a hash the graph reported)."""
    package, short = split_type_name(type_name)
    full_name = f'{package}/msg/{short}'
    return MessageSchema(full_name, 'ros2msg', message_definition(full_name).encode(),
                         hash_override or type_hash(full_name))
