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
    streams = list(rec.sensors.values())
    if not streams:
        return pd.DataFrame()
    n_e = max(s.n_electrodes for s in streams)
    parts: dict[str, list[Any]] = {}

    def add(name: str, value: Any) -> None:
        parts.setdefault(name, []).append(value)

    for stream in streams:
        n = len(stream)
        add("t_ns", stream.t_ns)
        for i in range(n_e):
            # A 19-electrode BioTac beside a 24-electrode SP has no e20..e24: NaN, not a count.
            add(f"e{i + 1}", stream.electrodes[:, i] if i < stream.n_electrodes
                else np.full(n, np.nan))
        for name in ("pdc", "tdc", "tac", "pac0", "pac1"):
            add(name, getattr(stream, name))
        if units_columns:
            add("pdc_kpa", units.pdc_kpa(stream.pdc, stream.pdc[0] if n else 0))
            add("tdc_c", units.tdc_celsius(stream.tdc))
            add("tac_c_per_s", units.tac_celsius_per_s(stream.tac))
            for i in range(n_e):
                add(f"e{i + 1}_kohm", units.electrode_impedance_ohm(stream.electrodes[:, i]) / 1000.0
                    if i < stream.n_electrodes else np.full(n, np.nan))
    # by time, then by sensor order. The sensors of one BiotacAll topic share their (rising)
    # stamps: then the rows interleave sensor by sensor (one stack per column); else (repeated
    # stamps, sensors of several topics) one stable sort
    first = parts["t_ns"][0]
    same = bool(np.all(np.diff(first) > 0)) and all(
        np.array_equal(first, t) for t in parts["t_ns"][1:])

    def merged(values: list[Any]) -> Any:
        return np.stack(values, axis=1).reshape(-1) if same else np.concatenate(values)[order]

    order_of = [np.full(len(s), k, np.int64) for k, s in enumerate(streams)]
    order = None if same else np.lexsort((np.concatenate(order_of),
                                          np.concatenate(parts["t_ns"])))
    t_ns = merged(parts["t_ns"])
    cols: dict[str, Any] = {"t_ns": t_ns, "t_s": (t_ns - start) / 1e9,
                            # one string per sensor, not per row (a fifth of a parquet write)
                            "sensor": pd.Categorical.from_codes(
                                merged(order_of), pd.Index([s.id for s in streams]))}
    for name, values in parts.items():
        if name != "t_ns":
            cols[name] = merged(values)
    names = ["t_ns", "t_s", "sensor", *[f"e{i + 1}" for i in range(n_e)], "pdc", "tdc", "tac",
             "pac0", "pac1"]
    if units_columns:
        names += ["pdc_kpa", "tdc_c", "tac_c_per_s"] + [f"e{i + 1}_kohm" for i in range(n_e)]
    return pd.DataFrame({k: cols[k] for k in names})


def export_table(rec: Recording, path: Path, *, units: bool = False, fmt: str | None = None) -> int:
    """Write ``recording_table(rec)`` to ``path`` atomically; returns the row count."""
    fmt = fmt or table_format(path)
    table = recording_table(rec, units_columns=units)
    with atomic_path(path) as tmp:
        if fmt == "csv":
            table.to_csv(tmp, index=False, float_format=CSV_FLOAT_FORMAT)
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            # pyarrow directly: pandas' to_parquet adds a third to the write of an hour
            pq.write_table(pa.Table.from_pandas(table, preserve_index=False), tmp)
    return len(table)
