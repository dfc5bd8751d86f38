"""The learned estimators of one probe recording as a library job (``biotac-calib fit-learned``).

``fit_learned_job(recording, rig, options)`` takes the probed sensor's scored samples
(``fit.samples.probe_samples``), fits the force and contact models (``fit.learned.cross_fit``)
and keeps in a ``LearnedRun`` what the figures and the summary draw from: every sample's
held-out predictions, and for comparison on the same press folds the held-out eq. 3.11 contact
(its exponent chosen on the other folds) and a single global line from pdc to force.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import numpy.typing as npt

from biotac_calib.calibration.sections.learned_section import (
    LearnedModel,
    learned_section,
    model_from_section,
)
from biotac_calib.core.saved_runs import SavedRun, saved_as
from biotac_calib.options import LearnedOptions

if TYPE_CHECKING:
    from biotac_calib.fit.learned_ridge import CrossFit
    from biotac_calib.fit.probe_samples import ProbeSamples
    from biotac_calib.groundtruth import Rig
    from biotac_calib.ingest.recording import Recording

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def heldout_analytic_errors(samples: ProbeSamples, fold: npt.ArrayLike, *,
                            exponents: npt.ArrayLike | None = None
                            ) -> tuple[FloatArray, tuple[float, ...]]:
    """Eq. 3.11 (improved) contact error per sample (mm), each fold's exponent chosen on the
    other folds (least mean error, as ``sweep_exponent``); NaN where eq. 3.11 has no estimate
    or the sample is in no fold. Returns the errors and each fold's exponent."""
    from biotac_calib.fit.exponent import exponent_grid, sample_errors

    ns = exponent_grid() if exponents is None else np.asarray(exponents, np.float64)
    k = np.asarray(fold, dtype=np.int64)
    err = sample_errors(samples.electrodes, samples.contact_mm, ns,
                        radius_mm=samples.radius_mm)["improved"]
    out = np.full(k.shape, np.nan)
    chosen: list[float] = []
    with np.errstate(invalid="ignore"):
        for f in range(int(k.max()) + 1 if k.size else 0):
            train = (k >= 0) & (k != f)
            best = int(np.nanargmin(np.nanmean(err[:, train], axis=1)))
            out[k == f] = err[best, k == f]
            chosen.append(float(ns[best]))
    return out, tuple(chosen)


def heldout_linear_force(samples: ProbeSamples, fold: npt.ArrayLike, *, max_force_n: float
                         ) -> FloatArray:
    """The simple baseline: one line from pdc to force for the whole skin, fitted
    (``numpy.polynomial.Polynomial.fit``) on the other folds' samples up to ``max_force_n``,
    clipped at 0 N; NaN for samples in no fold."""
    from numpy.polynomial import Polynomial

    k = np.asarray(fold, dtype=np.int64)
    f, p = samples.normal_force_n, samples.pdc
    out = np.full(k.shape, np.nan)
    for g in range(int(k.max()) + 1 if k.size else 0):
        train = (k >= 0) & (k != g) & (f <= max_force_n)
        line = Polynomial.fit(p[train], f[train], 1)
        out[k == g] = np.maximum(line(p[k == g]), 0.0)
    return out


