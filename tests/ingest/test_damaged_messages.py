"""Damaged messages (issue 11, defects 2, 5 and 6): what rosbags refuses is left out and counted,
counts outside the 12-bit range are corrupt samples, duplicate stamps are warned, every data
error names its file, the time source printed is the one used, and ``--strict`` refuses loss."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from builders import T0, assert_one_line_error, run_cli, write_biotac_all

from biotac_calib.core.errors import RecordingError
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.decode import decode_batch, flatten_message
from biotac_calib.ingest.message_types import BIOTAC, BIOTAC_ALL, BIOTAC_HAND
from biotac_calib.ingest.recording_writer import RecordingWriter
from biotac_calib.ingest.storage.containers import Source

DATA = "biotac_sensors/msg/BioTacData"
Edit = Callable[[int, dict[str, Any]], None]
RawEdit = Callable[[int, bytes], bytes]


def _hand(path: Path, *, fmt: str = "bag", n: int = 20, edit: Edit | None = None,
          raw_edit: RawEdit | None = None) -> np.ndarray:
    """``n`` BioTacHand messages, sensors bt1 and bt2 (serials BT0001, BT0002), pdc 1000 + i
    (bt1) and 2000 + i (bt2); ``edit`` changes a sensor's fields before serializing, ``raw_edit``
    the bytes after. Returns the stamps."""
    t_ns = T0 + np.arange(n, dtype=np.int64) * 10_000_000
    with RecordingWriter(path, fmt=fmt) as w:
        w.add_topic("/biotac_pub", BIOTAC_HAND)
        zero = w.msg("builtin_interfaces/msg/Time", sec=0, nanosec=0)
        for i in range(n):
            data = []
            for p in (1, 2):
                fields: dict[str, Any] = {
                    "bt_serial": f"BT000{p}", "bt_position": p, "tdc_data": 1500 + i,
                    "tac_data": 2000 + p, "pdc_data": 1000 * p + i,
                    "pac_data": np.full(22, 100 * p + i, np.uint16),
                    "electrode_data": np.arange(19, dtype=np.uint16) * 10 + p * 1000 + i}
                if edit is not None:
                    edit(i, fields)
                data.append(w.msg(DATA, **fields))
            bt_time = w.msg("biotac_sensors/msg/BioTacTime", frame_start_time=zero, frame_end_time=zero,
                            tdc_ns_offset=0, tac_ns_offset=0, pdc_ns_offset=0,
                            pac_ns_offset=np.zeros(22, np.uint32),
                            electrode_ns_offset=np.zeros(19, np.uint32))
            msg = w.msg(BIOTAC_HAND, header=w.header(int(t_ns[i]), "", i), hand_id="left", bt_data=data,
                        bt_time=bt_time)
            raw = bytes(w.typestore.serialize_cdr(msg, BIOTAC_HAND) if w.ros2
                        else w.typestore.serialize_ros1(msg, BIOTAC_HAND))
            w.write_raw("/biotac_pub", int(t_ns[i]), raw_edit(i, raw) if raw_edit else raw)
    return t_ns


def _rosbags_messages(path: Path) -> list[Any]:
    """Every message through rosbags' own loop; None where rosbags refuses it."""
    from rosbags.highlevel import AnyReader

    out: list[Any] = []
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            try:
                out.append(reader.deserialize(raw, conn.msgtype))
            except Exception:
                out.append(None)
    return out


