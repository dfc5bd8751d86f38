"""Stage 4 of the pipeline: calibration of the normalized values (thesis fig. 3.6, 3.4.4).

For now the stage is the identity. It is a list of steps applied in order; later issues fill
``steps_from_sections`` with the electrode scaling of section 3.4.4 (polynomial per electrode,
partial-force scaling, e_norm = e / e_min) read from the calibration file.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

CalibrationStep = Callable[[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]
"""One step: (electrodes n x k, pdc n) -> (electrodes, pdc); must not modify its inputs."""


def steps_from_sections(sections: Mapping[str, Any] | None) -> list[CalibrationStep]:
    """The calibration steps a sensor's calibration-file sections ask for.

    Hook for later issues: map e.g. an ``electrodes`` section (scaling of 3.4.4) to a step.
    Sections this stage does not use (``temperature`` is stage 1, ``contact`` is applied after
    the pipeline) are ignored. Today no section produces a step.

    Args:
        sections: ``Calibration.sensors[sensor_id]`` or None.

    Returns:
        Steps in application order (empty: identity).
    """
    del sections
    return []


def calibrate(
    electrodes: FloatArray, pdc: FloatArray, *, steps: Sequence[CalibrationStep] = ()
) -> tuple[FloatArray, FloatArray]:
    """Apply the calibration steps in order; with no steps the inputs are returned as they are."""
    for step in steps:
        electrodes, pdc = step(electrodes, pdc)
    return electrodes, pdc
