"""``biotac-calib fit-learned``: the section (other sections kept), the figures and the run;
nothing left on failure, early or late."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from builders import assert_one_line_error, pdc_probe, run_cli, snapshot

import biotac_calib_cli.cmd_fit_learned  # noqa: F401  (registers the command)
from biotac_calib.calibration import Calibration, load_calibration, save_calibration
from biotac_calib.calibration.sections.learned_section import model_from_section
from biotac_calib.core.errors import FitError
from biotac_calib.jobs.fit_learned_job import LearnedRun


@pytest.fixture(scope="module")
def probe_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    return pdc_probe(tmp_path_factory.getbasetemp())


def test_fit_learned_writes_the_section_the_figures_and_the_run(
        probe_files: tuple[Path, Path, Path], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    rec, rig, truth_path = probe_files
    truth = yaml.safe_load(truth_path.read_text(encoding="utf-8"))
    base = Calibration().with_section("ff", "temperature",
                                      {"alpha": truth["sensors"]["ff"]["alpha"]})
    save_calibration(base, tmp_path / "in.yaml", provenance={"tool": "test"})
    out = tmp_path / "cal.yaml"
    code, stdout, err = run_cli(["fit-learned", str(rec), "--rig", str(rig), "--calibration",
                                 str(tmp_path / "in.yaml"), "-o", str(out), "--degree", "2",
                                 "--plot", str(tmp_path / "plots"), "--json"], capsys)
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["sensor"] == "ff" and summary["presses"] == 150
    assert summary["model"]["degree_force"] == summary["model"]["degree_contact"] == 2
    assert set(summary["force"]) == {"max_force_n", "samples", "learned", "linear_pdc",
                                     "all_forces"}
    assert set(summary["contact"]) == {"samples", "learned", "improved"}
    cal = load_calibration(out)
    section = cal.section("ff", "learned")
    assert section is not None and section["degree"] == 2
    assert section["heldout"]["force_median_abs_error_n"] == pytest.approx(
        summary["force"]["learned"]["median_abs_error_n"], abs=1e-6)
    assert cal.section("ff", "temperature") is not None  # kept from --calibration
    assert cal.provenance["sections"] == ["ff.learned", "ff.temperature"]
    assert cal.provenance["options"]["degrees"] == [2]
    model_from_section(section)
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "learned_contact.png", "learned_force.png", "options.yaml", "results.npz"]
    run = LearnedRun.load(tmp_path / "plots")
    assert run.options.degrees == (2,) and run.model.degree == 2
    assert "ground truth:" in err
    assert str(out) in summary["outputs"]


def test_bad_options_and_a_late_failure_leave_nothing(
        probe_files: tuple[Path, Path, Path], tmp_path: Path,
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    rec, rig, _ = probe_files
    out = tmp_path / "cal.yaml"
    save_calibration(Calibration().with_section("ff", "contact", {"method": "improved",
                                                                  "exponent": 1.0}),
                     out, provenance={"tool": "test"})
    before = snapshot(tmp_path)
    args = ["fit-learned", str(rec), "--rig", str(rig), "-o", str(out), "--plot",
            str(tmp_path / "plots"), "--degree", "1"]
    code, _, err = run_cli([*args, "--folds", "2"], capsys)
    assert code == 2
    assert_one_line_error(err)
    assert "--folds" in err and "`" not in err
    assert snapshot(tmp_path) == before

    def fail(*_args: object, **_kwargs: object) -> None:
        raise FitError("the figures could not be drawn")

    monkeypatch.setattr("biotac_calib.plots.learned_figures.plot_learned_run", fail)
    code, _, err = run_cli(args, capsys)
    assert code == 1 and "figures could not be drawn" in err
    assert snapshot(tmp_path) == before
