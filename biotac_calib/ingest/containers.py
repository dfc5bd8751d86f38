"""Containers: open any supported recording and pull raw message bytes out in bulk.

``rosbags.highlevel.AnyReader`` opens every container, parses indexes and embedded message
definitions and lists the topics. Pulling the raw bytes of one topic message by message through
it costs more than decoding them in bulk, so the raw bytes are taken straight from the storage
where its layout allows it:

- ROS1: rosbags' parsed chunk index, one decompression per chunk, message offsets vectorized;
- mcap (standalone or in a bag folder): the summary's chunk index and message index records;
- sqlite3: one SQL query per topic.

Anything else (file-compressed ROS2 bags, chunks whose records do not look as expected)
falls back to ``AnyReader.messages()``, which gives the same bytes.
"""

from __future__ import annotations

import sqlite3
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from rosbags.rosbag1.reader import Header, RecordType
from rosbags.rosbag1.reader import Reader as Reader1

from biotac_calib.errors import MessageDefinitionError, RecordingError, UsageError
from biotac_calib.ingest.recording import SourceFile, TopicInfo

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection

IntArray = npt.NDArray[np.int64]
U8Array = npt.NDArray[np.uint8]

_ROS1_MSG_HEADER_LEN = 38
_ROS1_BUILTINS: dict[str, Any] = {
    name: ([], [("sec", (1, ("int32", 0))), ("nanosec", (1, ("uint32", 0)))])
    for name in ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")
}  # op=\x02, conn=<u32>, time=<u64>: 8 + 13 + 17 bytes


@dataclass
class RawBatch:
    """Serialized messages of one topic, in log-time order.

    Attributes:
        data: All message bytes, concatenated.
        starts: Offset of each message in ``data``.
        lengths: Length of each message.
        log_ns: Receive (log) time of each message.
    """

    data: U8Array
    starts: IntArray
    lengths: IntArray
    log_ns: IntArray

    def __len__(self) -> int:
        return int(self.starts.shape[0])

    @classmethod
    def from_chunks(
        cls, pieces: Sequence[tuple[U8Array, IntArray, IntArray]], log_ns: IntArray
    ) -> RawBatch:
        """Build from (buffer, starts, lengths) pieces; messages keep the pieces' order."""
        datas: list[U8Array] = []
        for buf, starts, lengths in pieces:
            if not starts.size:
                continue
            contiguous = starts[0] == 0 and np.array_equal(starts[1:], np.cumsum(lengths)[:-1])
            if contiguous and buf.size == int(lengths.sum()):
                datas.append(buf)  # already compact: no copy
            else:
                datas.append(_compact(buf, starts, lengths)[0])
        lengths_all = (
            np.concatenate([p[2] for p in pieces]).astype(np.int64) if pieces else np.zeros(0, np.int64)
        )
        data = np.concatenate(datas) if datas else np.zeros(0, np.uint8)
        starts_all = np.concatenate([[0], np.cumsum(lengths_all)[:-1]]).astype(np.int64)
        return cls(data=data, starts=starts_all[: lengths_all.size], lengths=lengths_all,
                   log_ns=log_ns.astype(np.int64))

    def take(self, order: IntArray) -> RawBatch:
        """Messages reordered (or selected) by ``order``."""
        return RawBatch.from_chunks([(self.data, self.starts[order], self.lengths[order])],
                                    self.log_ns[order])


def rows_of(buf: U8Array, starts: IntArray, length: int) -> U8Array:
    """Copy equal-length byte runs ``buf[s:s+length]`` into an m x length array (row copies)."""
    if length == 0:
        return np.zeros((starts.size, 0), np.uint8)
    return np.lib.stride_tricks.sliding_window_view(buf, length)[starts]


def _compact(buf: U8Array, starts: IntArray, lengths: IntArray) -> tuple[U8Array, IntArray, IntArray]:
    """The messages' bytes copied out of a chunk buffer, back to back (so the chunk can go)."""
    if starts.size and np.all(lengths == lengths[0]):
        data = rows_of(buf, starts, int(lengths[0])).reshape(-1)
    else:
        data = np.concatenate([buf[s : s + n] for s, n in zip(starts, lengths, strict=True)])
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return data, offsets, lengths.astype(np.int64)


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


