"""``biotac-calib replay-grasp``: a recorded grasp through the pipeline and algorithm 1."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import ReadingOptions, ReplayGraspOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    JsonOpt,
    OutputFolderOpt,
    RecordingArg,
    RunForceOpt,
    app,
    examples,
    info,
    print_notes,
    read,
    recording_paths,
)
from biotac_calib_cli._flags import options, options_file, reading_options
from biotac_calib_cli._run import Done, Out, run_command

DEFAULT_FINGERS = ",".join(ReplayGraspOptions.fingers)

CalibrationOpt = Annotated[Path | None, typer.Option(
    "--calibration", help="The calibration (temperature, and the force sections where a finger "
                          "has them); required with a recording.", metavar="FILE",
    rich_help_panel=INPUT)]
FingersOpt = Annotated[str, typer.Option(
    "--fingers", help="First finger and thumb, comma separated.", metavar="ID,ID",
    rich_help_panel=METHOD)]
EstimatorOpt = Annotated[str, typer.Option(
    "--estimator", help="Force estimate: idw (eq. 3.14 at the estimated contact) or learned.",
    metavar="idw|learned", rich_help_panel=METHOD)]


def _replay_grasp(recordings: list[Path] | None, reading: ReadingOptions,
                  calibration: Path | None, opts: ReplayGraspOptions) -> Done:
    """The calibration (the sample one with the built-in grasp), the grasp's truth file, the
    recording read and replayed."""
    from biotac_calib.calibration import load_calibration
    from biotac_calib.grasp.grasp_replay import grasp_truth, replay_grasp_job
    from biotac_calib.outputs.grasp_calibration import grasp_calibration

    paths = recording_paths(recordings, default="grasp")
    path, notes = grasp_calibration(calibration, recording_given=bool(recordings), progress=info)
    print_notes(notes)
    cal = load_calibration(path)
    truth = grasp_truth(paths[0])  # the small files first: a bad one costs no reading
    rec = read(paths, reading)
    run = replay_grasp_job(rec, cal, opts, truth=truth)
    return Done(run, run.notes)


@app.command("replay-grasp", short_help="Replay a recorded grasp through the pipeline and the "
             "controller's decisions: contacts, phases, efforts, force.", epilog=examples(
                 "biotac-calib replay-grasp grasp.bag --calibration calibration.yaml -o out/",
                 "biotac-calib replay-grasp --json"))
@options_file("replay-grasp")
@reading_options(wrench=False)
def replay_grasp_cmd(
    reading: ReadingOptions,
    recordings: RecordingArg = None,
    calibration: CalibrationOpt = None,
    fingers: FingersOpt = DEFAULT_FINGERS,
    estimator: EstimatorOpt = ReplayGraspOptions.estimator,
    output: OutputFolderOpt = Path("reports/replay-grasp"),
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
) -> None:
    """Per finger the contact onsets and releases of contact(), the force estimate, and the
    phases and efforts algorithm 1 would have chosen; errors against a truth file beside it."""
    from biotac_calib.outputs.grasp_outputs import write_grasp_replay_outputs

    opts = options(ReplayGraspOptions, fingers=tuple(f.strip() for f in fingers.split(",")),
                   estimator=estimator)
    run_command(lambda: _replay_grasp(recordings, reading, calibration, opts),
                lambda d, out: write_grasp_replay_outputs(d.run, out["-o"]),
                [Out("-o", output, run="replay-grasp")], force=force, json_out=json_out,
                doc=lambda d, f, s: d.run.summary)
