"""The ``contact`` section (eq. 3.8/3.11's method and exponent): its keys and their checks."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from biotac_calib.core.errors import CalibrationFileError

CONTACT_METHODS = ("original", "improved")
"""The contact estimates of a ``contact`` section: eq. 3.8 and eq. 3.11."""


def check_contact_section(value: Any, *, where: str) -> None:
    """Validator of ``sensors.<id>.contact`` (registered in ``calibration.SECTION_CHECKS``).

    Raises:
        CalibrationFileError: Not a mapping, an unknown method, a non-positive exponent or
            radius.
    """
    if not isinstance(value, Mapping):
        raise CalibrationFileError(f"{where} must be a mapping (method, exponent, radius_mm)")
    # Keys are checked where present: the runtime needs method and exponent, and reports a
    # missing one when it uses the section (``require_section``).
    if "method" in value and value["method"] not in CONTACT_METHODS:
        raise CalibrationFileError(f"{where}.method must be one of {', '.join(CONTACT_METHODS)}, not "
                                   f"{value.get('method')!r}")
    for key in ("exponent", "radius_mm"):
        if key not in value:
            continue
        x = value[key]
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x <= 0:
            raise CalibrationFileError(f"{where}.{key} must be a number > 0, not {x!r}")
