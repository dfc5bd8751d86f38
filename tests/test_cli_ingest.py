"""The command line of ingest: inspect, export, and how bad input is reported."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from builders import write_biotac_all
from clitools import assert_one_line_error, run_cli
from conftest import PENN, PENN_FILES, needs_penn

from biotac_calib_cli.app import main


def test_help_and_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(["--version"], capsys)
    assert code == 0 and out.startswith("biotac-calib ")
    code, out, _ = run_cli(["--help"], capsys)
    assert code == 0 and "inspect" in out and "export" in out


def test_help_does_not_import_heavy_modules() -> None:
    probe = (
        "import sys\n"
        "from biotac_calib_cli import app\n"
        "heavy = [m for m in ('numpy', 'rosbags', 'matplotlib', 'pandas', 'scipy') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


@needs_penn
@pytest.mark.parametrize("name", sorted(PENN_FILES))
def test_inspect_json_on_real_recordings(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(["inspect", str(PENN / name), "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert [s["id"] for s in data["sensors"]] == ["bt1", "bt2"]
    assert all(s["count"] == PENN_FILES[name] and s["electrodes"] == 19 for s in data["sensors"])
    assert data["topics"] == [{"name": "/biotac_pub", "type": "biotac_sensors/msg/BioTacHand",
                               "count": PENN_FILES[name], "rate_hz": data["topics"][0]["rate_hz"]}]
    assert 90 < data["sensors"][0]["rate_hz"] < 110


@needs_penn
@pytest.mark.parametrize("name", sorted(PENN_FILES))
def test_export_real_recordings(name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "t.csv"
    code, _, _ = run_cli(["export", str(PENN / name), "-o", str(out), "--units"], capsys)
    assert code == 0
    table = pd.read_csv(out)
    assert len(table) == 2 * PENN_FILES[name]
    assert sorted(table["sensor"].unique()) == ["bt1", "bt2"]
    assert {"e1", "e19", "pdc", "tdc", "tac", "pdc_kpa", "tdc_c", "e1_kohm"} <= set(table.columns)
    assert table["t_ns"].is_monotonic_increasing


def test_export_values_and_parquet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    exp = write_biotac_all(tmp_path / "r.bag", n=12)
    code, _, _ = run_cli(["export", str(tmp_path / "r.bag"), "-o", str(tmp_path / "t.parquet"), "--units"],
                     capsys)
    assert code == 0
    table = pd.read_parquet(tmp_path / "t.parquet")
    ff = table[table["sensor"] == "ff"]
    np.testing.assert_array_equal(ff[[f"e{i}" for i in range(1, 20)]].to_numpy(), exp.electrodes["ff"])
    np.testing.assert_array_equal(ff["t_ns"].to_numpy(), exp.t_ns)
    # eq. 3.2 tared on the first sample; eq. 3.4 by hand for one value
    np.testing.assert_allclose(ff["pdc_kpa"], (exp.pdc["ff"] - exp.pdc["ff"][0]) * 0.0365)
    x = exp.tdc["ff"][0] / 4095
    assert ff["tdc_c"].iloc[0] == pytest.approx(4025 / np.log((155183 - 46555 * x) / x) - 273.15)
    assert list(table["sensor"][:5]) == ["ff", "mf", "rf", "lf", "th"]  # time, then finger order


def test_same_input_same_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_biotac_all(tmp_path / "r.bag", n=12)
    for name in ("a.csv", "b.csv"):
        args = ["export", str(tmp_path / "r.bag"), "-o", str(tmp_path / name), "--units"]
        assert run_cli(args, capsys)[0] == 0
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def _bad_inputs(tmp_path: Path) -> dict[str, tuple[list[str], int, str]]:
    write_biotac_all(tmp_path / "ok.bag", n=20)
    data = (tmp_path / "ok.bag").read_bytes()
    (tmp_path / "cut.bag").write_bytes(data[: len(data) // 3])
    (tmp_path / "folder").mkdir()
    stamps = np.arange(20, dtype=np.int64) * 10_000_000 + 10**18
    stamps[7] = stamps[2]
    write_biotac_all(tmp_path / "back.bag", n=20, stamps_ns=stamps, log_ns=np.arange(20) * 10**7 + 10**18)
    write_biotac_all(tmp_path / "mix.bag", n=10, electrode_counts=np.array([19] * 5 + [24] * 5))
    from biotac_calib.ingest.writers import RecordingWriter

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


def test_failed_export_leaves_no_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_biotac_all(tmp_path / "mix.bag", n=10, electrode_counts=np.array([19] * 5 + [24] * 5))
    before = set(tmp_path.iterdir())
    code, _, err = run_cli(["export", str(tmp_path / "mix.bag"), "-o", str(tmp_path / "t.csv")], capsys)
    assert "mixed electrode counts" in err
    assert code == 1
    assert set(tmp_path.iterdir()) == before


def test_debug_shows_traceback(tmp_path: Path) -> None:
    with pytest.raises(Exception, match="no such file"):
        main(["--debug", "inspect", str(tmp_path / "none.bag")])




def test_export_split_bags_and_mixed_electrode_counts(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    t = np.arange(20, dtype=np.int64) * 10_000_000 + 10**18
    write_biotac_all(tmp_path / "s_0.bag", n=10, stamps_ns=t[:10])
    write_biotac_all(tmp_path / "s_1.bag", n=10, stamps_ns=t[10:], seed=4)
    code, _, _ = run_cli(["export", str(tmp_path / "s_1.bag"), str(tmp_path / "s_0.bag"), "-o",
                          str(tmp_path / "t.csv")], capsys)
    assert code == 0
    table = pd.read_csv(tmp_path / "t.csv")
    np.testing.assert_array_equal(table[table["sensor"] == "ff"]["t_ns"], t)
    write_biotac_all(tmp_path / "rh.bag", n=5, topic="/rh/tactile")
    write_biotac_all(tmp_path / "sp.bag", n=5, topic="/lh/tactile", n_electrodes=24)
    from biotac_calib.ingest import read_recording
    from biotac_calib.ingest.export import recording_table

    rh = recording_table(read_recording([tmp_path / "rh.bag"]))
    assert "e20" not in rh.columns
    both = recording_table(read_recording([tmp_path / "rh.bag", tmp_path / "sp.bag"]))
    assert both[both["sensor"] == "ff"]["e24"].isna().all()
    assert both[both["sensor"] == "lh_ff"]["e24"].notna().all()


def test_write_failure_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                   monkeypatch: pytest.MonkeyPatch) -> None:
    write_biotac_all(tmp_path / "r.bag", n=5)
    (tmp_path / "afile").write_text("")
    args = ["export", str(tmp_path / "r.bag"), "-o", str(tmp_path / "afile" / "t.csv")]
    code, _, err = run_cli(args, capsys)
    assert code == 2  # a file in the way is caught before any work
    assert_one_line_error(err)
    assert "afile" in err

    def disk_full(*_: object, **__: object) -> int:
        raise OSError(28, "No space left on device", str(tmp_path / "t.csv"))

    import biotac_calib.ingest.export as export

    monkeypatch.setattr(export, "export_table", disk_full)
    code, _, err = run_cli(["export", str(tmp_path / "r.bag"), "-o", str(tmp_path / "t.csv")], capsys)
    assert code == 1
    assert_one_line_error(err)
    assert "No space left on device" in err


@pytest.mark.parametrize("args", [["inspect", "--no-such-flag"], ["export"], ["no-such-command"],
                                  ["inspect", "x.bag", "--time-source"]])
def test_usage_errors_are_one_line(args: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(args, capsys)
    assert code == 2
    assert_one_line_error(err)
    assert "--help" in err
