"""Presses of the probe and the F/T tare.

Presses are cut on the force magnitude of the wrench alone, with hysteresis; the constant F/T
bias is the median force of the samples that look idle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Press:
    """One press of the probe (force above the threshold).

    Attributes:
        index: Press number, 0-based, in time order.
        start_ns, stop_ns: First and last sample stamp.
        first, last: First and last tactile sample index (inclusive).
        samples: Tactile samples in the press.
        valid_samples: Of those, samples with valid truth.
        peak_force_n: Largest force magnitude.
        mean_contact_mm: Mean true contact over the valid samples (NaN if none).
        mean_normal_force_n: Mean normal force over the valid samples (NaN if none).
    """

    index: int
    start_ns: int
    stop_ns: int
    first: int
    last: int
    samples: int
    valid_samples: int
    peak_force_n: float
    mean_contact_mm: tuple[float, float, float]
    mean_normal_force_n: float


def segment_presses(
    t_ns: npt.ArrayLike, force_n: npt.ArrayLike, *, on_n: float, off_n: float | None = None,
    min_duration_s: float = 0.1, max_unknown_s: float = 0.5, bridge: npt.ArrayLike | None = None,
) -> IntArray:
    """Press id per sample by force threshold with hysteresis (-1 outside presses).

    A press starts where the force exceeds ``on_n`` and lasts until it drops below ``off_n``
    (default ``on_n / 2``). Unknown force (NaN: a gap in the wrench) keeps the state for runs
    up to ``max_unknown_s`` and ends a press after longer ones, unless every sample of the run
    is in ``bridge`` (the F/T kept publishing, its values were unusable): such a run keeps the
    state whatever its length, so a press is segmented around it, not split by it. Presses
    shorter than ``min_duration_s`` are discarded. Ids count 0.. in time order.

    Args:
        t_ns: n stamps.
        force_n: n force magnitudes (N).
        on_n: Start threshold.
        off_n: Release threshold (<= ``on_n``).
        min_duration_s: Shortest press kept.
        max_unknown_s: Longest run of unknown force that does not end a press.
        bridge: n flags: unknown force of samples whose F/T messages were there but dropped
            (non-finite values), see above.
    """
    t = np.asarray(t_ns, dtype=np.int64)
    f = np.asarray(force_n, dtype=np.float64)
    off = on_n / 2.0 if off_n is None else off_n
    if off > on_n:
        raise ValueError("the release threshold must not exceed the start threshold")
    unknown = np.isnan(f)
    with np.errstate(invalid="ignore"):
        hi = f > on_n
        lo = f < off
    if unknown.any():  # long runs of unknown force release, short ones keep the state
        edges_u = np.diff(np.r_[0, unknown.astype(np.int8), 0])
        u0, u1 = np.flatnonzero(edges_u == 1), np.flatnonzero(edges_u == -1) - 1
        before = t[np.maximum(u0 - 1, 0)]
        after = t[np.minimum(u1 + 1, t.size - 1)]
        long = (after - before) > max_unknown_s * 1e9
        if bridge is not None:  # runs whose every sample is bridged keep the state
            inside = np.r_[0, np.cumsum(np.asarray(bridge, dtype=np.int64))]
            long &= (inside[u1 + 1] - inside[u0]) < (u1 - u0 + 1)
        for a, b in zip(u0[long], u1[long], strict=True):
            lo[a : b + 1] = True
    event = np.where(hi, 1, np.where(lo, 0, -1))
    marks = np.where(event >= 0, np.arange(f.size), -1)
    last_mark = np.maximum.accumulate(marks) if f.size else marks
    state = np.where(last_mark >= 0, event[np.maximum(last_mark, 0)], 0).astype(bool)
    press = np.full(f.size, -1, dtype=np.int64)
    if not state.any():
        return press
    edges = np.diff(np.r_[0, state.astype(np.int8), 0])
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1) - 1
    keep = (t[stops] - t[starts]) >= min_duration_s * 1e9
    for k, (a, b) in enumerate(zip(starts[keep], stops[keep], strict=True)):
        press[a : b + 1] = k
    return press


def wrench_bias(force_n: npt.ArrayLike, *, idle_n: float, min_samples: int = 20
                ) -> FloatArray | None:
    """Constant F/T bias: the median force of the idle samples (|f - bias| < ``idle_n``).

    Two passes, starting from zero bias; None (no tare) when fewer than ``min_samples``
    samples look idle, e.g. a bias larger than ``idle_n`` or no free time between presses.
    """
    f = np.asarray(force_n, dtype=np.float64)
    bias = np.zeros(3)
    for _ in range(2):
        idle = np.linalg.norm(f - bias, axis=1) < idle_n
        if int(idle.sum()) < min_samples:
            return None
        bias = np.median(f[idle], axis=0)
    return np.asarray(bias)
