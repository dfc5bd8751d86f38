"""Every command that reads a recording says in its ``--json`` how many messages it read, used
and skipped (``messages``), and the counts are the recording's own."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from builders import run_cli

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    from biotac_calib.sim import scenarios

    root = tmp_path_factory.mktemp("json_messages")
    return {"cold": scenarios.coldstart(root / "cold.bag", seed=4, minutes=2.0).recording,
            "probe": scenarios.probe(root / "probe.bag", seed=4, presses=40).recording,
            "grasp": scenarios.grasp(root / "grasp.bag", seed=4, grasps=2).recording,
            "root": root}


def _counts(path: Path) -> dict[str, int]:
    from biotac_calib.ingest.reader import read_recording

    c = read_recording([path], require_tactile=False).counts
    return {"read": c.read, "used": c.used, "skipped": c.skipped_total}


def _commands(r: dict[str, Path], out: Path) -> list[tuple[str, list[str]]]:
    cold, probe, grasp = str(r["cold"]), str(r["probe"]), str(r["grasp"])
    return [
        ("cold", ["inspect", cold]),
        ("cold", ["export", cold, "-o", str(out / "e.parquet")]),
        ("cold", ["replay", cold, "-o", str(out / "r.parquet")]),
        ("cold", ["fit-temperature", cold, "-o", str(out / "t.yaml")]),
        ("probe", ["sweep-exponent", probe, "--no-plots", "-o", str(out / "sw")]),
        ("probe", ["fit-electrodes", probe, "--method", "minimum", "-o", str(out / "el.yaml")]),
        ("probe", ["fit-pdc", probe, "-o", str(out / "pdc.yaml")]),
        ("probe", ["fit-sensor-model", probe, "-o", str(out / "sm.yaml")]),
        ("probe", ["evaluate", probe, "-o", str(out / "ev")]),
        ("grasp", ["replay-grasp", grasp, "--calibration", str(out / "pdc.yaml"), "-o",
                   str(out / "rg")]),
    ]


def test_every_reading_command_counts_its_messages(recordings: dict[str, Path], tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    want = {k: _counts(recordings[k]) for k in ("cold", "probe", "grasp")}
    for role, argv in _commands(recordings, tmp_path):
        code, out, err = run_cli([*argv, "--json"], capsys)
        assert code == 0, (argv, err)
        got = json.loads(out)["messages"]
        assert {k: got[k] for k in ("read", "used", "skipped")} == want[role], argv[0]


def test_the_report_counts_each_input(recordings: dict[str, Path], tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    import biotac_calib.report.figures as figures

    mp = pytest.MonkeyPatch()
    every = figures.figure_specs()
    mp.setattr(figures, "figure_specs", lambda: [s for s in every if s.key == "alpha_layout"])
    try:
        code, out, err = run_cli(["report", "--coldstart", str(recordings["cold"]), "--grasp",
                                  str(recordings["grasp"]), "-o", str(tmp_path / "rep"),
                                  "--grasp-seeds", "1", "--json"], capsys)
    finally:
        mp.undo()
    assert code == 0, err
    got = json.loads(out)["messages"]
    assert set(got) == {"coldstart", "grasp"}
    for role, key in (("coldstart", "cold"), ("grasp", "grasp")):
        assert {k: got[role][k] for k in ("read", "used", "skipped")} == _counts(
            recordings[key])
