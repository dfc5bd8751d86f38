"""Synthetic recordings with known truth: cold start, probe (ground-truth rig), grasp.

Each scenario builds its arrays with the forward model (``biotac_calib.sim.model``), writes
the recording through ``biotac_calib.ingest.writers.RecordingWriter`` (messages serialized in
bulk, see ``biotac_calib.sim.serialize``; the first message of every stream is checked against
rosbags' serializer), then ``<stem>.rig.yaml`` and ``<stem>.truth.yaml`` beside it.

Conventions: ``T_a_b`` is the pose of frame b in frame a (maps b coordinates to a), metres,
quaternions x y z w. Times in the truth file: ``*_rel_ns`` since the recording start,
``*_t_ns`` absolute (header-stamp clock).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from biotac_calib import __version__
from biotac_calib.errors import UsageError
from biotac_calib.files import atomic_write_text
from biotac_calib.geometry import (
    ELECTRODE_SURFACE_MM,
    nearest_electrodes,
    project_to_surface,
    surface_normals,
)
from biotac_calib.groundtruth import rig_from_dict, rig_yaml_text
from biotac_calib.ingest.recording import FINGERS
from biotac_calib.sim import serialize as ser
from biotac_calib.sim.model import (
    DEFAULT_CONSTANTS,
    MODEL_VERSION,
    N_PAC,
    ContactTrack,
    SensorCounts,
    SensorParams,
    sample_hand,
    simulate_sensor,
)
from biotac_calib.yamlio import dump_yaml

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

    from biotac_calib.ingest.writers import RecordingWriter

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

SCENARIOS = ("coldstart", "probe", "grasp")
SYNTH_FORMATS = ("bag", "mcap")
"""Formats the ``synth`` command offers (the library also takes ``mcap-folder``, ``sqlite3``)."""
_SCENARIO_CODE = {"coldstart": 1, "probe": 2, "grasp": 3}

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

ROOM_C = 24.0
"""Temperature of the probe and of the air."""
PROBE_COUPLING_PER_S = 1.0 / 6000.0
"""Thermal coupling of the 4 mm plastic probe tip (pulls ~0.01 C per second of contact)."""
GRASP_COUPLING_PER_S = 1.0 / 600.0
"""Thermal coupling of a grasped object (a 15 C cup lowers the thermistor ~5 C in 2 min)."""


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


def sidecar_paths(path: Path | str) -> tuple[Path, Path]:
    """``(<stem>.rig.yaml, <stem>.truth.yaml)`` beside a recording path."""
    p = Path(path)
    stem = p.name[: -len(p.suffix)] if p.suffix else p.name
    return p.with_name(f"{stem}.rig.yaml"), p.with_name(f"{stem}.truth.yaml")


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
    from biotac_calib.ingest.writers import RecordingWriter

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


def _log_times(stamps: IntArray, rng: np.random.Generator, latency_s: float, jitter_s: float
               ) -> IntArray:
    """Receive times: stamp + latency + exponential jitter, non-decreasing."""
    lag = latency_s + rng.exponential(jitter_s, stamps.shape[0])
    log = stamps + np.rint(lag * 1e9).astype(np.int64)
    return np.maximum.accumulate(log)


def _grid_ns(n: int, rate_hz: float, offset_ns: int = 0) -> IntArray:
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
    plan: ProbePlan | None = None


def write_synthesis(syn: Synthesis, path: Path | str, *, fmt: str = "bag") -> SynthResult:
    """Write a generated scenario: the recording at ``path``, then its rig and truth files.

    Nothing is left behind on failure.
    """
    _check_common(fmt, 0, ())
    cdr = fmt != "bag"
    streams = [_tactile_stream(syn.counts, syn.stamps_ns, syn.log_ns, cdr=cdr)]
    if syn.wrench is not None:
        w = syn.wrench
        streams.append(_wrench_stream(w.stamps_ns, w.log_ns, w.force_n, w.torque_nm, cdr=cdr))
    if syn.tags is not None:
        streams.append(_tag_stream(syn.tags, cdr=cdr))
    return _finish(Path(path), fmt, streams, syn.truth, syn.rig)


# ---------------------------------------------------------------------------------------------
# Shared pieces of the scenarios


def _rng(seed: int, scenario: str, stream: int) -> np.random.Generator:
    return np.random.default_rng([seed, _SCENARIO_CODE[scenario], stream])


def _simulate_hand(hand: dict[str, SensorParams], t_s: FloatArray,
                   contacts: dict[str, ContactTrack], seed: int, scenario: str
                   ) -> dict[str, SensorCounts]:
    return {
        s: simulate_sensor(p, t_s, contacts.get(s),
                           seed=[seed, _SCENARIO_CODE[scenario], 2, i])
        for i, (s, p) in enumerate(hand.items())
    }


def _base_truth(scenario: str, seed: int, hand: dict[str, SensorParams], n: int,
                rate_hz: float, on_before_s: float) -> dict[str, Any]:
    sensors = {}
    for s, p in hand.items():
        d = p.truth(DEFAULT_CONSTANTS)
        d["on_before_s"] = on_before_s
        sensors[s] = d
    return {
        "generator": f"biotac-calib {__version__}",
        "model_version": MODEL_VERSION,
        "scenario": scenario,
        "seed": seed,
        "recording_start_t_ns": START_T_NS,
        "duration_s": n / rate_hz,
        "tactile": {"topic": TACTILE_TOPIC, "msgtype": BIOTAC_ALL, "rate_hz": rate_hz,
                    "messages": n, "sensors": list(FINGERS), "pac_per_message": N_PAC,
                    "pac0_pac1": "the last two of pac[] (most recent 2 kHz samples)"},
        "unplugged": [s for s, p in hand.items() if p.unplugged],
        "model": DEFAULT_CONSTANTS.to_dict(),
        "sensors": sensors,
        "presses": [],
    }


def _check_common(fmt: str, seed: int, unplugged: Sequence[str]) -> None:
    from biotac_calib.ingest.writers import FORMATS

    if fmt not in FORMATS:
        raise UsageError(f"unknown recording format {fmt!r}; choose one of {', '.join(FORMATS)}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise UsageError(f"seed must be a non-negative integer, not {seed!r}")
    bad = [u for u in unplugged if u not in FINGERS]
    if bad:
        raise UsageError(f"unknown finger(s) {', '.join(bad)} for --unplugged; use {' '.join(FINGERS)}")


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
    import yaml

    return SynthResult(path, rig_path, truth_path, yaml.safe_load(truth_text),
                       {s.topic: s.count for s in streams})


def _press_force(t: FloatArray, start: FloatArray, rise: FloatArray, hold: FloatArray,
                 fall: FloatArray, peak: FloatArray) -> tuple[FloatArray, IntArray]:
    """Raised-cosine presses: force at ``t`` and the index of the press (-1 outside presses).

    Press k rises over ``rise[k]`` from ``start[k]``, holds ``peak[k]`` for ``hold[k]``, falls
    over ``fall[k]``; presses must not overlap.
    """
    k = np.searchsorted(start, t, side="right") - 1
    kk = np.clip(k, 0, None)
    u = t - start[kk]
    r, h, f, p = rise[kk], hold[kk], fall[kk], peak[kk]
    inside = (k >= 0) & (u < r + h + f)
    force = np.where(
        u < r, p * (1 - np.cos(np.pi * np.clip(u / r, 0, 1))) / 2,
        np.where(u < r + h, p, p * (1 + np.cos(np.pi * np.clip((u - r - h) / f, 0, 1))) / 2),
    )
    force = np.where(inside, force, 0.0)
    return force, np.where(inside, k, -1)


def _surface_points_near(electrodes: IntArray, rng: np.random.Generator, spread_mm: float
                         ) -> FloatArray:
    """Random skin points around the given (0-based) electrodes' surface positions."""
    p = ELECTRODE_SURFACE_MM[electrodes] + spread_mm * rng.standard_normal((electrodes.size, 3))
    return project_to_surface(p)


