"""Stage 1 of the pipeline: temperature subtraction (thesis 3.2.1, eq. 3.6)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def check_alpha(alpha: npt.ArrayLike, n_electrodes: int) -> FloatArray:
    """Alpha as a float64 vector of ``n_electrodes`` finite values (ValueError otherwise)."""
    a = np.asarray(alpha, dtype=np.float64).reshape(-1)
    if a.shape[0] != n_electrodes:
        raise ValueError(f"alpha has {a.shape[0]} values, the sensor has {n_electrodes} electrodes")
    if not np.all(np.isfinite(a)):
        raise ValueError("alpha holds NaN or infinite values")
    return a


def subtract_temperature(
    electrodes: npt.ArrayLike, tdc: npt.ArrayLike, alpha: npt.ArrayLike | None
) -> FloatArray:
    """Eq. 3.6: temperature-independent electrodes e'_i = e_i - tdc * alpha_i.

    ``tdc`` is the raw temperature in counts and ``alpha_i`` the electrode's coefficient in
    electrode counts per tdc count. Without alpha (no calibration) the electrodes pass through
    unchanged (as float64); the caller records that the stage was skipped.

    Args:
        electrodes: n x k electrode counts.
        tdc: n temperature counts.
        alpha: k coefficients, or None.

    Returns:
        n x k float64.
    """
    e = np.asarray(electrodes)
    if alpha is None:
        return e.astype(np.float64)
    a = check_alpha(alpha, e.shape[1])
    t = np.asarray(tdc, dtype=np.float64)
    out = np.multiply.outer(t, a)
    np.subtract(e, out, out=out)
    return out


def subtract_temperature_t(
    electrodes_nk: npt.NDArray[np.generic],
    tdc: npt.NDArray[np.generic],
    alpha: FloatArray | None,
    *,
    out: FloatArray | None = None,
    chunk: int = 4096,
) -> FloatArray:
    """Eq. 3.6 written channel-major: returns k x n (C order), for the fast pipeline path.

    Works in blocks of ``chunk`` samples so the transposition stays in cache.

    Args:
        electrodes_nk: n x k electrode counts (any layout).
        tdc: n temperature counts.
        alpha: k coefficients, or None to copy the electrodes unchanged.
        out: k x n float64 array to write into (allocated if None).
        chunk: Samples per block.
    """
    n, k = electrodes_nk.shape
    if out is None:
        out = np.empty((k, n), dtype=np.float64)
    t = np.asarray(tdc, dtype=np.float64)
    for s in range(0, n, chunk):
        block = out[:, s : s + chunk]
        block[...] = electrodes_nk[s : s + chunk].T
        if alpha is not None:
            block -= np.multiply.outer(alpha, t[s : s + chunk])
    return out
