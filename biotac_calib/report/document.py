"""What the report says, once: the verdicts, each part's tables, figures and advice.

``report_document`` turns a run (and the figures drawn for it) into a ``Document``; the HTML
(``report.html``) and the PDF (``report.pdf``) are two renderings of the same document, so
they carry the same content.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from biotac_calib.report.verdicts import (
    ATTENTION,
    BUILTIN_SENSOR,
    NOT_CALIBRATED,
    NOT_SCORED,
    PASS,
    Metric,
    Verdict,
    headline_metrics,
    verdicts,
)

if TYPE_CHECKING:
    from biotac_calib.report.figures import DrawnFigures
    from biotac_calib.report.run import ReportRun


@dataclass(frozen=True)
class Table:
    """A table: caption, header and rows of text cells."""

    caption: str
    header: list[str]
    rows: list[list[str]]


@dataclass(frozen=True)
class Figure:
    """A drawn figure: its PNG and the caption naming the thesis figure."""

    key: str
    png: Path
    caption: str


@dataclass
class Section:
    """One part of the report."""

    key: str
    title: str
    intro: str = ""
    verdict: Verdict | None = None
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass
class Document:
    """The whole report."""

    title: str
    subtitle: str
    inputs: list[str]
    verdicts: list[Verdict]
    sections: list[Section]
    missing_figures: list[tuple[str, str]]
    steps: Table
    files: list[str]


def fmt(x: Any, digits: int = 3) -> str:
    """A number with fixed precision ("-" for None/NaN); other values as text."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return f"{int(x):,}"
    if isinstance(x, (float, np.floating)):
        return "-" if not np.isfinite(x) else f"{float(x):.{digits}f}"
    return str(x)


STATUS_TEXT = {PASS: "pass", ATTENTION: "attention", NOT_CALIBRATED: "not calibrated",
               BUILTIN_SENSOR: "built-in sensor", NOT_SCORED: "not scored"}


def verdict_value(v: Verdict) -> str:
    if v.value is None:
        return "-"
    unit = f" {v.unit}" if v.unit else ""
    return f"{fmt(v.value)}{unit}"


def _fig(drawn: DrawnFigures, key: str) -> Figure | None:
    from biotac_calib.report.figures import SPECS

    if key not in drawn.files:
        return None
    spec = SPECS[key]
    thesis = f" (thesis fig. {spec.thesis})" if spec.thesis else ""
    return Figure(key, drawn.files[key], f"{spec.caption}{thesis}")


def _temperature(run: ReportRun) -> list[Table]:
    t = run.temperature
    if t is None:
        return []
    rows = [[sid, fmt(f.n_idle), fmt(f.n_samples), fmt(f.tdc_range_counts, 0),
             fmt(float(np.mean(f.drift_before_counts)), 1),
             fmt(float(np.mean(f.drift_after_counts)), 2),
             fmt(float(np.nanmean(f.r2)), 4), fmt(float(np.median(f.residual_counts)), 2)]
            for sid, f in t.sensors.items()]
    alpha_rows = [[sid, *(fmt(a, 3) for a in f.alpha)] for sid, f in t.sensors.items()]
    n = max(f.alpha.size for f in t.sensors.values())
    return [Table("Temperature fit per finger (eq. 3.6, least squares on idle samples)",
                  ["sensor", "idle samples", "samples", "tdc range (counts)",
                   "drift before (counts)", "drift after (counts)", "mean R²",
                   "median residual (counts)"], rows),
            Table("alpha_i per electrode (counts per tdc count)",
                  ["sensor", *(f"E{i + 1}" for i in range(n))], alpha_rows)]


