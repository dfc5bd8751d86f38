"""Test builders, in one place: small recordings of every supported variant (built in a test's
tmp_path, with known values) and running the command line in-process."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from scipy.spatial.transform import Rotation

from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, project_to_surface
from biotac_calib.groundtruth import Rig, RigStreams, Transform, rig_from_dict
from biotac_calib.ingest.recording import FINGERS, SensorStream, TagPoses, Wrench
from biotac_calib.ingest.recording_writer import RecordingWriter
from biotac_calib_cli.app import main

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

def run_cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """Run ``biotac-calib ARGS``; (exit code, stdout, stderr)."""
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(err: str) -> None:
    """stderr is exactly one ``error: ...`` line and no traceback."""
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ") and "Traceback" not in err


# --------------------------------------------------------------------------- ground-truth rig

S2 = math.sqrt(0.5)


def hand_rig() -> Rig:
    """BioTac 1 cm along its tag's x; F/T frame flipped 180 deg about x."""
    return rig_from_dict({
        "biotac_tag_id": 1, "probe_tag_id": 9,
        "T_biotactag_biotac": {"translation": [0.01, 0.0, 0.0], "rotation_xyzw": [0, 0, 0, 1]},
        "T_probetag_tip": {"translation": [0.0, 0.0, 0.03], "rotation_xyzw": [0, 0, 0, 1]},
        "T_probetag_ft": {"translation": [0.0, 0.0, 0.012], "rotation_xyzw": [1, 0, 0, 0]},
        "probe_tip_radius": 0.002, "biotac_radius": 0.007,
    })


def tags_static(t_ns: np.ndarray, tag_id: int, trans: list[float], quat: list[float]) -> TagPoses:
    """One tag at a fixed camera pose at every stamp of ``t_ns``."""
    n = t_ns.size
    return TagPoses(tag_id, "camera", t_ns.astype(np.int64), np.tile(trans, (n, 1)).astype(float),
                    np.tile(quat, (n, 1)).astype(float))


def wrench_of(t_ns: np.ndarray, force: np.ndarray) -> Wrench:
    """An F/T stream with these forces and zero torque."""
    return Wrench("/wireless_ft/wrench_3", "ft", t_ns.astype(np.int64), force.astype(float),
                  np.zeros_like(force, dtype=float))


def hand_streams(force_ft: np.ndarray | None = None, *, tactile_s: float = 2.0) -> RigStreams:
    """BioTac tag at (0.1, 0, 0.5) m rotated +90 deg about the camera z; probe tag unrotated.

    By hand: a BioTac point (a, b, c) is at camera (0.1 - b, 0.01 + a, 0.5 + c). The probe tag at
    (0.1, 0.005, 0.461) puts the tip centre at camera (0.1, 0.005, 0.491) = BioTac (-5, 0, -9) mm.
    """
    t_tag = np.arange(0, 2_100_000_000, 33_333_333)
    t_w = np.arange(0, 2_100_000_000, 2_000_000)
    t_tac = np.arange(0, int(tactile_s * 1e9), 10_000_000)
    tags = {1: tags_static(t_tag, 1, [0.1, 0.0, 0.5], [0, 0, S2, S2]),
            9: tags_static(t_tag, 9, [0.1, 0.005, 0.461], [0, 0, 0, 1])}
    if force_ft is None:
        force_ft = np.tile([0.0, 0.0, 2.0], (t_w.size, 1))
    return RigStreams(t_tac, tags, wrench_of(t_w, force_ft))


# --------------------------------------------------------------------------- camera recordings


