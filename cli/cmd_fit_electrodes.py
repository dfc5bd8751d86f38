"""``biotac-calib fit-electrodes``: the electrode calibration of thesis 3.4.4."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import ELECTRODE_METHODS, ElectrodeOptions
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
    info,
    options,
    print_notes,
    read_probe,
)

RigOpt = Annotated[Path | None, typer.Option(
        "--rig", help="Rig file (default <stem>.rig.yaml beside the recording; the minimum "
                      "method needs none and reads one only when given).", metavar="FILE",
        rich_help_panel=INPUT)]

MethodOpt = Annotated[str, typer.Option(
        "--method", help="absolute (force), partial (eq. 3.12) or minimum (eq. 3.13, no rig).",
        metavar="|".join(ELECTRODE_METHODS), rich_help_panel=METHOD)]

DegreeOpt = Annotated[int, typer.Option("--degree", help="Degree of the transfer polynomials.",
                                        metavar="INT", rich_help_panel=METHOD)]

MinSamplesOpt = Annotated[int, typer.Option(
        "--min-samples", help="Fewest samples an electrode needs; the others are flagged and "
                              "left uncalibrated.", metavar="INT", rich_help_panel=METHOD)]

MinForceOpt = Annotated[float, typer.Option(
        "--min-force", help="Least force of a fitted sample and press threshold (N).",
        metavar="FLOAT", rich_help_panel=METHOD)]

OutputOpt = Annotated[Path, typer.Option(
        "-o", "--output", help="Calibration file to write or update (other sections are kept).",
        metavar="FILE", rich_help_panel=OUTPUT)]

PlotOpt = Annotated[Path | None, typer.Option(
        "--plot", help="Folder for electrode_transfer.png (fig. 3.21) or electrode_minima.png "
                       "(fig. 3.22), electrodes.csv and the run's results.npz + options.yaml.",
        metavar="DIR", rich_help_panel=OUTPUT)]


@app.command("fit-electrodes", short_help="Calibrate the electrodes (3.4.4): transfer "
             "polynomials against the rig's force, or the minima.", epilog=examples(
                 "biotac-calib fit-electrodes probe.bag --rig probe.rig.yaml --method partial "
                 "--calibration calibration.yaml -o calibration.yaml --plot electrodes/",
                 "biotac-calib fit-electrodes presses.bag --method minimum -o calibration.yaml"))
def fit_electrodes_cmd(
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    method: MethodOpt = ElectrodeOptions.method,
    sensor: ProbedSensorOpt = None,
    calibration: ProbeCalibrationOpt = None,
    degree: DegreeOpt = ElectrodeOptions.degree,
    min_samples: MinSamplesOpt = ElectrodeOptions.min_samples,
    min_force: MinForceOpt = ElectrodeOptions.min_force_n,
    max_offset: MaxOffsetOpt = ElectrodeOptions.max_offset_mm,
    output: OutputOpt = Path("calibration.yaml"),
    plot: PlotOpt = None,
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
    wrench_topic: WrenchTopicOpt = None,
    tag_topic: TagTopicOpt = None,
) -> None:
    """Calibrate the 19 electrodes so they weigh alike in the contact estimate (eq. 3.11):
    a polynomial per electrode from its value to the force (absolute, or the partial force of
    eq. 3.12) on the samples whose true contact is nearest to it, or its minimum over presses
    all over the surface (eq. 3.13, no rig). Writes sensors.<id>.electrodes to the calibration."""
    from biotac_calib import api as jobs
    from biotac_calib.ingest.quality import quality_notes
    from biotac_calib.jobs.fit_electrodes_job import fit_electrodes_job
    from biotac_calib.outputs.electrodes_outputs import write_electrode_outputs

    opts = options(ElectrodeOptions, method=method, sensor=sensor or ElectrodeOptions.sensor,
                   degree=degree, min_samples=min_samples, min_force_n=min_force, max_offset_mm=max_offset)
    jobs.check_targets(("-o", output, "calibration.yaml"), ("--plot", plot, None),
                       inputs=[recordings, rig],
                       runs={"--plot": "electrodes"}, force=force)
    jobs.check_calibration_target(output, folder=plot, names=("-o", "--plot"))
    rec, inputs = read_probe(recordings, rig=rig, sensor=sensor, calibration=calibration,
                             rig_needed=method != "minimum", msg_dir=msg_dir,
                             time_source=time_source, tactile_topic=tactile_topic,
                             wrench_topic=wrench_topic, tag_topic=tag_topic)
    sensor, opts = inputs.sensor, inputs.for_sensor(opts)
    run = fit_electrodes_job(rec, inputs.rig, opts, alpha=inputs.alpha)
    said = print_notes(inputs.notes + run.notes() + quality_notes(rec, [sensor], wrench=method != "minimum"))
    with jobs.StagedOutputs() as staged:
        folder = staged.folder_or_none(plot, option="--plot")
        written = write_electrode_outputs(
            run, folder, plots=folder, base=inputs.base,
            calibration=staged.file(output, option="-o", example="calibration.yaml",
                                    copy_existing=True),
            provenance=inputs.provenance(command_line(), opts))
        files = staged.commit_all(written.files)
    print_notes(written.notes)
    if json_out:
        print(json.dumps({**run.json_summary(outputs=files), "notes": said}, indent=2, sort_keys=True))
        info(f"wrote: {', '.join(map(str, files))}")
        return
    print("\n".join([*run.summary_lines(), f"wrote: {', '.join(map(str, files))}"]))
