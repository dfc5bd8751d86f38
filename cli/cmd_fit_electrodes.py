"""``biotac-calib fit-electrodes``: the electrode calibration of thesis 3.4.4."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import ELECTRODE_METHODS, ElectrodeOptions, ReadingOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MaxOffsetOpt,
    OutputCalibrationOpt,
    ProbeCalibrationOpt,
    ProbedSensorOpt,
    RecordingArg,
    RunForceOpt,
    app,
    examples,
)
from biotac_calib_cli._flags import options, options_file, reading_options
from biotac_calib_cli._run import Out, Probe, probe_job, run_command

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

PlotOpt = Annotated[Path | None, typer.Option(
        "--plot", help="Folder for electrode_transfer.png (fig. 3.21) or electrode_minima.png "
                       "(fig. 3.22), electrodes.csv and the run's results.npz + options.yaml.",
        metavar="DIR", rich_help_panel=OUTPUT)]


@app.command("fit-electrodes", short_help="Calibrate the electrodes (3.4.4): transfer "
             "polynomials against the rig's force, or the minima.", epilog=examples(
                 "biotac-calib fit-electrodes probe.bag --rig probe.rig.yaml --method partial "
                 "--calibration calibration.yaml -o calibration.yaml --plot electrodes/",
                 "biotac-calib fit-electrodes presses.bag --method minimum -o calibration.yaml"))
@options_file("electrodes")
@reading_options()
def fit_electrodes_cmd(
    reading: ReadingOptions,
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    method: MethodOpt = ElectrodeOptions.method,
    sensor: ProbedSensorOpt = None,
    calibration: ProbeCalibrationOpt = None,
    degree: DegreeOpt = ElectrodeOptions.degree,
    min_samples: MinSamplesOpt = ElectrodeOptions.min_samples,
    min_force_n: MinForceOpt = ElectrodeOptions.min_force_n,
    max_offset_mm: MaxOffsetOpt = ElectrodeOptions.max_offset_mm,
    output: OutputCalibrationOpt = Path("calibration.yaml"),
    plot: PlotOpt = None,
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
) -> None:
    """Calibrate the 19 electrodes so they weigh alike in the contact estimate (eq. 3.11):
    a polynomial per electrode from its value to the force (absolute, or the partial force of
    eq. 3.12) on the samples whose true contact is nearest to it, or its minimum over presses
    all over the surface (eq. 3.13, no rig). Writes sensors.<id>.electrodes to the calibration."""
    from biotac_calib.jobs.fit_electrodes_job import fit_electrodes_job
    from biotac_calib.outputs.electrodes_outputs import write_electrode_outputs

    opts = options(ElectrodeOptions, method=method, sensor=sensor or ElectrodeOptions.sensor,
                   degree=degree, min_samples=min_samples, min_force_n=min_force_n,
                   max_offset_mm=max_offset_mm)
    truth = opts.method != "minimum"
    run_command(
        probe_job(Probe(recordings, reading, rig, sensor, calibration, ground_truth=truth), opts,
                  lambda rec, p, o: fit_electrodes_job(rec, p.rig, o, alpha=p.alpha)),
        lambda d, out: write_electrode_outputs(
            d.run, out["--plot"], plots=out["--plot"], base=d.base, calibration=out["-o"],
            provenance=d.provenance),
        [Out("-o", output, "calibration.yaml", update=True), Out("--plot", plot, run="electrodes")],
        inputs=[recordings, rig], force=force, calibration=("-o", "--plot"),
        staged_in=("--plot", "-o"), json_out=json_out)
