"""The generic rosbags path: ``AnyReader`` opens ROS2 recordings and reads what the fast paths cannot.

It serves file-compressed ROS2 bags, chunks whose records do not look as expected, and ROS1
records with unusual headers; message by message, it gives the same bytes as the fast paths.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from biotac_calib.core.errors import RecordingError
from biotac_calib.ingest.batch import RawBatch

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection

_CORRUPT_WORDS = ("magic", "header", "truncat", "unexpected end", "eof", "damaged", "invalid",
                  "database disk image", "not a database", "crc", "record")


def open_anyreader(paths: Sequence[Path], *, ros2: bool, msg_dirs: Sequence[Path]) -> AnyReader:
    """An open ``AnyReader``; without embedded definitions it uses the shipped + ``msg_dirs`` ones.

    Raises:
        RecordingError: The recording cannot be opened (one line, says truncated or corrupt
            when rosbags' message suggests so).
    """
    from rosbags.highlevel import AnyReader

    from biotac_calib.ingest.message_types import make_typestore

    try:
        reader = AnyReader(list(paths))
        try:
            reader.open()
        except Exception as exc:
            if "no type definitions" not in str(exc):
                raise
            # No embedded definitions (common for sqlite3): shipped + `msg_dirs` types.
            store = make_typestore(ros2=ros2, msg_dirs=tuple(msg_dirs))
            reader = AnyReader(list(paths), default_typestore=store)
            reader.open()
    except RecordingError:
        raise
    except Exception as exc:
        raise RecordingError(open_error(paths, exc)) from None
    return reader


def open_error(paths: Sequence[Path], exc: Exception) -> str:
    """One line saying why rosbags could not open ``paths``."""
    names = ", ".join(str(p) for p in paths)
    # rosbags' messages can span lines (YAML parser output): errors here are one line.
    text = " ".join(" ".join(str(a) for a in exc.args).split()) or type(exc).__name__
    low = text.lower()
    if any(k in low for k in _CORRUPT_WORDS):
        return f"{names}: the file is truncated or corrupt ({text})"
    return f"{names}: cannot read the recording ({text})"


def _batch(messages: Iterable[tuple[object, int, bytes | memoryview]]) -> RawBatch:
    datas: list[bytes] = []
    times: list[int] = []
    for _, t, raw in messages:
        datas.append(bytes(raw))
        times.append(t)
    return RawBatch.from_messages(datas, np.asarray(times, np.int64))


def raw_from_reader(reader: AnyReader, conns: Sequence[Connection]) -> RawBatch:
    """Messages of ``conns`` through an open reader, in its (log-time) order."""
    return _batch(reader.messages(connections=conns))


def raw_from_paths(paths: Sequence[Path], topic: str) -> RawBatch:
    """Messages of ``topic`` through a reader opened for this one read (ROS1 bags)."""
    from rosbags.highlevel import AnyReader

    with AnyReader(list(paths)) as reader:
        wanted = [c for c in reader.connections if c.topic == topic]
        return _batch(reader.messages(connections=wanted))
