"""Ingest: every container and message variant decodes to exactly the values written."""

from __future__ import annotations

import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from builders import T0, Expected, write_biotac_all, write_biotac_hand
from conftest import PENN, PENN_FILES, needs_penn

from biotac_calib.errors import MessageDefinitionError, RecordingError, TopicError
from biotac_calib.ingest import SensorStream, read_recording
from biotac_calib.ingest.decode import decode_batch, flatten_message
from biotac_calib.ingest.reader import tag_id_of_frame

CONTAINERS = [("bag", "x.bag"), ("mcap", "x.mcap"), ("mcap-folder", "xbag"), ("sqlite3", "xdb")]


def assert_matches(rec_sensors: dict[str, SensorStream], exp: Expected, *, pac_in_msg: bool = True) -> None:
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


@pytest.mark.parametrize(("fmt", "name"), CONTAINERS)
@pytest.mark.parametrize("variant", ["current", "2015", "2011"])
def test_biotac_all_variants_every_container(tmp_path: Path, fmt: str, name: str, variant: str) -> None:
    exp = write_biotac_all(tmp_path / name, fmt=fmt, variant=variant, n=30)
    rec = read_recording([tmp_path / name])
    assert rec.decoded_generic == 0 and rec.decoded_fast == 30
    assert_matches(rec.sensors, exp, pac_in_msg=variant == "current")
    if variant != "current":  # no pac buffer: the samples are pac0, pac1
        ff = rec.sensors["ff"]
        np.testing.assert_array_equal(ff.pac, np.stack([exp.pac0["ff"], exp.pac1["ff"]], axis=1))


@pytest.mark.parametrize("compression", ["bz2", "lz4"])
def test_ros1_compressed_chunks(tmp_path: Path, compression: str) -> None:
    exp = write_biotac_all(tmp_path / "c.bag", compression=compression, n=60, chunk_size=4000)
    rec = read_recording([tmp_path / "c.bag"])
    assert_matches(rec.sensors, exp)


def test_split_bags_merge_in_time_order(tmp_path: Path) -> None:
    exp = write_biotac_all(tmp_path / "whole.bag", n=40)
    t = exp.t_ns
    a = write_biotac_all(tmp_path / "a_1.bag", n=20, seed=5, stamps_ns=t[20:])
    b = write_biotac_all(tmp_path / "a_0.bag", n=20, seed=6, stamps_ns=t[:20])
    rec = read_recording([tmp_path / "a_1.bag", tmp_path / "a_0.bag"])  # given out of order
    ff = rec.sensors["ff"]
    np.testing.assert_array_equal(ff.t_ns, t)
    np.testing.assert_array_equal(ff.electrodes, np.concatenate([b.electrodes["ff"], a.electrodes["ff"]]))
    assert len(rec.sources) == 2


def test_variable_pac_counts_and_biotac_sp(tmp_path: Path) -> None:
    exp = write_biotac_all(tmp_path / "v.mcap", fmt="mcap", n=25, pac_counts=(19, 20, 22), n_electrodes=24)
    rec = read_recording([tmp_path / "v.mcap"])
    assert rec.sensors["th"].n_electrodes == 24
    assert_matches(rec.sensors, exp)
    with pytest.raises(ValueError, match="varies"):
        _ = rec.sensors["ff"].pac


@pytest.mark.parametrize(("fmt", "name"), CONTAINERS)
def test_biotac_hand(tmp_path: Path, fmt: str, name: str) -> None:
    exp = write_biotac_hand(tmp_path / name, fmt=fmt)
    rec = read_recording([tmp_path / name])
    assert_matches(rec.sensors, exp)
    assert rec.sensors["bt2"].serial == "BT0002"
    np.testing.assert_array_equal(rec.sensors["bt1"].pac0, [p[0] for p in exp.pac["bt1"]])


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


def test_unplugged_fingers_are_reported_not_returned(tmp_path: Path) -> None:
    write_biotac_all(tmp_path / "u.bag", n=10, unplugged=(2, 3))
    rec = read_recording([tmp_path / "u.bag"])
    assert list(rec.sensors) == ["ff", "mf", "th"]
    assert rec.unplugged == ("rf", "lf")


