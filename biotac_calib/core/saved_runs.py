"""Run folders: what a job leaves so its figures and reports redraw without the recordings.

A run folder holds ``results.npz`` (every array behind the job's figures and tables, plus a
``meta`` entry of plain JSON data) and ``options.yaml`` (the job's kind, the tool version and
the resolved options, every default included), after mrcal's model files and evo's result
files. Both are written deterministically: the same result gives the same bytes (zip entries
carry a fixed date, keys are sorted, floats of the YAML have fixed precision).

Result classes are frozen dataclasses with the ``SavedRun`` mixin, whose ``to_arrays`` /
``from_arrays`` are generic over their fields (``core.run_layout``: which entries and meta keys
each kind of field becomes, ``saved_as`` for the exceptions). A class whose layout changes
sets ``FORMAT`` (written as ``meta["format"]``): a run of another format is refused with one
line naming the file and both versions. Options classes are frozen dataclasses of plain
fields, written with ``options_dict`` and read back with ``options_from_dict``.
"""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import OptionError, RecordingError
from biotac_calib.core.plain_options import options_dict, options_from_dict
from biotac_calib.core.run_layout import (
    dataclass_from_arrays,
    field_type,
    fields_from_arrays,
    fields_to_arrays,
    prefixed,
    saved_as,
    sub_arrays,
)

__all__ = [
    "COMMANDS", "DAMAGE", "FIGURE_POINTS", "OPTIONS_FILE", "RESULTS_FILE", "FormatVersionError",
    "SavedRun", "damaged", "dataclass_from_arrays", "fields_from_arrays", "fields_to_arrays",
    "load_run", "prefixed", "save_run", "saved_as", "sub_arrays", "thin",
]

RESULTS_FILE = "results.npz"
OPTIONS_FILE = "options.yaml"
_META_KEY = "meta"
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)

FIGURE_POINTS = 20_000
"""Samples a time-series figure draws per line at most (longer series are thinned by a
constant stride); results keep their traces at this size."""



# ---------------------------------------------------------------------------------------------
# results.npz + options.yaml


