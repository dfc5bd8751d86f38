"""``--wrench-topic`` and ``--tag-topic`` through the command line (README, Options)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from builders import assert_one_line_error, run_cli, write_biotac_all


@pytest.fixture()
def recording(tmp_path: Path) -> Path:
    path = tmp_path / "w.bag"
    write_biotac_all(path, n=30, wrench=True, tags="apriltags_ros/msg/AprilTagDetectionArray")
    return path


def test_named_wrench_and_tag_topics_are_read(recording: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(["inspect", str(recording), "--json", "--wrench-topic",
                              "/wireless_ft/wrench_3", "--tag-topic", "/tag_detections"], capsys)
    assert code == 0, err
    summary = json.loads(out)
    assert summary["wrench"]["topic"] == "/wireless_ft/wrench_3"
    assert summary["wrench"]["count"] == 30
    assert sorted(summary["tags"]) == ["1", "9"]


@pytest.mark.parametrize(("flag", "topic"), [("--wrench-topic", "/ft/none"),
                                             ("--tag-topic", "/tags/none")])
def test_a_missing_named_topic_is_one_line_naming_it(recording: Path, flag: str, topic: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(["inspect", str(recording), flag, topic], capsys)
    assert code == 1
    assert_one_line_error(err)
    assert topic in err and "`" not in err