def _electrode_cycle(n: int, rng: np.random.Generator) -> IntArray:
    """``n`` electrode indices (0-based) going through shuffled rounds of all 19."""
    rounds = -(-n // 19)
    return np.concatenate([rng.permutation(19) for _ in range(rounds)])[:n].astype(np.int64)


def _pose(translation: Sequence[float], quat: Sequence[float]) -> tuple[Rotation, FloatArray]:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(np.asarray(quat, float)), np.asarray(translation, float)


# ---------------------------------------------------------------------------------------------
# coldstart


def build_coldstart(
    *,
    seed: int = 0,
    minutes: float = 45.0,
    rate_hz: float = 100.0,
    unplugged: Sequence[str] = (),
) -> Synthesis:
    """All five fingers idle from power-on while they warm up (see ``coldstart``)."""
    _check_common("bag", seed, unplugged)
    if not (0 < minutes <= 600):
        raise UsageError(f"--minutes must be in (0, 600], not {minutes}")
    if not (1 <= rate_hz <= 1000):
        raise UsageError(f"rate must be in [1, 1000] Hz, not {rate_hz}")
    n = max(2, round(minutes * 60 * rate_hz))
    t_rel = np.arange(n) / rate_hz
    hand = sample_hand(seed, unplugged=tuple(unplugged))
    counts = _simulate_hand(hand, t_rel, {}, seed, "coldstart")
    stamps = _grid_ns(n, rate_hz)
    log = _log_times(stamps, _rng(seed, "coldstart", 4), 0.0015, 0.0003)
    truth = _base_truth("coldstart", seed, hand, n, rate_hz, 0.0)
    return Synthesis("coldstart", stamps, log, counts, truth, DEFAULT_RIG)


def coldstart(
    path: Path | str,
    *,
    fmt: str = "bag",
    seed: int = 0,
    minutes: float = 45.0,
    rate_hz: float = 100.0,
    unplugged: Sequence[str] = (),
) -> SynthResult:
    """Write a cold start: all five fingers idle from power-on while they warm up.

    Args:
        path: Recording to write (``.bag`` / ``.mcap``).
        fmt: Container, see ``biotac_calib.ingest.writers.FORMATS``.
        seed: Hand and noise seed.
        minutes: Length (the thesis used 45 minutes).
        rate_hz: Tactile rate.
        unplugged: Fingers that read as unplugged.
    """
    _check_common(fmt, seed, unplugged)
    syn = build_coldstart(seed=seed, minutes=minutes, rate_hz=rate_hz, unplugged=unplugged)
    return write_synthesis(syn, path, fmt=fmt)


# ---------------------------------------------------------------------------------------------
# probe


@dataclass(frozen=True)
class ProbePlan:
    """The probe session's schedule and geometry (seconds since the recording start).

    Per press k: ``move0`` (BioTac starts moving to the new pose), ``move1`` (arrived,
    retracted by ``gap_m``), ``start`` (force starts), ``end`` (force back to 0), ``ret1``
    (retracted again). ``R_cam_biotac`` holds the BioTac orientation of every press.
    """

    electrode: IntArray
    contact_mm: FloatArray
    normal: FloatArray
    tangent: FloatArray
    tangential_fraction: FloatArray
    peak_n: FloatArray
    move0: FloatArray
    move1: FloatArray
    start: FloatArray
    rise: FloatArray
    hold: FloatArray
    fall: FloatArray
    end: FloatArray
    ret1: FloatArray
    duration_s: float
    press_gain: FloatArray
    pdc_press_gain: FloatArray
    roll_deg: FloatArray
    R_cam_biotac: Rotation
    R_cam_probetag: Rotation
    p_cam_probetag: FloatArray
    p_cam_tip: FloatArray
    gap_m: float
    indent_max_m: float
    indent_force_n: float
    tip_radius_m: float

    def force(self, t: FloatArray) -> tuple[FloatArray, IntArray]:
        """Normal force (N) and press index (-1 between presses) at ``t`` seconds."""
        return _press_force(t, self.start, self.rise, self.hold, self.fall, self.peak_n)

    def indentation_m(self, force_n: FloatArray) -> FloatArray:
        """Skin indentation under the probe: max (1 - exp(-F / F_i))."""
        return np.asarray(self.indent_max_m * -np.expm1(-np.maximum(force_n, 0) / self.indent_force_n))

    def biotac_pose(self, t: FloatArray) -> tuple[Rotation, FloatArray]:
        """``T_cam_biotac`` at times ``t``: rotations and translations (n x 3, m)."""
        from scipy.spatial.transform import Slerp

        t = np.asarray(t, dtype=np.float64)
        n_press = self.start.shape[0]
        # rotation: constant R_k from move1[k] to move0[k+1], slerp during each move
        keys = np.concatenate([[min(0.0, float(t.min())) - 1.0],
                               np.column_stack([self.move0, self.move1]).ravel(),
                               [max(self.duration_s, float(t.max())) + 1.0]])
        idx = np.concatenate([[0], np.column_stack([np.r_[0, np.arange(n_press - 1)],
                                                    np.arange(n_press)]).ravel(),
                              [n_press - 1]])
        rot = Slerp(keys, self.R_cam_biotac[idx])(t)
        c_m = self.contact_mm * 1e-3
        origin_ret = self.p_cam_tip[None, :] - self.R_cam_biotac.apply(
            c_m + (self.tip_radius_m + self.gap_m) * self.normal)
        k = np.clip(np.searchsorted(self.move0, t, side="right") - 1, 0, n_press - 1)
        before = t < self.move0[0]
        force, _ = self.force(t)
        app = (t >= self.move1[k]) & (t < self.start[k])
        prs = (t >= self.start[k]) & (t < self.end[k])
        ret = (t >= self.end[k]) & (t < self.ret1[k])
        with np.errstate(invalid="ignore", divide="ignore"):
            s_app = np.clip((t - self.move1[k]) / (self.start[k] - self.move1[k]), 0, 1)
            s_ret = np.clip((t - self.end[k]) / (self.ret1[k] - self.end[k]), 0, 1)
        gap = np.full(t.shape[0], self.gap_m)
        gap = np.where(app, self.gap_m * (1 + np.cos(np.pi * s_app)) / 2, gap)
        gap = np.where(prs, -self.indentation_m(force), gap)
        gap = np.where(ret, self.gap_m * (1 - np.cos(np.pi * s_ret)) / 2, gap)
        rk = self.R_cam_biotac[k]
        origin = self.p_cam_tip[None, :] - rk.apply(
            c_m[k] + (self.tip_radius_m + gap)[:, None] * self.normal[k])
        moving = (t >= self.move0[k]) & (t < self.move1[k]) & ~before
        with np.errstate(invalid="ignore", divide="ignore"):
            s_mv = np.clip((t - self.move0[k]) / (self.move1[k] - self.move0[k]), 0, 1)
        s_mv = (1 - np.cos(np.pi * s_mv)) / 2
        prev = origin_ret[np.clip(k - 1, 0, None)]
        lerp = prev + s_mv[:, None] * (origin_ret[k] - prev)
        origin = np.where(moving[:, None], lerp, origin)
        origin = np.where(before[:, None], origin_ret[0], origin)
        return rot, origin


def _probe_plan(rng: np.random.Generator, presses: int, rig: dict[str, Any]) -> ProbePlan:
    from scipy.spatial.transform import Rotation

    electrode = _electrode_cycle(presses, rng)
    contact = _surface_points_near(electrode, rng, 2.5)
    normal = surface_normals(contact)
    # tangential force direction: random, perpendicular to the normal
    helper = np.where(np.abs(normal[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 0, 1.0]]))
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(normal, e1)
    ang = rng.uniform(0, 2 * np.pi, presses)
    tangent = np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
    tangential_fraction = rng.uniform(0.0, 0.1, presses)
    peak = rng.uniform(0.3, 5.0, presses)
    t_move = rng.uniform(1.0, 1.8, presses)
    t_app = rng.uniform(0.4, 0.6, presses)
    rise = rng.uniform(0.3, 0.9, presses)
    hold = rng.uniform(0.2, 1.2, presses)
    fall = rng.uniform(0.3, 0.9, presses)
    t_ret = rng.uniform(0.3, 0.5, presses)
    press_gain = np.exp(0.15 * rng.standard_normal(presses))
    pdc_press_gain = np.exp(0.05 * rng.standard_normal(presses))
    roll = rng.uniform(-25.0, 25.0, presses)
    lead_in, lead_out = 5.0, 3.0
    span = t_move + t_app + rise + hold + fall + t_ret
    move0 = lead_in + np.concatenate([[0.0], np.cumsum(span)[:-1]])
    move1 = move0 + t_move
    start = move1 + t_app
    end = start + rise + hold + fall
    ret1 = end + t_ret
    duration = float(ret1[-1] + lead_out)

    # fixed probe under the camera, its axis (tag z) pointing up toward the camera
    R_cam_probetag = Rotation.from_euler("xyz", [188.0, -6.0, 20.0], degrees=True)
    p_cam_probetag = np.array([0.012, 0.025, 0.38])
    _, t_pt = _pose(rig["T_probetag_tip"]["translation"], rig["T_probetag_tip"]["rotation_xyzw"])
    p_cam_tip = p_cam_probetag + R_cam_probetag.apply(t_pt)
    axis = R_cam_probetag.apply([0.0, 0.0, 1.0])  # tag -> tip, into the BioTac
    # BioTac orientation per press: outward normal onto -axis, rolled about it
    x_cam = np.array([1.0, 0.0, 0.0])
    h0 = x_cam - x_cam.dot(axis) * axis
    h0 /= np.linalg.norm(h0)
    h = Rotation.from_rotvec(np.radians(roll)[:, None] * axis[None, :]).apply(h0)
    ref = np.where(np.abs(normal[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 0, 1.0]]))
    u = ref - np.sum(ref * normal, axis=1, keepdims=True) * normal
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    src = np.stack([normal, u, np.cross(normal, u)], axis=2)  # columns
    minus_a = np.broadcast_to(-axis, normal.shape)
    dst = np.stack([minus_a, h, np.cross(minus_a, h)], axis=2)
    R_cam_biotac = Rotation.from_matrix(dst @ np.transpose(src, (0, 2, 1)))
    return ProbePlan(
        electrode=electrode, contact_mm=contact, normal=normal, tangent=tangent,
        tangential_fraction=tangential_fraction, peak_n=peak, move0=move0, move1=move1,
        start=start, rise=rise, hold=hold, fall=fall, end=end, ret1=ret1, duration_s=duration,
        press_gain=press_gain, pdc_press_gain=pdc_press_gain, roll_deg=roll,
        R_cam_biotac=R_cam_biotac, R_cam_probetag=R_cam_probetag,
        p_cam_probetag=p_cam_probetag, p_cam_tip=p_cam_tip, gap_m=0.015,
        indent_max_m=0.0018, indent_force_n=1.5, tip_radius_m=float(rig["probe_tip_radius"]),
    )


