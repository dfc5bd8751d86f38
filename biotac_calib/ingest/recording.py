"""The columnar, typed result of ingest: what every later stage consumes.

Arrays are numpy and read-only; times are int64 nanoseconds (``t_ns``) on one clock, the
header stamp by default or the bag's receive (log) time on request.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

FINGERS: tuple[str, ...] = ("ff", "mf", "rf", "lf", "th")
"""Finger order of ``sr_robot_msgs/BiotacAll.tactiles[0..4]``."""

IntArray = npt.NDArray[np.int64]
I16Array = npt.NDArray[np.int16]
FloatArray = npt.NDArray[np.float64]


def _freeze(*arrays: np.ndarray) -> None:
    for array in arrays:
        array.setflags(write=False)


@dataclass(frozen=True)
class SensorStream:
    """One BioTac's samples in time order.

    Attributes:
        id: Sensor id: finger (``ff`` .. ``th``, ``lh_ff`` .. for a left hand) or ``bt<position>``
            for ``biotac_sensors/BioTacHand``.
        topic: Topic the samples came from.
        msgtype: Message type of that topic.
        t_ns: Sample times, int64 ns, non-decreasing.
        electrodes: Electrode counts, int16, n x 19 (24 on a BioTac SP).
        pdc: Static fluid pressure counts, int16, n.
        tdc: Temperature counts, int16, n.
        tac: Thermal flux counts, int16, n.
        pac0: First buffered pac sample (BiotacAll) or first of ``pac_data``, int16, n.
        pac1: Second buffered pac sample, int16, n.
        pac_values: All pac samples of all messages, concatenated, int16.
        pac_offsets: Row i's pac samples are ``pac_values[pac_offsets[i]:pac_offsets[i + 1]]``.
        serial: Sensor serial where the message carries one.
    """

    id: str
    topic: str
    msgtype: str
    t_ns: IntArray
    electrodes: I16Array
    pdc: I16Array
    tdc: I16Array
    tac: I16Array
    pac0: I16Array
    pac1: I16Array
    pac_values: I16Array
    pac_offsets: IntArray
    serial: str | None = None

    def __post_init__(self) -> None:
        n = self.t_ns.shape[0]
        for name in ("electrodes", "pdc", "tdc", "tac", "pac0", "pac1"):
            if getattr(self, name).shape[0] != n:
                raise ValueError(f"{name} has {getattr(self, name).shape[0]} rows, t_ns has {n}")
        if self.pac_offsets.shape[0] != n + 1:
            raise ValueError("pac_offsets must have one entry more than t_ns")
        _freeze(self.t_ns, self.electrodes, self.pdc, self.tdc, self.tac, self.pac0, self.pac1,
                self.pac_values, self.pac_offsets)

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def n_electrodes(self) -> int:
        """Electrodes per sample (19, or 24 on a BioTac SP)."""
        return int(self.electrodes.shape[1])

    @property
    def pac(self) -> I16Array:
        """Pac samples as an n x k array; needs the same count in every message."""
        counts = np.diff(self.pac_offsets)
        if counts.size and not np.all(counts == counts[0]):
            raise ValueError("pac sample count varies between messages; use pac_values")
        k = int(counts[0]) if counts.size else 0
        return self.pac_values.reshape(len(self), k)

    def slice(self, start: int, stop: int) -> SensorStream:
        """Samples ``start:stop`` as a new stream."""
        offs = self.pac_offsets[start : stop + 1]
        return SensorStream(
            id=self.id, topic=self.topic, msgtype=self.msgtype,
            t_ns=self.t_ns[start:stop].copy(), electrodes=self.electrodes[start:stop].copy(),
            pdc=self.pdc[start:stop].copy(), tdc=self.tdc[start:stop].copy(),
            tac=self.tac[start:stop].copy(), pac0=self.pac0[start:stop].copy(),
            pac1=self.pac1[start:stop].copy(),
            pac_values=self.pac_values[offs[0] : offs[-1]].copy() if offs.size else
            self.pac_values[:0].copy(),
            pac_offsets=(offs - offs[0]).copy() if offs.size else np.zeros(1, np.int64),
            serial=self.serial,
        )


@dataclass(frozen=True)
class Wrench:
    """Force/torque samples of one ``geometry_msgs/WrenchStamped`` topic.

    Attributes:
        topic: Topic name.
        frame_id: Header frame of the first message.
        t_ns: Sample times, int64 ns.
        force_n: Forces, n x 3, newtons.
        torque_nm: Torques, n x 3, newton metres.
    """

    topic: str
    frame_id: str
    t_ns: IntArray
    force_n: FloatArray
    torque_nm: FloatArray

    def __post_init__(self) -> None:
        _freeze(self.t_ns, self.force_n, self.torque_nm)

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


@dataclass(frozen=True)
class TagPoses:
    """Poses of one AprilTag id in the camera frame.

    Attributes:
        tag_id: Tag id.
        frame_id: Camera frame.
        t_ns: Detection times, int64 ns.
        translation_m: Positions, n x 3, metres.
        quaternion_xyzw: Orientations, n x 4, x y z w.
    """

    tag_id: int
    frame_id: str
    t_ns: IntArray
    translation_m: FloatArray
    quaternion_xyzw: FloatArray

    def __post_init__(self) -> None:
        _freeze(self.t_ns, self.translation_m, self.quaternion_xyzw)

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a recording as found in its index."""

    name: str
    msgtype: str
    count: int
    first_ns: int
    last_ns: int

    @property
    def rate_hz(self) -> float:
        """Mean message rate over the topic's span (0 for fewer than two messages)."""
        span = (self.last_ns - self.first_ns) / 1e9
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0


