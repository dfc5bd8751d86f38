"""``biotac-calib replay``: the preprocessing pipeline of thesis fig. 3.6, offline."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import STAGES, ReplayOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MsgDirOpt,
    RecordingArg,
    RunForceOpt,
    TactileTopicOpt,
    TimeSourceOpt,
    app,
    examples,
    info,
    options,
    print_notes,
    read,
)

STAGES_HELP = ", ".join(STAGES)


CalibrationOpt = Annotated[Path | None, typer.Option(
        "--calibration", help="Calibration file with temperature alphas (without: the "
                              "temperature stage passes the data through).", metavar="FILE",
        rich_help_panel=INPUT)]

OutputOpt = Annotated[Path, typer.Option(
        "-o", "--output", help="Output table, .parquet or .csv.", metavar="FILE",
        rich_help_panel=OUTPUT)]

StageOpt = Annotated[list[str] | None, typer.Option(
        "--stage", help=f"Stage(s) to write: {STAGES_HELP} (default all).", metavar="STAGE",
        rich_help_panel=OUTPUT)]

PlotOpt = Annotated[Path | None, typer.Option(
        "--plot", help="Folder for replay_<sensor>.png (raw vs. filtered and normalized, "
                       "contacts shaded) and the run's results.npz + options.yaml.",
        metavar="DIR", rich_help_panel=OUTPUT)]

SensorOpt = Annotated[list[str] | None, typer.Option(
        "--sensor", help="Only these sensor ids (default all).", metavar="ID",
        rich_help_panel=INPUT)]

EmaAlphaOpt = Annotated[float, typer.Option("--ema-alpha", help="EMA weight (eq. 3.7).",
                                             metavar="FLOAT", rich_help_panel=METHOD)]

SkipOpt = Annotated[int, typer.Option("--skip", help="Samples between history pushes.",
                                      metavar="INT", rich_help_panel=METHOD)]

HistoryOpt = Annotated[int, typer.Option("--history", help="pdc values in the history.",
                                         metavar="INT", rich_help_panel=METHOD)]

PdcThresholdOpt = Annotated[float, typer.Option(
        "--pdc-threshold", help="History mean must be below this (counts).", metavar="FLOAT",
        rich_help_panel=METHOD)]

ElectrodeThresholdOpt = Annotated[float, typer.Option(
        "--electrode-threshold", help="Tared electrode range must be below this (counts).",
        metavar="FLOAT", rich_help_panel=METHOD)]

ResetAtOpt = Annotated[list[float] | None, typer.Option(
        "--reset-at", help="Manual offset reset at this time (s from the recording start); "
                           "repeatable.", metavar="SECONDS", rich_help_panel=METHOD)]

NoAutoResetOpt = Annotated[bool, typer.Option(
        "--no-auto-reset", help="No automatic reset of a stuck offset (pdc back at rest, "
                                "electrodes off): the thesis' state machine exactly.",
        metavar="", rich_help_panel=METHOD)]


@app.command("replay", short_help="Replay the preprocessing pipeline (temperature, EMA, "
             "normalization, calibration stage) offline.", epilog=examples(
                 "biotac-calib replay session.bag --calibration calibration.yaml -o replay.parquet",
                 "biotac-calib replay session.bag --stage normalized --plot plots/ --json"))
def replay_cmd(
    recordings: RecordingArg = None,
    calibration: CalibrationOpt = None,
    output: OutputOpt = Path("reports/replay.parquet"),
    stage: StageOpt = None,
    plot: PlotOpt = None,
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
    sensor: SensorOpt = None,
    ema_alpha: EmaAlphaOpt = ReplayOptions.ema_alpha,
    skip: SkipOpt = ReplayOptions.skip,
    history: HistoryOpt = ReplayOptions.history,
    pdc_threshold: PdcThresholdOpt = ReplayOptions.pdc_threshold,
    electrode_threshold: ElectrodeThresholdOpt = ReplayOptions.electrode_threshold,
    reset_at: ResetAtOpt = None,
    no_auto_reset: NoAutoResetOpt = False,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
) -> None:
    """Replay temperature subtraction, EMA filter, normalization and calibration stage.

    Writes every chosen stage per sensor sample to OUT (.parquet or .csv), with the
    normalization state (contact) and the offset resets. Reports per sensor the contacts of
    contact() (onset and release as they happen) and of the normalization state machine, and
    warns at each automatic reset of a stuck offset.
    """
    from biotac_calib.calibration import load_calibration
    from biotac_calib.core.errors import UsageError
    from biotac_calib.core.files import StagedOutputs, check_targets
    from biotac_calib.ingest.quality import REPLAYED, quality_notes
    from biotac_calib.jobs.replay_job import checked_alphas, replay_job
    from biotac_calib.outputs import write_replay_outputs

    if output.suffix.lower() not in (".parquet", ".csv"):
        raise UsageError(f"-o {output}: the output must end in .parquet or .csv")
    check_targets(("-o", output, "replay.parquet"), ("--plot", plot, None),
                  runs={"--plot": "replay"}, force=force)
    opts = options(ReplayOptions, sensors=tuple(sensor) if sensor else None,
                   stages=tuple(stage) if stage else ReplayOptions.stages, ema_alpha=ema_alpha,
                   skip=skip, history=history, pdc_threshold=pdc_threshold,
                   electrode_threshold=electrode_threshold, reset_at_s=tuple(reset_at or ()),
                   auto_reset_pushes=0 if no_auto_reset else ReplayOptions.auto_reset_pushes)
    cal = None if calibration is None else load_calibration(calibration)
    rec = read(recordings, msg_dir=msg_dir, time_source=time_source,
               tactile_topic=tactile_topic, default="coldstart")
    alphas, notes = checked_alphas(rec, opts, cal, source=str(calibration))
    run = replay_job(rec, opts, alphas=alphas, calibration=cal)
    said = print_notes(notes + run.notes() + quality_notes(rec, list(run.traces), wrench=False,
                                                           consequence=REPLAYED))
    with StagedOutputs() as staged:
        written = write_replay_outputs(
            run, table=staged.file(output, option="-o", example="replay.parquet"),
            plots=staged.folder_or_none(plot, option="--plot"))
        files = staged.commit_all(written.files)
    if json_out:
        print(json.dumps(run.json_summary(notes=said), indent=2, sort_keys=True))
        info(f"wrote: {', '.join(map(str, files))}")
        return
    print("\n".join([*run.summary_lines(), f"wrote: {', '.join(map(str, files))}"]))
