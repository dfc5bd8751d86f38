"""Normal force from pdc (thesis eq. 3.14), at a true or an estimated contact point.

The transfer functions of a ``pdc`` calibration section (``fit.pdc.pdc_section``) hold at the
electrode locations; between them eq. 3.14 blends the transfers of the 3 electrodes nearest
the contact by inverse distance (on the skin: the electrodes projected on the surface, where
contact points lie). Each transfer is clipped to [0, linear_max_newton]: below 0 N is no
force, and above the knee pdc is saturated, so the transfer can tell no more than the knee.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.calibration.sections.pdc_section import transfer_arrays
from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.core.geometry import SKIN_RADIUS_MM, nearest_electrodes

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

EXACT_HIT_MM = 1e-6
"""A contact closer than this to an electrode location is on it (eq. 3.14, d_1 = 0); 1 nm,
above the float32 rounding of an estimated contact that lies on one electrode."""
SIGNIFICANT_DIGITS = 9


def transfer_forces(pdc: npt.ArrayLike, section: Mapping[str, Any]) -> FloatArray:
    """Every location's transfer trans_i(pdc), clipped to [0, linear_max_newton]: m x 19 (N)."""
    npc, intercept, top = transfer_arrays(section)
    p = np.asarray(pdc, dtype=np.float64).reshape(-1, 1)
    return np.asarray(np.clip(p * npc + intercept, 0.0, top))


def normal_force_idw(pdc: npt.ArrayLike, contact_mm: npt.ArrayLike, section: Mapping[str, Any],
                     *, k: int = 3, contact: Mapping[str, Any] | None = None) -> FloatArray:
    """Eq. 3.14: F_N = sum_i trans_i(pdc) / d_i / sum_i 1 / d_i over the k nearest electrodes,
    or trans_1(pdc) alone when the contact is on electrode 1's location (d_1 = 0).

    Args:
        pdc: Normalized pdc, m (counts).
        contact_mm: Contact points on the skin, m x 3 (mm, BioTac frame); NaN rows (no
            estimate) give NaN forces.
        section: The ``pdc`` calibration section.
        k: Electrodes blended (3 in the thesis).
        contact: The contact section that estimated ``contact_mm``: the slopes fitted for
            the blend at its estimate are used where the section has them
            (``transfer_arrays``); None (a true contact): the per-location lines.

    Returns:
        Normal force, m (N), each transfer clipped to [0, linear_max_newton].

    Raises:
        CalibrationFileError: A malformed section.
        ValueError: Mismatched shapes or k outside 1..19.
    """
    p = np.asarray(pdc, dtype=np.float64).reshape(-1)
    c = np.asarray(contact_mm, dtype=np.float64).reshape(-1, 3)
    if c.shape[0] != p.shape[0]:
        raise ValueError(f"{p.shape[0]} pdc values but {c.shape[0]} contact points")
    return idw_of_nearest(p, *idw_neighbours(c, k=k), section, contact=contact)


def idw_neighbours(contact_mm: npt.ArrayLike, *, k: int = 3) -> tuple[IntArray, FloatArray]:
    """The k electrodes eq. 3.14 blends for each contact (m x 3, mm): 0-based indices m x k,
    nearest first, and their distances m x k (mm); a non-finite contact gets index 0 and NaN
    distances (a NaN force). Found once, they serve ``idw_of_nearest`` for any section.

    Raises:
        ValueError: k outside 1..19.
    """
    if not 1 <= k <= 19:
        raise ValueError(f"k must be in 1..19, not {k}")
    c = np.asarray(contact_mm, dtype=np.float64).reshape(-1, 3)
    ok = np.all(np.isfinite(c), axis=1)
    if ok.all():
        return nearest_electrodes(c, k)
    idx = np.zeros((c.shape[0], k), dtype=np.int64)
    dist = np.full((c.shape[0], k), np.nan)
    if ok.any():
        idx[ok], dist[ok] = nearest_electrodes(c[ok], k)
    return idx, dist


def idw_of_nearest(pdc: npt.ArrayLike, idx: npt.ArrayLike, dist_mm: npt.ArrayLike,
                   section: Mapping[str, Any], *, contact: Mapping[str, Any] | None = None
                   ) -> FloatArray:
    """Eq. 3.14 from the nearest electrodes already found (``geometry.nearest_electrodes``:
    0-based indices m x k, nearest first, and their distances m x k in mm; NaN distances give
    NaN forces). ``normal_force_idw`` without the search, for callers that have it."""
    npc, intercept, top = transfer_arrays(section, contact=contact)
    p = np.asarray(pdc, dtype=np.float64).reshape(-1, 1)
    i = np.asarray(idx, dtype=np.int64)
    d = np.asarray(dist_mm, dtype=np.float64)
    t = np.clip(p * npc[i] + intercept[i], 0.0, top)
    w = idw_weights(d)
    with np.errstate(invalid="ignore"):
        return np.asarray(np.sum(w * t, axis=1) / np.sum(w, axis=1))


def idw_weights(dist_mm: npt.ArrayLike) -> FloatArray:
    """Eq. 3.14's weights of the k nearest electrodes (m x k, not normalized): 1 / d, or the
    nearest alone (1, the others 0) when the contact is on its location (``EXACT_HIT_MM``);
    NaN distances give NaN weights."""
    d = np.asarray(dist_mm, dtype=np.float64)
    hit = d[:, :1] <= EXACT_HIT_MM
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(hit, 0.0, 1.0 / d)
    w[:, 0] = np.where(hit[:, 0], 1.0, w[:, 0])
    return w


def estimated_contact(electrodes_norm: npt.ArrayLike, contact_section: Mapping[str, Any]
                      ) -> FloatArray:
    """The contact point of a ``contact`` calibration section's method and exponent.

    Args:
        electrodes_norm: m x 19 normalized electrodes (or their calibrated values, see
            ``fit.electrodes.calibrated_values``, for an electrode-calibrated estimate).
        contact_section: ``sensors.<id>.contact`` (``method``, ``exponent``, ``radius_mm``).

    Returns:
        m x 3 points on the skin (mm); NaN rows where the method has no estimate.

    Raises:
        CalibrationFileError: The section lacks its method or exponent.
    """
    from biotac_calib.estimators.contact_point import METHODS, contact_points

    for key in ("method", "exponent"):
        if key not in contact_section:
            raise CalibrationFileError(f"the contact section has no {key}; write it with "
                                       "biotac-calib sweep-exponent")
    method = str(contact_section["method"])
    if method not in METHODS:
        raise CalibrationFileError(f"contact.method must be one of {', '.join(METHODS)}, not "
                                   f"{method!r}")
    radius = float(contact_section.get("radius_mm", SKIN_RADIUS_MM))
    return contact_points(electrodes_norm, float(contact_section["exponent"]),
                          method="improved" if method == "improved" else "original",
                          radius_mm=radius)