def test_uint16_counts_beyond_12_bits_are_corrupt_samples_not_wrapped(tmp_path: Path) -> None:
    """BioTacData's counts are uint16: 40000 is what rosbags gives (not -25536) and, beyond
    4095, a corrupt sample of that sensor only, left out with a warning naming the file."""
    path = tmp_path / "hand.bag"

    def edit(i: int, f: dict[str, Any]) -> None:
        if i == 5 and f["bt_position"] == 1:
            f["pdc_data"] = 40000
        if i == 7 and f["bt_position"] == 2:
            f["electrode_data"][3] = 4096

    t_ns = _hand(path, edit=edit)
    assert _rosbags_messages(path)[5].bt_data[0].pdc_data == 40000
    rec = read_recording([path])
    bt1, bt2 = rec.sensors["bt1"], rec.sensors["bt2"]
    np.testing.assert_array_equal(bt1.t_ns, np.delete(t_ns, 5))
    np.testing.assert_array_equal(bt1.pdc, np.delete(1000 + np.arange(20), 5))
    np.testing.assert_array_equal(bt2.t_ns, np.delete(t_ns, 7))
    np.testing.assert_array_equal(bt2.electrodes[:, 3], np.delete(2030 + np.arange(20), 7))
    assert bt1.pac_offsets[-1] == 19 * 22 and bt1.pac_values.min() == 100
    assert rec.counts.left_out == {"bt1": {"corrupt": 1}, "bt2": {"corrupt": 1}}
    assert (rec.counts.read, rec.counts.used, rec.counts.skipped_total) == (20, 20, 0)
    assert f"{path}: sensor bt1 (/biotac_pub): 1 of 20 samples have counts outside 0..4095 " \
           "(corrupt); left out" in rec.warnings
    with pytest.raises(RecordingError, match=rf"^{path}: read 20 messages, used 20, skipped 0; "
                                             r"left out 2 samples \(bt1 corrupt 1, bt2 corrupt 1\)"):
        read_recording([path], strict=True)


def test_negative_and_too_large_int16_counts_are_corrupt(tmp_path: Path) -> None:
    """sr_robot_msgs/Biotac counts are int16: a negative count, or a pac sample beyond 4095,
    is a corrupt sample of that finger; the other fingers keep the message."""
    exp = write_biotac_all(tmp_path / "all.bag", n=12)
    raw_rec = read_recording([tmp_path / "all.bag"])
    assert not raw_rec.counts.lost
    path = tmp_path / "bad.bag"
    with RecordingWriter(path, fmt="bag") as w:
        w.add_topic("/rh/tactile", BIOTAC_ALL)
        for i in range(12):
            tactiles = []
            for f in ("ff", "mf", "rf", "lf", "th"):
                pdc = -5 if (i, f) == (3, "ff") else int(exp.pdc[f][i])
                pac = exp.pac[f][i].copy()
                if (i, f) == (8, "mf"):
                    pac[4] = 5000
                tactiles.append(w.msg(BIOTAC, pac0=int(exp.pac0[f][i]), pac1=int(exp.pac1[f][i]), pac=pac,
                                      pdc=pdc, tac=int(exp.tac[f][i]), tdc=int(exp.tdc[f][i]),
                                      electrodes=exp.electrodes[f][i]))
            w.write("/rh/tactile", int(exp.t_ns[i]) + 500,
                    w.msg(BIOTAC_ALL, header=w.header(int(exp.t_ns[i]), "rh_palm", i), tactiles=tactiles))
    rec = read_recording([path])
    np.testing.assert_array_equal(rec.sensors["ff"].t_ns, np.delete(exp.t_ns, 3))
    np.testing.assert_array_equal(rec.sensors["ff"].pdc, np.delete(exp.pdc["ff"], 3))
    np.testing.assert_array_equal(rec.sensors["mf"].pac, np.delete(np.stack(exp.pac["mf"]), 8, axis=0))
    for f in ("rf", "lf", "th"):
        np.testing.assert_array_equal(rec.sensors[f].electrodes, exp.electrodes[f])
    assert rec.counts.left_out == {"ff": {"corrupt": 1}, "mf": {"corrupt": 1}}


