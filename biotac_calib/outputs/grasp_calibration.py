"""The calibration the grasp commands use: the one given, or the built-in sample calibration
(fitted on the built-in samples) where that fits."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from biotac_calib.core.errors import UsageError, param


def grasp_calibration(calibration: Path | None, *, recording_given: bool = False,
                      progress: Callable[[str], None] | None = None) -> tuple[Path, list[str]]:
    """``calibration``, or the sample calibration (fitted on first use, ``progress`` says its
    steps) with a note saying so.

    Raises:
        UsageError: No calibration for a recording of the user's (the sample calibration
            describes the built-in hand only).
    """
    if calibration is not None:
        return calibration, []
    if recording_given:
        raise UsageError(f"give the calibration of this hand with {param('calibration')} (the "
                         "built-in sample calibration only goes with the built-in grasp sample)")
    from biotac_calib.outputs.sample_calibration import sample_calibration

    path = sample_calibration(progress=progress)
    return path, [f"no {param('calibration')}: using the built-in sample calibration {path}"]
