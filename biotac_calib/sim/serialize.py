"""Bulk serialization of fixed-size ROS messages with numpy structured dtypes.

rosbags serializes one message in ~50 us; a 45-minute five-finger cold start has 270,000
``BiotacAll`` messages. Every message the generator writes has a fixed layout once its
array lengths and frame ids are fixed, so the whole stream is one structured numpy array
whose rows are the serialized bytes: ROS1 (packed little endian) or CDR little endian (4-byte
encapsulation header, fields aligned to their size relative to the end of that header).

``check_against_rosbags`` serializes one row with rosbags and compares the bytes; the scenario
writers call it on the first message of every stream, so a layout mistake cannot go unnoticed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

U8Array = npt.NDArray[np.uint8]

CDR_LE_HEADER = (0, 1, 0, 0)
"""Encapsulation header of little-endian plain CDR."""


class Layout:
    """Builder of a structured dtype that is the wire layout of one message.

    Fields are named by their path (``tactiles.0.pdc``). Length prefixes, string bytes and
    the CDR header are constants filled in by ``new``.

    Args:
        cdr: CDR (ROS 2) layout with alignment, else ROS1 packed layout.
    """

    def __init__(self, *, cdr: bool) -> None:
        self.cdr = cdr
        self._pos = 0  # offset in the body (after the CDR header)
        self._names: list[str] = []
        self._formats: list[np.dtype[Any]] = []
        self._offsets: list[int] = []
        self._consts: dict[str, Any] = {}
        if cdr:
            self._names.append("_cdr")
            self._formats.append(np.dtype(("u1", (4,))))
            self._offsets.append(0)
            self._consts["_cdr"] = np.array(CDR_LE_HEADER, np.uint8)

    @property
    def _base(self) -> int:
        return 4 if self.cdr else 0

    def _align(self, size: int) -> None:
        if self.cdr and size > 1:
            self._pos += (-self._pos) % size

    def field(self, name: str, fmt: str, count: int = 0) -> None:
        """A scalar (``count`` 0) or fixed array of ``count`` elements of ``fmt`` (e.g. ``<i2``)."""
        base = np.dtype(fmt)
        self._align(1 if base.kind in "SUV" else base.itemsize)
        dt = np.dtype((fmt, (count,))) if count else base
        self._names.append(name)
        self._formats.append(dt)
        self._offsets.append(self._base + self._pos)
        self._pos += dt.itemsize

    def const(self, name: str, fmt: str, value: Any, count: int = 0) -> None:
        """A field with the same value in every message."""
        self.field(name, fmt, count)
        self._consts[name] = value

    def sequence(self, name: str, fmt: str, count: int) -> None:
        """A variable-length array that always holds ``count`` elements (uint32 length prefix)."""
        self.const(f"{name}#len", "<u4", count)
        if count:
            self.field(name, fmt, count)

    def string(self, name: str, text: str) -> None:
        """A constant string (ROS1: length + bytes; CDR: length incl. NUL + bytes + NUL)."""
        raw = text.encode("utf-8")
        size = len(raw) + (1 if self.cdr else 0)
        self.const(f"{name}#len", "<u4", size)
        if size:
            self.const(name, f"S{size}", raw)

    def ros1_header(self, prefix: str, frame_id: str) -> None:
        """``std_msgs/Header`` of ROS1 (seq, stamp, frame_id)."""
        self.field(f"{prefix}.seq", "<u4")
        self.field(f"{prefix}.sec", "<u4")
        self.field(f"{prefix}.nsec", "<u4")
        self.string(f"{prefix}.frame_id", frame_id)

    def ros2_header(self, prefix: str, frame_id: str) -> None:
        """``std_msgs/Header`` of ROS 2 (stamp, frame_id)."""
        self.field(f"{prefix}.sec", "<i4")
        self.field(f"{prefix}.nsec", "<u4")
        self.string(f"{prefix}.frame_id", frame_id)

    def header(self, prefix: str, frame_id: str) -> None:
        """The header of this layout's ROS version."""
        if self.cdr:
            self.ros2_header(prefix, frame_id)
        else:
            self.ros1_header(prefix, frame_id)

    @property
    def dtype(self) -> np.dtype[Any]:
        """The structured dtype (itemsize = serialized message size)."""
        return np.dtype(
            {
                "names": self._names,
                "formats": self._formats,
                "offsets": self._offsets,
                "itemsize": self._base + self._pos,
            }
        )

    def new(self, n: int) -> np.ndarray:
        """``n`` zeroed messages with the constants filled in."""
        arr = np.zeros(n, dtype=self.dtype)
        for name, value in self._consts.items():
            arr[name] = value
        return arr


