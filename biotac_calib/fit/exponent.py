"""Exponent sweep of the analytical contact estimates (thesis 3.4.3, fig. 3.18).

For every exponent n of a grid and both estimators (eq. 3.8 ``original``, eq. 3.11
``improved``) the distance between the estimated and the true contact point is scored: mean,
median and 95th percentile in mm. Choosing n on the same samples that score it flatters the
result, so the sweep also reports a held-out error: the presses are split into k folds (a
seeded permutation of the press ids); for each fold n is chosen on the other folds' samples and
scored on the fold's own. Every press is scored exactly once, by an n chosen without it.

Samples are scored where the truth is finite and both estimators are defined (a sample with no
negative electrode has no improved estimate); the undefined ones are counted per method, so
both methods are always compared on the same samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from biotac_calib.core.checks import (  # noqa: F401  (re-exported: the grid's bounds)
    MAX_EXPONENTS,
    check_exponent_count,
    exponent_count,
)
from biotac_calib.core.errors import FitError, param
from biotac_calib.core.geometry import SKIN_RADIUS_MM
from biotac_calib.core.saved_runs import saved_as
from biotac_calib.estimators.contact_point import METHODS, iter_weighted_sums, log_ratios, undefined_mask

FloatArray = npt.NDArray[np.float64]
F32Array = npt.NDArray[np.float32]
IntArray = npt.NDArray[np.int64]


def exponent_grid(n_min: float = 0.1, n_max: float = 5.0, n_step: float = 0.1) -> FloatArray:
    """Exponents ``n_min, n_min + n_step, ..., <= n_max`` (inclusive, rounded to 1e-9).

    Raises:
        ValueError: Non-positive bounds or step, or ``n_max < n_min``.
        OptionError: More than ``MAX_EXPONENTS`` values.
    """
    if not (n_min > 0 and n_step > 0 and n_max >= n_min):
        raise ValueError(
            f"exponent grid needs 0 < n_min <= n_max and n_step > 0 "
            f"(got {n_min}, {n_max}, {n_step})"
        )
    check_exponent_count(n_min, n_max, n_step)
    count = exponent_count(n_min, n_max, n_step)
    return np.round(n_min + n_step * np.arange(count, dtype=np.float64), 9)


@dataclass(frozen=True)
class MethodSweep:
    """One estimator's errors over the exponent grid.

    Attributes:
        method: ``original`` or ``improved``.
        mean_mm, median_mm, p95_mm: Distance error per exponent (mm), over the scored samples.
        best_index: Index of the exponent with the least mean error (first one on ties).
        best_n: That exponent.
        best_mean_mm, best_median_mm, best_p95_mm: Its in-sample errors.
        heldout_mean_mm, heldout_median_mm, heldout_p95_mm: Errors on held-out presses with n
            chosen on the other folds (NaN with fewer than two presses).
        fold_best_n: The n chosen for each fold.
        undefined: Samples without an estimate for this method (before the common mask).
    """

    method: str = field(metadata=saved_as(key=True))
    mean_mm: FloatArray
    median_mm: FloatArray
    p95_mm: FloatArray
    best_index: int
    best_n: float
    best_mean_mm: float
    best_median_mm: float
    best_p95_mm: float
    heldout_mean_mm: float
    heldout_median_mm: float
    heldout_p95_mm: float
    fold_best_n: tuple[float, ...]
    undefined: int


@dataclass(frozen=True)
class SweepResult:
    """Result of ``sweep_exponent``.

    Attributes:
        exponents: The grid, k.
        methods: Per-method results, keyed ``original`` and ``improved``.
        samples: Samples scored (common to both methods).
        presses: Distinct presses among the scored samples (press id >= 0).
        folds: Folds of the held-out evaluation (0 when it was not possible).
        seed: Seed of the press permutation.
        radius_mm: Skin radius of the projection.
        dropped_truth: Samples left out for a non-finite truth contact.
        dropped_undefined: Samples left out because an estimator was undefined there.
        scored_mask: Which of the input samples were scored.
    """

    exponents: FloatArray
    methods: dict[str, MethodSweep] = field(metadata=saved_as(name="method", meta="methods",
                                                              order="method_order"))
    samples: int
    presses: int
    folds: int
    seed: int
    radius_mm: float
    dropped_truth: int
    dropped_undefined: int
    scored_mask: npt.NDArray[np.bool_] = field(repr=False)

    @property
    def winner(self) -> str:
        """Method with the least mean error at its best exponent."""
        return min(self.methods, key=lambda m: (self.methods[m].best_mean_mm, m))

    def summary(self) -> dict[str, object]:
        """JSON-ready summary (the JSON shape of ``sweep-exponent`` plus held-out)."""
        out: dict[str, object] = {"samples": self.samples}
        for name, m in self.methods.items():
            out[name] = {
                "best_n": round(m.best_n, 6),
                "best_mean_error_mm": round(m.best_mean_mm, 4),
                "best_median_error_mm": round(m.best_median_mm, 4),
                "best_p95_error_mm": round(m.best_p95_mm, 4),
                "heldout_mean_error_mm": _round_or_none(m.heldout_mean_mm),
                "heldout_median_error_mm": _round_or_none(m.heldout_median_mm),
                "heldout_p95_error_mm": _round_or_none(m.heldout_p95_mm),
                "fold_best_n": [round(x, 6) for x in m.fold_best_n],
                "undefined_samples": m.undefined,
            }
        out["presses"] = self.presses
        out["folds"] = self.folds
        return out

    def csv_text(self) -> str:
        """``sweep.csv``: one row per method and exponent, fixed precision."""
        lines = ["method,exponent,mean_error_mm,median_error_mm,p95_error_mm,samples"]
        for name, m in self.methods.items():
            for k, n in enumerate(self.exponents):
                lines.append(
                    f"{name},{n:.4f},{m.mean_mm[k]:.4f},{m.median_mm[k]:.4f},"
                    f"{m.p95_mm[k]:.4f},{self.samples}"
                )
        return "\n".join(lines) + "\n"


def _round_or_none(x: float) -> float | None:
    return None if not np.isfinite(x) else round(float(x), 4)


def _errors_one_exponent(
    sums: F32Array, truth_rows: F32Array, radius: np.float32
) -> F32Array:
    """Project the weighted average (eq. 3.9/3.10) and measure the distance to the truth.

    Works on the un-normalized sums: the radial projection does not depend on the positive
    denominator, which is needed only for x on the cylinder.

    Args:
        sums: n x 4 (sum w x, sum w y, sum w z, sum w), columns contiguous.
        truth_rows: 3 x n true contacts.
        radius: Skin radius (mm).
    """
    X, Y, Z, S = (sums[:, j] for j in range(4))
    ryz = np.sqrt(Y * Y + Z * Z)
    sphere = X >= 0
    r = np.where(sphere, np.sqrt(ryz * ryz + X * X), ryz)
    inv = radius / r
    px = np.where(sphere, X * inv, X / S)
    px -= truth_rows[0]
    px *= px
    py = Y * inv
    py -= truth_rows[1]
    py *= py
    pz = Z * inv
    pz -= truth_rows[2]
    pz *= pz
    px += py
    px += pz
    return np.sqrt(px, out=px)


def sample_errors(
    electrodes_norm: npt.ArrayLike,
    truth_contact_mm: npt.ArrayLike,
    exponents: npt.ArrayLike,
    *,
    radius_mm: float = SKIN_RADIUS_MM,
    chunk: int = 16384,
    methods: Sequence[str] = METHODS,
) -> dict[str, F32Array]:
    """Distance errors (mm) of the methods (default both) for every exponent and sample.

    Args:
        electrodes_norm: m x 19 normalized electrodes.
        truth_contact_mm: m x 3 true contact points on the skin.
        exponents: k exponents (> 0).
        radius_mm: Skin radius.
        chunk: Samples per block (keeps the float32 work arrays in cache).
        methods: Which estimators to score.

    Returns:
        ``{method: k x m}`` float32 (NaN where undefined).
    """
    e = np.asarray(electrodes_norm, dtype=np.float64)
    truth = np.asarray(truth_contact_mm, dtype=np.float32)
    ns = np.atleast_1d(np.asarray(exponents, dtype=np.float64))
    m = e.shape[0]
    out = {name: np.empty((ns.size, m), dtype=np.float32) for name in methods}
    radius = np.float32(radius_mm)
    for start in range(0, m, chunk):
        stop = min(start + chunk, m)
        ec = e[start:stop]
        tc = np.ascontiguousarray(truth[start:stop].T)
        with np.errstate(invalid="ignore", divide="ignore"):
            for name in methods:
                sums = iter_weighted_sums(log_ratios(ec, method=name), ns)  # type: ignore[arg-type]
                for k, s in enumerate(sums):
                    out[name][k, start:stop] = _errors_one_exponent(s, tc, radius)
    return out


def press_folds(press_id: npt.ArrayLike, *, folds: int = 5, seed: int = 0) -> IntArray:
    """Fold of each sample for the held-out score: whole presses per fold.

    The distinct press ids (>= 0) are permuted with ``default_rng(seed)`` and dealt round robin
    into ``min(folds, presses)`` folds. Samples with press id -1 get fold -1; with fewer than two
    presses every sample does.
    """
    press = np.asarray(press_id, dtype=np.int64)
    out = np.full(press.shape, -1, dtype=np.int64)
    presses = np.unique(press[press >= 0])
    k = min(int(folds), presses.size)
    if k < 2:
        return out
    perm = np.random.default_rng(seed).permutation(presses.size)
    fold_of_press = np.empty(presses.size, dtype=np.int64)
    fold_of_press[perm] = np.arange(presses.size) % k
    has = press >= 0
    out[has] = fold_of_press[np.searchsorted(presses, press[has])]
    return out


def sweep_exponent(
    electrodes_norm: npt.ArrayLike,
    truth_contact_mm: npt.ArrayLike,
    press_id: npt.ArrayLike,
    *,
    exponents: npt.ArrayLike | None = None,
    radius_mm: float = SKIN_RADIUS_MM,
    folds: int = 5,
    seed: int = 0,
) -> SweepResult:
    """Score eq. 3.8 and eq. 3.11 over an exponent grid against true contacts.

    Args:
        electrodes_norm: m x 19 normalized electrodes of the samples to score (typically the
            ground truth's valid samples).
        truth_contact_mm: m x 3 true contacts on the skin (mm, BioTac frame).
        press_id: m press indices (>= 0; -1 samples are scored in-sample but never held out).
        exponents: Grid (default ``exponent_grid()``: 0.1 .. 5.0 step 0.1).
        radius_mm: Skin radius of the projection.
        folds: Press folds of the held-out evaluation (capped at the number of presses).
        seed: Seed of the press permutation.

    Returns:
        The ``SweepResult``.

    Raises:
        FitError: No sample can be scored.
    """
    e = np.asarray(electrodes_norm, dtype=np.float64)
    truth = np.asarray(truth_contact_mm, dtype=np.float64)
    press = np.asarray(press_id, dtype=np.int64)
    if e.ndim != 2 or e.shape[1] != 19:
        raise ValueError(f"electrodes must be m x 19, got shape {e.shape}")
    if truth.shape != (e.shape[0], 3) or press.shape != (e.shape[0],):
        raise ValueError("electrodes, truth_contact_mm (m x 3) and press_id (m) must match")
    ns = exponent_grid() if exponents is None else np.atleast_1d(np.asarray(exponents, float))
    if ns.size == 0 or np.any(~np.isfinite(ns)) or np.any(ns <= 0):
        raise ValueError("exponents must be finite and > 0")

    truth_ok = np.all(np.isfinite(truth), axis=1) & np.all(np.isfinite(e), axis=1)
    und = {name: undefined_mask(e, method=name) for name in METHODS}  # type: ignore[arg-type]
    scored = truth_ok & ~und["original"] & ~und["improved"]
    m = int(scored.sum())
    if m == 0:
        raise FitError(
            f"no sample to score the contact estimate on ({e.shape[0]} given, "
            f"{int((~truth_ok).sum())} without truth, {int(und['improved'].sum())} without a "
            f"negative electrode); record presses with force above {param('min_force_n')}"
        )
    errs = sample_errors(e[scored], truth[scored], ns, radius_mm=radius_mm)
    press_s = press[scored]

    presses = np.unique(press_s[press_s >= 0])
    fold_of_sample = press_folds(press_s, folds=folds, seed=seed)
    n_folds = int(fold_of_sample.max()) + 1 if fold_of_sample.size else 0
    n_folds = n_folds if n_folds >= 2 else 0

    results: dict[str, MethodSweep] = {}
    for name in METHODS:
        err = errs[name]
        if not np.all(np.isfinite(err)):  # a projection on the x axis (measure zero): no score
            mean = np.asarray(np.nanmean(err, axis=1, dtype=np.float64), dtype=np.float64)
            q = np.asarray(np.nanpercentile(err, [50, 95], axis=1), dtype=np.float64)
        else:
            mean = np.asarray(err.mean(axis=1, dtype=np.float64), dtype=np.float64)
            q = np.asarray(np.percentile(err, [50, 95], axis=1), dtype=np.float64)
        med, p95 = q[0], q[1]
        best = int(np.nanargmin(mean))
        held_mean = held_med = held_p95 = float("nan")
        fold_n: list[float] = []
        if n_folds:
            # Per fold sums and counts of every exponent's error: k x folds.
            onehot = np.zeros((m, n_folds), dtype=np.float64)
            has = fold_of_sample >= 0
            onehot[np.flatnonzero(has), fold_of_sample[has]] = 1.0
            finite = np.isfinite(err)
            sums = np.where(finite, err, 0).astype(np.float64) @ onehot
            counts = finite.astype(np.float64) @ onehot
            pooled: list[F32Array] = []
            for f in range(n_folds):
                train = np.arange(n_folds) != f
                with np.errstate(invalid="ignore", divide="ignore"):
                    train_mean = sums[:, train].sum(axis=1) / counts[:, train].sum(axis=1)
                kf = int(np.nanargmin(train_mean))
                fold_n.append(float(ns[kf]))
                test = err[kf, fold_of_sample == f]
                pooled.append(test[np.isfinite(test)])
            held = np.concatenate(pooled)
            if held.size:
                held_mean = float(held.mean(dtype=np.float64))
                held_med, held_p95 = (float(v) for v in np.percentile(held, [50, 95]))
        results[name] = MethodSweep(
            method=name, mean_mm=mean, median_mm=med, p95_mm=p95, best_index=best,
            best_n=float(ns[best]),
            best_mean_mm=float(mean[best]), best_median_mm=float(med[best]),
            best_p95_mm=float(p95[best]), heldout_mean_mm=held_mean,
            heldout_median_mm=held_med, heldout_p95_mm=held_p95,
            fold_best_n=tuple(fold_n), undefined=int(und[name].sum()),
        )
    return SweepResult(
        exponents=ns, methods=results, samples=m, presses=int(presses.size), folds=n_folds,
        seed=int(seed), radius_mm=float(radius_mm),
        dropped_truth=int((~truth_ok).sum()),
        dropped_undefined=int((truth_ok & ~scored).sum()),
        scored_mask=scored,
    )


def errors_at(
    electrodes_norm: npt.ArrayLike,
    truth_contact_mm: npt.ArrayLike,
    exponent: float,
    *,
    methods: Sequence[str] = METHODS,
    radius_mm: float = SKIN_RADIUS_MM,
) -> dict[str, FloatArray]:
    """Per-sample distance errors (mm) of the given methods at one exponent (for the plots)."""
    errs = sample_errors(electrodes_norm, truth_contact_mm, [float(exponent)], radius_mm=radius_mm,
                         methods=methods)
    return {name: errs[name][0].astype(np.float64) for name in methods}
