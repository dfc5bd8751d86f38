"""``biotac-calib sweep-exponent``: the contact-point exponent sweep of thesis 3.4.3."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import CameraTagOptions, SweepOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MaxOffsetOpt,
    MsgDirOpt,
    ProbeCalibrationOpt,
    ProbedSensorOpt,
    RecordingArg,
    RunForceOpt,
    TactileTopicOpt,
    TagTopicOpt,
    TimeSourceOpt,
    WrenchTopicOpt,
    app,
    command_line,
    examples,
    options,
    print_notes,
    read_probe,
)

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

OutputOpt = Annotated[Path, typer.Option("-o", "--output", help="Output folder.", metavar="DIR",
                                         rich_help_panel=OUTPUT)]

NoPlotsOpt = Annotated[bool, typer.Option("--no-plots", help="Skip the figures.", metavar="",
                                           rich_help_panel=OUTPUT)]

CameraInfoOpt = Annotated[str | None, typer.Option(
        "--camera-info", help="CameraInfo topic: detect the tags in the camera images (for "
                              "recordings without tag detections).", metavar="TOPIC",
        rich_help_panel=INPUT)]

ImageTopicOpt = Annotated[str | None, typer.Option(
        "--image-topic", help="Image topic (default: beside --camera-info).", metavar="TOPIC",
        rich_help_panel=INPUT)]

TagSizeOpt = Annotated[float | None, typer.Option(
        "--tag-size", help="Tag side (black square) in metres, with --camera-info.",
        metavar="FLOAT", rich_help_panel=INPUT)]

TagFamilyOpt = Annotated[str, typer.Option(
        "--tag-family", help="AprilTag family of the images: 16h5 or 36h11.", metavar="FAMILY",
        rich_help_panel=INPUT)]


@app.command("sweep-exponent", short_help="Score the contact estimates (eq. 3.8, 3.11) over "
             "exponents n against the rig's truth.", epilog=examples(
                 "biotac-calib sweep-exponent probe.bag --rig probe.rig.yaml --calibration "
                 "calibration.yaml -o sweep/",
                 "biotac-calib sweep-exponent probe.bag --camera-info /camera/camera_info "
                 "--tag-size 0.015"))
def sweep_exponent_cmd(
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    calibration: ProbeCalibrationOpt = None,
    calibration_out: CalibrationOutOpt = None,
    sensor: ProbedSensorOpt = None,
    n_min: NMinOpt = SweepOptions.n_min,
    n_max: NMaxOpt = SweepOptions.n_max,
    n_step: NStepOpt = SweepOptions.n_step,
    min_force: MinForceOpt = SweepOptions.min_force_n,
    max_offset: MaxOffsetOpt = SweepOptions.max_offset_mm,
    folds: FoldsOpt = SweepOptions.folds,
    seed: SeedOpt = SweepOptions.seed,
    output: OutputOpt = Path("reports/sweep-exponent"),
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
    no_plots: NoPlotsOpt = False,
    camera_info: CameraInfoOpt = None,
    image_topic: ImageTopicOpt = None,
    tag_size: TagSizeOpt = None,
    tag_family: TagFamilyOpt = CameraTagOptions.family,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
    wrench_topic: WrenchTopicOpt = None,
    tag_topic: TagTopicOpt = None,
) -> None:
    """Score the contact estimates (eq. 3.8, 3.11) over exponents n against the rig's truth;
    write OUTDIR/sweep.csv, presses.csv, results.npz, figs. 3.18-3.20 and the calibration."""
    from biotac_calib import api as jobs
    from biotac_calib.ingest.quality import quality_notes

    opts = options(jobs.SweepOptions, sensor=sensor or SweepOptions.sensor, n_min=n_min,
                   n_max=n_max, n_step=n_step, min_force_n=min_force, max_offset_mm=max_offset,
                   folds=folds, seed=seed)
    camera = None if camera_info is None else options(
        jobs.CameraTagOptions, camera_info_topic=camera_info, image_topic=image_topic,
        tag_size_m=tag_size, family=tag_family)
    cal_path = calibration_out or output / "calibration.yaml"
    jobs.check_targets(("-o", output, None), ("--calibration-out", cal_path, "calibration.yaml"),
                       inputs=[recordings, rig], runs={"-o": "sweep"}, force=force)
    jobs.check_calibration_target(cal_path, folder=output, names=("--calibration-out", "-o"))
    rec, inputs = read_probe(recordings, rig=rig, sensor=sensor, calibration=calibration,
                             camera=camera, msg_dir=msg_dir, time_source=time_source,
                             tactile_topic=tactile_topic, wrench_topic=wrench_topic,
                             tag_topic=tag_topic)
    sensor, opts = inputs.sensor, inputs.for_sensor(opts)
    run = jobs.sweep_job(rec, inputs.rig, opts, alpha=inputs.alpha, tags=inputs.tags)
    said = print_notes(inputs.notes + run.notes() + quality_notes(rec, [sensor]))
    with jobs.StagedOutputs() as staged:
        cal_file = staged.file(cal_path, option="--calibration-out", example="calibration.yaml",
                               copy_existing=True)
        folder = staged.folder(output, option="-o")
        written = jobs.write_sweep_outputs(run, folder, calibration=cal_file, base=inputs.base,
                                           provenance=inputs.provenance(command_line(), opts),
                                           plots=None if no_plots else folder)
        files = staged.commit_all(written.files)
    doc = {**run.json_summary(outputs=files), "notes": said}
    print(json.dumps(doc, indent=2, sort_keys=True) if json_out else "\n".join([
        *run.summary_lines(), run.calibration_line(cal_path), f"wrote: {', '.join(map(str, files))}"]))
