"""``biotac-calib fit-learned``: learned force and contact estimators from all channels."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import LearnedOptions
from biotac_calib_cli._app import (
    METHOD,
    OUTPUT,
    JsonOpt,
    MaxOffsetOpt,
    MsgDirOpt,
    ProbeCalibrationOpt,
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

DegreeOpt = Annotated[list[int] | None, typer.Option(
        "--degree", help="Polynomial degrees tried, 1..4 (repeat; default 1 and 2).",
        metavar="INT", rich_help_panel=METHOD)]

RidgeAlphaOpt = Annotated[list[float] | None, typer.Option(
        "--ridge-alpha", help="Ridge penalties tried (repeat; default 1e-4 .. 1).",
        metavar="FLOAT", rich_help_panel=METHOD)]

MinForceOpt = Annotated[float, typer.Option(
        "--min-force", help="Least force of a sample and press threshold (N).", metavar="FLOAT",
        rich_help_panel=METHOD)]

MaxForceOpt = Annotated[float, typer.Option(
        "--max-force", help="Fit the force model on forces up to this (N; pdc saturates near "
                            "2 N).", metavar="FLOAT", rich_help_panel=METHOD)]

FoldsOpt = Annotated[int, typer.Option("--folds", help="Press folds of the cross validation.",
                                       metavar="INT", rich_help_panel=METHOD)]

SeedOpt = Annotated[int, typer.Option("--seed", help="Seed of the press folds.", metavar="INT",
                                      rich_help_panel=METHOD)]

OutputOpt = Annotated[Path, typer.Option(
        "-o", "--output", help="Calibration file to write or update (other sections are kept).",
        metavar="FILE", rich_help_panel=OUTPUT)]

PlotOpt = Annotated[Path | None, typer.Option(
        "--plot", help="Folder for learned_force.png, learned_contact.png and the run's "
                       "results.npz + options.yaml.", metavar="DIR", rich_help_panel=OUTPUT)]


@app.command("fit-learned", short_help="Fit learned force and contact estimators from all "
             "channels, scored on held-out presses.", epilog=examples(
                 "biotac-calib fit-learned probe.bag --rig probe.rig.yaml --calibration "
                 "calibration.yaml -o calibration.yaml --plot learned/",
                 "biotac-calib fit-learned probe.bag --degree 2 --max-force 2.2 --json"))
def fit_learned_cmd(
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    calibration: ProbeCalibrationOpt = None,
    sensor: ProbedSensorOpt = None,
    degree: DegreeOpt = None,
    ridge_alpha: RidgeAlphaOpt = None,
    min_force: MinForceOpt = LearnedOptions.min_force_n,
    max_force: MaxForceOpt = LearnedOptions.max_force_n,
    max_offset: MaxOffsetOpt = LearnedOptions.max_offset_mm,
    folds: FoldsOpt = LearnedOptions.folds,
    seed: SeedOpt = LearnedOptions.seed,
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
    """Ridge regressions from the 19 tared electrodes and pdc to the normal force and the
    contact point, degree and penalty chosen and scored on held-out presses (nested press
    folds); write sensors.<id>.learned to the calibration."""
    from biotac_calib import api as jobs
    from biotac_calib.ingest.quality import quality_notes
    from biotac_calib.jobs.fit_learned_job import fit_learned_job
    from biotac_calib.outputs.learned_outputs import write_learned_outputs

    opts = options(LearnedOptions, sensor=sensor or LearnedOptions.sensor, folds=folds,
                   seed=seed, min_force_n=min_force, max_force_n=max_force, max_offset_mm=max_offset,
                   degrees=tuple(degree or LearnedOptions.degrees),
                   ridge_alphas=tuple(ridge_alpha or LearnedOptions.ridge_alphas))
    jobs.check_targets(("-o", output, "calibration.yaml"), ("--plot", plot, None),
                       inputs=[recordings, rig],
                       runs={"--plot": "learned"}, force=force)
    jobs.check_calibration_target(output, names=("-o", "-o"))
    rec, inputs = read_probe(recordings, rig=rig, sensor=sensor, calibration=calibration,
                             msg_dir=msg_dir, time_source=time_source, tactile_topic=tactile_topic,
                             wrench_topic=wrench_topic, tag_topic=tag_topic)
    sensor, opts = inputs.sensor, inputs.for_sensor(opts)
    run = fit_learned_job(rec, inputs.rig, opts, alpha=inputs.alpha)
    said = print_notes(inputs.notes + run.notes() + quality_notes(rec, [sensor]))
    with jobs.StagedOutputs() as staged:
        plots = staged.folder_or_none(plot, option="--plot")
        written = write_learned_outputs(
            run, plots, plots=plots, base=inputs.base,
            calibration=staged.file(output, option="-o", example="calibration.yaml",
                                    copy_existing=True),
            provenance=inputs.provenance(command_line(), opts))
        files = staged.commit_all(written.files)
    if json_out:
        print(json.dumps({**run.json_summary(outputs=files), "notes": said}, indent=2, sort_keys=True))
        return
    print("\n".join([*run.summary_lines(), run.calibration_line(output),
                     f"wrote: {', '.join(map(str, files))}"]))
