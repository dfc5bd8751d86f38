"""Batch runs: a folder (or ``--each``) of recordings through inspect, export and replay, the
same outputs serially and with ``--jobs 2`` as one by one, one damaged recording among good
ones reported by name while the others complete."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from builders import run_cli


@pytest.fixture(scope="module")
def archive(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from biotac_calib.sim import scenarios

    root = tmp_path_factory.mktemp("archive")
    scenarios.coldstart(root / "a.bag", seed=1, minutes=0.5)
    scenarios.coldstart(root / "b.mcap", fmt="mcap", seed=2, minutes=0.5)
    (root / "c.bag").write_bytes(b"#ROSBAG V2.0\n" + b"\0" * 64)  # damaged: a header and zeros
    (root / "notes.txt").write_text("not a recording\n")
    return root


def _bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_export_of_a_folder_equals_the_recordings_one_by_one(
        archive: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    outs = {}
    for jobs in ("1", "2"):
        out = tmp_path / f"j{jobs}"
        code, _, err = run_cli(["export", str(archive), "-o", str(out), "--jobs", jobs], capsys)
        assert code == 1  # c.bag is damaged: exit 1 at the end, the others written
        assert "2 of 3 recordings done; failed:" in err and "c.bag" in err
        outs[jobs] = _bytes(out)
    assert sorted(outs["1"]) == ["a.parquet", "b.parquet"]
    assert outs["1"] == outs["2"]
    for name in ("a.bag", "b.mcap"):
        single = tmp_path / f"{name}.parquet"
        assert run_cli(["export", str(archive / name), "-o", str(single)], capsys)[0] == 0
        assert single.read_bytes() == outs["2"][name.split(".")[0] + ".parquet"]


def test_replay_each_with_a_template_and_json(archive: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    recs = [str(archive / "a.bag"), str(archive / "b.mcap")]
    code, out, _ = run_cli(["replay", "--each", *recs, "-o", str(tmp_path / "{stem}.csv"),
                            "--jobs", "2", "--json"], capsys)
    assert code == 0
    doc = json.loads(out)
    assert [r["recording"] for r in doc["recordings"]] == recs and doc["failed"] == []
    for rec, entry in zip(recs, doc["recordings"], strict=True):
        stem = Path(rec).stem
        code, single, _ = run_cli(["replay", rec, "-o", str(tmp_path / f"one_{stem}.csv"),
                                   "--json"], capsys)
        assert code == 0 and entry["result"] == json.loads(single)
        assert entry["result"]["messages"]["read"] > 0
        assert (tmp_path / f"{stem}.csv").read_bytes() == (
            tmp_path / f"one_{stem}.csv").read_bytes()


def test_inspect_a_folder_names_the_damaged_recording(archive: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(["inspect", str(archive), "--json"], capsys)
    assert code == 1 and "failed: " in err
    doc = json.loads(out)
    by = {Path(r["recording"]).name: r for r in doc["recordings"]}
    assert sorted(by) == ["a.bag", "b.mcap", "c.bag"]  # notes.txt is no recording
    assert by["c.bag"]["exit_code"] == 1 and "c.bag" in by["c.bag"]["error"]
    assert by["a.bag"]["result"]["messages"]["read"] == by["a.bag"]["result"]["messages"]["used"]
    assert doc["failed"] == [str(archive / "c.bag")]


def test_a_batch_needs_an_output_folder(archive: Path, capsys: pytest.CaptureFixture[str]
                                        ) -> None:
    code, _, err = run_cli(["replay", "--each", str(archive / "a.bag")], capsys)
    assert code == 2 and "a batch needs -o DIR" in err
