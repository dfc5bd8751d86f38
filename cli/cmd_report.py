"""``biotac-calib report``: the whole calibration in one run, and ``render`` to redraw it."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from biotac_calib.options import ReportOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MsgDirOpt,
    TactileTopicOpt,
    TagTopicOpt,
    TimeSourceOpt,
    WrenchTopicOpt,
    app,
    command_line,
    examples,
    info,
    options,
    print_notes,
    print_table,
    read,
    reading_options,
)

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


def _inputs(coldstart: list[Path] | None, probe: list[Path] | None, grasp: list[Path] | None,
            rig: Path | None, topics: dict[str, Any]) -> tuple[ReportInputs, list[Path],
                                                                list[str]]:
    """Read what was given; the built-in samples only when no recording is given at all."""
    from biotac_calib.core.sidecars import rig_beside
    from biotac_calib.grasp.grasp_replay import grasp_truth
    from biotac_calib.groundtruth import load_rig
    from biotac_calib.report import ReportInputs

    builtin = not (coldstart or probe or grasp)
    if builtin:
        from biotac_calib.sim.builtin import sample_recording

        coldstart, probe, grasp = ([sample_recording(k)] for k in ("coldstart", "probe",
                                                                   "grasp"))
        info("no recording given: using the built-in samples (cold start, probe session, "
             "grasp)")
    notes: list[str] = []
    rig_path = rig if rig is not None or not probe else rig_beside(probe[0])
    if rig_path is not None and rig is None:
        notes.append(f"using the rig file beside the probe session: {rig_path}")
    rig_obj = load_rig(rig_path) if rig_path is not None else None  # a bad rig fails first
    wrench = {"wrench_topic": topics.pop("wrench_topic"), "tag_topic": topics.pop("tag_topic")}
    cold = read(coldstart, **topics) if coldstart else None
    probe_rec = read(probe, **topics, **wrench) if probe else None
    grasp_rec = read(grasp, **topics) if grasp else None
    truth = grasp_truth(grasp[0]) if grasp else None
    files = [*(coldstart or []), *(probe or []), *([rig_path] if rig_path else []),
             *(grasp or [])]
    return (ReportInputs(coldstart=cold, probe=probe_rec, rig=rig_obj, grasp=grasp_rec,
                         grasp_truth=truth, builtin=builtin), files, notes)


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
def report_cmd(
    coldstart: ColdstartOpt = None,
    probe: ProbeOpt = None,
    rig: RigOpt = None,
    grasp: GraspOpt = None,
    sensor: SensorOpt = None,
    fingers: FingersOpt = None,
    output: OutputOpt = None,
    force: ForceOpt = False,
    jobs: JobsOpt = 0,
    fail_on: FailOnOpt = None,
    json_out: JsonOpt = False,
    seed: SeedOpt = ReportOptions.seed,
    grasp_seeds: GraspSeedsOpt = ReportOptions.grasp_seeds,
    min_tdc_range: MinTdcRangeOpt = ReportOptions.min_tdc_range,
    min_force: MinForceOpt = ReportOptions.min_force_n,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
    wrench_topic: WrenchTopicOpt = None,
    tag_topic: TagTopicOpt = None,
) -> None:
    """Run every step the recordings allow (the built-in samples when none is given) and write
    the run folder: calibration.yaml, lab/, metrics.json, results.txt, the tables, results.npz,
    plots/, run.log, report.html and report.pdf. Missing inputs are marked "not calibrated"
    with what to record."""
    import datetime

    from biotac_calib.core.errors import UsageError
    from biotac_calib.core.files import StagedRunFolder, check_not_inputs
    from biotac_calib.report import report_job, write_report_outputs
    from biotac_calib.report.writer import owns_report_file
    from biotac_calib_cli.progress import ReportSteps

    if fail_on is not None and fail_on not in FAIL_ON:
        raise UsageError(f"--fail-on must be attention or not-calibrated, not {fail_on!r}")
    opts = options(ReportOptions, sensor=sensor, min_tdc_range=min_tdc_range,
                   min_force_n=min_force, seed=seed, grasp_seeds=grasp_seeds,
                   fingers=None if fingers is None else tuple(fingers.split(",")))
    n_jobs = _jobs(jobs)
    target, given = output or _default_output(probe or coldstart or grasp or []), [
        coldstart, probe, grasp, rig]
    check_not_inputs([("-o", target)], given)
    started = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    topics = {"tactile_topic": tactile_topic, "msg_dir": msg_dir, "time_source": time_source,
              "wrench_topic": wrench_topic, "tag_topic": tag_topic}
    with StagedRunFolder(target, option="-o", replace=force, kind="report",
                         owns=owns_report_file, inputs=given, unique=output is None) as staged, \
            ReportSteps() as steps:
        inputs, notes, prov, opts = _read(steps, opts, coldstart, probe, grasp, rig, topics)
        run = report_job(inputs, opts, jobs=n_jobs, progress=steps)
        written = write_report_outputs(run, staged.staging, provenance=prov, jobs=n_jobs,
                                       started_utc=started, notes=notes, progress=steps.figure)
        steps.done("figures", f"{sum(p.suffix == '.png' for p in written.files)} figures, "
                   "report.html, report.pdf")
        target = staged.commit()
    print_notes(notes + staged.notes + (_latest(target) if output is None else []))
    _finish(run, prov, target, written.files, json_out=json_out, fail_on=fail_on)


def _read(steps: Any, opts: ReportOptions, coldstart: list[Path] | None,
          probe: list[Path] | None, grasp: list[Path] | None, rig: Path | None,
          topics: dict[str, Any]
          ) -> tuple[ReportInputs, list[str], dict[str, Any], ReportOptions]:
    """The recordings (a progress step), the notes on them, the run's provenance and the
    options with the sensor and fingers the recordings tell."""
    from biotac_calib.calibration import make_provenance
    from biotac_calib.report.report_inputs import resolve_report_options

    steps.start("read")
    inputs, files, notes = _inputs(coldstart, probe, grasp, rig, dict(topics))
    steps.done("read", f"{sum(r.counts.read for r in _recordings(inputs)):,} messages")
    opts, found = resolve_report_options(inputs, opts)
    prov = make_provenance(command_line=command_line(), inputs=files, options={
        **opts.resolved(), "input": reading_options(**topics)})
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
        print(json.dumps({"run_dir": str(target), **doc}, indent=2, sort_keys=True))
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


def _value(v: dict[str, Any]) -> str:
    return "-" if v["value"] is None else f"{v['value']:.3f} {v['unit']}".strip()


def _recordings(inputs: ReportInputs) -> list[Any]:
    return [r for r in (inputs.coldstart, inputs.probe, inputs.grasp) if r is not None]


@app.command("render", short_help="Redraw a report run's figures, report.html and report.pdf "
             "from its results.npz alone.", epilog=examples(
                 "biotac-calib render reports/latest",
                 "biotac-calib render reports/hand1 -o /tmp/hand1 --format pdf"))
def render_cmd(run_dir: RunDirArg, output: RenderOutOpt = None, fmt: FormatOpt = "both",
               jobs: JobsOpt = 0) -> None:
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
                              jobs=_jobs(jobs))
        staged.commit()
    print(f"rendered {len(files)} files into {out}")