def render_tag(image: np.ndarray, marker: np.ndarray, K: np.ndarray, rot: Rotation,
               t: np.ndarray, size_m: float) -> None:
    """Warp ``marker`` (its outer black square = ``size_m``) into ``image`` at pose (rot, t)."""
    import cv2

    h = size_m / 2
    obj = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]])  # TL, TR, BR, BL
    cam = rot.apply(obj) + t
    uv = (cam @ K.T)[:, :2] / cam[:, 2:3]
    side = marker.shape[0]
    pad = side // 4
    src_img = cv2.copyMakeBorder(marker, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    a, b = pad - 0.5, pad + side - 0.5
    src = np.array([[a, a], [b, a], [b, b], [a, b]], dtype=np.float32)
    H = cv2.getPerspectiveTransform(src, uv.astype(np.float32))
    warped = cv2.warpPerspective(src_img, H, image.shape[::-1], flags=cv2.INTER_LINEAR,
                                 borderValue=0)
    mask = cv2.warpPerspective(np.full_like(src_img, 255), H, image.shape[::-1],
                               flags=cv2.INTER_NEAREST, borderValue=0)
    image[mask > 0] = warped[mask > 0]


CAM_K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
CAM_POSES = {1: (Rotation.from_euler("xyz", [180 + 15, 10, 20], degrees=True),
                 np.array([-0.045, 0.01, 0.35])),
             9: (Rotation.from_euler("xyz", [180 - 10, -12, -30], degrees=True),
                 np.array([0.05, -0.02, 0.37]))}
TIP_BIOTAC_M = np.array([-0.005, 0.0, -0.009])  # tip centre in the BioTac frame


def camera_rig() -> Rig:
    """A rig that puts the probe tip centre (3 cm along the probe tag's z) at BioTac
    (-5, 0, -9) mm for the poses of ``CAM_POSES`` (BioTac axes = camera axes)."""
    r1, t1 = CAM_POSES[1]
    r9, t9 = CAM_POSES[9]
    tip_cam = t9 + r9.apply([0.0, 0.0, 0.03])
    T_cam_bt = Transform(tip_cam - TIP_BIOTAC_M, np.array([0.0, 0.0, 0.0, 1.0]))
    T_btag_bt = Transform.from_rotation(r1, t1).inverse() * T_cam_bt
    return rig_from_dict({
        "biotac_tag_id": 1, "probe_tag_id": 9,
        "T_biotactag_biotac": {"translation": T_btag_bt.translation_m.tolist(),
                               "rotation_xyzw": T_btag_bt.rotation_xyzw.tolist()},
        "T_probetag_tip": {"translation": [0.0, 0.0, 0.03], "rotation_xyzw": [0, 0, 0, 1]},
        "T_probetag_ft": {"translation": [0.0, 0.0, 0.012], "rotation_xyzw": [0, 0, 0, 1]},
        "probe_tip_radius": 0.002, "biotac_radius": 0.007,
    })


def write_camera_recording(path: Path, *, fmt: str = "bag", seconds: float = 1.0) -> None:
    """Tactile (100 Hz, E17 pressed), wrench (1 N along the probe) and 30 Hz mono8 images of
    tags 36h11 ids 1 and 9 with a CameraInfo; no tag detections."""
    import cv2

    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    scene = np.full((480, 640), 190, dtype=np.uint8)
    for tag, (rot, t_cam_tag) in CAM_POSES.items():
        render_tag(scene, cv2.aruco.generateImageMarker(d, tag, 200), CAM_K, rot, t_cam_tag, 0.04)
    t0 = 1_600_000_000_000_000_000
    n = int(seconds * 100)
    with RecordingWriter(path, fmt=fmt) as w:
        ros2 = fmt != "bag"
        w.add_topic("/rh/tactile", "sr_robot_msgs/msg/BiotacAll")
        w.add_topic("/wireless_ft/wrench_3", "geometry_msgs/msg/WrenchStamped")
        w.add_topic("/camera/camera_info", "sensor_msgs/msg/CameraInfo")
        w.add_topic("/camera/image_raw", "sensor_msgs/msg/Image")
        vec = "geometry_msgs/msg/Vector3"
        for i in range(n):
            t = t0 + i * 10_000_000
            e = np.full(19, 3000, np.int16)
            if i >= 5:
                e[16] -= 200  # E17 pressed
                e[3] += 20
            bts = [w.msg("sr_robot_msgs/msg/Biotac", pac0=0, pac1=0, pac=np.zeros(2, np.int16),
                         pdc=2000, tac=2000, tdc=1500, electrodes=e) for _ in range(5)]
            w.write("/rh/tactile", t, w.msg("sr_robot_msgs/msg/BiotacAll",
                                           header=w.header(t, "rh", i), tactiles=bts))
            # the F/T feels +1 N along the probe tag's z (toward the camera): the probe pushes
            # the BioTac away from the camera, camera +z = BioTac +z, into the pad
            wr = w.msg("geometry_msgs/msg/Wrench", force=w.msg(vec, x=0.0, y=0.0, z=1.0),
                       torque=w.msg(vec, x=0.0, y=0.0, z=0.0))
            w.write("/wireless_ft/wrench_3", t + 1000, w.msg(
                "geometry_msgs/msg/WrenchStamped", header=w.header(t + 1000, "ft", i), wrench=wr))
        cam = "camera_optical"
        for j in range(int(seconds * 30) + 1):
            t = t0 + j * 33_333_333
            info = {"header": w.header(t, cam, j), "height": 480, "width": 640,
                    "distortion_model": "plumb_bob",
                    ("d" if ros2 else "D"): np.zeros(5), ("k" if ros2 else "K"): CAM_K.ravel(),
                    ("r" if ros2 else "R"): np.eye(3).ravel(),
                    ("p" if ros2 else "P"): np.c_[CAM_K, np.zeros(3)].ravel(),
                    "binning_x": 0, "binning_y": 0,
                    "roi": w.msg("sensor_msgs/msg/RegionOfInterest", x_offset=0, y_offset=0,
                                 height=0, width=0, do_rectify=False)}
            w.write("/camera/camera_info", t, w.msg("sensor_msgs/msg/CameraInfo", **info))
            w.write("/camera/image_raw", t, w.msg(
                "sensor_msgs/msg/Image", header=w.header(t, cam, j), height=480, width=640,
                encoding="mono8", is_bigendian=0, step=640, data=scene.ravel()))


# --------------------------------------------------------------------------- ingest checks


def assert_sensors_match(rec_sensors: dict[str, SensorStream], exp: Expected, *,
                         pac_in_msg: bool = True) -> None:
    """The streams read back hold exactly what ``write_biotac_all`` / ``write_biotac_hand`` wrote.

    ``pac_in_msg``: the messages carry a pac buffer (not the 2011/2015 ``Biotac`` variants).
    """
    assert sorted(rec_sensors) == sorted(exp.electrodes)
    for sid, stream in rec_sensors.items():
        np.testing.assert_array_equal(stream.t_ns, exp.t_ns)
        np.testing.assert_array_equal(stream.electrodes, exp.electrodes[sid])
        np.testing.assert_array_equal(stream.pdc, exp.pdc[sid])
        np.testing.assert_array_equal(stream.tdc, exp.tdc[sid])
        np.testing.assert_array_equal(stream.tac, exp.tac[sid])
        if pac_in_msg:
            np.testing.assert_array_equal(stream.pac_values, np.concatenate(exp.pac[sid]))
            np.testing.assert_array_equal(np.diff(stream.pac_offsets), [len(p) for p in exp.pac[sid]])
        if sid in exp.pac0:
            np.testing.assert_array_equal(stream.pac0, exp.pac0[sid])
            np.testing.assert_array_equal(stream.pac1, exp.pac1[sid])


def assert_error_last(err: str) -> None:
    """Notes on stderr (``info``) may come first; then exactly one ``error: ...`` line, last,
    and no traceback."""
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines and "Traceback" not in err, err
    assert_one_line_error(lines[-1])
    assert sum(line.startswith("error: ") for line in lines) == 1, err


def snapshot(root: Path) -> dict[str, bytes | None]:
    """Every file (its bytes) and folder (None) under ``root``, by relative path."""
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(root.rglob("*"))}


