"""``biotac-calib fit-pdc``: the section, the lab file and the figures; nothing left on failure."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from builders import assert_one_line_error, pdc_probe, run_cli, snapshot

import biotac_calib_cli.cmd_fit_pdc  # noqa: F401  (registers the command)
from biotac_calib.calibration import Calibration, load_calibration, save_calibration


@pytest.fixture(scope="module")
def probe_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    return pdc_probe(tmp_path_factory.getbasetemp())


def test_fit_pdc_writes_the_section_the_lab_file_and_the_figures(
        probe_files: tuple[Path, Path, Path], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    rec, rig, truth_path = probe_files
    truth = yaml.safe_load(truth_path.read_text(encoding="utf-8"))
    # a calibration with the generator's alpha and the contact method: its sections are kept
    base = (Calibration().with_section("ff", "temperature",
                                       {"alpha": truth["sensors"]["ff"]["alpha"]})
            .with_section("ff", "contact", {"method": "improved", "exponent": 1.0,
                                            "radius_mm": 7.0}))
    save_calibration(base, tmp_path / "in.yaml", provenance={"tool": "test"})
    out = tmp_path / "cal.yaml"
    code, stdout, err = run_cli(["fit-pdc", str(rec), "--rig", str(rig), "--calibration",
                                 str(tmp_path / "in.yaml"), "-o", str(out), "--export-lab",
                                 str(tmp_path / "lab"), "--plot", str(tmp_path / "plots"),
                                 "--json"], capsys)
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["sensor"] == "ff" and summary["pdc"]["knee_source"] == "data"
    assert set(summary["force"]) == {"idw_true_contact", "idw_estimated_contact"}
    cal = load_calibration(out)
    assert cal.section("ff", "pdc") == summary["pdc"]
    assert (cal.section("ff", "contact") or {})["exponent"] == 1.0  # kept from --calibration
    assert cal.provenance["sections"] == ["ff.contact", "ff.pdc", "ff.temperature"]
    lab = yaml.safe_load((tmp_path / "lab" / "force_calibration.yaml").read_text(encoding="utf-8"))
    assert lab["pdc_calibration"] == pytest.approx(summary["pdc"]["newtons_per_count"], rel=1e-8)
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "force_errors.png", "force_traces.png", "options.yaml", "pdc_force_band.png",
        "pdc_vs_force.png", "results.npz"]
    assert "ground truth:" in err


def test_a_failed_fit_leaves_nothing(probe_files: tuple[Path, Path, Path], tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    rec, rig, _ = probe_files
    out = tmp_path / "cal.yaml"
    save_calibration(Calibration().with_section("ff", "contact", {"method": "improved",
                                                                  "exponent": 1.0}),
                     out, provenance={"tool": "test"})
    before = snapshot(tmp_path)
    code, _, err = run_cli(["fit-pdc", str(rec), "--rig", str(rig), "-o", str(out),
                            "--min-samples", "1000000", "--export-lab", str(tmp_path / "lab"),
                            "--plot", str(tmp_path / "plots")], capsys)
    assert code == 1
    assert_one_line_error(err)
    assert "--min-samples" in err and "`" not in err
    assert snapshot(tmp_path) == before
