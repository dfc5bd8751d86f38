"""The lab runtime's files written from calibration sections (``force_calibration.yaml``)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from biotac_calib.calibration.sections.pdc_section import transfer_arrays
from biotac_calib.core.errors import CalibrationFileError

SIGNIFICANT_DIGITS = 9
"""Digits of the lab file's floats (the calibration file's precision)."""


def export_lab_force(section: Mapping[str, Any], folder: str | Path) -> Path:
    """Write the lab runtime's ``force_calibration.yaml`` (key ``pdc_calibration``).

    19 values, newtons per pdc count at electrode locations 1..19, which the runtime blends by
    inverse distance over the 3 nearest electrodes (F = pdc * k). The format has no intercepts
    and no knee: the header comment gives both so a reader knows what was left out.

    Returns:
        The file written.

    Raises:
        CalibrationFileError: A malformed section.
    """
    from biotac_calib.core.files import atomic_write_text
    from biotac_calib.core.yamlio import dump_yaml

    npc, intercept, top = transfer_arrays(section)
    header = ("# pdc_calibration: newtons per pdc count at electrode locations 1..19 (F = pdc * "
              "k,\n# blended by inverse distance over the 3 nearest electrodes); from "
              "biotac-calib fit-pdc\n"
              f"# linear up to {top:.3g} N (pdc saturates above); intercepts not in this format "
              f"(largest |intercept| {float(np.max(np.abs(intercept))):.3g} N)\n")
    if not all(math.isfinite(x) for x in npc):
        raise CalibrationFileError("the pdc section holds non-finite newtons_per_count")
    body = dump_yaml({"pdc_calibration": [float(x) for x in npc]},
                     float_digits=SIGNIFICANT_DIGITS, width=100)
    path = Path(folder) / "force_calibration.yaml"
    atomic_write_text(path, header + body)
    return path