def _replay(run: ReportRun) -> list[Table]:
    if run.replay is None:
        return []
    rows = []
    for sid, tr in run.replay.traces.items():
        rows.append([sid, fmt(len(tr.contacts_s)), fmt(len(tr.state_contacts_s)),
                     fmt(int(tr.reset_t_s.size)), fmt(int(tr.auto_reset_t_s.size)),
                     fmt(tr.idle_pdc_median, 2), fmt(tr.temperature_compensated)])
    return [Table("Preprocessing replay per finger (fig. 3.6: temperature, EMA filter, "
                  "normalization)", ["sensor", "contacts (contact())", "contacts (state "
                  "machine)", "offset resets", "stuck-offset resets", "idle pdc median "
                  "(counts)", "temperature compensated"], rows)]


def _contact(run: ReportRun, m: Mapping[str, Metric]) -> list[Table]:
    tables = []
    if run.sweep is not None:
        res = run.sweep.result
        tables.append(Table(
            f"Exponent sweep n = {run.sweep.options.n_min:g}..{run.sweep.options.n_max:g} "
            f"(fig. 3.18), {res.samples:,} samples in {res.presses} presses",
            ["method", "best n", "mean (mm)", "median (mm)", "p95 (mm)", "held-out mean (mm)"],
            [[name, fmt(ms.best_n, 2), fmt(ms.best_mean_mm), fmt(ms.best_median_mm),
              fmt(ms.best_p95_mm), fmt(ms.heldout_mean_mm)]
             for name, ms in res.methods.items()]))
    if run.evaluate is not None:
        rows = []
        from biotac_calib.jobs.evaluate_job import CONTACT_METHODS

        contact = run.evaluate.metrics["contact"]  # a loaded run's is sorted: the fixed order
        for method, s in ((k, contact[k]) for k in CONTACT_METHODS if k in contact):
            noise = m.get(f"contact.{method}.mean_error_mm")
            rows.append([method, fmt(s.get("mean_error_mm")),
                         fmt(noise.noise if noise else None), fmt(s.get("median_error_mm")),
                         fmt(s.get("p95_error_mm")), fmt(s.get("rmse_mm")),
                         fmt(s.get("samples"))])
        tables.append(Table("Contact error held out per press fold (evaluate); ± is the "
                            "standard error over presses",
                            ["estimator", "mean (mm)", "± (mm)", "median (mm)", "p95 (mm)",
                             "RMSE (mm)", "samples"], rows))
    if run.contact:
        c = run.contact
        tables.append(Table("The calibration's contact section",
                            ["method", "exponent n", "skin radius (mm)", "source"],
                            [[str(c.get("method")), fmt(c.get("exponent"), 2),
                              fmt(c.get("radius_mm"), 1),
                              str(c.get("source", "fitted on the probe session"))]]))
    return tables


def _electrodes(run: ReportRun) -> list[Table]:
    tables = []
    if run.electrodes:
        rows = []
        for method, er in run.electrodes.items():
            sec = er.section()
            flagged = sec.get("flagged") or sec.get("flagged_electrodes") or []
            rows.append([method, "polynomial, degree 3" if er.fit.polynomial else "minima",
                         fmt(len(flagged)), ", ".join(str(x) for x in flagged) or "-"])
        tables.append(Table("Electrode calibrations fitted (3.4.4)",
                            ["method", "model", "flagged electrodes", "which"], rows))
    if run.evaluate is not None and run.evaluate.electrode_methods:
        em = run.evaluate.electrode_methods
        rows = [[name, fmt(s.get("best_n"), 2), fmt(s.get("mean_error_mm")),
                 fmt(s.get("heldout_mean_error_mm"))] for name, s in em.items()]
        tables.append(Table("Contact error with each electrode method (fig. 3.23), eq. 3.11 at "
                            "each method's best n", ["electrodes", "best n", "mean (mm)",
                                                     "held-out mean (mm)"], rows))
    return tables


