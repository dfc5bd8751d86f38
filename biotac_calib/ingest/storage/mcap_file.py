"""mcap files (standalone or inside a ROS2 bag folder): the summary's chunk and message indexes.

The summary lists every chunk and, per chunk, where each channel's message index lies; a
chunk is decompressed once and its message records are located with numpy. Anything that
does not look as expected (no summary, no chunk index, a record that is not a message of the
channel, an index entry outside its chunk) is left to the generic rosbags path (``raw_mcap``
returns None): a damaged index then reads as rosbags reads it, from the records themselves.
A chunk that cannot be decompressed or fails its CRC is an error naming the file (rosbags
refuses it as well).
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import BinaryIO

import numpy as np

from biotac_calib.core.errors import RecordingError
from biotac_calib.ingest.batch import IntArray, RawBatch, U8Array, compact, u64_at

_OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX = 0x05, 0x06, 0x07


def _decompress(compression: str, payload: bytes, size: int, where: str) -> bytes:
    """A chunk's records; ``where`` (file and chunk offset) names it in errors."""
    if compression == "":
        return payload
    if compression not in ("zstd", "lz4"):
        raise RecordingError(f"{where}: unsupported mcap chunk compression {compression!r}")
    try:
        if compression == "zstd":
            import zstandard

            return zstandard.ZstdDecompressor().decompress(payload, max_output_size=size)
        import lz4.frame

        return bytes(lz4.frame.decompress(payload))
    except Exception as exc:  # zstd.ZstdError, lz4's RuntimeError: damaged compressed bytes
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise RecordingError(
            f"{where} cannot be decompressed ({compression}: {text}): the file is corrupt"
        ) from None


def _index_entries(f: BinaryIO, offset: int) -> IntArray | None:
    """A message index record's (log time, offset) rows, or None when it is not one."""
    if offset < 0:
        return None
    f.seek(offset)
    head = f.read(9 + 2 + 4)
    if len(head) < 15 or head[0] != _OP_MESSAGE_INDEX:
        return None
    (n_bytes,) = struct.unpack_from("<I", head, 11)
    blob = f.read(n_bytes)
    if n_bytes % 16 or len(blob) != n_bytes:
        return None
    return np.frombuffer(blob, "<u8").reshape(-1, 2).astype(np.int64)


def _locate(buf: U8Array, offsets: IntArray, cid: int, log_ns: IntArray
            ) -> tuple[IntArray, IntArray] | None:
    """Starts and lengths of the messages whose records lie at ``offsets`` of a chunk, or None
    when an entry does not point at a whole message record of channel ``cid`` with the log
    time ``log_ns`` the index gives it."""
    if int(offsets.min()) < 0 or int(offsets.max()) + 9 + 22 > buf.size:
        return None
    if np.any(buf[offsets] != _OP_MESSAGE):
        return None
    channel = np.ascontiguousarray(buf[(offsets + 9)[:, None] + np.arange(2)]).view("<u2")[:, 0]
    rec_len = u64_at(buf, offsets + 1)
    lengths = rec_len - 22  # channel u16, sequence u32, log/publish time u64
    starts = offsets + 9 + 22
    if np.any(channel != cid) or np.any(lengths < 0) or np.any(starts + lengths > buf.size):
        return None
    # rosbags takes a record's own log time (and drops records outside their chunk's span):
    # where it disagrees with the index, rosbags' reading is the one to give
    if not np.array_equal(u64_at(buf, offsets + 9 + 6), log_ns):
        return None
    return starts, lengths


def raw_mcap(path: Path, topic: str) -> RawBatch | None:
    """Raw messages of ``topic`` from an mcap file via its chunk and message indexes.

    Returns:
        The batch in chunk order, or None when only the generic path can read the file.

    Raises:
        RecordingError: The summary cannot be read, or a chunk cannot be decompressed or
            fails its CRC (the message names the file).
    """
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
            where = f"{path}: chunk at {ci.chunk_start_offset}"
            if ci.chunk_start_offset < 0 or ci.chunk_length < 9 + 24 + 4 + 4 + 8:
                return None
            f.seek(ci.chunk_start_offset)
            record = f.read(ci.chunk_length)
            if len(record) != ci.chunk_length or record[0] != _OP_CHUNK:
                return None  # a damaged summary, or a truncated file: rosbags tells which
            pos = 9 + 24  # opcode, record length, start/end time, uncompressed size
            (crc,) = struct.unpack_from("<I", record, pos)
            pos += 4
            (clen,) = struct.unpack_from("<I", record, pos)
            if pos + 4 + clen + 8 > len(record):
                return None
            compression = record[pos + 4 : pos + 4 + clen].decode("latin-1")
            pos += 4 + clen
            (rlen,) = struct.unpack_from("<Q", record, pos)
            if pos + 8 + rlen > len(record):
                return None
            blob = _decompress(compression, record[pos + 8 : pos + 8 + rlen], ci.uncompressed_size,
                               where)
            if crc and zlib.crc32(blob) != crc:
                raise RecordingError(f"{where} fails its CRC check: the file is corrupt")
            buf = np.frombuffer(blob, np.uint8)
            for cid in wanted:
                entries = _index_entries(f, ci.message_index_offsets[cid])
                if entries is None:
                    return None
                if not entries.size:
                    continue
                located = _locate(buf, entries[:, 1], cid, entries[:, 0])
                if located is None:
                    return None
                pieces.append(compact(buf, *located))
                times.append(entries[:, 0])
        log_ns = np.concatenate(times) if times else np.zeros(0, np.int64)
        return RawBatch.from_chunks(pieces, log_ns)
