"""An instrumented object's wrench against a replayed grasp: its normal force, rises and falls.

The F/T sensor sits in the grasped object (``synth grasp --wrench`` simulates one). Its normal
force is the tared force along the object's grip axis: tare = the median force over the wrench
samples with neither finger in contact (``WRENCH_IDLE_GUARD_S`` away from any contact), axis =
the principal direction of the tared force while a finger is in contact (sign: compression
positive), so the F/T frame's orientation is not needed. A rise is a run of ``WRENCH_RUN_S``
above ``max(WRENCH_TOUCH_N, WRENCH_SIGMAS sigma)`` (sigma: the normal force's idle noise,
trimmed as contact()'s), walked back to the first sample above ``WRENCH_EDGE_SIGMAS sigma``
before it (where the load leaves the F/T's noise); a fall is its end walked forward likewise.
The grasp's first contact() onset (either finger) is scored against each rise, its last
release against each fall, and the grip estimate against the normal force while holding.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from biotac_calib.grasp.controller import PHASES

if TYPE_CHECKING:
    from biotac_calib.ingest.recording import Wrench

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

WRENCH_TOUCH_N = 0.05
"""Least rise threshold of the wrench's normal force (the skin's touch threshold)."""
WRENCH_SIGMAS = 5.0
"""Rise threshold of the wrench in standard deviations of its idle normal force."""
WRENCH_EDGE_SIGMAS = 2.0
"""A rise is walked back (a fall forward) to where the normal force is within this many
standard deviations of its tare."""
WRENCH_RUN_S = 0.02
"""A rise needs the normal force above its threshold this long (a spike is no touch)."""
WRENCH_IDLE_GUARD_S = 0.5
"""Wrench samples this close to a contact() contact are not idle (tare, noise)."""
EVENT_WINDOW_S = 0.5
"""An event more than this far from every true (or wrench) event is not its detection."""


def rate_hz(t_ns: IntArray) -> float:
    """The median sample rate of a stream (100 Hz for fewer than two samples)."""
    if t_ns.size < 2:
        return 100.0
    return 1e9 / max(float(np.median(np.diff(t_ns))), 1.0)


def _runs(b: BoolArray) -> list[tuple[int, int]]:
    """(first, last + 1) of every run of True."""
    d = np.diff(b.astype(np.int8), prepend=np.int8(0), append=np.int8(0))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(),
                    strict=True))


def wrench_normal_force(force_n: FloatArray, idle: BoolArray, loaded: BoolArray
                        ) -> tuple[FloatArray, FloatArray] | None:
    """The normal force of an instrumented object's F/T: tared, along its grip axis.

    Args:
        force_n: The F/T's force, n x 3 (its own frame).
        idle: n booleans: nothing touches the object (the tare's samples).
        loaded: n booleans: a finger is in contact (the axis' samples).

    Returns:
        The normal force (N, compression positive), n, and the axis (unit, F/T frame); None
        with fewer than 100 idle samples or no loaded one.
    """
    f = np.asarray(force_n, dtype=np.float64)
    ok = np.isfinite(f).all(axis=1)
    idle, loaded = idle & ok, loaded & ok
    if idle.sum() < 100 or not loaded.any():
        return None
    tared = f - np.median(f[idle], axis=0)
    _, _, vt = np.linalg.svd(tared[loaded], full_matrices=False)
    axis = vt[0]
    if float(np.mean(tared[loaded] @ axis)) < 0:
        axis = -axis
    normal = np.where(ok, np.nan_to_num(tared) @ axis, np.nan)
    return normal, axis


def wrench_events(normal_n: FloatArray, idle: BoolArray, sample_rate_hz: float
                  ) -> tuple[list[int], list[int | None], float, float] | None:
    """Rises and falls of a wrench's normal force (sample indices), its noise and threshold.

    A rise: a run of at least ``WRENCH_RUN_S`` above ``max(WRENCH_TOUCH_N, WRENCH_SIGMAS *
    sigma)`` (sigma: the idle normal force's trimmed standard deviation), walked back to the
    first sample of the stretch above ``WRENCH_EDGE_SIGMAS * sigma`` that leads into it; its
    fall: the first sample after it at or below that level (None: the recording ends loaded).
    Runs that share such a stretch are one event.
    """
    from biotac_calib.pipeline.contact_detector import idle_noise_counts

    sigma = idle_noise_counts(normal_n, idle)
    if sigma is None:
        return None
    x = np.nan_to_num(normal_n, nan=0.0)
    threshold = max(WRENCH_TOUCH_N, WRENCH_SIGMAS * sigma)
    need = max(1, round(WRENCH_RUN_S * sample_rate_hz))
    edge = x > WRENCH_EDGE_SIGMAS * sigma
    rises: list[int] = []
    falls: list[int | None] = []
    for a, b in _runs(edge):
        above = _runs(x[a:b] > threshold)
        if any(e - s >= need for s, e in above):
            rises.append(a)
            falls.append(b if b < x.size else None)
    return rises, falls, sigma, threshold


def grasp_errors_ms(found: list[float], true: list[float], *, first: bool
                     ) -> dict[str, float | int | None] | None:
    """Per true event, the earliest (``first``) or the latest found event within
    ``EVENT_WINDOW_S``: median and largest |error| (ms), mean error, and how many true events
    had none (``grasp_replay``'s statistics)."""
    if not true:
        return None
    f = np.asarray(found, dtype=np.float64)
    errs, missed = [], 0
    for t in true:
        near = f[np.abs(f - t) <= EVENT_WINDOW_S]
        if near.size == 0:
            missed += 1
            continue
        errs.append(float((near.min() if first else near.max()) - t) * 1000.0)
    a = np.abs(np.asarray(errs)) if errs else np.zeros(0)
    return {"median_abs": round(float(np.median(a)), 1) if a.size else None,
            "max_abs": round(float(a.max()), 1) if a.size else None,
            "mean": round(float(np.mean(errs)), 1) if errs else None,
            "events": len(true), "missed": missed}


def wrench_score(wrench: Wrench, t_ns: IntArray, t0: int, contact: BoolArray, grip: FloatArray,
                  phase: IntArray, fingers: Mapping[str, Any]) -> dict[str, Any] | None:
    """The grasp scored against an instrumented object's wrench (None: it cannot be tared).

    Args:
        wrench: The recording's wrench stream.
        t_ns: The replay's tactile sample times (the first finger's clock).
        t0: The recording's start (ns): the summary's times count from it.
        contact: contact() per finger, m x 2.
        grip: The grip estimate, m (NaN: none).
        phase: The phase track, m.
        fingers: The replay's per-finger summary (its onsets and releases).
    """
    tw = np.asarray(wrench.t_ns, dtype=np.int64)
    rate = rate_hz(tw)
    # contact() of either finger at each wrench sample, and near it (the tare's guard)
    k = np.clip(np.searchsorted(t_ns, tw, side="right") - 1, 0, t_ns.size - 1)
    touching = np.asarray(contact.any(axis=1), dtype=bool)
    loaded = touching[k] & (tw >= t_ns[0])
    guard = round(WRENCH_IDLE_GUARD_S * rate)
    near = np.convolve(loaded.astype(np.int64), np.ones(2 * guard + 1, np.int64), "same") > 0
    idle = ~near
    got = wrench_normal_force(np.asarray(wrench.force_n), idle, loaded)
    if got is None:
        return None
    normal, axis = got
    events = wrench_events(normal, idle, rate)
    if events is None:
        return None
    rises, falls, sigma, threshold = events
    t_rel = (tw - t0) * 1e-9
    onsets = [t for e in fingers.values() for t in e["contact_onsets_s"]]
    releases = [t for e in fingers.values() for t in e["contact_releases_s"]]
    out: dict[str, Any] = {
        "topic": wrench.topic, "rate_hz": round(rate, 3), "samples": int(tw.size),
        "axis": [round(float(a), 4) for a in axis], "noise_n": round(sigma, 5),
        "threshold_n": round(threshold, 4), "rises": len(rises),
        "rises_s": [round(float(t_rel[i]), 3) for i in rises],
        "falls_s": [None if i is None else round(float(t_rel[i]), 3) for i in falls],
        "onset_error_ms": grasp_errors_ms(onsets, [float(t_rel[i]) for i in rises],
                                           first=True),
        "release_error_ms": grasp_errors_ms(releases, [float(t_rel[i]) for i in falls
                                                        if i is not None], first=False),
        "grip_error_n": None}
    measured = np.interp(t_ns.astype(np.float64), tw.astype(np.float64),
                         np.nan_to_num(normal, nan=0.0), left=np.nan, right=np.nan)
    held = (phase == PHASES.index("holding")) & np.isfinite(grip) & np.isfinite(measured)
    if held.any():
        e = grip[held] - measured[held]
        out["grip_error_n"] = {"mean_abs": round(float(np.mean(np.abs(e))), 4),
                               "median_abs": round(float(np.median(np.abs(e))), 4),
                               "mean": round(float(np.mean(e)), 4), "samples": int(e.size)}
    return out