def write_hand(path: Path, electrodes: np.ndarray, pdc: np.ndarray, tdc: np.ndarray, *,
               fmt: str = "bag") -> None:
    """A BiotacAll recording whose five fingers all carry the given counts."""
    n = electrodes.shape[0]
    with RecordingWriter(path, fmt=fmt) as w:
        w.add_topic("/rh/tactile", "sr_robot_msgs/msg/BiotacAll")
        for i in range(n):
            tactiles = [w.msg("sr_robot_msgs/msg/Biotac", pac0=0, pac1=0,
                              pac=np.zeros(2, np.int16), pdc=int(pdc[i]), tac=2000,
                              tdc=int(tdc[i]), electrodes=electrodes[i].astype(np.int16))
                        for _ in FINGERS]
            t = T0 + i * 10_000_000
            w.write("/rh/tactile", t, w.msg("sr_robot_msgs/msg/BiotacAll",
                                            header=w.header(t, "rh_palm", i), tactiles=tactiles))


# --- synthetic arrays (no files), shared with bench/ (PYTHONPATH=tests)

def stream_from_arrays(
    electrodes: npt.ArrayLike,
    pdc: npt.ArrayLike,
    tdc: npt.ArrayLike,
    *,
    t_ns: npt.ArrayLike | None = None,
    sensor_id: str = "ff",
    rate_hz: float = 100.0,
) -> SensorStream:
    """A SensorStream from count arrays (rounded to int16; tac and pac zero), for tests/benches.

    Args:
        electrodes: n x k counts.
        pdc: n counts.
        tdc: n counts.
        t_ns: Sample times (default: ``rate_hz`` from 0).
        sensor_id: Sensor id.
        rate_hz: Rate of the default times.
    """
    e = np.rint(np.asarray(electrodes, np.float64)).astype(np.int16)
    n = e.shape[0]
    t = (np.arange(n, dtype=np.int64) * round(1e9 / rate_hz) if t_ns is None
         else np.asarray(t_ns, np.int64))
    z = np.zeros(n, np.int16)
    return SensorStream(
        id=sensor_id, topic="/rh/tactile", msgtype="sr_robot_msgs/msg/BiotacAll", t_ns=t.copy(),
        electrodes=e, pdc=np.rint(np.asarray(pdc, np.float64)).astype(np.int16),
        tdc=np.rint(np.asarray(tdc, np.float64)).astype(np.int16), tac=z, pac0=z.copy(),
        pac1=z.copy(), pac_values=np.zeros(0, np.int16), pac_offsets=np.zeros(n + 1, np.int64),
    )