def build_probe(
    *,
    seed: int = 0,
    presses: int = 200,
    sensor: str = "ff",
    rate_hz: float = 100.0,
    wrench_rate_hz: float = 250.0,
    tag_rate_hz: float = 30.0,
    on_before_s: float = 1800.0,
    tag_noise_m: float = 0.0003,
    tag_noise_deg: float = 0.3,
    tag_dropout: float = 0.02,
    ft_noise_n: float = 0.004,
    unplugged: Sequence[str] = (),
) -> Synthesis:
    """The thesis' ground-truth session (chapter 3.3): a spherical probe tip on an ATI Nano17
    pressed normally onto one BioTac at many locations (all electrode regions) and forces
    (0.3-5 N), observed by a camera seeing the BioTac tag and the probe tag.

    The probe stays still under the camera; the BioTac (on the hand) moves from press to press.
    Poses satisfy ``inverse(T_cam_biotactag * T_biotactag_biotac) * T_cam_probetag * tip =
    contact + (tip_radius - indentation(F)) * normal`` (BioTac frame), which projects onto the
    skin exactly at the contact point. The wrench is the force the BioTac exerts on the probe
    (along the outward skin normal, plus a small tangential part) in the F/T frame, with the
    torque about the F/T origin, a constant bias and noise.

    Args:
        seed: Hand and session seed.
        presses: Number of presses (1..5000).
        sensor: The probed finger.
        rate_hz: Tactile rate.
        wrench_rate_hz: F/T rate.
        tag_rate_hz: Camera rate.
        on_before_s: Seconds the sensors were powered before the recording (warm-up state).
        tag_noise_m: Tag position noise (std per camera axis; 3x along the optical axis).
        tag_noise_deg: Tag orientation noise (std per axis).
        tag_dropout: Probability that a tag is missed in a frame.
        ft_noise_n: F/T force noise std (torque noise is 1/100 of it in N m).
        unplugged: Fingers that read as unplugged (not the probed one).
    """
    from scipy.spatial.transform import Rotation

    _check_common("bag", seed, unplugged)
    if not (1 <= presses <= 5000):
        raise UsageError(f"--presses must be in 1..5000, not {presses}")
    if sensor not in FINGERS or sensor in unplugged:
        raise UsageError(f"probed sensor must be a plugged finger of {' '.join(FINGERS)}")
    rig = DEFAULT_RIG
    plan = _probe_plan(_rng(seed, "probe", 3), presses, rig)

    # tactile
    n = int(np.ceil(plan.duration_s * rate_hz))
    t_rel = np.arange(n) / rate_hz
    force, k = plan.force(t_rel)
    kk = np.clip(k, 0, None)
    track = ContactTrack(
        force_n=force, point_mm=plan.contact_mm[kk], press_gain=plan.press_gain[kk],
        pdc_press_gain=plan.pdc_press_gain[kk], slide_mm_s=np.zeros(n),
        object_c=np.full(n, ROOM_C), coupling_per_s=np.full(n, PROBE_COUPLING_PER_S))
    hand = sample_hand(seed, unplugged=tuple(unplugged))
    counts = _simulate_hand(hand, on_before_s + t_rel, {sensor: track}, seed, "probe")
    stamps = _grid_ns(n, rate_hz)
    log = _log_times(stamps, _rng(seed, "probe", 4), 0.0015, 0.0003)

    # wrench in the F/T frame
    nw = int(np.ceil(plan.duration_s * wrench_rate_hz))
    tw = 0.001 + np.arange(nw) / wrench_rate_hz
    fw, kw = plan.force(tw)
    kwc = np.clip(kw, 0, None)
    f_bt = fw[:, None] * (plan.normal[kwc] + plan.tangential_fraction[kwc, None] * plan.tangent[kwc])
    f_cam = plan.R_cam_biotac[kwc].apply(f_bt)
    R_pf, t_pf = _pose(rig["T_probetag_ft"]["translation"], rig["T_probetag_ft"]["rotation_xyzw"])
    R_cam_ft = plan.R_cam_probetag * R_pf
    p_cam_ft = plan.p_cam_probetag + plan.R_cam_probetag.apply(t_pf)
    axis = plan.R_cam_probetag.apply([0.0, 0.0, 1.0])
    interface_cam = plan.p_cam_tip + plan.tip_radius_m * axis
    r_ft = R_cam_ft.inv().apply(interface_cam - p_cam_ft)
    f_ft = R_cam_ft.inv().apply(f_cam)
    tq_ft = np.cross(np.broadcast_to(r_ft, f_ft.shape), f_ft)
    rng_w = _rng(seed, "probe", 6)
    bias_f = np.round(0.015 * rng_w.standard_normal(3), 6)
    bias_t = np.round(0.0002 * rng_w.standard_normal(3), 6)
    f_meas = f_ft + bias_f + ft_noise_n * rng_w.standard_normal((nw, 3))
    t_meas = tq_ft + bias_t + ft_noise_n * 0.01 * rng_w.standard_normal((nw, 3))
    w_stamps = START_T_NS + np.rint(tw * 1e9).astype(np.int64)
    w_log = _log_times(w_stamps, rng_w, 0.003, 0.0005)
    wrench = WrenchData(w_stamps, w_log, f_meas, t_meas)

    # tag detections in the camera frame
    nt = int(np.ceil(plan.duration_s * tag_rate_hz))
    tt = 0.005 + np.arange(nt) / tag_rate_hz
    rot_bt, o_bt = plan.biotac_pose(tt)
    R_tb, t_tb = _pose(rig["T_biotactag_biotac"]["translation"],
                       rig["T_biotactag_biotac"]["rotation_xyzw"])
    R_bt_tag = R_tb.inv()
    t_bt_tag = -R_bt_tag.apply(t_tb)
    R_cam_bttag = rot_bt * R_bt_tag
    p_cam_bttag = o_bt + rot_bt.apply(t_bt_tag)
    rng_t = _rng(seed, "probe", 5)
    ids = (int(rig["biotac_tag_id"]), int(rig["probe_tag_id"]))
    pos = np.stack([p_cam_bttag, np.broadcast_to(plan.p_cam_probetag, (nt, 3))], axis=1)
    quat = np.stack([R_cam_bttag.as_quat(), np.broadcast_to(plan.R_cam_probetag.as_quat(), (nt, 4))],
                    axis=1)
    sigma = tag_noise_m * np.array([1.0, 1.0, 3.0])
    pos = pos + sigma * rng_t.standard_normal((nt, 2, 3))
    noise_rot = Rotation.from_rotvec(np.radians(tag_noise_deg)
                                     * rng_t.standard_normal((nt * 2, 3)))
    quat = (noise_rot * Rotation.from_quat(quat.reshape(-1, 4))).as_quat(canonical=True)
    quat = quat.reshape(nt, 2, 4)
    seen = rng_t.random((nt, 2)) >= tag_dropout
    t_stamps = START_T_NS + np.rint(tt * 1e9).astype(np.int64)
    t_log = _log_times(t_stamps, rng_t, 0.040, 0.003)
    frames = TagFrames(t_stamps, t_log, ids, seen, pos, quat, 0.015)

    truth = _base_truth("probe", seed, hand, n, rate_hz, on_before_s)
    near = nearest_electrodes(plan.contact_mm)[0][:, 0] + 1
    zero_tip = plan.contact_mm + plan.tip_radius_m * 1e3 * plan.normal
    presses_truth = []
    for i in range(presses):
        s_ns = int(np.rint(plan.start[i] * 1e9))
        e_ns = int(np.rint(plan.end[i] * 1e9))
        presses_truth.append({
            "index": i, "sensor": sensor,
            "start_rel_ns": s_ns, "end_rel_ns": e_ns,
            "start_t_ns": START_T_NS + s_ns, "end_t_ns": START_T_NS + e_ns,
            "rise_s": plan.rise[i], "hold_s": plan.hold[i], "fall_s": plan.fall[i],
            "contact_mm": plan.contact_mm[i], "normal": plan.normal[i],
            "tip_centre_mm": zero_tip[i],
            "force_peak_n": plan.peak_n[i],
            "indentation_peak_mm": float(plan.indentation_m(plan.peak_n[i : i + 1])[0] * 1e3),
            "nearest_electrode": int(near[i]), "target_electrode": int(plan.electrode[i] + 1),
            "press_gain": plan.press_gain[i], "pdc_press_gain": plan.pdc_press_gain[i],
            "tangential_fraction": plan.tangential_fraction[i], "tangent": plan.tangent[i],
            "roll_deg": plan.roll_deg[i],
        })
    truth["presses"] = presses_truth
    truth["probed_sensor"] = sensor
    truth["press_shape"] = ("raised cosine: rise over rise_s from start_t_ns, hold force_peak_n "
                            "for hold_s, fall over fall_s to end_t_ns")
    truth["probe"] = {
        "object_c": ROOM_C, "thermal_coupling_per_s": PROBE_COUPLING_PER_S,
        "indentation_max_mm": plan.indent_max_m * 1e3, "indentation_force_n": plan.indent_force_n,
        "retract_gap_mm": plan.gap_m * 1e3,
        "T_cam_probetag": {"translation": plan.p_cam_probetag,
                           "rotation_xyzw": plan.R_cam_probetag.as_quat(canonical=True)},
    }
    truth["wrench"] = {
        "topic": WRENCH_TOPIC, "frame_id": FT_FRAME, "rate_hz": wrench_rate_hz,
        "messages": nw, "bias_force_n": bias_f, "bias_torque_nm": bias_t,
        "noise_force_n": ft_noise_n, "noise_torque_nm": ft_noise_n * 0.01,
        "meaning": "force the BioTac exerts on the probe, F/T frame; torque about the F/T origin",
    }
    truth["tags"] = {
        "topic": TAG_TOPIC, "frame_id": CAMERA_FRAME, "rate_hz": tag_rate_hz, "messages": nt,
        "ids": list(ids), "size_m": 0.015, "noise_m": tag_noise_m,
        "noise_optical_axis_factor": 3.0, "noise_deg": tag_noise_deg, "dropout": tag_dropout,
        "detections": {str(ids[0]): int(seen[:, 0].sum()), str(ids[1]): int(seen[:, 1].sum())},
    }
    return Synthesis("probe", stamps, log, counts, truth, rig, contacts={sensor: track},
                     wrench=wrench, tags=frames, plan=plan)