def _u32(buf: U8Array, offsets: IntArray) -> IntArray:
    return np.ascontiguousarray(buf[offsets[:, None] + np.arange(4)]).view("<u4")[:, 0].astype(
        np.int64
    )


def _u64(buf: U8Array, offsets: IntArray) -> IntArray:
    return np.ascontiguousarray(buf[offsets[:, None] + np.arange(8)]).view("<u8")[:, 0].astype(
        np.int64
    )


class _Ros1Index(Reader1):
    """rosbags' ROS1 reader with the per-chunk message index read by numpy.

    rosbags builds one Python tuple per message while opening; here each index record
    becomes one int64 array (time, chunk position, offset), so opening costs per chunk, not
    per message. Connection, chunk-info and chunk headers are parsed by rosbags itself.
    """

    def open(self) -> None:
        self.np_index: dict[int, list[IntArray]] = {}
        self.bio = self.path.open("rb")
        try:
            magic = self.bio.readline()
            if not magic:
                raise RecordingError(f"{self.path}: the file is empty")
            if magic != b"#ROSBAG V2.0\n":
                raise RecordingError(f"{self.path}: not a ROS1 bag (version 2.0) file")
            header = Header.read(self.bio, RecordType.BAGHEADER)
            index_pos = header.get_uint64("index_pos")
            conn_count = header.get_uint32("conn_count")
            chunk_count = header.get_uint32("chunk_count")
            if "encryptor" in header and header.get_string("encryptor"):
                raise RecordingError(f"{self.path}: encrypted bags are not supported")
            if index_pos == 0:
                raise RecordingError(
                    f"{self.path}: the bag has no index (truncated while recording?); "
                    "run `rosbag reindex` on it"
                )
            if index_pos >= self.path.stat().st_size:
                raise RecordingError(
                    f"{self.path}: the bag is truncated (its index lies past the end of the file); "
                    "run `rosbag reindex` on it"
                )
            self.bio.seek(index_pos)
            self.connections = [self.read_connection() for _ in range(conn_count)]
            self.chunk_infos = [self.read_chunk_info() for _ in range(chunk_count)]
            self.chunks = {}
            for info in self.chunk_infos:
                self.bio.seek(info.pos)
                self.chunks[info.pos] = self.read_chunk()
                for _ in range(len(info.connection_counts)):
                    self._read_index_record(info.pos)
            self.connections = [
                c._replace(msgcount=sum(len(a) for a in self.np_index.get(c.id, [])))
                for c in self.connections
            ]
        except RecordingError:
            self.bio.close()
            raise
        except Exception as exc:
            self.bio.close()
            raise RecordingError(
                f"{self.path}: the bag is truncated or corrupt ({' '.join(map(str, exc.args))})"
            ) from None

    def _read_index_record(self, chunk_pos: int) -> None:
        assert self.bio is not None
        header = Header.read(self.bio, RecordType.IDXDATA)
        if header.get_uint32("ver") != 1:
            raise RecordingError(f"{self.path}: unsupported index version")
        conn = header.get_uint32("conn")
        count = header.get_uint32("count")
        size = struct.unpack("<I", self.bio.read(4))[0]
        blob = self.bio.read(size)
        if size != count * 12 or len(blob) != size:
            raise RecordingError(f"{self.path}: index data at chunk {chunk_pos} is truncated")
        raw = np.frombuffer(blob, "<u4").reshape(-1, 3).astype(np.int64)
        table = np.empty((count, 3), np.int64)
        table[:, 0] = raw[:, 0] * 1_000_000_000 + raw[:, 1]
        table[:, 1] = chunk_pos
        table[:, 2] = raw[:, 2]
        self.np_index.setdefault(conn, []).append(table)

    def table(self, conn_id: int) -> IntArray:
        """Index of one connection: rows (time, chunk position, offset), time-sorted."""
        parts = self.np_index.get(conn_id, [])
        if not parts:
            return np.zeros((0, 3), np.int64)
        table = np.concatenate(parts)
        return table[np.argsort(table[:, 0], kind="stable")]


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
        self._ros1: list[_Ros1Index] = []
        self._connections: list[Connection] = []
        self.fielddefs: dict[str, Any] = {}
        self._fallback: dict[str, Any] | None = None
        self._store: Any = None

    # -- opening ---------------------------------------------------------------------------
    def __enter__(self) -> Source:
        from rosbags.typesys import get_types_from_msg

        if self.is2:
            reader = self._open_anyreader()
            self._connections = list(reader.connections)
            self.fielddefs = dict(reader.typestore.fielddefs)
        else:
            try:
                for path in self.paths:
                    index = _Ros1Index(path)
                    index.open()
                    self._ros1.append(index)
            except BaseException:
                self.__exit__(None, None, None)
                raise
            self._connections = [c for r in self._ros1 for c in r.connections]
            # ROS1 `time`/`duration` are builtins that no embedded definition spells out.
            self.fielddefs.update(_ROS1_BUILTINS)
            for conn in self._connections:
                if conn.msgdef.data:
                    try:
                        self.fielddefs.update(get_types_from_msg(conn.msgdef.data, conn.msgtype))
                    except Exception as exc:
                        raise RecordingError(
                            f"{conn.topic}: the embedded definition of {conn.msgtype} does not "
                            f"parse ({exc}); give one with --msg-dir"
                        ) from None
        if self.msg_dirs:
            from biotac_calib.ingest.types import load_msg_dir

            user: dict[str, Any] = {}
            for folder in self.msg_dirs:
                user.update(load_msg_dir(folder))
            self.fielddefs = {**user, **self.fielddefs}
        return self

    def _open_anyreader(self) -> AnyReader:
        from rosbags.highlevel import AnyReader

        from biotac_calib.ingest.types import make_typestore

        try:
            reader = AnyReader(self.paths)
            try:
                reader.open()
            except Exception as exc:
                if "no type definitions" not in str(exc):
                    raise
                # No embedded definitions (common for sqlite3): shipped + --msg-dir types.
                store = make_typestore(ros2=self.is2, msg_dirs=self.msg_dirs)
                reader = AnyReader(self.paths, default_typestore=store)
                reader.open()
        except RecordingError:
            raise
        except Exception as exc:
            raise RecordingError(self._open_error(exc)) from None
        self._anyreader = reader
        return reader

    def _open_error(self, exc: Exception) -> str:
        names = ", ".join(str(p) for p in self.paths)
        # rosbags' messages can span lines (YAML parser output): errors here are one line.
        text = " ".join(" ".join(str(a) for a in exc.args).split()) or type(exc).__name__
        low = text.lower()
        if any(k in low for k in ("magic", "header", "truncat", "unexpected end", "eof", "damaged",
                                  "invalid", "database disk image", "not a database", "crc",
                                  "record")):
            return f"{names}: the file is truncated or corrupt ({text})"
        return f"{names}: cannot read the recording ({text})"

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
            if index.bio is not None:
                index.bio.close()
                index.bio = None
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
        if self.is2:
            # ROS2 storages report no per-topic span cheaply; the bag's span is close enough
            # for listing, and decoded streams carry exact times.
            assert self._anyreader is not None
            if not sum(c.msgcount for c in conns):
                return 0, 0
            return int(self._anyreader.start_time), int(self._anyreader.end_time - 1)
        spans = []
        for conn in conns:
            owner: Any = conn.owner
            table = owner.table(conn.id)
            if table.size:
                spans.append((int(table[0, 0]), int(table[-1, 0])))
        if not spans:
            return 0, 0
        return min(s[0] for s in spans), max(s[1] for s in spans)

    def _fallback_defs(self) -> dict[str, Any]:
        if self._fallback is None:
            from biotac_calib.ingest.types import make_typestore

            self._fallback = dict(make_typestore(ros2=self.is2).fielddefs)
        return self._fallback

    def require_definition(self, topic: str, msgtype: str) -> None:
        """Fill ``msgtype``'s missing (nested) definitions from the shipped set, or raise.

        Raises:
            MessageDefinitionError: Neither the recording, --msg-dir nor the shipped set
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
                f"in the recording or the shipped set; pass --msg-dir FOLDER holding "
                f"{pkg}/msg/{name}.msg"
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

    def deserialize(self, raw: bytes, msgtype: str) -> Any:
        """Generic deserialization (rosbags) with the recording's definitions."""
        if self._store is None:
            from rosbags.typesys import Stores, get_typestore

            store = get_typestore(Stores.EMPTY)
            store.register(self.fielddefs)
            self._store = store
        if self.is2:
            return self._store.deserialize_cdr(raw, msgtype)
        return self._store.deserialize_ros1(raw, msgtype)

    # -- raw bytes -------------------------------------------------------------------------
    def raw(self, topic: str) -> RawBatch:
        """All messages of ``topic`` as one batch, in log-time order (split bags merged)."""
        conns = self.connections(topic)
        if not conns:
            raise RecordingError(f"no topic {topic} in the recording")
        try:
            batch = self._raw_ros2(conns) if self.is2 else self._raw_ros1(conns)
        except RecordingError:
            raise
        except Exception as exc:  # a damaged chunk or table: say so in one line
            raise RecordingError(
                f"{topic}: the recording is truncated or corrupt ({type(exc).__name__}: {exc})"
            ) from None
        expected = sum(c.msgcount for c in conns)
        if len(batch) != expected:
            raise RecordingError(
                f"{topic}: the index lists {expected} messages but {len(batch)} could be read: "
                "the recording is truncated or corrupt"
            )
        if len(batch) and np.any(np.diff(batch.log_ns) < 0):
            batch = batch.take(np.argsort(batch.log_ns, kind="stable"))
        return batch

    def _raw_generic(self, conns: Sequence[Connection]) -> RawBatch:
        from rosbags.highlevel import AnyReader

        datas: list[bytes] = []
        times: list[int] = []
        if self.is2:
            assert self._anyreader is not None
            for _, t, raw in self._anyreader.messages(connections=conns):
                datas.append(bytes(raw))
                times.append(t)
        else:
            topic = conns[0].topic
            with AnyReader(self.paths) as reader:
                wanted = [c for c in reader.connections if c.topic == topic]
                for _, t, raw in reader.messages(connections=wanted):
                    datas.append(bytes(raw))
                    times.append(t)
        lengths = np.fromiter((len(d) for d in datas), np.int64, len(datas))
        data = np.frombuffer(b"".join(datas), np.uint8)
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)[: len(datas)]
        return RawBatch(data=data, starts=starts, lengths=lengths, log_ns=np.asarray(times, np.int64))

    def _raw_ros1(self, conns: Sequence[Connection]) -> RawBatch:
        pieces: list[tuple[U8Array, IntArray, IntArray]] = []
        times: list[IntArray] = []
        for conn in conns:
            owner: Any = conn.owner
            table = owner.table(conn.id)
            for chunk_pos in np.unique(table[:, 1]):
                sel = table[table[:, 1] == chunk_pos]
                chunk = owner.chunks[int(chunk_pos)]
                owner.bio.seek(chunk.datapos)
                payload = owner.bio.read(chunk.datasize)
                if len(payload) != chunk.datasize:
                    raise RecordingError(f"{owner.path}: chunk at {chunk_pos} is truncated")
                buf = np.frombuffer(chunk.decompressor(payload), np.uint8)
                offsets = sel[:, 2]
                if int(offsets.max()) + 8 > buf.size:
                    raise RecordingError(f"{owner.path}: chunk at {chunk_pos} is truncated")
                header_len = _u32(buf, offsets)
                if np.any(header_len != _ROS1_MSG_HEADER_LEN):
                    return self._raw_generic(conns)  # unusual records: let rosbags walk them
                data_len = _u32(buf, offsets + 4 + header_len)
                starts = offsets + 8 + header_len
                if np.any(starts + data_len > buf.size):
                    raise RecordingError(f"{owner.path}: chunk at {chunk_pos} is truncated")
                pieces.append(_compact(buf, starts, data_len))  # frees the chunk buffer
                times.append(sel[:, 0])
        log_ns = np.concatenate(times) if times else np.zeros(0, np.int64)
        return RawBatch.from_chunks(pieces, log_ns)

    def _storage_files(self) -> tuple[list[Path], str] | None:
        """Storage files and kind (mcap/sqlite3), or None when only the generic path works."""
        path, container = self.paths[0], self.containers[0]
        if container == "mcap":
            return [path], "mcap"
        if container == "sqlite3":
            return [path], "sqlite3"
        import yaml

        meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        if meta.get("compression_mode"):
            return None
        files = [path / f for f in meta.get("relative_file_paths", [])]
        kind = meta.get("storage_identifier")
        if kind not in ("mcap", "sqlite3") or not all(f.is_file() for f in files):
            return None
        return files, kind

    def _raw_ros2(self, conns: Sequence[Connection]) -> RawBatch:
        found = self._storage_files()
        if found is None:
            return self._raw_generic(conns)
        files, kind = found
        topic = conns[0].topic
        batches = [
            (_raw_mcap(f, topic) if kind == "mcap" else _raw_sqlite(f, topic)) for f in files
        ]
        if any(b is None for b in batches):
            return self._raw_generic(conns)
        real = [b for b in batches if b is not None]
        if len(real) == 1:
            return real[0]
        return RawBatch.from_chunks(
            [(b.data, b.starts, b.lengths) for b in real], np.concatenate([b.log_ns for b in real])
        )


