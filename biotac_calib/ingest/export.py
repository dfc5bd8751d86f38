"""Export a recording's BioTac streams as one tidy table (CSV or Parquet)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from biotac_calib.core import units
from biotac_calib.core.errors import UsageError
from biotac_calib.core.files import atomic_path
from biotac_calib.ingest.recording import Recording

CSV_FLOAT_FORMAT = "%.6f"


def table_format(path: Path) -> str:
    """``csv`` or ``parquet`` from the output suffix; UsageError otherwise."""
    suffix = path.suffix.lower()
    if suffix in (".csv", ".parquet"):
        return suffix[1:]
    raise UsageError(f"-o {path}: the output must end in .csv or .parquet")


def recording_table(rec: Recording, *, units_columns: bool = False) -> Any:
    """One row per sample and sensor: t_ns, t_s, sensor, e1..eN, pdc, tdc, tac, pac0, pac1.

    With ``units_columns``: ``pdc_kpa`` (eq. 3.2, tared on the sensor's first sample),
    ``tdc_c`` (eq. 3.4), ``tac_c_per_s`` (eq. 3.5) and ``e<i>_kohm`` (eq. 3.1).
    Rows are sorted by time, then by sensor order.
    """
    import pandas as pd

    start = rec.start_ns
    frames = []
    n_e = max((s.n_electrodes for s in rec.sensors.values()), default=19)
    for order, stream in enumerate(rec.sensors.values()):
        cols: dict[str, Any] = {
            "t_ns": stream.t_ns,
            "t_s": (stream.t_ns - start) / 1e9,
            "sensor": np.full(len(stream), stream.id, dtype=object),
            "_order": np.full(len(stream), order),
        }
        for i in range(n_e):
            # A 19-electrode BioTac beside a 24-electrode SP has no e20..e24: NaN, not a count.
            cols[f"e{i + 1}"] = (stream.electrodes[:, i] if i < stream.n_electrodes
                                 else np.full(len(stream), np.nan))
        for name in ("pdc", "tdc", "tac", "pac0", "pac1"):
            cols[name] = getattr(stream, name)
        if units_columns:
            cols["pdc_kpa"] = units.pdc_kpa(stream.pdc, stream.pdc[0] if len(stream) else 0)
            cols["tdc_c"] = units.tdc_celsius(stream.tdc)
            cols["tac_c_per_s"] = units.tac_celsius_per_s(stream.tac)
            for i in range(stream.n_electrodes):
                cols[f"e{i + 1}_kohm"] = units.electrode_impedance_ohm(stream.electrodes[:, i]) / 1000.0
        frames.append(pd.DataFrame(cols))
    if not frames:
        return pd.DataFrame()
    table = pd.concat(frames, ignore_index=True)
    table = table.sort_values(["t_ns", "_order"], kind="stable").drop(columns="_order")
    return table.reset_index(drop=True)


def export_table(rec: Recording, path: Path, *, units: bool = False, fmt: str | None = None) -> int:
    """Write ``recording_table(rec)`` to ``path`` atomically; returns the row count."""
    fmt = fmt or table_format(path)
    table = recording_table(rec, units_columns=units)
    with atomic_path(path) as tmp:
        if fmt == "csv":
            table.to_csv(tmp, index=False, float_format=CSV_FLOAT_FORMAT)
        else:
            table.to_parquet(tmp, index=False)
    return len(table)
