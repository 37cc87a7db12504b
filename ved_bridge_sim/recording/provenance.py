"""
Provenance of a recording, without ROS: what ran, where, from which code and configuration.

The recorder writes these in its ``ved_bridge_sim.provenance`` record (with the node's own
parameters), ``ved_bridge_sim.node_parameters`` records (hashed with :func:`canonical_sha256`)
and ``ved_bridge_sim.run_end``.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
from pathlib import Path
import platform
import shutil
import socket
import subprocess
import sys
import time
from typing import Any

from .. import __version__


def run_config_sha256(run_config: str, run_config_file_text: str) -> str:
    """
    SHA-256 (hex) of the run configuration: the UTF-8 bytes of the ``run_config`` text, one
    NUL byte, then the ``run_config_file``'s text (either may be empty).
    """
    return hashlib.sha256((run_config + '\0' + run_config_file_text).encode()).hexdigest()


PACKAGE_DIR = Path(__file__).resolve().parents[1]  # the ved_bridge_sim folder


def source_revision() -> dict[str, str]:
    """
    What code recorded: ``package_sources_sha256`` (SHA-256 over the package's ``.py`` files,
    each as its path relative to the package, a NUL byte, its bytes, a NUL byte, in sorted path
    order), and when the package is in a git work tree ``git_commit`` and ``git_dirty``
    (uncommitted changes under the package), else those two empty.
    """
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob('*.py')):
        digest.update(path.relative_to(PACKAGE_DIR).as_posix().encode() + b'\0')
        digest.update(path.read_bytes() + b'\0')
    commit = dirty = ''
    if shutil.which('git'):
        try:
            done = subprocess.run(['git', '-C', str(PACKAGE_DIR), 'rev-parse', 'HEAD'],
                                  capture_output=True, text=True, timeout=5)
            if done.returncode == 0:
                commit = done.stdout.strip()
                status = subprocess.run(
                    ['git', '-C', str(PACKAGE_DIR), 'status', '--porcelain', '--', '.'],
                    capture_output=True, text=True, timeout=5)
                dirty = 'true' if status.stdout.strip() else 'false'
        except (OSError, subprocess.SubprocessError):
            pass
    return {'package_sources_sha256': digest.hexdigest(), 'git_commit': commit,
            'git_dirty': dirty}


VERSIONED_DISTRIBUTIONS = ('numpy', 'scipy', 'rclpy', 'mcap', 'mcap-ros2-support')


def library_versions() -> dict[str, str]:
    """``<name>_version`` of numpy, scipy, rclpy, mcap and mcap-ros2-support ('' if unknown)."""
    from importlib import metadata
    out = {}
    for name in VERSIONED_DISTRIBUTIONS:
        try:
            version = metadata.version(name)
        except metadata.PackageNotFoundError:
            version = ''
        out[f'{name.replace("-", "_")}_version'] = version
    return out


def canonical_sha256(value: Any) -> str:
    """SHA-256 of a JSON value with sorted keys (a stable hash of a configuration)."""
    text = json.dumps(value, sort_keys=True, separators=(',', ':'), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def start_record(parameters: dict[str, Any], run_config_file_text: str, rmw_implementation: str,
                 use_sim_time: bool) -> dict[str, str]:
    """The ``ved_bridge_sim.provenance`` record of a recorder started with ``parameters``."""
    config_text = parameters['run_config']
    now = datetime.datetime.now(datetime.timezone.utc)
    return {
        'package': 'ved_bridge_sim',
        'package_version': __version__,
        'start_time_utc': now.isoformat(),
        'start_time_ns': str(time.time_ns()),
        'host': socket.gethostname(),
        'platform': platform.platform(),
        'python': sys.version.split()[0],
        'ros_distro': os.environ.get('ROS_DISTRO', 'jazzy'),
        'rmw_implementation': rmw_implementation,
        'ros_domain_id': os.environ.get('ROS_DOMAIN_ID', '0'),
        'use_sim_time': str(use_sim_time).lower(),
        'recorder_parameters': json.dumps(parameters, sort_keys=True),
        'run_config': config_text,
        'run_config_file': str(parameters['run_config_file']),
        'run_config_file_text': run_config_file_text,
        'run_config_sha256': run_config_sha256(config_text, run_config_file_text),
        **source_revision(),
        **library_versions(),
    }
