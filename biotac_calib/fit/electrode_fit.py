"""Electrode calibration of thesis 3.4.4: transfer functions and minima, and their comparison.

Three methods make all electrodes weigh alike in the contact estimate (eq. 3.8/3.11):

- ``absolute``: per electrode a polynomial (degree 3, ``numpy.polynomial.Polynomial.fit`` in a
  scaled domain) from the normalized electrode value to the measured normal force, fitted on the
  samples whose true contact is nearest to that electrode on the skin and in which it is
  pressed (e < 0: the only values the transfer is applied to);
- ``partial``: the same against the electrode's partial force of eq. 3.12;
- ``minimum``: e_i / e_i,min (eq. 3.13), the minima taken over presses all over the surface
  (no rig needed).

An electrode with fewer than ``min_samples`` samples is flagged (``calibrated`` false) and left
uncalibrated, never fitted on a handful of points. How the calibrated values replace e* is
``biotac_calib.pipeline.electrode_stage`` (re-exported here: ``calibrated_values``,
``check_electrodes_section``). ``electrode_method_comparison`` is fig. 3.23: uncalibrated and the
three methods, each at its own best exponent, in-sample and on held-out presses.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import FitError, OptionError, param
from biotac_calib.core.geometry import N_ELECTRODES, nearest_electrodes
from biotac_calib.pipeline.electrode_stage import (
    MAX_DEGREE,
    METHODS,
    POLYNOMIAL_METHODS,
    ElectrodeCalibration,
    calibrated_values,
    check_electrodes_section,
    from_section,
    section_of,
)

if TYPE_CHECKING:
    from biotac_calib.fit.probe_samples import ProbeSamples

__all__ = [
    "COMPARED_METHODS", "METHODS", "POLYNOMIAL_METHODS", "ElectrodeFit", "MethodComparison",
    "MethodRow",
    "assign_electrodes", "calibrated_values", "check_electrodes_section",
    "electrode_method_comparison", "electrode_minima", "electrode_section", "fit_electrodes",
    "fit_from_section", "partial_forces",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

ElectrodeFit = ElectrodeCalibration
"""A fitted electrode calibration (``pipeline.electrodes.ElectrodeCalibration``)."""

COMPARED_METHODS: tuple[str, ...] = ("none", *METHODS)
"""Rows of the fig. 3.23 comparison: uncalibrated, then the three methods."""


def assign_electrodes(contact_mm: npt.ArrayLike) -> IntArray:
    """The electrode (0-based) nearest to each true contact on the skin surface (m)."""
    c = np.asarray(contact_mm, dtype=np.float64).reshape(-1, 3)
    return nearest_electrodes(c, 1, on_surface=True)[0][:, 0]


def partial_forces(electrodes_norm: npt.ArrayLike, force_n: npt.ArrayLike) -> FloatArray:
    """Eq. 3.12: F_i = e_i* F / sum_j e_j* over the negative electrodes (m x 19, N).

    Electrodes that did not drop (e >= 0) get 0; so does every electrode of a sample with no
    negative electrode.
    """
    e = np.asarray(electrodes_norm, dtype=np.float64)
    f = np.asarray(force_n, dtype=np.float64).reshape(-1)
    neg = np.where(e < 0, e, 0.0)
    total = neg.sum(axis=1)
    share = np.divide(neg, total[:, None], out=np.zeros_like(neg), where=total[:, None] < 0)
    return share * f[:, None]


def _check_fit_args(method: str, degree: int, min_samples: int) -> None:
    if method not in METHODS:
        raise OptionError("method", f"must be one of {', '.join(METHODS)}, not {method!r}")
    if isinstance(degree, bool) or not isinstance(degree, int) or not 1 <= degree <= MAX_DEGREE:
        raise OptionError("degree", f"must be an integer 1..{MAX_DEGREE}, not {degree!r}")
    if isinstance(min_samples, bool) or not isinstance(min_samples, int) or (
            min_samples < degree + 1):
        raise OptionError("min_samples", f"must be an integer >= degree + 1 ({degree + 1}), "
                                         f"not {min_samples!r}")


def _electrodes_of(source: ProbeSamples | npt.ArrayLike) -> FloatArray:
    raw = getattr(source, "electrodes", source)
    e = np.asarray(raw, dtype=np.float64)
    if e.ndim != 2 or e.shape[1] != N_ELECTRODES:
        raise ValueError(f"electrodes must be m x {N_ELECTRODES}, got shape {e.shape}")
    return e


def electrode_minima(electrodes_norm: ProbeSamples | npt.ArrayLike, *, min_samples: int = 50,
                     degree: int = 3) -> ElectrodeFit:
    """Eq. 3.13's minima: each electrode's least normalized value over presses all over the
    surface (a ProbeSamples, or m x 19 normalized electrodes, e.g. a replay's contact samples).

    An electrode is calibrated when it was negative in at least ``min_samples`` samples;
    ``samples`` counts those.
    """
    e = _electrodes_of(electrodes_norm)
    negative = (e < 0).sum(axis=0).astype(np.int64)
    calibrated = negative >= min_samples
    minima = np.where(calibrated, e.min(axis=0, initial=0.0), np.nan)
    nan = np.full(N_ELECTRODES, np.nan)
    return ElectrodeFit(
        method="minimum", degree=degree, min_samples=min_samples, calibrated=calibrated,
        samples=negative, residual_n=nan, domain=np.full((N_ELECTRODES, 2), np.nan),
        coef=np.full((N_ELECTRODES, degree + 1), np.nan), minima=minima)


def fit_targets(samples: ProbeSamples, *, method: str,
                assigned: IntArray | None = None) -> FloatArray:
    """The force each sample's assigned electrode is fitted to (m, N): the measured normal
    force (absolute) or that electrode's partial force of eq. 3.12 (partial). ``assigned``:
    the samples' ``assign_electrodes``, if the caller has them."""
    if method == "absolute":
        return np.asarray(samples.normal_force_n, dtype=np.float64)
    idx = assign_electrodes(samples.contact_mm) if assigned is None else assigned
    part = partial_forces(samples.electrodes, samples.normal_force_n)
    return part[np.arange(idx.size), idx]


def fit_electrodes(
    samples: ProbeSamples,
    *,
    method: str,
    degree: int = 3,
    min_samples: int = 50,
    minima_from: ProbeSamples | npt.ArrayLike | None = None,
) -> ElectrodeFit:
    """Calibrate the 19 electrodes with one method of 3.4.4.

    Args:
        samples: The probe samples (normalized electrodes, true contacts and forces).
        method: ``absolute``, ``partial`` (eq. 3.12) or ``minimum`` (eq. 3.13).
        degree: Degree of the transfer polynomials.
        min_samples: Fewest samples an electrode needs to be calibrated (samples assigned to
            it with the electrode pressed, e < 0; for minimum: with it negative); the others
            are flagged and left uncalibrated.
        minima_from: For ``minimum``: where to take the minima (ProbeSamples or m x 19
            normalized electrodes, e.g. presses by hand all over the surface); default
            ``samples``.

    Raises:
        OptionError: An unknown method, a bad degree or ``min_samples``.
    """
    _check_fit_args(method, degree, min_samples)
    if method == "minimum":
        return electrode_minima(samples if minima_from is None else minima_from,
                                min_samples=min_samples, degree=degree)
    e = _electrodes_of(samples)
    idx = assign_electrodes(samples.contact_mm)
    target = fit_targets(samples, method=method, assigned=idx)
    counts = np.zeros(N_ELECTRODES, dtype=np.int64)
    calibrated = np.zeros(N_ELECTRODES, dtype=bool)
    residual = np.full(N_ELECTRODES, np.nan)
    domain = np.full((N_ELECTRODES, 2), np.nan)
    coef = np.full((N_ELECTRODES, degree + 1), np.nan)
    for i in range(N_ELECTRODES):
        sel = idx == i
        x, y = e[sel, i], target[sel]
        # Only pressed values: the calibrated values evaluate f_i at e_i < 0 alone (bulges
        # are scaled linearly), and eq. 3.12 gives a bulging electrode no force at all.
        ok = np.isfinite(x) & np.isfinite(y) & (x < 0)
        x, y = x[ok], y[ok]
        counts[i] = x.size
        if x.size < min_samples or np.unique(x).size <= degree:
            continue
        p = np.polynomial.Polynomial.fit(x, y, degree)
        calibrated[i] = True
        domain[i] = p.domain
        coef[i] = p.coef
        residual[i] = float(np.sqrt(np.mean((p(x) - y) ** 2)))
    return ElectrodeFit(method=method, degree=degree, min_samples=min_samples,
                        calibrated=calibrated, samples=counts, residual_n=residual, domain=domain,
                        coef=coef, minima=np.full(N_ELECTRODES, np.nan))


def electrode_section(fit: ElectrodeFit) -> dict[str, Any]:
    """The ``sensors.<id>.electrodes`` section of a fit (plain data)."""
    return section_of(fit)


def fit_from_section(section: Mapping[str, Any], *, where: str = "electrodes") -> ElectrodeFit:
    """The fit a section holds (checked; ``CalibrationFileError`` naming the bad key)."""
    return from_section(section, where=where)


# ---------------------------------------------------------------------------------------------
# fig. 3.23: the methods compared


class MethodRow(TypedDict):
    """One row of the fig. 3.23 table (eq. 3.11 with one electrode calibration)."""

    best_n: float
    mean_error_mm: float
    heldout_mean_error_mm: float | None


@dataclass(frozen=True)
class MethodComparison:
    """Uncalibrated and the three methods scored with eq. 3.11 (``improved``).

    Attributes:
        table: Per method ``{best_n, mean_error_mm, heldout_mean_error_mm}`` (held-out None
            with fewer than two presses).
        errors_mm: Per method, the in-sample errors at its best n over the scored samples.
        contact_mm: The scored samples' true contacts, m x 3.
        samples: Samples scored (those every method has an estimate for).
        folds: Press folds of the held-out figures (0: none).
    """

    table: dict[str, MethodRow]
    errors_mm: dict[str, FloatArray]
    contact_mm: FloatArray
    samples: int
    folds: int


def _values(method: str, fit: ElectrodeFit | None, e: FloatArray) -> FloatArray:
    return e if fit is None or method == "none" else fit.values(e)


def _fit_for(method: str, samples: ProbeSamples, *, degree: int, min_samples: int
             ) -> ElectrodeFit | None:
    if method == "none":
        return None
    return fit_electrodes(samples, method=method, degree=degree, min_samples=min_samples)


def _heldout_mean(method: str, samples: ProbeSamples, fold: IntArray, n_folds: int,
                  ns: FloatArray, *, degree: int, min_samples: int) -> float:
    """Mean error on held-out presses: per fold, the calibration fitted and n chosen on the
    other folds, the fold scored at that n (NaN when no fold could be scored)."""
    from biotac_calib.fit.exponent import sample_errors

    e = np.asarray(samples.electrodes, dtype=np.float64)
    truth = np.asarray(samples.contact_mm, dtype=np.float64)
    pooled: list[npt.NDArray[np.float32]] = []
    for f in range(n_folds):
        train, test = fold != f, fold == f
        fit = _fit_for(method, samples.subset(train), degree=degree, min_samples=min_samples)
        errs = sample_errors(_values(method, fit, e), truth, ns, radius_mm=samples.radius_mm,
                             methods=("improved",))["improved"]
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # an exponent with no finite error
            train_mean = np.nanmean(errs[:, train], axis=1)
        if not np.isfinite(train_mean).any():
            continue
        err = errs[int(np.nanargmin(train_mean)), test]
        pooled.append(err[np.isfinite(err)])
    held = np.concatenate(pooled) if pooled else np.zeros(0, np.float32)
    return float(held.mean(dtype=np.float64)) if held.size else float("nan")


def electrode_method_comparison(
    samples: ProbeSamples,
    *,
    folds: int = 5,
    seed: int = 0,
    exponents: npt.ArrayLike | None = None,
    methods: Sequence[str] = COMPARED_METHODS,
    degree: int = 3,
    min_samples: int = 50,
) -> MethodComparison:
    """Fig. 3.23: the contact error of eq. 3.11 with uncalibrated and calibrated electrodes.

    In-sample, each method is fitted on all samples and ``sweep_exponent`` picks its best n on
    them. Held-out, the presses are split into ``folds`` (``press_folds``, seeded): for each
    fold the calibration is fitted and n chosen (the sweep's arithmetic, eq. 3.11 only) on the
    other folds, then the fold is scored at that n; every press is scored once (uncalibrated:
    the sweep's own held-out figure, nothing to refit). All methods are scored on
    the samples where each of them has an estimate (a calibration can map an electrode's drop
    to zero force).

    Raises:
        FitError: No sample every method can score.
    """
    from biotac_calib.estimators.contact_point import undefined_mask
    from biotac_calib.fit.exponent import errors_at, exponent_grid, press_folds, sweep_exponent

    unknown = [m for m in methods if m not in COMPARED_METHODS]
    if unknown:
        raise OptionError("methods", f"has {unknown[0]!r}; choose from "
                                     f"{', '.join(COMPARED_METHODS)}")
    e = _electrodes_of(samples)
    truth = np.asarray(samples.contact_mm, dtype=np.float64)
    full = {m: _fit_for(m, samples, degree=degree, min_samples=min_samples) for m in methods}
    values = {m: _values(m, full[m], e) for m in methods}
    ok = np.all(np.isfinite(truth), axis=1)
    for v in values.values():
        ok &= ~undefined_mask(v, method="improved") & ~undefined_mask(v, method="original")
    if not ok.any():
        raise FitError(f"no sample to compare the electrode calibrations on ({e.shape[0]} "
                       f"given, none with a pressed electrode); lower {param('min_force_n')}")
    sub = samples.subset(ok)
    e, truth, press = e[ok], truth[ok], np.asarray(sub.press_id)
    radius = float(samples.radius_mm)
    fold = press_folds(press, folds=folds, seed=seed)
    n_folds = int(fold.max()) + 1 if fold.size and fold.max() >= 1 else 0
    table: dict[str, MethodRow] = {}
    errors: dict[str, FloatArray] = {}
    ns = exponent_grid() if exponents is None else np.atleast_1d(np.asarray(exponents, float))
    for m in methods:
        swept = sweep_exponent(values[m][ok], truth, press, exponents=ns, radius_mm=radius,
                               folds=folds if m == "none" else 1, seed=seed)
        best = swept.methods["improved"]
        errors[m] = errors_at(values[m][ok], truth, best.best_n, methods=("improved",),
                              radius_mm=radius)["improved"]
        if m == "none" or not n_folds:  # no refit: the sweep's own held-out figure is the one
            held_mean = best.heldout_mean_mm
        else:
            held_mean = _heldout_mean(m, sub, fold, n_folds, ns, degree=degree,
                                      min_samples=min_samples)
        table[m] = {"best_n": float(best.best_n), "mean_error_mm": float(best.best_mean_mm),
                    "heldout_mean_error_mm": float(held_mean) if np.isfinite(held_mean) else None}
    return MethodComparison(table=table, errors_mm=errors, contact_mm=truth,
                            samples=int(ok.sum()), folds=n_folds)
