"""Build small recordings of every supported variant in a test's tmp_path, with known values."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from biotac_calib.ingest.writers import RecordingWriter

T0 = 1_700_000_000_000_000_000


@dataclass
class Expected:
    """What a built recording holds, per sensor id."""

    t_ns: np.ndarray
    electrodes: dict[str, np.ndarray] = field(default_factory=dict)
    pdc: dict[str, np.ndarray] = field(default_factory=dict)
    tdc: dict[str, np.ndarray] = field(default_factory=dict)
    tac: dict[str, np.ndarray] = field(default_factory=dict)
    pac: dict[str, list[np.ndarray]] = field(default_factory=dict)
    pac0: dict[str, np.ndarray] = field(default_factory=dict)
    pac1: dict[str, np.ndarray] = field(default_factory=dict)
    force: np.ndarray | None = None
    torque: np.ndarray | None = None
    wrench_t_ns: np.ndarray | None = None
    tags: dict[int, np.ndarray] = field(default_factory=dict)
    tag_t_ns: dict[int, list[int]] = field(default_factory=dict)


def _biotac(w: RecordingWriter, variant: str, pac0: int, pac1: int, pac: np.ndarray, pdc: int,
            tac: int, tdc: int, electrodes: np.ndarray) -> Any:
    fields: dict[str, Any] = {"pac0": pac0, "pac1": pac1, "pdc": pdc, "tac": tac, "tdc": tdc,
                              "electrodes": electrodes}
    if variant == "current":
        fields["pac"] = pac
    return w.msg("sr_robot_msgs/msg/Biotac", **fields)


def write_biotac_all(
    path: Path,
    *,
    fmt: str = "bag",
    variant: str = "current",
    n: int = 40,
    seed: int = 0,
    n_electrodes: int = 19,
    compression: str = "none",
    topic: str = "/rh/tactile",
    unplugged: tuple[int, ...] = (),
    pac_counts: tuple[int, ...] = (20,),
    wrench: bool = False,
    tags: str | None = None,
    stamps_ns: np.ndarray | None = None,
    chunk_size: int | None = None,
    electrode_counts: np.ndarray | None = None,
    log_ns: np.ndarray | None = None,
) -> Expected:
    """Write ``n`` BiotacAll messages (five fingers) with random counts; return the truth."""
    rng = np.random.default_rng(seed)
    fingers = ("ff", "mf", "rf", "lf", "th")
    t_ns = T0 + np.arange(n, dtype=np.int64) * 10_000_000 + rng.integers(0, 1000, n)
    if stamps_ns is not None:
        t_ns = np.asarray(stamps_ns, np.int64)
    exp = Expected(t_ns=t_ns)
    for k, f in enumerate(fingers):
        if k in unplugged:
            continue
        exp.electrodes[f] = rng.integers(0, 4096, (n, n_electrodes)).astype(np.int16)
        exp.pdc[f] = rng.integers(0, 4096, n).astype(np.int16)
        exp.tdc[f] = rng.integers(0, 4096, n).astype(np.int16)
        exp.tac[f] = rng.integers(0, 4096, n).astype(np.int16)
        exp.pac0[f] = rng.integers(0, 4096, n).astype(np.int16)
        exp.pac1[f] = rng.integers(0, 4096, n).astype(np.int16)
        exp.pac[f] = [rng.integers(0, 4096, pac_counts[i % len(pac_counts)]).astype(np.int16)
                      for i in range(n)]
    with RecordingWriter(path, fmt=fmt, variant=variant, compression=compression,
                         chunk_size=chunk_size) as w:
        w.add_topic(topic, "sr_robot_msgs/msg/BiotacAll")
        if wrench:
            w.add_topic("/wireless_ft/wrench_3", "geometry_msgs/msg/WrenchStamped")
            exp.force = rng.normal(0, 2, (n, 3))
            exp.torque = rng.normal(0, 0.1, (n, 3))
            exp.wrench_t_ns = t_ns + 3_000_000
        if tags:
            w.add_topic("/tag_detections", tags)
        for i in range(n):
            tactiles = []
            for k, f in enumerate(fingers):
                if k in unplugged:
                    tactiles.append(_biotac(w, variant, 0, 0, np.zeros(0, np.int16), -9784, 32518, 0,
                                            np.zeros(n_electrodes, np.int16)))
                    continue
                ne = n_electrodes if electrode_counts is None else int(electrode_counts[i])
                tactiles.append(_biotac(
                    w, variant, int(exp.pac0[f][i]), int(exp.pac1[f][i]), exp.pac[f][i],
                    int(exp.pdc[f][i]), int(exp.tac[f][i]), int(exp.tdc[f][i]),
                    exp.electrodes[f][i][:ne] if ne <= n_electrodes else
                    np.resize(exp.electrodes[f][i], ne),
                ))
            msg = w.msg("sr_robot_msgs/msg/BiotacAll", header=w.header(int(t_ns[i]), "rh_palm", i),
                        tactiles=tactiles)
            w.write(topic, int(t_ns[i]) + 500 if log_ns is None else int(log_ns[i]), msg)
            if wrench:
                assert exp.force is not None and exp.torque is not None
                assert exp.wrench_t_ns is not None
                vec = "geometry_msgs/msg/Vector3"
                fx, fy, fz = exp.force[i]
                tx, ty, tz = exp.torque[i]
                wr = w.msg("geometry_msgs/msg/Wrench", force=w.msg(vec, x=fx, y=fy, z=fz),
                           torque=w.msg(vec, x=tx, y=ty, z=tz))
                w.write("/wireless_ft/wrench_3", int(exp.wrench_t_ns[i]) + 100,
                        w.msg("geometry_msgs/msg/WrenchStamped",
                              header=w.header(int(exp.wrench_t_ns[i]), "ft_sensor", i), wrench=wr))
            if tags and i % 3 == 0:
                _write_tags(w, tags, int(t_ns[i]), i, exp)
    return exp


def _write_tags(w: RecordingWriter, msgtype: str, t_ns: int, i: int, exp: Expected) -> None:
    dets = []
    for tag_id in (1, 9):
        pose_vals = np.array([0.01 * tag_id, 0.001 * i, 0.3, 0.0, 0.0, np.sin(i / 10), np.cos(i / 10)])
        exp.tags[tag_id] = np.vstack([exp.tags.get(tag_id, np.zeros((0, 7))), pose_vals])
        exp.tag_t_ns.setdefault(tag_id, []).append(t_ns)
        p = w.msg("geometry_msgs/msg/Point", x=pose_vals[0], y=pose_vals[1], z=pose_vals[2])
        q = w.msg("geometry_msgs/msg/Quaternion", x=pose_vals[3], y=pose_vals[4], z=pose_vals[5],
                  w=pose_vals[6])
        pose = w.msg("geometry_msgs/msg/Pose", position=p, orientation=q)
        header = w.header(t_ns, "camera", i)
        if msgtype == "apriltags_ros/msg/AprilTagDetectionArray":
            dets.append(w.msg("apriltags_ros/msg/AprilTagDetection", id=tag_id, size=0.02,
                              pose=w.msg("geometry_msgs/msg/PoseStamped", header=header, pose=pose)))
        else:
            cov = w.msg("geometry_msgs/msg/PoseWithCovariance", pose=pose, covariance=np.zeros(36))
            dets.append(w.msg("apriltag_ros/msg/AprilTagDetection", id=np.array([tag_id], np.int32),
                              size=np.array([0.02]),
                              pose=w.msg("geometry_msgs/msg/PoseWithCovarianceStamped", header=header,
                                         pose=cov)))
    if msgtype == "apriltags_ros/msg/AprilTagDetectionArray":
        msg = w.msg(msgtype, detections=dets)
    else:
        msg = w.msg(msgtype, header=w.header(t_ns, "camera", i), detections=dets)
    w.write("/tag_detections", t_ns + 700, msg)


def write_biotac_hand(path: Path, *, fmt: str = "bag", n: int = 30, seed: int = 1,
                      positions: tuple[int, ...] = (1, 2)) -> Expected:
    """Write ``n`` biotac_sensors/BioTacHand messages; return the truth (ids bt<position>)."""
    rng = np.random.default_rng(seed)
    t_ns = T0 + np.arange(n, dtype=np.int64) * 10_000_000
    exp = Expected(t_ns=t_ns)
    for p in positions:
        sid = f"bt{p}"
        exp.electrodes[sid] = rng.integers(0, 4096, (n, 19)).astype(np.int16)
        exp.pdc[sid] = rng.integers(0, 4096, n).astype(np.int16)
        exp.tdc[sid] = rng.integers(0, 4096, n).astype(np.int16)
        exp.tac[sid] = rng.integers(0, 4096, n).astype(np.int16)
        exp.pac[sid] = [rng.integers(0, 4096, 22).astype(np.int16) for _ in range(n)]
    with RecordingWriter(path, fmt=fmt) as w:
        w.add_topic("/biotac_pub", "biotac_sensors/msg/BioTacHand")
        zero = w.msg("builtin_interfaces/msg/Time", sec=0, nanosec=0)
        for i in range(n):
            data = []
            for p in positions:
                sid = f"bt{p}"
                data.append(w.msg(
                    "biotac_sensors/msg/BioTacData", bt_serial=f"BT{p:04d}", bt_position=p,
                    tdc_data=int(exp.tdc[sid][i]), tac_data=int(exp.tac[sid][i]),
                    pdc_data=int(exp.pdc[sid][i]), pac_data=exp.pac[sid][i].astype(np.uint16),
                    electrode_data=exp.electrodes[sid][i].astype(np.uint16)))
            bt_time = w.msg("biotac_sensors/msg/BioTacTime", frame_start_time=zero, frame_end_time=zero,
                            tdc_ns_offset=0, tac_ns_offset=0, pdc_ns_offset=0,
                            pac_ns_offset=np.zeros(22, np.uint32),
                            electrode_ns_offset=np.zeros(19, np.uint32))
            msg = w.msg("biotac_sensors/msg/BioTacHand", header=w.header(int(t_ns[i]), "", i),
                        hand_id="left", bt_data=data, bt_time=bt_time)
            w.write("/biotac_pub", int(t_ns[i]), msg)
    return exp
