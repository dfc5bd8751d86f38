"""Writers: put a job's result into files, the same way for its command and for ``report``.

Each writer takes a result object (never the recordings) and the places to write, which the
command gives as staged paths (``biotac_calib.core.files.StagedOutputs``) so that a failed run
leaves nothing half-written. Writers return a ``Written``: the files, and notes worth telling
the user (the CLI prints them).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd

    from biotac_calib.calibration import Calibration
    from biotac_calib.core.results import Result
    from biotac_calib.fit.temperature_fit import TemperatureFit
    from biotac_calib.jobs.replay_job import ReplayRun
    from biotac_calib.jobs.sweep_exponent_job import SweepRun
    from biotac_calib.pipeline.replay import ReplayResult


@dataclass
class Written:
    """Files a writer wrote (in writing order) and notes for the user."""

    files: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def extend(self, other: Written) -> None:
        self.files += other.files
        self.notes += other.notes


def _calibration(base: Calibration | None) -> Calibration:
    from biotac_calib.calibration import Calibration

    return base if base is not None else Calibration()


def with_sections(result: Result, base: Calibration | None = None) -> Calibration:
    """``base`` (or an empty calibration) with every section of ``result``
    (``calibration_sections``); its other sections are kept."""
    cal = _calibration(base)
    for sid, sections in result.calibration_sections().items():
        for name, value in sections.items():
            cal = cal.with_section(sid, name, value)
    return cal


def temperature_calibration(fit: TemperatureFit, base: Calibration | None = None) -> Calibration:
    """``base`` with the temperature section of every fitted sensor."""
    return with_sections(fit, base)


def write_lab_temperature(calibration_file: Path, folder: Path) -> Written:
    """The lab runtime's ``temperature_calibration.yaml`` from a written calibration file."""
    from biotac_calib.calibration import export_lab_temperature, lab_prefix, load_calibration

    cal = load_calibration(calibration_file)
    path, zeros = export_lab_temperature(cal, folder, prefix=lab_prefix(cal))
    notes = ([f"{path.name}: no fit for {', '.join(zeros)}; their rows are zeros (no "
              "compensation)"] if zeros else [])
    return Written([path], notes)


def write_temperature_outputs(
    fit: TemperatureFit,
    *,
    calibration: Path,
    provenance: Mapping[str, Any],
    base: Calibration | None = None,
    lab: Path | None = None,
    plots: Path | None = None,
) -> Written:
    """The calibration file (merged into the one at ``calibration``), the lab file, and the
    figures (figs. 3.7-3.9) with the run's ``results.npz`` / ``options.yaml`` in ``plots``."""
    from biotac_calib.calibration import lab_prefix, save_calibration

    cal = temperature_calibration(fit, base)
    if lab is not None:
        lab_prefix(cal)  # refuses before anything is written
    save_calibration(cal, calibration, provenance=provenance)
    out = Written([calibration])
    if lab is not None:
        out.extend(write_lab_temperature(calibration, lab))
    if plots is not None:
        from biotac_calib.plots.temperature_figures import plot_temperature_fit

        out.files += plot_temperature_fit(fit, plots)
        out.files += fit.save(plots)
    return out


def write_sweep_outputs(
    run: SweepRun,
    folder: Path,
    *,
    calibration: Path | None = None,
    provenance: Mapping[str, Any] | None = None,
    base: Calibration | None = None,
    plots: Path | None = None,
) -> Written:
    """``sweep.csv``, ``presses.csv``, ``results.npz`` and ``options.yaml`` into ``folder``;
    the contact section into ``calibration`` (merged) when given; figs. 3.18-3.20 into
    ``plots`` when given."""
    from biotac_calib.core.files import atomic_write_text

    folder.mkdir(parents=True, exist_ok=True)
    out = Written()
    for name, text in (("sweep.csv", run.result.csv_text()), ("presses.csv", run.presses_csv)):
        atomic_write_text(folder / name, text)
        out.files.append(folder / name)
    out.files += run.save(folder)
    if calibration is not None:
        from biotac_calib.calibration import save_calibration

        save_calibration(with_sections(run, base), calibration, provenance=provenance or {})
        out.files.append(calibration)
    if plots is not None:
        from biotac_calib.plots.contact_figures import plot_sweep

        out.files += list(plot_sweep(run, plots).values())
    return out


