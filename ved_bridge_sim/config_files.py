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
Where a configuration file named on a command line or in a parameter is looked for (no ROS).

One rule for the ``ved-bridge`` commands and the nodes: the path itself when it is a file,
else a file of that name in the package's ``config/`` directory. ``--bridge bridge_1.yaml``
and ``scenario_file:=bridge_1.yaml`` thus name the same file from any working directory.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE = 'ved_bridge_sim'
CONFIG_SUFFIXES = ('.yaml', '.yml', '.csv')


def config_dir() -> Path:
    """
    Return the package's config directory: the installed share directory, else the source tree's.

    The editable install of the venv installs no data files, so the repository's ``config/``
    (next to the package) is the fallback.

    """
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory(PACKAGE)) / 'config'
        if share.is_dir():
            return share
    except (ImportError, LookupError, OSError, ValueError):
        pass
    return Path(__file__).resolve().parents[1] / 'config'


def resolve_config_file(name_or_path: str, what: str = 'file') -> Path:
    """Return an existing file: the path itself, else a file of that name in :func:`config_dir`."""
    path = Path(name_or_path).expanduser()
    if path.is_file():
        return path
    candidate = config_dir() / name_or_path
    if not path.is_absolute() and candidate.is_file():
        return candidate
    raise ValueError(f'{what} {name_or_path!r} not found (nor in {str(config_dir())!r})')


__all__ = ['config_dir', 'resolve_config_file']