def _raw_sqlite(path: Path, topic: str) -> RawBatch:
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        rows = con.execute(
            "SELECT m.timestamp, m.data FROM messages m JOIN topics t ON m.topic_id = t.id "
            "WHERE t.name = ? ORDER BY m.timestamp, m.id",
            (topic,),
        ).fetchall()
    finally:
        con.close()
    times = np.fromiter((r[0] for r in rows), np.int64, len(rows))
    lengths = np.fromiter((len(r[1]) for r in rows), np.int64, len(rows))
    data = np.frombuffer(b"".join(r[1] for r in rows), np.uint8)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)[: len(rows)]
    return RawBatch(data=data, starts=starts, lengths=lengths, log_ns=times)


def _decompress(compression: str, payload: bytes, size: int) -> bytes:
    if compression == "":
        return payload
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(payload, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return bytes(lz4.frame.decompress(payload))
    raise RecordingError(f"unsupported mcap chunk compression {compression!r}")


def _raw_mcap(path: Path, topic: str) -> RawBatch | None:
    """Raw messages of ``topic`` from an mcap file via its chunk and message indexes."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        try:
            summary = make_reader(f).get_summary()
        except Exception as exc:
            raise RecordingError(f"{path}: the mcap file is truncated or corrupt ({exc})") from None
        if summary is None or not summary.chunk_indexes:
            return None
        channel_ids = [cid for cid, ch in summary.channels.items() if ch.topic == topic]
        pieces: list[tuple[U8Array, IntArray, IntArray]] = []
        times: list[IntArray] = []
        for ci in sorted(summary.chunk_indexes, key=lambda c: (c.message_start_time, c.chunk_start_offset)):
            wanted = [cid for cid in channel_ids if cid in ci.message_index_offsets]
            if not wanted:
                continue
            f.seek(ci.chunk_start_offset)
            record = f.read(ci.chunk_length)
            if len(record) != ci.chunk_length or record[0] != 0x06:
                raise RecordingError(f"{path}: chunk at {ci.chunk_start_offset} is truncated")
            pos = 9 + 24  # opcode, record length, start/end time, uncompressed size
            (crc,) = struct.unpack_from("<I", record, pos)
            pos += 4
            (clen,) = struct.unpack_from("<I", record, pos)
            compression = record[pos + 4 : pos + 4 + clen].decode()
            pos += 4 + clen
            (rlen,) = struct.unpack_from("<Q", record, pos)
            blob = _decompress(compression, record[pos + 8 : pos + 8 + rlen], ci.uncompressed_size)
            if crc and zlib.crc32(blob) != crc:
                raise RecordingError(
                    f"{path}: chunk at {ci.chunk_start_offset} fails its CRC check: the file is corrupt"
                )
            buf = np.frombuffer(blob, np.uint8)
            for cid in wanted:
                f.seek(ci.message_index_offsets[cid])
                head = f.read(9 + 2 + 4)
                if len(head) < 15 or head[0] != 0x07:
                    return None
                (n_bytes,) = struct.unpack_from("<I", head, 11)
                entries = np.frombuffer(f.read(n_bytes), "<u8").reshape(-1, 2).astype(np.int64)
                if not entries.size:
                    continue
                offsets = entries[:, 1]
                if int(offsets.max()) + 9 > buf.size or np.any(buf[offsets] != 0x05):
                    return None
                rec_len = _u64(buf, offsets + 1)
                starts = offsets + 9 + 22  # channel u16, sequence u32, log/publish time u64
                lengths = rec_len - 22
                if np.any(starts + lengths > buf.size):
                    raise RecordingError(f"{path}: chunk at {ci.chunk_start_offset} is truncated")
                pieces.append(_compact(buf, starts, lengths))
                times.append(entries[:, 0])
        log_ns = np.concatenate(times) if times else np.zeros(0, np.int64)
        return RawBatch.from_chunks(pieces, log_ns)
