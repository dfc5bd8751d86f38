"""``biotac-calib synth``: three files written; bad arguments exit 2 and leave nothing."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from biotac_calib.ingest import read_recording


def test_cli_synth_writes_three_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from biotac_calib_cli.app import main

    out = tmp_path / "sub" / "cs.mcap"
    assert main(["synth", "coldstart", "-o", str(out), "--minutes", "0.1", "--seed", "2"]) == 0
    files = sorted(p.name for p in out.parent.iterdir())
    assert files == ["cs.mcap", "cs.rig.yaml", "cs.truth.yaml"]
    assert f"recording: {out}" in capsys.readouterr().out
    rec = read_recording([out])
    assert len(rec.sensors["ff"]) == 600
    truth = yaml.safe_load((tmp_path / "sub" / "cs.truth.yaml").read_text())
    assert truth["seed"] == 2
    assert main(["synth", "probe", "-o", str(tmp_path / "p.bag"), "--presses", "2", "--json"]) == 0
    assert '"/wireless_ft/wrench_3"' in capsys.readouterr().out


@pytest.mark.parametrize("args", [
    ["synth", "bogus", "-o", "{d}/x.bag"],
    ["synth", "coldstart", "-o", "{d}/x.bag", "--format", "zip"],
    ["synth", "coldstart", "-o", "{d}/x.bag", "--format", "mcap"],
    ["synth", "coldstart", "-o", "{d}/x.bag", "--presses", "4"],
    ["synth", "probe", "-o", "{d}/x.bag", "--minutes", "1"],
    ["synth", "probe", "-o", "{d}/x.bag", "--presses", "-3"],
    ["synth", "coldstart", "-o", "{d}/x.bag", "--unplugged", "toe"],
    ["synth", "coldstart"],
    ["synth", "probe", "-o", "{d}/x.txt"],
])
def test_cli_synth_bad_arguments_exit_2_and_leave_nothing(tmp_path: Path, args: list[str]) -> None:
    from biotac_calib_cli.app import main

    assert main([a.replace("{d}", str(tmp_path)) for a in args]) == 2
    assert list(tmp_path.iterdir()) == []