def test_time_source_log_and_zero_stamp_fallback(tmp_path: Path) -> None:
    log_ns = T0 + np.arange(10, dtype=np.int64) * 10_000_000
    write_biotac_all(tmp_path / "z.bag", n=10, stamps_ns=np.zeros(10, np.int64), log_ns=log_ns)
    rec = read_recording([tmp_path / "z.bag"])
    assert any("zero" in w for w in rec.warnings)
    log = read_recording([tmp_path / "z.bag"], time_source="log")
    np.testing.assert_array_equal(rec.sensors["ff"].t_ns, log.sensors["ff"].t_ns)
    np.testing.assert_array_equal(log.sensors["ff"].t_ns, log_ns)


def test_bulk_decoder_equals_generic_deserializer(tmp_path: Path) -> None:
    """Rows of another layout mixed in go to the generic path; the result is the same."""
    from biotac_calib.ingest.containers import Source

    write_biotac_all(tmp_path / "m.bag", n=30, pac_counts=(20, 20, 21))
    with Source([tmp_path / "m.bag"]) as src:
        batch = src.raw("/rh/tactile")
        msgtype = "sr_robot_msgs/msg/BiotacAll"
        src.require_definition("/rh/tactile", msgtype)
        cols = decode_batch(batch.data, batch.starts, batch.lengths, msgtype=msgtype,
                            fielddefs=src.fielddefs, cdr=False,
                            deserialize=lambda raw: src.deserialize(raw, msgtype))
        assert cols.generic_rows == 0 and "tactiles.0.pac" in cols.ragged  # 20 and 21 samples
        for i in range(len(batch)):
            raw = batch.data[batch.starts[i] : batch.starts[i] + batch.lengths[i]].tobytes()
            flat = flatten_message(src.deserialize(raw, msgtype), msgtype, src.fielddefs)
            for path, value in flat.items():
                if path in cols.data:
                    np.testing.assert_array_equal(cols.data[path][i], value)
                else:
                    values, counts = cols.ragged[path]
                    start = int(counts[:i].sum())
                    np.testing.assert_array_equal(values[start : start + counts[i]], value)


# -- bad input ---------------------------------------------------------------------------------

def test_missing_file_and_non_bag_folder(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="no such file"):
        read_recording([tmp_path / "nope.bag"])
    (tmp_path / "folder").mkdir()
    with pytest.raises(RecordingError, match="not a ROS2 bag"):
        read_recording([tmp_path / "folder"])


