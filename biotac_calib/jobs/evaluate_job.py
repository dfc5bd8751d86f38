"""``biotac-calib evaluate``: contact (mm) and force (N) errors of a calibration against the rig.

Every figure is held out. When the calibration was fitted on the recording being scored (its
provenance names the recording's sha256), the contact exponent, the pdc transfer functions and
the learned estimators are fitted again per press fold (``folds`` folds) and each press is
scored by models fitted without it. On another recording the stored sections are scored as
they are. The learned estimators are always scored (fitted per fold when the calibration has
none), so every evaluation shows what the analytic model leaves on the table.

Force figures come twice: over the linear range (the samples' smallest force up to the fitted
knee, ``linear_max_newton``) and over all forces.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.saved_runs import SavedRun, saved_as
from biotac_calib.evaluate.error_stats import contact_stats, force_stats
from biotac_calib.jobs.fit_pdc_job import PdcRun  # at run time: a saved field's type
from biotac_calib.options import EvaluateOptions, PdcOptions

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.fit.probe_samples import ProbeSamples
    from biotac_calib.groundtruth import Rig
    from biotac_calib.ingest.recording import Recording

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

CONTACT_METHODS = ("original", "improved", "learned")
FORCE_METHODS = ("idw_true_contact", "idw_estimated_contact", "learned", "plain_ridge")
"""``plain_ridge``: the baseline of the learned force (``fit.plain_ridge``), held out the same."""


@dataclass(frozen=True)
class EvaluateRun(SavedRun):
    """What ``evaluate_job`` scored: per sample truths and held-out estimates, and the metrics.

    Attributes:
        sensor: The probed sensor.
        held_out: True when the models were refitted per fold (calibration made on this
            recording), False when the stored sections were scored.
        t_s: Sample times (s from the first scored sample), m.
        press_id: Press of each sample, m.
        force_n: True normal force, m.
        force_estimates_n: Per force method (``FORCE_METHODS``), m estimates.
        contact_mask: Samples scored for contact (force >= ``contact_min_force_n``), m.
        contact_mm: True contacts, m x 3.
        contact_errors_mm: Per contact method (``CONTACT_METHODS``), m errors (NaN outside the
            mask or without an estimate).
        linear_max_newton: Top of the linear range (the pdc knee).
        metrics: The ``--json`` figures.
        electrode_methods: Fig. 3.23's table when asked for, else empty.
        electrode_errors_mm: Per electrode method, the contact errors of its samples.
        electrode_contact_mm: The true contacts of those samples.
        pdc: The pdc transfer functions fitted on all samples, with what figs. 3.24 and 3.25
            draw (pdc against force per region, contacts coloured by pdc in a force band).
        options: The job's options.
        notes: What the job tells the user (the temperature stage it ran).
    """

    KIND: ClassVar[str] = "evaluate"

    sensor: str
    held_out: bool
    t_s: FloatArray
    press_id: IntArray
    force_n: FloatArray
    force_estimates_n: dict[str, FloatArray] = field(
        metadata=saved_as(name="force", order="force_order"))
    contact_mask: npt.NDArray[np.bool_]
    contact_mm: FloatArray
    contact_errors_mm: dict[str, FloatArray] = field(
        metadata=saved_as(name="contact", order="contact_order"))
    linear_max_newton: float
    metrics: dict[str, Any]
    electrode_methods: dict[str, Any] = field(
        default_factory=dict, metadata=saved_as(order="electrode_method_order"))
    electrode_errors_mm: dict[str, FloatArray] = field(
        default_factory=dict, metadata=saved_as(name="electrodes", order="electrode_order"))
    electrode_contact_mm: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    pdc: PdcRun | None = None
    options: EvaluateOptions = field(default_factory=EvaluateOptions)
    notes: list[str] = field(default_factory=list)

    def json_summary(self) -> dict[str, Any]:
        """The JSON ``evaluate`` prints (``metrics``, as ``metrics.json`` holds it)."""
        return dict(self.metrics)

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """None: an evaluation scores a calibration and writes none."""
        return {}

    def summary_lines(self) -> list[str]:
        """The text ``evaluate`` prints."""
        m = self.metrics
        how = "held out per press fold" if self.held_out else "stored calibration"
        lines = [f"sensor {self.sensor}: {m['samples']} samples in {m['presses']} presses ({how})"]
        for name in (n for n in CONTACT_METHODS if n in m["contact"]):  # saved meta: sorted
            s = m["contact"][name]
            lines.append(f"  contact {name:<9} mean {_fmt(s['mean_error_mm'])} mm, median "
                         f"{_fmt(s['median_error_mm'])} mm, p95 {_fmt(s['p95_error_mm'])} mm")
        lines.append(f"  force (linear range up to {m['force']['linear_max_newton']:.2f} N):")
        for name in FORCE_METHODS:
            s = m["force"][name]
            lines.append(f"    {name:<22} mean |e| {_fmt(s['mean_abs_error_n'])} N, median "
                         f"{_fmt(s['median_abs_error_n'])} N, RMSE {_fmt(s['rmse_n'])} N, p95 "
                         f"{_fmt(s['p95_abs_error_n'])} N")
        for name, s in m.get("electrode_methods", {}).items():
            lines.append(f"  electrodes {name:<9} best n {_fmt(s.get('best_n'))}: mean "
                         f"{_fmt(s.get('mean_error_mm'))} mm, held-out "
                         f"{_fmt(s.get('heldout_mean_error_mm'))} mm")
        return lines


def _fmt(x: Any) -> str:
    return "n/a" if x is None else f"{float(x):.3f}"


def _contact_n(cal: Calibration | None, sensor: str, method: str) -> float | None:
    sec = cal.section(sensor, "contact") if cal is not None else None
    if not sec:
        return None
    per = (sec.get("methods") or {}).get(method) or {}
    n = per.get("exponent", sec.get("exponent") if sec.get("method") == method else None)
    return None if n is None else float(n)


def _analytic_contact(samples: ProbeSamples, fold: IntArray, held_out: bool,
                      cal: Calibration | None
                      ) -> tuple[dict[str, FloatArray], dict[int, dict[str, Any]]]:
    """Per sample errors of eq. 3.8 and 3.11 at an n chosen on the other folds (held out), or
    at the calibration's n; and per fold the contact section (winning method and its n) that
    the estimated-contact force uses (key -1: one section for every sample).

    The per-sample errors of every exponent are computed once (``sample_errors``); each fold's
    n is the exponent with the least mean error over the other folds' samples.
    """
    from biotac_calib.fit.exponent import errors_at, exponent_grid, sample_errors

    m = len(samples)
    out = {name: np.full(m, np.nan) for name in ("original", "improved")}
    stored = None if held_out or cal is None else cal.section(samples.sensor_id, "contact")
    if stored is not None:
        for name in out:
            n = _contact_n(cal, samples.sensor_id, name)
            if n is not None:
                out[name] = errors_at(samples.electrodes, samples.contact_mm, n,
                                      methods=(name,), radius_mm=samples.radius_mm)[name]
        return out, {-1: dict(stored)}
    grid = exponent_grid()
    errs = sample_errors(samples.electrodes, samples.contact_mm, grid, radius_mm=samples.radius_mm)
    folds = np.unique(fold[fold >= 0]).tolist()
    # per fold (and the never held-out samples, fold -1) each exponent's summed error and
    # count of defined errors, once: a fold's training mean is the other groups' sums over
    # their counts (nanmean's figure, without copying the k x m errors per fold)
    groups = np.unique(fold)
    member = (fold[:, None] == groups[None, :]).astype(np.float64)
    sums, counts = {}, {}
    for name in out:
        undefined = np.isnan(errs[name])
        sums[name] = np.where(undefined, 0.0, errs[name].astype(np.float64)) @ member
        counts[name] = (~undefined).astype(np.float64) @ member
    sections: dict[int, dict[str, Any]] = {}
    for f in folds:
        others = groups != f
        test = fold == f
        best: dict[str, tuple[float, int]] = {}
        for name in out:
            with np.errstate(invalid="ignore", divide="ignore"):
                train_mean = (sums[name][:, others].sum(axis=1)
                              / counts[name][:, others].sum(axis=1))
            k = int(np.nanargmin(train_mean))
            best[name] = (float(train_mean[k]), k)
            out[name][test] = errs[name][k, test]
        win = min(best, key=lambda n: (best[n][0], n))
        sections[int(f)] = {"method": win, "exponent": float(grid[best[win][1]]),
                            "radius_mm": samples.radius_mm}
    return out, sections


def _pdc_sections(samples: ProbeSamples, fold: IntArray, held_out: bool,
                  cal: Calibration | None, whole: Mapping[str, Any], options: PdcOptions,
                  *, nearest: IntArray, contact_secs: Mapping[int, Mapping[str, Any]]
                  ) -> tuple[list[tuple[npt.NDArray[np.bool_], Mapping[str, Any],
                                        Mapping[str, Any] | None]], float]:
    """(test mask, pdc section, its contact section) per fold, or one stored section for all;
    and the knee.

    ``whole`` is the section fitted on every sample (its knee bounds the linear range when
    the models are refitted per fold); ``nearest`` the electrode nearest each sample's true
    contact (0-based); ``contact_secs`` each fold's contact section: the fold's slopes are
    fitted for eq. 3.14's blend at the contact it estimates, as ``fit-pdc`` fits them.
    """
    from biotac_calib.estimators.force_idw import estimated_contact
    from biotac_calib.fit.pdc_fit import blend_slopes, fit_pdc, pdc_section

    stored = None if held_out or cal is None else cal.section(samples.sensor_id, "pdc")
    if stored is not None:
        return ([(np.ones(len(samples), bool), stored, contact_secs.get(-1))],
                float(stored["linear_max_newton"]))
    parts: list[tuple[npt.NDArray[np.bool_], Mapping[str, Any], Mapping[str, Any] | None]] = []
    for f in np.unique(fold[fold >= 0]).tolist():
        train = samples.subset(fold != f)
        fit = fit_pdc(train, electrode=nearest[fold != f], min_samples=options.min_samples,
                      knee_grid_n=options.knee_grid(), linear_fraction=options.linear_fraction)
        sec = contact_secs.get(int(f), contact_secs.get(-1))
        if sec is not None:
            fit = blend_slopes(fit, train.pdc, train.normal_force_n,
                               estimated_contact(train.electrodes, sec), sec)
        parts.append((np.asarray(fold == f), pdc_section(fit), sec))
    return parts, float(whole["linear_max_newton"])


def evaluate_job(
    recording: Recording,
    rig: Rig,
    calibration: Calibration | None,
    options: EvaluateOptions = EvaluateOptions(),
    *,
    fitted_here: bool = True,
    progress: Callable[[str], None] | None = None,
) -> EvaluateRun:
    """Score a calibration's contact and force estimates on a probe recording.

    Args:
        recording: The probe session.
        rig: Its rig.
        calibration: The calibration (None: every model fitted per fold, as on its own data).
        options: Sensor, folds, thresholds.
        fitted_here: Whether the calibration was fitted on this recording
            (``evaluate_stats.fitted_on``); then every model is refitted per press fold.
        progress: Called with the name of each step as it starts.

    Raises:
        FitError, RigError, RecordingError: From the ground truth and the fits.
    """
    from biotac_calib.calibration import temperature_alphas
    from biotac_calib.evaluate.error_stats import probed_sensor
    from biotac_calib.fit.probe_samples import probe_samples

    step = progress or (lambda _name: None)
    sensor = options.sensor or probed_sensor(recording)
    stream = recording.sensor(sensor)
    alphas, notes = temperature_alphas(calibration, {sensor: stream.n_electrodes})
    alpha = alphas[sensor]
    step("ground truth")
    samples = probe_samples(recording, rig, sensor_id=sensor, alpha=alpha,
                            min_force_n=options.min_force_n, max_offset_mm=options.max_offset_mm)
    run = evaluate_samples(samples, calibration, options,
                           held_out=fitted_here or calibration is None, progress=progress)
    return dataclasses.replace(run, notes=notes)


def evaluate_samples(
    samples: ProbeSamples,
    calibration: Calibration | None,
    options: EvaluateOptions = EvaluateOptions(),
    *,
    held_out: bool = True,
    progress: Callable[[str], None] | None = None,
) -> EvaluateRun:
    """``evaluate_job`` from the probe samples on (no recording needed).

    Args:
        samples: The probed sensor's valid samples (``fit.samples.probe_samples``).
        calibration: The calibration (its ``contact``, ``pdc`` and ``learned`` sections are
            scored as stored unless ``held_out``).
        options: Folds, seed and thresholds.
        held_out: Refit every model per press fold (the calibration was made on these
            samples, or there is none).
        progress: Called with the name of each step as it starts.
    """
    from biotac_calib.estimators.force_idw import estimated_contact, idw_neighbours, idw_of_nearest
    from biotac_calib.fit.exponent import press_folds

    step = progress or (lambda _name: None)
    sensor = samples.sensor_id
    held_out = held_out or calibration is None
    fold = press_folds(samples.press_id, folds=options.folds, seed=options.seed)
    contact_mask = samples.normal_force_n >= options.contact_min_force_n

    step("contact")
    contact_samples = samples.subset(contact_mask)
    c_fold = fold[contact_mask]
    analytic, contact_secs = _analytic_contact(contact_samples, c_fold, held_out, calibration)
    from biotac_calib.jobs.fit_pdc_job import pdc_run

    pdc_opts = PdcOptions(sensor=sensor, min_force_n=options.min_force_n,
                          max_offset_mm=options.max_offset_mm)
    # the 3 electrodes nearest each true contact, once: the pdc fits' assignment (the
    # nearest) and eq. 3.14 at the true contact, on every sample and per fold
    near_true = idw_neighbours(samples.contact_mm)
    pdc_view = pdc_run(samples, pdc_opts, nearest=near_true)  # figs. 3.24/3.25, linear range
    parts, knee = _pdc_sections(samples, fold, held_out, calibration, pdc_view.section(),
                                pdc_opts, nearest=near_true[0][:, 0], contact_secs=contact_secs)
    learned_force, learned_contact = _learned(samples, calibration, options, held_out, knee)
    contact_errors = {name: np.full(len(samples), np.nan) for name in CONTACT_METHODS}
    for name, err in analytic.items():
        contact_errors[name][contact_mask] = err
    d = np.linalg.norm(learned_contact - samples.contact_mm, axis=1)
    contact_errors["learned"][contact_mask] = d[contact_mask]

    step("force")
    idw_true = np.full(len(samples), np.nan)
    idw_est = np.full(len(samples), np.nan)
    est_contact = np.full((len(samples), 3), np.nan)
    for f, sec in contact_secs.items():
        rows = np.ones(len(samples), bool) if f == -1 else fold == f
        est_contact[rows] = estimated_contact(samples.electrodes[rows], sec)
    near_est = idw_neighbours(est_contact)  # once for every fold's rows
    for test, pdc_sec, sec_f in parts:
        idw_true[test] = idw_of_nearest(samples.pdc[test], near_true[0][test],
                                        near_true[1][test], pdc_sec)
        idw_est[test] = idw_of_nearest(samples.pdc[test], near_est[0][test], near_est[1][test],
                                       pdc_sec, contact=sec_f)
    from biotac_calib.fit.plain_ridge import plain_ridge_heldout

    estimates = {"idw_true_contact": idw_true, "idw_estimated_contact": idw_est,
                 "learned": learned_force,
                 "plain_ridge": plain_ridge_heldout(samples.electrodes, samples.pdc,
                                                    samples.normal_force_n, fold,
                                                    min_force_n=options.min_force_n,
                                                    max_force_n=knee)}

    table: dict[str, Any] = {}
    e_errors: dict[str, FloatArray] = {}
    e_contact = np.zeros((0, 3))
    if options.compare_electrode_methods:
        step("electrode methods")
        from biotac_calib.fit.electrode_fit import electrode_method_comparison

        comp = electrode_method_comparison(contact_samples, folds=options.folds,
                                           seed=options.seed)
        table = {k: dict(v) for k, v in comp.table.items()}
        e_errors = {k: np.asarray(v, np.float64) for k, v in comp.errors_mm.items()}
        e_contact = np.asarray(comp.contact_mm, np.float64)
    linear = samples.normal_force_n <= knee
    metrics: dict[str, Any] = {
        "sensor": sensor, "samples": len(samples),
        "presses": int(np.unique(samples.press_id[samples.press_id >= 0]).size),
        "held_out": held_out,
        "contact": {name: contact_stats(contact_errors[name][contact_mask])
                    for name in CONTACT_METHODS},
        "force": {"linear_max_newton": round(knee, 4),
                  **{name: force_stats(est[linear], samples.normal_force_n[linear])
                     for name, est in estimates.items()},
                  "all_forces": {name: force_stats(est, samples.normal_force_n)
                                 for name, est in estimates.items()}},
    }
    if table:
        metrics["electrode_methods"] = table
    t0 = int(samples.t_ns[0]) if len(samples) else 0
    return EvaluateRun(
        sensor=sensor, held_out=held_out, t_s=(samples.t_ns - t0) / 1e9,
        press_id=samples.press_id, force_n=samples.normal_force_n, force_estimates_n=estimates,
        contact_mask=contact_mask, contact_mm=samples.contact_mm,
        contact_errors_mm=contact_errors, linear_max_newton=knee, metrics=metrics,
        electrode_methods=table, electrode_errors_mm=e_errors, electrode_contact_mm=e_contact,
        pdc=pdc_view, options=options)


def _learned(samples: ProbeSamples, cal: Calibration | None, options: EvaluateOptions,
             held_out: bool, knee_n: float) -> tuple[FloatArray, FloatArray]:
    """Held-out learned force and contact per sample (or the stored model's)."""
    from biotac_calib.calibration.sections import learned_section as learned

    stored = None if held_out or cal is None else cal.section(samples.sensor_id, "learned")
    if stored is not None:
        model = learned.model_from_section(stored)
        return (model.predict_force(samples.electrodes, samples.pdc),
                model.predict_contact(samples.electrodes, samples.pdc))
    from biotac_calib.options import LearnedOptions

    # Fitted over the force range the figures score (up to the knee), like eq. 3.14's lines.
    opts = LearnedOptions(sensor=samples.sensor_id, folds=options.folds, seed=options.seed,
                          min_force_n=options.min_force_n, max_force_n=knee_n,
                          max_offset_mm=options.max_offset_mm)
    from biotac_calib.fit.learned_ridge import heldout_predictions

    return heldout_predictions(samples, opts, folds=opts.folds, seed=opts.seed)


