"""Run folders: what a job leaves so its figures and reports redraw without the recordings.

A run folder holds ``results.npz`` (every array behind the job's figures and tables, plus a
``meta`` entry of plain JSON data) and ``options.yaml`` (the job's kind, the tool version and
the resolved options, every default included), after mrcal's model files and evo's result
files. Both are written deterministically: the same result gives the same bytes (zip entries
carry a fixed date, keys are sorted, floats of the YAML have fixed precision).

Result classes are frozen dataclasses with the ``SavedRun`` mixin: its ``to_arrays`` /
``from_arrays`` are generic, driven by the fields and their type hints (``fields_to_arrays``):

- an array field is the entry ``<field>`` (an optional one that is None: no entry);
- a ``dict[str, array]`` field is the entries ``<field>/<key>``;
- a nested dataclass is its own entries under ``<field>/`` and its plain fields as
  ``meta[<field>]``; a ``dict[str, dataclass]`` the same per key, under ``<field>/<key>/`` and
  ``meta[<field>][<key>]``; a nested ``SavedRun`` keeps its options too
  (``meta[<field>] = {"meta": ..., "options": ...}``, None when absent);
- every other field is plain JSON data in ``meta[<field>]`` (tuples as lists, dataclasses as
  mappings of their saved fields); the ``options`` field goes to ``options.yaml``.

``saved_as(...)`` in a field's metadata renames an entry or meta key, keeps a dict's key order
in meta, stores a scalar as a 0-d array, or gives a codec for a field of its own plain form;
``{"saved": False}`` keeps a field in memory only (it needs a default). A field with a default
may be missing from an older run's files: it loads with the default. A class whose layout
changes sets ``FORMAT`` (written as ``meta["format"]``): a run of another format is refused
with one line naming the file and both versions. Options classes are frozen dataclasses of
plain fields, written with ``options_dict`` and read back with ``options_from_dict``.
"""

from __future__ import annotations

import dataclasses
import functools
import io
import json
import sys
import types
import typing
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import OptionError, RecordingError
from biotac_calib.options import options_dict, options_from_dict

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


# ---------------------------------------------------------------------------------------------
# The generic layout: dataclass fields -> results.npz entries and meta

_SAVED_AS_KEYS = frozenset({"name", "meta", "order", "keys_like", "key_meta", "array", "key",
                            "codec"})


def saved_as(*, name: str | None = None, meta: str | None = None, order: str | None = None,
             keys_like: str | None = None, key_meta: str | None = None, array: bool = False,
             key: bool = False,
             codec: tuple[Callable[[Any], Any], Callable[[Any], Any]] | None = None
             ) -> dict[str, Any]:
    """The metadata of a field saved otherwise than by its name and type
    (``dataclasses.field(metadata=saved_as(...))``).

    Args:
        name: Its entry (array prefix) and meta key instead of the field name.
        meta: For a nested dataclass (or a dict of them): the meta key of its plain fields,
            when it differs from ``name``.
        order: For a dict: the meta key that keeps its key order.
        keys_like: For a dict without ``order``: its keys are in the order of this other
            field's dict (a dotted path: ``result.methods``); the keys come from the entries.
        key_meta: For a nested dataclass with a ``key`` field: the meta key that holds it.
        array: A scalar saved as a 0-d array entry instead of in meta.
        key: In a dataclass kept in a dict: this field is the dict key (not saved).
        codec: (encode, decode) between the value and its plain JSON form in meta.
    """
    out = {"name": name, "meta": meta, "order": order, "keys_like": keys_like,
           "key_meta": key_meta, "array": array, "key": key, "codec": codec}
    return {k: v for k, v in out.items() if v not in (None, False)}


class FormatVersionError(ValueError):
    """A run written in another format version of its class than this version reads."""


