"""``biotac-calib fit-pdc``: the pdc transfer functions of thesis 3.5.2 (pdc -> normal force)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import PdcOptions, ReadingOptions
from biotac_calib_cli._app import (
    INPUT,
    METHOD,
    OUTPUT,
    JsonOpt,
    MaxOffsetOpt,
    OutputCalibrationOpt,
    ProbedSensorOpt,
    RecordingArg,
    RigOpt,
    RunForceOpt,
    app,
    examples,
)
from biotac_calib_cli._flags import options, options_file, reading_options
from biotac_calib_cli._run import Out, Probe, probe_job, run_command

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
@options_file("pdc")
@reading_options()
def fit_pdc_cmd(
    reading: ReadingOptions,
    recordings: RecordingArg = None,
    rig: RigOpt = None,
    calibration: CalibrationOpt = None,
    sensor: ProbedSensorOpt = None,
    min_force_n: MinForceOpt = PdcOptions.min_force_n,
    max_offset_mm: MaxOffsetOpt = PdcOptions.max_offset_mm,
    min_samples: MinSamplesOpt = PdcOptions.min_samples,
    knee_min_n: KneeMinOpt = PdcOptions.knee_min_n,
    knee_max_n: KneeMaxOpt = PdcOptions.knee_max_n,
    knee_step_n: KneeStepOpt = PdcOptions.knee_step_n,
    output: OutputCalibrationOpt = Path("calibration.yaml"),
    export_lab: ExportLabOpt = None,
    plot: PlotOpt = None,
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
) -> None:
    """Fit F = k_i pdc + b_i at each electrode location on the linear range (the knee found from
    the data) and score eq. 3.14; write sensors.<id>.pdc to the calibration."""
    from biotac_calib.jobs.fit_pdc_job import fit_pdc_job
    from biotac_calib.outputs.pdc_outputs import write_pdc_outputs

    opts = options(PdcOptions, sensor=sensor or PdcOptions.sensor, min_force_n=min_force_n,
                   max_offset_mm=max_offset_mm, min_samples=min_samples, knee_min_n=knee_min_n,
                   knee_max_n=knee_max_n, knee_step_n=knee_step_n)
    run_command(
        probe_job(Probe(recordings, reading, rig, sensor, calibration), opts,
                  lambda rec, p, o: fit_pdc_job(rec, p.rig, o, alpha=p.alpha, contact=None if (
                      p.base is None) else p.base.section(p.sensor, "contact"))),
        lambda d, out: write_pdc_outputs(
            d.run, out["--plot"], plots=out["--plot"], base=d.base, calibration=out["-o"],
            provenance=d.provenance, lab=out["--export-lab"]),
        [Out("-o", output, "calibration.yaml", update=True), Out("--export-lab", export_lab),
         Out("--plot", plot, run="pdc")],
        inputs=[recordings, rig], force=force, calibration=("-o", None),
        staged_in=("--plot", "-o", "--export-lab"), json_out=json_out, wrote_on_stderr=False)
