"""The headline figures of a report run and the verdict of each part.

``headline_metrics`` gives every figure ``metrics.json`` holds under a stable key, with its
statistic, unit, which way is better and its noise (the standard error of the figure over
presses, from a press bootstrap with a fixed seed; over seeds for the simulated grasps), so
``compare`` can tell a real change from the noise. ``verdicts`` holds each part (temperature,
contact, force, grasp verification) to one figure and a target, and says what to do when a
part needs attention. The targets and why they are what they are: ``docs/decisions.md``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from biotac_calib.fit.temperature_fit import TemperatureFit
    from biotac_calib.grasp.closed_loop import GraspSimRun
    from biotac_calib.grasp.grasp_replay import GraspReplayRun
    from biotac_calib.jobs.evaluate_job import EvaluateRun
    from biotac_calib.jobs.sweep_exponent_job import SweepRun
    from biotac_calib.options import ReportOptions


class ReportRun(Protocol):
    """What the verdicts read of a report run (``report.run.ReportRun``): named here, not
    imported, because the run's own ``summary_lines`` and ``json_summary`` call this module."""

    @property
    def temperature(self) -> TemperatureFit | None: ...
    @property
    def sweep(self) -> SweepRun | None: ...
    @property
    def evaluate(self) -> EvaluateRun | None: ...
    @property
    def grasp_sims(self) -> list[GraspSimRun]: ...
    @property
    def grasp_replay(self) -> GraspReplayRun | None: ...
    @property
    def contact(self) -> dict[str, Any]: ...
    @property
    def grasp_check(self) -> dict[str, Any]: ...
    @property
    def sensor_model(self) -> dict[str, Any]: ...
    @property
    def skipped(self) -> dict[str, str]: ...
    @property
    def failed(self) -> dict[str, str]: ...
    @property
    def builtin(self) -> bool: ...
    @property
    def options(self) -> ReportOptions: ...

PASS = "pass"
ATTENTION = "attention"
NOT_CALIBRATED = "not calibrated"
BUILTIN_SENSOR = "built-in sensor"
"""The grasp ran on the built-in simulated hand: no verdict on the user's calibration."""
NOT_SCORED = "not scored"
"""A part that ran on the user's data but has nothing to score it against (a recorded grasp
without a truth file or an instrumented object): neither a pass nor a missing input."""
STATUSES = (PASS, ATTENTION, NOT_CALIBRATED, BUILTIN_SENSOR, NOT_SCORED)

METRICS_FORMAT = "biotac-calib-metrics/1"

BOOTSTRAP_RESAMPLES = 200
BOOTSTRAP_SEED = 0

TARGET_DRIFT_COUNTS = 5.0
"""Residual warm-up drift after eq. 3.6 (counts, mean over electrodes, worst sensor): a third
of the normalization's electrode threshold (15 counts), so drift cannot pass for contact."""

TARGET_CONTACT_MM = 2.5
"""Held-out mean contact error of eq. 3.11 (mm): the thesis' 2.01 mm (fig. 3.18, in-sample
best exponent) with a quarter of margin for holding the exponent out."""

TARGET_FORCE_N = 0.356
"""Held-out mean force error of eq. 3.14 at the estimated contact over the fitted range (N):
the thesis' own figure (fig. 3.27, right)."""

TARGET_GRASP_RATE = 0.8
"""Simulated grasps whose verification passes (fraction of seeds)."""

TARGET_ONSET_MS = 50.0
"""Replayed grasps: median contact onset error against the truth (ms), five 100 Hz samples;
against an instrumented object's wrench, the grasp's first onset against its rise."""

TARGET_GRIP_N = TARGET_FORCE_N
"""Replayed grasps with an instrumented object: mean |grip estimate - measured normal force|
while holding (N), the force part's target (the thesis' fig. 3.27)."""