@dataclasses.dataclass(frozen=True)
class _Field:
    """How one field is saved: ``kind`` is ``array``, ``arrays`` (a dict of arrays),
    ``scalar`` (a 0-d array), ``nested`` (a dataclass), ``nested_dict`` (a dict of them),
    ``run`` (a nested SavedRun) or ``plain``; ``hint`` is the type without ``| None``."""

    name: str
    entry: str
    kind: str
    hint: Any
    full_hint: Any
    optional: bool
    has_default: bool
    inner: Any = None
    opts: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def meta_key(self) -> str:
        return str(self.opts.get("meta") or self.entry)

    @property
    def writes_meta(self) -> bool:
        """Whether the field puts anything into meta (decided by the class, not the data)."""
        if self.kind in ("plain", "run") or self.opts.get("order") or self.opts.get("key_meta"):
            return True
        return self.kind in ("nested", "nested_dict") and _has_meta(self.inner)


def _without_none(hint: Any) -> tuple[Any, bool]:
    """``X`` and whether None is allowed, of ``X | None``."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            return args[0], True
    return hint, False


def _is_array(hint: Any) -> bool:
    return hint is np.ndarray or typing.get_origin(hint) is np.ndarray


def _is_dataclass_type(hint: Any) -> bool:
    return isinstance(hint, type) and dataclasses.is_dataclass(hint)


def _hint(cls: type, f: dataclasses.Field[Any]) -> Any:
    """The field's type: its annotation evaluated in its class's module."""
    if not isinstance(f.type, str):
        return f.type
    try:
        return eval(f.type, vars(sys.modules[cls.__module__]))  # our own annotation
    except NameError as exc:
        raise RuntimeError(f"{cls.__name__}.{f.name}: its type {f.type!r} is not importable at "
                           f"run time ({exc}); import it at run time, or mark the field "
                           "{'saved': False}") from None


def _has_default(f: dataclasses.Field[Any]) -> bool:
    return (f.default is not dataclasses.MISSING
            or f.default_factory is not dataclasses.MISSING)


@functools.cache
def _layout(cls: type) -> tuple[_Field, ...]:
    """The saved fields of a dataclass and how each is saved (a SavedRun's ``options``, its
    key field and the fields marked ``{"saved": False}`` aside)."""
    out = []
    for f in dataclasses.fields(cls):
        opts = dict(f.metadata)
        unknown = set(opts) - _SAVED_AS_KEYS - {"saved"}
        if unknown:
            raise RuntimeError(f"{cls.__name__}.{f.name}: unknown saved_as keys {sorted(unknown)}")
        if opts.get("saved") is False and not _has_default(f):
            raise RuntimeError(f"{cls.__name__}.{f.name} is not saved, so it needs a default")
        if opts.get("saved", True) is not True or opts.get("key") or (
                f.name == "options" and issubclass(cls, SavedRun)):
            continue
        full = _hint(cls, f)
        hint, optional = _without_none(full)
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        inner: Any = None
        if opts.get("codec"):
            kind = "plain"
        elif opts.get("array"):
            kind = "scalar"
        elif _is_array(hint):
            kind = "array"
        elif origin is dict and len(args) == 2 and _is_array(args[1]):
            kind = "arrays"
        elif origin is dict and len(args) == 2 and _is_dataclass_type(args[1]):
            kind, inner = "nested_dict", args[1]
        elif _is_dataclass_type(hint) and issubclass(hint, SavedRun):
            kind, inner = "run", hint
        elif _is_dataclass_type(hint):
            kind, inner = "nested", hint
        else:
            kind = "plain"
        if kind == "nested" and _key_field(inner) and not opts.get("key_meta"):
            raise RuntimeError(f"{cls.__name__}.{f.name}: {inner.__name__} has a key field; "
                               "say where it is kept with saved_as(key_meta=...)")
        out.append(_Field(f.name, str(opts.get("name") or f.name), kind, hint, full, optional,
                          _has_default(f), inner, opts))
    return tuple(out)


@functools.cache
def _key_field(cls: type) -> str | None:
    """The field of ``cls`` that is its key in a dict (``saved_as(key=True)``), if any."""
    keys = [f.name for f in dataclasses.fields(cls) if f.metadata.get("key")]
    return keys[0] if keys else None


@functools.cache
def _has_meta(cls: type) -> bool:
    """Whether a dataclass saves anything in meta (a nested one that does not writes no meta
    key: its entries are all there is)."""
    return any(f.writes_meta for f in _layout(cls))


def _plain(value: Any) -> Any:
    """Plain JSON data: tuples as lists, a dataclass as the mapping of its saved fields."""
    if _is_dataclass_type(type(value)):
        cls: type = type(value)
        return {f.entry: _plain(getattr(value, f.name)) for f in _layout(cls)}
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _from_plain(hint: Any, value: Any) -> Any:
    """``value`` (plain JSON data) as ``hint`` says: numbers and strings converted, tuples,
    lists and dicts rebuilt item by item, a dataclass from its mapping.

    Raises:
        TypeError, ValueError, KeyError: Data of another shape (``DAMAGE``).
    """
    hint, optional = _without_none(hint)
    if value is None and optional:
        return None
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint in (int, float, str, bool):
        if isinstance(value, (Mapping, list)):
            raise TypeError(f"a {type(value).__name__} where a {hint.__name__} belongs")
        return hint(value)
    if _is_dataclass_type(hint):
        if not isinstance(value, Mapping):
            raise TypeError(f"a {type(value).__name__} where a {hint.__name__} belongs")
        return hint(**{f.name: _from_plain(f.full_hint, value[f.entry]) for f in _layout(hint)
                       if f.entry in value or not f.has_default})
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise TypeError(f"a {type(value).__name__} where a list belongs")
        if origin is tuple and not (len(args) == 2 and args[1] is Ellipsis):
            if len(value) != len(args):
                raise ValueError(f"{len(value)} items where {len(args)} belong")
            return tuple(_from_plain(a, v) for a, v in zip(args, value, strict=True))
        items = [_from_plain(args[0] if args else Any, v) for v in value]
        return tuple(items) if origin is tuple else items
    if origin is dict or hint is dict:
        if not isinstance(value, Mapping):
            raise TypeError(f"a {type(value).__name__} where a mapping belongs")
        return {str(k): _from_plain(args[1] if len(args) == 2 else Any, v)
                for k, v in value.items()}
    return value


def fields_to_arrays(obj: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """The entries and the meta of a dataclass's saved fields (see the module docstring)."""
    arrays: dict[str, Any] = {}
    meta: dict[str, Any] = {}
    cls: type = type(obj)
    for f in _layout(cls):
        value = getattr(obj, f.name)
        if f.kind == "array":
            if value is not None:
                arrays[f.entry] = value
        elif f.kind == "scalar":
            arrays[f.entry] = np.array(value)
        elif f.kind == "arrays":
            arrays.update(prefixed(value, f.entry))
        elif f.kind == "nested":
            a, m = fields_to_arrays(value)
            arrays.update(prefixed(a, f.entry))
            if _has_meta(f.inner):
                meta[f.meta_key] = m
            if f.opts.get("key_meta"):
                meta[f.opts["key_meta"]] = getattr(value, str(_key_field(f.inner)))
        elif f.kind == "nested_dict":
            metas = {}
            for k, item in value.items():
                a, metas[k] = fields_to_arrays(item)
                arrays.update(prefixed(a, f"{f.entry}/{k}"))
            if _has_meta(f.inner):
                meta[f.meta_key] = metas
        elif f.kind == "run":
            meta[f.entry] = None if value is None else {"meta": (part := value.to_arrays())[1],
                                                        "options": value.options_data()}
            if value is not None:
                arrays.update(prefixed(part[0], f.entry))
        else:
            codec = f.opts.get("codec")
            meta[f.entry] = codec[0](value) if codec else _plain(value)
        if f.opts.get("order") and value is not None:
            meta[f.opts["order"]] = list(value)
    return arrays, meta


