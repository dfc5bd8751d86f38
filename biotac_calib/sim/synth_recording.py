"""Recording plumbing shared by the scenarios: topics, message streams, the writer, YAML.

A scenario's arrays (``Synthesis``) are written by ``write_synthesis``: the recording through
``biotac_calib.ingest.recording_writer.RecordingWriter`` (messages serialized in bulk, see
``biotac_calib.sim.serialize``; the first message of every stream is checked against rosbags'
serializer), then ``<stem>.rig.yaml`` and ``<stem>.truth.yaml`` beside it.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import UsageError
from biotac_calib.core.files import atomic_write_text
from biotac_calib.core.sidecars import sidecar_paths
from biotac_calib.core.yamlio import dump_yaml, to_plain
from biotac_calib.groundtruth import rig_from_dict, rig_yaml_text
from biotac_calib.ingest.recording import FINGERS
from biotac_calib.sim import serialize as ser
from biotac_calib.sim.model import N_PAC, ContactTrack, SensorCounts

if TYPE_CHECKING:
    from biotac_calib.ingest.recording_writer import RecordingWriter

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

SYNTH_FORMATS = ("bag", "mcap")
"""Formats the ``synth`` command offers (the library also takes ``mcap-folder``, ``sqlite3``)."""

START_T_NS = 1_600_000_000_000_000_000
"""Header stamp of the first tactile sample (2020-09-13T12:26:40Z)."""
TACTILE_TOPIC = "/rh/tactile"
WRENCH_TOPIC = "/wireless_ft/wrench_3"
TAG_TOPIC = "/tag_detections"
CAMERA_FRAME = "camera"
FT_FRAME = "wireless_ft_3"
BIOTAC_ALL = "sr_robot_msgs/msg/BiotacAll"
BIOTAC = "sr_robot_msgs/msg/Biotac"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
APRILTAGS_ARRAY = "apriltags_ros/msg/AprilTagDetectionArray"

DEFAULT_RIG: dict[str, Any] = {
    "biotac_tag_id": 1,
    "probe_tag_id": 9,
    "T_biotactag_biotac": {"translation": [0.0, -0.002, -0.009],
                           "rotation_xyzw": [0.0, 0.0, -0.7071068, 0.7071068]},
    "T_probetag_tip": {"translation": [0.0, 0.0, 0.03], "rotation_xyzw": [0.0, 0.0, 0.0, 1.0]},
    "T_probetag_ft": {"translation": [0.0, 0.0, 0.012], "rotation_xyzw": [0.0, 0.0, 0.0, 1.0]},
    "probe_tip_radius": 0.002,
    "biotac_radius": 0.007,
}
"""The rig of the thesis' ground-truth setup (format of the rig file)."""


@dataclass(frozen=True)
class SynthResult:
    """What a scenario wrote.

    Attributes:
        recording: The recording file (or folder).
        rig: ``<stem>.rig.yaml``.
        truth: ``<stem>.truth.yaml``.
        truth_data: The truth as written (plain Python types).
        messages: Messages per topic.
    """

    recording: Path
    rig: Path
    truth: Path
    truth_data: dict[str, Any]
    messages: dict[str, int]


# ---------------------------------------------------------------------------------------------
# YAML text


TRUTH_DECIMALS = 6
"""Decimals of the floats in a truth file."""
RIG_TITLE = "Rig of a synthetic ground-truth recording (biotac-calib synth)."


def truth_yaml_text(truth: dict[str, Any]) -> str:
    """Truth dict as YAML: sorted keys, floats with 6 decimals, scalar lists on one line."""
    head = "# Truth of a synthetic BioTac recording (biotac-calib synth); see docs/model.md\n"
    return head + dump_yaml(truth, float_digits=TRUTH_DECIMALS, fixed_point=True,
                            flow_lists_only=True, width=4096)


# ---------------------------------------------------------------------------------------------
# Streams and the writer


