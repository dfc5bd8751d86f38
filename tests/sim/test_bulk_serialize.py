"""Bulk ROS1/CDR serialization: the bytes rosbags reads back, layout mismatches caught."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from biotac_calib.ingest.message_types import make_typestore
from biotac_calib.sim import serialize as ser
from biotac_calib.sim.synth_recording import APRILTAGS_ARRAY, BIOTAC_ALL, WRENCH_STAMPED


@pytest.mark.parametrize("cdr", [False, True])
def test_bulk_biotac_bytes_read_back_by_rosbags(cdr: bool) -> None:
    ts = make_typestore(ros2=cdr)
    rng = np.random.default_rng(0)
    n = 7
    arr = ser.biotac_all_layout(cdr=cdr, n_pac=20).new(n)
    stamps = 1_600_000_000_123_456_789 + np.arange(n) * 10_000_000
    ser.fill_stamp(arr, "header", stamps)
    values = {}
    for k in range(5):
        for f, shape in (("pac0", n), ("pac1", n), ("pdc", n), ("tac", n), ("tdc", n),
                         ("pac", (n, 20)), ("electrodes", (n, 19))):
            v = rng.integers(-32768, 32767, shape).astype(np.int16)
            arr[f"tactiles.{k}.{f}"] = v
            values[k, f] = v
    rows = ser.rows(arr)
    for i in range(n):
        raw = bytes(rows[i])
        # rosbags types its messages as object: they are classes built from the definitions
        msg: Any = (ts.deserialize_cdr(raw, BIOTAC_ALL) if cdr
               else ts.deserialize_ros1(raw, BIOTAC_ALL))
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamps[i]
        if not cdr:
            assert msg.header.seq == i
        for k in range(5):
            b = msg.tactiles[k]
            for f in ("pac0", "pac1", "pdc", "tac", "tdc"):
                assert getattr(b, f) == values[k, f][i]
            np.testing.assert_array_equal(b.pac, values[k, "pac"][i])
            np.testing.assert_array_equal(b.electrodes, values[k, "electrodes"][i])


@pytest.mark.parametrize("cdr", [False, True])
@pytest.mark.parametrize("frame", ["", "wireless_ft_3", "camera"])
def test_bulk_wrench_and_tag_bytes_read_back_by_rosbags(cdr: bool, frame: str) -> None:
    ts = make_typestore(ros2=cdr)
    arr = ser.wrench_stamped_layout(cdr=cdr, frame_id=frame).new(3)
    ser.fill_stamp(arr, "header", np.array([5, 10**9 + 7, 2 * 10**9]))
    force = np.array([[0.1, -2.5, 3.25], [1e-9, 2.0, -1.0], [4.0, 5.0, 6.0]])
    arr["force"] = force
    arr["torque"] = -force / 100
    msg: Any = (ts.deserialize_cdr if cdr else ts.deserialize_ros1)(bytes(ser.rows(arr)[1]),
                                                                    WRENCH_STAMPED)
    assert msg.header.frame_id == frame and msg.header.stamp.nanosec == 7
    assert (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z) == (1e-9, 2.0, -1.0)
    assert msg.wrench.torque.z == 0.01
    for k in (0, 1, 2):
        tag = ser.apriltags_array_layout(cdr=cdr, n_detections=k, frame_id=frame).new(1)
        for j in range(k):
            tag[f"d{j}.id"] = 9 - j
            tag[f"d{j}.size"] = 0.015
            tag[f"d{j}.header.sec"] = 3
            tag[f"d{j}.position"] = [0.1 * j, 0.2, 0.3]
            tag[f"d{j}.orientation"] = [0.0, 0.0, 0.6, 0.8]
        m: Any = (ts.deserialize_cdr if cdr else ts.deserialize_ros1)(bytes(ser.rows(tag)[0]),
                                                                      APRILTAGS_ARRAY)
        assert [d.id for d in m.detections] == [9 - j for j in range(k)]
        for j, d in enumerate(m.detections):
            assert d.pose.header.frame_id == frame and d.pose.header.stamp.sec == 3
            assert d.pose.pose.position.x == 0.1 * j and d.pose.pose.orientation.w == 0.8


def test_layout_mismatch_is_caught() -> None:
    ts = make_typestore(ros2=True)
    arr = ser.wrench_stamped_layout(cdr=True, frame_id="abc").new(1)
    v = ts.types["geometry_msgs/msg/Vector3"]
    msg = ts.types[WRENCH_STAMPED](
        header=ts.types["std_msgs/msg/Header"](
            stamp=ts.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="abd"),
        wrench=ts.types["geometry_msgs/msg/Wrench"](force=v(x=0., y=0., z=0.),
                                                   torque=v(x=0., y=0., z=0.)))
    with pytest.raises(AssertionError):
        ser.check_against_rosbags(ser.rows(arr)[0], msg, WRENCH_STAMPED, ts, cdr=True)
