"""Damaged recordings through the shared reader (docs/guarantees.md, "Ingest").

Small recordings of every container (ROS1 plain, lz4 chunks, BioTacHand with its uint16 counts and
strings; mcap BiotacAll and BioTacHand; sqlite3) get random byte flips and truncations
(hypothesis, derandomized: the same cases on every run). Each case ends one of two ways:

- exit 0 with exactly what rosbags' own message loop gives for the rows both accept: the
  messages rosbags refuses are the ones skipped (same count), the samples with a count outside
  0..4095 are the ones left out (same count, per sensor), everything else equal, and the stderr
  counts line and warnings say so. Where rosbags gives no reference for an mcap or sqlite3
  file (it yields fewer messages than its index lists without an error, or fails on a record
  the indexes make redundant, such as a damaged channel record in the data section), the
  result must be the undamaged recording's, exactly; a ROS1 bag rosbags refuses is refused;
- a one-line error, exit 1 naming the damaged file (or 2), and no output file.

Never a traceback, a hang or a changed input (sha256 before and after).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import shutil
import signal
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
import pytest
from builders import T0, write_biotac_all, write_biotac_hand

from biotac_calib.core.errors import BiotacCalibError
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.recording import FINGERS, Recording
from biotac_calib_cli.app import main

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, event, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.control import currently_in_test_context  # noqa: E402

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)

HANG_S = 30
"""A case that takes this long is a hang (the recordings are a few kB)."""
TACTILE = ("sr_robot_msgs/msg/BiotacAll", "biotac_sensors/msg/BioTacHand")
WRENCH = "geometry_msgs/msg/WrenchStamped"


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One small recording per container and layout."""
    root = tmp_path_factory.mktemp("damage-base")
    out = {
        "plain.bag": root / "plain.bag", "lz4.bag": root / "lz4.bag", "hand.bag": root / "hand.bag",
        "all.mcap": root / "all.mcap", "hand.mcap": root / "hand.mcap", "sqlite3": root / "sqlite3",
    }
    write_biotac_all(out["plain.bag"], n=40, wrench=True, seed=3)
    write_biotac_all(out["lz4.bag"], n=40, compression="lz4", chunk_size=6000, seed=4)
    write_biotac_hand(out["hand.bag"], n=40, seed=5)
    write_biotac_all(out["all.mcap"], fmt="mcap", n=40, wrench=True, seed=6)
    write_biotac_hand(out["hand.mcap"], fmt="mcap", n=40, seed=7)
    write_biotac_all(out["sqlite3"], fmt="sqlite3", n=40, seed=8)
    return out


# ---------------------------------------------------------------------------- the reference


@dataclass
class Reference:
    """What rosbags' own message loop gives, judged by the documented rules."""

    readable: bool = True
    silent_loss: bool = False  # rosbags yields fewer messages than its index lists, no error
    read: int = 0
    refused: int = 0
    topic_lost: bool = False  # more than half a topic refused: an error
    streams: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    left_out: dict[str, int] = field(default_factory=dict)
    wrench: dict[str, np.ndarray] | None = None
    error_expected: bool = False  # time going backwards, a sensor mostly corrupt, ...


def _stamps(msgs: list[Any], log_ns: list[int]) -> np.ndarray:
    t = np.array([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in msgs], np.int64)
    return np.array(log_ns, np.int64) if t.size and (t == 0).mean() > 0.5 else t


def _in_range(*values: Any) -> bool:
    return all(bool(np.all((np.asarray(v, np.int64) >= 0) & (np.asarray(v, np.int64) <= 4095)))
               for v in values)


def _sensor_rows(msgs: list[Any]) -> dict[str, list[tuple[int, tuple[Any, ...] | None]]]:
    """Per sensor: (message position, (electrodes, pdc, tdc, tac, pac0, pac1, pac)), None where
    a BioTacHand slot names another sensor."""
    rows: dict[str, list[tuple[int, tuple[Any, ...] | None]]] = {}
    if msgs and hasattr(msgs[0], "tactiles"):
        for k, m in enumerate(msgs):
            for finger, b in zip(FINGERS, m.tactiles, strict=False):
                rows.setdefault(finger, []).append(
                    (k, (b.electrodes, b.pdc, b.tdc, b.tac, b.pac0, b.pac1, b.pac)))
        return rows
    slots: dict[int, list[tuple[int, Any]]] = {}
    for k, m in enumerate(msgs):
        for j, d in enumerate(m.bt_data):
            slots.setdefault(j, []).append((k, d))
    for entries in slots.values():
        positions = np.array([d.bt_position for _, d in entries])
        values, counts = np.unique(positions, return_counts=True)
        position = int(values[np.argmax(counts)])  # the reader's rule: the slot's usual sensor
        rows[f"bt{position}"] = [
            (k, (d.electrode_data, d.pdc_data, d.tdc_data, d.tac_data, d.pac_data[0], d.pac_data[1],
                 d.pac_data) if d.bt_position == position else None)
            for k, d in entries]
    return rows


