"""Bad input that is not about one storage: missing paths, no BioTac topic, empty recordings."""

from __future__ import annotations

from pathlib import Path

import pytest
from builders import T0

from biotac_calib.core.errors import RecordingError, TopicError
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.recording_writer import RecordingWriter


def test_missing_file_and_non_bag_folder(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="no such file"):
        read_recording([tmp_path / "nope.bag"])
    (tmp_path / "folder").mkdir()
    with pytest.raises(RecordingError, match="not a ROS2 bag"):
        read_recording([tmp_path / "folder"])


def test_no_biotac_topic_names_the_topics(tmp_path: Path) -> None:
    with RecordingWriter(tmp_path / "w.bag", fmt="bag") as w:
        w.add_topic("/wrench", "geometry_msgs/msg/WrenchStamped")
        vec = w.msg("geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=1.0)
        wr = w.msg("geometry_msgs/msg/Wrench", force=vec, torque=vec)
        w.write("/wrench", T0, w.msg("geometry_msgs/msg/WrenchStamped", header=w.header(T0), wrench=wr))
    with pytest.raises(TopicError, match=r"/wrench \[geometry_msgs/msg/WrenchStamped\].*`tactile_topics`"):
        read_recording([tmp_path / "w.bag"])
    with pytest.raises(TopicError, match="not a BioTac type"):
        read_recording([tmp_path / "w.bag"], tactile_topics=["/wrench"])
    with pytest.raises(TopicError,
                       match="no topic /rh/tactile.*topics: /wrench.*pick one with `tactile_topics`"):
        read_recording([tmp_path / "w.bag"], tactile_topics=["/rh/tactile"])


def test_empty_recording(tmp_path: Path) -> None:
    with RecordingWriter(tmp_path / "e.bag", fmt="bag") as w:
        w.add_topic("/rh/tactile", "sr_robot_msgs/msg/BiotacAll")
    with pytest.raises(RecordingError, match="no messages"):
        read_recording([tmp_path / "e.bag"])
