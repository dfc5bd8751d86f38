"""The main job: fit a calibration from a cold start and a probe session, leave a report behind.

What a run leaves in its folder (after kalibr / mrcal): ``calibration.yaml`` (format
``biotac-calib/1`` with provenance), the lab runtime's ``lab/temperature_calibration.yaml``,
``results.txt`` (every figure of merit, the command line and the inputs with sha256),
``sweep.csv`` and ``presses.csv``, ``plots/*.png`` and ``report.html`` that shows them.
``run_report`` writes into the folder it is given; the command gives it a staging folder
(``biotac_calib.files.StagedOutputs``) so a failed run leaves nothing half-written.
"""

from __future__ import annotations

import html
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biotac_calib import __version__
from biotac_calib.fit.exponent import SweepRun
from biotac_calib.fit.temperature import TemperatureFit
from biotac_calib.groundtruth import Rig
from biotac_calib.ingest.recording import Recording
from biotac_calib.pipeline.replay import ReplayResult


@dataclass(frozen=True)
class ReportRun:
    """What ``run_report`` computed and where it wrote it."""

    folder: Path
    files: tuple[Path, ...]
    temperature: TemperatureFit
    sweep: SweepRun
    replays: dict[str, ReplayResult]
    provenance: dict[str, Any]


def _f(x: float, digits: int = 3) -> str:
    return "nan" if not np.isfinite(x) else f"{x:.{digits}f}"


def results_text(fit: TemperatureFit, sweep: SweepRun, replays: dict[str, ReplayResult],
                 provenance: dict[str, Any], *, sensor_id: str) -> str:
    """``results.txt``: every figure of merit of a run, fixed precision, stable order."""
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
    c = sweep.truth.counts
    lines += ["", f"== contact point (eq. 3.8 original, eq. 3.11 improved), sensor {sensor_id} =="]
    lines.append(f"ground truth: {c['samples']} tactile samples, {len(sweep.truth.presses)} presses, "
                 f"{c['valid']} valid; scored {res.samples} samples in {res.presses} presses; "
                 f"temperature compensated: {sweep.temperature_compensated}")
    lines.append("  method     best_n  mean_mm  median_mm  p95_mm  heldout_mean_mm")
    for name, m in res.methods.items():
        lines.append(f"  {name:<9} {m.best_n:>7.2f} {m.best_mean_mm:>8.3f} {m.best_median_mm:>10.3f} "
                     f"{m.best_p95_mm:>7.3f} {_f(float(m.heldout_mean_mm)):>16}")
    lines.append(f"chosen: {res.winner}, n = {res.methods[res.winner].best_n:g}")
    lines += ["", "== preprocessing replay of the probe session (3.2) =="]
    from biotac_calib.pipeline.replay import contact_intervals

    for sid, r in replays.items():
        idle = ~np.asarray(r.contact)
        pdc = np.asarray(r.normalized_pdc)[idle]
        lines.append(f"sensor {sid}: {len(contact_intervals(r))} contact intervals, "
                     f"{len(r.offset_reset_indices)} offset resets, idle pdc median "
                     f"{_f(float(np.median(pdc)) if pdc.size else float('nan'), 2)} counts")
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


def run_report(
    *,
    coldstart: Recording,
    probe: Recording,
    rig: Rig,
    folder: Path,
    provenance: dict[str, Any],
    sensor_id: str = "ff",
    min_tdc_range: float = 30.0,
    min_force_n: float = 0.3,
    progress: Callable[[str], None] | None = None,
) -> ReportRun:
    """Fit temperature alpha on ``coldstart``, sweep the contact exponent on ``probe``, report.

    Args:
        coldstart: An idle warm-up recording (every sensor fitted).
        probe: A probe session with wrench and tag streams.
        rig: The probe session's rig.
        folder: Folder to write into (created; files of the same names are replaced).
        provenance: From ``biotac_calib.calibration.make_provenance`` (command line, inputs).
        sensor_id: The probed sensor.
        min_tdc_range: Least idle tdc range of the temperature fit (counts).
        min_force_n: Least force of a scored contact sample.
        progress: Called with the name of each step as it starts (for a progress bar).

    Raises:
        FitError, RigError, RecordingError: From the fits and the ground truth.
    """
    import matplotlib

    matplotlib.use("Agg")
    from biotac_calib.calibration import (
        Calibration,
        export_lab_temperature,
        load_calibration,
        save_calibration,
    )
    from biotac_calib.fit.exponent import contact_section, sweep_recording
    from biotac_calib.fit.temperature import fit_temperature, temperature_section
    from biotac_calib.plots.contact import plot_sweep
    from biotac_calib.plots.pipeline import plot_replays
    from biotac_calib.plots.temperature import plot_temperature_fit

    step = progress or (lambda _name: None)
    step("temperature fit")
    fit = fit_temperature(coldstart, min_tdc_range=min_tdc_range)
    cal = Calibration()
    for sid, f in fit.sensors.items():
        cal = cal.with_section(sid, "temperature", temperature_section(f))
    alpha = fit.sensors[sensor_id].alpha if sensor_id in fit.sensors else None
    step("ground truth and exponent sweep")
    sweep = sweep_recording(probe, rig, sensor_id=sensor_id, alpha=alpha, min_force_n=min_force_n)
    cal = cal.with_section(sensor_id, "contact", contact_section(sweep.result))
    replays = {sensor_id: sweep.replay}  # the replay the sweep was scored on, not a second one

    step("calibration and plots")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    save_calibration(cal, folder / "calibration.yaml", provenance=provenance)
    export_lab_temperature(load_calibration(folder / "calibration.yaml"), folder / "lab")
    (folder / "sweep.csv").write_text(sweep.result.csv_text(), encoding="utf-8")
    (folder / "presses.csv").write_text(sweep.truth.presses_csv(), encoding="utf-8")
    plots = folder / "plots"
    images = list(plot_temperature_fit(fit, coldstart.sensors, plots))
    images += list(plot_sweep(sweep, plots).values())
    images += plot_replays(replays, plots)
    text = results_text(fit, sweep, replays, provenance, sensor_id=sensor_id)
    (folder / "results.txt").write_text(text, encoding="utf-8")
    (folder / "report.html").write_text(_html(text, sorted(images), folder), encoding="utf-8")
    files = tuple(sorted(p for p in folder.rglob("*") if p.is_file()))
    return ReportRun(folder=folder, files=files, temperature=fit, sweep=sweep, replays=replays,
                     provenance=provenance)
