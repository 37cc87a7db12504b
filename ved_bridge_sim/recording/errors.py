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