@dataclass(frozen=True)
class Metric:
    """One headline figure.

    Attributes:
        value: The figure (None: not computed for this run).
        unit: Its unit ("" for a count or fraction).
        statistic: What it is (mean, median, p95, fraction, ...).
        better: "lower", "higher" or None (a figure that is neither better nor worse).
        noise: Its standard error (None: unknown).
        part: The report part it belongs to.
        label: A line for people.
    """

    value: float | None
    unit: str
    statistic: str
    better: str | None
    noise: float | None
    part: str
    label: str

    def as_dict(self) -> dict[str, Any]:
        return {"value": _r(self.value), "unit": self.unit, "statistic": self.statistic,
                "better": self.better, "noise": _r(self.noise), "part": self.part,
                "label": self.label}


@dataclass(frozen=True)
class Verdict:
    """One part's verdict: the figure that decides it, its target, pass or attention.

    Attributes:
        part: temperature, contact, force, grasp or grasp_replay.
        title: The part as the report names it.
        status: One of ``STATUSES``.
        figure: The deciding metric's key (in ``headline_metrics``).
        value: Its value (None when not calibrated).
        unit: Its unit.
        target: The target as text (``<= 2.5 mm``).
        advice: What to do when the part needs attention or is not calibrated ("" on pass).
    """

    part: str
    title: str
    status: str
    figure: str
    value: float | None
    unit: str
    target: str
    advice: str

    def as_dict(self) -> dict[str, Any]:
        return {"title": self.title, "status": self.status, "figure": self.figure,
                "value": _r(self.value), "unit": self.unit, "target": self.target,
                "advice": self.advice}


def _r(x: float | None, digits: int = 6) -> float | None:
    if x is None or not np.isfinite(x):
        return None
    return round(float(x), digits)


def press_bootstrap(values: npt.ArrayLike, press_id: npt.ArrayLike,
                    statistic: Callable[[np.ndarray], float] = np.mean, *,
                    resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED
                    ) -> float | None:
    """Standard error of ``statistic(values)`` when whole presses are resampled.

    Samples of one press are not independent (the same contact, the same gain), so the
    presses, not the samples, are drawn with replacement. None with fewer than two presses.
    """
    v = np.asarray(values, dtype=np.float64)
    p = np.asarray(press_id)
    keep = np.isfinite(v)
    v, p = v[keep], p[keep]
    presses, inverse = np.unique(p, return_inverse=True)
    if presses.size < 2:
        return None
    order = np.argsort(inverse, kind="stable")
    bounds = np.searchsorted(inverse[order], np.arange(presses.size + 1))
    groups = [v[order[bounds[i]:bounds[i + 1]]] for i in range(presses.size)]
    rng = np.random.default_rng(seed)
    stats = np.empty(resamples)
    for r in range(resamples):
        pick = rng.integers(0, presses.size, presses.size)
        stats[r] = statistic(np.concatenate([groups[i] for i in pick]))
    return float(np.std(stats, ddof=1))


def _finite(x: Any) -> float | None:
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if np.isfinite(f) else None


def headline_metrics(run: ReportRun) -> dict[str, Metric]:
    """Every headline figure of ``run`` under its stable key, sorted by key; the figures of
    steps that did not run are there with value None, so every run has the same keys.

    Computed once per run (the press bootstraps take a while) and kept on the run.
    """
    cached = run.__dict__.get("_headline_metrics")
    if cached is not None:
        return dict(cached)
    out = _headline_metrics(run)
    object.__setattr__(run, "_headline_metrics", out)  # a frozen run: the cache is not a field
    return dict(out)


