"""``biotac-calib fit-electrodes``: writes the electrodes section (merged into the calibration
file), its figures and run files; the minimum method runs without a rig; a failure leaves
nothing behind and prints one line naming the flag."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from builders import assert_one_line_error, electrodes_probe, run_cli, snapshot

import biotac_calib_cli.cmd_fit_electrodes  # noqa: F401  (registers the command)
from biotac_calib.calibration import Calibration, load_calibration, save_calibration


@pytest.fixture(scope="module")
def probe_paths(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    path, rig, _ = electrodes_probe(tmp_path_factory.getbasetemp())
    return path, rig


def test_writes_the_section_figures_and_run(probe_paths: tuple[Path, Path], tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    rec, rig = probe_paths
    cal = tmp_path / "calibration.yaml"
    save_calibration(Calibration().with_section("ff", "temperature", {"alpha": [0.0] * 19}),
                     cal, provenance={"command_line": ["earlier"]})
    code, out, err = run_cli(["fit-electrodes", str(rec), "--rig", str(rig), "--method",
                              "absolute", "--calibration", str(cal), "-o", str(cal), "--plot",
                              str(tmp_path / "plots"), "--json"], capsys)
    assert code == 0, err
    summary = json.loads(out)
    assert summary["method"] == "absolute" and summary["calibrated"] == 19
    assert summary["flagged"] == [] and len(summary["electrodes"]) == 19
    loaded = load_calibration(cal)
    sec = loaded.section("ff", "electrodes")
    assert sec is not None and sec["method"] == "absolute" and sec["degree"] == 3
    assert all(sec["calibrated"]) and sec["minima"] is None
    assert loaded.section("ff", "temperature") == {"alpha": [0.0] * 19}  # kept
    prov = loaded.provenance
    assert prov["sections"] == ["ff.electrodes"]
    assert prov["options"]["method"] == "absolute" and prov["options"]["min_force_n"] == 0.1
    assert [i["name"] for i in prov["inputs"]] == [rec.name, rig.name, cal.name]
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "electrode_transfer.png", "electrodes.csv", "options.yaml", "results.npz"]


def test_minimum_needs_no_rig(probe_paths: tuple[Path, Path], tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    rec, _ = probe_paths
    cal = tmp_path / "out" / "calibration.yaml"
    code, out, err = run_cli(["fit-electrodes", str(rec), "--method", "minimum", "-o", str(cal)],
                             capsys)
    assert code == 0, err
    assert "minimum calibration, 19 of 19 electrodes" in out
    assert "no temperature alpha for ff" in err and "--calibration" in err
    loaded = load_calibration(cal)
    sec = loaded.section("ff", "electrodes")
    assert sec is not None and sec["method"] == "minimum" and sec["coef"] is None
    assert all(m < 0 for m in sec["minima"])
    assert [i["name"] for i in loaded.provenance["inputs"]] == [rec.name]  # no rig read


@pytest.mark.parametrize(("args", "code", "names"), [
    (["--method", "minimum", "--sensor", "mf"], 1, "shows no contact"),
    (["--method", "cubic"], 2, "--method"),
    (["--method", "absolute", "--min-samples", "3"], 2, "--min-samples"),
])
def test_a_failure_leaves_nothing(probe_paths: tuple[Path, Path], tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str], args: list[str], code: int,
                                  names: str) -> None:
    rec, rig = probe_paths
    cal = tmp_path / "calibration.yaml"
    save_calibration(Calibration().with_section("ff", "temperature", {"alpha": [0.0] * 19}),
                     cal, provenance={})
    before = snapshot(tmp_path)
    got, _, err = run_cli(["fit-electrodes", str(rec), "--rig", str(rig), *args, "-o", str(cal),
                           "--plot", str(tmp_path / "plots")], capsys)
    assert got == code
    assert_one_line_error(err)
    assert names in err and "`" not in err
    assert snapshot(tmp_path) == before
