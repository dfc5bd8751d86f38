"""``biotac-calib inspect``: text and ``--json`` on synthetic and real recordings, and how bad input
is reported (one line, exit code)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from builders import T0, assert_one_line_error, run_cli, write_biotac_all
from conftest import PENN, PENN_FILES, needs_penn

from biotac_calib.core.errors import RecordingError
from biotac_calib_cli.app import main

TAGS = "apriltags_ros/msg/AprilTagDetectionArray"


def _rich_recording(path: Path) -> None:
    """30 messages at 100 Hz with a 0.5 s gap after the 20th, lf unplugged, wrench and tags."""
    stamps = T0 + np.arange(30, dtype=np.int64) * 10_000_000
    stamps[20:] += 500_000_000
    write_biotac_all(path, n=30, stamps_ns=stamps, unplugged=(3,), wrench=True, tags=TAGS)


def test_inspect_json_on_a_synthetic_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "rich.bag"
    _rich_recording(path)
    code, out, err = run_cli(["inspect", str(path), "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    # by hand: 30 samples over 29 x 10 ms + 0.5 s; tags on every third message (10 over 0.77 s);
    # log times are the stamps + 500 ns (tactile), + 3 ms + 100 ns (wrench), + 700 ns (tags)
    rate, tag_rate = round(29 / 0.79, 3), round(9 / 0.77, 3)
    assert data["sources"] == [{"path": str(path), "container": "ros1", "size_bytes": path.stat().st_size}]
    assert data["duration_s"] == 0.793  # first stamp to the last wrench receive time, rounded
    assert data["time_source"] == "header"
    assert data["topics"] == [
        {"name": "/rh/tactile", "type": "sr_robot_msgs/msg/BiotacAll", "count": 30, "rate_hz": rate},
        {"name": "/tag_detections", "type": TAGS, "count": 10, "rate_hz": tag_rate},
        {"name": "/wireless_ft/wrench_3", "type": "geometry_msgs/msg/WrenchStamped", "count": 30,
         "rate_hz": rate},
    ]
    assert data["sensors"] == [
        {"id": sid, "topic": "/rh/tactile", "count": 30, "rate_hz": rate, "electrodes": 19, "serial": None}
        for sid in ("ff", "mf", "rf", "th")
    ]
    assert data["unplugged"] == ["lf"]
    assert data["wrench"] == {"topic": "/wireless_ft/wrench_3", "frame_id": "ft_sensor", "count": 30,
                              "rate_hz": rate}
    assert data["tags"] == {k: {"count": 10, "rate_hz": tag_rate, "frame_id": "camera"} for k in ("1", "9")}
    assert data["gaps"] == [{"topic": "/rh/tactile", "at_s": 0.19, "duration_s": 0.51}]
    assert data["warnings"] == ["unplugged sensor(s) left out: lf"]
    assert data["decoded"] == {"bulk": 30, "generic": 0}
    assert "warning: unplugged sensor(s) left out: lf" in err


def test_inspect_text_on_a_synthetic_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "rich.bag"
    _rich_recording(path)
    code, out, _ = run_cli(["inspect", str(path)], capsys)
    assert code == 0
    lines = out.splitlines()
    assert lines[0] == f"recording: {path} (ros1, {path.stat().st_size / 1e6:.1f} MB)"
    assert lines[1] == "duration: 0.79 s   time source: header"
    assert lines[2] == "topics:"
    assert lines[3].split() == ["/rh/tactile", "sr_robot_msgs/msg/BiotacAll", "30", "msgs", "36.7", "Hz"]
    assert lines[4].split() == ["/tag_detections", TAGS, "10", "msgs", "11.7", "Hz"]
    assert lines[6] == "sensors:"
    assert [line.split() for line in lines[7:11]] == [
        [sid, "/rh/tactile", "30", "samples", "36.7", "Hz", "19", "electrodes"]
        for sid in ("ff", "mf", "rf", "th")
    ]
    assert lines[11:15] == [
        "unplugged: lf",
        "wrench: /wireless_ft/wrench_3 (30 samples, 36.7 Hz, frame 'ft_sensor')",
        "tags: id 1 (10 poses, 11.7 Hz), id 9 (10 poses, 11.7 Hz)",
        "gap: /rh/tactile 0.510 s at 0.190 s",
    ]
    # the builder's random counts touch a rail three times: each listed with its one sample
    assert lines[15] == "saturated:"
    assert [line.split()[:4] for line in lines[16:]] == [["mf", "e1", "at", "0"],
                                                         ["mf", "e19", "at", "0"],
                                                         ["th", "e2", "at", "4095"]]
    assert lines[16].endswith("1 of 30 samples in 1 span: 0.190..0.190 s")


def test_inspect_text_without_extras(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_biotac_all(tmp_path / "plain.mcap", fmt="mcap", n=10)
    code, out, _ = run_cli(["inspect", str(tmp_path / "plain.mcap")], capsys)
    assert code == 0
    lines = out.splitlines()
    at = lines.index("saturated:")
    assert lines[at - 4:at] == ["unplugged: none", "wrench: none", "tags: none", "gaps: none"]
    assert [line.split()[:2] for line in lines[at + 1:]] == [["th", "e17"]]
    assert "(mcap, " in out.splitlines()[0]


def test_inspect_time_source_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stamps = T0 + np.arange(11, dtype=np.int64) * 10_000_000  # 100 Hz stamps
    log_ns = T0 + 7 + np.arange(11, dtype=np.int64) * 20_000_000  # received at 50 Hz
    write_biotac_all(tmp_path / "r.bag", n=11, stamps_ns=stamps, log_ns=log_ns)
    for args, rate in (([], 100.0), (["--time-source", "log"], 50.0)):
        code, out, _ = run_cli(["inspect", str(tmp_path / "r.bag"), "--json", *args], capsys)
        assert code == 0
        data = json.loads(out)
        assert data["time_source"] == ("log" if args else "header")
        assert {s["rate_hz"] for s in data["sensors"]} == {rate}


def _log_rate(path: Path) -> float:
    """The topic's rate by hand: (count - 1) over its first-to-last receive time, from rosbags."""
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        t = np.array([t for _, t, _ in reader.messages()], np.int64)
    return round((t.size - 1) / ((t.max() - t.min()) / 1e9), 3)


