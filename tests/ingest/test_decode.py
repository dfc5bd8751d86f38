"""The bulk decoder against rosbags' generic deserializer, and the generic fallback it hands rows to
(rows whose layout differs from the template, big-endian CDR)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from builders import T0, write_biotac_all

from biotac_calib.core.errors import RecordingError
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.decode import Columns, decode_batch, flatten_message
from biotac_calib.ingest.message_types import BIOTAC, BIOTAC_ALL
from biotac_calib.ingest.storage.containers import Source


def _decode(src: Source, topic: str, msgtype: str) -> Columns:
    batch = src.raw(topic)
    src.require_definition(topic, msgtype)
    return decode_batch(batch.data, batch.starts, batch.lengths, msgtype=msgtype,
                        fielddefs=src.fielddefs, cdr=src.is2,
                        deserialize=lambda raw: src.deserialize(raw, msgtype))


def _assert_equals_rosbags(src: Source, topic: str, msgtype: str, cols: Columns) -> None:
    """Every field of every message equals what rosbags' deserializer gives for it."""
    batch = src.raw(topic)
    for i in range(len(batch)):
        raw = batch.data[batch.starts[i] : batch.starts[i] + batch.lengths[i]].tobytes()
        flat = flatten_message(src.deserialize(raw, msgtype), msgtype, src.fielddefs)
        assert flat
        for path, value in flat.items():
            if path in cols.data:
                np.testing.assert_array_equal(cols.data[path][i], value)
            else:
                values, counts = cols.ragged[path]
                start = int(counts[:i].sum())
                np.testing.assert_array_equal(values[start : start + counts[i]], value)


def test_bulk_decoder_equals_generic_deserializer(tmp_path: Path) -> None:
    """Rows of another length get their own template; the result is rosbags'."""
    write_biotac_all(tmp_path / "m.bag", n=30, pac_counts=(20, 20, 21))
    with Source([tmp_path / "m.bag"]) as src:
        cols = _decode(src, "/rh/tactile", BIOTAC_ALL)
        assert cols.generic_rows == 0 and "tactiles.0.pac" in cols.ragged  # 20 and 21 samples
        _assert_equals_rosbags(src, "/rh/tactile", BIOTAC_ALL, cols)


def _biotac_all(w: Any, i: int) -> Any:
    rng = np.random.default_rng(i)
    tactiles = [w.msg(BIOTAC, pac0=int(rng.integers(4096)), pac1=1,
                      pac=rng.integers(0, 4096, 20).astype(np.int16),
                      pdc=int(rng.integers(4096)), tac=2, tdc=int(rng.integers(4096)),
                      electrodes=rng.integers(0, 4096, 19).astype(np.int16)) for _ in range(5)]
    return w.msg(BIOTAC_ALL, header=w.header(T0 + i * 10_000_000, "rh_palm", i), tactiles=tactiles)


def test_big_endian_rows_among_little_endian_go_generic(tmp_path: Path) -> None:
    """Big-endian CDR rows share the length of the little-endian ones but not their layout."""
    from biotac_calib.ingest.recording_writer import RecordingWriter

    path = tmp_path / "be.mcap"
    big = {i for i in range(12) if i % 3 == 1}
    with RecordingWriter(path, fmt="mcap") as w:
        w.add_topic("/rh/tactile", BIOTAC_ALL)
        for i in range(12):
            msg = _biotac_all(w, i)
            raw = w.typestore.serialize_cdr(msg, BIOTAC_ALL, little_endian=i not in big)
            assert (raw[1] == 0) == (i in big)  # encapsulation: CDR_BE 0x0000, CDR_LE 0x0001
            w.write_raw("/rh/tactile", T0 + i * 10_000_000, raw)
    with Source([path]) as src:
        cols = _decode(src, "/rh/tactile", BIOTAC_ALL)
        assert cols.generic_rows == len(big) > 0
        _assert_equals_rosbags(src, "/rh/tactile", BIOTAC_ALL, cols)
    rec = read_recording([path])
    assert (rec.decoded_fast, rec.decoded_generic) == (12 - len(big), len(big))
    np.testing.assert_array_equal(rec.sensors["ff"].t_ns, T0 + np.arange(12) * 10_000_000)