@dataclass
class _Stream:
    topic: str
    msgtype: str
    log_t_ns: IntArray
    payload: Callable[[int], bytes | memoryview]
    references: Callable[[RecordingWriter], list[tuple[int, Any]]]
    count: int = 0


def _fixed_stream(topic: str, msgtype: str, log_t_ns: IntArray, arr: np.ndarray,
                  reference: Callable[[RecordingWriter, int], Any]) -> _Stream:
    size = arr.dtype.itemsize
    buf = memoryview(arr.tobytes())

    def payload(i: int) -> memoryview:
        return buf[i * size:(i + 1) * size]

    return _Stream(topic, msgtype, log_t_ns, payload,
                   lambda w: [(0, reference(w, 0))] if arr.shape[0] else [], arr.shape[0])


def _write_recording(path: Path, fmt: str, streams: list[_Stream]) -> None:
    from biotac_calib.ingest.recording_writer import RecordingWriter

    with RecordingWriter(path, fmt=fmt) as w:
        for s in streams:
            w.add_topic(s.topic, s.msgtype)
        for s in streams:
            for i, msg in s.references(w):
                ser.check_against_rosbags(s.payload(i), msg, s.msgtype, w.typestore, cdr=w.ros2)
        t_all = np.concatenate([s.log_t_ns for s in streams])
        sid = np.concatenate([np.full(s.count, k, np.int64) for k, s in enumerate(streams)])
        idx = np.concatenate([np.arange(s.count, dtype=np.int64) for s in streams])
        order = np.lexsort((idx, sid, t_all))
        topics = [s.topic for s in streams]
        payloads = [s.payload for s in streams]
        for t, k, i in zip(t_all[order].tolist(), sid[order].tolist(), idx[order].tolist(),
                           strict=True):
            w.write_raw(topics[k], t, payloads[k](i))


def log_times(stamps: IntArray, rng: np.random.Generator, latency_s: float, jitter_s: float
              ) -> IntArray:
    """Receive times: stamp + latency + exponential jitter, non-decreasing."""
    lag = latency_s + rng.exponential(jitter_s, stamps.shape[0])
    log = stamps + np.rint(lag * 1e9).astype(np.int64)
    return np.maximum.accumulate(log)


def grid_ns(n: int, rate_hz: float, offset_ns: int = 0) -> IntArray:
    """``n`` header stamps at ``rate_hz`` from ``START_T_NS`` (+ ``offset_ns``)."""
    return START_T_NS + offset_ns + np.rint(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)


def _tactile_stream(counts: dict[str, SensorCounts], stamps: IntArray, log: IntArray, *,
                    cdr: bool) -> _Stream:
    lay = ser.biotac_all_layout(cdr=cdr, n_pac=N_PAC)
    arr = lay.new(stamps.shape[0])
    ser.fill_stamp(arr, "header", stamps)
    for k, finger in enumerate(FINGERS):
        c = counts[finger]
        p = f"tactiles.{k}"
        arr[f"{p}.pac0"] = c.pac0
        arr[f"{p}.pac1"] = c.pac1
        arr[f"{p}.pac"] = c.pac
        arr[f"{p}.pdc"] = c.pdc
        arr[f"{p}.tac"] = c.tac
        arr[f"{p}.tdc"] = c.tdc
        arr[f"{p}.electrodes"] = c.electrodes

    def reference(w: RecordingWriter, i: int) -> Any:
        tact = [w.msg(BIOTAC, pac0=int(counts[f].pac0[i]), pac1=int(counts[f].pac1[i]),
                      pac=counts[f].pac[i].copy(), pdc=int(counts[f].pdc[i]),
                      tac=int(counts[f].tac[i]), tdc=int(counts[f].tdc[i]),
                      electrodes=counts[f].electrodes[i].copy()) for f in FINGERS]
        return w.msg(BIOTAC_ALL, header=_header(w, int(stamps[i]), "", i), tactiles=tact)

    return _fixed_stream(TACTILE_TOPIC, BIOTAC_ALL, log, arr, reference)


