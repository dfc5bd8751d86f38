"""Ground truth from the rig: hand-computed transforms, alignment, presses, rig errors, tags."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from biotac_calib.errors import RecordingError, RigError, TopicError
from biotac_calib.groundtruth import (
    Rig,
    RigStreams,
    Transform,
    detect_tags,
    ground_truth,
    interpolate_poses,
    load_rig,
    rig_from_dict,
    rig_to_dict,
    rig_yaml_text,
    segment_presses,
    tag_poses_from_images,
)
from biotac_calib.ingest.recording import TagPoses, Wrench

S2 = math.sqrt(0.5)
RIG_TEXT = """\
biotac_tag_id: 1
probe_tag_id: 9
T_biotactag_biotac: {translation: [0.0, -0.002, -0.009], rotation_xyzw: [0.0, 0.0, -0.7071068, 0.7071068]}
T_probetag_tip: {translation: [0.0, 0.0, 0.03], rotation_xyzw: [0.0, 0.0, 0.0, 1.0]}   # tip centre
T_probetag_ft: {translation: [0.0, 0.0, 0.012], rotation_xyzw: [0.0, 0.0, 0.0, 1.0]}
probe_tip_radius: 0.002   # m
biotac_radius: 0.007      # m
"""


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
    n = t_ns.size
    return TagPoses(tag_id, "camera", t_ns.astype(np.int64), np.tile(trans, (n, 1)).astype(float),
                    np.tile(quat, (n, 1)).astype(float))


def wrench_of(t_ns: np.ndarray, force: np.ndarray) -> Wrench:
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


def test_load_rig_example(tmp_path: Path) -> None:
    p = tmp_path / "x.rig.yaml"
    p.write_text(RIG_TEXT)
    rig = load_rig(p)
    assert (rig.biotac_tag_id, rig.probe_tag_id) == (1, 9)
    assert rig.probe_tip_radius_m == 0.002 and rig.biotac_radius_m == 0.007
    assert np.linalg.norm(rig.T_biotactag_biotac.rotation_xyzw) == pytest.approx(1.0, abs=1e-12)
    # -90 deg about z: the BioTac x axis is the tag's -y axis.
    np.testing.assert_allclose(rig.T_biotactag_biotac.rotation.apply([1, 0, 0]), [0, -1, 0],
                               atol=1e-6)
    again = rig_from_dict(rig_to_dict(rig))
    np.testing.assert_allclose(again.T_probetag_tip.translation_m, [0, 0, 0.03])
    text = rig_yaml_text(rig, title="a test rig")
    assert text.startswith("# a test rig\n") and "probe_tip_radius: 0.002   # m\n" in text
    assert "T_biotactag_biotac: {translation: [0.0, -0.002, -0.009], rotation_xyzw: " in text
    (tmp_path / "again.rig.yaml").write_text(text)
    written = load_rig(tmp_path / "again.rig.yaml")
    for key in ("T_biotactag_biotac", "T_probetag_tip", "T_probetag_ft"):
        np.testing.assert_allclose(getattr(written, key).as_matrix(), getattr(rig, key).as_matrix(),
                                   atol=1e-7)
    assert rig_to_dict(written)["biotac_radius"] == 0.007


def test_transform_compose_and_inverse_by_hand() -> None:
    a = Transform(np.array([1.0, 2.0, 3.0]), np.array([0, 0, S2, S2]))  # +90 deg about z
    b = Transform(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))
    # (1, 0, 0) rotated to (0, 1, 0), then shifted: (1, 3, 3).
    np.testing.assert_allclose(a.apply([1.0, 0.0, 0.0]), [1.0, 3.0, 3.0], atol=1e-12)
    np.testing.assert_allclose((a * b).translation_m, [1.0, 3.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(a.inverse().apply([1.0, 3.0, 3.0]), [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose((a * a.inverse()).as_matrix(), np.eye(4), atol=1e-12)


def test_ground_truth_hand_computed_90_degrees() -> None:
    truth = ground_truth(hand_streams(), hand_rig(), sensor_id="ff", min_force_n=0.3)
    assert truth.counts["valid"] == truth.counts["samples"] == 200
    np.testing.assert_allclose(truth.tip_mm[truth.valid], np.tile([-5.0, 0.0, -9.0], (200, 1)),
                               atol=1e-9)
    # x < 0: the cylinder, x kept, (y, z) scaled to 7 mm.
    np.testing.assert_allclose(truth.contact_mm[truth.valid], np.tile([-5, 0, -7], (200, 1)),
                               atol=1e-9)
    np.testing.assert_allclose(truth.tip_offset_mm, 0.0, atol=1e-9)  # 9 - 7 - 2
    # F/T z flipped about x: measured +2 z is -2 z on the probe tag = camera; the probe pushes
    # the BioTac with +2 N camera z = BioTac z (a rotation about z keeps z).
    np.testing.assert_allclose(truth.force_biotac_n, np.tile([0, 0, 2.0], (200, 1)), atol=1e-9)
    np.testing.assert_allclose(truth.normal_force_n, 2.0, atol=1e-9)  # inward normal is +z
    assert len(truth.presses) == 1 and truth.presses[0].samples == 200
    np.testing.assert_allclose(truth.presses[0].mean_contact_mm, [-5, 0, -7], atol=1e-9)


def test_ground_truth_sphere_side_and_lateral_force() -> None:
    # Tip at BioTac (9, 0, 0) mm = camera (0.1, 0.019, 0.5): the fingertip sphere.
    st = hand_streams(np.tile([0.0, -1.5, 0.0], (1050, 1)))
    tags = dict(st.tags)
    tags[9] = tags_static(tags[9].t_ns, 9, [0.1, 0.019, 0.47], [0, 0, 0, 1])
    truth = ground_truth(RigStreams(st.t_ns, tags, st.wrench), hand_rig())
    np.testing.assert_allclose(truth.contact_mm[truth.valid][0], [7.0, 0.0, 0.0], atol=1e-9)
    # F/T y flipped by the 180 deg x rotation: the probe feels +1.5 N camera y = BioTac +x
    # (pushed out of the skin), so it pushes the BioTac with -1.5 N x: inward, +1.5 N normal.
    np.testing.assert_allclose(truth.force_biotac_n[truth.valid][0], [-1.5, 0, 0], atol=1e-9)
    np.testing.assert_allclose(truth.normal_force_n[truth.valid], 1.5, atol=1e-9)


def test_interpolation_and_slerp_between_detections() -> None:
    t = np.array([0, 100_000_000], dtype=np.int64)
    q = Rotation.from_rotvec([[0, 0, 0], [0, 0, math.pi / 2]]).as_quat()
    trans, quat = interpolate_poses(t, [[0.0, 0.0, 0.0], [1.0, 2.0, 0.0]], q,
                                    np.array([25_000_000, 50_000_000, 150_000_000]))
    np.testing.assert_allclose(trans.values[:2], [[0.25, 0.5, 0], [0.5, 1.0, 0]])
    angle = Rotation.from_quat(quat[1]).as_euler("xyz", degrees=True)[2]
    assert angle == pytest.approx(45.0, abs=1e-9)
    assert trans.ok.tolist() == [True, True, False]  # never extrapolated
    assert np.isnan(quat[2]).all()


def test_gaps_and_span_are_dropped_and_counted() -> None:
    st = hand_streams(tactile_s=3.0)  # tags and wrench end at 2.1 s
    bt = st.tags[9]
    keep = (bt.t_ns < 500_000_000) | (bt.t_ns > 900_000_000)  # 0.4 s hole > 3 periods (0.1 s)
    tags = {1: st.tags[1], 9: TagPoses(9, "camera", bt.t_ns[keep], bt.translation_m[keep],
                                       bt.quaternion_xyzw[keep])}
    w = st.wrench
    wkeep = (w.t_ns < 1_500_000_000) | (w.t_ns > 1_520_000_000)  # 20 ms hole > 3 x 2 ms
    truth = ground_truth(RigStreams(st.t_ns, tags, wrench_of(w.t_ns[wkeep], w.force_n[wkeep])),
                         hand_rig())
    c = truth.counts
    last_tag = int(st.tags[1].t_ns[-1])
    assert c["outside_overlap"] == int((st.t_ns > last_tag).sum()) == 90  # 2.10 .. 2.99 s
    hole = (st.t_ns > bt.t_ns[~keep][0] - 33_333_333) & (st.t_ns < bt.t_ns[~keep][-1] + 33_333_334)
    assert c["tag_gap"] == int(hole.sum()) and c["tag_gap"] > 40
    assert c["wrench_gap"] == 3  # 1.50, 1.51, 1.52 s lie in the 1.498 .. 1.522 s bracket
    assert np.all(np.isnan(truth.contact_mm[~truth.valid & (st.t_ns > last_tag)]))
    assert c["valid"] == c["samples"] - c["outside_overlap"] - c["tag_gap"] - c["wrench_gap"]
    # Presses are cut by force alone: the tag hole does not split the press, nor does the
    # short wrench hole (unknown force for < 0.5 s keeps the state).
    assert len(truth.presses) == 1


def test_off_surface_samples_are_dropped() -> None:
    st = hand_streams()
    tags = dict(st.tags)
    # Probe 6 mm lower: tip centre 15 mm from the axis, 6 mm off the skin (15 - 7 - 2).
    tags[9] = tags_static(tags[9].t_ns, 9, [0.1, 0.005, 0.455], [0, 0, 0, 1])
    truth = ground_truth(RigStreams(st.t_ns, tags, st.wrench), hand_rig(), max_offset_mm=5.0)
    np.testing.assert_allclose(truth.tip_offset_mm, 6.0, atol=1e-9)
    assert truth.counts["off_surface"] == 200 and truth.counts["valid"] == 0
    ok = ground_truth(RigStreams(st.t_ns, tags, st.wrench), hand_rig(), max_offset_mm=6.5)
    assert ok.counts["valid"] == 200


def test_press_segmentation_hysteresis_and_min_duration() -> None:
    t = np.arange(100) * 10_000_000
    f = np.zeros(100)
    f[10:40] = 1.0
    f[20:23] = 0.2   # dips below on (0.3) but not below off (0.15): same press
    f[50:53] = 1.0   # 20 ms blip: shorter than 0.1 s, dropped
    f[60:80] = 0.5
    f[70] = 0.1      # below off: splits the press
    press = segment_presses(t, f, on_n=0.3, min_duration_s=0.05)
    assert set(press[10:40]) == {0} and press[9] == -1 and press[40] == -1
    assert set(press[50:53]) == {-1}
    assert set(press[60:70]) == {1} and press[70] == -1 and set(press[71:80]) == {2}
    # Unknown force: 0.3 s keeps the press, 0.6 s ends it.
    g = np.ones(200)
    g[50:80] = np.nan
    g[120:180] = np.nan
    p2 = segment_presses(np.arange(200) * 10_000_000, g, on_n=0.3)
    assert set(p2[:120]) == {0} and set(p2[120:180]) == {-1} and set(p2[180:]) == {1}


def test_bad_rig_files(tmp_path: Path) -> None:
    good = yaml.safe_load(RIG_TEXT)

    def write(data: object) -> Path:
        p = tmp_path / "bad.rig.yaml"
        p.write_text(yaml.safe_dump(data))
        return p

    missing = {k: v for k, v in good.items() if k != "probe_tag_id"}
    with pytest.raises(RigError, match="missing key probe_tag_id"):
        load_rig(write(missing))
    bad_q = dict(good, T_probetag_tip={"translation": [0, 0, 0.03], "rotation_xyzw": [0, 0, 0, 2]})
    with pytest.raises(RigError, match=r"T_probetag_tip\.rotation_xyzw has norm 2\.000000"):
        load_rig(write(bad_q))
    bad_shape = dict(good, T_probetag_ft={"translation": [0, 0], "rotation_xyzw": [0, 0, 0, 1]})
    with pytest.raises(RigError, match="translation must be a list of 3"):
        load_rig(write(bad_shape))
    with pytest.raises(RigError, match="not found"):
        load_rig(tmp_path / "nope.yaml")
    (tmp_path / "broken.yaml").write_text("a: [1, 2\n")
    with pytest.raises(RigError, match="not valid YAML"):
        load_rig(tmp_path / "broken.yaml")
    # 1e-4 off unit: accepted and renormalized.
    near = dict(good, T_probetag_tip={"translation": [0, 0, 0.03],
                                      "rotation_xyzw": [0, 0, 0, 1.0001]})
    assert load_rig(write(near)).T_probetag_tip.rotation_xyzw[3] == 1.0


def test_unknown_tag_ids_and_no_overlap() -> None:
    rig = rig_from_dict(dict(rig_to_dict(hand_rig()), probe_tag_id=4))
    with pytest.raises(RigError, match=r"tag id 4 not in the recording \(tag ids found: 1, 9\)"):
        ground_truth(hand_streams(), rig)
    st = hand_streams()
    late = RigStreams(st.t_ns + 10_000_000_000, st.tags, st.wrench)
    with pytest.raises(RecordingError, match="no overlap in time"):
        ground_truth(late, hand_rig())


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


@pytest.mark.parametrize(("family", "dict_name"), [("16h5", "DICT_APRILTAG_16h5"),
                                                   ("36h11", "DICT_APRILTAG_36h11")])
def test_detect_tags_on_a_rendered_scene(family: str, dict_name: str) -> None:
    import cv2

    K = np.array([[900.0, 0, 640], [0, 900.0, 360], [0, 0, 1]])
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dict_name))
    scene = np.full((720, 1280), 200, dtype=np.uint8)
    facing = Rotation.from_euler("x", 180, degrees=True)  # tag z toward the camera
    poses = {1: (facing * Rotation.from_euler("xyz", [20, -15, 30], degrees=True),
                 np.array([-0.05, 0.02, 0.4])),
             9: (facing * Rotation.from_euler("xyz", [-10, 25, -60], degrees=True),
                 np.array([0.06, -0.03, 0.45]))}
    for tag, (rot, t) in poses.items():
        render_tag(scene, cv2.aruco.generateImageMarker(d, tag, 240), K, rot, t, 0.04)
    found = detect_tags(scene, camera_matrix=K, dist_coeffs=np.zeros(5), tag_size_m=0.04,
                        family=family)
    assert [f[0] for f in found] == [1, 9]
    for tag, trans, quat in found:
        rot, t = poses[tag]
        # Corners land within ~0.3 px of the rendered ones: ~1 mm in depth at 0.4 m.
        assert np.linalg.norm(trans - t) < 3e-3  # metres
        assert np.linalg.norm((trans - t)[:2]) < 1e-3
        assert (Rotation.from_quat(quat) * rot.inv()).magnitude() < math.radians(2.0)
    # The same through the image-sequence helper, with per-id sizes (id 9 left out).
    tags = tag_poses_from_images([7, 8], [scene, scene], camera_matrix=K, tag_size_m={1: 0.04},
                                 family=family)
    assert sorted(tags) == [1] and tags[1].t_ns.tolist() == [7, 8]


# --------------------------------------------------------------------------- camera recordings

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

    from biotac_calib.ingest.writers import RecordingWriter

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


@pytest.mark.parametrize("fmt", ["bag", "mcap"])
def test_tags_from_camera_images_in_a_recording(tmp_path: Path, fmt: str) -> None:
    from biotac_calib.groundtruth import tag_poses_from_camera
    from biotac_calib.ingest import read_recording

    path = tmp_path / ("cam.bag" if fmt == "bag" else "cam.mcap")
    write_camera_recording(path, fmt=fmt)
    rec = read_recording([path])
    assert rec.tags == {}  # no detections recorded
    tags = tag_poses_from_camera([path], camera_info_topic="/camera/camera_info",
                                 tag_size_m=0.04, family="36h11")
    assert sorted(tags) == [1, 9] and len(tags[1]) == 31 and tags[1].frame_id == "camera_optical"
    assert tags[1].t_ns[1] - tags[1].t_ns[0] == 33_333_333
    for tag, (rot, t) in CAM_POSES.items():
        np.testing.assert_allclose(tags[tag].translation_m, np.tile(t, (31, 1)), atol=3e-3)
        err = (Rotation.from_quat(tags[tag].quaternion_xyzw) * rot.inv()).magnitude()
        assert np.all(err < math.radians(2.0))
    assert rec.wrench is not None
    truth = ground_truth(RigStreams(rec.sensor("ff").t_ns, tags, rec.wrench), camera_rig())
    assert truth.counts["valid"] == 99  # the first tactile stamp precedes the first wrench
    # both tags' depth errors (~1 mm) move the tip; the contact stays within ~2 mm
    np.testing.assert_allclose(truth.contact_mm[truth.valid].mean(axis=0), [-5, 0, -7], atol=2.0)
    v = truth.valid
    np.testing.assert_allclose(truth.force_magnitude_n[v], 1.0, atol=1e-9)
    # the probe axis is tilted against the pad normal by the tag's ~18 deg: cos ~ 0.95
    z_probe = CAM_POSES[9][0].apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(truth.normal_force_n[v], -z_probe[2], atol=0.03)
    with pytest.raises(TopicError, match="no sensor_msgs/CameraInfo on /cam/info"):
        tag_poses_from_camera([path], camera_info_topic="/cam/info", tag_size_m=0.04)