def _headline_metrics(run: ReportRun) -> dict[str, Metric]:
    out: dict[str, Metric] = {}

    def put(key: str, value: Any, unit: str, statistic: str, better: str | None, part: str,
            label: str, noise: float | None = None) -> None:
        out[key] = Metric(_finite(value), unit, statistic, better,
                          None if noise is None else _finite(noise), part, label)

    # temperature
    t = run.temperature
    drift_after = drift_before = tdc_range = None
    if t is not None and t.sensors:
        drift_after = max(float(np.mean(np.abs(f.drift_after_counts)))
                          for f in t.sensors.values())
        drift_before = max(float(np.mean(np.abs(f.drift_before_counts)))
                           for f in t.sensors.values())
        tdc_range = min(float(f.tdc_range_counts) for f in t.sensors.values())
    put("temperature.drift_after_counts", drift_after, "counts", "mean over electrodes, worst "
        "sensor", "lower", "temperature", "warm-up drift left after eq. 3.6")
    put("temperature.drift_before_counts", drift_before, "counts", "mean over electrodes, "
        "worst sensor", "lower", "temperature", "warm-up drift without compensation")
    put("temperature.tdc_range_counts", tdc_range, "counts", "min over sensors", "higher",
        "temperature", "idle tdc range of the cold start")

    # contact and force, held out (evaluate)
    ev = run.evaluate
    for method in ("original", "improved", "learned"):
        errors = None if ev is None else ev.contact_errors_mm.get(method)
        press = np.zeros(0, dtype=np.int64) if ev is None else ev.press_id
        m = {} if ev is None else ev.metrics["contact"].get(method, {})
        for stat, key, fn in (("mean", "mean_error_mm", np.mean),
                              ("median", "median_error_mm", np.median),
                              ("p95", "p95_error_mm", None)):
            noise = (press_bootstrap(errors, press, fn) if errors is not None and fn is not None
                     else None)
            put(f"contact.{method}.{key}", m.get(key), "mm", f"{stat}, held out", "lower",
                "contact", f"contact error, {method}", noise)
    swept = run.sweep.result.methods if run.sweep is not None else {}
    for method in ("original", "improved"):  # every run has the keys (None without a sweep)
        best = swept[method].best_n if method in swept else None
        put(f"contact.{method}.best_n", best, "", "exponent", None, "contact",
            f"best exponent n, {method}")
    for method in ("idw_estimated_contact", "idw_true_contact", "learned", "plain_ridge"):
        m = {} if ev is None else ev.metrics["force"].get(method, {})
        noise = mnoise = None
        if ev is not None and method in ev.force_estimates_n:
            inside = ev.force_n <= ev.linear_max_newton
            err = np.abs(ev.force_estimates_n[method] - ev.force_n)[inside]
            noise = press_bootstrap(err, ev.press_id[inside], np.mean)
            mnoise = press_bootstrap(err, ev.press_id[inside], np.median)
        put(f"force.{method}.mean_abs_error_n", m.get("mean_abs_error_n"), "N",
            "mean, held out, fitted range", "lower", "force", f"force error, {method}", noise)
        put(f"force.{method}.median_abs_error_n", m.get("median_abs_error_n"), "N",
            "median, held out, fitted range", "lower", "force", f"force error, {method}",
            mnoise)
    put("force.linear_max_n", None if ev is None else ev.linear_max_newton, "N", "knee",
        None, "force", "top of the linear pdc range")

    # grasp verification
    sims = run.grasp_sims
    ok = np.array([s.calibration_ok for s in sims], dtype=float)
    err = np.array([float(s.metrics.get("steady_state_error_rel") or np.nan) for s in sims])
    lat = np.array([max(v for v in s.metrics["contact_latency_ms"].values() if v is not None)
                    if any(v is not None for v in s.metrics["contact_latency_ms"].values())
                    else np.nan for s in sims])
    k = len(sims)
    put("grasp.success_rate", ok.mean() if k else None, "", f"fraction of {k} seeds", "higher",
        "grasp", "simulated grasps verified",
        float(np.sqrt(ok.mean() * (1 - ok.mean()) / k)) if k else None)
    put("grasp.steady_state_error_rel", np.nanmedian(err) if k and np.isfinite(err).any()
        else None, "", "median over seeds", "lower", "grasp", "held force off its target",
        float(np.nanstd(err, ddof=1) / np.sqrt(k)) if k > 1 and np.isfinite(err).sum() > 1
        else None)
    put("grasp.contact_latency_ms", np.nanmax(lat) if k and np.isfinite(lat).any() else None,
        "ms", "max over seeds and fingers", "lower", "grasp", "contact detection latency")
    fingers = run.grasp_replay.summary["fingers"] if run.grasp_replay is not None else {}
    onset, release = _worst_median(fingers, "onset_error_ms"), _worst_median(
        fingers, "release_error_ms")
    put("grasp_replay.onset_error_ms", onset, "ms", "median, worst finger", "lower",
        "grasp_replay", "contact onset error vs the truth")
    put("grasp_replay.release_error_ms", release, "ms", "median, worst finger", "lower",
        "grasp_replay", "release error vs the truth")
    wrench = (run.grasp_replay.summary.get("wrench") if run.grasp_replay is not None
              else None) or {}
    put("grasp_replay.wrench_grip_error_n", (wrench.get("grip_error_n") or {}).get("mean_abs"),
        "N", "mean while holding", "lower", "grasp_replay",
        "grip estimate vs the instrumented object's normal force")
    put("grasp_replay.wrench_onset_error_ms",
        (wrench.get("onset_error_ms") or {}).get("median_abs"), "ms", "median over grasps",
        "lower", "grasp_replay", "first contact onset vs the wrench's rise")
    put("grasp_replay.wrench_release_error_ms",
        (wrench.get("release_error_ms") or {}).get("median_abs"), "ms", "median over grasps",
        "lower", "grasp_replay", "last release vs the wrench's fall")
    return dict(sorted(out.items()))