def synthetic_stream(
    sensor_id: str, *, minutes: float = 45.0, rate_hz: float = 100.0, seed: int = 0
) -> tuple[SensorStream, np.ndarray]:
    """A warm-up with presses, as a SensorStream; returns (stream, generating alpha)."""
    rng = np.random.default_rng(seed)
    n = int(minutes * 60 * rate_hz)
    t_s = np.arange(n) / rate_hz
    tdc = 1182.0 + 590.0 * (1.0 - np.exp(-t_s / 300.0)) + rng.normal(0, 0.5, n)
    alpha = rng.uniform(0.1, 0.9, 19)
    base = rng.uniform(2800, 3600, 19)
    press = ((t_s % 30.0) > 20.0) & ((t_s % 30.0) < 24.0)
    depth = rng.uniform(50, 300, 19)
    e = base + np.multiply.outer(tdc, alpha) - np.multiply.outer(press, depth)
    e += rng.normal(0, 1.0, e.shape)
    pdc = 850.0 + 120.0 * press + rng.normal(0, 0.7, n)
    return stream_from_arrays(e, pdc, tdc, sensor_id=sensor_id, rate_hz=rate_hz), alpha


def synthetic_presses(n: int = 100_000, *, seed: int = 0, presses: int = 500
                      ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64],
                                 npt.NDArray[np.int64]]:
    """Electrodes, true contacts and press ids of ``n`` samples in ``presses`` presses.

    Each press touches near a random electrode; electrodes drop with a Gaussian of the
    distance on the skin (sigma 3 mm, depth 40-400 counts), bulge by up to 20 counts elsewhere,
    and carry 2 counts of noise.
    """
    rng = np.random.default_rng(seed)
    press = np.sort(rng.integers(0, presses, n))
    centre = ELECTRODE_SURFACE_MM[rng.integers(0, 19, presses)] + rng.normal(0, 1.5, (presses, 3))
    contact = project_to_surface(centre)[press]
    d = np.linalg.norm(contact[:, None, :] - ELECTRODE_SURFACE_MM[None], axis=2)
    depth = rng.uniform(40, 400, presses)[press][:, None]
    e = -depth * np.exp(-(d / 3.0) ** 2) + rng.uniform(0, 20, presses)[press][:, None] * (d > 6)
    e += rng.normal(0, 2.0, e.shape)
    return e, contact, press


# --- hand-made cold starts (temperature fit, replay, provenance)


