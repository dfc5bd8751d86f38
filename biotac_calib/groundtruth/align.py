"""Time alignment of the rig streams to the tactile stamps.

Tag poses (30 Hz) and wrenches (their own rate) are interpolated to the tactile stamps:
positions and forces linearly, rotations by spherical linear interpolation. Nothing is
extrapolated: a tactile stamp outside the common time span of the streams, or inside a gap of
a stream longer than ``max_gap_periods`` of its median period, has no truth; such samples are
counted and dropped (``ground_truth``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


def _unique_times(t_ns: npt.ArrayLike) -> tuple[IntArray, IntArray]:
    """Strictly increasing times and, per time, the index of its last sample."""
    t = np.asarray(t_ns, dtype=np.int64)
    order = np.argsort(t, kind="stable")
    ts = t[order]
    last = np.r_[ts[1:] != ts[:-1], True]
    return ts[last], order[last]


def _brackets(t_src: IntArray, t_query: IntArray, max_gap_ns: float
              ) -> tuple[IntArray, FloatArray, BoolArray, BoolArray]:
    """Left index, fraction, in-span mask and no-gap mask of each query in ``t_src``."""
    n = t_src.size
    inside = (t_query >= t_src[0]) & (t_query <= t_src[-1]) if n else np.zeros(t_query.shape, bool)
    i = np.clip(np.searchsorted(t_src, t_query, side="right") - 1, 0, max(n - 2, 0))
    if n < 2:
        return i, np.zeros(t_query.shape), inside, inside.copy()
    dt = (t_src[i + 1] - t_src[i]).astype(np.float64)
    frac = np.clip((t_query - t_src[i]) / dt, 0.0, 1.0)
    exact = t_query == t_src[i]  # a sample right at a source stamp needs no bracket
    exact |= t_query == t_src[i + 1]
    no_gap = inside & ((dt <= max_gap_ns) | exact)
    return i, frac, inside, no_gap


def median_period_ns(t_ns: npt.ArrayLike) -> float:
    """Median spacing of distinct stamps (0 for fewer than two)."""
    t = np.unique(np.asarray(t_ns, dtype=np.int64))
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


@dataclass(frozen=True)
class Aligned:
    """Values of one stream at query stamps.

    Attributes:
        values: n x d interpolated values (NaN where not ``ok``).
        inside: Query within the stream's first..last stamp.
        ok: Inside and not in a gap longer than the limit.
    """

    values: FloatArray
    inside: BoolArray
    ok: BoolArray


def interpolate_vectors(
    t_src: npt.ArrayLike, values: npt.ArrayLike, t_query: npt.ArrayLike, *,
    max_gap_periods: float = 3.0,
) -> Aligned:
    """Linear interpolation of ``values`` (m x d) to ``t_query``, never past a gap.

    Args:
        t_src: m source stamps (ns; duplicates keep the last sample).
        values: m x d values.
        t_query: n query stamps (ns).
        max_gap_periods: A bracket longer than this many median periods (plus half a period
            of jitter allowance) is a gap: at 3, two missed samples in a row are bridged, three
            are not.
    """
    ts, idx = _unique_times(t_src)
    v = np.asarray(values, dtype=np.float64)[idx]
    tq = np.asarray(t_query, dtype=np.int64)
    i, frac, inside, ok = _brackets(ts, tq, (max_gap_periods + 0.5) * median_period_ns(ts))
    out = np.full((tq.size, v.shape[1]), np.nan)
    if ts.size >= 2:
        j = np.flatnonzero(ok)
        f = frac[j, None]
        out[j] = v[i[j]] * (1.0 - f) + v[i[j] + 1] * f
    elif ts.size == 1:
        out[ok] = v[0]
    return Aligned(out, inside, ok)


def interpolate_poses(
    t_src: npt.ArrayLike, translation_m: npt.ArrayLike, quaternion_xyzw: npt.ArrayLike,
    t_query: npt.ArrayLike, *, max_gap_periods: float = 3.0,
) -> tuple[Aligned, FloatArray]:
    """Poses at ``t_query``: translations linearly, rotations by slerp (scipy ``Slerp``).

    Returns:
        (translations as ``Aligned``, n x 4 quaternions x y z w, NaN where not ok).
    """
    from scipy.spatial.transform import Rotation, Slerp

    ts, idx = _unique_times(t_src)
    q = np.asarray(quaternion_xyzw, dtype=np.float64)[idx]
    tq = np.asarray(t_query, dtype=np.int64)
    trans = interpolate_vectors(ts, np.asarray(translation_m, dtype=np.float64)[idx], tq,
                                max_gap_periods=max_gap_periods)
    quat = np.full((tq.size, 4), np.nan)
    j = np.flatnonzero(trans.ok)
    if j.size and ts.size >= 2:
        # Slerp on times relative to the first stamp (float64 keeps ns resolution there).
        slerp = Slerp((ts - ts[0]).astype(np.float64), Rotation.from_quat(q))
        quat[j] = slerp((tq[j] - ts[0]).astype(np.float64)).as_quat()
    elif j.size:
        quat[j] = Rotation.from_quat(q[0]).as_quat()
    return trans, quat