def probe(path: Path | str, *, fmt: str = "bag", **params: Any) -> SynthResult:
    """Write the probe session at ``path`` (format ``fmt``); ``params`` (seed, presses, sensor,
    rates, noise, ...) as in ``build_probe``, which owns their defaults."""
    _check_common(fmt, int(params.get("seed", 0)), params.get("unplugged", ()))
    return write_synthesis(build_probe(**params), path, fmt=fmt)


# ---------------------------------------------------------------------------------------------
# grasp


def build_grasp(
    *,
    seed: int = 0,
    grasps: int = 12,
    rate_hz: float = 100.0,
    on_before_s: float = 3600.0,
    unplugged: Sequence[str] = (),
) -> Synthesis:
    """Two fingers (ff, th) closing on an object, holding it, sometimes slipping, releasing.

    Per grasp: ff and th touch within 80 ms of each other near the pad centre, the grip force
    rises to 0.5-4 N, holds 2-4 s; in half the grasps a slip (force dip of 20-40 %, contact
    point sliding 1-2.5 mm at ~12 mm/s) happens mid-hold; the object (20-32 C) pulls the
    temperature while held. The other fingers stay idle.

    Args:
        seed: Hand and session seed.
        grasps: Number of grasps (1..1000).
        rate_hz: Tactile rate.
        on_before_s: Seconds the sensors were powered before the recording.
        unplugged: Fingers that read as unplugged (not ff or th).
    """
    _check_common("bag", seed, unplugged)
    if not (1 <= grasps <= 1000):
        raise UsageError(f"--presses (grasps) must be in 1..1000, not {grasps}")
    if "ff" in unplugged or "th" in unplugged:
        raise UsageError("the grasp uses ff and th: they cannot be unplugged")
    rng = _rng(seed, "grasp", 3)
    g = grasps
    t_close = rng.uniform(1.0, 1.5, g)
    rise = rng.uniform(0.4, 0.8, g)
    hold = rng.uniform(2.0, 4.0, g)
    fall = rng.uniform(0.3, 0.6, g)
    t_open = rng.uniform(2.5, 4.0, g)
    peak = rng.uniform(0.5, 4.0, g)
    object_c = rng.uniform(20.0, 32.0, g)
    slip = rng.random(g) < 0.5
    slip_at = rng.uniform(0.3, 0.7, g) * hold
    slip_depth = rng.uniform(0.2, 0.4, g)
    lead_in, lead_out = 5.0, 3.0
    span = t_close + rise + hold + fall + t_open
    g0 = lead_in + np.concatenate([[0.0], np.cumsum(span)[:-1]])
    start_ff = g0 + t_close
    delay_th = rng.uniform(0.0, 0.08, g)
    duration = float(g0[-1] + span[-1] + lead_out)
    n = int(np.ceil(duration * rate_hz))
    t_rel = np.arange(n) / rate_hz
    sensors = ("ff", "th")
    contacts: dict[str, ContactTrack] = {}
    presses_truth: list[dict[str, Any]] = []
    for si, s in enumerate(sensors):
        start = start_ff + (delay_th if s == "th" else 0.0)
        pk = peak * np.exp(0.05 * rng.standard_normal(g))
        centre = np.where(rng.random(g) < 0.5, 16, 9)  # E17 or E10 (0-based)
        contact = _surface_points_near(centre.astype(np.int64), rng, 1.5)
        shift = rng.uniform(1.0, 2.5, g)[:, None] * np.array([[1.0, 0.0, 0.0]])
        gain = np.exp(0.15 * rng.standard_normal(g))
        pgain = np.exp(0.05 * rng.standard_normal(g))
        force, k = _press_force(t_rel, start, rise, hold, fall, pk)
        kk = np.clip(k, 0, None)
        # slip: force dip (raised cosine over 0.4 s) and a 0.15 s slide
        ts = start[kk] + rise[kk] + slip_at[kk]
        u = t_rel - ts
        in_slip = (k >= 0) & slip[kk]
        dip = np.where(in_slip & (u >= 0) & (u < 0.4),
                       slip_depth[kk] * (1 - np.cos(2 * np.pi * np.clip(u / 0.4, 0, 1))) / 2, 0.0)
        force = force * (1 - dip)
        sliding = in_slip & (u >= 0) & (u < 0.15)
        frac = np.where(in_slip, np.clip(u / 0.15, 0, 1), 0.0)
        point = project_to_surface(contact[kk] + frac[:, None] * shift[kk])
        speed = np.where(sliding, shift[kk, 0] / 0.15, 0.0)
        contacts[s] = ContactTrack(
            force_n=force, point_mm=point, press_gain=gain[kk], pdc_press_gain=pgain[kk],
            slide_mm_s=speed, object_c=object_c[kk], coupling_per_s=np.full(n, GRASP_COUPLING_PER_S))
        near = nearest_electrodes(contact)[0][:, 0] + 1
        for i in range(g):
            s_ns = int(np.rint(start[i] * 1e9))
            e_ns = int(np.rint((start[i] + rise[i] + hold[i] + fall[i]) * 1e9))
            entry: dict[str, Any] = {
                "index": si * g + i, "grasp": i, "sensor": s,
                "start_rel_ns": s_ns, "end_rel_ns": e_ns,
                "start_t_ns": START_T_NS + s_ns, "end_t_ns": START_T_NS + e_ns,
                "rise_s": rise[i], "hold_s": hold[i], "fall_s": fall[i],
                "contact_mm": contact[i], "force_peak_n": pk[i],
                "nearest_electrode": int(near[i]), "object_c": object_c[i],
                "press_gain": gain[i], "pdc_press_gain": pgain[i], "slip": bool(slip[i]),
            }
            if slip[i]:
                entry["slip_start_rel_ns"] = int(np.rint((start[i] + rise[i] + slip_at[i]) * 1e9))
                entry["slip_shift_mm"] = shift[i]
                entry["slip_depth"] = slip_depth[i]
            presses_truth.append(entry)
    hand = sample_hand(seed, unplugged=tuple(unplugged))
    counts = _simulate_hand(hand, on_before_s + t_rel, contacts, seed, "grasp")
    stamps = _grid_ns(n, rate_hz)
    log = _log_times(stamps, _rng(seed, "grasp", 4), 0.0015, 0.0003)
    truth = _base_truth("grasp", seed, hand, n, rate_hz, on_before_s)
    truth["presses"] = presses_truth
    truth["grasp"] = {"sensors": list(sensors), "grasps": g, "thermal_coupling_per_s": GRASP_COUPLING_PER_S,
                      "slip_dip_s": 0.4, "slip_slide_s": 0.15,
                      "press_shape": "raised cosine rise/hold/fall, times the slip dip"}
    return Synthesis("grasp", stamps, log, counts, truth, DEFAULT_RIG, contacts=contacts)