def _columns(sid: str, r: ReplayResult, stages: tuple[str, ...], t0_ns: int,
             k_max: int) -> dict[str, Any]:
    """One sensor's rows: sensor, times, state, and the chosen stages' channels.

    Electrode columns run to ``k_max`` (NaN beyond the sensor's own count) so every sensor
    has the same columns.
    """
    import numpy as np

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
    # float32: counts to 4095 and their EMA hold 7 significant digits, half the bytes of float64
    dtype = np.float32
    for stage in stages:
        e, p, t = blocks[stage]
        for i in range(k_max):
            cols[f"{stage}_e{i + 1}"] = np.asarray(e[:, i], dtype) if i < k else dtype(np.nan)
        if p is not None:
            cols[f"{stage}_pdc"] = np.asarray(p, dtype)
        if t is not None:
            cols[f"{stage}_tdc"] = np.asarray(t, dtype)
    for name, value in cols.items():
        if np.ndim(value) == 0:
            cols[name] = np.full(n, value, dtype)
    return cols


def _frame(sid: str, r: ReplayResult, stages: tuple[str, ...], t0_ns: int,
           k_max: int) -> pd.DataFrame:
    import pandas as pd

    return pd.DataFrame(_columns(sid, r, stages, t0_ns, k_max))


def write_replay_table(run: ReplayRun, path: Path) -> Path:
    """Every chosen stage per sensor sample, as parquet or CSV (by suffix), sensor by sensor
    (bounded memory), atomically."""
    from biotac_calib.core.files import atomic_path

    results, stages, t0_ns = run.results, run.options.stages, run.t0_ns
    k_max = max(r.raw_electrodes.shape[1] for r in results.values())
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".csv":
            with tmp.open("w", encoding="utf-8", newline="") as fh:
                for i, (sid, r) in enumerate(results.items()):
                    _frame(sid, r, stages, t0_ns, k_max).to_csv(
                        fh, index=False, header=i == 0, float_format="%.9g")
            return path
        import numpy as np
        import pyarrow as pa
        import pyarrow.parquet as pq

        writer = None
        try:
            for sid, r in results.items():
                cols = _columns(sid, r, stages, t0_ns, k_max)
                # the sensor id as a dictionary column: one string per file, not per row
                cols["sensor"] = pa.DictionaryArray.from_arrays(
                    pa.array(np.zeros(len(r), np.int32)), pa.array([sid]))
                table = pa.table(cols)
                if writer is None:
                    # dictionaries only where values repeat: on float channels they cost more
                    # than they save (5.2 bytes a float32 value, measured)
                    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
                    writer = pq.ParquetWriter(str(tmp), table.schema, compression="zstd",
                                              compression_level=1,
                                              use_dictionary=["sensor"],
                                              use_byte_stream_split=floats)
                writer.write_table(table)
        finally:
            if writer is not None:
                writer.close()
    return path


def write_replay_outputs(run: ReplayRun, *, table: Path | None = None,
                         plots: Path | None = None, calibration: Calibration | None = None
                         ) -> Written:
    """The stage table (needs the run's full results; ``.mcap``: the processed signals as ROS 2
    messages, ``outputs.replay_mcap``, with ``calibration``'s force estimates) and, in
    ``plots``, ``replay_<id>.png`` with the run's ``results.npz`` / ``options.yaml``."""
    out = Written()
    if table is not None and table.suffix.lower() == ".mcap":
        from biotac_calib.outputs.replay_mcap import write_replay_mcap

        out.files.append(write_replay_mcap(run, table, calibration))
    elif table is not None:
        out.files.append(write_replay_table(run, table))
    if plots is not None:
        from biotac_calib.plots.pipeline_figures import plot_replays

        out.files += plot_replays(run, plots)
        out.files += run.save(plots)
    return out
