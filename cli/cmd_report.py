"""``biotac-calib report``: the main job, from recordings to a calibration and its report."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib_cli._app import (
    MsgDirOpt,
    Steps,
    TactileTopicOpt,
    TagTopicOpt,
    TimeSourceOpt,
    WrenchTopicOpt,
    app,
    check_positive,
    info,
    read,
)

DEFAULT_OUTDIR = Path("reports") / "report"


@app.command("report")
def report_cmd(
    coldstart: Annotated[list[Path] | None, typer.Option(
        "--coldstart", help="Idle warm-up recording(s) for the temperature fit "
                            "(default: the built-in sample).")] = None,
    probe: Annotated[Path | None, typer.Option(
        "--probe", help="Probe session with F/T and tags (default: the built-in sample).")] = None,
    rig: Annotated[Path | None, typer.Option(
        "--rig", help="Rig file of the probe session (default: <stem>.rig.yaml beside it).")] = None,
    sensor: Annotated[str, typer.Option("--sensor", help="The probed sensor.")] = "ff",
    output: Annotated[Path, typer.Option(
        "-o", "--output", help="Report folder (files of the same names are replaced).")] = DEFAULT_OUTDIR,
    min_tdc_range: Annotated[float, typer.Option(
        "--min-tdc-range", help="Refuse a cold start whose idle tdc changes less (counts).")] = 30.0,
    min_force: Annotated[float, typer.Option(
        "--min-force", help="Least force of a scored contact sample (N).")] = 0.3,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
    wrench_topic: WrenchTopicOpt = None,
    tag_topic: TagTopicOpt = None,
) -> None:
    """Fit temperature alpha (cold start) and the contact exponent (probe session); write
    calibration.yaml, lab/temperature_calibration.yaml, results.txt, plots and report.html."""
    from biotac_calib.calibration import make_provenance
    from biotac_calib.errors import UsageError
    from biotac_calib.files import StagedOutputs, check_folder_target
    from biotac_calib.groundtruth import load_rig
    from biotac_calib.report import run_report
    from biotac_calib.sim.scenarios import sidecar_paths

    check_positive(min_tdc_range=min_tdc_range, min_force=min_force)
    check_folder_target(output, option="-o")  # before the slow part: a bad -o costs nothing
    rig_obj = load_rig(rig) if rig is not None else None  # a bad rig fails before the reading
    topics = {"tactile_topic": tactile_topic, "msg_dir": msg_dir, "time_source": time_source}
    with Steps(total=5, description="report") as steps:
        steps.advance("reading the cold start")
        cold = read(coldstart, default="coldstart", **topics)
        steps.advance("reading the probe session")
        probe_rec = read([probe] if probe else None, default="probe", wrench_topic=wrench_topic,
                         tag_topic=tag_topic, **topics)
        probe_path = probe_rec.sources[0].path
        rig_path = rig or sidecar_paths(probe_path)[0]
        if not rig_path.exists():
            raise UsageError(f"no rig file: pass --rig RIG.yaml (none at {rig_path})")
        probe_rec.sensor(sensor)  # an unknown --sensor is a usage error, before the fits
        inputs = [s.path for s in cold.sources] + [probe_path, rig_path]
        prov = make_provenance(command_line=["biotac-calib", *sys.argv[1:]], inputs=inputs)
        with StagedOutputs() as staged:
            folder = staged.folder(output, option="-o")
            run = run_report(coldstart=cold, probe=probe_rec, rig=rig_obj or load_rig(rig_path),
                             folder=folder, provenance=prov, sensor_id=sensor, min_tdc_range=min_tdc_range,
                             min_force_n=min_force, progress=steps.advance)
            staged.commit()
    res = run.sweep.result
    for sid, f in run.temperature.sensors.items():
        print(f"temperature {sid}: drift {float(f.drift_before_counts.mean()):.1f} -> "
              f"{float(f.drift_after_counts.mean()):.2f} counts (mean over electrodes)")
    for name, m in res.methods.items():
        print(f"contact {sensor} {name}: best n = {m.best_n:g}, mean {m.best_mean_mm:.2f} mm "
              f"(held-out {m.heldout_mean_mm:.2f} mm)")
    print(f"report: {output / 'report.html'}")
    info(f"wrote {len(run.files)} files under {output}")
