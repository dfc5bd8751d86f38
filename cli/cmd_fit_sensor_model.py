"""``biotac-calib fit-sensor-model``: a model of the probed sensor for the simulated grasp."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import ReadingOptions, SensorModelOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MaxOffsetOpt,
    ProbedSensorOpt,
    RecordingArg,
    RigOpt,
    app,
    examples,
)
from biotac_calib_cli._flags import options, reading_options
from biotac_calib_cli._run import Out, Probe, probe_job, run_command

CalibrationOpt = Annotated[Path | None, typer.Option(
    "--calibration", help="Calibration file: the sensor's temperature alpha for the replay.",
    metavar="FILE", rich_help_panel=INPUT)]
OutputModelOpt = Annotated[Path, typer.Option(
    "--output", "-o", help="Sensor model file to write (YAML; simulate-grasp --sensor-model "
                           "reads it).", metavar="FILE", rich_help_panel=OUTPUT)]
KernelOpt = Annotated[float, typer.Option(
    "--kernel-mm", help="Width of the model's point kernels on the skin (mm).", metavar="MM",
    rich_help_panel=METHOD)]
FoldsOpt = Annotated[int, typer.Option("--folds", help="Press folds of the held-out fidelity.",
                                       metavar="INT", rich_help_panel=METHOD)]


@app.command("fit-sensor-model", short_help="Fit a model of the probed sensor's response "
             "(electrodes and pdc to contact point and force, lags, spread, noise) for "
             "simulate-grasp.", epilog=examples(
                 "biotac-calib fit-sensor-model probe.bag --rig probe.rig.yaml -o "
                 "sensor_model.yaml",
                 "biotac-calib simulate-grasp --calibration calibration.yaml --sensor-model "
                 "sensor_model.yaml"))
@reading_options()
def fit_sensor_model_cmd(
    reading: ReadingOptions,
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    calibration: CalibrationOpt = None,
    sensor: ProbedSensorOpt = None,
    max_offset_mm: MaxOffsetOpt = SensorModelOptions.max_offset_mm,
    kernel_mm: KernelOpt = SensorModelOptions.kernel_mm,
    folds: FoldsOpt = SensorModelOptions.folds,
    output: OutputModelOpt = Path("sensor_model.yaml"),
    json_out: JsonOpt = False,
) -> None:
    """Fit the probed sensor's response to the rig's contact and force, score it on held-out
    presses (next to the sensor's noise and a constant response) and write the model file."""
    from biotac_calib.jobs.fit_sensor_model_job import fit_sensor_model_job
    from biotac_calib.outputs.sensor_model_outputs import (
        check_model_target,
        write_sensor_model_outputs,
    )

    check_model_target(output, option="-o")
    opts = options(SensorModelOptions, sensor=sensor or SensorModelOptions.sensor,
                   max_offset_mm=max_offset_mm, kernel_mm=kernel_mm, folds=folds)
    run_command(
        probe_job(Probe(recordings, reading, rig, sensor, calibration), opts,
                  lambda rec, p, o: fit_sensor_model_job(rec, p.rig, o, alpha=p.alpha)),
        lambda d, out: write_sensor_model_outputs(d.run, out["-o"]),
        [Out("-o", output, "sensor_model.yaml")], inputs=[recordings, rig, calibration],
        json_out=json_out)