def grasp(
    path: Path | str,
    *,
    fmt: str = "bag",
    seed: int = 0,
    grasps: int = 12,
    rate_hz: float = 100.0,
    on_before_s: float = 3600.0,
    unplugged: Sequence[str] = (),
) -> SynthResult:
    """Write the grasp session at ``path`` (format ``fmt``); the rest as in ``build_grasp``."""
    _check_common(fmt, seed, unplugged)
    syn = build_grasp(seed=seed, grasps=grasps, rate_hz=rate_hz, on_before_s=on_before_s,
                      unplugged=unplugged)
    return write_synthesis(syn, path, fmt=fmt)


# ---------------------------------------------------------------------------------------------


def synthesize(
    scenario: str,
    path: Path | str,
    *,
    fmt: str = "bag",
    seed: int = 0,
    minutes: float | None = None,
    presses: int | None = None,
    unplugged: Sequence[str] = (),
) -> SynthResult:
    """Write one scenario (``coldstart``, ``probe`` or ``grasp``); the ``synth`` command.

    ``minutes`` is the cold start's length (default 45); ``presses`` the probe's presses
    (default 200) or the grasp's grasps (default 12). Options that do not apply to the
    scenario are a ``UsageError``.
    """
    if scenario not in SCENARIOS:
        raise UsageError(f"unknown scenario {scenario!r}; choose one of {', '.join(SCENARIOS)}")
    if scenario == "coldstart":
        if presses is not None:
            raise UsageError("--presses does not apply to coldstart; use --minutes")
        return coldstart(path, fmt=fmt, seed=seed, minutes=45.0 if minutes is None else minutes,
                         unplugged=unplugged)
    if minutes is not None:
        raise UsageError(f"--minutes does not apply to {scenario}; use --presses")
    if scenario == "probe":
        return probe(path, fmt=fmt, seed=seed, presses=200 if presses is None else presses,
                     unplugged=unplugged)
    return grasp(path, fmt=fmt, seed=seed, grasps=12 if presses is None else presses,
                 unplugged=unplugged)
