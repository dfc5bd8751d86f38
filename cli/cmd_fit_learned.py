"""``biotac-calib fit-learned``: learned force and contact estimators from all channels."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import LearnedOptions, ReadingOptions
from biotac_calib_cli._app import (
    METHOD,
    OUTPUT,
    JsonOpt,
    MaxOffsetOpt,
    OutputCalibrationOpt,
    ProbeCalibrationOpt,
    ProbedSensorOpt,
    RecordingArg,
    RigOpt,
    RunForceOpt,
    app,
    examples,
)
from biotac_calib_cli._flags import options, options_file, reading_options
from biotac_calib_cli._run import Out, Probe, probe_job, run_command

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

PlotOpt = Annotated[Path | None, typer.Option(
        "--plot", help="Folder for learned_force.png, learned_contact.png and the run's "
                       "results.npz + options.yaml.", metavar="DIR", rich_help_panel=OUTPUT)]


@app.command("fit-learned", short_help="Fit learned force and contact estimators from all "
             "channels, scored on held-out presses.", epilog=examples(
                 "biotac-calib fit-learned probe.bag --rig probe.rig.yaml --calibration "
                 "calibration.yaml -o calibration.yaml --plot learned/",
                 "biotac-calib fit-learned probe.bag --degree 2 --max-force 2.2 --json"))
@options_file("learned")
@reading_options()
def fit_learned_cmd(
    reading: ReadingOptions,
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    calibration: ProbeCalibrationOpt = None,
    sensor: ProbedSensorOpt = None,
    degree: DegreeOpt = None,
    ridge_alpha: RidgeAlphaOpt = None,
    min_force_n: MinForceOpt = LearnedOptions.min_force_n,
    max_force_n: MaxForceOpt = LearnedOptions.max_force_n,
    max_offset_mm: MaxOffsetOpt = LearnedOptions.max_offset_mm,
    folds: FoldsOpt = LearnedOptions.folds,
    seed: SeedOpt = LearnedOptions.seed,
    output: OutputCalibrationOpt = Path("calibration.yaml"),
    plot: PlotOpt = None,
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
) -> None:
    """Ridge regressions from the 19 tared electrodes and pdc to the normal force and the
    contact point, degree and penalty chosen and scored on held-out presses (nested press
    folds); write sensors.<id>.learned to the calibration."""
    from biotac_calib.jobs.fit_learned_job import fit_learned_job
    from biotac_calib.outputs.learned_outputs import write_learned_outputs

    opts = options(LearnedOptions, given_by={"degrees": "degree", "ridge_alphas": "ridge_alpha"},
                   sensor=sensor or LearnedOptions.sensor, folds=folds, seed=seed,
                   min_force_n=min_force_n, max_force_n=max_force_n, max_offset_mm=max_offset_mm,
                   degrees=tuple(degree or LearnedOptions.degrees),
                   ridge_alphas=tuple(ridge_alpha or LearnedOptions.ridge_alphas))
    run_command(
        probe_job(Probe(recordings, reading, rig, sensor, calibration), opts,
                  lambda rec, p, o: fit_learned_job(rec, p.rig, o, alpha=p.alpha)),
        lambda d, out: write_learned_outputs(d.run, out["--plot"], plots=out["--plot"], base=d.base,
                                             calibration=out["-o"], provenance=d.provenance),
        [Out("-o", output, "calibration.yaml", update=True), Out("--plot", plot, run="learned")],
        inputs=[recordings, rig], force=force, calibration=("-o", None),
        staged_in=("--plot", "-o"), json_out=json_out, wrote_on_stderr=False,
        lines=lambda d: [*d.run.summary_lines(), d.run.calibration_line(output)])
