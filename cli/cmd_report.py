"""``biotac-calib report``: the whole calibration in one run, and ``render`` to redraw it."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from biotac_calib.options import ReadingOptions, ReportOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    app,
    command_line,
    examples,
    info,
    print_notes,
    print_table,
    read,
)
from biotac_calib_cli._flags import options, options_file, reading_options

if TYPE_CHECKING:
    from biotac_calib.report import ReportInputs

ColdstartOpt = Annotated[list[Path] | None, typer.Option(
    "--coldstart", help="Idle warm-up recording(s) for the temperature fit.",
    metavar="RECORDING", rich_help_panel=INPUT)]
ProbeOpt = Annotated[list[Path] | None, typer.Option(
    "--probe", help="Probe session with F/T and tags (the contact and force fits).",
    metavar="RECORDING", rich_help_panel=INPUT)]
GraspOpt = Annotated[list[Path] | None, typer.Option(
    "--grasp", help="A recorded grasp to replay (replay-grasp).", metavar="RECORDING",
    rich_help_panel=INPUT)]
RigOpt = Annotated[Path | None, typer.Option(
    "--rig", help="Rig file of the probe session (default: <stem>.rig.yaml beside it).",
    metavar="FILE", rich_help_panel=INPUT)]
SensorOpt = Annotated[str | None, typer.Option(
    "--sensor", help="The probed sensor (default: found from the recordings).", metavar="ID",
    rich_help_panel=METHOD)]
FingersOpt = Annotated[str | None, typer.Option(
    "--fingers", help="First finger and thumb of the grasp, comma separated (default: ff,th, "
                      "or the grasp recording's two BioTacs).", metavar="ID,ID",
    rich_help_panel=METHOD)]
OutputOpt = Annotated[Path | None, typer.Option(
    "-o", "--output", help="Run folder (default: reports/<probe stem>-<UTC time>, and "
                           "reports/latest points to it).", metavar="DIR",
    rich_help_panel=OUTPUT)]
ForceOpt = Annotated[bool, typer.Option("--force", help="Replace an existing run folder.",
                                        metavar="", rich_help_panel=OUTPUT)]
JobsOpt = Annotated[int, typer.Option(
    "--jobs", help="Worker processes for the fits and the figures (0: one per CPU).",
    metavar="N", rich_help_panel=METHOD)]
SvgOpt = Annotated[bool, typer.Option(
    "--svg", help="Also write every figure as SVG (the report embeds PNG).", metavar="",
    rich_help_panel=OUTPUT)]
FailOnOpt = Annotated[str | None, typer.Option(
    "--fail-on", help="Exit 1 when a verdict is 'attention' (or 'not-calibrated': either), "
                      "after writing the whole run folder.", metavar="attention|not-calibrated",
    rich_help_panel=OUTPUT)]
SeedOpt = Annotated[int, typer.Option("--seed", help="Seed of the press folds and grasps.",
                                      metavar="INT", rich_help_panel=METHOD)]
GraspSeedsOpt = Annotated[int, typer.Option("--grasp-seeds", help="Simulated grasps.",
                                            metavar="INT", rich_help_panel=METHOD)]
MinTdcRangeOpt = Annotated[float, typer.Option(
    "--min-tdc-range", help="Refuse a cold start whose idle tdc changes less (counts).",
    metavar="FLOAT", rich_help_panel=METHOD)]
MinForceOpt = Annotated[float, typer.Option(
    "--min-force", help="Least force of a scored contact sample (N).", metavar="FLOAT",
    rich_help_panel=METHOD)]
FormatOpt = Annotated[str, typer.Option("--format", help="What to rebuild.",
                                        metavar="html|pdf|both", rich_help_panel=OUTPUT)]
RunDirArg = Annotated[Path, typer.Argument(help="A run folder `biotac-calib report` wrote.",
                                           metavar="RUN_DIR")]
RenderOutOpt = Annotated[Path | None, typer.Option(
    "-o", "--output", help="Where the figures and report go (default: RUN_DIR itself).",
    metavar="DIR", rich_help_panel=OUTPUT)]

FAIL_ON = {"attention": ("attention",), "not-calibrated": ("attention", "not calibrated")}


def _jobs(jobs: int) -> int:
    import os

    from biotac_calib.core.errors import UsageError

    if jobs < 0 or jobs > 64:
        raise UsageError(f"--jobs must be 0..64, not {jobs}")
    return jobs or min(os.cpu_count() or 1, 4)


def _default_output(inputs: list[Path]) -> Path:
    """``reports/<stem of the first input>-<UTC time>`` (``builtin-...`` on the samples)."""
    import datetime

    from biotac_calib.core.sidecars import recording_stem

    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y%m%dT%H%M%SZ")
    stem = recording_stem(inputs[0]) if inputs else "builtin"
    return Path("reports") / f"{stem}-{stamp}"


@app.command("report", short_help="The whole calibration in one run: every fit, the grasp "
             "verification, calibration.yaml, report.html and report.pdf.", epilog=examples(
                 "biotac-calib report",
                 "biotac-calib report --coldstart cold.bag --probe probe.bag --rig probe.rig.yaml",
                 "biotac-calib report --coldstart cold.bag -o reports/hand1 --fail-on attention"))
@options_file("report")
@reading_options()
def report_cmd(
    reading: ReadingOptions,
    coldstart: ColdstartOpt = None,
    probe: ProbeOpt = None,
    rig: RigOpt = None,
    grasp: GraspOpt = None,
    sensor: SensorOpt = None,
    fingers: FingersOpt = None,
    output: OutputOpt = None,
    force: ForceOpt = False,
    jobs: JobsOpt = 0,
    svg: SvgOpt = False,
    fail_on: FailOnOpt = None,
    json_out: JsonOpt = False,
    seed: SeedOpt = ReportOptions.seed,
    grasp_seeds: GraspSeedsOpt = ReportOptions.grasp_seeds,
    min_tdc_range: MinTdcRangeOpt = ReportOptions.min_tdc_range,
    min_force_n: MinForceOpt = ReportOptions.min_force_n,
) -> None:
    """Run every step the recordings allow (the built-in samples when none is given) and write
    the run folder: calibration.yaml, lab/, metrics.json, results.txt, the tables, results.npz,
    plots/, run.log, report.html and report.pdf. Missing inputs are marked "not calibrated"
    with what to record."""
    from biotac_calib.core.files import check_not_inputs

    _check_fail_on(fail_on)
    opts = options(ReportOptions, sensor=sensor, min_tdc_range=min_tdc_range,
                   min_force_n=min_force_n, seed=seed, grasp_seeds=grasp_seeds,
                   fingers=None if fingers is None else tuple(fingers.split(",")))
    target, given = output or _default_output(probe or coldstart or grasp or []), [
        coldstart, probe, grasp, rig]
    check_not_inputs([("-o", target)], given)
    run, prov, target, files, notes = _run(target, opts, reading, given, n_jobs=_jobs(jobs),
                                           unique=output is None, force=force, svg=svg)
    print_notes(notes + (_latest(target) if output is None else []))
    _finish(run, prov, target, files, json_out=json_out, fail_on=fail_on)


def _check_fail_on(fail_on: str | None) -> None:
    from biotac_calib.core.errors import UsageError

    if fail_on is not None and fail_on not in FAIL_ON:
        raise UsageError(f"--fail-on must be attention or not-calibrated, not {fail_on!r}")


def _run(target: Path, opts: ReportOptions, reading: ReadingOptions, given: list[Any], *,
         n_jobs: int, unique: bool, force: bool, svg: bool = False
         ) -> tuple[Any, dict[str, Any], Path, list[Path], list[str]]:
    """Read, run and write the run folder (staged: a failed run leaves none): the run, its
    provenance, the folder, the files written and the notes."""
    import datetime

    from biotac_calib.core.files import StagedRunFolder
    from biotac_calib.report import report_job, write_report_outputs
    from biotac_calib.report.writer import owns_report_file
    from biotac_calib_cli.progress import ReportSteps

    started = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    with StagedRunFolder(target, option="-o", replace=force, kind="report",
                         owns=owns_report_file, inputs=given, unique=unique) as staged, \
            ReportSteps() as steps:
        inputs, notes, prov, opts = _read(steps, opts, reading, *given)
        run = report_job(inputs, opts, jobs=n_jobs, progress=steps)
        written = write_report_outputs(run, staged.staging, provenance=prov, jobs=n_jobs,
                                       started_utc=started, notes=notes, progress=steps.figure,
                                       svg=svg)
        steps.done("figures", f"{sum(p.suffix == '.png' for p in written.files)} figures, "
                   "report.html, report.pdf")
        target = staged.commit()
    return run, prov, target, written.files, notes + staged.notes


def _read(steps: Any, opts: ReportOptions, reading: ReadingOptions,
          coldstart: list[Path] | None, probe: list[Path] | None, grasp: list[Path] | None,
          rig: Path | None) -> tuple[ReportInputs, list[str], dict[str, Any], ReportOptions]:
    """The recordings (a progress step), the notes on them, the run's provenance and the
    options with the sensor and fingers the recordings tell."""
    from biotac_calib.calibration import make_provenance
    from biotac_calib.report.report_inputs import resolve_report_options
    from biotac_calib.report.report_reading import read_report_inputs

    steps.start("read")
    inputs, files, notes = read_report_inputs(coldstart, probe, grasp, rig, reading, read=read,
                                              say=info)
    steps.done("read", f"{sum(r.counts.read for r in _recordings(inputs)):,} messages")
    from biotac_calib_cli._app import STATE, message_counts

    STATE["report_messages"] = {role: message_counts(getattr(inputs, role)) for role in (
        "coldstart", "probe", "grasp") if getattr(inputs, role) is not None}
    opts, found = resolve_report_options(inputs, opts)
    prov = make_provenance(command_line=command_line(), inputs=files, options={
        **opts.resolved(), "input": reading.input_entry()})
    return inputs, notes + found, prov, opts


def _latest(target: Path) -> list[str]:
    """Point ``reports/latest`` to the run of a default folder; the note when it cannot."""
    from biotac_calib.core.files import point_link

    note = point_link(target.parent / "latest", target)
    return [note] if note else []


def _finish(run: Any, prov: dict[str, Any], target: Path, files: list[Path], *, json_out: bool,
            fail_on: str | None) -> None:
    """Print the verdicts (or the --json object) and apply --fail-on."""
    import json

    doc = run.json_summary(provenance=prov)
    if json_out:
        print(json.dumps({"run_dir": str(target), **doc, "messages": _messages(run)}, indent=2,
                         sort_keys=True))
    else:
        print_table(["part", "figure", "value", "target", "verdict"],
                    [[v["title"], v["figure"], _value(v), v["target"], v["status"]]
                     for v in doc["verdicts"].values()], fold_from=5)
        print(f"report: {target / 'report.html'} (and report.pdf)")
    info(f"wrote {len(files)} files under {target}")
    statuses = [v["status"] for v in doc["verdicts"].values()]
    if fail_on is not None and any(s in FAIL_ON[fail_on] for s in statuses):
        info(f"--fail-on {fail_on}: a verdict is not pass")
        raise typer.Exit(1)


def _messages(run: Any) -> dict[str, Any]:
    """Per input role read (coldstart, probe, grasp), its messages read, used and skipped."""
    from biotac_calib_cli._app import STATE

    return dict(STATE.get("report_messages") or {})


def _value(v: dict[str, Any]) -> str:
    return "-" if v["value"] is None else f"{v['value']:.3f} {v['unit']}".strip()


def _recordings(inputs: ReportInputs) -> list[Any]:
    return [r for r in (inputs.coldstart, inputs.probe, inputs.grasp) if r is not None]


@app.command("render", short_help="Redraw a report run's figures, report.html and report.pdf "
             "from its results.npz alone.", epilog=examples(
                 "biotac-calib render reports/latest",
                 "biotac-calib render reports/hand1 -o /tmp/hand1 --format pdf"))
def render_cmd(run_dir: RunDirArg, output: RenderOutOpt = None, fmt: FormatOpt = "both",
               jobs: JobsOpt = 0, svg: SvgOpt = False) -> None:
    """Rebuild plots/ and the report of RUN_DIR from results.npz + options.yaml (no recording
    needed), into RUN_DIR or -o DIR."""
    from biotac_calib.core.errors import RecordingError, UsageError
    from biotac_calib.core.files import StagedOutputs
    from biotac_calib.report import render_report

    formats = {"html": ("html",), "pdf": ("pdf",), "both": ("html", "pdf")}.get(fmt)
    if formats is None:
        raise UsageError(f"--format must be html, pdf or both, not {fmt!r}")
    if not run_dir.is_dir():  # before staging: RUN_DIR is also the default -o
        raise RecordingError(f"{run_dir} {'is not a folder' if run_dir.exists() else 'does not exist'}"
                             "; give a run folder `biotac-calib report` wrote")
    out = output or run_dir
    with StagedOutputs() as staged:  # a failed render leaves the folder as it was
        files = render_report(run_dir, staged.folder(out, option="-o"), formats=formats,
                              jobs=_jobs(jobs), svg=svg)
        staged.commit()
    print(f"rendered {len(files)} files into {out}")
