"""ROS1 bags: the chunk index read with numpy, one decompression per chunk.

rosbags parses the connection, chunk-info and chunk headers; the per-chunk message index
and the message records inside a chunk are read here as arrays, so both opening and reading
cost per chunk, not per message.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rosbags.rosbag1.reader import Header, RecordType
from rosbags.rosbag1.reader import Reader as Reader1

from biotac_calib.core.errors import RecordingError, param
from biotac_calib.ingest.batch import IntArray, RawBatch, U8Array, compact, rows_of, u32_at

if TYPE_CHECKING:
    from rosbags.interfaces import Connection

MSG_HEADER_LEN = 38  # op=\x02, conn=<u32>, time=<u64>: 8 + 13 + 17 bytes
BUILTINS: dict[str, Any] = {
    name: ([], [("sec", (1, ("int32", 0))), ("nanosec", (1, ("uint32", 0)))])
    for name in ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")
}
"""ROS1 ``time`` / ``duration``: builtins that no embedded definition spells out."""


class Ros1Index(Reader1):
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

    def close_file(self) -> None:
        """Close the bag file (idempotent; the parsed index stays)."""
        if self.bio is not None:
            self.bio.close()
            self.bio = None


def open_indexes(paths: Sequence[Path]) -> list[Ros1Index]:
    """Open every bag's index; on failure the ones already open are closed again."""
    indexes: list[Ros1Index] = []
    try:
        for path in paths:
            index = Ros1Index(path)
            index.open()
            indexes.append(index)
    except BaseException:
        for index in indexes:
            index.close_file()
        raise
    return indexes


def embedded_fielddefs(connections: Sequence[Connection]) -> dict[str, Any]:
    """Definitions embedded in the bags' connection headers, plus the ROS1 builtins.

    Raises:
        RecordingError: An embedded definition does not parse.
    """
    from rosbags.typesys import get_types_from_msg

    fielddefs: dict[str, Any] = dict(BUILTINS)
    for conn in connections:
        if conn.msgdef.data:
            try:
                fielddefs.update(get_types_from_msg(conn.msgdef.data, conn.msgtype))
            except Exception as exc:
                # the parser quotes the whole (multi-line) definition: its first words suffice
                text = " ".join(str(exc).split())
                raise RecordingError(
                    f"{conn.topic}: the embedded definition of {conn.msgtype} does not "
                    f"parse ({text[:120]}{'...' if len(text) > 120 else ''}); give one with "
                    f"{param('msg_dirs')}"
                ) from None
    return fielddefs


def check_digests(connections: Sequence[Connection], store: Any) -> None:
    """Each connection's md5sum against its embedded definition (``store`` holds them), as
    rosbags' reader checks it.

    Raises:
        RecordingError: A definition does not match its md5sum (rosbags refuses such a bag).
    """
    for conn in connections:
        if not (conn.msgdef.data and conn.digest):
            continue
        try:
            have = store.generate_msgdef(conn.msgtype)[1]
        except Exception:  # a nested type is missing: require_definition says which, later
            continue
        if have != conn.digest:
            raise RecordingError(
                f"{conn.topic}: the embedded definition of {conn.msgtype} does not match its "
                f"md5sum ({have} != {conn.digest}): the bag is corrupt"
            )


def time_span(conns: Sequence[Connection]) -> tuple[int, int]:
    """First and last log time over ``conns`` (0, 0 without messages)."""
    spans = []
    for conn in conns:
        owner: Any = conn.owner
        table = owner.table(conn.id)
        if table.size:
            spans.append((int(table[0, 0]), int(table[-1, 0])))
    if not spans:
        return 0, 0
    return min(s[0] for s in spans), max(s[1] for s in spans)


def _header_layout(head: bytes) -> dict[str, tuple[int, int]] | None:
    """Where a message record header's ``op``, ``conn`` and ``time`` values lie (offset, size),
    or None when the header is not exactly those three fields."""
    fields: dict[str, tuple[int, int]] = {}
    pos = 0
    while pos + 4 <= len(head):
        (size,) = struct.unpack_from("<I", head, pos)
        name, eq, _ = head[pos + 4 : pos + 4 + size].partition(b"=")
        if not eq or pos + 4 + size > len(head):
            return None
        start = pos + 4 + len(name) + 1
        fields[name.decode("latin-1")] = (start, pos + 4 + size - start)
        pos += 4 + size
    expected = {"op": 1, "conn": 4, "time": 8}
    if pos != len(head) or {k: v[1] for k, v in fields.items()} != expected:
        return None
    return fields


def _headers_agree(buf: U8Array, offsets: IntArray, conn_id: int, times: IntArray) -> bool:
    """Whether every record at ``offsets`` has the first one's header layout, is a message
    (op 2) of connection ``conn_id`` and carries its index time: what rosbags asserts of each
    record it reads (it refuses the bag otherwise, so then the bag goes to rosbags)."""
    head_len = MSG_HEADER_LEN
    if int(offsets.max()) + 4 + head_len > buf.size:
        return False
    first = int(offsets[0]) + 4
    layout = _header_layout(buf[first : first + head_len].tobytes())
    if layout is None:
        return False
    # Every record's expected header, built from the index, compared with one pass.
    expected = np.empty((offsets.size, head_len), np.uint8)
    expected[:] = buf[first : first + head_len]
    op_at, conn_at, time_at = layout["op"][0], layout["conn"][0], layout["time"][0]
    expected[:, op_at] = 2
    expected[:, conn_at : conn_at + 4] = np.frombuffer(struct.pack("<I", conn_id), np.uint8)
    sec_nsec = np.empty((offsets.size, 2), "<u4")
    sec_nsec[:, 0], sec_nsec[:, 1] = np.divmod(times, 1_000_000_000)
    expected[:, time_at : time_at + 8] = sec_nsec.view(np.uint8)
    return bool(np.array_equal(_records(buf, offsets + 4, head_len), expected))


def _records(buf: U8Array, starts: IntArray, length: int) -> U8Array:
    """``buf[s:s+length]`` for each start as an m x length array: a strided view (no copy)
    when the records are evenly spaced (messages of one length), else row copies."""
    step = int(starts[1] - starts[0]) if starts.size > 1 else 0
    if step >= length and np.all(np.diff(starts) == step):
        return np.lib.stride_tricks.as_strided(buf[int(starts[0]) :], shape=(starts.size, length),
                                               strides=(step, 1), writeable=False)
    return rows_of(buf, starts, length)


def raw_ros1(conns: Sequence[Connection]) -> RawBatch | None:
    """Messages of ``conns`` (one topic, maybe over split bags), in index order.

    Returns:
        The batch, or None when a record has an unusual header or one that disagrees with the
        index (rosbags then walks them, and refuses what it refuses).

    Raises:
        RecordingError: A chunk is truncated.
    """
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
            header_len = u32_at(buf, offsets)
            if np.any(header_len != MSG_HEADER_LEN) or not _headers_agree(buf, offsets, conn.id, sel[:, 0]):
                return None
            data_len = u32_at(buf, offsets + 4 + header_len)
            starts = offsets + 8 + header_len
            if np.any(starts + data_len > buf.size):
                raise RecordingError(f"{owner.path}: chunk at {chunk_pos} is truncated")
            pieces.append(compact(buf, starts, data_len))  # frees the chunk buffer
            times.append(sel[:, 0])
    log_ns = np.concatenate(times) if times else np.zeros(0, np.int64)
    return RawBatch.from_chunks(pieces, log_ns)