@dataclass(frozen=True)
class SourceFile:
    """One input file (or bag folder) with its size in bytes."""

    path: Path
    size: int
    container: str


@dataclass(frozen=True)
class ReadStats:
    """How many messages one reading read, used and skipped, and why.

    Attributes:
        read: Messages read: every message of the topics decoded (BioTac, wrench, tags).
        skipped: Messages left out whole, by reason: ``undecodable`` (rosbags cannot
            deserialize them either).
        left_out: Samples left out of a sensor's stream (the message is used for the other
            sensors), by sensor id, then reason: ``corrupt`` (a count outside the 12-bit range
            0..4095, or a BioTacHand slot naming another sensor), ``unplugged`` (the unplugged
            pattern in a stream that is otherwise plugged).
    """

    read: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    left_out: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def used(self) -> int:
        """Messages used (read and not skipped)."""
        return self.read - self.skipped_total

    @property
    def skipped_total(self) -> int:
        """Messages skipped, every reason."""
        return sum(self.skipped.values())

    @property
    def left_out_total(self) -> int:
        """Samples left out, every sensor and reason."""
        return sum(sum(reasons.values()) for reasons in self.left_out.values())

    @property
    def lost(self) -> bool:
        """Whether anything was skipped or left out (``strict`` refuses that)."""
        return bool(self.skipped_total or self.left_out_total)

    def line(self) -> str:
        """One line: ``read 4927 messages, used 4927, skipped 0`` and what was left out, why."""
        text = f"read {self.read} messages, used {self.used}, skipped {self.skipped_total}"
        if self.skipped_total:
            text += " (" + ", ".join(f"{k} {v}" for k, v in sorted(self.skipped.items())) + ")"
        if self.left_out_total:
            parts = [f"{sid} {reason} {count}" for sid, reasons in sorted(self.left_out.items())
                     for reason, count in sorted(reasons.items())]
            text += f"; left out {self.left_out_total} samples ({', '.join(parts)})"
        return text

    def as_dict(self) -> dict[str, Any]:
        """The counts as JSON-ready data (the ``messages`` entry of a command's ``--json``)."""
        return {"read": self.read, "used": self.used, "skipped": self.skipped_total,
                "skipped_by_reason": dict(sorted(self.skipped.items())),
                "samples_left_out": {sid: dict(sorted(r.items()))
                                     for sid, r in sorted(self.left_out.items())}}


@dataclass(frozen=True)
class Recording:
    """Everything ingest extracted from one or several (split) recordings.

    Attributes:
        sources: Input files in the order given.
        topics: All topics of the inputs, sorted by name.
        sensors: BioTac streams by sensor id, in finger / position order.
        unplugged: Ids of sensors that read as unplugged (pdc -9784, tac 32518, zero
            electrodes) and were therefore left out of ``sensors``.
        wrench: The selected wrench stream, if any.
        tags: Tag poses by tag id.
        time_source: ``header`` or ``log``: the time source asked for.
        warnings: Things the user should know (time fallback, skipped messages).
        decoded_fast: Messages decoded by the bulk decoder.
        decoded_generic: Messages decoded by the generic deserializer.
        time_sources: The time source each decoded topic's times come from: ``log`` where
            the header stamps were zero and the receive time stood in.
        counts: Messages read, used and skipped (``ReadStats``).
    """

    sources: tuple[SourceFile, ...]
    topics: tuple[TopicInfo, ...]
    sensors: dict[str, SensorStream]
    unplugged: tuple[str, ...] = ()
    wrench: Wrench | None = None
    tags: dict[int, TagPoses] = field(default_factory=dict)
    time_source: str = "header"
    warnings: tuple[str, ...] = ()
    decoded_fast: int = 0
    decoded_generic: int = 0
    time_sources: dict[str, str] = field(default_factory=dict)
    counts: ReadStats = field(default_factory=ReadStats)

    @property
    def time_source_used(self) -> str:
        """The time source the times come from: ``header``, ``log``, or ``mixed`` when some
        topics fell back to the receive time and others did not."""
        used = set(self.time_sources.values())
        if not used:
            return self.time_source
        return used.pop() if len(used) == 1 else "mixed"

    @property
    def start_ns(self) -> int:
        """Earliest sample time over sensors, wrench and tags (0 when empty)."""
        firsts = [int(s.t_ns[0]) for s in self.sensors.values() if len(s)]
        if self.wrench is not None and len(self.wrench):
            firsts.append(int(self.wrench.t_ns[0]))
        firsts += [int(t.t_ns[0]) for t in self.tags.values() if len(t)]
        return min(firsts) if firsts else 0

    def sensor(self, sensor_id: str) -> SensorStream:
        """The stream of ``sensor_id``; raises an UnknownSensorError naming the ids that exist."""
        from biotac_calib.core.errors import UnknownSensorError, param

        try:
            return self.sensors[sensor_id]
        except KeyError:
            have = ", ".join(self.sensors) or "none"
            why = " reads as unplugged" if sensor_id in self.unplugged else ""
            raise UnknownSensorError(
                f"no BioTac sensor {sensor_id!r} in the recording{why} (sensors: {have}); "
                f"pick one with {param('sensor_id')}",
            ) from None