@needs_penn
@pytest.mark.parametrize("name", sorted(PENN_FILES))
def test_inspect_json_on_real_recordings(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(["inspect", str(PENN / name), "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert [s["id"] for s in data["sensors"]] == ["bt1", "bt2"]
    assert all(s["count"] == PENN_FILES[name] and s["electrodes"] == 19 for s in data["sensors"])
    assert data["topics"] == [{"name": "/biotac_pub", "type": "biotac_sensors/msg/BioTacHand",
                               "count": PENN_FILES[name], "rate_hz": _log_rate(PENN / name)}]
    assert 90 < data["sensors"][0]["rate_hz"] < 110


def _bad_inputs(tmp_path: Path) -> dict[str, tuple[list[str], int, str]]:
    from biotac_calib.ingest.recording_writer import RecordingWriter

    write_biotac_all(tmp_path / "ok.bag", n=20)
    data = (tmp_path / "ok.bag").read_bytes()
    (tmp_path / "cut.bag").write_bytes(data[: len(data) // 3])
    (tmp_path / "folder").mkdir()
    stamps = np.arange(20, dtype=np.int64) * 10_000_000 + 10**18
    stamps[7] = stamps[2]
    write_biotac_all(tmp_path / "back.bag", n=20, stamps_ns=stamps, log_ns=np.arange(20) * 10**7 + 10**18)
    write_biotac_all(tmp_path / "mix.bag", n=10, electrode_counts=np.array([19] * 5 + [24] * 5))
    with RecordingWriter(tmp_path / "empty.bag", fmt="bag") as w:
        w.add_topic("/rh/tactile", "sr_robot_msgs/msg/BiotacAll")
    return {
        "missing": (["inspect", str(tmp_path / "none.bag")], 1, "no such file"),
        "folder": (["inspect", str(tmp_path / "folder")], 1, "not a ROS2 bag"),
        "truncated": (["inspect", str(tmp_path / "cut.bag")], 1, "reindex"),
        "wrong topic": (["inspect", str(tmp_path / "ok.bag"), "--tactile-topic", "/x"], 1, "/rh/tactile"),
        "backwards": (["inspect", str(tmp_path / "back.bag")], 1, "backwards"),
        "mixed": (["inspect", str(tmp_path / "mix.bag")], 1, "mixed electrode counts"),
        "empty": (["inspect", str(tmp_path / "empty.bag")], 1, "no messages"),
        "bad suffix": (["export", str(tmp_path / "ok.bag"), "-o", str(tmp_path / "t.xlsx")], 2, ".csv"),
        "bad time source": (["inspect", str(tmp_path / "ok.bag"), "--time-source", "gps"], 2,
                            "header or log"),
    }


@pytest.mark.parametrize("case", ["missing", "folder", "truncated", "wrong topic", "backwards", "mixed",
                                  "empty", "bad suffix", "bad time source"])
def test_bad_input_one_line_error(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args, code, text = _bad_inputs(tmp_path)[case]
    got, _, err = run_cli(args, capsys)
    assert got == code
    assert_one_line_error(err)
    assert text in err


def test_debug_shows_traceback(tmp_path: Path) -> None:
    missing = tmp_path / "none.bag"
    with pytest.raises(RecordingError, match=f"^{re.escape(str(missing))}: no such file or folder$"):
        main(["--debug", "inspect", str(missing)])


@pytest.mark.parametrize("args", [["inspect", "--no-such-flag"], ["export"], ["no-such-command"],
                                  ["inspect", "x.bag", "--time-source"]])
def test_usage_errors_are_one_line(args: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(args, capsys)
    assert code == 2
    assert_one_line_error(err)
    assert "--help" in err


def test_gaps_are_reported(tmp_path: Path) -> None:
    from biotac_calib.ingest import read_recording
    from biotac_calib.ingest.summary import summarize

    stamps = T0 + np.arange(30, dtype=np.int64) * 10_000_000
    stamps[20:] += 500_000_000  # half a second without data
    write_biotac_all(tmp_path / "g.bag", n=30, stamps_ns=stamps)
    summary = summarize(read_recording([tmp_path / "g.bag"]))
    assert len(summary["gaps"]) == 1
    assert summary["gaps"][0]["duration_s"] == pytest.approx(0.51, abs=1e-3)
    assert summary["gaps"][0]["at_s"] == pytest.approx(0.19, abs=1e-3)