def test_truncated_bag_and_mcap(tmp_path: Path) -> None:
    write_biotac_all(tmp_path / "t.bag", n=50)
    data = (tmp_path / "t.bag").read_bytes()
    (tmp_path / "cut.bag").write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match="truncated|corrupt|index"):
        read_recording([tmp_path / "cut.bag"])
    write_biotac_all(tmp_path / "t.mcap", fmt="mcap", n=50)
    data = (tmp_path / "t.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match="truncated|corrupt"):
        read_recording([tmp_path / "cut.mcap"])
    garbage = bytearray(data)
    garbage[200:4000] = b"\x00" * 3800  # inside the chunk: records no longer parse
    (tmp_path / "bad.mcap").write_bytes(bytes(garbage))
    with pytest.raises(RecordingError):
        read_recording([tmp_path / "bad.mcap"])


def test_no_biotac_topic_names_the_topics(tmp_path: Path) -> None:
    from biotac_calib.ingest.writers import RecordingWriter

    with RecordingWriter(tmp_path / "w.bag", fmt="bag") as w:
        w.add_topic("/wrench", "geometry_msgs/msg/WrenchStamped")
        vec = w.msg("geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=1.0)
        wr = w.msg("geometry_msgs/msg/Wrench", force=vec, torque=vec)
        w.write("/wrench", T0, w.msg("geometry_msgs/msg/WrenchStamped", header=w.header(T0), wrench=wr))
    with pytest.raises(TopicError, match=r"/wrench \[geometry_msgs/msg/WrenchStamped\].*`tactile_topics`"):
        read_recording([tmp_path / "w.bag"])
    with pytest.raises(TopicError, match="not a BioTac type"):
        read_recording([tmp_path / "w.bag"], tactile_topics=["/wrench"])
    with pytest.raises(TopicError, match="no topic /rh/tactile.*topics: /wrench"):
        read_recording([tmp_path / "w.bag"], tactile_topics=["/rh/tactile"])


def _strip_definitions(db_folder: Path) -> None:
    db = next(db_folder.glob("*.db3"))
    con = sqlite3.connect(db)
    tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    if "message_definitions" in tables:
        con.execute("DELETE FROM message_definitions")
    con.commit()
    con.close()


def test_sqlite_without_definitions_uses_shipped_ones(tmp_path: Path) -> None:
    exp = write_biotac_all(tmp_path / "nodefs", fmt="sqlite3", n=12)
    _strip_definitions(tmp_path / "nodefs")
    rec = read_recording([tmp_path / "nodefs"])
    assert_matches(rec.sensors, exp)


def test_unknown_type_without_definition_and_msg_dir(tmp_path: Path) -> None:
    from biotac_calib.ingest.types import make_typestore
    from biotac_calib.ingest.writers import RecordingWriter

    store = make_typestore(ros2=True)
    from rosbags.typesys import get_types_from_msg

    all_def = "std_msgs/Header header\nsr_robot_msgs/Biotac[5] tactiles\n"
    store.register(get_types_from_msg(all_def, "lab_msgs/msg/Tactile5"))
    exp = write_biotac_all(tmp_path / "ref", fmt="sqlite3", n=8)
    with RecordingWriter(tmp_path / "lab", fmt="sqlite3", typestore=store) as w:
        w.add_topic("/lab/tactile", "lab_msgs/msg/Tactile5")
        ref = read_recording([tmp_path / "ref"])
        for i in range(8):
            tactiles = [w.msg("sr_robot_msgs/msg/Biotac", pac0=0, pac1=0, pac=np.zeros(0, np.int16),
                              pdc=int(exp.pdc[f][i]), tac=int(exp.tac[f][i]), tdc=int(exp.tdc[f][i]),
                              electrodes=exp.electrodes[f][i]) for f in ("ff", "mf", "rf", "lf", "th")]
            w.write("/lab/tactile", int(exp.t_ns[i]),
                    w.msg("lab_msgs/msg/Tactile5", header=w.header(int(exp.t_ns[i])), tactiles=tactiles))
    _strip_definitions(tmp_path / "lab")
    with pytest.raises(MessageDefinitionError, match="lab_msgs/msg/Tactile5.*`msg_dirs`"):
        read_recording([tmp_path / "lab"], tactile_topics=["/lab/tactile"])
    msgs = tmp_path / "defs" / "lab_msgs" / "msg"
    msgs.mkdir(parents=True)
    (msgs / "Tactile5.msg").write_text(all_def)
    rec = read_recording([tmp_path / "lab"], tactile_topics=["/lab/tactile"], msg_dirs=[tmp_path / "defs"])
    np.testing.assert_array_equal(rec.sensors["ff"].electrodes, ref.sensors["ff"].electrodes)


def test_mixed_electrode_counts(tmp_path: Path) -> None:
    counts = np.array([19] * 10 + [24] * 10)
    write_biotac_all(tmp_path / "mix.bag", n=20, n_electrodes=19, electrode_counts=counts)
    with pytest.raises(RecordingError, match="mixed electrode counts"):
        read_recording([tmp_path / "mix.bag"])


def test_timestamps_going_backwards(tmp_path: Path) -> None:
    stamps = T0 + np.arange(20, dtype=np.int64) * 10_000_000
    stamps[12] = stamps[5]
    log_ns = T0 + np.arange(20, dtype=np.int64) * 10_000_000 + 1
    write_biotac_all(tmp_path / "back.bag", n=20, stamps_ns=stamps, log_ns=log_ns)
    with pytest.raises(RecordingError, match="backwards at message 12.*`time_source` log"):
        read_recording([tmp_path / "back.bag"])
    rec = read_recording([tmp_path / "back.bag"], time_source="log")
    assert len(rec.sensors["ff"]) == 20


def test_empty_recording(tmp_path: Path) -> None:
    from biotac_calib.ingest.writers import RecordingWriter

    with RecordingWriter(tmp_path / "e.bag", fmt="bag") as w:
        w.add_topic("/rh/tactile", "sr_robot_msgs/msg/BiotacAll")
    with pytest.raises(RecordingError, match="no messages"):
        read_recording([tmp_path / "e.bag"])


# -- the real recordings -----------------------------------------------------------------------

@needs_penn
@pytest.mark.parametrize("name", sorted(PENN_FILES))
def test_penn_recordings(name: str) -> None:
    rec = read_recording([PENN / name])
    assert sorted(rec.sensors) == ["bt1", "bt2"]
    for stream in rec.sensors.values():
        assert len(stream) == PENN_FILES[name]
        assert stream.n_electrodes == 19
        assert np.all(np.diff(stream.t_ns) >= 0)
        assert 500 < np.median(stream.pdc) < 4000  # raw pressure counts, not garbage
        assert np.diff(stream.pac_offsets).tolist() == [22] * len(stream)
    assert rec.decoded_generic == 0


@needs_penn
def test_penn_containers_agree_with_rosbags_loop() -> None:
    """The bulk path gives exactly what rosbags' own message loop gives."""
    from rosbags.highlevel import AnyReader

    path = PENN / "glass_bottle_01"
    rec = read_recording([path])
    with AnyReader([path]) as reader:
        # messages are dynamic classes of the bag's own types: rosbags returns them as object
        rows: list[Any] = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    electrodes = np.array([[d.electrode_data for d in m.bt_data] for m in rows])
    pdc = np.array([[d.pdc_data for d in m.bt_data] for m in rows])
    np.testing.assert_array_equal(rec.sensors["bt1"].electrodes, electrodes[:, 0])
    np.testing.assert_array_equal(rec.sensors["bt2"].pdc, pdc[:, 1])


@pytest.mark.parametrize("fmt", ["bag", "mcap"])
def test_tag_poses_from_tf(tmp_path: Path, fmt: str) -> None:
    from biotac_calib.ingest.writers import RecordingWriter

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
    from biotac_calib.ingest.writers import RecordingWriter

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
    with pytest.raises(TopicError, match=r"no AprilTag frames .* in /tf; pick the detections"):
        read_recording([path], require_tactile=False, tag_topic="/tf")


def test_gaps_are_reported(tmp_path: Path) -> None:
    from biotac_calib.ingest.summary import summarize

    stamps = T0 + np.arange(30, dtype=np.int64) * 10_000_000
    stamps[20:] += 500_000_000  # half a second without data
    write_biotac_all(tmp_path / "g.bag", n=30, stamps_ns=stamps)
    summary = summarize(read_recording([tmp_path / "g.bag"]))
    assert len(summary["gaps"]) == 1
    assert summary["gaps"][0]["duration_s"] == pytest.approx(0.51, abs=1e-3)
    assert summary["gaps"][0]["at_s"] == pytest.approx(0.19, abs=1e-3)


def test_same_recording_twice_is_refused(tmp_path: Path) -> None:
    from biotac_calib.errors import UsageError

    write_biotac_all(tmp_path / "a.bag", n=5)
    with pytest.raises(UsageError, match="given twice"):
        read_recording([tmp_path / "a.bag", tmp_path / ".." / tmp_path.name / "a.bag"])


def test_multiline_reader_errors_become_one_line(tmp_path: Path) -> None:
    write_biotac_all(tmp_path / "gb", fmt="mcap-folder", n=5)
    meta = tmp_path / "gb" / "metadata.yaml"
    meta.write_text(meta.read_text().replace("storage_identifier:", "storage_identifier: [\n  x: {"))
    with pytest.raises(RecordingError) as info:
        read_recording([tmp_path / "gb"])
    assert "\n" not in str(info.value)
