"""``biotac-calib sweep-exponent``: the contact-point exponent sweep of thesis 3.4.3."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MsgDirOpt,
    RecordingArg,
    TactileTopicOpt,
    TagTopicOpt,
    TimeSourceOpt,
    WrenchTopicOpt,
    app,
    command_line,
    examples,
    options,
    print_notes,
    read,
    recording_paths,
)


@app.command("sweep-exponent", short_help="Score the contact estimates (eq. 3.8, 3.11) over "
             "exponents n against the rig's truth.", epilog=examples(
                 "biotac-calib sweep-exponent probe.bag --rig probe.rig.yaml --calibration "
                 "calibration.yaml -o sweep/",
                 "biotac-calib sweep-exponent probe.bag --camera-info /camera/camera_info "
                 "--tag-size 0.015"))
def sweep_exponent_cmd(
    recordings: RecordingArg = None,
    rig: Annotated[Path | None, typer.Option(
        "--rig", help="Rig file (tag ids, fixed transforms; default <stem>.rig.yaml beside the "
                      "recording).", metavar="FILE", rich_help_panel=INPUT)] = None,
    calibration: Annotated[Path | None, typer.Option(
        "--calibration", help="Calibration file: temperature alpha of the sensor; its other "
                              "sections are kept in the output.", metavar="FILE",
        rich_help_panel=INPUT)] = None,
    calibration_out: Annotated[Path | None, typer.Option(
        "--calibration-out", help="Where to write the calibration (default OUTDIR/"
                                  "calibration.yaml).", metavar="FILE",
        rich_help_panel=OUTPUT)] = None,
    sensor: Annotated[str, typer.Option("--sensor", help="The probed BioTac.", metavar="ID",
                                        rich_help_panel=METHOD)] = "ff",
    n_min: Annotated[float, typer.Option("--n-min", help="Smallest exponent.", metavar="FLOAT",
                                         rich_help_panel=METHOD)] = 0.1,
    n_max: Annotated[float, typer.Option("--n-max", help="Largest exponent.", metavar="FLOAT",
                                         rich_help_panel=METHOD)] = 5.0,
    n_step: Annotated[float, typer.Option("--n-step", help="Exponent step.", metavar="FLOAT",
                                          rich_help_panel=METHOD)] = 0.1,
    min_force: Annotated[float, typer.Option(
        "--min-force", help="Least force of a scored sample and press threshold (N).",
        metavar="FLOAT", rich_help_panel=METHOD)] = 0.3,
    max_offset: Annotated[float, typer.Option(
        "--max-offset", help="Drop samples whose tip is farther off the skin (mm).",
        metavar="FLOAT", rich_help_panel=METHOD)] = 5.0,
    folds: Annotated[int, typer.Option("--folds", help="Press folds of the held-out score.",
                                       metavar="INT", rich_help_panel=METHOD)] = 5,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the press folds.", metavar="INT",
                                      rich_help_panel=METHOD)] = 0,
    output: Annotated[Path, typer.Option("-o", "--output", help="Output folder.", metavar="DIR",
                                         rich_help_panel=OUTPUT)] = Path("reports/sweep-exponent"),
    json_out: JsonOpt = False,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Skip the figures.", metavar="",
                                           rich_help_panel=OUTPUT)] = False,
    camera_info: Annotated[str | None, typer.Option(
        "--camera-info", help="CameraInfo topic: detect the tags in the camera images (for "
                              "recordings without tag detections).", metavar="TOPIC",
        rich_help_panel=INPUT)] = None,
    image_topic: Annotated[str | None, typer.Option(
        "--image-topic", help="Image topic (default: beside --camera-info).", metavar="TOPIC",
        rich_help_panel=INPUT)] = None,
    tag_size: Annotated[float | None, typer.Option(
        "--tag-size", help="Tag side (black square) in metres, with --camera-info.",
        metavar="FLOAT", rich_help_panel=INPUT)] = None,
    tag_family: Annotated[str, typer.Option(
        "--tag-family", help="AprilTag family of the images: 16h5 or 36h11.", metavar="FAMILY",
        rich_help_panel=INPUT)] = "16h5",
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
    wrench_topic: WrenchTopicOpt = None,
    tag_topic: TagTopicOpt = None,
) -> None:
    """Score the contact estimates (eq. 3.8, 3.11) over exponents n against the rig's truth.

    Writes OUTDIR/sweep.csv, OUTDIR/presses.csv, OUTDIR/results.npz + options.yaml, the best
    method and exponent into the calibration (sensors.<id>.contact) and figs. 3.18-3.20.
    Nothing is written unless every output succeeds.
    """
    from biotac_calib.calibration import load_calibration, make_provenance
    from biotac_calib.files import StagedOutputs, check_targets
    from biotac_calib.fit.sweep import SweepOptions, sweep_job
    from biotac_calib.groundtruth import load_rig
    from biotac_calib.ingest.tags import CameraTagOptions
    from biotac_calib.inputs import probe_inputs, resolve_rig
    from biotac_calib.outputs import write_sweep_outputs
    from biotac_calib.runs import options_dict

    opts = options(SweepOptions, sensor=sensor, n_min=n_min, n_max=n_max, n_step=n_step,
                   min_force_n=min_force, max_offset_mm=max_offset, folds=folds, seed=seed)
    camera = None if camera_info is None else options(
        CameraTagOptions, camera_info_topic=camera_info, image_topic=image_topic,
        tag_size_m=tag_size, family=tag_family)
    cal_path = calibration_out or output / "calibration.yaml"
    check_targets(("-o", output, None), ("--calibration-out", cal_path, "calibration.yaml"))
    if cal_path.exists():
        load_calibration(cal_path)  # an existing output must be a calibration, before the slow part
    paths = recording_paths(recordings, default="probe")
    rig_path, notes = resolve_rig(rig, paths[0])
    rig_obj = load_rig(rig_path)  # a bad rig fails before the recording is read
    rec = read(paths, msg_dir=msg_dir, time_source=time_source, tactile_topic=tactile_topic,
               wrench_topic=wrench_topic, tag_topic=tag_topic)
    inputs = probe_inputs(rec, sensor=sensor, rig=rig_obj, rig_path=rig_path,
                          calibration=calibration, camera=camera, time_source=time_source,
                          msg_dirs=tuple(msg_dir or ()))
    print_notes(notes)
    run = sweep_job(rec, inputs.rig, opts, alpha=inputs.alpha, tags=inputs.tags)
    print_notes(inputs.notes + run.notes())
    prov = make_provenance(command_line=command_line(), inputs=inputs.files,
                           time_window_ns=inputs.time_window_ns, options=options_dict(opts))
    with StagedOutputs() as staged:
        folder = staged.folder(output, option="-o")
        written = write_sweep_outputs(
            run, folder, base=inputs.base, provenance=prov, plots=None if no_plots else folder,
            calibration=staged.file(cal_path, option="--calibration-out",
                                    example="calibration.yaml", copy_existing=True))
        files = staged.finals(written.files)
        staged.commit()
    if json_out:
        print(json.dumps(run.json_summary(outputs=files), indent=2, sort_keys=True))
        return
    print("\n".join(run.summary_lines()))
    print(f"calibration: {cal_path} (contact: {run.result.winner}, n = "
          f"{run.result.methods[run.result.winner].best_n:g})")
    print(f"wrote: {', '.join(map(str, files))}")