class _AbsentError(Exception):
    """The field's own entry or meta key is not in the files (an older run, or damage)."""


def _keys(f: _Field, arrays: Mapping[str, Any], meta: Mapping[str, Any], entry: str,
          values: Mapping[str, Any]) -> list[str]:
    """The keys of a dict field, in order: its ``order`` in meta, else those of its entries
    in the order of its ``keys_like`` (the rest sorted)."""
    if f.opts.get("order"):
        return [str(k) for k in meta[f.opts["order"]]]
    head = f"{entry}/"
    found = {k[len(head):].split("/", 1)[0] for k in arrays if k.startswith(head)}
    rank: dict[str, int] = {}
    if f.opts.get("keys_like"):
        first, *rest = str(f.opts["keys_like"]).split(".")
        like = values[first]
        for part in rest:
            like = getattr(like, part)
        rank = {k: i for i, k in enumerate(like)}
    return sorted(found, key=lambda k: (rank.get(k, len(rank)), k))


def _load(f: _Field, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], entry: str,
          values: Mapping[str, Any]) -> Any:
    """One field's value; ``_AbsentError`` when its own entry or meta key is missing."""
    needs = [k for k in (f.opts.get("order"), f.opts.get("key_meta"),
                         f.meta_key if f.kind in ("nested", "nested_dict") and _has_meta(f.inner)
                         else None,
                         f.entry if f.kind in ("plain", "run") else None) if k]
    if any(k not in meta for k in needs) or (f.kind in ("array", "scalar")
                                             and entry not in arrays):
        raise _AbsentError
    if f.kind == "array":
        return arrays[entry]
    if f.kind == "scalar":
        return _from_plain(f.full_hint, arrays[entry].item())
    if f.kind == "arrays":
        return {k: arrays[f"{entry}/{k}"] for k in _keys(f, arrays, meta, entry, values)}
    if f.kind == "nested":
        key = meta[f.opts["key_meta"]] if f.opts.get("key_meta") else None
        return dataclass_from_arrays(f.inner, arrays, meta[f.meta_key] if _has_meta(f.inner)
                                     else {}, f"{entry}/", key=key)
    if f.kind == "nested_dict":
        metas = meta[f.meta_key] if _has_meta(f.inner) else None
        return {k: dataclass_from_arrays(f.inner, arrays, {} if metas is None else metas[k],
                                         f"{entry}/{k}/", key=k)
                for k in _keys(f, arrays, meta, entry, values)}
    if f.kind == "run":
        part = meta[f.entry]
        if part is None and f.optional:
            return None
        return f.inner.from_arrays(sub_arrays(arrays, entry), part["meta"], part["options"])
    codec = f.opts.get("codec")
    value = codec[1](meta[f.entry]) if codec else _from_plain(f.full_hint, meta[f.entry])
    if f.opts.get("order") and value is not None:
        value = {k: value[k] for k in meta[f.opts["order"]]}
    return value