def _write_npz(path: Path, arrays: Mapping[str, npt.ArrayLike]) -> None:
    """``np.savez_compressed`` with fixed zip dates and sorted entries (same data, same bytes)."""
    from biotac_calib.core.files import atomic_path

    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for key in sorted(arrays):
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asarray(arrays[key]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            # level 1: float traces barely compress further, and level 6 costs 4x the time
            zf.writestr(info, buf.getvalue(), compresslevel=1)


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
    from biotac_calib.core.files import atomic_write_text
    from biotac_calib.core.yamlio import dump_yaml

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


COMMANDS = {"temperature": "fit-temperature", "sweep": "sweep-exponent",
            "electrodes": "fit-electrodes", "pdc": "fit-pdc", "learned": "fit-learned"}
"""The command that writes a run of each kind whose command is not named like the kind."""

DAMAGE = (KeyError, IndexError, ValueError, TypeError, AttributeError)
"""What rebuilding a result from a damaged ``results.npz`` raises (an entry missing, of
another shape, empty or all NaN, meta of another layout); ``damaged`` turns it into a
``RecordingError``."""


def damaged(folder: str | Path, kind: str, exc: BaseException) -> RecordingError:
    """The error of a run folder whose ``results.npz`` does not rebuild the run: names the
    file, what failed, and the way out."""
    if isinstance(exc, KeyError) and exc.args:
        detail = f"no entry {exc.args[0]!r}"
    else:
        first = (str(exc).splitlines() or [""])[0]
        detail = f"{type(exc).__name__}: {first}" if first else type(exc).__name__
    if len(detail) > 160:  # one line, whatever numpy or matplotlib said
        detail = detail[:157] + "..."
    return RecordingError(
        f"{Path(folder) / RESULTS_FILE}: the run folder is damaged or from another version "
        f"({detail}); re-run `biotac-calib {COMMANDS.get(kind, kind)}` to write it again")


def _read_npz(npz: Path, way_out: str) -> dict[str, np.ndarray]:
    """Every array of ``npz``; a RecordingError naming it when it is not a zip of arrays.

    numpy's own messages are not shown: for a file that is no zip it tells to load it with
    ``pickle.load()``, which would run whatever the file holds.
    """
    import zlib

    not_ours = RecordingError(f"{npz} is not a biotac-calib results.npz (not a numpy zip of "
                              f"arrays); {way_out}")
    try:
        data = np.load(npz, allow_pickle=False)
    except (ValueError, EOFError, zipfile.BadZipFile):
        raise not_ours from None
    except OSError as exc:
        raise RecordingError(f"{npz} cannot be read ({exc.strerror or exc}); {way_out}") from None
    if not isinstance(data, np.lib.npyio.NpzFile):  # a lone .npy array under that name
        raise not_ours
    try:
        with data:
            return {k: data[k] for k in data.files}
    except (ValueError, EOFError, zipfile.BadZipFile, zlib.error):
        # an entry of Python objects, truncated, or failing its CRC
        raise not_ours from None
    except OSError as exc:
        raise RecordingError(f"{npz} cannot be read ({exc.strerror or exc}); {way_out}") from None


def load_run(folder: str | Path, *, kind: str) -> tuple[dict[str, np.ndarray], dict[str, Any],
                                                          dict[str, Any]]:
    """Read a run folder written by ``save_run``: (arrays, meta, options).

    Raises:
        RecordingError: Missing or unreadable files, or a run of another kind; the message
            names the file.
    """
    import yaml

    from biotac_calib.core.yamlio import yaml_error_text

    base = Path(folder)
    npz, opts = base / RESULTS_FILE, base / OPTIONS_FILE
    way_out = "give a run folder a biotac-calib command wrote"
    if base.exists() and not base.is_dir():
        raise RecordingError(f"{base} is not a folder; {way_out}")
    for p in (npz, opts):
        if not p.exists():
            raise RecordingError(f"{p} does not exist; {way_out}")
        if not p.is_file():  # a folder, a device, a FIFO: reading it could block or never end
            raise RecordingError(f"{p} is not a regular file; {way_out}")
    # options.yaml first: it is small, and a refused YAML costs no unzipping
    try:
        options_doc = yaml.safe_load(opts.read_text(encoding="utf-8"))
    except OSError as exc:
        raise RecordingError(f"{opts} cannot be read ({exc.strerror or exc}); {way_out}") from None
    except UnicodeDecodeError:
        raise RecordingError(f"{opts} is not a text (YAML) file; {way_out}") from None
    except yaml.YAMLError as exc:
        raise RecordingError(f"{opts}{yaml_error_text(exc, way_out=way_out)}") from None
    options_doc = {} if options_doc is None else options_doc
    if not isinstance(options_doc, Mapping):
        raise RecordingError(f"{opts} holds a {type(options_doc).__name__}, not a mapping of "
                             f"kind, version and options; {way_out}")
    if not isinstance(options_doc.get("options") or {}, Mapping):
        raise RecordingError(f"{opts}: options is a {type(options_doc['options']).__name__}, "
                             f"not a mapping of option names to values; {way_out}")
    arrays = _read_npz(npz, way_out)
    try:
        meta = json.loads(str(arrays.pop(_META_KEY, np.array("{}"))))
    except ValueError:
        meta = None
    if not isinstance(meta, dict):
        raise RecordingError(f"{npz} has no readable meta entry (its JSON); {way_out}")
    found = meta.get("kind")
    if found != kind:
        raise RecordingError(f"{npz} holds a {found!r} run, not {kind!r}; give the folder of "
                             f"a {kind} run")
    return arrays, meta, dict(options_doc.get("options") or {})


def thin(n: int, max_points: int) -> slice:
    """A stride that keeps at most ``max_points`` of ``n`` samples, the first one included
    (the thinning the time-series figures draw with)."""
    return slice(None, None, max(1, -(-n // max_points)))


class FormatVersionError(ValueError):
    """A run written in another format version of its class than this version reads."""


RunT = TypeVar("RunT", bound="SavedRun")


class SavedRun:
    """Mixin of the result classes (frozen dataclasses): ``save`` / ``load`` through the
    generic ``to_arrays`` / ``from_arrays`` over their fields (see the module docstring).

    A subclass sets ``KIND`` (the name in its files), and ``FORMAT`` when its layout changed
    (0: the layout of the first version, written without a format key). ``options_data`` is
    what goes into ``options.yaml`` (``options_dict(self.options)`` unless overridden) and
    ``options_from`` what reads it back. A class with a field saved its own way marks it
    ``{"saved": "hook"}`` and extends ``to_arrays`` / ``from_arrays``.
    """

    KIND: ClassVar[str]
    FORMAT: ClassVar[int] = 0

    def to_arrays(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """The arrays behind the figures and tables, and the rest as plain data."""
        arrays, meta = fields_to_arrays(self)
        if self.FORMAT:
            meta["format"] = self.FORMAT
        return arrays, meta

    @classmethod
    def from_arrays(cls: type[RunT], arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any],
                    options: Mapping[str, Any]) -> RunT:
        """The inverse of ``to_arrays`` (``options``: what ``options_data`` gave).

        Raises:
            FormatVersionError: A run of another ``FORMAT``.
            KeyError, IndexError, ValueError, TypeError: Arrays or meta that do not rebuild
                the run (``DAMAGE``).
        """
        found = meta.get("format", 0)
        if found != cls.FORMAT:
            raise FormatVersionError(f"holds a {cls.KIND} run of format version {found}; this "
                                     f"version of biotac-calib reads format {cls.FORMAT}")
        values = fields_from_arrays(cls, arrays, meta)
        if any(f.name == "options" for f in dataclasses.fields(cls)):  # type: ignore[arg-type]
            values["options"] = cls.options_from(options)
        return cls(**values)

    def options_data(self) -> dict[str, Any]:
        return options_dict(getattr(self, "options"))  # noqa: B009  (every result has options)

    @classmethod
    def options_from(cls, options: Mapping[str, Any]) -> Any:
        """The ``options`` field from what ``options_data`` wrote."""
        return options_from_dict(field_type(cls, "options"), options)

    def save(self, folder: str | Path) -> list[Path]:
        """``results.npz`` + ``options.yaml`` into ``folder``."""
        arrays, meta = self.to_arrays()
        return save_run(folder, kind=self.KIND, arrays=arrays, meta=meta,
                        options=self.options_data())

    @classmethod
    def load(cls: type[RunT], folder: str | Path) -> RunT:
        """A run saved with ``save``.

        Raises:
            RecordingError: Unreadable files (``load_run``), a run of another format version,
                or arrays that do not rebuild the run (missing, of another shape: ``damaged``).
        """
        arrays, meta, options = load_run(folder, kind=cls.KIND)
        try:
            return cls.from_arrays(arrays, meta, options)
        except FormatVersionError as exc:
            raise RecordingError(
                f"{Path(folder) / RESULTS_FILE} {exc}; re-run `biotac-calib "
                f"{COMMANDS.get(cls.KIND, cls.KIND)}` to write it again") from exc
        except DAMAGE as exc:
            raise damaged(folder, cls.KIND, exc) from exc
        except OptionError as exc:
            # a saved option, not a flag of this command: a data error naming the files
            raise RecordingError(
                f"{Path(folder) / OPTIONS_FILE} (or the options in {RESULTS_FILE}): option "
                f"{str(exc).replace('`', '')}; re-run `biotac-calib "
                f"{COMMANDS.get(cls.KIND, cls.KIND)}` to write it again") from exc
