"""``biotac-calib replay``: the preprocessing pipeline of thesis fig. 3.6, offline."""

from __future__ import annotations

import json
import math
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
    import pandas as pd

    from biotac_calib.pipeline.replay import ReplayResult

STAGES = ("raw", "temperature", "filtered", "normalized", "calibrated")
DEFAULT_OUTPUT = Path("reports") / "replay.parquet"


def _frame(sid: str, r: ReplayResult, stages: list[str], t0_ns: int, k_max: int) -> pd.DataFrame:
    """One sensor's rows: sensor, times, state, and the chosen stages' channels.

    Electrode columns run to ``k_max`` (NaN beyond the sensor's own count) so every sensor
    has the same columns.
    """
    import numpy as np
    import pandas as pd

    n, k = len(r), r.raw_electrodes.shape[1]
    cols: dict[str, Any] = {
        "sensor": np.full(n, sid, dtype=object),
        "t_ns": r.t_ns,
        "t_s": (r.t_ns - t0_ns) / 1e9,
        "contact": r.contact,
        "offset_reset": np.isin(np.arange(n), r.offset_reset_indices),
    }
    blocks: dict[str, tuple[Any, Any, Any]] = {
        "raw": (r.raw_electrodes, r.raw_pdc, r.raw_tdc),
        "temperature": (r.temp_electrodes, None, None),
        "filtered": (r.filtered_electrodes, r.filtered_pdc, r.filtered_tdc),
        "normalized": (r.normalized_electrodes, r.normalized_pdc, None),
        "calibrated": (r.calibrated_electrodes, r.calibrated_pdc, None),
    }
    for stage in stages:
        e, p, t = blocks[stage]
        for i in range(k_max):
            cols[f"{stage}_e{i + 1}"] = np.asarray(e[:, i], np.float64) if i < k else np.nan
        if p is not None:
            cols[f"{stage}_pdc"] = np.asarray(p, np.float64)
        if t is not None:
            cols[f"{stage}_tdc"] = np.asarray(t, np.float64)
    return pd.DataFrame(cols)


def _write_table(path: Path, results: dict[str, ReplayResult], stages: list[str],
                 t0_ns: int) -> None:
    """Write the rows sensor by sensor (bounded memory), atomically, as parquet or CSV."""
    from biotac_calib.files import atomic_path

    k_max = max(r.raw_electrodes.shape[1] for r in results.values())
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".csv":
            with tmp.open("w", encoding="utf-8", newline="") as fh:
                for i, (sid, r) in enumerate(results.items()):
                    _frame(sid, r, stages, t0_ns, k_max).to_csv(
                        fh, index=False, header=i == 0, float_format="%.9g")
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        writer = None
        try:
            for sid, r in results.items():
                table = pa.Table.from_pandas(_frame(sid, r, stages, t0_ns, k_max),
                                             preserve_index=False)
                if writer is None:
                    writer = pq.ParquetWriter(str(tmp), table.schema)
                writer.write_table(table)
        finally:
            if writer is not None:
                writer.close()


def _summary(results: dict[str, ReplayResult], t0_ns: int) -> dict[str, Any]:
    import numpy as np

    from biotac_calib.pipeline.replay import contact_intervals

    sensors: dict[str, Any] = {}
    for sid, r in results.items():
        t = (r.t_ns - t0_ns) / 1e9
        iv = contact_intervals(r)
        idle = r.normalized_pdc[~r.contact]
        sensors[sid] = {
            "contacts_s": [[round(float(t[a]), 6), round(float(t[b - 1]), 6)] for a, b in iv],
            "offset_resets": int(r.offset_reset_indices.size),
            "idle_pdc_median": round(float(np.median(idle)), 6) if idle.size else None,
        }
    return {"sensors": sensors}


