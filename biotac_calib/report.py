"""The main job: fit a calibration from a cold start and a probe session, leave a report behind.

What a run leaves in its folder (after kalibr / mrcal): ``calibration.yaml`` (format
``biotac-calib/1`` with provenance), the lab runtime's ``lab/temperature_calibration.yaml``,
``results.txt`` (every figure of merit, the command line and the inputs with sha256),
``sweep.csv`` and ``presses.csv``, ``results.npz`` + ``options.yaml`` (every array behind the
figures, so ``ReportRun.load`` redraws them without the recordings), ``plots/*.png`` and
``report.html`` that shows them. ``report_job`` computes, ``write_report_outputs`` writes into
the folder it is given; the command gives it a staging folder
(``biotac_calib.files.StagedOutputs``) so a failed run leaves nothing half-written.
"""

from __future__ import annotations

import html
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from biotac_calib import __version__
from biotac_calib.fit.sweep import SweepRun
from biotac_calib.fit.temperature import TemperatureFit
from biotac_calib.options import ReportOptions, options_from_dict
from biotac_calib.outputs import Written
from biotac_calib.runs import SavedRun, prefixed, sub_arrays

if TYPE_CHECKING:
    from biotac_calib.groundtruth import Rig
    from biotac_calib.ingest.recording import Recording


@dataclass(frozen=True)
class ReportRun(SavedRun):
    """What ``report_job`` computed: the temperature fit and the exponent sweep."""

    KIND: ClassVar[str] = "report"

    temperature: TemperatureFit
    sweep: SweepRun
    options: ReportOptions = field(default_factory=ReportOptions)

    def to_arrays(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """Both steps' arrays, under ``temperature/`` and ``sweep/``."""
        t_arrays, t_meta = self.temperature.to_arrays()
        s_arrays, s_meta = self.sweep.to_arrays()
        arrays = {**prefixed(t_arrays, "temperature"), **prefixed(s_arrays, "sweep")}
        return arrays, {"temperature": t_meta, "sweep": s_meta}

    def options_data(self) -> dict[str, Any]:
        return self.options.resolved()

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any],
                    options: Mapping[str, Any]) -> ReportRun:
        own = {k: v for k, v in options.items() if k not in ("temperature", "sweep")}
        return cls(
            temperature=TemperatureFit.from_arrays(sub_arrays(arrays, "temperature"),
                                                   meta["temperature"],
                                                   options.get("temperature", {})),
            sweep=SweepRun.from_arrays(sub_arrays(arrays, "sweep"), meta["sweep"],
                                       options.get("sweep", {})),
            options=options_from_dict(ReportOptions, own))


def _f(x: float, digits: int = 3) -> str:
    return "nan" if not np.isfinite(x) else f"{x:.{digits}f}"


def results_text(run: ReportRun, provenance: Mapping[str, Any]) -> str:
    """``results.txt``: every figure of merit of a run, fixed precision, stable order."""
    fit, sweep, sensor_id = run.temperature, run.sweep, run.options.sensor
    lines = [f"biotac-calib {__version__} calibration results", ""]
    lines.append(f"command: {' '.join(provenance.get('command_line', []))}")
    for item in provenance.get("inputs", []):
        lines.append(f"input: {item.get('name')} {item.get('size')} bytes sha256 "
                     f"{item.get('sha256')}")
    lines += ["", "== temperature compensation (eq. 3.6, least squares on idle samples) =="]
    for sid, f in fit.sensors.items():
        lines.append(f"sensor {sid}: idle {f.n_idle}/{f.n_samples} samples, tdc range "
                     f"{f.tdc_range_counts:.0f} counts")
        lines.append("  electrode    alpha  residual      r2  drift_before  drift_after")
        for i in range(f.alpha.size):
            lines.append(f"  {i + 1:>9} {f.alpha[i]:>8.4f} {f.residual_counts[i]:>9.3f} "
                         f"{_f(float(f.r2[i]), 4):>7} {f.drift_before_counts[i]:>13.2f} "
                         f"{f.drift_after_counts[i]:>12.2f}")
    res = sweep.result
    c = sweep.counts
    lines += ["", f"== contact point (eq. 3.8 original, eq. 3.11 improved), sensor {sensor_id} =="]
    lines.append(f"ground truth: {c['samples']} tactile samples, {sweep.presses} presses, "
                 f"{c['valid']} valid; scored {res.samples} samples in {res.presses} presses; "
                 f"temperature compensated: {sweep.temperature_compensated}")
    lines.append("  method     best_n  mean_mm  median_mm  p95_mm  heldout_mean_mm")
    for name, m in res.methods.items():
        lines.append(f"  {name:<9} {m.best_n:>7.2f} {m.best_mean_mm:>8.3f} {m.best_median_mm:>10.3f} "
                     f"{m.best_p95_mm:>7.3f} {_f(float(m.heldout_mean_mm)):>16}")
    lines.append(f"chosen: {res.winner}, n = {res.methods[res.winner].best_n:g}")
    lines += ["", "== preprocessing replay of the probe session (3.2) =="]
    tr = sweep.replay
    lines.append(f"sensor {tr.sensor_id}: {len(tr.state_contacts_s)} contact intervals, "
                 f"{tr.reset_t_s.size} offset resets, idle pdc median "
                 f"{_f(tr.idle_pdc_median, 2)} counts")
    return "\n".join(lines) + "\n"


