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
Where a result came from, with the standard library only.

The package's code and its git state, the versions of the libraries, a stable hash of a
configuration.

Shared by the recorder's provenance record (``recording/run_provenance.py``) and the fleet study's
Parquet files (``study/case_provenance.py``).
"""

from __future__ import annotations

import hashlib
from importlib import metadata
import json
from pathlib import Path
import shutil
import subprocess
from typing import Any, Iterable

PACKAGE_DIR = Path(__file__).resolve().parent  # the ved_bridge_sim folder


def package_sources_sha256(package_dir: Path = PACKAGE_DIR) -> str:
    """
    SHA-256 (hex) over the package's ``.py`` files.

    Each file as its path relative to the package (POSIX), a NUL byte, its bytes, a NUL byte,
    in sorted path order.

    Parameters
    ----------
    package_dir : Path
        The package folder (default this package's).

    Returns
    -------
    str
        64 hex characters.

    """
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob('*.py')):
        digest.update(path.relative_to(package_dir).as_posix().encode() + b'\0')
        digest.update(path.read_bytes() + b'\0')
    return digest.hexdigest()


def git_state(directory: Path = PACKAGE_DIR) -> tuple[str, str]:
    """
    Return the git commit of the work tree holding ``directory`` and whether it has changes there.

    Parameters
    ----------
    directory : Path
        A folder (default the package's); only changes under it count as dirty.

    Returns
    -------
    tuple of str
        (``git rev-parse HEAD``, ``'true'`` / ``'false'``: ``git status --porcelain`` lists
        something under ``directory``); both ``''`` when git is absent or ``directory`` is not
        in a git work tree.

    """
    commit = dirty = ''
    if shutil.which('git'):
        try:
            done = subprocess.run(['git', '-C', str(directory), 'rev-parse', 'HEAD'],
                                  capture_output=True, text=True, timeout=5)
            if done.returncode == 0:
                commit = done.stdout.strip()
                status = subprocess.run(
                    ['git', '-C', str(directory), 'status', '--porcelain', '--', '.'],
                    capture_output=True, text=True, timeout=5)
                dirty = 'true' if status.stdout.strip() else 'false'
        except (OSError, subprocess.SubprocessError):
            pass
    return commit, dirty


def source_revision() -> dict[str, str]:
    """
    Return what code ran: ``package_sources_sha256``, ``git_commit`` and ``git_dirty``.

    See :func:`package_sources_sha256` and :func:`git_state` (the package's folder).

    """
    commit, dirty = git_state(PACKAGE_DIR)
    return {'package_sources_sha256': package_sources_sha256(PACKAGE_DIR), 'git_commit': commit,
            'git_dirty': dirty}


def distribution_versions(names: Iterable[str]) -> dict[str, str]:
    """
    ``<name>_version`` (``-`` read as ``_``) of each installed distribution, '' if not installed.

    Parameters
    ----------
    names : iterable of str
        Distribution names as pip knows them (``numpy``, ``mcap-ros2-support``).

    """
    out = {}
    for name in names:
        try:
            version = metadata.version(name)
        except metadata.PackageNotFoundError:
            version = ''
        out[f'{name.replace("-", "_")}_version'] = version
    return out


def canonical_json(value: Any) -> str:
    """Write a JSON value as text with sorted keys and no spaces (``default=str``)."""
    return json.dumps(value, sort_keys=True, separators=(',', ':'), default=str)


def canonical_sha256(value: Any) -> str:
    """SHA-256 (hex) of :func:`canonical_json` (a stable hash of a configuration)."""
    return hashlib.sha256(canonical_json(value).encode()).hexdigest()


__all__ = ['canonical_json', 'canonical_sha256', 'distribution_versions', 'git_state',
           'PACKAGE_DIR', 'package_sources_sha256', 'source_revision']