@app.command("replay")
def replay_cmd(
    recordings: RecordingArg = None,
    calibration: Annotated[Path | None, typer.Option(
        "--calibration", help="Calibration file with temperature alphas (without: the "
                              "temperature stage passes the data through).")] = None,
    output: Annotated[Path, typer.Option(
        "-o", "--output", help="Output table, .parquet or .csv.")] = DEFAULT_OUTPUT,
    stage: Annotated[list[str] | None, typer.Option(
        "--stage", help=f"Stage(s) to write: {', '.join(STAGES)} (default all).")] = None,
    plot: Annotated[Path | None, typer.Option(
        "--plot", help="Folder for replay_<sensor>.png (raw vs. filtered and normalized, "
                       "contacts shaded).")] = None,
    json_out: Annotated[bool, typer.Option(
        "--json", help="Print contacts, offset resets and idle pdc per sensor as JSON.")] = False,
    sensor: Annotated[list[str] | None, typer.Option(
        "--sensor", help="Only these sensor ids (default all).")] = None,
    ema_alpha: Annotated[float, typer.Option("--ema-alpha", help="EMA weight (eq. 3.7).")] = 0.5,
    skip: Annotated[int, typer.Option("--skip", help="Samples between history pushes.")] = 25,
    history: Annotated[int, typer.Option("--history", help="pdc values in the history.")] = 5,
    pdc_threshold: Annotated[float, typer.Option(
        "--pdc-threshold", help="History mean must be below this (counts).")] = 5.0,
    electrode_threshold: Annotated[float, typer.Option(
        "--electrode-threshold", help="Tared electrode range must be below this (counts).")] = 15.0,
    reset_at: Annotated[list[float] | None, typer.Option(
        "--reset-at", help="Manual offset reset at this time (s from the recording start); "
                           "repeatable.")] = None,
    msg_dir: MsgDirOpt = None,
    time_source: TimeSourceOpt = "header",
    tactile_topic: TactileTopicOpt = None,
) -> None:
    """Replay temperature subtraction, EMA filter, normalization and calibration stage.

    Writes every chosen stage per sensor sample to OUT (.parquet or .csv), with the
    normalization state (contact) and the offset resets.
    """
    from biotac_calib.errors import UsageError
    from biotac_calib.pipeline import PipelineConfig, replay_all

    suffix = output.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise UsageError(f"-o {output}: the output must end in .parquet or .csv")
    check_file_target(output, option="-o", example="replay.parquet")
    if plot is not None:
        check_folder_target(plot, option="--plot")
    stages = list(dict.fromkeys(stage or STAGES))
    bad = [s for s in stages if s not in STAGES]
    if bad:
        raise UsageError(f"unknown --stage {', '.join(bad)}; choose from {', '.join(STAGES)}")
    check_positive(ema_alpha=ema_alpha, pdc_threshold=pdc_threshold,
                   electrode_threshold=electrode_threshold)
    bad_times = [s for s in reset_at or [] if not math.isfinite(s)]
    if bad_times:
        raise UsageError(f"--reset-at {bad_times[0]:g}: give a time in seconds from the "
                         "recording start")
    config = PipelineConfig(ema_alpha=ema_alpha, skip=skip, history=history,
                            pdc_threshold=pdc_threshold, electrode_threshold=electrode_threshold)
    cal = None
    if calibration is not None:
        from biotac_calib.calibration import load_calibration

        cal = load_calibration(calibration)

    rec = read(recordings, msg_dir=msg_dir, time_source=time_source,
               tactile_topic=tactile_topic, default="coldstart")
    ids = list(sensor) if sensor else list(rec.sensors)
    streams = {sid: rec.sensor(sid) for sid in ids}
    if not streams:
        raise UsageError("the recording has no plugged-in BioTac sensor to replay")
    t0 = int(rec.start_ns)
    if reset_at:
        lasts = [int(s.t_ns[-1]) for s in rec.sensors.values() if len(s)]
        if rec.wrench is not None and len(rec.wrench):
            lasts.append(int(rec.wrench.t_ns[-1]))
        lasts += [int(t.t_ns[-1]) for t in rec.tags.values() if len(t)]
        duration_s = (max(lasts, default=t0) - t0) / 1e9
        outside = [s for s in reset_at if not 0.0 <= s <= duration_s]
        if outside:
            raise UsageError(
                f"--reset-at {outside[0]:g}: outside the recording (0 .. {duration_s:.3f} s "
                "from its start); give a time in that span"
            )
        config = PipelineConfig(
            ema_alpha=ema_alpha, skip=skip, history=history, pdc_threshold=pdc_threshold,
            electrode_threshold=electrode_threshold,
            manual_resets_ns=tuple(t0 + round(s * 1e9) for s in reset_at),
        )
    alphas: dict[str, Any] = {}
    if cal is not None:
        from biotac_calib.calibration import alphas_for_sensors

        alphas = alphas_for_sensors(cal, ids, source=str(calibration))
        missing = [sid for sid, a in alphas.items() if a is None]
        if missing:
            info(f"no temperature alpha for {', '.join(missing)} in {calibration}: their "
                 "temperature stage passes the data through")
        for sid, a in alphas.items():
            if a is not None and a.shape[0] != streams[sid].n_electrodes:
                from biotac_calib.errors import CalibrationFileError

                raise CalibrationFileError(
                    f"{calibration}: sensor {sid} has {a.shape[0]} alphas but the recording "
                    f"has {streams[sid].n_electrodes} electrodes; fit this sensor again"
                )
    else:
        info("no --calibration: the temperature stage passes the data through "
             "(run fit-temperature for the alphas)")
    results = replay_all(streams, alphas=alphas, config=config)
    summary = _summary(results, t0)

    # ---- outputs: staged beside the targets, moved into place only when all are written
    with StagedOutputs() as staged:
        _write_table(staged.file(output, option="-o", example="replay.parquet"), results,
                     stages, t0)
        written = [str(output)]
        if plot is not None:
            from biotac_calib.plots.pipeline import plot_replays

            plot_dir = staged.folder(plot, option="--plot")
            written += [str(staged.final(p)) for p in plot_replays(results, plot_dir, t0_ns=t0)]
        staged.commit()
    if json_out:
        print(json.dumps(summary, indent=2, sort_keys=True))
        info(f"wrote: {', '.join(written)}")
        return
    for sid, s in summary["sensors"].items():
        med = s["idle_pdc_median"]
        print(f"{sid}: {len(s['contacts_s'])} contact(s), {s['offset_resets']} offset reset(s), "
              f"idle pdc median {'n/a' if med is None else f'{med:.2f}'} counts")
        for a, b in s["contacts_s"]:
            print(f"    contact {a:9.3f} s .. {b:9.3f} s")
    print(f"wrote: {', '.join(written)}")