def cold_start(n: int = 30_000, *, seed: int = 0, presses: bool = True, tdc_span: float = 400.0,
               sensor_id: str = "ff", offset: float = 0.0) -> tuple[SensorStream, np.ndarray]:
    """A warm-up built by hand: e = base + alpha * tdc + noise, presses every 40 s (25..28 s).

    tdc rises as 1180 + ``tdc_span`` * (1 - exp(-t / 200 s)); electrode noise 0.6 counts, tdc
    noise 0.5 counts; returns (stream at 100 Hz, generating alpha).
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 100.0
    tdc_true = 1180.0 + tdc_span * (1.0 - np.exp(-t / 200.0))
    alpha = rng.uniform(0.05, 0.6, 19)
    base = rng.uniform(2300, 2900, 19) + offset
    e = base + np.multiply.outer(tdc_true, alpha) + rng.normal(0, 0.6, (n, 19))
    pdc = 1500.0 + 0.01 * tdc_true + rng.normal(0, 0.45, n)
    if presses:
        on = (t % 40.0 > 25.0) & (t % 40.0 < 28.0)
        e[on] -= rng.uniform(50, 250, 19)
        pdc[on] += 120.0
    tdc = tdc_true + rng.normal(0, 0.5, n)
    return stream_from_arrays(e, pdc, tdc, sensor_id=sensor_id), alpha


def write_cold_start(path: Path, n: int = 6000, *, seed: int = 0, fmt: str = "bag"
                     ) -> tuple[SensorStream, np.ndarray]:
    """``cold_start`` without presses as a five-finger recording (``write_hand``)."""
    s, alpha = cold_start(n, seed=seed, presses=False)
    write_hand(path, s.electrodes, s.pdc, s.tdc, fmt=fmt)
    return s, alpha


def sha256_of(path: Path) -> str:
    """The sha256 of a file's bytes (what the provenance records for a file input)."""
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()


def electrodes_probe(root: Path, *, presses: int = 80, seed: int = 5) -> tuple[Path, Path, Path]:
    """A synthetic probe session (recording, rig, truth) for the electrode-calibration tests,
    generated once under ``root`` (pass the session's base temp) and reused by every module."""
    from biotac_calib.sim.scenarios import probe

    path = root / f"electrodes-probe-{presses}-{seed}" / "probe.bag"
    rig, truth = path.with_name("probe.rig.yaml"), path.with_name("probe.truth.yaml")
    if not (path.is_file() and rig.is_file() and truth.is_file()):
        path.parent.mkdir(parents=True, exist_ok=True)
        made = probe(path, fmt="bag", presses=presses, seed=seed)
        assert (made.recording, made.rig, made.truth) == (path, rig, truth)
    return path, rig, truth


def pdc_probe(root: Path, *, presses: int = 150, seed: int = 11) -> tuple[Path, Path, Path]:
    """A synthetic probe session (recording, rig, truth) for the pdc/force tests, generated once
    under ``root`` (pass the session's base temp) and reused by every module."""
    from biotac_calib.sim.scenarios import probe

    path = root / f"pdc-probe-{presses}-{seed}" / "probe.bag"
    rig, truth = path.with_name("probe.rig.yaml"), path.with_name("probe.truth.yaml")
    if not (path.is_file() and rig.is_file() and truth.is_file()):
        path.parent.mkdir(parents=True, exist_ok=True)
        made = probe(path, fmt="bag", presses=presses, seed=seed)
        assert (made.recording, made.rig, made.truth) == (path, rig, truth)
    return path, rig, truth


def pdc_samples(*, presses: int = 95, seed: int = 0, knee_n: float = 2.2,
                gains: npt.ArrayLike | None = None, max_force_n: float = 5.0) -> Any:
    """``ProbeSamples`` without a recording: presses at the 19 electrode locations in turn (the
    contact 0.5 mm off), force ramping up to a peak and back, pdc = gain * min(F, knee_n) +
    noise (0.5 counts). Default gains 60 + 5 i counts/N for electrode i (0-based)."""
    from biotac_calib.fit.probe_samples import ProbeSamples

    rng = np.random.default_rng(seed)
    g = np.asarray(gains if gains is not None else 60.0 + 5.0 * np.arange(19), dtype=np.float64)
    rows: list[tuple[np.ndarray, ...]] = []
    for p in range(presses):
        e = p % 19
        peak = rng.uniform(0.3, max_force_n)
        force = peak * np.sin(np.linspace(0.02, np.pi - 0.02, 120))
        force = force[force >= 0.1]
        point = project_to_surface(ELECTRODE_SURFACE_MM[e] + rng.normal(0, 0.3, 3))
        pdc = g[e] * np.minimum(force, knee_n) + rng.normal(0, 0.5, force.size)
        rows.append((force, pdc, np.repeat(point[None, :], force.size, axis=0),
                     np.full(force.size, p, dtype=np.int64)))
    force, pdc, contact, press = (np.concatenate(c) for c in zip(*rows, strict=True))
    m = force.size
    electrodes = np.zeros((m, 19))
    near = np.argmin(np.linalg.norm(contact[:, None, :] - ELECTRODE_SURFACE_MM[None], axis=2),
                     axis=1)
    electrodes[np.arange(m), near] = -100.0 * force
    counts = {"samples": m, "valid": m, "off_surface": 0, "below_force": 0}
    return ProbeSamples(sensor_id="ff", t_ns=T0 + np.arange(m, dtype=np.int64) * 10_000_000,
                        electrodes=electrodes, pdc=pdc, contact_mm=contact, normal_force_n=force,
                        press_id=press, radius_mm=7.0, counts=counts)


