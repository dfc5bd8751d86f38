"""``biotac-calib fit-temperature``: alpha of eq. 3.6 from an idle cold start (thesis 3.2.1)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from biotac_calib.files import StagedOutputs, check_file_target, check_folder_target
from biotac_calib_cli._app import (
    MsgDirOpt,
    RecordingArg,
    TactileTopicOpt,
    TimeSourceOpt,
    app,
    check_positive,
    info,
    read,
)

if TYPE_CHECKING:
    from biotac_calib.fit.temperature import TemperatureFit

DEFAULT_OUTPUT = Path("calibration.yaml")


def _floats(values: Any, digits: int = 9) -> list[float | None]:
    """JSON-safe floats (NaN -> null) with fixed precision."""
    return [None if not math.isfinite(float(v)) else float(f"{float(v):.{digits}g}")
            for v in values]


def _json(fit: TemperatureFit) -> dict[str, Any]:
    return {"sensors": {
        sid: {
            "alpha": _floats(f.alpha),
            "residual_counts": _floats(f.residual_counts),
            "r2": _floats(f.r2),
            "drift_before_counts": _floats(f.drift_before_counts),
            "drift_after_counts": _floats(f.drift_after_counts),
            "idle_samples": f.n_idle,
            "samples": f.n_samples,
            "tdc_range_counts": f.tdc_range_counts,
        } for sid, f in fit.sensors.items()
    }}


def _lab_prefix(ids: list[str]) -> str | None:
    """Id prefix of a hand's fingers for the lab file (``""`` or ``lh_``), None if no finger."""
    from biotac_calib.calibration import LAB_FINGERS

    for prefix in ("", "lh_"):
        if any(prefix + f in ids for f in LAB_FINGERS):
            return prefix
    return None


@app.command("fit-temperature")
def fit_temperature_cmd(
    recordings: RecordingArg = None,
    output: Annotated[Path, typer.Option(
        "-o", "--output", help="Calibration file to write or update (other sections are "
                               "kept).")] = DEFAULT_OUTPUT,
    plot: Annotated[Path | None, typer.Option(
        "--plot", help="Folder for alpha_layout.png (fig. 3.8) and compensation_<id>.png "
                       "(fig. 3.7/3.9).")] = None,
    json_out: Annotated[bool, typer.Option(
        "--json", help="Print alpha and fit quality per sensor as JSON.")] = False,
    export_lab: Annotated[Path | None, typer.Option(
        "--export-lab", help="Also write the lab runtime's temperature_calibration.yaml "
                             "(5 x 19, ff mf rf lf th) into this folder.")] = None,
    sensor: Annotated[list[str] | None, typer.Option(
        "--sensor", help="Only these sensor ids (default all).")] = None,
    min_tdc_range: Annotated[float, typer.Option(
        "--min-tdc-range", help="Refuse when idle tdc changes less than this (counts).")] = 30.0,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
) -> None:
    """Fit alpha_i per sensor and electrode (e' = e - tdc * alpha, eq. 3.6) on idle samples.

    alpha is the least-squares slope of each electrode against tdc over the samples the
    normalization state machine sees as idle (contacts and a guard around them dropped).
    Writes sensors.<id>.temperature.alpha (19 floats) and the provenance to the calibration.
    """
    from biotac_calib.calibration import (
        Calibration,
        load_calibration,
        make_provenance,
        save_calibration,
    )
    from biotac_calib.errors import CalibrationFileError
    from biotac_calib.fit.temperature import fit_temperature, temperature_section

    check_positive(min_tdc_range=min_tdc_range)
    # Every target is checked before the slow part: an existing output must be a calibration
    # file, the folders must be creatable.
    check_file_target(output, option="-o", example="calibration.yaml")
    if export_lab is not None:
        check_folder_target(export_lab, option="--export-lab")
    if plot is not None:
        check_folder_target(plot, option="--plot")
    cal = load_calibration(output) if output.exists() else Calibration()

    paths = list(recordings or [])
    rec = read(paths, msg_dir=msg_dir, time_source=time_source, tactile_topic=tactile_topic,
               default="coldstart")
    if not paths:
        paths = [s.path for s in rec.sources]
    for sid in sensor or []:
        rec.sensor(sid)  # an unknown id is a usage error naming the ids that exist
    fit = fit_temperature(rec, sensors=sensor, min_tdc_range=min_tdc_range)
    for sid, f in fit.sensors.items():
        cal = cal.with_section(sid, "temperature", temperature_section(f))
    prefix = None
    if export_lab is not None:
        prefix = _lab_prefix([sid for sid in cal.sensors if cal.section(sid, "temperature")])
        if prefix is None:
            raise CalibrationFileError(
                f"--export-lab: no Shadow hand finger (ff mf rf lf th) among the fitted sensors "
                f"({', '.join(fit.sensors)}); the lab file holds one hand's five fingers"
            )
    prov = make_provenance(command_line=["biotac-calib", *sys.argv[1:]], inputs=paths,
                           time_window_ns=fit.time_window_ns)

    # ---- outputs: staged beside the targets, moved into place only when all are written
    with StagedOutputs() as staged:
        cal_path = staged.file(output, option="-o", example="calibration.yaml",
                               copy_existing=True)
        save_calibration(cal, cal_path, provenance=prov)  # merged into the existing file's copy
        written = [str(output)]
        if export_lab is not None:
            from biotac_calib.calibration import export_lab_temperature

            lab_path, zeros = export_lab_temperature(
                load_calibration(cal_path), staged.folder(export_lab, option="--export-lab"),
                prefix=prefix or "")
            written.append(str(staged.final(lab_path)))
            if zeros:
                info(f"{staged.final(lab_path)}: no fit for {', '.join(zeros)}; their rows are "
                     "zeros (no compensation)")
        if plot is not None:
            from biotac_calib.plots.temperature import plot_temperature_fit

            plot_dir = staged.folder(plot, option="--plot")
            written += [str(staged.final(p))
                        for p in plot_temperature_fit(fit, rec.sensors, plot_dir)]
        staged.commit()

    if json_out:
        print(json.dumps(_json(fit), indent=2, sort_keys=True))
        info(f"wrote: {', '.join(written)}")
        return
    import numpy as np

    for sid, f in fit.sensors.items():
        r2 = f.r2[np.isfinite(f.r2)]
        print(f"{sid}: alpha {f.alpha.min():.3f} .. {f.alpha.max():.3f} counts/tdc count, "
              f"residual median {np.median(f.residual_counts):.2f} counts, R^2 min "
              f"{(r2.min() if r2.size else float('nan')):.4f}, drift {np.median(f.drift_before_counts):.1f}"
              f" -> {np.median(f.drift_after_counts):.2f} counts (median), idle "
              f"{f.n_idle}/{f.n_samples} samples, tdc range {f.tdc_range_counts:.0f}")
    print(f"wrote: {', '.join(written)}")
