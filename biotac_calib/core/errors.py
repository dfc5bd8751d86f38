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


class OptionError(UsageError):
    """An option of a library job out of its range; names the parameter, never a CLI flag.

    Library messages name parameters in backticks (```min_force_n```); the command line
    replaces each backticked name by its flag (``--min-force``) when it prints.
    """

    def __init__(self, parameter: str, problem: str) -> None:
        self.parameter = parameter
        super().__init__(f"`{parameter}` {problem}")


def param(name: str) -> str:
    """A parameter's name as library messages write it (the CLI turns it into a flag)."""
    return f"`{name}`"
