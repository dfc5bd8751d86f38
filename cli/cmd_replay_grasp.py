"""``biotac-calib replay-grasp``: a recorded grasp through the pipeline and algorithm 1."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import ReplayGraspOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MsgDirOpt,
    RecordingArg,
    RunForceOpt,
    TactileTopicOpt,
    TimeSourceOpt,
    app,
    examples,
    info,
    options,
    print_notes,
    read,
    recording_paths,
)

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
OutputOpt = Annotated[Path, typer.Option("-o", "--output", help="Output folder.", metavar="DIR",
                                         rich_help_panel=OUTPUT)]


@app.command("replay-grasp", short_help="Replay a recorded grasp through the pipeline and the "
             "controller's decisions: contacts, phases, efforts, force.", epilog=examples(
                 "biotac-calib replay-grasp grasp.bag --calibration calibration.yaml -o out/",
                 "biotac-calib replay-grasp --json"))
def replay_grasp_cmd(
    recordings: RecordingArg = None,
    calibration: CalibrationOpt = None,
    fingers: FingersOpt = DEFAULT_FINGERS,
    estimator: EstimatorOpt = ReplayGraspOptions.estimator,
    output: OutputOpt = Path("reports/replay-grasp"),
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
) -> None:
    """Per finger the contact onsets and releases of contact(), the force estimate, and the
    phases and efforts algorithm 1 would have chosen; errors against a truth file beside it."""
    from biotac_calib import jobs
    from biotac_calib.calibration import load_calibration
    from biotac_calib.core.errors import UsageError
    from biotac_calib.grasp.grasp_replay import grasp_truth, replay_grasp_job, write_grasp_replay_outputs

    opts = options(ReplayGraspOptions, fingers=tuple(f.strip() for f in fingers.split(",")),
                   estimator=estimator)
    jobs.check_targets(("-o", output, None),
                       runs={"-o": "replay-grasp"}, force=force)
    if calibration is None and recordings:
        raise UsageError("give the calibration of this hand with --calibration (the built-in "
                         "sample calibration only goes with the built-in grasp sample)")
    paths = recording_paths(recordings, default="grasp")
    if calibration is None:
        from biotac_calib.jobs.sample_calibration import sample_calibration

        calibration = sample_calibration(progress=info)
        info(f"no --calibration: using the built-in sample calibration {calibration}")
    cal = load_calibration(calibration)
    truth = grasp_truth(paths[0])  # the small files first: a bad one costs no reading
    rec = read(paths, msg_dir=msg_dir, time_source=time_source, tactile_topic=tactile_topic)
    run = replay_grasp_job(rec, cal, opts, truth=truth)
    print_notes(run.notes)
    with jobs.StagedOutputs() as staged:
        files = staged.commit_all(write_grasp_replay_outputs(run, staged.folder(output,
                                                                                 option="-o")))
    if json_out:
        print(json.dumps(run.json_summary(), indent=2, sort_keys=True))
        info(f"wrote: {', '.join(map(str, files))}")
        return
    print("\n".join([*run.summary_lines(), f"wrote: {', '.join(map(str, files))}"]))