def _force(run: ReportRun, m: Mapping[str, Metric]) -> list[Table]:
    tables = []
    ev = run.evaluate
    if ev is not None:
        names = {"idw_estimated_contact": "eq. 3.14 at the estimated contact",
                 "idw_true_contact": "eq. 3.14 at the true contact", "learned": "learned",
                 "plain_ridge": "plain quadratic ridge (baseline)"}
        for scope, title in (("fitted", f"over the fitted range (0-{ev.linear_max_newton:.2f} "
                                        "N)"), ("all_forces", "over all forces")):
            src = ev.metrics["force"] if scope == "fitted" else ev.metrics["force"].get(
                "all_forces", {})
            rows = []
            for method, label in names.items():
                s = src.get(method)
                if not s:
                    continue
                noise = m.get(f"force.{method}.mean_abs_error_n") if scope == "fitted" else None
                rows.append([label, fmt(s.get("mean_abs_error_n")),
                             fmt(noise.noise if noise else None),
                             fmt(s.get("median_abs_error_n")), fmt(s.get("p95_abs_error_n")),
                             fmt(s.get("rmse_n")), fmt(s.get("samples"))])
            tables.append(Table(f"Normal force error held out per press fold, {title}",
                                ["estimator", "mean (N)", "± (N)", "median (N)", "p95 (N)",
                                 "RMSE (N)", "samples"], rows))
    if run.pdc is not None:
        fit = run.pdc.fit
        tables.append(Table("pdc transfer functions (3.5.2)", ["linear range top (N)",
                                                                "samples", "presses"],
                            [[fmt(fit.linear_max_newton, 2), fmt(int(run.pdc.force_n.size)),
                              fmt(run.pdc.presses)]]))
    return tables


def _grasp(run: ReportRun) -> list[Table]:
    if not run.grasp_sims:
        return []
    rows = []
    for s in run.grasp_sims:
        mt = s.metrics
        lat = mt.get("contact_latency_ms") or {}
        rows.append([fmt(s.options.seed), "pass" if s.calibration_ok else "fail",
                     fmt(mt.get("steady_state_force_n")), fmt(mt.get("steady_state_error_rel")),
                     fmt(mt.get("settling_time_s"), 2),
                     " / ".join(fmt(lat.get(f), 0) for f in ("ff", "th")),
                     fmt(mt.get("object_displacement_mm"), 2),
                     "; ".join(s.reasons) or "-"])
    first = run.grasp_sims[0].options
    target = (f"{first.target_force_n:g} N" if first.target_force_n is not None
              else f"{first.target_pdc:g} pdc counts")
    on = run.grasp_sims[0].metrics.get("sensor", "the built-in hand")
    tables = [Table(f"Simulated grasps on {on} ({first.object} object, target {target}, "
                    f"estimator {first.estimator})",
                    ["seed", "verdict", "held force (N)", "error (rel.)", "settling (s)",
                     "latency ff / th (ms)", "object moved (mm)", "why it failed"], rows)]
    channels = (run.sensor_model.get("fidelity") or {}).get("channels") or {}
    if channels:
        tables.append(Table(
            "Sensor model fidelity, held out per press fold (RMSE over the samples in contact, "
            "counts)", ["channel", "model", "constant response", "noise"],
            [[name, fmt(c["rmse"], 1), fmt(c["constant_rmse"], 1), fmt(c["noise"], 2)]
             for name, c in sorted(channels.items(), key=lambda kv: _channel_order(kv[0]))]))
    return tables


def _channel_order(name: str) -> int:
    return int(name[1:]) if name.startswith("E") else 99


