"""mcap files (standalone or inside a ROS2 bag folder): the summary's chunk and message indexes.

The summary lists every chunk and, per chunk, where each channel's message index lies; a
chunk is decompressed once and its message records are located with numpy. Anything that
does not look as expected (no summary, no chunk index, a record that is not a message) is
left to the generic rosbags path (``raw_mcap`` returns None).
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from biotac_calib.errors import RecordingError
from biotac_calib.ingest.batch import IntArray, RawBatch, U8Array, compact, u64_at

_OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX = 0x05, 0x06, 0x07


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


def raw_mcap(path: Path, topic: str) -> RawBatch | None:
    """Raw messages of ``topic`` from an mcap file via its chunk and message indexes.

    Returns:
        The batch in chunk order, or None when only the generic path can read the file.

    Raises:
        RecordingError: The file is truncated or corrupt, or a chunk fails its CRC.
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
            f.seek(ci.chunk_start_offset)
            record = f.read(ci.chunk_length)
            if len(record) != ci.chunk_length or record[0] != _OP_CHUNK:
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
                if len(head) < 15 or head[0] != _OP_MESSAGE_INDEX:
                    return None
                (n_bytes,) = struct.unpack_from("<I", head, 11)
                entries = np.frombuffer(f.read(n_bytes), "<u8").reshape(-1, 2).astype(np.int64)
                if not entries.size:
                    continue
                offsets = entries[:, 1]
                if int(offsets.max()) + 9 > buf.size or np.any(buf[offsets] != _OP_MESSAGE):
                    return None
                rec_len = u64_at(buf, offsets + 1)
                starts = offsets + 9 + 22  # channel u16, sequence u32, log/publish time u64
                lengths = rec_len - 22
                if np.any(starts + lengths > buf.size):
                    raise RecordingError(f"{path}: chunk at {ci.chunk_start_offset} is truncated")
                pieces.append(compact(buf, starts, lengths))
                times.append(entries[:, 0])
        log_ns = np.concatenate(times) if times else np.zeros(0, np.int64)
        return RawBatch.from_chunks(pieces, log_ns)
