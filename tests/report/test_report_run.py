"""The main job end to end on small synthetic recordings whose true parameters are known."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from biotac_calib.calibration import alpha_for, load_calibration
from biotac_calib.sim import scenarios
from biotac_calib_cli.app import main


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("report")
    cold = scenarios.coldstart(root / "cold.bag", seed=3, minutes=4.0)
    probe = scenarios.probe(root / "probe.mcap", fmt="mcap", seed=3, presses=40)
    return {"cold": cold.recording, "cold_truth": cold.truth, "probe": probe.recording,
            "rig": probe.rig, "root": root}


def test_report_end_to_end(recordings: dict[str, Path], tmp_path: Path,
                           capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rep"
    code = main(["report", "--coldstart", str(recordings["cold"]), "--probe", str(recordings["probe"]),
                 "-o", str(out)])
    stdout, _ = capsys.readouterr()
    assert code == 0
    names = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    for expected in ("calibration.yaml", "results.txt", "report.html", "sweep.csv", "presses.csv",
                     "lab/temperature_calibration.yaml", "plots/alpha_layout.png",
                     "plots/error_vs_exponent.png", "plots/replay_ff.png"):
        assert expected in names
    cal = load_calibration(out / "calibration.yaml")
    truth = yaml.safe_load(recordings["cold_truth"].read_text())
    for sid in ("ff", "mf", "rf", "lf", "th"):
        alpha = alpha_for(cal, sid)
        assert alpha is not None
        np.testing.assert_allclose(alpha, truth["sensors"][sid]["alpha"], atol=0.01)
    contact = cal.section("ff", "contact")
    assert contact is not None
    assert contact["method"] == "improved" and 0.1 <= contact["exponent"] <= 5.0
    lab = yaml.safe_load((out / "lab" / "temperature_calibration.yaml").read_text())
    assert np.asarray(lab["temperature_calibration"]).shape == (5, 19)
    results = (out / "results.txt").read_text()
    assert "sha256" in results and "improved" in results and "cold.bag" in results
    assert "plots/error_vs_exponent.png" in (out / "report.html").read_text()
    assert "contact ff improved: best n" in stdout


def test_report_bad_rig_leaves_nothing(recordings: dict[str, Path], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.rig.yaml"
    bad.write_text("biotac_tag_id: 1\n")
    code = main(["report", "--coldstart", str(recordings["cold"]), "--probe", str(recordings["probe"]),
                 "--rig", str(bad), "-o", str(tmp_path / "rep")])
    _, err = capsys.readouterr()
    assert code == 1
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.rig.yaml"]


def test_report_output_checks_and_keeps_other_files(recordings: dict[str, Path], tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    args = ["report", "--coldstart", str(recordings["cold"]), "--probe", str(recordings["probe"])]
    (tmp_path / "afile").write_text("x")
    code = main([*args, "-o", str(tmp_path / "afile")])
    _, err = capsys.readouterr()
    assert code == 2 and "is a file" in err and len(err.strip().splitlines()) == 1
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "canary.txt").write_text("keep me")
    assert main([*args, "-o", str(folder)]) == 0
    capsys.readouterr()
    assert (folder / "canary.txt").read_text() == "keep me"  # a report never deletes a folder
    assert (folder / "calibration.yaml").is_file() and (folder / "report.html").is_file()
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]


def test_report_refuses_an_unpressed_sensor(recordings: dict[str, Path], tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["report", "--coldstart", str(recordings["cold"]), "--probe", str(recordings["probe"]),
                 "--sensor", "mf", "-o", str(tmp_path / "rep")])
    _, err = capsys.readouterr()
    assert code == 1 and "the probe pressed ff" in err
    assert not (tmp_path / "rep").exists()


def test_binary_rig_is_one_line(recordings: dict[str, Path], tmp_path: Path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "rig.yaml").write_bytes(bytes(range(256)))
    code = main(["report", "--probe", str(recordings["probe"]), "--rig", str(tmp_path / "rig.yaml"),
                 "-o", str(tmp_path / "rep")])
    _, err = capsys.readouterr()
    assert code == 1 and "not a text" in err and len(err.strip().splitlines()) == 1


def test_run_report_names_its_steps(recordings: dict[str, Path], tmp_path: Path) -> None:
    from biotac_calib.groundtruth import load_rig
    from biotac_calib.ingest import read_recording
    from biotac_calib.report import report_job, write_report_outputs

    steps: list[str] = []
    run = report_job(read_recording([recordings["cold"]]), read_recording([recordings["probe"]]),
                     load_rig(recordings["rig"]), progress=steps.append)
    written = write_report_outputs(run, tmp_path / "rep", provenance={"command_line": ["test"]},
                                   progress=steps.append)
    assert steps == ["temperature fit", "ground truth and exponent sweep", "calibration and plots"]
    assert (tmp_path / "rep" / "report.html") in written.files
