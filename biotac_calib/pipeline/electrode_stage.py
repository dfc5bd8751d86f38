"""The electrode calibration of thesis 3.4.4 as the pipeline's calibration stage applies it.

A calibration file's ``sensors.<id>.electrodes`` section (written by ``fit-electrodes``) holds
per electrode either a polynomial transfer function f_i from the normalized value to a force
(methods ``absolute`` and ``partial``, eq. 3.12) or the electrode's minimum e_i,min (method
``minimum``, eq. 3.13). ``calibrated_values`` turns normalized electrodes into the values that
replace e* in eq. 3.8/3.11, with a rule that keeps the sign those equations read (see
``docs/decisions.md``, "Electrode calibration"):

- polynomial methods: a pressed electrode (e < 0) becomes ``-max(f_i(e), 0)`` with e clamped to
  the fitted domain (a cubic is never evaluated outside its data); a bulging one (e >= 0)
  becomes ``e * g_i``, g_i = f_i(lo_i) / |lo_i| the electrode's mean newtons per count over its
  fitted range, so eq. 3.8 sees both signs in one unit;
- minimum: ``e / |e_i,min|`` (eq. 3.13 with the sign kept: pressed values in [-1, 0));
- an uncalibrated electrode (too few samples) is scaled by the median factor (g or
  1/|e_min|) of the calibrated ones: same shape as its normalized value, same unit as the rest.

This module is the pipeline's side (no fitting); ``biotac_calib.fit.electrode_fit`` fits.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.calibration.sections.electrodes_section import (  # noqa: F401  (re-exported)
    MAX_DEGREE,
    METHODS,
    N_ELECTRODES,
    POLYNOMIAL_METHODS,
    ElectrodeCalibration,
    check_electrodes_section,
    from_section,
    section_of,
)
from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.pipeline.calibration_stage import CalibrationStep

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]





# ---------------------------------------------------------------------------------------------
# the section


















def calibrated_values(electrodes_norm: npt.ArrayLike, section: Mapping[str, Any]) -> FloatArray:
    """What replaces e* in eq. 3.11 (and 3.8): f_i(e_i*) for absolute/partial, e_i*/|e_i,min|
    for minimum, signs kept (see the module doc for the rule).

    Args:
        electrodes_norm: m x 19 normalized electrodes.
        section: A sensor's ``electrodes`` section.

    Raises:
        CalibrationFileError: A malformed section.
    """
    return from_section(section).values(electrodes_norm)


def electrode_step(section: Mapping[str, Any]) -> CalibrationStep:
    """A calibration-stage step (``pipeline.calibrate.CalibrationStep``) applying ``section``
    to the electrodes; pdc passes through.

    Raises:
        CalibrationFileError: A malformed section (at once, not when the step runs).
    """
    cal = from_section(section)

    def step(electrodes: FloatArray, pdc: FloatArray) -> tuple[FloatArray, FloatArray]:
        e = np.asarray(electrodes, dtype=np.float64)
        if e.ndim != 2 or e.shape[1] != N_ELECTRODES:
            raise CalibrationFileError(
                f"the electrodes section is for {N_ELECTRODES} electrodes, the sensor has "
                f"{e.shape[-1]}; fit this sensor with fit-electrodes")
        return cal.values(e), pdc

    return step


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
    return [electrode_step(sections["electrodes"])]
