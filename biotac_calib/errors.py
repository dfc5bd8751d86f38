"""Error classes. Every failure the user can fix is one of these, with a one-line message."""

from __future__ import annotations


class BiotacCalibError(Exception):
    """Base class of all biotac-calib errors; the CLI maps it to exit code 1 (data)."""

    exit_code = 1


class UsageError(BiotacCalibError):
    """The command was called wrongly (bad option combination, unknown sensor id)."""

    exit_code = 2


class RecordingError(BiotacCalibError):
    """A recording is missing, unreadable, truncated, empty or inconsistent."""


class TopicError(RecordingError):
    """A topic is missing or of the wrong type."""


class MessageDefinitionError(RecordingError):
    """A message type has no definition in the recording, the shipped set or --msg-dir."""


class RigError(BiotacCalibError):
    """A rig file is missing keys, has invalid transforms or does not match the recording."""


class FitError(BiotacCalibError):
    """A fit cannot be made from the given data (too little range, no idle samples, ...)."""


class CalibrationFileError(BiotacCalibError):
    """A calibration file is unreadable, of an unknown format or for other sensors."""


class UnknownSensorError(UsageError):
    """A sensor id (``--sensor``) that the input does not have; exit code 2 (usage)."""