def rosbags_reference(path: Path) -> Reference:
    from rosbags.highlevel import AnyReader

    from biotac_calib.ingest.message_types import make_typestore

    ref = Reference()
    by_topic: dict[str, list[tuple[int, Any]]] = {}
    try:
        try:
            reader = AnyReader([path])
            reader.open()
        except Exception as exc:
            if "no type definitions" not in str(exc):
                raise
            reader = AnyReader([path], default_typestore=make_typestore(ros2=True))
            reader.open()
        try:
            conns = [c for c in reader.connections if c.msgtype in (*TACTILE, WRENCH)]
            listed = sum(c.msgcount for c in conns)
            for conn, t, raw in reader.messages(connections=conns):
                ref.read += 1
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                except Exception:
                    msg = None
                by_topic.setdefault(conn.topic, []).append((t, msg))
        finally:
            reader.close()
    except Exception:
        ref.readable = False
        return ref
    ref.silent_loss = ref.read < listed
    for entries in by_topic.values():
        msgs = [m for _, m in entries if m is not None]
        refused = len(entries) - len(msgs)
        ref.refused += refused
        ref.topic_lost |= refused > 0.5 * len(entries)
        if not msgs:
            continue
        t_ns = _stamps(msgs, [t for t, m in entries if m is not None])
        ref.error_expected |= bool(np.any(np.diff(t_ns) < 0))
        if hasattr(msgs[0], "wrench"):
            w = [m.wrench for m in msgs]
            ref.wrench = {"t_ns": t_ns, "force": np.array([[v.force.x, v.force.y, v.force.z] for v in w])}
            continue
        for sid, rows in _sensor_rows(msgs).items():
            good = [(k, r) for k, r in rows if r is not None and _in_range(*r)]
            ref.left_out[sid] = len(rows) - len(good)
            ref.error_expected |= ref.left_out[sid] > 0.5 * len(rows)
            ref.streams[sid] = {
                "t_ns": t_ns[[k for k, _ in good]],
                "electrodes": np.array([r[0] for _, r in good], np.int64).reshape(len(good), -1),
                **{name: np.array([r[i] for _, r in good], np.int64)
                   for i, name in enumerate(("pdc", "tdc", "tac", "pac0", "pac1"), start=1)},
                "pac_values": np.concatenate([np.asarray(r[6], np.int64) for _, r in good] or
                                             [np.zeros(0, np.int64)]),
            }
    return ref


def assert_same_recording(rec: Recording, other: Recording) -> None:
    assert rec.counts == other.counts and sorted(rec.sensors) == sorted(other.sensors)
    for sid, stream in rec.sensors.items():
        for name in ("t_ns", "electrodes", "pdc", "tdc", "tac", "pac0", "pac1", "pac_values"):
            np.testing.assert_array_equal(getattr(stream, name), getattr(other.sensors[sid], name))
    assert (rec.wrench is None) == (other.wrench is None)
    if rec.wrench is not None and other.wrench is not None:
        np.testing.assert_array_equal(rec.wrench.force_n, other.wrench.force_n)


def assert_equals_reference(rec: Recording, ref: Reference) -> None:
    assert ref.readable and not ref.topic_lost and not ref.error_expected and not ref.silent_loss
    assert (rec.counts.read, rec.counts.skipped_total) == (ref.read, ref.refused)
    assert {sid: sum(r.values()) for sid, r in rec.counts.left_out.items()} == \
        {sid: n for sid, n in ref.left_out.items() if n}
    assert sorted(rec.sensors) == sorted(ref.streams)
    for sid, stream in rec.sensors.items():
        for name, values in ref.streams[sid].items():
            np.testing.assert_array_equal(getattr(stream, name).astype(np.int64), values, err_msg=name)
    if ref.wrench is not None:
        assert rec.wrench is not None
        np.testing.assert_array_equal(rec.wrench.t_ns, ref.wrench["t_ns"])
        np.testing.assert_array_equal(rec.wrench.force_n, ref.wrench["force"])


# ---------------------------------------------------------------------------- running a case


def _note(what: str) -> None:
    """How a case ended, for ``--hypothesis-show-statistics`` (they must not all be errors)."""
    if currently_in_test_context():
        event(what)


