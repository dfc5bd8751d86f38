"""``biotac-calib sweep-exponent``: the contact-point exponent sweep of thesis 3.4.3."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import CameraTagOptions, ReadingOptions, SweepOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MaxOffsetOpt,
    OutputFolderOpt,
    ProbeCalibrationOpt,
    ProbedSensorOpt,
    RecordingArg,
    RunForceOpt,
    app,
    examples,
)
from biotac_calib_cli._flags import flag_group, options, options_file, reading_options
from biotac_calib_cli._run import Out, Probe, probe_job, run_command

RigOpt = Annotated[Path | None, typer.Option(
        "--rig", help="Rig file (tag ids, fixed transforms; default <stem>.rig.yaml beside the "
                      "recording).", metavar="FILE", rich_help_panel=INPUT)]

CalibrationOutOpt = Annotated[Path | None, typer.Option(
        "--calibration-out", help="Where to write the calibration (default OUTDIR/"
                                  "calibration.yaml).", metavar="FILE",
        rich_help_panel=OUTPUT)]

NMinOpt = Annotated[float, typer.Option("--n-min", help="Smallest exponent.", metavar="FLOAT",
                                         rich_help_panel=METHOD)]

NMaxOpt = Annotated[float, typer.Option("--n-max", help="Largest exponent.", metavar="FLOAT",
                                         rich_help_panel=METHOD)]

NStepOpt = Annotated[float, typer.Option("--n-step", help="Exponent step.", metavar="FLOAT",
                                          rich_help_panel=METHOD)]

MinForceOpt = Annotated[float, typer.Option(
        "--min-force", help="Least force of a scored sample and press threshold (N).",
        metavar="FLOAT", rich_help_panel=METHOD)]

FoldsOpt = Annotated[int, typer.Option("--folds", help="Press folds of the held-out score.",
                                       metavar="INT", rich_help_panel=METHOD)]

SeedOpt = Annotated[int, typer.Option("--seed", help="Seed of the press folds.", metavar="INT",
                                      rich_help_panel=METHOD)]

NoPlotsOpt = Annotated[bool, typer.Option("--no-plots", help="Skip the figures.", metavar="",
                                           rich_help_panel=OUTPUT)]

CAMERA_FLAGS = {
    "camera_info": (Annotated[str | None, typer.Option(
        "--camera-info", help="CameraInfo topic: detect the tags in the camera images (for "
                              "recordings without tag detections).", metavar="TOPIC",
        rich_help_panel=INPUT)], None),
    "image_topic": (Annotated[str | None, typer.Option(
        "--image-topic", help="Image topic (default: beside --camera-info).", metavar="TOPIC",
        rich_help_panel=INPUT)], None),
    "tag_size": (Annotated[float | None, typer.Option(
        "--tag-size", help="Tag side (black square) in metres, with --camera-info.",
        metavar="FLOAT", rich_help_panel=INPUT)], None),
    "tag_family": (Annotated[str, typer.Option(
        "--tag-family", help="AprilTag family of the images: 16h5 or 36h11.", metavar="FAMILY",
        rich_help_panel=INPUT)], CameraTagOptions.family),
}
"""The camera flags: detect the tags in the images (``camera: CameraTagOptions | None``)."""


def _camera(camera_info: str | None, image_topic: str | None, tag_size: float | None,
            tag_family: str) -> CameraTagOptions | None:
    return None if camera_info is None else CameraTagOptions(
        camera_info_topic=camera_info, image_topic=image_topic, tag_size_m=tag_size,
        family=tag_family)


@app.command("sweep-exponent", short_help="Score the contact estimates (eq. 3.8, 3.11) over "
             "exponents n against the rig's truth.", epilog=examples(
                 "biotac-calib sweep-exponent probe.bag --rig probe.rig.yaml --calibration "
                 "calibration.yaml -o sweep/",
                 "biotac-calib sweep-exponent probe.bag --camera-info /camera/camera_info "
                 "--tag-size 0.015"))
@options_file("sweep")
@reading_options()
@flag_group("camera", CAMERA_FLAGS, _camera)
def sweep_exponent_cmd(
    reading: ReadingOptions,
    camera: CameraTagOptions | None,
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    calibration: ProbeCalibrationOpt = None,
    calibration_out: CalibrationOutOpt = None,
    sensor: ProbedSensorOpt = None,
    n_min: NMinOpt = SweepOptions.n_min,
    n_max: NMaxOpt = SweepOptions.n_max,
    n_step: NStepOpt = SweepOptions.n_step,
    min_force_n: MinForceOpt = SweepOptions.min_force_n,
    max_offset_mm: MaxOffsetOpt = SweepOptions.max_offset_mm,
    folds: FoldsOpt = SweepOptions.folds,
    seed: SeedOpt = SweepOptions.seed,
    output: OutputFolderOpt = Path("reports/sweep-exponent"),
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
    no_plots: NoPlotsOpt = False,
) -> None:
    """Score the contact estimates (eq. 3.8, 3.11) over exponents n against the rig's truth;
    write OUTDIR/sweep.csv, presses.csv, results.npz, figs. 3.18-3.20 and the calibration."""
    from biotac_calib import api as jobs

    opts = options(SweepOptions, sensor=sensor or SweepOptions.sensor, n_min=n_min, n_max=n_max,
                   n_step=n_step, min_force_n=min_force_n, max_offset_mm=max_offset_mm,
                   folds=folds, seed=seed)
    cal_path = calibration_out or output / "calibration.yaml"
    run_command(
        probe_job(Probe(recordings, reading, rig, sensor, calibration, camera), opts,
                  lambda rec, p, o: jobs.sweep_job(rec, p.rig, o, alpha=p.alpha, tags=p.tags)),
        lambda d, out: jobs.write_sweep_outputs(
            d.run, out["-o"], calibration=out["--calibration-out"], base=d.base,
            provenance=d.provenance, plots=None if no_plots else out["-o"]),
        [Out("-o", output, run="sweep"), Out("--calibration-out", cal_path, "calibration.yaml",
                                             update=True)],
        inputs=[recordings, rig], force=force, calibration=("--calibration-out", "-o"),
        staged_in=("--calibration-out", "-o"), json_out=json_out, wrote_on_stderr=False,
        lines=lambda d: [*d.run.summary_lines(), d.run.calibration_line(cal_path)])