@dataclass(frozen=True)
class LearnedRun(SavedRun):
    """The learned estimators of one recording: the model, the held-out predictions behind its
    figures, and the options.

    Attributes:
        model: Fitted on every sample.
        force_n, contact_mm, press_id: The samples' truth and presses (m, m x 3, m).
        fold: Press fold of each sample (-1: never held out).
        heldout_force_n, heldout_contact_mm: Held-out learned predictions (N; mm, on the skin).
        baseline_force_n: Held-out single line pdc -> force (N).
        analytic_error_mm: Held-out eq. 3.11 contact error (mm; NaN: no estimate).
        analytic_fold_n: Exponent of eq. 3.11 chosen for each fold.
        degrees, alphas: The grid; cv_force, cv_contact: the final choice's cross-validation
            errors over it (N, mm; degrees x alphas).
        fold_choices: Per fold (degree_force, alpha_force, degree_contact, alpha_contact).
        counts: The ground truth's sample counts; presses: the presses it found.
        options: The job's options.
    """

    KIND: ClassVar[str] = "learned"

    model: LearnedModel = field(metadata=saved_as(codec=(learned_section, model_from_section)))
    force_n: FloatArray
    contact_mm: FloatArray
    press_id: IntArray
    fold: IntArray
    heldout_force_n: FloatArray
    heldout_contact_mm: FloatArray
    baseline_force_n: FloatArray
    analytic_error_mm: FloatArray
    analytic_fold_n: tuple[float, ...]
    degrees: tuple[int, ...]
    alphas: FloatArray
    cv_force: FloatArray
    cv_contact: FloatArray
    fold_choices: tuple[tuple[int, float, int, float], ...]
    counts: dict[str, int] = field(default_factory=dict)
    presses: int = 0
    options: LearnedOptions = field(default_factory=LearnedOptions)

    @classmethod
    def of(cls, samples: ProbeSamples, fit: CrossFit, options: LearnedOptions) -> LearnedRun:
        """The run of a cross fit with its comparisons on the same folds."""
        assert fit.model is not None
        analytic, fold_n = heldout_analytic_errors(samples, fit.fold)
        truth = samples.truth
        return cls(model=fit.model, force_n=samples.normal_force_n, contact_mm=samples.contact_mm,
                   press_id=samples.press_id, fold=fit.fold, heldout_force_n=fit.force_n,
                   heldout_contact_mm=fit.contact_mm,
                   baseline_force_n=heldout_linear_force(samples, fit.fold,
                                                         max_force_n=options.max_force_n),
                   analytic_error_mm=analytic, analytic_fold_n=fold_n, degrees=fit.degrees,
                   alphas=fit.alphas, cv_force=fit.cv_force, cv_contact=fit.cv_contact,
                   fold_choices=fit.fold_choices, counts=dict(samples.counts),
                   presses=len(truth.presses) if truth is not None else 0, options=options)

    @property
    def learned_contact_error_mm(self) -> FloatArray:
        """Held-out learned contact error per sample (mm)."""
        return np.asarray(np.linalg.norm(self.heldout_contact_mm - self.contact_mm, axis=1))

    def metrics(self) -> dict[str, Any]:
        """Held-out figures: force (learned and the single line) over the fitted range and
        over all forces; contact (learned and eq. 3.11) over the samples both estimate."""
        from biotac_calib.fit.learned_ridge import contact_metrics, force_metrics

        in_range = self.force_n <= self.options.max_force_n
        both = np.isfinite(self.analytic_error_mm) & np.isfinite(self.learned_contact_error_mm)
        return {
            "force": {
                "max_force_n": self.options.max_force_n, "samples": int(in_range.sum()),
                "learned": force_metrics(self.heldout_force_n[in_range], self.force_n[in_range]),
                "linear_pdc": force_metrics(self.baseline_force_n[in_range],
                                            self.force_n[in_range]),
                "all_forces": {"samples": int(self.force_n.size), "learned": force_metrics(
                    self.heldout_force_n, self.force_n)}},
            "contact": {
                "samples": int(both.sum()),
                "learned": contact_metrics(self.learned_contact_error_mm[both]),
                "improved": {**contact_metrics(self.analytic_error_mm[both]),
                             "fold_n": list(self.analytic_fold_n)}},
        }

    def notes(self) -> list[str]:
        """What the ground truth dropped, for the user."""
        c, o = self.counts, self.options
        if not c:
            return []
        return [f"ground truth: {c['samples']} tactile samples, {self.presses} presses, "
                f"{c['valid']} valid; dropped: {c['outside_overlap']} outside the common time "
                f"span, {c['tag_gap']} in tag gaps, {c['wrench_gap']} in wrench gaps, "
                f"{c['off_surface']} with the tip > {o.max_offset_mm:g} mm off the skin, "
                f"{c['below_force']} below {o.min_force_n:g} N in presses"]

    def summary_lines(self) -> list[str]:
        """The text ``fit-learned`` prints."""
        m, mod = self.metrics(), self.model
        f, c = m["force"], m["contact"]
        lf, bf, af = f["learned"], f["linear_pdc"], f["all_forces"]["learned"]
        lc, ic = c["learned"], c["improved"]
        k = self.options.folds
        fitted = (f" (the fits use {mod.samples} of them, evenly spaced)"
                  if mod.samples < self.force_n.size else "")
        return [
            f"sensor {self.options.sensor}: {self.force_n.size} samples in {mod.presses} "
            f"presses{fitted}; held out by press ({k} folds, degree and alpha chosen on the "
            "other folds)",
            f"  force (<= {f['max_force_n']:g} N, {f['samples']} samples): learned median "
            f"{lf['median_abs_error_n']:.3f} N, mean {lf['mean_abs_error_n']:.3f} N, RMSE "
            f"{lf['rmse_n']:.3f} N, p95 {lf['p95_abs_error_n']:.3f} N; one pdc line: median "
            f"{bf['median_abs_error_n']:.3f} N",
            f"  force (all forces): learned median {af['median_abs_error_n']:.3f} N, mean "
            f"{af['mean_abs_error_n']:.3f} N",
            f"  contact ({c['samples']} samples): learned mean {lc['mean_error_mm']:.2f} mm, "
            f"median {lc['median_error_mm']:.2f} mm, p95 {lc['p95_error_mm']:.2f} mm; eq. 3.11 "
            f"mean {ic['mean_error_mm']:.2f} mm, median {ic['median_error_mm']:.2f} mm, p95 "
            f"{ic['p95_error_mm']:.2f} mm",
            f"  model: force degree {mod.degree_force}, alpha {mod.alpha_force:g}; contact "
            f"degree {mod.degree_contact}, alpha {mod.alpha_contact:g}",
        ]

    def json_summary(self, *, outputs: list[Path] | None = None) -> dict[str, Any]:
        """The JSON ``fit-learned`` prints."""
        mod = self.model
        return {"sensor": self.options.sensor, "samples": mod.samples, "presses": mod.presses,
                "folds": self.options.folds, **self.metrics(),
                "model": {"degree_force": mod.degree_force, "alpha_force": mod.alpha_force,
                          "degree_contact": mod.degree_contact,
                          "alpha_contact": mod.alpha_contact},
                "outputs": [str(p) for p in outputs or []]}

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """The probed sensor's ``learned`` section (the model)."""
        return {self.options.sensor: {"learned": learned_section(self.model)}}

    def calibration_line(self, path: Path) -> str:
        """Where the calibration went."""
        return f"calibration: {path} (learned: {self.options.sensor})"


