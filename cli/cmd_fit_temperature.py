"""``biotac-calib fit-temperature``: alpha of eq. 3.6 from an idle cold start (thesis 3.2.1)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import TemperatureOptions
from biotac_calib_cli._app import (
    METHOD,
    OUTPUT,
    JsonOpt,
    MsgDirOpt,
    RecordingArg,
    RunForceOpt,
    TactileTopicOpt,
    TimeSourceOpt,
    app,
    command_line,
    examples,
    info,
    options,
    print_notes,
    read,
    reading_options,
)

OutputOpt = Annotated[Path, typer.Option(
        "-o", "--output", help="Calibration file to write or update (other sections are kept).",
        metavar="FILE", rich_help_panel=OUTPUT)]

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

MinTdcRangeOpt = Annotated[float, typer.Option(
        "--min-tdc-range", help="Refuse when idle tdc changes less than this (counts).",
        metavar="FLOAT", rich_help_panel=METHOD)]


@app.command("fit-temperature", short_help="Fit the temperature coefficients alpha (eq. 3.6) on "
             "an idle cold start.", epilog=examples(
                 "biotac-calib fit-temperature coldstart.bag -o calibration.yaml --plot plots/",
                 "biotac-calib fit-temperature hand/ --sensor ff --export-lab lab/"))
def fit_temperature_cmd(
    recordings: RecordingArg = None,
    output: OutputOpt = Path("calibration.yaml"),
    plot: PlotOpt = None,
    json_out: JsonOpt = False,
    force: RunForceOpt = False,
    export_lab: ExportLabOpt = None,
    sensor: SensorOpt = None,
    min_tdc_range: MinTdcRangeOpt = TemperatureOptions.min_tdc_range,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
) -> None:
    """Fit alpha_i per sensor and electrode (e' = e - tdc * alpha, eq. 3.6) on idle samples.

    alpha is the least-squares slope of each electrode against tdc over the samples the
    normalization state machine sees as idle (contacts and a guard around them dropped).
    Writes sensors.<id>.temperature.alpha and the provenance to the calibration.
    """
    from biotac_calib.calibration import Calibration, load_calibration, make_provenance
    from biotac_calib.core.files import StagedOutputs, check_targets
    from biotac_calib.fit.temperature_fit import fit_temperature_job
    from biotac_calib.ingest.quality import quality_notes
    from biotac_calib.options import options_dict
    from biotac_calib.outputs import write_temperature_outputs

    opts = options(TemperatureOptions, sensors=tuple(sensor) if sensor else None,
                   min_tdc_range=min_tdc_range)
    check_targets(("-o", output, "calibration.yaml"), ("--export-lab", export_lab, None),
                  ("--plot", plot, None), inputs=[recordings],
                  runs={"--plot": "temperature"}, force=force)
    base = load_calibration(output) if output.exists() else Calibration()
    rec = read(recordings, msg_dir=msg_dir, time_source=time_source, tactile_topic=tactile_topic,
               default="coldstart")
    fit = fit_temperature_job(rec, opts)
    print_notes(quality_notes(rec, opts.sensors, wrench=False))
    prov = make_provenance(command_line=command_line(), inputs=[s.path for s in rec.sources],
                           time_window_ns=fit.time_window_ns, options={
                               **options_dict(opts), "input": reading_options(
                                   msg_dir=msg_dir, time_source=time_source,
                                   tactile_topic=tactile_topic)})
    with StagedOutputs() as staged:
        written = write_temperature_outputs(
            fit, calibration=staged.file(output, option="-o", example="calibration.yaml",
                                         copy_existing=True),
            base=base, provenance=prov, lab=staged.folder_or_none(export_lab, option="--export-lab"),
            plots=staged.folder_or_none(plot, option="--plot"))
        files = staged.commit_all(written.files)
    print_notes(written.notes)
    if json_out:
        print(json.dumps(fit.json_summary(), indent=2, sort_keys=True))
        info(f"wrote: {', '.join(map(str, files))}")
        return
    print("\n".join(fit.summary_lines()))
    print(f"wrote: {', '.join(map(str, files))}")