def _header(w: RecordingWriter, t_ns: int, frame_id: str, seq: int) -> Any:
    return w.header(t_ns, frame_id=frame_id, seq=seq)


def _wrench_stream(stamps: IntArray, log: IntArray, force: FloatArray, torque: FloatArray, *,
                   cdr: bool) -> _Stream:
    arr = ser.wrench_stamped_layout(cdr=cdr, frame_id=FT_FRAME).new(stamps.shape[0])
    ser.fill_stamp(arr, "header", stamps)
    arr["force"] = force
    arr["torque"] = torque

    def reference(w: RecordingWriter, i: int) -> Any:
        v = w.typestore.types["geometry_msgs/msg/Vector3"]
        wr = w.typestore.types["geometry_msgs/msg/Wrench"](
            force=v(x=float(force[i, 0]), y=float(force[i, 1]), z=float(force[i, 2])),
            torque=v(x=float(torque[i, 0]), y=float(torque[i, 1]), z=float(torque[i, 2])))
        return w.msg(WRENCH_STAMPED, header=_header(w, int(stamps[i]), FT_FRAME, i), wrench=wr)

    return _fixed_stream(WRENCH_TOPIC, WRENCH_STAMPED, log, arr, reference)


@dataclass
class TagFrames:
    """Per camera frame: stamp, log time, which tags were detected, their poses."""

    stamps: IntArray
    log: IntArray
    ids: tuple[int, ...]
    seen: npt.NDArray[np.bool_]  # frames x tags
    position: FloatArray  # frames x tags x 3
    quat_xyzw: FloatArray  # frames x tags x 4
    size_m: float
    seq_start: dict[int, int] = field(default_factory=dict)


