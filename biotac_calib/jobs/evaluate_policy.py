"""What ``evaluate`` scores: the stored values of a calibration, or models refitted per press
fold when the calibration was fitted on the very recording it is scored on (held out)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration


def held_out_policy(calibration: Calibration | None, source: Path | None,
                    recordings: Sequence[Path]) -> tuple[bool, list[str]]:
    """Whether every model is fitted per press fold on ``recordings`` (no calibration, or one
    fitted on them: ``evaluate_job``'s ``fitted_here``), and the note saying why its stored
    values were not scored (``source`` names the calibration file)."""
    from biotac_calib.evaluate.error_stats import fitted_on

    here = calibration is None or fitted_on(calibration, recordings)
    if calibration is None or not here:
        return here, []
    return here, [f"{source} was fitted on this recording, so its stored contact, pdc and "
                  "learned values were not scored: every model was refitted per press fold "
                  "(held out); evaluate it on another probe session to score the stored values"]
