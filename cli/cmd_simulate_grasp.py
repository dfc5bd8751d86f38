"""``biotac-calib simulate-grasp``: verify a calibration in the thesis' two-finger grasp."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import SimulateGraspOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    RunForceOpt,
    app,
    examples,
    info,
    options,
    print_notes,
)

CalibrationOpt = Annotated[Path | None, typer.Option(
    "--calibration", help="The calibration to verify (default: the built-in sample "
                          "calibration, fitted on the built-in samples).", metavar="FILE",
    rich_help_panel=INPUT)]
TargetForceOpt = Annotated[float | None, typer.Option(
    "--target-force", help="Grip force to hold, from the calibrated estimate (N; default 1).",
    metavar="N", rich_help_panel=METHOD)]
TargetPdcOpt = Annotated[float | None, typer.Option(
    "--target-pdc", help="Hold a normalized pdc target instead, as the thesis did (counts).",
    metavar="COUNTS", rich_help_panel=METHOD)]
EstimatorOpt = Annotated[str, typer.Option(
    "--estimator", help="Force estimate: idw (eq. 3.14 at the estimated contact) or learned.",
    metavar="idw|learned", rich_help_panel=METHOD)]
ObjectOpt = Annotated[str, typer.Option("--object", help="The grasped object.",
                                        metavar="soft|rigid|fragile", rich_help_panel=METHOD)]
ColdOpt = Annotated[bool, typer.Option("--cold-start", metavar="", help="The BioTacs were just powered on "
                                       "(warm-up drift).", rich_help_panel=METHOD)]
SeedOpt = Annotated[int, typer.Option("--seed", help="Seed of the grasp (contact points, gains, "
                                      "noise).", metavar="INT", rich_help_panel=METHOD)]
DurationOpt = Annotated[float, typer.Option("--duration", help="Simulated time (s).",
                                            metavar="S", rich_help_panel=METHOD)]
ReleaseOpt = Annotated[float | None, typer.Option(
    "--release-at", help="Open the gripper at this time and check that both sensors are idle "
                         "again within 3 s (s).", metavar="S", rich_help_panel=METHOD)]
OutputOpt = Annotated[Path, typer.Option("-o", "--output", help="Output folder.", metavar="DIR",
                                         rich_help_panel=OUTPUT)]


DEFAULT_FINGERS = ",".join(SimulateGraspOptions.fingers)
FingersOpt = Annotated[str, typer.Option(
    "--fingers", help="The calibration's sensors the simulated first finger and thumb use, "
                      "comma separated.", metavar="ID,ID", rich_help_panel=METHOD)]


@app.command("simulate-grasp", short_help="Verify a calibration in closed loop: the thesis' "
             "two-finger grasp (algorithm 1) on the simulated BioTacs.", epilog=examples(
                 "biotac-calib simulate-grasp -o grasp/",
                 "biotac-calib simulate-grasp --calibration calibration.yaml --target-force 1.5 "
                 "--object fragile --json",
                 "biotac-calib simulate-grasp --target-pdc 150 --cold-start -o grasp/"))
def simulate_grasp_cmd(
    calibration: CalibrationOpt = None,
    target_force: TargetForceOpt = None,
    target_pdc: TargetPdcOpt = None,
    estimator: EstimatorOpt = SimulateGraspOptions.estimator,
    grasp_object: ObjectOpt = SimulateGraspOptions.object,
    cold_start: ColdOpt = SimulateGraspOptions.cold_start,
    seed: SeedOpt = SimulateGraspOptions.seed,
    duration: DurationOpt = SimulateGraspOptions.duration_s,
    release_at: ReleaseOpt = None,
    fingers: FingersOpt = DEFAULT_FINGERS,
    output: OutputOpt = Path("reports/simulate-grasp"),
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
) -> None:
    """Close ffj3 and thj5 on an object, hold the target with the calibration's force estimate,
    and judge it: held force within 10 % of the target, object moved under 2 mm."""
    from biotac_calib import api as jobs
    from biotac_calib.calibration import load_calibration
    from biotac_calib.grasp.closed_loop import simulate_grasp_job
    from biotac_calib.outputs.grasp_outputs import write_simulated_grasp_outputs

    default_force = SimulateGraspOptions.target_force_n if target_pdc is None else None
    opts = options(SimulateGraspOptions, target_force_n=target_force if target_force is not None
                   else default_force, target_pdc=target_pdc, estimator=estimator,
                   object=grasp_object, cold_start=cold_start, seed=seed, duration_s=duration,
                   release_at_s=release_at, fingers=tuple(fingers.split(",")))
    jobs.check_targets(("-o", output, None), runs={"-o": "simulate-grasp"}, force=force)
    if calibration is None:
        from biotac_calib.outputs.sample_calibration import sample_calibration

        calibration = sample_calibration(progress=info)
        info(f"no --calibration: using the built-in sample calibration {calibration}")
    run = simulate_grasp_job(load_calibration(calibration), opts)
    print_notes(run.notes)
    with jobs.StagedOutputs() as staged:
        files = staged.commit_all(write_simulated_grasp_outputs(
            run, staged.folder(output, option="-o")))
    for reason in run.reasons:
        info(f"calibration not ok: {reason}")
    if json_out:
        print(json.dumps(run.json_summary(), indent=2, sort_keys=True))
        info(f"wrote: {', '.join(map(str, files))}")
    else:
        print("\n".join([*run.summary_lines(), f"wrote: {', '.join(map(str, files))}"]))
    if not run.calibration_ok:
        raise typer.Exit(1)
