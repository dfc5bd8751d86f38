"""Run folders: what a job leaves so its figures and reports redraw without the recordings.

A run folder holds ``results.npz`` (every array behind the job's figures and tables, plus a
``meta`` entry of plain JSON data) and ``options.yaml`` (the job's kind, the tool version and
the resolved options, every default included), after mrcal's model files and evo's result
files. Both are written deterministically: the same result gives the same bytes (zip entries
carry a fixed date, keys are sorted, floats of the YAML have fixed precision).

Result classes implement ``to_arrays() -> (arrays, meta)`` and ``from_arrays(arrays, meta)``
and use ``save_run`` / ``load_run``; options classes are frozen dataclasses of plain fields,
written with ``options_dict`` and read back with ``options_from_dict``.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from biotac_calib.errors import OptionError, RecordingError

RESULTS_FILE = "results.npz"
OPTIONS_FILE = "options.yaml"
_META_KEY = "meta"
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)

FIGURE_POINTS = 20_000
"""Samples a time-series figure draws per line at most (longer series are thinned by a
constant stride); results keep their traces at this size."""

OptionsT = TypeVar("OptionsT")


# ---------------------------------------------------------------------------------------------
# options


def check_positive(**values: float) -> None:
    """``OptionError`` for a value that is NaN, infinite or <= 0 (named by its parameter)."""
    for name, x in values.items():
        if not isinstance(x, (int, float)) or not math.isfinite(x) or x <= 0:
            raise OptionError(name, f"must be a finite number > 0, not {x:g}")


def check_int_at_least(name: str, value: int, low: int) -> None:
    """``OptionError`` unless ``value`` is an integer >= ``low``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise OptionError(name, f"must be an integer >= {low}, not {value}")


def options_dict(options: Any) -> dict[str, Any]:
    """A frozen options dataclass as plain data (tuples as lists, nested options as mappings)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(options):
        out[f.name] = _plain_option(getattr(options, f.name))
    return out


def _plain_option(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return options_dict(value)
    if isinstance(value, (tuple, list)):
        return [_plain_option(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def options_from_dict(cls: type[OptionsT], data: Mapping[str, Any]) -> OptionsT:
    """Build ``cls`` from ``options_dict`` output; unknown keys are refused, lists become tuples.

    Raises:
        OptionError: An unknown key, or a value the options class refuses.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise OptionError(unknown[0], f"is not an option of {cls.__name__}")
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        kwargs[name] = tuple(value) if isinstance(value, list) else value
    return cls(**kwargs)


# ---------------------------------------------------------------------------------------------
# results.npz + options.yaml


def _write_npz(path: Path, arrays: Mapping[str, npt.ArrayLike]) -> None:
    """``np.savez_compressed`` with fixed zip dates and sorted entries (same data, same bytes)."""
    from biotac_calib.files import atomic_path

    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for key in sorted(arrays):
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asarray(arrays[key]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue())


def save_run(
    folder: str | Path,
    *,
    kind: str,
    arrays: Mapping[str, npt.ArrayLike],
    meta: Mapping[str, Any],
    options: Mapping[str, Any],
) -> list[Path]:
    """Write ``results.npz`` and ``options.yaml`` of a run into ``folder`` (created).

    Args:
        folder: The run folder.
        kind: The result class's name for the files (``temperature``, ``sweep``, ...).
        arrays: Named arrays (no object arrays).
        meta: Plain JSON data (numbers, strings, lists, mappings) stored beside the arrays.
        options: The resolved options (``options_dict`` output, possibly nested).

    Returns:
        The two files written.
    """
    from biotac_calib import __version__
    from biotac_calib.files import atomic_write_text
    from biotac_calib.yamlio import dump_yaml

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    if _META_KEY in arrays:
        raise ValueError(f"array name {_META_KEY!r} is reserved")
    payload = dict(arrays)
    payload[_META_KEY] = np.array(json.dumps({"kind": kind, **meta}, sort_keys=True,
                                             allow_nan=True))
    _write_npz(out / RESULTS_FILE, payload)
    doc = {"kind": kind, "tool": "biotac-calib", "version": __version__, "options": options}
    atomic_write_text(out / OPTIONS_FILE, "# resolved options of a biotac-calib run\n"
                      + dump_yaml(doc, float_digits=9))
    return [out / RESULTS_FILE, out / OPTIONS_FILE]


def load_run(folder: str | Path, *, kind: str) -> tuple[dict[str, np.ndarray], dict[str, Any],
                                                          dict[str, Any]]:
    """Read a run folder written by ``save_run``: (arrays, meta, options).

    Raises:
        RecordingError: Missing or unreadable files, or a run of another kind.
    """
    import yaml

    base = Path(folder)
    npz, opts = base / RESULTS_FILE, base / OPTIONS_FILE
    for p in (npz, opts):
        if not p.is_file():
            raise RecordingError(f"{p} does not exist; give a run folder a biotac-calib "
                                 "command wrote")
    try:
        with np.load(npz, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        options_doc = yaml.safe_load(opts.read_text(encoding="utf-8")) or {}
    except (OSError, ValueError, zipfile.BadZipFile, yaml.YAMLError) as exc:
        raise RecordingError(f"cannot read the run in {base}: {exc}") from None
    meta = json.loads(str(arrays.pop(_META_KEY, np.array("{}"))))
    found = meta.get("kind")
    if found != kind:
        raise RecordingError(f"{base} holds a {found!r} run, not {kind!r}; give the folder of "
                             f"a {kind} run")
    return arrays, meta, dict(options_doc.get("options") or {})


def sub_arrays(arrays: Mapping[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """The entries under ``prefix/``, with the prefix taken off."""
    p = prefix.rstrip("/") + "/"
    return {k[len(p):]: v for k, v in arrays.items() if k.startswith(p)}


def prefixed(arrays: Mapping[str, npt.ArrayLike], prefix: str) -> dict[str, npt.ArrayLike]:
    """The entries of ``arrays`` under ``prefix/``."""
    p = prefix.rstrip("/") + "/"
    return {p + k: v for k, v in arrays.items()}


def thin(n: int, max_points: int) -> slice:
    """A stride that keeps at most ``max_points`` of ``n`` samples, the first one included
    (the thinning the time-series figures draw with)."""
    return slice(None, None, max(1, -(-n // max_points)))