def test_most_samples_out_of_range_is_an_error(tmp_path: Path) -> None:
    """A stream mostly outside 0..4095 is not raw BioTac counts: an error, not a warning."""
    path = tmp_path / "hand.bag"

    def edit(i: int, f: dict[str, Any]) -> None:
        if i % 3 and f["bt_position"] == 2:
            f["tdc_data"] = 5000 + i

    _hand(path, edit=edit, n=9)
    with pytest.raises(RecordingError, match=rf"^{path}: sensor bt2 \(/biotac_pub\): 6 of 9 samples "
                                             "have counts outside 0..4095"):
        read_recording([path])


@pytest.mark.parametrize("fmt", ["bag", "mcap"])
def test_invalid_utf8_string_is_left_out_where_rosbags_refuses_it(tmp_path: Path, fmt: str) -> None:
    """A serial that is not UTF-8 has the layout of the others: the bulk path used to take it.
    rosbags refuses the message, so the reader leaves it out and counts it."""
    path = tmp_path / f"hand.{fmt}"

    def raw_edit(i: int, raw: bytes) -> bytes:
        return raw.replace(b"BT0002", b"BT\xff\xfe02", 1) if i == 4 else raw

    t_ns = _hand(path, fmt=fmt, raw_edit=raw_edit)
    rosbags = _rosbags_messages(path)
    assert rosbags[4] is None and all(m is not None for k, m in enumerate(rosbags) if k != 4)
    rec = read_recording([path])
    for sid in ("bt1", "bt2"):
        np.testing.assert_array_equal(rec.sensors[sid].t_ns, np.delete(t_ns, 4))
    assert rec.sensors["bt2"].serial == "BT0002"
    assert (rec.counts.read, rec.counts.used, rec.counts.skipped) == (20, 19, {"undecodable": 1})
    assert any(w.startswith(f"{path}: /biotac_pub: 1 of 20 messages cannot be deserialized and are "
                            "left out (first: message 4 of type biotac_sensors/msg/BioTacHand: ")
               for w in rec.warnings)
    assert rec.decoded_generic == 0  # the refused row counts as skipped, not as decoded


def test_cdr_rows_rosbags_refuses_are_left_out(tmp_path: Path) -> None:
    """CDR: a string whose NUL terminator is gone, and 4 trailing bytes (rosbags allows 3),
    keep the layout of the other rows; rosbags refuses both, and so does the bulk path."""
    path = tmp_path / "hand.mcap"

    def raw_edit(i: int, raw: bytes) -> bytes:
        if i == 2:
            return raw.replace(b"left\x00", b"leftX", 1)  # hand_id's terminator
        return raw + b"\x00" * 4 if i == 6 else raw

    t_ns = _hand(path, fmt="mcap", raw_edit=raw_edit)
    rosbags = _rosbags_messages(path)
    assert [k for k, m in enumerate(rosbags) if m is None] == [2, 6]
    rec = read_recording([path])
    np.testing.assert_array_equal(rec.sensors["bt1"].t_ns, np.delete(t_ns, [2, 6]))
    assert rec.counts.skipped == {"undecodable": 2}


def test_big_endian_rows_of_a_fixed_layout_among_little_endian_ones(tmp_path: Path) -> None:
    """Without length prefixes only the encapsulation tells a big-endian row apart: each row's
    own, not the first row's, decides (they used to be read as little-endian)."""
    from rosbags.typesys import get_types_from_msg

    from biotac_calib.ingest.message_types import make_typestore

    msgtype = "lab_msgs/msg/Sample"
    store = make_typestore(ros2=True)
    store.register(get_types_from_msg("int16 pdc\nint32 tdc\nint16[19] electrodes\n", msgtype))
    path = tmp_path / "mixed.mcap"
    with RecordingWriter(path, fmt="mcap", typestore=store) as w:
        w.add_topic("/lab/sample", msgtype)
        for i in range(8):
            msg = w.msg(msgtype, pdc=300 + i, tdc=70000 + i, electrodes=np.arange(19, dtype=np.int16) + i)
            raw = w.typestore.serialize_cdr(msg, msgtype, little_endian=i % 3 != 2)
            w.write_raw("/lab/sample", T0 + i, raw)
    with Source([path]) as src:
        batch = src.raw("/lab/sample")
        cols = decode_batch(batch.data, batch.starts, batch.lengths, msgtype=msgtype,
                            fielddefs=src.fielddefs, cdr=True,
                            deserialize=lambda raw: src.deserialize(raw, msgtype))
    assert cols.generic_rows == 2
    np.testing.assert_array_equal(cols.get("pdc"), 300 + np.arange(8))
    np.testing.assert_array_equal(cols.get("tdc"), 70000 + np.arange(8))
    np.testing.assert_array_equal(cols.get("electrodes")[:, 5], 5 + np.arange(8))