def _html(results: str, images: Sequence[Path], folder: Path) -> str:
    figures = "\n".join(
        f'<figure><img src="{html.escape(str(p.relative_to(folder)))}" alt="{html.escape(p.stem)}">'
        f"<figcaption>{html.escape(p.stem)}</figcaption></figure>"
        for p in images
    )
    return (
        "<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>biotac-calib report</title>"
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}img{max-width:100%}"
        "pre{background:#f4f4f4;padding:1em;overflow-x:auto}</style></head><body>\n"
        f"<h1>biotac-calib {__version__} calibration report</h1>\n"
        "<p>Files: <a href='calibration.yaml'>calibration.yaml</a>, "
        "<a href='results.txt'>results.txt</a>, <a href='sweep.csv'>sweep.csv</a>, "
        "<a href='presses.csv'>presses.csv</a>, "
        "<a href='lab/temperature_calibration.yaml'>lab/temperature_calibration.yaml</a></p>\n"
        f"<h2>Results</h2><pre>{html.escape(results)}</pre>\n<h2>Figures</h2>\n{figures}\n"
        "</body></html>\n"
    )


def report_job(
    coldstart: Recording,
    probe: Recording,
    rig: Rig,
    options: ReportOptions = ReportOptions(),
    *,
    progress: Callable[[str], None] | None = None,
) -> ReportRun:
    """Fit temperature alpha on ``coldstart`` and sweep the contact exponent on ``probe``.

    Args:
        coldstart: An idle warm-up recording (every sensor fitted).
        probe: A probe session with wrench and tag streams.
        rig: The probe session's rig.
        options: Sensor and limits.
        progress: Called with the name of each step as it starts (for a progress bar).

    Raises:
        FitError, RigError, RecordingError: From the fits and the ground truth.
    """
    from biotac_calib.fit.sweep import sweep_job
    from biotac_calib.fit.temperature import fit_temperature_job

    fit = fit_temperature_job(coldstart, options.temperature(), progress=progress)
    sensor = options.sensor
    alpha = fit.sensors[sensor].alpha if sensor in fit.sensors else None
    sweep = sweep_job(probe, rig, options.sweep(), alpha=alpha, progress=progress)
    return ReportRun(temperature=fit, sweep=sweep, options=options)


def write_report_outputs(run: ReportRun, folder: Path, *, provenance: Mapping[str, Any],
                         progress: Callable[[str], None] | None = None) -> Written:
    """Every file of a report run into ``folder`` (created; files of the same names are
    replaced), from the run alone: a loaded run rewrites the same report."""
    import matplotlib

    matplotlib.use("Agg")
    from biotac_calib.files import atomic_write_text
    from biotac_calib.outputs import (
        temperature_calibration,
        write_lab_temperature,
        write_sweep_outputs,
    )
    from biotac_calib.plots.pipeline import plot_replays
    from biotac_calib.plots.temperature import plot_temperature_fit

    if progress is not None:
        progress("calibration and plots")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    plots = folder / "plots"
    cal = temperature_calibration(run.temperature)
    out = write_sweep_outputs(run.sweep, folder, calibration=folder / "calibration.yaml",
                              provenance=provenance, base=cal, plots=plots)
    out.extend(write_lab_temperature(folder / "calibration.yaml", folder / "lab"))
    out.files += run.save(folder)  # the report's run replaces the sweep's own results.npz
    images = list(plot_temperature_fit(run.temperature, plots))
    images += [p for p in out.files if p.parent == plots]
    images += plot_replays({run.sweep.replay.sensor_id: run.sweep.replay}, plots)
    text = results_text(run, provenance)
    atomic_write_text(folder / "results.txt", text)
    atomic_write_text(folder / "report.html", _html(text, sorted(images), folder))
    out.files = sorted({p for p in folder.rglob("*") if p.is_file()})
    return out
