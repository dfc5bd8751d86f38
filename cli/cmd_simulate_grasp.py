"""``biotac-calib simulate-grasp``: verify a calibration in the thesis' two-finger grasp."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import SimulateGraspOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    JsonOpt,
    OutputFolderOpt,
    RunForceOpt,
    app,
    examples,
    info,
    print_notes,
)
from biotac_calib_cli._flags import options, options_file
from biotac_calib_cli._run import Done, Out, run_command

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
SensorModelOpt = Annotated[Path | None, typer.Option(
    "--sensor-model", help="The fingertips respond as this probed sensor did "
                           "(fit-sensor-model); default: the built-in simulated hand.",
    metavar="FILE", rich_help_panel=INPUT)]
ReleaseOpt = Annotated[float | None, typer.Option(
    "--release-at", help="Open the gripper at this time and check that both sensors are idle "
                         "again within 3 s (s).", metavar="S", rich_help_panel=METHOD)]


DEFAULT_FINGERS = ",".join(SimulateGraspOptions.fingers)
FingersOpt = Annotated[str, typer.Option(
    "--fingers", help="The calibration's sensors the simulated first finger and thumb use, "
                      "comma separated.", metavar="ID,ID", rich_help_panel=METHOD)]
FLAG_OF = {"target_force_n": ("target_force_n", "target_pdc"),
           "target_pdc": ("target_pdc", "target_force_n"), "object": "grasp_object"}
"""The parameters each option comes from, where it is not the one of the option's name: either
target given replaces both saved ones (they exclude each other)."""


def _simulate(calibration: Path | None, opts: SimulateGraspOptions,
              sensor_model: Path | None) -> Done:
    """The calibration (the sample one by default), the sensor model and the simulated grasp."""
    from biotac_calib.calibration import load_calibration
    from biotac_calib.grasp.closed_loop import simulate_grasp_job
    from biotac_calib.outputs.grasp_calibration import grasp_calibration
    from biotac_calib.sim.sensor_model import load_sensor_model

    model = None if sensor_model is None else load_sensor_model(sensor_model)
    path, notes = grasp_calibration(calibration, progress=info)
    print_notes(notes)
    run = simulate_grasp_job(load_calibration(path), opts, sensor_model=model)
    return Done(run, run.notes)


@app.command("simulate-grasp", short_help="Verify a calibration in closed loop: the thesis' "
             "two-finger grasp (algorithm 1) on the simulated BioTacs.", epilog=examples(
                 "biotac-calib simulate-grasp -o grasp/",
                 "biotac-calib simulate-grasp --calibration calibration.yaml --target-force 1.5 "
                 "--object fragile --json",
                 "biotac-calib simulate-grasp --calibration calibration.yaml --sensor-model "
                 "sensor_model.yaml -o grasp/",
                 "biotac-calib simulate-grasp --target-pdc 150 --cold-start -o grasp/"))
@options_file("simulate-grasp")
def simulate_grasp_cmd(
    calibration: CalibrationOpt = None,
    sensor_model: SensorModelOpt = None,
    target_force_n: TargetForceOpt = None,
    target_pdc: TargetPdcOpt = None,
    estimator: EstimatorOpt = SimulateGraspOptions.estimator,
    grasp_object: ObjectOpt = SimulateGraspOptions.object,
    cold_start: ColdOpt = SimulateGraspOptions.cold_start,
    seed: SeedOpt = SimulateGraspOptions.seed,
    duration_s: DurationOpt = SimulateGraspOptions.duration_s,
    release_at_s: ReleaseOpt = None,
    fingers: FingersOpt = DEFAULT_FINGERS,
    output: OutputFolderOpt = Path("reports/simulate-grasp"),
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
) -> None:
    """Close ffj3 and thj5 on an object, hold the target with the calibration's force estimate,
    and judge it: held force within 10 % of the target, object moved under 2 mm."""
    from biotac_calib.options.grasp_targets import grasp_targets
    from biotac_calib.outputs import Written
    from biotac_calib.outputs.grasp_outputs import write_simulated_grasp_outputs

    opts = options(SimulateGraspOptions, given_by=FLAG_OF, estimator=estimator,
                   **grasp_targets(target_force_n, target_pdc), object=grasp_object,
                   cold_start=cold_start, seed=seed, duration_s=duration_s,
                   release_at_s=release_at_s, fingers=tuple(fingers.split(",")))
    done = run_command(
        lambda: _simulate(calibration, opts, sensor_model),
        lambda d, out: Written(write_simulated_grasp_outputs(d.run, out["-o"]), [
            f"calibration not ok: {reason}" for reason in d.run.reasons]),
        [Out("-o", output, run="simulate-grasp")], inputs=[calibration, sensor_model],
        force=force, json_out=json_out,
        doc=lambda d, f, s: d.run.json_summary())
    if not done.run.calibration_ok:
        raise typer.Exit(1)