def fields_from_arrays(cls: type, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any],
                       prefix: str = "") -> dict[str, Any]:
    """The saved fields of ``cls`` from the entries under ``prefix`` and their meta: the
    inverse of ``fields_to_arrays``. A field that the files lack loads as its default (left
    out: the constructor gives it), else as None where None is allowed.

    Raises:
        KeyError, IndexError, ValueError, TypeError: An entry or meta key missing, or data of
            another shape (``DAMAGE``).
    """
    values: dict[str, Any] = {}
    for f in _layout(cls):
        entry = prefix + f.entry
        try:
            values[f.name] = _load(f, arrays, meta, entry, values)
        except _AbsentError:
            if f.has_default:
                continue
            if f.optional:
                values[f.name] = None
                continue
            raise KeyError(entry if f.kind in ("array", "scalar") else f.entry) from None
    return values


def dataclass_from_arrays(cls: type, arrays: Mapping[str, np.ndarray],
                          meta: Mapping[str, Any], prefix: str = "", *,
                          key: str | None = None) -> Any:
    """A (nested) dataclass from its entries under ``prefix`` and its meta; ``key`` is its
    key field's value (``saved_as(key=True)``)."""
    values = fields_from_arrays(cls, arrays, meta, prefix)
    name = _key_field(cls)
    if name is not None:
        if key is None:
            raise KeyError(f"{prefix}: the key of a {cls.__name__}")
        values[name] = str(key)
    return cls(**values)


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
        f = next(f for f in dataclasses.fields(cls) if f.name == "options")  # type: ignore[arg-type]
        return options_from_dict(_without_none(_hint(cls, f))[0], options)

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
