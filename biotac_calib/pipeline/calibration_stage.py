"""Stage 4 of the pipeline: calibration of the normalized values (thesis fig. 3.6, 3.4.4).

A list of steps applied in order (none: the identity). ``steps_from_sections`` builds them from
a sensor's calibration-file sections: the ``electrodes`` section (3.4.4: polynomial transfer per
electrode, partial-force transfer, or e / |e_min|) becomes ``pipeline.electrodes.electrode_step``.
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

    An ``electrodes`` section (3.4.4) becomes the step that replaces the normalized electrodes
    by their calibrated values (``pipeline.electrodes.calibrated_values``). Sections this stage
    does not use (``temperature`` is stage 1, ``contact`` is applied after the pipeline) are
    ignored.

    Args:
        sections: ``Calibration.sensors[sensor_id]`` or None.

    Returns:
        Steps in application order (empty: identity).

    Raises:
        CalibrationFileError: A malformed ``electrodes`` section.
    """
    if not sections or sections.get("electrodes") is None:
        return []
    from biotac_calib.pipeline.electrode_stage import electrode_step

    return [electrode_step(sections["electrodes"])]


def calibrate(
    electrodes: FloatArray, pdc: FloatArray, *, steps: Sequence[CalibrationStep] = ()
) -> tuple[FloatArray, FloatArray]:
    """Apply the calibration steps in order; with no steps the inputs are returned as they are."""
    for step in steps:
        electrodes, pdc = step(electrodes, pdc)
    return electrodes, pdc
