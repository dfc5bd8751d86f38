"""Stage 2 of the pipeline: the exponentially weighted moving average (thesis 3.2.2, eq. 3.7)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

FloatArray = npt.NDArray[np.float64]


def _check(alpha: float) -> None:
    if not (0.0 < alpha <= 1.0):
        raise ValueError(f"EMA alpha must be in (0, 1], not {alpha}")


def ema(x: npt.ArrayLike, alpha: float = 0.5, *, axis: int = 0) -> FloatArray:
    """Eq. 3.7: EMA_n = alpha * x_n + (1 - alpha) * EMA_{n-1}, with EMA_0 = x_0.

    Vectorized with ``scipy.signal.lfilter`` (b = [alpha], a = [1, alpha - 1]) from the initial
    state (1 - alpha) * x_0; the first output is then set to x_0, so EMA_0 = x_0 holds exactly
    (lfilter's alpha * x_0 + (1 - alpha) * x_0 can be one unit in the last place off when
    alpha != 0.5). Equal to the per-sample loop ``ema_reference`` to float rounding (bitwise
    for alpha = 0.5). On contiguous float64 along the last axis this is the fastest form
    measured (docs/pipeline.md, "Speed").

    Args:
        x: Samples; time runs along ``axis``.
        alpha: Weight of the new sample, in (0, 1].
        axis: Time axis.

    Returns:
        Filtered samples, float64, same shape.
    """
    _check(alpha)
    a = np.asarray(x, dtype=np.float64)
    if a.shape[axis] == 0:
        return a.copy()
    if alpha == 1.0:
        return a.copy()
    c = 1.0 - alpha
    x0 = np.take(a, 0, axis=axis)
    y, _ = lfilter([alpha], [1.0, -c], a, axis=axis, zi=np.expand_dims(c * x0, axis))
    out = np.asarray(y, dtype=np.float64)
    np.moveaxis(out, axis, 0)[0] = x0
    return out


def ema_reference(x: npt.ArrayLike, alpha: float = 0.5) -> FloatArray:
    """Eq. 3.7 as the runtime computes it, one sample after the other (time on axis 0).

    The plain loop the vectorized ``ema`` is checked against; slow, for tests and the bench.
    """
    _check(alpha)
    a = np.asarray(x, dtype=np.float64)
    out = np.empty_like(a)
    if a.shape[0] == 0:
        return out
    c = 1.0 - alpha
    prev = a[0].copy()
    out[0] = prev
    for i in range(1, a.shape[0]):
        prev = alpha * a[i] + c * prev
        out[i] = prev
    return out