def _worst_median(fingers: Mapping[str, Any], key: str) -> float | None:
    """The largest per-finger ``median_abs`` of ``key`` (None when no finger has one: no
    truth to score against)."""
    medians = [f[key]["median_abs"] for f in fingers.values()
               if (f.get(key) or {}).get("median_abs") is not None]
    return max(medians) if medians else None


def verdicts(run: ReportRun, metrics: Mapping[str, Metric] | None = None) -> list[Verdict]:
    """One verdict per part, in report order."""
    from biotac_calib.report.report_inputs import RECORD_COLDSTART, RECORD_GRASP, RECORD_PROBE

    m = dict(metrics) if metrics is not None else headline_metrics(run)
    out: list[Verdict] = []

    def held(part: str, title: str, key: str, target: float, sign: int, target_text: str,
             missing: str, advice: str) -> None:
        value = m[key].value
        if value is None:
            out.append(Verdict(part, title, NOT_CALIBRATED, key, None, m[key].unit,
                               target_text, missing))
            return
        ok = value <= target if sign < 0 else value >= target
        out.append(Verdict(part, title, PASS if ok else ATTENTION, key, value, m[key].unit,
                           target_text, "" if ok else advice))

    why = run.failed.get("temperature") or run.skipped.get("temperature") or RECORD_COLDSTART
    if "temperature" in run.failed:
        why = (f"the fit refused the cold start ({run.failed['temperature']}): record a "
               "longer cold start")
    held("temperature", "Temperature compensation (eq. 3.6)", "temperature.drift_after_counts",
         TARGET_DRIFT_COUNTS, -1, f"<= {TARGET_DRIFT_COUNTS:g} counts", why,
         "drift is left after compensation: record a longer cold start from power-on, "
         "idle and untouched, so the tdc range is wide")
    probe_why = (run.skipped.get("evaluate") or run.failed.get("evaluate")
                 or run.failed.get("sweep") or RECORD_PROBE)
    contact_missing = (f"{probe_why}; the calibration uses the thesis' exponent "
                       f"(eq. 3.11, n = 1.1), not fitted to this sensor"
                       if run.contact else probe_why)
    held("contact", "Contact point (eq. 3.11)", "contact.improved.mean_error_mm",
         TARGET_CONTACT_MM, -1, f"<= {TARGET_CONTACT_MM:g} mm", contact_missing,
         "contact estimates are off: check the rig file (tag offsets, T_biotactag_biotac) and "
         "record presses spread over the whole skin")
    held("force", "Normal force (eq. 3.14)", "force.idw_estimated_contact.mean_abs_error_n",
         TARGET_FORCE_N, -1, f"<= {TARGET_FORCE_N:g} N", probe_why,
         "force estimates are off: record more presses per region up to 2 N, and check the "
         "wrench frame of the rig")
    grasp_missing = run.skipped.get("simulate_grasp") or run.failed.get("simulate_grasp") or \
        RECORD_COLDSTART
    check = run.grasp_check
    held("grasp", "Grasp verification (simulated, ch. 4)", "grasp.success_rate",
         TARGET_GRASP_RATE, +1, f">= {TARGET_GRASP_RATE:g}", grasp_missing,
         "simulated grasps on the model of your sensor fail with the calibration under test: "
         "see the reasons under the grasp figure; eq. 3.14 is least accurate where the pdc "
         "gain peaks (the pad centre), so record more presses there")
    if out[-1].status != NOT_CALIBRATED and not check.get("sensor_model"):
        out[-1] = dataclasses.replace(
            out[-1], status=BUILTIN_SENSOR,
            advice="the grasp ran on the built-in simulated hand, not on your sensor: no "
                   "verdict on your calibration; record a probe session (with its rig) so the "
                   "report fits a model of your sensor and verifies the grasp on it")
    if run.grasp_replay is not None or "replay_grasp" in run.failed:
        out.append(_grasp_replay_verdict(run, m, RECORD_GRASP))
    return out


