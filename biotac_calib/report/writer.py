"""The report's run folder: every file of a report run, and ``render``'s redraw of it.

``write_report_outputs`` writes the whole folder (after kalibr / mrcal, a calibration run
leaves everything behind that shows how good it is)::

    calibration.yaml        the calibration (format biotac-calib/1, with provenance)
    lab/                    the lab runtime's temperature_calibration.yaml, force_calibration.yaml
    sensor_model.yaml       the model of the probed sensor the simulated grasps ran on
    metrics.json            every headline figure with statistic, unit, noise; the verdicts
    results.txt             the same for people, fixed precision
    sweep.csv presses.csv electrodes_<method>.csv grasp_seeds.csv    the tables
    results.npz options.yaml                  every array behind the figures (``render``)
    plots/<part>/*.png *.svg                  the figures
    run.log                 the steps, their counts and times, the notes
    report.html report.pdf  the report (self-contained page, and the same as PDF)

``render_report`` redraws ``plots/`` and the two documents from ``results.npz`` +
``options.yaml`` alone.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from biotac_calib.outputs import Written

if TYPE_CHECKING:
    from biotac_calib.report.document import Document
    from biotac_calib.report.figures import DrawnFigures
    from biotac_calib.report.run import ReportRun

FORMATS = ("html", "pdf")

_OWN_FILES = re.compile(
    r"(calibration\.yaml|metrics\.json|results\.txt|results\.npz|options\.yaml|run\.log"
    r"|report\.html|report\.pdf|sweep\.csv|presses\.csv|grasp_seeds\.csv|sensor_model\.yaml"
    r"|electrodes_[a-z0-9_]+\.csv|lab/[a-z0-9_]+\.yaml|plots/[A-Za-z0-9_./-]+\.(png|svg))")


def owns_report_file(rel: Path) -> bool:
    """Whether ``rel`` (a path inside a run folder) is one of the files a report run writes:
    what ``report --force`` may delete when it replaces a run folder."""
    return _OWN_FILES.fullmatch(rel.as_posix()) is not None


def results_text(run: ReportRun, provenance: Mapping[str, Any]) -> str:
    """``results.txt``: the verdicts and every table of the report as text, fixed precision."""
    from biotac_calib import __version__
    from biotac_calib.report.document import STATUS_TEXT, report_document, verdict_value
    from biotac_calib.report.figures import DrawnFigures

    doc = report_document(run, DrawnFigures(), provenance=provenance)
    lines = [f"biotac-calib {__version__} calibration results", ""]
    lines.append(f"command: {' '.join(provenance.get('command_line', []))}")
    for item in provenance.get("inputs", []):
        lines.append(f"input: {item.get('name')} {item.get('size')} bytes sha256 "
                     f"{item.get('sha256')}")
    lines += ["", "== verdicts =="]
    for v in doc.verdicts:
        lines.append(f"{v.part:<13} {STATUS_TEXT[v.status]:<15} {v.figure} = "
                     f"{verdict_value(v)} (target {v.target})")
        if v.advice:
            lines.append(f"{'':<13} {v.advice}")
    for sec in doc.sections:
        lines += ["", f"== {sec.title.lower()} =="]
        lines += [f"note: {n}" for n in sec.notes]
        for t in sec.tables:
            lines.append(t.caption)
            widths = [max(len(h), *(len(r[i]) for r in t.rows)) if t.rows else len(h)
                      for i, h in enumerate(t.header)]
            lines.append("  " + "  ".join(h.ljust(w) for h, w in zip(t.header, widths, strict=True)))
            for r in t.rows:
                lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
    lines += ["", "== steps =="]
    for row in doc.steps.rows:
        lines.append(f"{row[0]:<30} {row[1]:<8} {row[2]}")
    return "\n".join(lines) + "\n"


def run_log(run: ReportRun, notes: Sequence[str], *, started_utc: str) -> str:
    """``run.log``: when, the steps with their counts and times, the notes."""
    from biotac_calib import __version__
    from biotac_calib.report.run import STEP_TITLES

    lines = [f"biotac-calib {__version__} report, started {started_utc}"]
    for s in run.log:
        what = s.count or s.reason
        lines.append(f"{STEP_TITLES[s.step]:<30} {s.status:<8} {s.seconds:7.2f} s  {what}")
    lines += [f"note: {n}" for n in notes]
    return "\n".join(lines) + "\n"


def _tables(run: ReportRun, folder: Path) -> list[Path]:
    """The CSV tables of the steps that ran."""
    from biotac_calib.core.files import atomic_write_text

    files: list[Path] = []

    def put(name: str, text: str) -> None:
        atomic_write_text(folder / name, text)
        files.append(folder / name)

    if run.sweep is not None:
        put("sweep.csv", run.sweep.result.csv_text())
        put("presses.csv", run.sweep.presses_csv)
    for method, er in run.electrodes.items():
        put(f"electrodes_{method}.csv", er.csv_text())
    if run.grasp_sims:
        rows = ["seed,calibration_ok,steady_state_force_n,steady_state_error_rel,"
                "settling_time_s,latency_ff_ms,latency_th_ms,object_displacement_mm"]
        for s in run.grasp_sims:
            m, lat = s.metrics, s.metrics.get("contact_latency_ms") or {}
            cells = [m.get("steady_state_force_n"), m.get("steady_state_error_rel"),
                     m.get("settling_time_s"), lat.get("ff"), lat.get("th"),
                     m.get("object_displacement_mm")]
            rows.append(f"{s.options.seed},{int(s.calibration_ok)}," + ",".join(
                "" if c is None else f"{float(c):.4f}" for c in cells))
        put("grasp_seeds.csv", "\n".join(rows) + "\n")
    return files


def write_documents(run: ReportRun, drawn: DrawnFigures, folder: Path, *,
                    provenance: Mapping[str, Any], formats: Sequence[str] = FORMATS,
                    files: Sequence[str] = ()) -> list[Path]:
    """``report.html`` and/or ``report.pdf`` of ``run`` into ``folder``."""
    from biotac_calib.core.files import atomic_write_text
    from biotac_calib.report.document import report_document
    from biotac_calib.report.html import render_html
    from biotac_calib.report.pdf import write_pdf

    doc: Document = report_document(run, drawn, provenance=provenance, files=files)
    out = []
    if "html" in formats:
        atomic_write_text(folder / "report.html", render_html(doc))
        out.append(folder / "report.html")
    if "pdf" in formats:
        out.append(write_pdf(doc, folder / "report.pdf"))
    return out


def write_report_outputs(run: ReportRun, folder: Path, *, provenance: Mapping[str, Any],
                         jobs: int = 1, started_utc: str = "", notes: Sequence[str] = (),
                         progress: Callable[[str], None] | None = None,
                         svg: bool = False) -> Written:
    """Every file of a report run into ``folder`` (created), from the run alone: a loaded run
    rewrites the same files (``run.log`` aside, which has the times). The figures are PNG,
    and SVG too with ``svg``."""
    from biotac_calib.calibration import save_calibration
    from biotac_calib.core.files import atomic_write_text
    from biotac_calib.report.figures import draw_figures
    from biotac_calib.report.verdicts import metrics_document

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = Written(notes=list(notes))
    cal = run.calibration()
    save_calibration(cal, folder / "calibration.yaml", provenance=provenance)
    lab = folder / "lab"
    if run.temperature is not None:
        from biotac_calib.outputs import write_lab_temperature

        out.extend(write_lab_temperature(folder / "calibration.yaml", lab))
    pdc = cal.section(run.options.probed, "pdc")
    if pdc is not None:
        from biotac_calib.calibration.lab_export import export_lab_force

        lab.mkdir(parents=True, exist_ok=True)
        export_lab_force(pdc, lab)
    if run.sensor_model:
        from biotac_calib.sim.sensor_model import SensorModel, dump_sensor_model

        atomic_write_text(folder / "sensor_model.yaml",
                          dump_sensor_model(SensorModel.from_dict(run.sensor_model)))
    atomic_write_text(folder / "metrics.json",
                      json.dumps(metrics_document(run, provenance), indent=2, sort_keys=True)
                      + "\n")
    atomic_write_text(folder / "results.txt", results_text(run, provenance))
    _tables(run, folder)
    run.save(folder)
    drawn = draw_figures(run, folder / "plots", jobs=jobs, progress=progress, svg=svg)
    atomic_write_text(folder / "run.log", run_log(run, out.notes, started_utc=started_utc))
    names = sorted({p.name for p in folder.iterdir() if p.is_file()}
                   | {"lab/", "plots/", "report.html", "report.pdf"})
    write_documents(run, drawn, folder, provenance=provenance, files=names)
    out.files = sorted(p for p in folder.rglob("*") if p.is_file())
    return out


def render_report(run_dir: Path, out: Path, *, formats: Sequence[str] = FORMATS,
                  jobs: int = 1, progress: Callable[[str], None] | None = None,
                  svg: bool = False) -> list[Path]:
    """Redraw the figures and the report of the run in ``run_dir`` into ``out``, from its
    ``results.npz`` + ``options.yaml`` (and the provenance of its ``calibration.yaml``).

    Raises:
        RecordingError: The files are unreadable, or their arrays do not rebuild the run or
            draw its figures (an entry missing, of another shape, empty or all NaN): one
            line naming ``results.npz``. Nothing is drawn from such a run, not even the
            figures that would draw, so a damaged folder is never taken for a good report.
    """
    from biotac_calib.core.saved_runs import DAMAGE, damaged
    from biotac_calib.report.figures import draw_figures
    from biotac_calib.report.run import ReportRun

    run = ReportRun.load(run_dir)
    provenance = _provenance(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    try:
        drawn = draw_figures(run, out / "plots", jobs=jobs, progress=progress, svg=svg)
        names = sorted({p.name for p in run_dir.iterdir() if p.is_file()} | {"lab/", "plots/"})
        files = write_documents(run, drawn, out, provenance=provenance, formats=formats,
                                files=names)
    except DAMAGE as exc:
        # loading checks the names of the arrays; their shapes and values only the drawing
        raise damaged(run_dir, ReportRun.KIND, exc) from exc
    return sorted(drawn.files.values()) + files


def _provenance(run_dir: Path) -> dict[str, Any]:
    """The provenance saved in the run's calibration file (empty when there is none)."""
    from biotac_calib.calibration import load_calibration

    path = run_dir / "calibration.yaml"
    return dict(load_calibration(path).provenance) if path.is_file() else {}
