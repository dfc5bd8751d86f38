"""Containers: open any supported recording and pull raw message bytes out in bulk.

``Source`` opens a recording, keeps its message definitions and dispatches each topic's read
to the module of its storage; every one returns a ``RawBatch`` (``ingest/batch.py``):

- ``ros1_storage``: ROS1 bags; rosbags' parsed chunk index, one decompression per chunk,
  message offsets vectorized;
- ``mcap_storage``: mcap (standalone or in a bag folder); the summary's chunk index and
  message index records;
- ``sqlite3_storage``: sqlite3 (standalone ``.db3`` or in a bag folder); one SQL query per topic;
- ``generic_storage``: ``rosbags.highlevel.AnyReader``, which opens every ROS2 recording
  (indexes, embedded definitions, topics) and reads what the others cannot: file-compressed
  ROS2 bags, chunks or records that do not look as expected. It gives the same bytes.

The storage modules end in ``_storage`` so that none shadows a library (``mcap``, ``sqlite3``)
for a reader of the code; they are flat modules of ``biotac_calib.ingest`` (no subpackage).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from biotac_calib.core.errors import (
    BiotacCalibError,
    MessageDefinitionError,
    RecordingError,
    UsageError,
    param,
)
from biotac_calib.ingest.batch import RawBatch, rows_of
from biotac_calib.ingest.recording import SourceFile, TopicInfo
from biotac_calib.ingest.storage import ros1_bag as ros1_storage
from biotac_calib.ingest.storage import rosbags_generic as generic_storage
from biotac_calib.ingest.storage.mcap_file import raw_mcap
from biotac_calib.ingest.storage.sqlite3_file import raw_sqlite3

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection

__all__ = ["RawBatch", "Source", "detect_container", "rows_of", "storage_files"]


def detect_container(path: Path) -> str:
    """Name the container of ``path``: ``ros1``, ``ros2-folder``, ``mcap`` or ``sqlite3``.

    Raises:
        RecordingError: The path is missing or is not a recording.
    """
    if not path.exists():
        raise RecordingError(f"{path}: no such file or folder")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "ros2-folder"
        inner = sorted(p.name for p in path.iterdir() if p.suffix in (".mcap", ".db3", ".bag"))
        hint = f" (it holds {', '.join(inner)}: pass that file)" if inner else ""
        raise RecordingError(f"{path} is a folder but not a ROS2 bag: no metadata.yaml{hint}")
    if not path.is_file():  # a device or a FIFO: reading it would never end or block
        raise RecordingError(f"{path} is not a regular file; give a recording file or bag folder")
    suffix = path.suffix.lower()
    if suffix == ".bag":
        return "ros1"
    if suffix == ".mcap":
        return "mcap"
    if suffix == ".db3":
        return "sqlite3"
    raise RecordingError(
        f"{path}: unknown recording type {path.suffix!r}; expected a .bag, .mcap or .db3 file "
        "or a ROS2 bag folder"
    )


def storage_files(path: Path, container: str) -> tuple[list[Path], str] | None:
    """A ROS2 recording's storage files and kind (mcap/sqlite3), or None when only the
    generic path can read it (file-compressed bag, unknown storage, files missing)."""
    if container == "mcap":
        return [path], "mcap"
    if container == "sqlite3":
        return [path], "sqlite3"

    from biotac_calib.core.yamlio import load_yaml

    meta = load_yaml((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    if meta.get("compression_mode"):
        return None
    files = [path / f for f in meta.get("relative_file_paths", [])]
    kind = meta.get("storage_identifier")
    if kind not in ("mcap", "sqlite3") or not all(f.is_file() for f in files):
        return None
    return files, kind


class Source:
    """An open recording (one or several split ROS1 bags, or one ROS2 bag/file).

    Use as a context manager. ``topics()`` lists every topic; ``raw(topic)`` returns its
    messages' bytes; ``fielddefs`` and ``deserialize`` give definitions and the generic decoder.
    Definitions embedded in the recording win; ``msg_dirs`` and then the shipped ones fill
    the gaps.

    Args:
        paths: Recording paths (several only for split ROS1 bags).
        msg_dirs: Extra ``.msg`` folders, used for types the recording does not define.
    """

    def __init__(self, paths: Sequence[Path], *, msg_dirs: Sequence[Path] = ()) -> None:
        if not paths:
            raise UsageError("no recording given")
        self.paths = [Path(p) for p in paths]
        resolved = [p.resolve() for p in self.paths]
        if len(set(resolved)) != len(resolved):
            twice = next(str(p) for p, r in zip(self.paths, resolved, strict=True) if resolved.count(r) > 1)
            raise UsageError(f"{twice} is given twice; each recording counts once")
        self.containers = [detect_container(p) for p in self.paths]
        if len(self.paths) > 1 and set(self.containers) != {"ros1"}:
            raise UsageError(
                "several recordings can only be merged when all are ROS1 .bag files (split bags); "
                "run the command once per ROS2 recording"
            )
        self.is2 = self.containers[0] != "ros1"
        self.msg_dirs = tuple(Path(d) for d in msg_dirs)
        self._anyreader: AnyReader | None = None
        self._ros1: list[ros1_storage.Ros1Index] = []
        self._connections: list[Connection] = []
        self.fielddefs: dict[str, Any] = {}
        self._fallback: dict[str, Any] | None = None
        self._store: Any = None

    # -- opening ---------------------------------------------------------------------------
    def __enter__(self) -> Source:
        try:
            if self.is2:
                reader = generic_storage.open_anyreader(self.paths, ros2=True, msg_dirs=self.msg_dirs)
                self._anyreader = reader
                self._connections = list(reader.connections)
                self.fielddefs = dict(reader.typestore.fielddefs)
            else:
                self._ros1 = ros1_storage.open_indexes(self.paths)
                self._connections = [c for r in self._ros1 for c in r.connections]
                self.fielddefs = ros1_storage.embedded_fielddefs(self._connections)
                # the generic deserializer's store checks the md5sums (and is kept for it)
                ros1_storage.check_digests(self._connections, self._typestore())
            if self.msg_dirs:
                from biotac_calib.ingest.message_types import load_msg_dir

                user: dict[str, Any] = {}
                for folder in self.msg_dirs:
                    user.update(load_msg_dir(folder))
                self.fielddefs = {**user, **self.fielddefs}
                self._store = None
        except BiotacCalibError:
            self.__exit__(None, None, None)
            raise
        except Exception as exc:  # damaged headers or definitions that a library trips over
            self.__exit__(None, None, None)
            text = " ".join(str(exc).split())[:200] or type(exc).__name__
            raise RecordingError(
                f"{', '.join(map(str, self.paths))}: the recording is truncated or corrupt "
                f"({type(exc).__name__}: {text})"
            ) from None
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._anyreader is not None:
            self._anyreader.close()
            self._anyreader = None
        for index in self._ros1:
            index.close_file()
        self._ros1 = []

    def sources(self) -> tuple[SourceFile, ...]:
        """Input files with their sizes (a folder's size is the sum of its files)."""
        out = []
        for path, container in zip(self.paths, self.containers, strict=True):
            size = (
                sum(f.stat().st_size for f in path.iterdir() if f.is_file())
                if path.is_dir()
                else path.stat().st_size
            )
            out.append(SourceFile(path=path, size=size, container=container))
        return tuple(out)

    # -- topics ----------------------------------------------------------------------------
    def connections(self, topic: str) -> list[Connection]:
        """The connections of ``topic`` (several over split bags)."""
        return [c for c in self._connections if c.topic == topic]

    def topics(self) -> tuple[TopicInfo, ...]:
        """Topics with type, message count and first/last log time, sorted by name."""
        infos = []
        for name in sorted({c.topic for c in self._connections}):
            conns = self.connections(name)
            types = sorted({c.msgtype for c in conns})
            first, last = self._time_span(conns)
            infos.append(TopicInfo(name=name, msgtype="|".join(types),
                                   count=sum(c.msgcount for c in conns),
                                   first_ns=first, last_ns=last))
        return tuple(infos)

    def _time_span(self, conns: Sequence[Connection]) -> tuple[int, int]:
        if not self.is2:
            return ros1_storage.time_span(conns)
        # ROS2 storages report no per-topic span cheaply; the bag's span is close enough
        # for listing, and decoded streams carry exact times.
        assert self._anyreader is not None
        if not sum(c.msgcount for c in conns):
            return 0, 0
        return int(self._anyreader.start_time), int(self._anyreader.end_time - 1)

    # -- definitions -----------------------------------------------------------------------
    def _fallback_defs(self) -> dict[str, Any]:
        if self._fallback is None:
            from biotac_calib.ingest.message_types import make_typestore

            self._fallback = dict(make_typestore(ros2=self.is2).fielddefs)
        return self._fallback

    def require_definition(self, topic: str, msgtype: str) -> None:
        """Fill ``msgtype``'s missing (nested) definitions from the shipped set, or raise.

        Raises:
            MessageDefinitionError: Neither the recording, ``msg_dirs`` nor the shipped set
                defines a type ``msgtype`` needs.
        """
        missing = self._missing_types(msgtype)
        if not missing:
            return
        fallback = self._fallback_defs()
        for name in missing:
            if name in fallback:
                self.fielddefs[name] = fallback[name]
        missing = self._missing_types(msgtype)
        if missing:
            pkg, _, name = missing[0].partition("/msg/")
            raise MessageDefinitionError(
                f"topic {topic} has type {msgtype} but there is no definition of {missing[0]} "
                f"in the recording or the shipped set; pass {param('msg_dirs')} with a folder "
                f"holding {pkg}/msg/{name}.msg"
            )
        self._store = None

    def _missing_types(self, msgtype: str, seen: set[str] | None = None) -> list[str]:
        seen = set() if seen is None else seen
        if msgtype in seen:
            return []
        seen.add(msgtype)
        if msgtype not in self.fielddefs:
            return [msgtype]
        missing: list[str] = []
        for _, (nodetype, details) in self.fielddefs[msgtype][1]:
            if nodetype == 2:
                missing += self._missing_types(details, seen)
            elif nodetype in (3, 4) and details[0][0] == 2:
                missing += self._missing_types(details[0][1], seen)
        return missing

    def _typestore(self) -> Any:
        """A rosbags store of the current definitions (built once, until they change)."""
        if self._store is None:
            from rosbags.typesys import Stores, get_typestore

            store = get_typestore(Stores.EMPTY)
            store.register(self.fielddefs)
            self._store = store
        return self._store

    def deserialize(self, raw: bytes, msgtype: str) -> Any:
        """Generic deserialization (rosbags) with the recording's definitions."""
        if self.is2:
            return self._typestore().deserialize_cdr(raw, msgtype)
        return self._typestore().deserialize_ros1(raw, msgtype)

    # -- raw bytes -------------------------------------------------------------------------
    def raw(self, topic: str) -> RawBatch:
        """All messages of ``topic`` as one batch, in log-time order (split bags merged)."""
        conns = self.connections(topic)
        names = ", ".join(str(p) for p in self.paths)
        if not conns:
            raise RecordingError(f"no topic {topic} in {names}")
        try:
            batch = self._dispatch(topic, conns)
        except RecordingError:
            raise
        except Exception as exc:  # a damaged chunk or table: say so in one line
            text = " ".join(str(exc).split())
            raise RecordingError(
                f"{names}: {topic}: the recording is truncated or corrupt ({type(exc).__name__}: {text})"
            ) from None
        expected = sum(c.msgcount for c in conns)
        if len(batch) != expected:
            raise RecordingError(
                f"{names}: {topic}: the index lists {expected} messages but {len(batch)} could be "
                "read: the recording is truncated or corrupt"
            )
        if len(batch) and np.any(np.diff(batch.log_ns) < 0):
            batch = batch.take(np.argsort(batch.log_ns, kind="stable"))
        return batch

    def _dispatch(self, topic: str, conns: Sequence[Connection]) -> RawBatch:
        """The storage module's batch; the generic path where it gives up (returns None) or
        finds another number of messages than the index lists (a damaged message index: the
        generic path reads the records themselves, as rosbags does)."""
        expected = sum(c.msgcount for c in conns)
        fast = self._fast(topic, conns)
        if fast is not None and len(fast) == expected:
            return fast
        if not self.is2:
            return generic_storage.raw_from_paths(self.paths, topic)
        assert self._anyreader is not None
        return generic_storage.raw_from_reader(self._anyreader, conns)

    def _fast(self, topic: str, conns: Sequence[Connection]) -> RawBatch | None:
        """The storage module's batch, or None where only the generic path can read it."""
        if not self.is2:
            return ros1_storage.raw_ros1(conns)
        found = storage_files(self.paths[0], self.containers[0])
        if found is None:
            return None
        files, kind = found
        batches = [raw_mcap(f, topic) if kind == "mcap" else raw_sqlite3(f, topic) for f in files]
        real = [b for b in batches if b is not None]
        if len(real) != len(batches):
            return None
        if len(real) == 1:
            return real[0]
        return RawBatch.from_chunks(
            [(b.data, b.starts, b.lengths) for b in real], np.concatenate([b.log_ns for b in real])
        )
