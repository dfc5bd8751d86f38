"""Stage 4 of the pipeline: calibration of the normalized values (thesis fig. 3.6, 3.4.4).

A list of steps applied in order (none: the identity). ``steps_from_sections`` builds them from
a sensor's calibration-file sections: the ``electrodes`` section (3.4.4: polynomial transfer per
electrode, partial-force transfer, or e / |e_min|) becomes ``pipeline.electrodes.electrode_step``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

CalibrationStep = Callable[[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]
"""One step: (electrodes n x k, pdc n) -> (electrodes, pdc); must not modify its inputs."""




def calibrate(
    electrodes: FloatArray, pdc: FloatArray, *, steps: Sequence[CalibrationStep] = ()
) -> tuple[FloatArray, FloatArray]:
    """Apply the calibration steps in order; with no steps the inputs are returned as they are."""
    for step in steps:
        electrodes, pdc = step(electrodes, pdc)
    return electrodes, pdc
