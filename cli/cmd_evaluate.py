"""``biotac-calib evaluate``: contact (mm) and force (N) errors against the rig's truth."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import EvaluateOptions, ReadingOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    JsonOpt,
    OutputFolderOpt,
    RecordingArg,
    RigOpt,
    RunForceOpt,
    app,
    examples,
    read,
    recording_paths,
)
from biotac_calib_cli._batch import batch_recordings
from biotac_calib_cli._flags import options, options_file, reading_options
from biotac_calib_cli._run import Done, Out, run_command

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


def _evaluate(recordings: list[Path] | None, reading: ReadingOptions, rig: Path | None,
              calibration: Path | None, opts: EvaluateOptions) -> Done:
    """The calibration, the rig, the probe session; the evaluation and its notes."""
    from biotac_calib.calibration import load_calibration
    from biotac_calib.ingest.quality import quality_notes
    from biotac_calib.jobs.evaluate_job import evaluate_job
    from biotac_calib.jobs.evaluate_policy import held_out_policy
    from biotac_calib.jobs.probe_inputs import rig_for

    cal = None if calibration is None else load_calibration(calibration)
    paths = recording_paths(recordings, default="probe")
    rig_obj, _, notes = rig_for(rig, paths[0])
    rec = read(paths, reading)
    here, held_out = held_out_policy(cal, calibration, paths)
    run = evaluate_job(rec, rig_obj, cal, opts, fitted_here=here)
    if opts.sensor is None:
        notes.append(f"probed sensor found from the data: {run.sensor}")
    return Done(run, notes + run.notes + quality_notes(rec, [run.sensor]) + held_out)


@app.command("evaluate", short_help="Score contact (mm) and force (N) estimates against the "
             "rig's truth on held-out presses.", epilog=examples(
                 "biotac-calib evaluate probe.bag --calibration calibration.yaml -o eval/",
                 "biotac-calib evaluate probe.bag --compare-electrode-methods --json"))
@options_file("evaluate")
@reading_options()
@batch_recordings("")
def evaluate_cmd(
    reading: ReadingOptions,
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    calibration: CalibrationOpt = None,
    sensor: SensorOpt = EvaluateOptions.sensor,
    folds: FoldsOpt = EvaluateOptions.folds,
    seed: SeedOpt = EvaluateOptions.seed,
    compare_electrode_methods: CompareOpt = EvaluateOptions.compare_electrode_methods,
    output: OutputFolderOpt = Path("reports/evaluate"),
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
) -> None:
    """Score contact (eq. 3.8, 3.11, learned) and normal force (eq. 3.14 at the true and the
    estimated contact, learned) on held-out presses; write metrics.json, results.npz, plots."""
    from biotac_calib.outputs.evaluate_outputs import write_evaluate_outputs

    opts = options(EvaluateOptions, sensor=sensor, folds=folds, seed=seed,
                   compare_electrode_methods=compare_electrode_methods)
    run_command(lambda: _evaluate(recordings, reading, rig, calibration, opts),
                lambda d, out: write_evaluate_outputs(d.run, out["-o"]),
                [Out("-o", output, run="evaluate")], inputs=[recordings, rig, calibration],
                force=force, json_out=json_out, doc=lambda d, f, s: d.run.metrics)