def _grasp_replay(run: ReportRun) -> list[Table]:
    gr = run.grasp_replay
    if gr is None:
        return []
    rows = []
    for finger, f in gr.summary["fingers"].items():
        on, off = f.get("onset_error_ms") or {}, f.get("release_error_ms") or {}
        force = f.get("force_error_n") or {}
        rows.append([finger, fmt(len(f.get("contact_onsets_s", []))),
                     fmt(on.get("median_abs"), 1), fmt(on.get("max_abs"), 1),
                     fmt(off.get("median_abs"), 1), fmt(off.get("max_abs"), 1),
                     fmt(force.get("median_abs"))])
    tables = [Table("Recorded grasps replayed through the pipeline and algorithm 1",
                    ["finger", "contacts", "onset error median (ms)", "onset max (ms)",
                     "release median (ms)", "release max (ms)", "force error median (N)"],
                    rows)]
    thresholds = [[finger, fmt((f.get("contact_thresholds") or {}).get("idle_noise_counts"), 2),
                   fmt((f.get("contact_thresholds") or {}).get("on_counts"), 2),
                   fmt((f.get("contact_thresholds") or {}).get("off_counts"), 2)]
                  for finger, f in gr.summary["fingers"].items()]
    tables.append(Table("contact() thresholds from each finger's idle noise (tared pdc)",
                        ["finger", "idle noise (counts)", "on (counts)", "off (counts)"],
                        thresholds))
    w = gr.summary.get("wrench")
    if w:
        ge, on, off = (w.get("grip_error_n") or {}, w.get("onset_error_ms") or {},
                       w.get("release_error_ms") or {})
        tables.append(Table(
            f"Against the instrumented object's wrench ({w['topic']}, {w['rate_hz']:g} Hz, "
            f"idle noise {w['noise_n']:.4f} N, rise above {w['threshold_n']:.3f} N)",
            ["rises", "grip error mean (N)", "grip error median (N)", "grip bias (N)",
             "first onset median (ms)", "first onset max (ms)", "last release median (ms)",
             "missed"],
            [[fmt(w["rises"]), fmt(ge.get("mean_abs")), fmt(ge.get("median_abs")),
              fmt(ge.get("mean")), fmt(on.get("median_abs"), 1), fmt(on.get("max_abs"), 1),
              fmt(off.get("median_abs"), 1), fmt(on.get("missed"))]]))
    return tables


SECTIONS = [
    ("temperature", "Temperature compensation", "temperature",
     "Eq. 3.6 subtracts tdc x alpha_i from every electrode; alpha is fitted per finger and "
     "electrode on the idle samples of the cold start."),
    ("replay", "Preprocessing", None,
     "The pipeline of fig. 3.6 replayed offline: temperature stage, EMA filter (eq. 3.7), the "
     "normalization state machine (fig. 3.11) and the calibration stage."),
    ("contact", "Contact point", "contact",
     "Eq. 3.8 (original) and eq. 3.11 (improved, negative electrodes only) against the "
     "probe's true contact; the exponent is chosen on the sweep and scored held out."),
    ("electrodes", "Electrode calibration", None,
     "The three electrode methods of 3.4.4 against uncalibrated electrodes. A method is "
     "worth applying only where it beats uncalibrated held out."),
    ("force", "Normal force", "force",
     "Linear pdc transfer functions per electrode location, blended by inverse distance over "
     "the three nearest electrodes (eq. 3.14), and the learned estimator."),
    ("grasp", "Grasp verification", "grasp",
     "The thesis' two-finger grasp (algorithm 1) run in closed loop, one grasp per seed: on a "
     "model of the probed sensor fitted from the probe session where there is one, else on "
     "the built-in simulated hand."),
    ("grasp_replay", "Recorded grasps", "grasp_replay",
     "A recorded grasp replayed through the pipeline, contact() and algorithm 1's decisions, "
     "scored against its truth file or an instrumented object's wrench where there is one."),
]


def _grasp_notes(run: ReportRun) -> list[str]:
    """What the simulated grasps ran on, and what the verdict is about."""
    check = run.grasp_check
    if not check.get("sensor_model"):
        return ["The simulated hand is the built-in samples' hand: the grasp checks that this "
                "calibration closes the loop (contact, force, release), not your own sensor."]
    fid = check.get("fidelity") or {}
    notes = [f"The grasps ran on {check['sensor_model']}: both fingertips respond as the probed "
             "sensor did and touch where the probe pressed it, near the pad centre. The "
             f"calibration under test was fitted on the other {check['calibration_presses']} "
             "presses (disjoint from the model's), so a calibration that only fits its own "
             "presses cannot pass; the calibration this report writes is fitted on all of "
             "them."]
    if fid:
        notes.append(f"Sensor model, held out per press fold: electrodes median RMSE "
                     f"{fid['electrodes_median_rmse']:.1f} counts (constant response "
                     f"{fid['electrodes_median_constant_rmse']:.1f}, noise "
                     f"{fid['electrodes_median_noise']:.2f}); pdc RMSE {fid['pdc_rmse']:.1f} "
                     f"counts (constant {fid['pdc_constant_rmse']:.1f}, noise "
                     f"{fid['pdc_noise']:.2f}).")
    return notes


