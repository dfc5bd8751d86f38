"""``biotac-calib sweep-exponent``: the contact-point exponent sweep of thesis 3.4.3."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from biotac_calib.files import StagedOutputs, check_file_target, check_folder_target
from biotac_calib_cli._app import (
    MsgDirOpt,
    RecordingArg,
    TactileTopicOpt,
    TagTopicOpt,
    TimeSourceOpt,
    WrenchTopicOpt,
    app,
    check_positive,
    info,
    read,
)

DEFAULT_OUTDIR = Path("reports") / "sweep-exponent"


def _rig_path(rig: Path | None, recording: Path) -> Path:
    from biotac_calib.errors import UsageError
    from biotac_calib.sim.scenarios import sidecar_paths

    if rig is not None:
        return rig
    beside = sidecar_paths(recording)[0]
    if beside.exists():
        info(f"using the rig file beside the recording: {beside}")
        return beside
    raise UsageError(f"no rig file: pass --rig RIG.yaml (none at {beside})")


@app.command("sweep-exponent")
def sweep_exponent_cmd(
    recordings: RecordingArg = None,
    rig: Annotated[Path | None, typer.Option(
        "--rig", help="Rig file (tag ids, fixed transforms; default <stem>.rig.yaml beside the "
                      "recording).")] = None,
    calibration: Annotated[Path | None, typer.Option(
        "--calibration", help="Calibration file: temperature alpha of the sensor; its other "
                              "sections are kept in the output.")] = None,
    calibration_out: Annotated[Path | None, typer.Option(
        "--calibration-out", help="Where to write the calibration (default OUTDIR/"
                                  "calibration.yaml).")] = None,
    sensor: Annotated[str, typer.Option("--sensor", help="The probed BioTac.")] = "ff",
    n_min: Annotated[float, typer.Option("--n-min", help="Smallest exponent.")] = 0.1,
    n_max: Annotated[float, typer.Option("--n-max", help="Largest exponent.")] = 5.0,
    n_step: Annotated[float, typer.Option("--n-step", help="Exponent step.")] = 0.1,
    min_force: Annotated[float, typer.Option(
        "--min-force", help="Least force of a scored sample and press threshold (N).")] = 0.3,
    max_offset: Annotated[float, typer.Option(
        "--max-offset", help="Drop samples whose tip is farther off the skin (mm).")] = 5.0,
    folds: Annotated[int, typer.Option("--folds", help="Press folds of the held-out score.")] = 5,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the press folds.")] = 0,
    output: Annotated[Path, typer.Option("-o", "--output", help="Output folder.")] = DEFAULT_OUTDIR,
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Skip the figures.")] = False,
    camera_info: Annotated[str | None, typer.Option(
        "--camera-info", help="CameraInfo topic: detect the tags in the camera images (for "
                              "recordings without tag detections).")] = None,
    image_topic: Annotated[str | None, typer.Option(
        "--image-topic", help="Image topic (default: beside --camera-info).")] = None,
    tag_size: Annotated[float | None, typer.Option(
        "--tag-size", help="Tag side (black square) in metres, with --camera-info.")] = None,
    tag_family: Annotated[str, typer.Option(
        "--tag-family", help="AprilTag family of the images: 16h5 or 36h11.")] = "16h5",
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
    wrench_topic: WrenchTopicOpt = None,
    tag_topic: TagTopicOpt = None,
) -> None:
    """Score the contact estimates (eq. 3.8, 3.11) over exponents n against the rig's truth.

    Writes OUTDIR/sweep.csv, OUTDIR/presses.csv (the presses found), the best method and
    exponent into the calibration (sensors.<id>.contact: method, exponent, radius_mm, and
    methods.<name>: exponent, mean_error_mm for each method) and figs. 3.18-3.20. Nothing is
    written unless every output succeeds.
    """
    import numpy as np

    from biotac_calib.errors import UsageError
    from biotac_calib.fit.exponent import exponent_grid
    from biotac_calib.groundtruth import load_rig

    paths = list(recordings or [])
    if not paths:
        from biotac_calib.sim.builtin import sample_recording

        paths = [sample_recording("probe")]
        info(f"no recording given: using the built-in probe sample {paths[0]}")
    check_positive(n_min=n_min, n_max=n_max, n_step=n_step, min_force=min_force,
                   max_offset=max_offset)
    try:
        grid = exponent_grid(n_min, n_max, n_step)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if folds < 2:
        raise UsageError("--folds must be at least 2")
    if camera_info is not None:
        if tag_size is None:
            raise UsageError("--camera-info needs the tag side in metres: --tag-size 0.015")
        check_positive(tag_size=tag_size)
    # Every target is checked before the slow part: an existing calibration file must load,
    # the folders must be creatable.
    cal_path = calibration_out or output / "calibration.yaml"
    check_folder_target(output, option="-o")
    check_file_target(cal_path, option="--calibration-out", example="calibration.yaml")
    if cal_path.exists():
        from biotac_calib.calibration import load_calibration

        load_calibration(cal_path)
    rig_obj = load_rig(_rig_path(rig, paths[0]))  # a bad rig fails before the recording is read

    cal_obj: Any = None
    if calibration is not None:
        from biotac_calib.calibration import load_calibration

        cal_obj = load_calibration(calibration)

    rec = read(paths, msg_dir=msg_dir, time_source=time_source, tactile_topic=tactile_topic,
               wrench_topic=wrench_topic, tag_topic=tag_topic)
    stream = rec.sensor(sensor)  # an unknown id is a usage error naming the ids that exist
    alpha = None
    if cal_obj is not None:
        from biotac_calib.calibration import alphas_for_sensors
        from biotac_calib.errors import CalibrationFileError

        alpha = alphas_for_sensors(cal_obj, [sensor], source=str(calibration))[sensor]
        if alpha is not None and alpha.shape[0] != stream.n_electrodes:
            raise CalibrationFileError(
                f"{calibration}: sensor {sensor} has {alpha.shape[0]} alphas but the recording "
                f"has {stream.n_electrodes} electrodes; fit this sensor again"
            )
    tags = None
    if camera_info is not None:
        from biotac_calib.groundtruth import tag_poses_from_camera

        assert tag_size is not None
        tags = tag_poses_from_camera(paths, camera_info_topic=camera_info,
                                     image_topic=image_topic, tag_size_m=tag_size,
                                     family=tag_family, time_source=time_source,
                                     msg_dirs=tuple(msg_dir or ()))
        info("tags detected in the camera images: " + (", ".join(
            f"id {k} ({len(v)} poses)" for k, v in tags.items()) or "none"))

    from biotac_calib.fit.exponent import sweep_recording

    run = sweep_recording(rec, rig_obj, sensor_id=sensor, alpha=alpha, tags=tags, exponents=grid,
                          min_force_n=min_force, max_offset_mm=max_offset, folds=folds, seed=seed)
    res = run.result
    c = run.truth.counts
    if alpha is None:
        info(f"no temperature alpha for {sensor}: the pipeline skipped the temperature stage "
             "(run fit-temperature and pass --calibration)")
    info(f"ground truth: {c['samples']} tactile samples, {len(run.truth.presses)} presses, "
         f"{c['valid']} valid; dropped: {c['outside_overlap']} outside the common time span, "
         f"{c['tag_gap']} in tag gaps, {c['wrench_gap']} in wrench gaps, {c['off_surface']} "
         f"with the tip > {max_offset:g} mm off the skin, {c['below_force']} below "
         f"{min_force:g} N in presses")
    if res.dropped_undefined:
        info(f"{res.dropped_undefined} samples have no estimate (no negative electrode) and are "
             "not scored")

    # ---- outputs: staged beside the targets, moved into place only when all are written
    outputs: dict[str, str] = {}
    with StagedOutputs() as staged:
        folder = staged.folder(output, option="-o")
        (folder / "sweep.csv").write_text(res.csv_text(), encoding="utf-8")
        outputs["sweep_csv"] = str(output / "sweep.csv")
        (folder / "presses.csv").write_text(run.truth.presses_csv(), encoding="utf-8")
        outputs["presses_csv"] = str(output / "presses.csv")
        _write_calibration(staged.file(cal_path, option="--calibration-out",
                                       example="calibration.yaml", copy_existing=True),
                           cal_obj, sensor, res, paths, stream.t_ns)
        outputs["calibration"] = str(cal_path)
        if not no_plots:
            from biotac_calib.plots.contact import plot_sweep

            outputs.update({k: str(staged.final(v)) for k, v in plot_sweep(run, folder).items()})
        staged.commit()

    summary = res.summary()
    if json_out:
        summary["dropped"] = {k: c[k] for k in ("outside_overlap", "tag_gap", "wrench_gap",
                                                 "off_surface", "below_force")}
        summary["dropped"]["undefined"] = res.dropped_undefined  # type: ignore[index]
        summary["sensor"] = sensor
        summary["outputs"] = outputs
        print(json.dumps(summary, indent=2, sort_keys=True))
        return
    print(f"sensor {sensor}: {res.samples} samples scored in {res.presses} presses "
          f"(exponents {grid[0]:g} .. {grid[-1]:g}, {grid.size} values)")
    for name, m in res.methods.items():
        held = (f"; held-out {m.heldout_mean_mm:.2f} mm ({res.folds} press folds)"
                if np.isfinite(m.heldout_mean_mm) else "")
        print(f"  {name:<9} best n = {m.best_n:g}: mean {m.best_mean_mm:.2f} mm, median "
              f"{m.best_median_mm:.2f} mm, p95 {m.best_p95_mm:.2f} mm{held}")
    print(f"calibration: {cal_path} (contact: {res.winner}, n = "
          f"{res.methods[res.winner].best_n:g})")
    print(f"wrote: {', '.join(outputs.values())}")
    sys.stdout.flush()


def _write_calibration(path: Path, cal: Any, sensor: str, res: Any, paths: list[Path],
                       t_ns: Any) -> None:
    """Best method and exponent into ``sensors.<id>.contact``.

    Starts from the ``--calibration`` file's sections (if given) and merges into the file at
    ``path`` (``save_calibration`` keeps the sections it already has).
    """
    from biotac_calib.calibration import Calibration, make_provenance, save_calibration
    from biotac_calib.fit.exponent import contact_section

    cal = (cal if cal is not None else Calibration()).with_section(sensor, "contact",
                                                                    contact_section(res))
    prov = make_provenance(command_line=["biotac-calib", *sys.argv[1:]], inputs=paths,
                           time_window_ns=(int(t_ns[0]), int(t_ns[-1])))
    save_calibration(cal, path, provenance=prov)
