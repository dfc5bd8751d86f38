"""Writing recordings (ROS1 bag, ROS2 mcap/sqlite3 folder, standalone .mcap) with rosbags.

Used by the synthetic-recording generator and by tests that build recordings of every
variant. Output is atomic: written beside the target under a temporary name and renamed.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from biotac_calib.core.errors import UsageError
from biotac_calib.ingest.message_types import make_typestore

if TYPE_CHECKING:
    from rosbags.interfaces import Connection
    from rosbags.typesys.store import Typestore

FORMATS = ("bag", "mcap", "mcap-folder", "sqlite3")
"""``bag`` ROS1 file; ``mcap`` standalone ROS2 .mcap file; ``mcap-folder`` and ``sqlite3``
ROS2 bag folders."""


class RecordingWriter:
    """Write messages to a new recording.

    Example:
        with RecordingWriter(path, fmt="bag") as w:
            w.add_topic("/rh/tactile", "sr_robot_msgs/msg/BiotacAll")
            w.write("/rh/tactile", t_ns, msg)

    Messages are built with ``writer.typestore.types[msgtype](...)`` (see ``msg``).

    Args:
        path: Target file (``.bag``, ``.mcap``) or folder (ROS2 bag).
        fmt: One of ``FORMATS``.
        variant: ``sr_robot_msgs/Biotac`` layout to write.
        compression: ROS1 chunk compression ``none``, ``bz2`` or ``lz4``; ROS2 ``none`` or
            ``zstd`` (per file).
        chunk_size: ROS1 chunk size threshold in bytes.
        typestore: Store to serialize with (default: standard + shipped types).
    """

    def __init__(
        self,
        path: Path | str,
        *,
        fmt: str = "bag",
        variant: str = "current",
        compression: str = "none",
        chunk_size: int | None = None,
        typestore: Typestore | None = None,
    ) -> None:
        if fmt not in FORMATS:
            raise UsageError(f"unknown recording format {fmt!r}; choose one of {', '.join(FORMATS)}")
        self.path = Path(path)
        self.fmt = fmt
        self.ros2 = fmt != "bag"
        self.typestore = typestore or make_typestore(ros2=self.ros2, variant=variant)
        self._compression = compression
        self._chunk_size = chunk_size
        self._tmpdir = Path(tempfile.mkdtemp(prefix=".synth-", dir=self.path.parent or "."))
        self._inner = self._tmpdir / ("out.bag" if fmt == "bag" else "out")
        self._writer: Any = None
        self._connections: dict[str, Connection] = {}

    def msg(self, msgtype: str, **fields: Any) -> Any:
        """Build a message of ``msgtype`` from the writer's typestore."""
        return self.typestore.types[msgtype](**fields)

    def header(self, t_ns: int, frame_id: str = "", seq: int = 0) -> Any:
        """A ``std_msgs/Header`` stamped ``t_ns`` (ROS1 headers also carry ``seq``)."""
        types = self.typestore.types
        stamp = types["builtin_interfaces/msg/Time"](sec=int(t_ns) // 1_000_000_000,
                                                    nanosec=int(t_ns) % 1_000_000_000)
        if self.ros2:
            return types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)
        return types["std_msgs/msg/Header"](seq=seq, stamp=stamp, frame_id=frame_id)

    def __enter__(self) -> RecordingWriter:
        if self.fmt == "bag":
            from rosbags.rosbag1 import Writer as Writer1

            w1 = Writer1(self._inner)
            if self._compression in ("bz2", "lz4"):
                w1.set_compression(getattr(Writer1.CompressionFormat, self._compression.upper()))
            elif self._compression != "none":
                raise UsageError(f"ROS1 compression must be none, bz2 or lz4, not {self._compression}")
            if self._chunk_size:
                w1.chunk_threshold = self._chunk_size
            self._writer = w1
        else:
            from rosbags.rosbag2 import StoragePlugin
            from rosbags.rosbag2 import Writer as Writer2
            from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

            plugin = StoragePlugin.SQLITE3 if self.fmt == "sqlite3" else StoragePlugin.MCAP
            w2 = Writer2(self._inner, version=9, storage_plugin=plugin)
            if self._compression == "zstd":
                w2.set_compression(CompressionMode.FILE, CompressionFormat.ZSTD)
            elif self._compression != "none":
                raise UsageError(f"ROS2 compression must be none or zstd, not {self._compression}")
            self._writer = w2
        self._writer.open()
        return self

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Declare ``topic`` with ``msgtype`` (definition embedded in the recording)."""
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.typestore
        )

    def write(self, topic: str, t_ns: int, message: Any) -> None:
        """Serialize ``message`` and write it at log time ``t_ns``."""
        conn = self._connections[topic]
        if self.ros2:
            data = self.typestore.serialize_cdr(message, conn.msgtype)
        else:
            data = self.typestore.serialize_ros1(message, conn.msgtype)
        self._writer.write(conn, int(t_ns), data)

    def write_raw(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Write already serialized bytes (for tests of malformed messages)."""
        self._writer.write(self._connections[topic], int(t_ns), data)

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            if exc_type is not None:
                return
            self._writer.close()
            self._publish()
        finally:
            shutil.rmtree(self._tmpdir, ignore_errors=True)

    def _publish(self) -> None:
        if self.fmt == "bag":
            src = self._inner
        elif self.fmt == "mcap":
            src = next(self._inner.glob("*.mcap"))
        else:
            src = self._inner
        if self.path.is_dir():
            shutil.rmtree(self.path)
        elif self.path.exists():
            self.path.unlink()
        if self.fmt in ("mcap-folder", "sqlite3"):
            # rosbag2 names the storage file after the folder: keep that true after the move.
            for f in src.iterdir():
                if f.suffix in (".mcap", ".db3"):
                    f.rename(src / f"{self.path.name}{f.suffix}")
            meta = src / "metadata.yaml"
            meta.write_text(meta.read_text().replace("out.", f"{self.path.name}."))
        src.rename(self.path)