def test_primitive_types_as_rosbags_gives_them(tmp_path: Path) -> None:
    """``byte`` is signed in rosbags, ``bool`` a bool (any non-zero byte is True), uint16 stays
    unsigned: the bulk columns hold the generic deserializer's values and dtypes."""
    from rosbags.typesys import get_types_from_msg

    from biotac_calib.ingest.message_types import make_typestore

    msgtype = "lab_msgs/msg/Prims"
    store = make_typestore(ros2=False)
    store.register(get_types_from_msg("byte b\nchar c\nbool f\nuint16 u\nbyte[3] bs\nbool[2] fs\n", msgtype))
    path = tmp_path / "prims.bag"
    with RecordingWriter(path, fmt="bag", typestore=store) as w:
        w.add_topic("/p", msgtype)
        for i in range(4):
            raw = bytes([200 + i, 250, 2 if i % 2 else 0]) + (65000 + i).to_bytes(2, "little") \
                + bytes([255, 128, i, 0, 7])
            w.write_raw("/p", T0 + i, raw)
    with Source([path]) as src:
        batch = src.raw("/p")
        cols = decode_batch(batch.data, batch.starts, batch.lengths, msgtype=msgtype,
                            fielddefs=src.fielddefs, cdr=False,
                            deserialize=lambda raw: src.deserialize(raw, msgtype))
        assert cols.generic_rows == 0
        for k in range(4):
            raw = batch.data[batch.starts[k] : batch.starts[k] + batch.lengths[k]].tobytes()
            flat = flatten_message(src.deserialize(raw, msgtype), msgtype, src.fielddefs)
            for name, value in flat.items():
                assert cols.get(name)[k].tolist() == np.asarray(value).tolist(), name
                assert cols.get(name).dtype == np.asarray(value).dtype, name
    assert cols.get("b").tolist() == [-56, -55, -54, -53]
    assert cols.get("f").tolist() == [False, True, False, True]
    assert cols.get("fs")[:, 1].tolist() == [True] * 4
    assert cols.get("u").tolist() == [65000, 65001, 65002, 65003]


def test_a_flipped_bt_position_is_a_corrupt_sample(tmp_path: Path) -> None:
    """One message whose slot names another position is damage (that slot's sample goes);
    sensors that really change places are still an error."""
    path = tmp_path / "flip.bag"

    def edit(i: int, f: dict[str, Any]) -> None:
        if i == 9 and f["bt_position"] == 1:
            f["bt_position"] = 257

    t_ns = _hand(path, edit=edit, n=30)
    rec = read_recording([path])
    np.testing.assert_array_equal(rec.sensors["bt1"].t_ns, np.delete(t_ns, 9))
    assert len(rec.sensors["bt2"]) == 30 and rec.counts.left_out == {"bt1": {"corrupt": 1}}

    def swap(i: int, f: dict[str, Any]) -> None:
        if i >= 20:
            f["bt_position"] = 3 - f["bt_position"]

    _hand(tmp_path / "swap.bag", edit=swap, n=30)
    with pytest.raises(RecordingError, match="changes bt_position between messages"):
        read_recording([tmp_path / "swap.bag"])