def learned_run(samples: ProbeSamples, options: LearnedOptions) -> LearnedRun:
    """Fit and score the learned estimators on probe samples (no recording needed).

    Raises:
        FitError: Fewer than 3 press folds, or no sample in the force range.
    """
    from biotac_calib.fit.learned_ridge import cross_fit

    return LearnedRun.of(samples, cross_fit(samples, options), options)


def fit_learned_job(
    recording: Recording,
    rig: Rig,
    options: LearnedOptions,
    *,
    alpha: npt.ArrayLike | None = None,
    progress: Callable[[str], None] | None = None,
) -> LearnedRun:
    """``biotac-calib fit-learned`` as a library call.

    Args:
        recording: The probe session.
        rig: Its rig.
        options: Sensor, grid, force range, offset limit, folds and seed.
        alpha: Temperature coefficients of the sensor (None: no temperature stage).
        progress: Called with the name of each step as it starts.

    Raises:
        RigError, TopicError, RecordingError: From the ground truth.
        FitError: No sample, too few presses, or the probe did not press the sensor.
    """
    from biotac_calib.fit.probe_samples import probe_samples

    step = progress or (lambda _name: None)
    step("ground truth")
    samples = probe_samples(recording, rig, sensor_id=options.sensor, alpha=alpha,
                            min_force_n=options.min_force_n, max_offset_mm=options.max_offset_mm)
    step("learned estimators (nested press folds)")
    return dataclasses.replace(learned_run(samples, options), options=options)
