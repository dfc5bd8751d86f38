"""The ``pdc`` section (eq. 3.14's lines per electrode location): its keys, their checks and
the arrays the runtime reads from it."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.core.geometry import N_ELECTRODES

FloatArray = npt.NDArray[np.float64]


KNEE_SOURCES = ("data", "regions", "thesis")
"""``data``: hinge with per-electrode gains; ``regions``: per-region gains (some electrode too
sparse); ``thesis``: 2 N, the data could not place the knee."""


LINE_SOURCES = ("electrode", "region", "all")
"""Which samples an electrode location's line was fitted on."""


PLAUSIBLE_NEWTONS_PER_COUNT = 1.0
"""Largest pdc gain a file may hold: 1 N per count is 4095 N over the 12-bit range, far past
any BioTac (the thesis' gains are about 0.01 N/count); a larger one is a damaged file."""


PLAUSIBLE_INTERCEPT_NEWTON = 100.0
"""Largest |intercept| of a pdc line (N): the sensor's range is a few newtons."""


def _number_list(value: Any, *, where: str, key: str, positive: bool = False,
                 nullable: bool = False, integer: bool = False,
                 max_abs: float | None = None) -> None:
    if not isinstance(value, list) or len(value) != N_ELECTRODES:
        raise CalibrationFileError(f"{where}.{key} must be a list of {N_ELECTRODES} numbers")
    for i, x in enumerate(value):
        if x is None and nullable:
            continue
        ok = (not isinstance(x, bool) and isinstance(x, int if integer else (int, float))
              and math.isfinite(x) and (x > 0 if positive else x >= 0 if integer else True))
        if not ok:
            need = ("an integer >= 0" if integer else "a number > 0" if positive
                    else "a finite number")
            raise CalibrationFileError(f"{where}.{key}: E{i + 1} is {x!r}, must be {need}")
        if max_abs is not None and abs(x) > max_abs:
            raise CalibrationFileError(f"{where}.{key}: E{i + 1} is {x!r}, beyond any BioTac "
                                       f"(at most {max_abs:g} in magnitude); fit it again "
                                       "with biotac-calib fit-pdc")


def check_pdc_section(value: Any, *, where: str) -> None:
    """Validator of ``sensors.<id>.pdc`` (registered in ``calibration.SECTION_CHECKS``).

    Raises:
        CalibrationFileError: Naming ``where`` and the bad key.
    """
    if not isinstance(value, Mapping):
        raise CalibrationFileError(f"{where} must be a mapping (newtons_per_count, "
                                   "intercept_newton, linear_max_newton, ...)")
    for key in ("newtons_per_count", "intercept_newton", "linear_max_newton"):
        if key not in value:
            raise CalibrationFileError(f"{where} has no {key}; write it with biotac-calib fit-pdc")
    _number_list(value["newtons_per_count"], where=where, key="newtons_per_count", positive=True,
                 max_abs=PLAUSIBLE_NEWTONS_PER_COUNT)
    _number_list(value["intercept_newton"], where=where, key="intercept_newton",
                 max_abs=PLAUSIBLE_INTERCEPT_NEWTON)
    if "blend_newtons_per_count" in value:
        _number_list(value["blend_newtons_per_count"], where=where,
                     key="blend_newtons_per_count", positive=True,
                     max_abs=PLAUSIBLE_NEWTONS_PER_COUNT)
        bc = value.get("blend_contact")
        if not isinstance(bc, Mapping) or not isinstance(bc.get("method"), str) or isinstance(
                bc.get("exponent"), bool) or not isinstance(bc.get("exponent"), (int, float)):
            raise CalibrationFileError(f"{where}.blend_contact must name the contact method and "
                                       "exponent the blend's slopes were fitted at")
    for key in ("linear_max_newton", "fit_max_newton", "min_force_n"):
        x = value.get(key, 1.0)
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0 \
                or (x == 0 and key != "min_force_n"):
            raise CalibrationFileError(f"{where}.{key} must be a number > 0 (N), not {x!r}")
    if "samples" in value:
        _number_list(value["samples"], where=where, key="samples", integer=True)
    if "rmse_newton" in value:
        _number_list(value["rmse_newton"], where=where, key="rmse_newton", nullable=True)
    if "knee_source" in value and value["knee_source"] not in KNEE_SOURCES:
        raise CalibrationFileError(f"{where}.knee_source must be one of {', '.join(KNEE_SOURCES)}"
                                   f", not {value['knee_source']!r}")
    src = value.get("source", list(LINE_SOURCES[:1]) * N_ELECTRODES)
    if not isinstance(src, list) or len(src) != N_ELECTRODES or any(
            s not in LINE_SOURCES for s in src):
        raise CalibrationFileError(f"{where}.source must be {N_ELECTRODES} of "
                                   f"{', '.join(LINE_SOURCES)}")


def blend_matches(section: Mapping[str, Any], contact: Mapping[str, Any] | None) -> bool:
    """Whether ``section``'s blend slopes were fitted at ``contact``'s estimate."""
    bc = section.get("blend_contact")
    if contact is None or not isinstance(bc, Mapping) or "blend_newtons_per_count" not in section:
        return False
    try:
        return (str(contact.get("method")) == bc.get("method")
                and abs(float(contact.get("exponent", math.nan)) - float(bc["exponent"])) <= 1e-6)
    except (TypeError, ValueError):
        return False


def transfer_arrays(section: Mapping[str, Any], *, where: str = "pdc section",
                    contact: Mapping[str, Any] | None = None
                    ) -> tuple[FloatArray, FloatArray, float]:
    """(newtons_per_count 19, intercept_newton 19, linear_max_newton) of a checked section.

    With the ``contact`` section that estimates the contact, the slopes are
    ``blend_newtons_per_count`` where the section has them for that contact estimate (its
    ``blend_contact``: the same method and exponent; the slopes refitted for eq. 3.14's blend,
    ``fit.pdc_fit.blend_slopes``), else ``newtons_per_count``: slopes fitted for another
    exponent are never used.

    Raises:
        CalibrationFileError: A malformed section.
    """
    check_pdc_section(section, where=where)
    slopes = section.get("blend_newtons_per_count") if blend_matches(section, contact) else None
    return (np.asarray(section["newtons_per_count"] if slopes is None else slopes,
                       dtype=np.float64),
            np.asarray(section["intercept_newton"], dtype=np.float64),
            float(section["linear_max_newton"]))