def test_unplugged_samples_in_a_plugged_stream_are_left_out(tmp_path: Path) -> None:
    path = tmp_path / "plug.bag"

    def edit(i: int, f: dict[str, Any]) -> None:
        if i in (3, 4) and f["bt_position"] == 2:
            f.update(pdc_data=-9784 % 65536, tac_data=32518, electrode_data=np.zeros(19, np.uint16))

    t_ns = _hand(path, edit=edit)
    rec = read_recording([path])
    np.testing.assert_array_equal(rec.sensors["bt2"].t_ns, np.delete(t_ns, [3, 4]))
    assert rec.counts.left_out == {"bt2": {"unplugged": 2}} and rec.unplugged == ()


def test_duplicate_stamps_are_warned_and_kept_in_recording_order(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Every pair of messages shares one stamp: a warning counts them; the table keeps each
    sensor's samples in recording order, and two exports are byte-identical."""
    stamps = T0 + np.repeat(np.arange(15, dtype=np.int64), 2) * 20_000_000
    exp = write_biotac_all(tmp_path / "dup.bag", n=30, stamps_ns=stamps)
    rec = read_recording([tmp_path / "dup.bag"])
    assert "/rh/tactile: 15 of 30 messages have the same header stamp as the message before " \
           "(duplicate stamps); kept in recording order" in rec.warnings
    np.testing.assert_array_equal(rec.sensors["ff"].pdc, exp.pdc["ff"])
    outs = []
    for name in ("a.csv", "b.csv"):
        code, _, err = run_cli(["export", str(tmp_path / "dup.bag"), "-o", str(tmp_path / name)], capsys)
        assert code == 0 and "warning: /rh/tactile: 15 of 30 messages have the same header stamp" in err
        outs.append((tmp_path / name).read_bytes())
    assert outs[0] == outs[1]
    table = pd.read_csv(tmp_path / "a.csv")
    # by time, then finger order: the two samples of ff at the first stamp, then mf's, ...
    assert table.sensor.tolist()[:10] == ["ff", "ff", "mf", "mf", "rf", "rf", "lf", "lf", "th", "th"]
    for f in ("ff", "th"):
        np.testing.assert_array_equal(table[table.sensor == f].pdc.to_numpy(), exp.pdc[f])
    code, out, _ = run_cli(["inspect", str(tmp_path / "dup.bag"), "--json"], capsys)
    assert any("15 of 30 messages have the same header stamp" in w for w in json.loads(out)["warnings"])


def _recompress_mcap(src: Path, dst: Path, compression: str) -> None:
    """``src``'s messages in a new mcap file with ``compression`` chunks (lz4, zstd)."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    with src.open("rb") as fin, dst.open("wb") as fout:
        writer = Writer(fout, compression=CompressionType[compression.upper()], chunk_size=4096)
        writer.start(profile="ros2", library="test")
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in make_reader(fin).iter_messages(log_time_order=False):
            assert schema is not None
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas[schema.id], channel.metadata)
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time, message.sequence)
        writer.finish()


def _chunk_data_offset(path: Path) -> int:
    """Where the compressed records of the first chunk start."""
    import struct

    from mcap.reader import make_reader

    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
        assert summary is not None
        ci = min(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
        f.seek(ci.chunk_start_offset + 9 + 24 + 4)
        (clen,) = struct.unpack("<I", f.read(4))
        return ci.chunk_start_offset + 9 + 24 + 4 + 4 + clen + 8


@pytest.mark.parametrize("compression", ["lz4", "zstd"])
def test_compressed_mcap_chunk_errors_name_the_file(tmp_path: Path, compression: str,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    write_biotac_all(tmp_path / "plain.mcap", fmt="mcap", n=40)
    path = tmp_path / f"{compression}.mcap"
    _recompress_mcap(tmp_path / "plain.mcap", path, compression)
    assert len(read_recording([path]).sensors["ff"]) == 40
    data = bytearray(path.read_bytes())
    at = _chunk_data_offset(path) + 20
    data[at : at + 64] = bytes(b ^ 0xFF for b in data[at : at + 64])
    bad = tmp_path / f"bad_{compression}.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match=rf"^{bad}: ") as info:
        read_recording([bad])
    assert "\n" not in str(info.value)
    code, _, err = run_cli(["inspect", str(bad)], capsys)
    assert code == 1 and str(bad) in err
    assert_one_line_error(err)


def test_damaged_lz4_bag_chunk_names_the_file(tmp_path: Path) -> None:
    write_biotac_all(tmp_path / "lz4.bag", n=60, compression="lz4", chunk_size=4000)
    data = bytearray((tmp_path / "lz4.bag").read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = bytes(b ^ 0xFF for b in data[mid : mid + 64])
    bad = tmp_path / "bad.bag"
    bad.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match=rf"^{bad}: "):
        read_recording([bad])


def test_inspect_prints_the_time_source_used(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Zero header stamps fall back to the receive time: inspect says so (log, or mixed when
    other topics keep their stamps), and where."""
    log_ns = T0 + np.arange(10, dtype=np.int64) * 10_000_000
    write_biotac_all(tmp_path / "z.bag", n=10, stamps_ns=np.zeros(10, np.int64), log_ns=log_ns, wrench=True)
    code, out, _ = run_cli(["inspect", str(tmp_path / "z.bag")], capsys)
    assert code == 0
    # (the wrench's stamps, near 0 s, and the tactile receive times are on two clocks here)
    assert out.splitlines()[1].split("   ")[1] == "time source: mixed (header stamps zero, receive " \
                                                 "time on /rh/tactile)"
    code, out, _ = run_cli(["inspect", str(tmp_path / "z.bag"), "--json"], capsys)
    data = json.loads(out)
    assert (data["time_source"], data["time_source_requested"]) == ("mixed", "header")
    assert data["time_sources"] == {"/rh/tactile": "log", "/wireless_ft/wrench_3": "header"}
    write_biotac_all(tmp_path / "only.bag", n=10, stamps_ns=np.zeros(10, np.int64), log_ns=log_ns)
    code, out, _ = run_cli(["inspect", str(tmp_path / "only.bag")], capsys)
    assert "time source: log (header stamps zero, receive time on /rh/tactile)" in out


def test_counts_on_stderr_in_json_and_strict(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "hand.bag"
    _hand(path, raw_edit=lambda i, raw: raw + b"\x00" if i == 11 else raw)
    good = tmp_path / "good.bag"
    _hand(good)
    code, out, err = run_cli(["export", str(good), "-o", str(tmp_path / "g.csv"), "--json"], capsys)
    assert code == 0 and "read 20 messages, used 20, skipped 0" in err.splitlines()
    assert json.loads(out) == {"output": str(tmp_path / "g.csv"), "rows": 40, "sensors": ["bt1", "bt2"],
                               "messages": {"read": 20, "used": 20, "skipped": 0, "skipped_by_reason": {},
                                            "samples_left_out": {}}}
    code, out, err = run_cli(["inspect", str(path), "--json"], capsys)
    assert code == 0 and "read 20 messages, used 19, skipped 1 (undecodable 1)" in err.splitlines()
    assert json.loads(out)["messages"] == {"read": 20, "used": 19, "skipped": 1,
                                           "skipped_by_reason": {"undecodable": 1}, "samples_left_out": {}}
    code, out, err = run_cli(["--strict", "export", str(path), "-o", str(tmp_path / "s.csv")], capsys)
    assert code == 1 and out == "" and not (tmp_path / "s.csv").exists()
    assert_one_line_error(err)
    assert err.startswith(f"error: {path}: read 20 messages, used 19, skipped 1 (undecodable 1); "
                          "--strict refuses")
    code, _, err = run_cli(["--strict", "inspect", str(good)], capsys)
    assert code == 0 and "read 20 messages, used 20, skipped 0" in err
