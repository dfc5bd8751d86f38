"""Wrench and AprilTag topics: detection arrays of both packages, tag frames on /tf."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from builders import T0, write_biotac_all

from biotac_calib.core.errors import TopicError
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.reader import tag_id_of_frame
from biotac_calib.ingest.recording_writer import RecordingWriter


@pytest.mark.parametrize("fmt", ["bag", "mcap"])
@pytest.mark.parametrize("tagtype", ["apriltags_ros/msg/AprilTagDetectionArray",
                                     "apriltag_ros/msg/AprilTagDetectionArray"])
def test_wrench_and_tags(tmp_path: Path, fmt: str, tagtype: str) -> None:
    path = tmp_path / ("w.bag" if fmt == "bag" else "w.mcap")
    exp = write_biotac_all(path, fmt=fmt, n=30, wrench=True, tags=tagtype)
    rec = read_recording([path])
    assert rec.wrench is not None and exp.force is not None
    np.testing.assert_array_equal(rec.wrench.force_n, exp.force)
    np.testing.assert_array_equal(rec.wrench.torque_nm, exp.torque)
    np.testing.assert_array_equal(rec.wrench.t_ns, exp.wrench_t_ns)
    assert rec.wrench.frame_id == "ft_sensor"
    assert sorted(rec.tags) == [1, 9]
    for tag_id, rows in exp.tags.items():
        poses = rec.tags[tag_id]
        np.testing.assert_array_equal(poses.t_ns, exp.tag_t_ns[tag_id])
        np.testing.assert_array_equal(poses.translation_m, rows[:, 0:3])
        np.testing.assert_array_equal(poses.quaternion_xyzw, rows[:, 3:7])
        assert poses.frame_id == "camera"


@pytest.mark.parametrize("fmt", ["bag", "mcap"])
def test_tag_poses_from_tf(tmp_path: Path, fmt: str) -> None:
    path = tmp_path / ("tf.bag" if fmt == "bag" else "tf.mcap")
    exp = write_biotac_all(tmp_path / "ref.bag", n=5)
    with RecordingWriter(path, fmt=fmt) as w:
        w.add_topic("/rh/tactile", "sr_robot_msgs/msg/BiotacAll")
        w.add_topic("/tf", "tf2_msgs/msg/TFMessage")
        for i in range(6):
            t = T0 + i * 33_000_000
            tfs = []
            for child, x in (("tag36h11:9", 0.1 * i), ("base_link", 5.0), ("tag_1", -0.2)):
                tr = w.msg("geometry_msgs/msg/Transform",
                           translation=w.msg("geometry_msgs/msg/Vector3", x=x, y=0.0, z=0.5),
                           rotation=w.msg("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0))
                tfs.append(w.msg("geometry_msgs/msg/TransformStamped", header=w.header(t, "camera", i),
                                 child_frame_id=child, transform=tr))
            w.write("/tf", t, w.msg("tf2_msgs/msg/TFMessage", transforms=tfs))
        tactiles = [w.msg("sr_robot_msgs/msg/Biotac", pac0=0, pac1=0, pac=np.zeros(0, np.int16), pdc=1,
                          tac=2, tdc=3, electrodes=exp.electrodes["ff"][0]) for _ in range(5)]
        w.write("/rh/tactile", T0, w.msg("sr_robot_msgs/msg/BiotacAll", header=w.header(T0),
                                         tactiles=tactiles))
    rec = read_recording([path])
    assert sorted(rec.tags) == [1, 9]
    np.testing.assert_allclose(rec.tags[9].translation_m[:, 0], 0.1 * np.arange(6))
    np.testing.assert_array_equal(rec.tags[9].t_ns, T0 + np.arange(6) * 33_000_000)
    assert rec.tags[1].frame_id == "camera"


@pytest.mark.parametrize(("frame", "tag_id"), [
    ("tag_1", 1), ("tag36h11:9", 9), ("/tag16h5_12", 12), ("tag16h5_3", 3), ("Tag_3", 3),
    ("tag_marker_5", 5), ("tag7", 7), ("tags/4", 4),
    ("base_link", None), ("camera_2", None), ("tag36h11", None), ("tag_9_x", None), ("", None),
])
def test_tag_id_of_frame(frame: str, tag_id: int | None) -> None:
    assert tag_id_of_frame(frame) == tag_id


def _write_tf(path: Path, transforms: list[tuple[int, str, str, float]]) -> None:
    """One TFMessage per (stamp offset ns, parent, child, x), in this order; no tactile topic."""
    with RecordingWriter(path) as w:
        w.add_topic("/tf", "tf2_msgs/msg/TFMessage")
        for i, (dt, parent, child, x) in enumerate(transforms):
            tr = w.msg("geometry_msgs/msg/Transform",
                       translation=w.msg("geometry_msgs/msg/Vector3", x=x, y=0.0, z=0.5),
                       rotation=w.msg("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0))
            tf = w.msg("geometry_msgs/msg/TransformStamped", header=w.header(T0 + dt, parent, i),
                       child_frame_id=child, transform=tr)
            w.write("/tf", T0 + 10 * i, w.msg("tf2_msgs/msg/TFMessage", transforms=[tf]))


def test_tf_tags_sorted_in_time_and_only_under_the_camera(tmp_path: Path) -> None:
    path = tmp_path / "tf.bag"
    _write_tf(path, [(3, "cam", "tag_9", 0.0), (1, "/cam", "tag_9", 3.0), (2, "cam", "tag_1", 6.0),
                     (1, "world", "cam", 9.0), (5, "cam", "/tag_9", 12.0), (4, "world", "tag_9", 15.0)])
    rec = read_recording([path], require_tactile=False)
    assert sorted(rec.tags) == [1, 9]
    assert rec.tags[9].t_ns.tolist() == [T0 + 1, T0 + 3, T0 + 5]
    np.testing.assert_array_equal(rec.tags[9].translation_m[:, 0], [3.0, 0.0, 12.0])
    assert rec.tags[9].frame_id == rec.tags[1].frame_id == "cam"
    assert any("1 tag transforms not under the camera frame 'cam'" in w for w in rec.warnings)


def test_tf_without_tag_frames(tmp_path: Path) -> None:
    path = tmp_path / "tf.bag"
    _write_tf(path, [(1, "world", "cam", 0.0), (2, "world", "base_link", 1.0)])
    assert read_recording([path], require_tactile=False).tags == {}  # found, not asked for
    with pytest.raises(TopicError, match=r"no AprilTag frames .* in /tf; pick the detections topic "
                                         r"with `tag_topic`"):
        read_recording([path], require_tactile=False, tag_topic="/tf")