def _grasp_replay_verdict(run: ReportRun, m: Mapping[str, Metric], record: str) -> Verdict:
    """The recorded grasps' verdict: against a truth file (onsets), else against an
    instrumented object's wrench (grip while holding and the first onsets), else not scored."""
    from biotac_calib.grasp.grasp_replay import NO_FORCE_TRUTH

    title = "Recorded grasps (replay-grasp)"
    onset = m["grasp_replay.onset_error_ms"]
    if run.grasp_replay is None:
        return Verdict("grasp_replay", title, NOT_CALIBRATED, "grasp_replay.onset_error_ms",
                       None, onset.unit, f"<= {TARGET_ONSET_MS:g} ms",
                       run.failed.get("replay_grasp") or record)
    late = "contact onsets come late: check the recording's rate and the contact thresholds"
    if onset.value is not None:
        ok = onset.value <= TARGET_ONSET_MS
        return Verdict("grasp_replay", title, PASS if ok else ATTENTION,
                       "grasp_replay.onset_error_ms", onset.value, onset.unit,
                       f"<= {TARGET_ONSET_MS:g} ms", "" if ok else late)
    grip, w_onset = m["grasp_replay.wrench_grip_error_n"], m["grasp_replay.wrench_onset_error_ms"]
    if grip.value is not None or w_onset.value is not None:
        advice = []
        estimated = bool(np.isfinite(run.grasp_replay.force_estimate_n).any())
        target = f"<= {TARGET_GRIP_N:g} N, first onsets <= {TARGET_ONSET_MS:g} ms"
        if grip.value is None and not estimated:
            target = (f"first onsets <= {TARGET_ONSET_MS:g} ms (no force calibration of the "
                      "grasping fingers: the grip is not scored)")
        elif grip.value is None:
            advice.append("the grip was never held steady, so the force is not scored: hold "
                          "each grasp still for a second")
        elif grip.value > TARGET_GRIP_N:
            advice.append("the grip estimate is off the instrumented object's force: fit the "
                          "force on more presses per region up to the grasp's force")
        if w_onset.value is not None and w_onset.value > TARGET_ONSET_MS:
            advice.append(late)
        key = ("grasp_replay.wrench_grip_error_n" if grip.value is not None
               else "grasp_replay.wrench_onset_error_ms")
        return Verdict("grasp_replay", title, ATTENTION if advice else PASS, key, m[key].value,
                       m[key].unit, target, "; ".join(advice))
    return Verdict("grasp_replay", title, NOT_SCORED, "grasp_replay.onset_error_ms", None,
                   onset.unit, f"<= {TARGET_ONSET_MS:g} ms", NO_FORCE_TRUTH)


def metrics_document(run: ReportRun, provenance: Mapping[str, Any]) -> dict[str, Any]:
    """``metrics.json``: the format, the run, the verdicts and every headline figure."""
    from biotac_calib import __version__

    metrics = headline_metrics(run)
    return {
        "format": METRICS_FORMAT,
        "tool_version": __version__,
        "run": {"sensor": run.options.probed, "builtin_samples": run.builtin,
                "inputs": [{"name": i.get("name"), "sha256": i.get("sha256")}
                           for i in provenance.get("inputs", [])]},
        "verdicts": {v.part: v.as_dict() for v in verdicts(run, metrics)},
        "metrics": {k: v.as_dict() for k, v in metrics.items()},
    }
