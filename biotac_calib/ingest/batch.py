"""``RawBatch``: the serialized messages of one topic, and the byte helpers the storages share."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]
U8Array = npt.NDArray[np.uint8]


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
                datas.append(compact(buf, starts, lengths)[0])
        lengths_all = (
            np.concatenate([p[2] for p in pieces]).astype(np.int64) if pieces else np.zeros(0, np.int64)
        )
        data = np.concatenate(datas) if datas else np.zeros(0, np.uint8)
        starts_all = np.concatenate([[0], np.cumsum(lengths_all)[:-1]]).astype(np.int64)
        return cls(data=data, starts=starts_all[: lengths_all.size], lengths=lengths_all,
                   log_ns=log_ns.astype(np.int64))

    @classmethod
    def from_messages(cls, messages: Sequence[bytes], log_ns: IntArray) -> RawBatch:
        """Build from one ``bytes`` per message (the storages that hand out messages one by one)."""
        lengths = np.fromiter((len(d) for d in messages), np.int64, len(messages))
        data = np.frombuffer(b"".join(messages), np.uint8)
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)[: len(messages)]
        return cls(data=data, starts=starts, lengths=lengths, log_ns=log_ns)

    def take(self, order: IntArray) -> RawBatch:
        """Messages reordered (or selected) by ``order``."""
        return RawBatch.from_chunks([(self.data, self.starts[order], self.lengths[order])],
                                    self.log_ns[order])


def rows_of(buf: U8Array, starts: IntArray, length: int) -> U8Array:
    """Copy equal-length byte runs ``buf[s:s+length]`` into an m x length array (row copies)."""
    if length == 0:
        return np.zeros((starts.size, 0), np.uint8)
    return np.lib.stride_tricks.sliding_window_view(buf, length)[starts]


def compact(buf: U8Array, starts: IntArray, lengths: IntArray) -> tuple[U8Array, IntArray, IntArray]:
    """The messages' bytes copied out of a chunk buffer, back to back (so the chunk can go)."""
    if starts.size and np.all(lengths == lengths[0]):
        data = rows_of(buf, starts, int(lengths[0])).reshape(-1)
    else:
        data = np.concatenate([buf[s : s + n] for s, n in zip(starts, lengths, strict=True)])
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return data, offsets, lengths.astype(np.int64)


def u32_at(buf: U8Array, offsets: IntArray) -> IntArray:
    """Little-endian uint32 at each offset of ``buf``, as int64."""
    return np.ascontiguousarray(buf[offsets[:, None] + np.arange(4)]).view("<u4")[:, 0].astype(
        np.int64
    )


def u64_at(buf: U8Array, offsets: IntArray) -> IntArray:
    """Little-endian uint64 at each offset of ``buf``, as int64."""
    return np.ascontiguousarray(buf[offsets[:, None] + np.arange(8)]).view("<u8")[:, 0].astype(
        np.int64
    )