def _tag_stream(tf: TagFrames, *, cdr: bool) -> _Stream:
    n = tf.stamps.shape[0]
    counts = tf.seen.sum(axis=1)
    out: list[bytes] = [b""] * n
    first_of: dict[int, int] = {}
    # ROS1 PoseStamped seq: the camera frame's sequence number (the image header's)
    det_seq = np.broadcast_to(np.arange(n, dtype=np.int64)[:, None], tf.seen.shape)
    for k in np.unique(counts).tolist():
        frames = np.flatnonzero(counts == k)
        first_of[k] = int(frames[0])
        lay = ser.apriltags_array_layout(cdr=cdr, n_detections=k, frame_id=CAMERA_FRAME)
        arr = lay.new(frames.shape[0])
        seen = tf.seen[frames]
        # column j of the message = j-th seen tag of that frame, in id order
        rank = np.cumsum(seen, axis=1) - 1
        for j in range(k):
            col = np.argmax(seen & (rank == j), axis=1)
            ids = np.asarray(tf.ids)[col]
            p = f"d{j}"
            arr[f"{p}.id"] = ids
            arr[f"{p}.size"] = tf.size_m
            st = tf.stamps[frames]
            arr[f"{p}.header.sec"] = st // 1_000_000_000
            arr[f"{p}.header.nsec"] = st % 1_000_000_000
            if not cdr:
                arr[f"{p}.header.seq"] = det_seq[frames, col]
            arr[f"{p}.position"] = tf.position[frames, col]
            arr[f"{p}.orientation"] = tf.quat_xyzw[frames, col]
        for r, f in enumerate(frames.tolist()):
            out[f] = arr[r].tobytes()

    def reference(w: RecordingWriter) -> list[tuple[int, Any]]:
        t = w.typestore.types
        refs = []
        for f in first_of.values():
            dets = []
            for j in np.flatnonzero(tf.seen[f]).tolist():
                pos, q = tf.position[f, j], tf.quat_xyzw[f, j]
                pose = t["geometry_msgs/msg/Pose"](
                    position=t["geometry_msgs/msg/Point"](x=float(pos[0]), y=float(pos[1]),
                                                          z=float(pos[2])),
                    orientation=t["geometry_msgs/msg/Quaternion"](
                        x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
                ps = t["geometry_msgs/msg/PoseStamped"](
                    header=_header(w, int(tf.stamps[f]), CAMERA_FRAME, int(det_seq[f, j])),
                    pose=pose)
                dets.append(t["apriltags_ros/msg/AprilTagDetection"](
                    id=int(tf.ids[j]), size=float(tf.size_m), pose=ps))
            refs.append((f, w.msg(APRILTAGS_ARRAY, detections=dets)))
        return refs

    return _Stream(TAG_TOPIC, APRILTAGS_ARRAY, tf.log, lambda i: out[i], reference, n)


@dataclass(frozen=True)
class WrenchData:
    """F/T samples as written: stamps, receive times, force (N) and torque (N m), F/T frame."""

    stamps_ns: IntArray
    log_ns: IntArray
    force_n: FloatArray
    torque_nm: FloatArray


@dataclass(frozen=True)
class Synthesis:
    """Everything a scenario generated, before it is written (``write_synthesis``).

    Attributes:
        scenario: Scenario name.
        stamps_ns: Tactile header stamps.
        log_ns: Tactile receive (log) times.
        counts: Counts per finger, ``ff`` .. ``th``.
        truth: The truth dict (written as ``<stem>.truth.yaml``).
        rig: The rig dict (written as ``<stem>.rig.yaml``).
        contacts: Contact inputs per touched sensor.
        wrench: F/T samples (probe only).
        tags: Tag detections (probe only).
        plan: The probe schedule and geometry (probe only).
    """

    scenario: str
    stamps_ns: IntArray
    log_ns: IntArray
    counts: dict[str, SensorCounts]
    truth: dict[str, Any]
    rig: dict[str, Any]
    contacts: dict[str, ContactTrack] = field(default_factory=dict)
    wrench: WrenchData | None = None
    tags: TagFrames | None = None
    plan: Any = None  # a sim.probe.ProbePlan: typed loosely, sim.probe imports this module


def write_synthesis(syn: Synthesis, path: Path | str, *, fmt: str = "bag") -> SynthResult:
    """Write a generated scenario: the recording at ``path``, then its rig and truth files.

    Nothing is left behind on failure.
    """
    check_format(fmt)
    cdr = fmt != "bag"
    streams = [_tactile_stream(syn.counts, syn.stamps_ns, syn.log_ns, cdr=cdr)]
    if syn.wrench is not None:
        w = syn.wrench
        streams.append(_wrench_stream(w.stamps_ns, w.log_ns, w.force_n, w.torque_nm, cdr=cdr))
    if syn.tags is not None:
        streams.append(_tag_stream(syn.tags, cdr=cdr))
    return _finish(Path(path), fmt, streams, syn.truth, syn.rig)


def check_format(fmt: str) -> None:
    """Raise ``UsageError`` unless ``fmt`` is a container ``RecordingWriter`` writes."""
    from biotac_calib.ingest.recording_writer import FORMATS

    if fmt not in FORMATS:
        raise UsageError(f"unknown recording format {fmt!r}; choose one of {', '.join(FORMATS)}")


def _finish(path: Path, fmt: str, streams: list[_Stream], truth: dict[str, Any],
            rig: dict[str, Any]) -> SynthResult:
    rig_path, truth_path = sidecar_paths(path)
    truth_text = truth_yaml_text(truth)
    rig_text = rig_yaml_text(rig_from_dict(rig), title=RIG_TITLE)
    path.parent.mkdir(parents=True, exist_ok=True)
    _write_recording(path, fmt, streams)
    try:
        atomic_write_text(rig_path, rig_text)
        atomic_write_text(truth_path, truth_text)
    except BaseException:
        for p in (path, rig_path, truth_path):
            with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                p.unlink()
        raise
    # The truth as the file holds it (same rounding), without parsing the file back.
    return SynthResult(path, rig_path, truth_path,
                       to_plain(truth, float_digits=TRUTH_DECIMALS, fixed_point=True),
                       {s.topic: s.count for s in streams})
