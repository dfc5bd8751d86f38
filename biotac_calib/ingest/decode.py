"""Bulk decoding of serialized ROS messages into numpy columns.

A BioTac topic carries millions of messages whose byte layout is the same from one message to
the next: only the values change. So instead of deserializing message by message, the
messages of one byte length are stacked into a 2-D ``uint8`` array (one row per message), the
layout of the first row is walked once from the message definition, and every field becomes
one strided column copy viewed as its numpy dtype.

The layout walk reads every length prefix (strings, sequences) of every row; rows whose
prefixes differ from the template row cannot share its layout and get a template of their own.
Rows that no template can lay out, and big-endian CDR, are handed to the generic rosbags
deserializer instead (``Columns.generic_rows``), so the result is always exactly what the
generic deserializer gives, damaged input included: every field is decoded with its declared
type (``byte`` is signed, as rosbags has it), and the bulk path refuses a row wherever rosbags
would refuse it (string bytes that are not UTF-8, a CDR string without its NUL terminator or of
length 0, a CDR encapsulation other than little-endian, more than 3 trailing bytes); such rows
go to rosbags, and rows rosbags cannot deserialize either are left out and listed
(``Columns.undecodable``). String values are not kept (no column needs them).

Column names are dotted field paths: ``header.stamp.sec``, ``tactiles.0.electrodes``,
``bt_data.1.pdc_data``. Scalars are 1-D (n), arrays 2-D (n x k).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import RecordingError

U8Array = npt.NDArray[np.uint8]
IntArray = npt.NDArray[np.int64]

Fielddefs = Mapping[str, Any]
"""``Typestore.fielddefs``: msgtype -> (constants, [(name, (nodetype, details)), ...])."""

_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4  # rosbags.interfaces.Nodetype values

# rosbags' own types: ``byte`` unpacks as a signed int8, ``char`` as uint8, ``bool`` as bool.
_DTYPES: dict[str, str] = {
    "bool": "u1", "byte": "i1", "char": "u1", "int8": "i1", "uint8": "u1",
    "int16": "<i2", "uint16": "<u2", "int32": "<i4", "uint32": "<u4",
    "int64": "<i8", "uint64": "<u8", "float32": "<f4", "float64": "<f8",
}


class _LayoutMismatchError(Exception):
    """The template row cannot be walked (unsupported type, out of bounds)."""


@dataclass
class Columns:
    """Decoded columns of one batch of messages of one type.

    Attributes:
        n: Number of messages decoded (rows of every column).
        data: Field path -> array with n rows (scalars 1-D).
        ragged: Field path -> (values, counts) for sequences whose length varies.
        generic_rows: How many messages needed the generic deserializer (decoded or not).
        index: Position of each decoded row among the input messages (ascending).
        undecodable: Positions of the input messages that rosbags cannot deserialize either:
            they have no row.
        first_error: rosbags' message for the first of them.
    """

    n: int
    data: dict[str, np.ndarray] = field(default_factory=dict)
    ragged: dict[str, tuple[np.ndarray, IntArray]] = field(default_factory=dict)
    generic_rows: int = 0
    index: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    undecodable: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    first_error: str = ""

    def get(self, path: str) -> np.ndarray:
        """Column ``path``; raises KeyError if absent or ragged."""
        return self.data[path]

    def has(self, path: str) -> bool:
        """Whether ``path`` was decoded (fixed or ragged)."""
        return path in self.data or path in self.ragged

    def values_and_counts(self, path: str) -> tuple[np.ndarray, IntArray]:
        """Column ``path`` as flat values + per-row counts (works for fixed and ragged)."""
        if path in self.ragged:
            return self.ragged[path]
        col = self.data[path]
        if col.ndim == 1:
            return col, np.ones(self.n, np.int64)
        return col.reshape(-1), np.full(self.n, col.shape[1], np.int64)


@dataclass(frozen=True)
class _Field:
    path: str
    offset: int
    dtype: np.dtype[Any]
    count: int | None  # None: scalar
    boolean: bool = False  # rosbags gives bool (any non-zero byte is True)


class _Walker:
    """Walks a message definition over one template row and records where each field lies.

    The result is a plan: the fields (offset, dtype, count), the length prefixes (offset,
    expected value) that every other row must repeat to share the layout, the string bytes
    (offset, length) that must be UTF-8 in every row and, in CDR, the string terminators
    (offsets) that must be NUL, as rosbags checks them.
    """

    def __init__(self, row: U8Array, fielddefs: Fielddefs, *, cdr: bool) -> None:
        self.row = row
        self.fielddefs = fielddefs
        self.cdr = cdr
        self.pos = 4 if cdr else 0  # CDR: 4-byte encapsulation header, alignment after it
        self.fields: list[_Field] = []
        self.checks: list[tuple[int, int]] = []
        self.strings: list[tuple[int, int]] = []
        self.terminators: list[int] = []

    def _align(self, size: int) -> None:
        if self.cdr and size > 1:
            rel = self.pos - 4
            self.pos = 4 + (rel + size - 1) // size * size

    def _skip(self, nbytes: int) -> int:
        if self.pos + nbytes > self.row.shape[0]:
            raise _LayoutMismatchError("field beyond the end of the message")
        at = self.pos
        self.pos += nbytes
        return at

    def _primitive(self, path: str, typ: str, count: int | None) -> None:
        dtype = np.dtype(_DTYPES[typ])
        self._align(dtype.itemsize)
        at = self._skip(dtype.itemsize * (1 if count is None else count))
        self.fields.append(_Field(path, at, dtype, count, boolean=typ == "bool"))

    def _length(self) -> int:
        self._align(4)
        at = self._skip(4)
        value = int(self.row[at : at + 4].view("<u4")[0])
        self.checks.append((at, value))
        return value

    def _string(self) -> None:
        length = self._length()  # CDR lengths include the NUL terminator, ROS1's do not
        if self.cdr and length == 0:
            raise _LayoutMismatchError("CDR string without its terminator")
        at = self._skip(length)
        text = length - 1 if self.cdr else length
        if self.cdr:
            if self.row[at + text] != 0:
                raise _LayoutMismatchError("CDR string terminator is not NUL")
            self.terminators.append(at + text)
        if text:
            try:
                self.row[at : at + text].tobytes().decode()
            except UnicodeDecodeError:
                raise _LayoutMismatchError("string is not UTF-8") from None
            self.strings.append((at, text))

    def walk(self, msgtype: str, prefix: str) -> None:
        try:
            _, fields = self.fielddefs[msgtype]
        except KeyError:
            raise _LayoutMismatchError(f"no definition of {msgtype}") from None
        for name, (nodetype, details) in fields:
            path = f"{prefix}{name}"
            if nodetype == _BASE:
                typ = details[0]
                if typ == "string":
                    self._string()
                elif typ in _DTYPES:
                    self._primitive(path, typ, None)
                else:
                    raise _LayoutMismatchError(f"unsupported type {typ}")
            elif nodetype == _NAME:
                self.walk(details, f"{path}.")
            elif nodetype in (_ARRAY, _SEQUENCE):
                (subtype, subdetails), size = details
                if nodetype == _SEQUENCE:
                    size = self._length()
                if subtype == _BASE and subdetails[0] in _DTYPES:
                    if nodetype == _SEQUENCE and size == 0:
                        self.fields.append(_Field(path, self.pos, np.dtype(_DTYPES[subdetails[0]]), 0,
                                                  boolean=subdetails[0] == "bool"))
                    else:
                        self._primitive(path, subdetails[0], size)
                elif subtype == _BASE and subdetails[0] == "string":
                    for _ in range(size):
                        self._string()
                elif subtype == _NAME:
                    for i in range(size):
                        self.walk(subdetails, f"{path}.{i}.")
                else:
                    raise _LayoutMismatchError(f"unsupported element type in {path}")
            else:
                raise _LayoutMismatchError(f"unsupported node type in {path}")

    def finish(self) -> None:
        trailing = self.row.shape[0] - self.pos
        # CDR writers pad the end to 4 bytes: rosbags accepts up to 3 trailing bytes, ROS1 none.
        if trailing < 0 or trailing > (3 if self.cdr else 0):
            raise _LayoutMismatchError("message longer than its layout")


_BLOCK_ROWS = 4096  # rows per pass: a block stays in cache while its columns are copied


def _utf8_rows(rows: U8Array, at: int, length: int) -> npt.NDArray[np.bool_]:
    """Rows whose bytes ``at:at+length`` decode as UTF-8 (as rosbags' ``bytes.decode()``)."""
    text = rows[:, at : at + length]
    # ASCII (the usual frame ids and serials) or the template's own (checked) bytes: no decoding
    ok: npt.NDArray[np.bool_] = np.asarray((text < 0x80).all(axis=1))
    if not ok.all():
        ok |= (text == text[0]).all(axis=1)
    for i in np.flatnonzero(~ok):
        try:
            text[i].tobytes().decode()
            ok[i] = True
        except UnicodeDecodeError:
            pass
    return ok


def _run_plan(rows: U8Array, walker: _Walker) -> tuple[npt.NDArray[np.bool_], dict[str, np.ndarray]]:
    """Apply a template's plan to rows: (rows that share the layout, columns of all rows)."""
    m = rows.shape[0]
    ok = np.ones(m, dtype=bool)
    for at, expected in walker.checks:
        ok &= np.ascontiguousarray(rows[:, at : at + 4]).view("<u4")[:, 0] == expected
    for at in walker.terminators:
        ok &= rows[:, at] == 0
    for at, length in walker.strings:
        ok &= _utf8_rows(rows, at, length)
    out: dict[str, np.ndarray] = {}
    for f in walker.fields:
        k = 1 if f.count is None else f.count
        out[f.path] = np.empty((m, k), dtype=f.dtype.newbyteorder("="))
    for b0 in range(0, m, _BLOCK_ROWS):
        block = rows[b0 : b0 + _BLOCK_ROWS]
        for f in walker.fields:
            k = 1 if f.count is None else f.count
            if k:
                nbytes = f.dtype.itemsize * k
                out[f.path][b0 : b0 + _BLOCK_ROWS] = (
                    np.ascontiguousarray(block[:, f.offset : f.offset + nbytes]).view(f.dtype)
                )
    for f in walker.fields:
        if f.boolean:
            out[f.path] = out[f.path] != 0
        if f.count is None:
            out[f.path] = out[f.path][:, 0]
    return ok, out


def _value_dtype(typ: str) -> np.dtype[Any]:
    """The dtype of a decoded column of primitive ``typ`` (bool columns hold bools)."""
    return np.dtype(bool) if typ == "bool" else np.dtype(_DTYPES[typ]).newbyteorder("=")


def flatten_message(message: Any, msgtype: str, fielddefs: Fielddefs, prefix: str = "") -> dict[str, Any]:
    """Generic twin of the bulk walker: a deserialized message as field path -> value, each
    value in its declared type (the bulk columns' dtypes)."""
    out: dict[str, Any] = {}
    _, fields = fielddefs[msgtype]
    for name, (nodetype, details) in fields:
        path = f"{prefix}{name}"
        value = getattr(message, name)
        if nodetype == _BASE:
            if details[0] in _DTYPES:
                out[path] = np.asarray(value, dtype=_value_dtype(details[0]))
            elif details[0] != "string":
                out[path] = value
        elif nodetype == _NAME:
            out.update(flatten_message(value, details, fielddefs, f"{path}."))
        else:
            (subtype, subdetails), _ = details
            if subtype == _BASE and subdetails[0] != "string":
                out[path] = np.asarray(value, dtype=_value_dtype(subdetails[0]))
            elif subtype == _NAME:
                for i, item in enumerate(value):
                    out.update(flatten_message(item, subdetails, fielddefs, f"{path}.{i}."))
    return out


def decode_batch(
    data: U8Array,
    starts: IntArray,
    lengths: IntArray,
    *,
    msgtype: str,
    fielddefs: Fielddefs,
    cdr: bool,
    deserialize: Callable[[bytes], Any],
) -> Columns:
    """Decode serialized messages of one type into columns.

    Args:
        data: All messages' bytes, concatenated.
        starts: Offset of each message in ``data``.
        lengths: Byte length of each message.
        msgtype: Message type (key of ``fielddefs``).
        fielddefs: Definitions, including nested types.
        cdr: CDR (ROS 2) instead of ROS 1 serialization.
        deserialize: Generic deserializer for rows the bulk path cannot take.

    Returns:
        The columns, rows in input order; rows rosbags cannot deserialize either are left out
        (``Columns.undecodable``, ``Columns.first_error``).

    Raises:
        RecordingError: The set of fields changes between messages (e.g. the number of
            sensors in a BioTacHand).
    """
    n = int(starts.shape[0])
    cols = Columns(n=n, index=np.arange(n, dtype=np.int64))
    if n == 0:
        return cols
    pieces: list[tuple[IntArray, dict[str, np.ndarray]]] = []
    generic: list[int] = []
    unique_lengths, inverse = np.unique(lengths, return_inverse=True)
    for g, length in enumerate(unique_lengths):
        idx = np.flatnonzero(inverse == g).astype(np.int64)
        if idx.size == n and np.array_equal(starts, np.arange(n) * int(length)):
            rows = data[: n * int(length)].reshape(n, int(length))  # already back to back
        else:
            rows = np.lib.stride_tricks.sliding_window_view(data, int(length))[starts[idx]]
        if cdr:
            # Only little-endian CDR (encapsulation 00 01) has the template's layout; big-endian
            # and damaged headers are rosbags' to read (or to refuse).
            le = (rows[:, 0] == 0) & (rows[:, 1] == 1) if rows.shape[1] >= 4 else np.zeros(idx.size, bool)
            if not le.all():
                generic.extend(idx[~le].tolist())
                idx, rows = idx[le], rows[le]
        while idx.size:
            walker = _Walker(rows[0], fielddefs, cdr=cdr)
            try:
                walker.walk(msgtype, "")
                walker.finish()
            except _LayoutMismatchError:
                generic.append(int(idx[0]))
                idx, rows = idx[1:], rows[1:]
                continue
            ok, out = _run_plan(rows, walker)
            if ok.all():
                pieces.append((idx, out))
                break
            pieces.append((idx[ok], {k: v[ok] for k, v in out.items()}))
            idx, rows = idx[~ok], rows[~ok]  # the rest gets its own template
    undecodable: list[int] = []
    for i in sorted(generic):
        raw = data[starts[i] : starts[i] + lengths[i]].tobytes()
        try:
            message = deserialize(raw)
        except Exception as exc:  # rosbags refuses it: the message is damaged, left out
            if not undecodable:
                cols.first_error = f"message {i} of type {msgtype}: {exc}"
            undecodable.append(i)
            continue
        flat = flatten_message(message, msgtype, fielddefs)
        pieces.append((np.array([i], np.int64), {k: np.asarray(v)[None] for k, v in flat.items()}))
    cols.generic_rows = len(generic)
    if undecodable:
        cols.undecodable = np.array(undecodable, np.int64)
        keep = np.ones(n, bool)
        keep[cols.undecodable] = False
        cols.index = np.flatnonzero(keep).astype(np.int64)
        cols.n = int(cols.index.size)
        # Row positions among the decoded rows, so that the columns have no holes.
        position = np.cumsum(keep) - 1
        pieces = [(position[idx], out) for idx, out in pieces]
    if pieces:
        _assemble(cols, pieces, msgtype)
    return cols


def _assemble(cols: Columns, pieces: list[tuple[IntArray, dict[str, np.ndarray]]], msgtype: str) -> None:
    paths = set(pieces[0][1])
    for _, out in pieces[1:]:
        if set(out) != paths:
            changed = sorted(paths.symmetric_difference(out))[:3]
            raise RecordingError(
                f"the fields of {msgtype} change between messages ({', '.join(changed)}): "
                "a sensor appeared or vanished mid-recording; split the recording in time"
            )
    n = cols.n
    for path in sorted(paths):
        parts = [(idx, out[path]) for idx, out in pieces]
        first = parts[0][1]
        widths = {p.shape[1] if p.ndim == 2 else -1 for _, p in parts}
        dtype = np.result_type(*[p.dtype for _, p in parts])
        if len(parts) == 1 and np.array_equal(parts[0][0], np.arange(n)):
            cols.data[path] = first
            continue
        if len(widths) == 1:
            shape = (n,) if first.ndim == 1 else (n, first.shape[1])
            col = np.empty(shape, dtype=dtype)
            for idx, values in parts:
                col[idx] = values
            cols.data[path] = col
            continue
        counts = np.zeros(n, np.int64)
        for idx, values in parts:
            counts[idx] = values.shape[1]
        offsets = np.concatenate([[0], np.cumsum(counts)])
        flat = np.empty(int(offsets[-1]), dtype=dtype)
        for idx, values in parts:
            dest = offsets[idx][:, None] + np.arange(values.shape[1])
            flat[dest] = values
        cols.ragged[path] = (flat, counts)
