"""``biotac-calib evaluate``: contact (mm) and force (N) errors against the rig's truth."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import EvaluateOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MsgDirOpt,
    RecordingArg,
    RigOpt,
    RunForceOpt,
    TactileTopicOpt,
    TagTopicOpt,
    TimeSourceOpt,
    WrenchTopicOpt,
    app,
    examples,
    info,
    options,
    print_notes,
    read,
    recording_paths,
)

CalibrationOpt = Annotated[Path | None, typer.Option(
    "--calibration", help="The calibration to score (without: every model is fitted per press "
                          "fold on this recording).", metavar="FILE", rich_help_panel=INPUT)]
SensorOpt = Annotated[str | None, typer.Option(
    "--sensor", help="The probed BioTac (default: the one in contact during the presses).",
    metavar="ID", rich_help_panel=METHOD)]
FoldsOpt = Annotated[int, typer.Option("--folds", help="Press folds of the held-out figures.",
                                       metavar="INT", rich_help_panel=METHOD)]
SeedOpt = Annotated[int, typer.Option("--seed", help="Seed of the press folds.", metavar="INT",
                                      rich_help_panel=METHOD)]
CompareOpt = Annotated[bool, typer.Option(
    "--compare-electrode-methods", help="Also score uncalibrated vs the three electrode "
                                        "calibrations (fig. 3.23).", metavar="",
    rich_help_panel=METHOD)]
OutputOpt = Annotated[Path, typer.Option("-o", "--output", help="Output folder.", metavar="DIR",
                                         rich_help_panel=OUTPUT)]


@app.command("evaluate", short_help="Score contact (mm) and force (N) estimates against the "
             "rig's truth on held-out presses.", epilog=examples(
                 "biotac-calib evaluate probe.bag --calibration calibration.yaml -o eval/",
                 "biotac-calib evaluate probe.bag --compare-electrode-methods --json"))
def evaluate_cmd(
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    calibration: CalibrationOpt = None,
    sensor: SensorOpt = EvaluateOptions.sensor,
    folds: FoldsOpt = EvaluateOptions.folds,
    seed: SeedOpt = EvaluateOptions.seed,
    compare_electrode_methods: CompareOpt = EvaluateOptions.compare_electrode_methods,
    output: OutputOpt = Path("reports/evaluate"),
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
    wrench_topic: WrenchTopicOpt = None,
    tag_topic: TagTopicOpt = None,
) -> None:
    """Score contact (eq. 3.8, 3.11, learned) and normal force (eq. 3.14 at the true and the
    estimated contact, learned) on held-out presses; write metrics.json, results.npz, plots."""
    from biotac_calib import jobs
    from biotac_calib.calibration import load_calibration
    from biotac_calib.evaluate.error_stats import fitted_on
    from biotac_calib.ingest.quality import quality_notes
    from biotac_calib.jobs.evaluate_job import evaluate_job, write_evaluate_outputs

    opts = options(EvaluateOptions, sensor=sensor, folds=folds, seed=seed,
                   compare_electrode_methods=compare_electrode_methods)
    jobs.check_targets(("-o", output, None), inputs=[recordings, rig, calibration],
                       runs={"-o": "evaluate"}, force=force)
    cal = None if calibration is None else load_calibration(calibration)
    paths = recording_paths(recordings, default="probe")
    rig_obj, _, notes = jobs.rig_for(rig, paths[0])
    rec = read(paths, msg_dir=msg_dir, time_source=time_source, tactile_topic=tactile_topic,
               wrench_topic=wrench_topic, tag_topic=tag_topic)
    here = cal is None or fitted_on(cal, paths)
    run = evaluate_job(rec, rig_obj, cal, opts, fitted_here=here)
    if sensor is None:
        notes.append(f"probed sensor found from the data: {run.sensor}")
    notes += run.notes + quality_notes(rec, [run.sensor])
    print_notes(notes + ([f"{calibration} was fitted on this recording, so its stored contact, "
                          "pdc and learned values were not scored: every model was refitted "
                          "per press fold (held out); evaluate it on another probe session to "
                          "score the stored values"] if cal is not None and here else []))
    with jobs.StagedOutputs() as staged:
        files = staged.commit_all(write_evaluate_outputs(run, staged.folder(output, option="-o")))
    if json_out:
        print(json.dumps(run.json_summary(), indent=2, sort_keys=True))
        info(f"wrote: {', '.join(map(str, files))}")
        return
    print("\n".join([*run.summary_lines(), f"wrote: {', '.join(map(str, files))}"]))