def test_big_endian_fixed_layout_goes_generic(tmp_path: Path) -> None:
    """A type without length prefixes: only the encapsulation byte tells big-endian rows apart."""
    from rosbags.typesys import get_types_from_msg

    from biotac_calib.ingest.message_types import make_typestore
    from biotac_calib.ingest.recording_writer import RecordingWriter

    msgtype = "lab_msgs/msg/Sample"
    store = make_typestore(ros2=True)
    store.register(get_types_from_msg("int16 pdc\nint32 tdc\nfloat64 x\nint16[19] electrodes\n", msgtype))
    path = tmp_path / "fixed.mcap"
    with RecordingWriter(path, fmt="mcap", typestore=store) as w:
        w.add_topic("/lab/sample", msgtype)
        for i in range(6):
            msg = w.msg(msgtype, pdc=100 + i, tdc=-70000 - i, x=0.25 * i,
                        electrodes=np.arange(19, dtype=np.int16) * (i + 1))
            w.write_raw("/lab/sample", T0 + i, w.typestore.serialize_cdr(msg, msgtype, little_endian=False))
    with Source([path]) as src:
        cols = _decode(src, "/lab/sample", msgtype)
        assert cols.generic_rows == 6
        _assert_equals_rosbags(src, "/lab/sample", msgtype, cols)
        np.testing.assert_array_equal(cols.get("pdc"), 100 + np.arange(6))
        np.testing.assert_array_equal(cols.get("tdc"), -70000 - np.arange(6))
        np.testing.assert_array_equal(cols.get("x"), 0.25 * np.arange(6))


def test_row_that_cannot_be_laid_out_goes_generic_and_is_left_out_there(tmp_path: Path) -> None:
    """A row the template walk cannot lay out goes to rosbags; if rosbags cannot read it either,
    it is left out and listed (with rosbags' message), and the reader counts it."""
    from biotac_calib.ingest.recording_writer import RecordingWriter

    path = tmp_path / "odd.bag"
    with RecordingWriter(path, fmt="bag") as w:
        w.add_topic("/rh/tactile", BIOTAC_ALL)
        for i in range(5):
            raw = bytes(w.typestore.serialize_ros1(_biotac_all(w, i), BIOTAC_ALL))
            if i == 3:
                raw += b"\x00" * 3  # longer than its layout
            w.write_raw("/rh/tactile", T0 + i * 10_000_000, raw)
    with Source([path]) as src:
        cols = _decode(src, "/rh/tactile", BIOTAC_ALL)
    assert (cols.n, cols.generic_rows) == (4, 1)
    assert cols.undecodable.tolist() == [3] and cols.index.tolist() == [0, 1, 2, 4]
    assert cols.first_error.startswith("message 3 of type sr_robot_msgs/msg/BiotacAll: ")
    assert cols.get("tactiles.0.pdc").shape == (4,)
    rec = read_recording([path])
    np.testing.assert_array_equal(rec.sensors["ff"].t_ns, T0 + np.array([0, 1, 2, 4]) * 10_000_000)
    assert (rec.counts.read, rec.counts.used, rec.counts.skipped) == (5, 4, {"undecodable": 1})
    assert any(w.startswith(f"{path}: /rh/tactile: 1 of 5 messages cannot be deserialized")
               for w in rec.warnings)
    with pytest.raises(RecordingError, match=rf"^{path}: read 5 messages, used 4, skipped 1 "
                                             r"\(undecodable 1\); `strict` refuses"):
        read_recording([path], strict=True)


def test_most_messages_undecodable_is_an_error_naming_the_file(tmp_path: Path) -> None:
    """More than half of a topic lost is not damage but a wrong definition (or a broken file)."""
    from biotac_calib.ingest.recording_writer import RecordingWriter

    path = tmp_path / "bad.bag"
    with RecordingWriter(path, fmt="bag") as w:
        w.add_topic("/rh/tactile", BIOTAC_ALL)
        for i in range(5):
            raw = bytes(w.typestore.serialize_ros1(_biotac_all(w, i), BIOTAC_ALL))
            w.write_raw("/rh/tactile", T0 + i * 10_000_000, raw + (b"\x00" if i != 2 else b""))
    with pytest.raises(RecordingError, match=rf"^{path}: /rh/tactile: 4 of 5 messages cannot be "
                                             r"deserialized \(first: message 0 of type"):
        read_recording([path])