def _digest(path: Path) -> str:
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def _on_alarm(signum: int, frame: FrameType | None) -> None:
    raise TimeoutError(f"a damaged recording took more than {HANG_S} s: a hang")


@contextlib.contextmanager
def _hang_guard() -> Iterator[None]:
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    signal.alarm(HANG_S)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def run(args: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with _hang_guard(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, out.getvalue(), err.getvalue()


def damaged_copy(base: Path, root: Path, *, kind: str, at: float, length: int, mask: int) -> Path:
    """A copy of ``base`` (a file, or a bag folder's storage file) with ``length`` bytes at
    fraction ``at`` xor-ed with ``mask`` (``flip``), or cut there (``cut``)."""
    work = Path(tempfile.mkdtemp(dir=root))
    path = work / base.name
    if base.is_dir():
        shutil.copytree(base, path)
        target = next(p for p in path.iterdir() if p.suffix in (".db3", ".mcap"))
    else:
        shutil.copy(base, path)
        target = path
    data = bytearray(target.read_bytes())
    pos = min(int(at * len(data)), len(data) - 1)
    if kind == "cut":
        data = data[:pos]
    else:
        for i in range(pos, min(pos + length, len(data))):
            data[i] ^= mask
    target.write_bytes(bytes(data))
    return path


def check_case(path: Path, command: str, original: Path) -> None:
    """The guarantees of one damaged copy of ``original`` through ``command`` (export or
    inspect)."""
    before = _digest(path)
    out_file = path.parent / "out.csv"
    args = ["export", str(path), "-o", str(out_file)] if command == "export" else \
        ["inspect", str(path), "--json"]
    code, out, err = run(args)
    assert "Traceback" not in err, err
    assert _digest(path) == before, "the input was modified"
    lines = [line for line in err.splitlines() if line.strip()]
    ref = rosbags_reference(path)
    _note(f"exit {code}, rosbags {'reads' if ref.readable else 'refuses'} the container")
    if code != 0:
        assert code in (1, 2), err
        assert lines and lines[-1].startswith("error: ") and "\n" not in lines[-1]
        assert sum(line.startswith("error: ") for line in lines) == 1, err
        assert not out_file.exists() and out == ""
        if code == 1:
            assert str(path) in lines[-1], f"the error does not name the file: {lines[-1]}"
        if "the recording cannot be read (" in lines[-1]:
            _note("an error no check foresaw (the reader's safety net)")
        return
    rec = read_recording([path])
    _note("something lost" if rec.counts.lost else "nothing lost")
    if ref.silent_loss or (not ref.readable and path.suffix != ".bag"):
        # rosbags gives no reference (it loses messages, or trips over a part of an mcap or
        # sqlite3 file the indexes make redundant): the tool's values must be the undamaged ones
        _note("rosbags loses messages or fails, the tool reads the indexes")
        assert_same_recording(rec, read_recording([original]))
    else:
        assert_equals_reference(rec, ref)  # a bag rosbags refuses must be refused as well
    assert rec.counts.line() in lines
    lost = [line for line in lines if line.startswith("warning: ") and
            ("cannot be deserialized" in line or "samples have" in line)]
    assert bool(lost) == rec.counts.lost and all(str(path) in line for line in lost)
    if command == "export":
        assert out_file.read_text().count("\n") == 1 + sum(len(s) for s in rec.sensors.values())
    else:
        assert json.loads(out)["messages"] == rec.counts.as_dict()


# ---------------------------------------------------------------------------- the properties

DAMAGE = st.fixed_dictionaries({
    "name": st.sampled_from(["plain.bag", "lz4.bag", "hand.bag", "all.mcap", "hand.mcap", "sqlite3"]),
    "kind": st.sampled_from(["flip", "flip", "flip", "cut"]),
    "at": st.floats(0.0, 1.0, allow_nan=False),
    "length": st.integers(1, 64),
    "mask": st.integers(1, 255),
    "command": st.sampled_from(["export", "inspect"]),
})


@settings(max_examples=120, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=DAMAGE)
def test_damaged_recordings_give_rosbags_values_or_one_line(
        case: dict[str, Any], recordings: dict[str, Path], tmp_path: Path) -> None:
    path = damaged_copy(recordings[case["name"]], tmp_path, kind=case["kind"], at=case["at"],
                        length=case["length"], mask=case["mask"])
    check_case(path, case["command"], recordings[case["name"]])


def test_64_bytes_flipped_in_the_middle_of_a_plain_bag(tmp_path: Path) -> None:
    """The issue's case: a plain ROS1 BioTacHand bag (uint16 counts), 64 bytes flipped in the
    middle. It used to export with exit 0 and values other than rosbags' (uint16 read as int16,
    strings unchecked); now every value is rosbags', and what is lost is counted."""
    write_biotac_hand(tmp_path / "hand.bag", n=200, seed=2)
    data = bytearray((tmp_path / "hand.bag").read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = bytes(b ^ 0xFF for b in data[mid : mid + 64])
    path = tmp_path / "flipped.bag"
    path.write_bytes(bytes(data))
    rec = read_recording([path])
    ref = rosbags_reference(path)
    assert ref.readable and sum(ref.left_out.values()) + ref.refused > 0  # the flip shows
    assert_equals_reference(rec, ref)
    assert rec.counts.lost and any(str(path) in w for w in rec.warnings)
    check_case(path, "export", tmp_path / "hand.bag")


@pytest.mark.parametrize("name", ["plain.bag", "all.mcap", "sqlite3"])
def test_zero_length_and_junk_files(name: str, recordings: dict[str, Path], tmp_path: Path) -> None:
    """Empty and junk storage files: one line naming the file, exit 1."""
    for content in (b"", bytes(range(256)) * 8):
        path = damaged_copy(recordings[name], tmp_path, kind="flip", at=0.0, length=1, mask=1)
        target = path if path.is_file() else next(p for p in path.iterdir() if p.suffix == ".db3")
        target.write_bytes(content)
        code, _, err = run(["inspect", str(path)])
        assert code == 1 and "Traceback" not in err, err
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: ") and str(path) in lines[0], err


def test_strict_turns_every_loss_into_one_line(recordings: dict[str, Path], tmp_path: Path) -> None:
    """Over damaged copies of one bag: exit 0 under --strict exactly when nothing was lost."""
    seen = set()
    for k in range(12):
        path = damaged_copy(recordings["hand.bag"], tmp_path, kind="flip", at=0.3 + 0.03 * k,
                            length=16, mask=0x5A)
        try:
            lost = read_recording([path]).counts.lost
        except BiotacCalibError:
            continue
        code, _, err = run(["--strict", "export", str(path), "-o", str(path.parent / "s.csv")])
        assert code == (1 if lost else 0), err
        if lost:
            assert err.splitlines()[-1].startswith(f"error: {path}: read ") and "--strict" in err
            assert not (path.parent / "s.csv").exists()
        seen.add(lost)
    assert seen == {True, False}  # both kinds of case were met


STEPS = st.lists(st.sampled_from([10_000_000, 10_000_000, 10_000_000, 0, -5_000_000, 3_000_000_000]),
                 min_size=5, max_size=30)
"""Steps between header stamps: 100 Hz, a duplicate (0), a step back, a clock jump (3 s)."""


@settings(max_examples=15, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(steps=STEPS)
def test_duplicated_reversed_and_jumping_stamps(steps: list[int], tmp_path: Path) -> None:
    """Stamps going backwards: one line naming the file and the other time source, exit 1;
    otherwise exit 0, duplicates counted in a warning, a jump reported as a gap."""
    stamps = T0 + np.concatenate([[0], np.cumsum(steps)]).astype(np.int64)
    work = Path(tempfile.mkdtemp(dir=tmp_path))
    path = work / "s.bag"
    write_biotac_all(path, n=stamps.size, stamps_ns=stamps,
                     log_ns=T0 + np.arange(stamps.size, dtype=np.int64) * 10_000_000)
    code, out, err = run(["inspect", str(path), "--json"])
    assert "Traceback" not in err
    back = int(np.count_nonzero(np.diff(stamps) < 0))
    if back:
        assert code == 1 and err.splitlines() == [err.splitlines()[-1]]
        assert err.startswith(f"error: {path}: /rh/tactile: header timestamps go backwards at message ")
        assert f"{back} times); try --time-source log" in err
        return
    assert code == 0
    data = json.loads(out)
    same = int(np.count_nonzero(np.diff(stamps) == 0))
    duplicates = [w for w in data["warnings"] if "duplicate stamps" in w]
    assert duplicates == ([f"/rh/tactile: {same} of {stamps.size} messages have the same header stamp "
                           "as the message before (duplicate stamps); kept in recording order"]
                          if same else [])
    jumps = int(np.count_nonzero(np.diff(stamps) == 3_000_000_000))
    dt = np.diff(stamps)
    if jumps and stamps.size >= 3 and np.median(dt) > 0:
        assert len(data["gaps"]) == int(np.count_nonzero(dt > 3 * np.median(dt)))
