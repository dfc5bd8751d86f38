"""The generic layout of a result in ``results.npz``: its dataclass fields, by their type hints,
as array entries and plain JSON meta (``SavedRun.to_arrays`` / ``from_arrays``).

- an array field is the entry ``<field>`` (an optional one that is None: no entry);
- a ``dict[str, array]`` field is the entries ``<field>/<key>``;
- a nested dataclass is its own entries under ``<field>/`` and its plain fields as
  ``meta[<field>]`` (no meta key when it has none); a ``dict[str, dataclass]`` the same per
  key, under ``<field>/<key>/`` and ``meta[<field>][<key>]``; a nested ``SavedRun`` keeps its
  options too (``meta[<field>] = {"meta": ..., "options": ...}``, None when absent);
- every other field is plain JSON data in ``meta[<field>]`` (tuples as lists, dataclasses as
  mappings of their saved fields); a SavedRun's ``options`` field goes to ``options.yaml``.

``saved_as(...)`` in a field's metadata renames an entry or meta key, keeps a dict's key order
in meta, stores a scalar as a 0-d array, names the key field of a dataclass kept in a dict, or
gives a codec for a field of its own plain form; ``{"saved": False}`` keeps a field in memory
only (it needs a default). A field that an older run's files lack loads as its default.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import numpy.typing as npt


def sub_arrays(arrays: Mapping[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """The entries under ``prefix/``, with the prefix taken off."""
    p = prefix.rstrip("/") + "/"
    return {k[len(p):]: v for k, v in arrays.items() if k.startswith(p)}


def prefixed(arrays: Mapping[str, npt.ArrayLike], prefix: str) -> dict[str, npt.ArrayLike]:
    """The entries of ``arrays`` under ``prefix/``."""
    p = prefix.rstrip("/") + "/"
    return {p + k: v for k, v in arrays.items()}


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
            field's dict (a dotted path: ``result.methods``), the others after them sorted.
        key_meta: For a nested dataclass with a ``key`` field: the meta key that holds it.
        array: A scalar saved as a 0-d array entry instead of in meta.
        key: In a dataclass kept in a dict: this field is the dict key (not saved).
        codec: (encode, decode) between the value and its plain JSON form in meta.
    """
    out = {"name": name, "meta": meta, "order": order, "keys_like": keys_like,
           "key_meta": key_meta, "array": array, "key": key, "codec": codec}
    return {k: v for k, v in out.items() if v not in (None, False)}


@dataclasses.dataclass(frozen=True)
class _Field:
    """How one field is saved: ``kind`` is ``array``, ``arrays`` (a dict of arrays),
    ``scalar`` (a 0-d array), ``nested`` (a dataclass), ``nested_dict`` (a dict of them),
    ``run`` (a nested SavedRun) or ``plain``; ``optional``: the type allows None."""

    name: str
    entry: str
    kind: str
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


def field_type(cls: type, name: str) -> Any:
    """The type of the field ``name`` of the dataclass ``cls``, without ``| None``."""
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    return _without_none(_hint(cls, f))[0]


def _is_run(cls: type) -> bool:
    """Whether ``cls`` is a saved run (``core.saved_runs.SavedRun``: it has a ``KIND`` and
    ``save``); told by its members so this module need not import the one that uses it."""
    return isinstance(getattr(cls, "KIND", None), str) and callable(getattr(cls, "save", None))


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
                f.name == "options" and _is_run(cls)):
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
        elif _is_dataclass_type(hint) and _is_run(hint):
            kind, inner = "run", hint
        elif _is_dataclass_type(hint):
            kind, inner = "nested", hint
        else:
            kind = "plain"
        if kind == "nested" and _key_field(inner) and not opts.get("key_meta"):
            raise RuntimeError(f"{cls.__name__}.{f.name}: {inner.__name__} has a key field; "
                               "say where it is kept with saved_as(key_meta=...)")
        out.append(_Field(f.name, str(opts.get("name") or f.name), kind, full, optional,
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
    return _like(f, {k[len(head):].split("/", 1)[0] for k in arrays if k.startswith(head)},
                 values)


def _like(f: _Field, keys: Any, values: Mapping[str, Any]) -> list[str]:
    """``keys`` in the order of the field's ``keys_like`` dict, the others after them sorted
    (all sorted without ``keys_like``)."""
    rank: dict[str, int] = {}
    if f.opts.get("keys_like"):
        first, *rest = str(f.opts["keys_like"]).split(".")
        like = values[first]
        for part in rest:
            like = getattr(like, part)
        rank = {k: i for i, k in enumerate(like)}
    return sorted(keys, key=lambda k: (rank.get(k, len(rank)), k))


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
    elif f.opts.get("keys_like") and isinstance(value, dict):
        value = {k: value[k] for k in _like(f, value, values)}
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
