"""Pieces of ``evaluate``: error statistics, which sensor the probe touched, and whether a
calibration was fitted on the recording being scored (then its figures must be held out).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import TopicError, param

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.ingest.recording import Recording


def _finite(x: npt.ArrayLike) -> npt.NDArray[np.float64]:
    a = np.asarray(x, dtype=np.float64).ravel()
    return a[np.isfinite(a)]


def _r(x: float, digits: int) -> float | None:
    return None if not np.isfinite(x) else round(float(x), digits)


def error_figures(abs_errors: npt.ArrayLike) -> tuple[float, float, float, float, int] | None:
    """Mean, median, RMS and 95th percentile of the finite absolute errors, and their count
    (None without any): the one computation behind every error table of the tool."""
    e = _finite(abs_errors)
    if e.size == 0:
        return None
    return (float(e.mean()), float(np.median(e)), float(np.sqrt(np.mean(e * e))),
            float(np.percentile(e, 95)), int(e.size))


def contact_stats(errors_mm: npt.ArrayLike) -> dict[str, Any]:
    """Mean, median, RMSE and 95th percentile of distance errors (mm), and the sample count."""
    f = error_figures(errors_mm)
    if f is None:
        return {"mean_error_mm": None, "median_error_mm": None, "rmse_mm": None,
                "p95_error_mm": None, "samples": 0}
    return {"mean_error_mm": _r(f[0], 4), "median_error_mm": _r(f[1], 4), "rmse_mm": _r(f[2], 4),
            "p95_error_mm": _r(f[3], 4), "samples": f[4]}


def force_stats(estimate_n: npt.ArrayLike, true_n: npt.ArrayLike) -> dict[str, Any]:
    """Mean and median absolute error, RMSE and 95th percentile of the absolute error (N)."""
    d = np.asarray(estimate_n, dtype=np.float64) - np.asarray(true_n, dtype=np.float64)
    f = error_figures(np.abs(d))
    if f is None:
        return {"mean_abs_error_n": None, "median_abs_error_n": None, "rmse_n": None,
                "p95_abs_error_n": None, "samples": 0}
    return {"mean_abs_error_n": _r(f[0], 4), "median_abs_error_n": _r(f[1], 4),
            "rmse_n": _r(f[2], 4), "p95_abs_error_n": _r(f[3], 4), "samples": f[4]}


def probed_sensor(recording: Recording, *, min_force_n: float = 0.3) -> str:
    """The sensor the probe touched: the one most often in its normalization contact state
    while the F/T sensor reads more than ``min_force_n``.

    Raises:
        TopicError: No wrench stream, or no sensor in contact during the presses.
    """
    from biotac_calib.pipeline import replay

    w = recording.wrench
    if w is None or len(w) == 0:
        raise TopicError("no F/T wrench stream to find the probed sensor from; pick the sensor "
                         f"with {param('sensor')}")
    pressing = w.t_ns[np.linalg.norm(w.force_n - np.median(w.force_n, axis=0), axis=1)
                      > min_force_n]
    shares: dict[str, float] = {}
    for sid, s in recording.sensors.items():
        if len(s) == 0 or pressing.size == 0:
            continue
        contact = replay(s).contact
        idx = np.clip(np.searchsorted(s.t_ns, pressing), 0, len(s) - 1)
        shares[sid] = float(contact[idx].mean())
    if not shares or max(shares.values()) == 0.0:
        raise TopicError("no sensor is in contact while the F/T sensor is pressed; pick the "
                         f"sensor with {param('sensor')}")
    return max(shares, key=lambda k: (shares[k], k))


def _provenance_digests(cal: Calibration) -> set[str]:
    entries: list[Any] = [cal.provenance, *(cal.provenance.get("history") or [])]
    out: set[str] = set()
    for entry in entries:
        for item in (entry or {}).get("inputs") or []:
            if isinstance(item, dict) and item.get("sha256"):
                out.add(str(item["sha256"]))
    return out


def fitted_on(cal: Calibration, recordings: Iterable[Path]) -> bool:
    """Whether any of ``recordings`` is among the inputs of the calibration's provenance
    (its latest write or its history), by sha256."""
    from biotac_calib.calibration import input_record

    digests = _provenance_digests(cal)
    return any(input_record(Path(p))["sha256"] in digests for p in recordings)


def force_error_summary(estimate_n: npt.ArrayLike, true_n: npt.ArrayLike) -> dict[str, Any]:
    """Mean, median, RMSE and 95th percentile of |estimate - true| (N) over the samples with an
    estimate, and how many those are (``samples``) and lack one (``undefined``)."""
    est = np.asarray(estimate_n, dtype=np.float64).reshape(-1)
    ref = np.asarray(true_n, dtype=np.float64).reshape(-1)
    ok = np.isfinite(est) & np.isfinite(ref)
    f = error_figures(np.abs(est[ok] - ref[ok]))
    nan = float("nan")
    mean, median, rmse, p95 = (nan,) * 4 if f is None else f[:4]
    return {"mean_abs_error_n": mean, "median_abs_error_n": median, "rmse_n": rmse,
            "p95_abs_error_n": p95, "samples": int(ok.sum()), "undefined": int((~ok).sum())}