def fill_stamp(arr: np.ndarray, prefix: str, t_ns: npt.NDArray[np.int64]) -> None:
    """Write header stamps ``t_ns`` (and ROS1 ``seq`` = message index) into ``arr``."""
    t = np.asarray(t_ns, dtype=np.int64)
    arr[f"{prefix}.sec"] = t // 1_000_000_000
    arr[f"{prefix}.nsec"] = t % 1_000_000_000
    if f"{prefix}.seq" in (arr.dtype.names or ()):
        arr[f"{prefix}.seq"] = np.arange(t.shape[0], dtype=np.uint32)


def rows(arr: np.ndarray) -> U8Array:
    """The messages as an n x size uint8 array (row i is message i's bytes)."""
    return arr.view(np.uint8).reshape(arr.shape[0], arr.dtype.itemsize)


# ---------------------------------------------------------------------------------------------
# Message layouts used by the scenarios


def biotac_all_layout(*, cdr: bool, n_pac: int, n_electrodes: int = 19, frame_id: str = "") -> Layout:
    """``sr_robot_msgs/BiotacAll`` with the current (2019+) ``Biotac``: pac0, pac1, pac[], pdc,
    tac, tdc, electrodes[]; fields ``tactiles.<k>.<name>``."""
    lay = Layout(cdr=cdr)
    lay.header("header", frame_id)
    for k in range(5):
        p = f"tactiles.{k}"
        lay.field(f"{p}.pac0", "<i2")
        lay.field(f"{p}.pac1", "<i2")
        lay.sequence(f"{p}.pac", "<i2", n_pac)
        lay.field(f"{p}.pdc", "<i2")
        lay.field(f"{p}.tac", "<i2")
        lay.field(f"{p}.tdc", "<i2")
        lay.sequence(f"{p}.electrodes", "<i2", n_electrodes)
    return lay


def wrench_stamped_layout(*, cdr: bool, frame_id: str) -> Layout:
    """``geometry_msgs/WrenchStamped``; fields ``force`` and ``torque`` (3 float64 each)."""
    lay = Layout(cdr=cdr)
    lay.header("header", frame_id)
    lay.field("force", "<f8", 3)
    lay.field("torque", "<f8", 3)
    return lay


def apriltags_array_layout(*, cdr: bool, n_detections: int, frame_id: str) -> Layout:
    """``apriltags_ros/AprilTagDetectionArray`` with ``n_detections`` detections; fields
    ``d<k>.id``, ``d<k>.size``, ``d<k>.header.*``, ``d<k>.position`` (3), ``d<k>.orientation``
    (4, x y z w)."""
    lay = Layout(cdr=cdr)
    lay.const("detections#len", "<u4", n_detections)
    for k in range(n_detections):
        p = f"d{k}"
        lay.field(f"{p}.id", "<i4")
        lay.field(f"{p}.size", "<f8")
        lay.header(f"{p}.header", frame_id)
        lay.field(f"{p}.position", "<f8", 3)
        lay.field(f"{p}.orientation", "<f8", 4)
    return lay


def check_against_rosbags(data: bytes | memoryview | U8Array, message: Any, msgtype: str, typestore: Any,
                          *, cdr: bool) -> None:
    """Raise ``AssertionError`` unless rosbags serializes ``message`` to exactly ``data``."""
    ref = typestore.serialize_cdr(message, msgtype) if cdr else typestore.serialize_ros1(
        message, msgtype)
    got = bytes(data)
    if bytes(ref) != got:
        raise AssertionError(
            f"bulk {msgtype} layout differs from rosbags ({len(got)} vs {len(ref)} bytes)"
        )
