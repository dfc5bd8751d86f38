"""``biotac-calib fit-temperature``: alpha of eq. 3.6 from an idle cold start (thesis 3.2.1)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import ReadingOptions, TemperatureOptions
from biotac_calib_cli._app import (
    METHOD,
    OUTPUT,
    JsonOpt,
    OutputCalibrationOpt,
    RecordingArg,
    RunForceOpt,
    app,
    command_line,
    examples,
    read,
)
from biotac_calib_cli._flags import options, options_file, reading_options
from biotac_calib_cli._run import Done, Out, run_command

PlotOpt = Annotated[Path | None, typer.Option(
        "--plot", help="Folder for alpha_layout.png (fig. 3.8), compensation_<id>.png (fig. "
                       "3.7/3.9) and the run's results.npz + options.yaml.", metavar="DIR",
        rich_help_panel=OUTPUT)]

ExportLabOpt = Annotated[Path | None, typer.Option(
        "--export-lab", help="Also write the lab runtime's temperature_calibration.yaml "
                             "(5 x 19, ff mf rf lf th) into this folder.", metavar="DIR",
        rich_help_panel=OUTPUT)]

SensorOpt = Annotated[list[str] | None, typer.Option(
        "--sensor", help="Only these sensor ids (default all).", metavar="ID",
        rich_help_panel=METHOD)]

EachOpt = Annotated[bool, typer.Option(
        "--each", help="Each RECORDING is its own cold start of this hand (a folder: every "
                       "recording in it): one fit over all of them, an intercept each.",
        metavar="", rich_help_panel=METHOD)]

MinTdcRangeOpt = Annotated[float, typer.Option(
        "--min-tdc-range", help="Refuse when idle tdc changes less than this (counts).",
        metavar="FLOAT", rich_help_panel=METHOD)]


def _fit(recordings: list[Path] | None, reading: ReadingOptions, opts: TemperatureOptions,
         output: Path, each: bool) -> Done:
    """The calibration the fit merges into, the cold start(s) read (``--each`` or a folder of
    them: several cold starts of one hand, fitted together), the fit and its provenance."""
    from biotac_calib.calibration import Calibration, load_calibration, make_provenance
    from biotac_calib.fit.temperature_fit import fit_temperature_job
    from biotac_calib.ingest.quality import quality_notes
    from biotac_calib.options import options_dict
    from biotac_calib_cli._batch import batch_items

    base = load_calibration(output) if output.exists() else Calibration()
    items = batch_items(list(recordings or []), each)
    recs = [read(recordings, reading, default="coldstart")] if items is None else [
        read([p], reading) for p in items]
    fit = fit_temperature_job(recs, opts)
    prov = make_provenance(command_line=command_line(),
                           inputs=[s.path for rec in recs for s in rec.sources],
                           time_window_ns=fit.time_window_ns, options={
                               **options_dict(opts), "input": reading.input_entry()})
    notes = [n for rec in recs for n in quality_notes(rec, opts.sensors, wrench=False)]
    if len(recs) > 1:
        notes.append(f"{len(recs)} cold starts fitted together: one alpha per electrode, one "
                     "intercept per recording")
    return Done(fit, notes, base=base, provenance=prov)


@app.command("fit-temperature", short_help="Fit the temperature coefficients alpha (eq. 3.6) on "
             "an idle cold start.", epilog=examples(
                 "biotac-calib fit-temperature coldstart.bag -o calibration.yaml --plot plots/",
                 "biotac-calib fit-temperature hand/ --sensor ff --export-lab lab/"))
@options_file("temperature")
@reading_options(wrench=False)
def fit_temperature_cmd(
    reading: ReadingOptions,
    recordings: RecordingArg = None,
    output: OutputCalibrationOpt = Path("calibration.yaml"),
    plot: PlotOpt = None,
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
    export_lab: ExportLabOpt = None,
    sensor: SensorOpt = None,
    min_tdc_range: MinTdcRangeOpt = TemperatureOptions.min_tdc_range,
    each: EachOpt = False,
) -> None:
    """Fit alpha_i per sensor and electrode (e' = e - tdc * alpha, eq. 3.6) on idle samples.

    alpha is the least-squares slope of each electrode against tdc over the samples the
    normalization state machine sees as idle (contacts and a guard around them dropped).
    Writes sensors.<id>.temperature.alpha and the provenance to the calibration.
    """
    from biotac_calib.outputs import write_temperature_outputs

    opts = options(TemperatureOptions, given_by={"sensors": "sensor"},
                   sensors=tuple(sensor) if sensor else None, min_tdc_range=min_tdc_range)
    run_command(
        lambda: _fit(recordings, reading, opts, output, each),
        lambda d, out: write_temperature_outputs(
            d.run, calibration=out["-o"], base=d.base, provenance=d.provenance,
            lab=out["--export-lab"], plots=out["--plot"]),
        [Out("-o", output, "calibration.yaml", update=True), Out("--export-lab", export_lab),
         Out("--plot", plot, run="temperature")],
        inputs=[recordings], force=force, json_out=json_out, doc=lambda d, f, s: d.run.json_summary())
