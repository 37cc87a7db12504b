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
import platform
import socket
import sys
import time
from typing import Any

from .. import __version__
# the code's and the libraries' provenance is shared with the fleet study's Parquet files
from ..provenance import canonical_sha256, distribution_versions, source_revision  # noqa: F401


def run_config_sha256(run_config: str, run_config_file_text: str) -> str:
    """
    SHA-256 (hex) of the run configuration.

    The UTF-8 bytes of the ``run_config`` text, one NUL byte, then the ``run_config_file``'s
    text (either may be empty).
    """
    return hashlib.sha256((run_config + '\0' + run_config_file_text).encode()).hexdigest()


VERSIONED_DISTRIBUTIONS = ('numpy', 'scipy', 'rclpy', 'mcap', 'mcap-ros2-support')


def library_versions() -> dict[str, str]:
    """``<name>_version`` of numpy, scipy, rclpy, mcap and mcap-ros2-support ('' if unknown)."""
    return distribution_versions(VERSIONED_DISTRIBUTIONS)


def start_record(parameters: dict[str, Any], run_config_file_text: str, rmw_implementation: str,
                 use_sim_time: bool) -> dict[str, str]:
    """Get the ``ved_bridge_sim.provenance`` record of a recorder started with ``parameters``."""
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
