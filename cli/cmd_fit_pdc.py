"""``biotac-calib fit-pdc``: the pdc transfer functions of thesis 3.5.2 (pdc -> normal force)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import PdcOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MaxOffsetOpt,
    MsgDirOpt,
    ProbedSensorOpt,
    RecordingArg,
    RigOpt,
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

CalibrationOpt = Annotated[Path | None, typer.Option(
        "--calibration", help="Calibration file: temperature alpha of the sensor, and its "
                              "contact section for eq. 3.14 at the estimated contact.",
        metavar="FILE", rich_help_panel=INPUT)]

MinForceOpt = Annotated[float, typer.Option(
        "--min-force", help="Least force of a fitted sample and press threshold (N).",
        metavar="FLOAT", rich_help_panel=METHOD)]

MinSamplesOpt = Annotated[int, typer.Option(
        "--min-samples", help="Least samples of an electrode location for its own line (fewer: "
                              "its region's, fig. 3.25).", metavar="INT", rich_help_panel=METHOD)]

KneeMinOpt = Annotated[float, typer.Option("--knee-min-n", help="Lowest knee tried (N).",
                                           metavar="FLOAT", rich_help_panel=METHOD)]

KneeMaxOpt = Annotated[float, typer.Option("--knee-max-n", help="Highest knee tried (N).",
                                           metavar="FLOAT", rich_help_panel=METHOD)]

KneeStepOpt = Annotated[float, typer.Option("--knee-step-n", help="Knee grid step (N).",
                                            metavar="FLOAT", rich_help_panel=METHOD)]

OutputOpt = Annotated[Path, typer.Option(
        "-o", "--output", help="Calibration file to write or update (other sections are kept).",
        metavar="FILE", rich_help_panel=OUTPUT)]

ExportLabOpt = Annotated[Path | None, typer.Option(
        "--export-lab", help="Also write the lab runtime's force_calibration.yaml "
                             "(pdc_calibration: 19 newtons per count) into this folder.",
        metavar="DIR", rich_help_panel=OUTPUT)]

PlotOpt = Annotated[Path | None, typer.Option(
        "--plot", help="Folder for figs. 3.24-3.27 and the run's results.npz + options.yaml.",
        metavar="DIR", rich_help_panel=OUTPUT)]


@app.command("fit-pdc", short_help="Fit the pdc transfer functions (3.5.2) per electrode "
             "location and the knee, against the rig's force.", epilog=examples(
                 "biotac-calib fit-pdc probe.bag --rig probe.rig.yaml --calibration "
                 "calibration.yaml -o calibration.yaml --plot pdc/",
                 "biotac-calib fit-pdc probe.bag -o calibration.yaml --export-lab lab/"))
def fit_pdc_cmd(
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    calibration: CalibrationOpt = None,
    sensor: ProbedSensorOpt = None,
    min_force: MinForceOpt = PdcOptions.min_force_n,
    max_offset: MaxOffsetOpt = PdcOptions.max_offset_mm,
    min_samples: MinSamplesOpt = PdcOptions.min_samples,
    knee_min_n: KneeMinOpt = PdcOptions.knee_min_n,
    knee_max_n: KneeMaxOpt = PdcOptions.knee_max_n,
    knee_step_n: KneeStepOpt = PdcOptions.knee_step_n,
    output: OutputOpt = Path("calibration.yaml"),
    export_lab: ExportLabOpt = None,
    plot: PlotOpt = None,
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
    wrench_topic: WrenchTopicOpt = None,
    tag_topic: TagTopicOpt = None,
) -> None:
    """Fit F = k_i pdc + b_i at each electrode location on the linear range (the knee found from
    the data) and score eq. 3.14; write sensors.<id>.pdc to the calibration."""
    from biotac_calib import api as jobs
    from biotac_calib.ingest.quality import quality_notes
    from biotac_calib.jobs.fit_pdc_job import fit_pdc_job
    from biotac_calib.outputs.pdc_outputs import write_pdc_outputs

    opts = options(PdcOptions, sensor=sensor or PdcOptions.sensor, min_force_n=min_force,
                   max_offset_mm=max_offset, min_samples=min_samples, knee_min_n=knee_min_n,
                   knee_max_n=knee_max_n, knee_step_n=knee_step_n)
    jobs.check_targets(("-o", output, "calibration.yaml"), ("--export-lab", export_lab, None),
                       ("--plot", plot, None), inputs=[recordings, rig],
                       runs={"--plot": "pdc"}, force=force)
    jobs.check_calibration_target(output, names=("-o", "-o"))
    rec, inputs = read_probe(recordings, rig=rig, sensor=sensor, calibration=calibration,
                             msg_dir=msg_dir, time_source=time_source, tactile_topic=tactile_topic,
                             wrench_topic=wrench_topic, tag_topic=tag_topic)
    sensor, opts = inputs.sensor, inputs.for_sensor(opts)
    contact = None if inputs.base is None else inputs.base.section(sensor, "contact")
    run = fit_pdc_job(rec, inputs.rig, opts, alpha=inputs.alpha, contact=contact)
    said = print_notes(inputs.notes + run.notes() + quality_notes(rec, [sensor]))
    with jobs.StagedOutputs() as staged:
        plots = staged.folder_or_none(plot, option="--plot")
        written = write_pdc_outputs(
            run, plots, plots=plots, base=inputs.base,
            calibration=staged.file(output, option="-o", example="calibration.yaml",
                                    copy_existing=True),
            provenance=inputs.provenance(command_line(), opts),
            lab=staged.folder_or_none(export_lab, option="--export-lab"))
        files = staged.commit_all(written.files)
    print_notes(written.notes)
    if json_out:
        print(json.dumps({**run.json_summary(outputs=files), "notes": said}, indent=2, sort_keys=True))
        return
    print("\n".join([*run.summary_lines(), f"wrote: {', '.join(map(str, files))}"]))
