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
The errors of the recording layer, under one root: ``except RecordingError`` catches them all.

Each text is meant for the user: it says what is wrong and what to do.
"""

from __future__ import annotations


class RecordingError(RuntimeError):
    """Root of the recording layer's errors."""


class RecordingWriteError(RecordingError):
    """The recording could not be written; the message says why and what is left on disk."""


class RecordingInputError(RecordingError):
    """A file that cannot be read as asked; the text says what is wrong and what to do."""


class ReportWriteError(RecordingInputError):
    """The report could not be written (disk full, no permission)."""


class RecoverError(RecordingError):
    """Nothing can be recovered (not MCAP, empty, no header...)."""


class SchemaError(RecordingError, ValueError):
    """A message type whose definition cannot be found or read."""


class RecorderStartError(RecordingError, ValueError):
    """The recorder cannot start (bad path, no space, bad parameter)."""
