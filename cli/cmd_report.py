"""``biotac-calib report``: the main job, from recordings to a calibration and its report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import ReportOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    MsgDirOpt,
    Steps,
    TactileTopicOpt,
    TagTopicOpt,
    TimeSourceOpt,
    WrenchTopicOpt,
    app,
    command_line,
    examples,
    info,
    options,
    print_notes,
    read,
    reading_options,
    recording_paths,
)

ColdstartOpt = Annotated[list[Path] | None, typer.Option(
        "--coldstart", help="Idle warm-up recording(s) for the temperature fit "
                            "(default: the built-in sample).", metavar="RECORDING",
        rich_help_panel=INPUT)]

ProbeOpt = Annotated[Path | None, typer.Option(
        "--probe", help="Probe session with F/T and tags (default: the built-in sample).",
        metavar="RECORDING", rich_help_panel=INPUT)]

RigOpt = Annotated[Path | None, typer.Option(
        "--rig", help="Rig file of the probe session (default: <stem>.rig.yaml beside it).",
        metavar="FILE", rich_help_panel=INPUT)]

SensorOpt = Annotated[str, typer.Option("--sensor", help="The probed sensor.", metavar="ID",
                                        rich_help_panel=METHOD)]

OutputOpt = Annotated[Path, typer.Option(
        "-o", "--output", help="Report folder (files of the same names are replaced).",
        metavar="DIR", rich_help_panel=OUTPUT)]

MinTdcRangeOpt = Annotated[float, typer.Option(
        "--min-tdc-range", help="Refuse a cold start whose idle tdc changes less (counts).",
        metavar="FLOAT", rich_help_panel=METHOD)]

MinForceOpt = Annotated[float, typer.Option(
        "--min-force", help="Least force of a scored contact sample (N).", metavar="FLOAT",
        rich_help_panel=METHOD)]


@app.command("report", short_help="The whole calibration in one run: fits, calibration file, "
             "plots and report.html.", epilog=examples(
                 "biotac-calib report -o reports/demo",
                 "biotac-calib report --coldstart cold.bag --probe probe.bag --rig probe.rig.yaml "
                 "-o reports/hand1"))
def report_cmd(
    coldstart: ColdstartOpt = None,
    probe: ProbeOpt = None,
    rig: RigOpt = None,
    sensor: SensorOpt = ReportOptions.sensor,
    output: OutputOpt = Path("reports/report"),
    min_tdc_range: MinTdcRangeOpt = ReportOptions.min_tdc_range,
    min_force: MinForceOpt = ReportOptions.min_force_n,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
    wrench_topic: WrenchTopicOpt = None,
    tag_topic: TagTopicOpt = None,
) -> None:
    """Fit temperature alpha (cold start) and the contact exponent (probe session); write
    calibration.yaml, lab/temperature_calibration.yaml, results.txt, results.npz, plots and
    report.html."""
    from biotac_calib.calibration import make_provenance
    from biotac_calib.files import StagedOutputs, check_targets
    from biotac_calib.groundtruth import load_rig
    from biotac_calib.inputs import resolve_rig
    from biotac_calib.quality import quality_notes
    from biotac_calib.report import report_job, write_report_outputs

    opts = options(ReportOptions, sensor=sensor, min_tdc_range=min_tdc_range, min_force_n=min_force)
    check_targets(("-o", output, None), inputs=[coldstart, probe, rig])  # before the slow part
    given_rig = load_rig(rig) if rig is not None else None  # a bad rig fails before reading
    topics = {"tactile_topic": tactile_topic, "msg_dir": msg_dir, "time_source": time_source}
    with Steps(total=5, description="report") as steps:
        steps.advance("reading the cold start")
        cold = read(coldstart, default="coldstart", **topics)
        steps.advance("reading the probe session")
        probe_paths = recording_paths([probe] if probe else None, default="probe")
        rig_path, notes = resolve_rig(rig, probe_paths[0])
        rig_obj = given_rig or load_rig(rig_path)
        probe_rec = read(probe_paths, wrench_topic=wrench_topic, tag_topic=tag_topic, **topics)
        probe_rec.sensor(sensor)  # an unknown --sensor is a usage error, before the fits
        print_notes(notes + quality_notes(cold, wrench=False) + quality_notes(probe_rec, [sensor]))
        inputs = [s.path for s in cold.sources] + [*probe_paths, rig_path]
        prov = make_provenance(command_line=command_line(), inputs=inputs,
                               options={**opts.resolved(), "input": reading_options(
                                   msg_dir=msg_dir, time_source=time_source,
                                   tactile_topic=tactile_topic, wrench_topic=wrench_topic,
                                   tag_topic=tag_topic)})
        run = report_job(cold, probe_rec, rig_obj, opts, progress=steps.advance)
        with StagedOutputs() as staged:
            written = write_report_outputs(run, staged.folder(output, option="-o"),
                                           provenance=prov, progress=steps.advance)
            staged.commit()
    print_notes(written.notes)
    res = run.sweep.result
    for sid, f in run.temperature.sensors.items():
        print(f"temperature {sid}: drift {float(f.drift_before_counts.mean()):.1f} -> "
              f"{float(f.drift_after_counts.mean()):.2f} counts (mean over electrodes)")
    for name, m in res.methods.items():
        print(f"contact {sensor} {name}: best n = {m.best_n:g}, mean {m.best_mean_mm:.2f} mm "
              f"(held-out {m.heldout_mean_mm:.2f} mm)")
    print(f"report: {output / 'report.html'}")
    info(f"wrote {len(written.files)} files under {output}")
