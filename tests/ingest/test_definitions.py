"""Message definitions: embedded ones win over ``msg_dirs`` and the shipped set; the shipped set
fills recordings without any; foreign types shaped like BiotacAll or BioTacHand (README, Inputs)."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from builders import T0, assert_sensors_match, run_cli, write_biotac_all, write_biotac_hand

from biotac_calib.core.errors import MessageDefinitionError, TopicError
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.message_types import BIOTAC, BIOTAC_ALL, make_typestore, shipped_definitions
from biotac_calib.ingest.recording_writer import RecordingWriter

CONTAINERS = [("bag", "x.bag"), ("mcap", "x.mcap"), ("mcap-folder", "xbag"), ("sqlite3", "xdb")]

# The shipped Biotac is "pac0 pac1 pac[] pdc tac tdc electrodes[]"; this one swaps pdc and tdc.
# Same byte layout, so the bulk decoder reads it either way: only the values tell which
# definition was used.
SWAPPED_BIOTAC = "int16 pac0\nint16 pac1\nint16[] pac\nint16 tdc\nint16 tac\nint16 pdc\nint16[] electrodes\n"


def _strip_definitions(db_folder: Path) -> None:
    db = next(db_folder.glob("*.db3"))
    con = sqlite3.connect(db)
    tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    if "message_definitions" in tables:
        con.execute("DELETE FROM message_definitions")
    con.commit()
    con.close()


def _swapped_store(*, ros2: bool) -> Any:
    """A typestore whose sr_robot_msgs/Biotac has pdc and tdc swapped."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    types = shipped_definitions()
    types.update(get_types_from_msg(SWAPPED_BIOTAC, BIOTAC))
    store.register(types)  # type: ignore[arg-type]
    return store


@pytest.mark.parametrize(("fmt", "name"), CONTAINERS)
def test_embedded_definitions_win_over_shipped_and_msg_dirs(tmp_path: Path, fmt: str, name: str) -> None:
    path = tmp_path / name
    pdc, tdc = np.array([100, 101, 102], np.int16), np.array([3000, 3001, 3002], np.int16)
    with RecordingWriter(path, fmt=fmt, typestore=_swapped_store(ros2=fmt != "bag")) as w:
        w.add_topic("/rh/tactile", BIOTAC_ALL)
        for i in range(3):
            tactiles = [w.msg(BIOTAC, pac0=0, pac1=0, pac=np.zeros(2, np.int16), pdc=int(pdc[i]),
                              tac=7, tdc=int(tdc[i]), electrodes=np.full(19, 5, np.int16))
                        for _ in range(5)]
            t = T0 + i * 10_000_000
            w.write("/rh/tactile", t, w.msg(BIOTAC_ALL, header=w.header(t, "rh", i), tactiles=tactiles))
    # a msg_dirs folder with the shipped field order: it only fills gaps, it does not override
    shipped = tmp_path / "defs" / "sr_robot_msgs" / "msg"
    shipped.mkdir(parents=True)
    (shipped / "Biotac.msg").write_text(
        "int16 pac0\nint16 pac1\nint16[] pac\nint16 pdc\nint16 tac\nint16 tdc\nint16[] electrodes\n")
    for msg_dirs in ([], [tmp_path / "defs"]):
        rec = read_recording([path], msg_dirs=msg_dirs)
        ff = rec.sensors["ff"]
        np.testing.assert_array_equal(ff.pdc, pdc)  # the shipped order would give tdc here
        np.testing.assert_array_equal(ff.tdc, tdc)


def test_sqlite_without_definitions_uses_shipped_ones(tmp_path: Path) -> None:
    exp = write_biotac_all(tmp_path / "nodefs", fmt="sqlite3", n=12)
    _strip_definitions(tmp_path / "nodefs")
    rec = read_recording([tmp_path / "nodefs"])
    assert_sensors_match(rec.sensors, exp)


def test_unknown_type_without_definition_and_msg_dir(tmp_path: Path) -> None:
    from rosbags.typesys import get_types_from_msg

    store = make_typestore(ros2=True)
    all_def = "std_msgs/Header header\nsr_robot_msgs/Biotac[5] tactiles\n"
    store.register(get_types_from_msg(all_def, "lab_msgs/msg/Tactile5"))
    exp = write_biotac_all(tmp_path / "ref", fmt="sqlite3", n=8)
    with RecordingWriter(tmp_path / "lab", fmt="sqlite3", typestore=store) as w:
        w.add_topic("/lab/tactile", "lab_msgs/msg/Tactile5")
        ref = read_recording([tmp_path / "ref"])
        for i in range(8):
            tactiles = [w.msg(BIOTAC, pac0=0, pac1=0, pac=np.zeros(0, np.int16),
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


LAB_HAND = "lab_msgs/msg/Hand"
LAB_HAND_DEF = ("std_msgs/Header header\nstring hand_id\nbiotac_sensors/BioTacData[] bt_data\n"
                "biotac_sensors/BioTacTime bt_time\n")


def _write_lab_hand(path: Path, ref: Path) -> None:
    """The messages of the BioTacHand recording ``ref``, retyped as lab_msgs/Hand (same fields)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_types_from_msg

    store = make_typestore(ros2=False)
    store.register(get_types_from_msg(LAB_HAND_DEF, LAB_HAND))
    with AnyReader([ref]) as reader, RecordingWriter(path, fmt="bag", typestore=store) as w:
        w.add_topic("/lab/hand", LAB_HAND)
        for conn, t, raw in reader.messages():
            w.write_raw("/lab/hand", t, raw)  # the byte layout is BioTacHand's
            assert conn.msgtype == "biotac_sensors/msg/BioTacHand"


def test_foreign_type_shaped_like_biotac_hand(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    exp = write_biotac_hand(tmp_path / "ref.bag", n=12)
    _write_lab_hand(tmp_path / "lab.bag", tmp_path / "ref.bag")
    with pytest.raises(TopicError, match="no BioTac topic"):  # not found by type alone
        read_recording([tmp_path / "lab.bag"])
    rec = read_recording([tmp_path / "lab.bag"], tactile_topics=["/lab/hand"])
    assert_sensors_match(rec.sensors, exp)
    assert {s.msgtype for s in rec.sensors.values()} == {LAB_HAND}
    code, out, _ = run_cli(["inspect", str(tmp_path / "lab.bag"), "--tactile-topic", "/lab/hand",
                            "--json"], capsys)
    assert code == 0
    sensors = json.loads(out)["sensors"]
    assert [(s["id"], s["topic"], s["count"], s["serial"]) for s in sensors] == [
        ("bt1", "/lab/hand", 12, "BT0001"), ("bt2", "/lab/hand", 12, "BT0002")]