# --- damaged recordings (tests/robustness): a synthesis with NaN/inf wrench samples or
# saturated counts put in where a test wants them


def press_centres_s(syn: Any) -> np.ndarray:
    """Seconds from the first tactile stamp to the middle of each probe press's hold."""
    plan = syn.plan
    return np.asarray(plan.start + plan.rise + plan.hold / 2.0)


def damage_synthesis(syn: Any, *, nan_at_s: float | None = None, nan_count: int = 0,
                     inf_at_s: float | None = None, inf_count: int = 0,
                     saturate_at_s: float | None = None, saturate_count: int = 0,
                     sensor: str = "ff", channels: tuple[str, ...] = ("e5",),
                     level: int = 4095) -> Any:
    """A copy of a ``Synthesis`` with ``nan_count`` F/T samples (all three force components)
    NaN and ``inf_count`` infinite (+inf x), each run centred at its time (s from the first
    tactile stamp), and ``saturate_count`` tactile samples of ``sensor`` from
    ``saturate_at_s`` with ``channels`` (``e<i>``, ``pdc``) at ``level``."""
    import dataclasses

    t0 = int(syn.stamps_ns[0])
    wrench = syn.wrench
    if wrench is not None and (nan_count or inf_count):
        force = wrench.force_n.copy()
        t_s = (wrench.stamps_ns - t0) / 1e9
        for at, count, value in ((nan_at_s, nan_count, np.nan), (inf_at_s, inf_count, np.inf)):
            if at is None or count == 0:
                continue
            first = int(np.searchsorted(t_s, at)) - count // 2
            if value is np.nan:
                force[first:first + count] = np.nan
            else:
                force[first:first + count, 0] = np.inf
        wrench = dataclasses.replace(wrench, force_n=force)
    counts = dict(syn.counts)
    if saturate_at_s is not None and saturate_count:
        c = counts[sensor]
        e, pdc = c.electrodes.copy(), c.pdc.copy()
        first = int(np.searchsorted((syn.stamps_ns - t0) / 1e9, saturate_at_s))
        rows = slice(first, first + saturate_count)
        for ch in channels:
            if ch == "pdc":
                pdc[rows] = level
            else:
                e[rows, int(ch[1:]) - 1] = level
        counts[sensor] = dataclasses.replace(c, electrodes=e, pdc=pdc)
    return dataclasses.replace(syn, wrench=wrench, counts=counts)


def write_damaged(path: Path, scenario: str = "probe", *, fmt: str = "bag", seed: int = 3,
                  presses: int = 12, minutes: float = 6.0, **damage: Any) -> Any:
    """Write a probe (``presses``) or cold start (``minutes``) synthesis damaged as
    ``damage_synthesis`` says, with its rig and truth files; returns the undamaged
    ``Synthesis`` (its plan, counts and wrench as generated)."""
    from biotac_calib.sim.coldstart import build_coldstart
    from biotac_calib.sim.probe import build_probe
    from biotac_calib.sim.synth_recording import write_synthesis

    syn = (build_probe(None, presses=presses, seed=seed) if scenario == "probe"
           else build_coldstart(None, minutes=minutes, seed=seed))
    write_synthesis(damage_synthesis(syn, **damage), path, fmt=fmt)
    return syn