def report_document(run: ReportRun, drawn: DrawnFigures, *, provenance: Mapping[str, Any],
                    files: Sequence[str] = ()) -> Document:
    """The report of ``run`` with the figures ``drawn`` for it."""
    from biotac_calib import __version__
    from biotac_calib.report.figures import SPECS, figure_specs
    from biotac_calib.report.run import STEP_TITLES

    figure_specs()
    m = headline_metrics(run)
    vs = verdicts(run, m)
    by_part = {v.part: v for v in vs}
    builders = {"temperature": lambda: _temperature(run), "replay": lambda: _replay(run),
                "contact": lambda: _contact(run, m), "electrodes": lambda: _electrodes(run),
                "force": lambda: _force(run, m), "grasp": lambda: _grasp(run),
                "grasp_replay": lambda: _grasp_replay(run)}
    sections = []
    for key, title, verdict_part, intro in SECTIONS:
        if key == "grasp_replay" and run.grasp_replay is None and "replay_grasp" not in run.failed:
            continue
        sec = Section(key, title, intro, by_part.get(verdict_part or ""), builders[key]())
        for spec in (s for s in SPECS.values() if s.part == key):
            f = _fig(drawn, spec.key)
            if f is not None:
                sec.figures.append(f)
        v = sec.verdict
        if v is not None and v.status != PASS and v.advice:
            sec.notes.append(f"{STATUS_TEXT[v.status].capitalize()}: {v.advice}")
        for step, text in sorted(run.failed.items()):
            if _section_of(step) == key:
                sec.notes.append(f"{STEP_TITLES[step]} refused the inputs: {text}")
        if key == "grasp":
            sec.notes += _grasp_notes(run)
            if run.grasp_sims and run.grasp_sims[0].options.target_force_n is None:
                sec.notes.append("No force calibration: the grasp holds a pdc target, as the "
                                 "thesis ran it; the force in newtons is not verified.")
        if key == "contact" and run.contact.get("source"):
            sec.notes.append("The contact section is the thesis' (eq. 3.11, n = 1.1), not "
                             "fitted to this sensor.")
        sections.append(sec)
    missing = [((f"fig. {SPECS[k].thesis} ({k})" if SPECS[k].thesis else k), why)
               for k, why in drawn.missing.items()]
    steps = Table("Steps of the run", ["step", "status", "what it did / why not"],
                  [[STEP_TITLES[s.step], s.status, s.count or s.reason] for s in run.log])
    inputs = [f"{i.get('name')} ({fmt(i.get('size'))} bytes, sha256 {str(i.get('sha256'))[:12]})"
              for i in provenance.get("inputs", [])]
    subtitle = (f"biotac-calib {__version__}, sensor {run.options.probed}"
                + (", on the built-in sample recordings" if run.builtin else ""))
    return Document(title="BioTac calibration report", subtitle=subtitle, inputs=inputs,
                    verdicts=vs, sections=sections, missing_figures=missing, steps=steps,
                    files=list(files))


def _section_of(step: str) -> str:
    return {"temperature": "temperature", "replay": "replay", "sweep": "contact",
            "electrodes": "electrodes", "pdc": "force", "learned": "force",
            "evaluate": "contact", "sensor_model": "grasp", "simulate_grasp": "grasp",
            "replay_grasp": "grasp_replay"}[step]
