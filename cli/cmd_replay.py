"""``biotac-calib replay``: the preprocessing pipeline of thesis fig. 3.6, offline."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import STAGES, ReadingOptions, ReplayOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    RecordingArg,
    RunForceOpt,
    app,
    examples,
    read,
)
from biotac_calib_cli._batch import batch_recordings
from biotac_calib_cli._flags import options, options_file, reading_options
from biotac_calib_cli._run import Done, Out, run_command

STAGES_HELP = ", ".join(STAGES)
FLAG_OF = {"sensors": "sensor", "stages": "stage", "reset_at_s": "reset_at",
           "auto_reset_pushes": "no_auto_reset"}
"""The parameter of each option whose name is not the option's."""


CalibrationOpt = Annotated[Path | None, typer.Option(
        "--calibration", help="Calibration file with temperature alphas (without: the "
                              "temperature stage passes the data through).", metavar="FILE",
        rich_help_panel=INPUT)]

OutputOpt = Annotated[Path, typer.Option(
        "-o", "--output", help="Output: .parquet or .csv (the stages' table), or .mcap (the "
                               "processed signals as ROS 2 messages, for Foxglove).",
        metavar="FILE",
        rich_help_panel=OUTPUT)]

StageOpt = Annotated[list[str] | None, typer.Option(
        "--stage", help=f"Stage(s) to write: {STAGES_HELP} (default normalized).",
        metavar="STAGE",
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


def _check_table(output: Path) -> None:
    """Refuse a table name the replay cannot write, before anything is read."""
    from biotac_calib.core.errors import UsageError

    if output.suffix.lower() not in (".parquet", ".csv", ".mcap"):
        raise UsageError(f"-o {output}: the output must end in .parquet, .csv or .mcap (ROS 2 "
                         "messages for Foxglove)")


def _replay(recordings: list[Path] | None, reading: ReadingOptions, calibration: Path | None,
            opts: ReplayOptions) -> Done:
    """The calibration's alphas, the recording read and replayed, and the notes on it."""
    from biotac_calib.calibration import load_calibration
    from biotac_calib.ingest.quality import REPLAYED, quality_notes
    from biotac_calib.jobs.replay_job import checked_alphas, replay_job

    cal = None if calibration is None else load_calibration(calibration)
    rec = read(recordings, reading, default="coldstart")
    alphas, notes = checked_alphas(rec, opts, cal, source=str(calibration))
    run = replay_job(rec, opts, alphas=alphas, calibration=cal)
    return Done(run, notes + run.notes() + quality_notes(rec, list(run.traces), wrench=False,
                                                         consequence=REPLAYED), base=cal)


@app.command("replay", short_help="Replay the preprocessing pipeline (temperature, EMA, "
             "normalization, calibration stage) offline.", epilog=examples(
                 "biotac-calib replay session.bag --calibration calibration.yaml -o replay.parquet",
                 "biotac-calib replay session.bag --stage normalized --plot plots/ --json"))
@options_file("replay")
@reading_options(wrench=False)
@batch_recordings(".parquet")
def replay_cmd(
    reading: ReadingOptions,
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
) -> None:
    """Replay temperature subtraction, EMA filter, normalization and calibration stage.

    Writes every chosen stage per sensor sample to OUT (.parquet or .csv; .mcap: the processed
    signals as ROS 2 messages), with the normalization state and the offset resets. Reports
    per sensor the contacts of contact() and of the normalization state machine, and warns at
    each automatic reset of a stuck offset."""
    from biotac_calib.jobs.replay_job import summary_text
    from biotac_calib.outputs import write_replay_outputs

    _check_table(output)
    opts = options(ReplayOptions, given_by=FLAG_OF, sensors=tuple(sensor) if sensor else None,
                   stages=tuple(stage) if stage else ReplayOptions.stages, ema_alpha=ema_alpha,
                   skip=skip, history=history, pdc_threshold=pdc_threshold,
                   electrode_threshold=electrode_threshold, reset_at_s=tuple(reset_at or ()),
                   auto_reset_pushes=0 if no_auto_reset else ReplayOptions.auto_reset_pushes)
    run_command(lambda: _replay(recordings, reading, calibration, opts),
                lambda d, out: write_replay_outputs(d.run, table=out["-o"],
                                                    plots=out["--plot"], calibration=d.base),
                [Out("-o", output, "replay.parquet"), Out("--plot", plot, run="replay")],
                force=force, json_out=json_out, doc=lambda d, f, s: {"sensors": d.run.summary,
                                                                     "notes": s},
                lines=lambda d: summary_text(d.run.summary).splitlines())
