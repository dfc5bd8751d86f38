"""AprilTag poses from camera images: a rendered scene, and camera recordings to ground truth."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from builders import CAM_POSES, camera_rig, render_tag, write_camera_recording
from scipy.spatial.transform import Rotation

from biotac_calib.core.errors import TopicError
from biotac_calib.groundtruth import RigStreams, ground_truth
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.tags import detect_tags, tag_poses_from_camera, tag_poses_from_images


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


@pytest.mark.parametrize("fmt", ["bag", "mcap"])
def test_tags_from_camera_images_in_a_recording(tmp_path: Path, fmt: str) -> None:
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
    # The generator's truth is (-5, 0, -7) mm; the detected tag poses are off by up to ~2.8 mm
    # in depth (checked above), which moves the tip. Measured (OpenCV 5.1, every frame alike:
    # the scene is static): mean contact off by 0.40 mm in x, 0.04 mm in y, < 0.001 mm in z.
    # 0.5 mm keeps a 0.1 mm margin over that.
    np.testing.assert_allclose(truth.contact_mm[truth.valid].mean(axis=0), [-5, 0, -7], atol=0.5)
    v = truth.valid
    np.testing.assert_allclose(truth.force_magnitude_n[v], 1.0, atol=1e-9)
    # the probe axis is tilted against the pad normal by the tag's ~18 deg: cos ~ 0.95
    z_probe = CAM_POSES[9][0].apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(truth.normal_force_n[v], -z_probe[2], atol=0.03)
    with pytest.raises(TopicError, match="no sensor_msgs/CameraInfo on /cam/info"):
        tag_poses_from_camera([path], camera_info_topic="/cam/info", tag_size_m=0.04)


def test_a_damaged_frame_is_skipped_and_counted_and_frames_stream(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import biotac_calib.ingest.images as images
    from biotac_calib.ingest.storage.containers import Source

    path = tmp_path / "cam.mcap"
    write_camera_recording(path, fmt="mcap")
    real = images.decode_image
    calls = {"n": 0}

    def damaged_third(msg: object, msgtype: str) -> object:
        calls["n"] += 1
        if calls["n"] == 3:
            raise ValueError("truncated JPEG")
        return real(msg, msgtype)

    whole = Source.raw

    def whole_topic(self: Source, topic: str) -> object:
        assert "image" not in topic, "the frames must not be read as one batch"
        return whole(self, topic)  # the camera info is

    monkeypatch.setattr(images, "decode_image", damaged_third)
    monkeypatch.setattr(Source, "raw", whole_topic)  # frames stream one message at a time
    counts = images.FrameCounts()
    tags = tag_poses_from_camera([path], camera_info_topic="/camera/camera_info",
                                 tag_size_m=0.04, family="36h11", counts=counts)
    assert (counts.read, counts.used, counts.skipped) == (31, 30, 1)
    assert counts.first_skip == "image 2 cannot be decoded (truncated JPEG)"
    assert len(tags[1]) == 30  # the damaged frame is never passed on
