"""``biotac-calib evaluate`` on a synthetic probe session with known truth."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from builders import assert_one_line_error, run_cli

from biotac_calib.jobs.evaluate_job import EvaluateRun
from biotac_calib.plots.evaluate_figures import plot_evaluate_run
from biotac_calib.sim.scenarios import probe

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("evaluate")
    res = probe(root / "probe.bag", fmt="bag", presses=40, seed=5)
    return {"recording": res.recording, "rig": res.rig, "root": root}


@pytest.fixture(scope="module")
def evaluated(session: dict[str, Path]) -> dict[str, Any]:
    out = session["root"] / "eval"
    code = None
    import io
    from contextlib import redirect_stderr, redirect_stdout

    from biotac_calib_cli.app import main

    buf, err = io.StringIO(), io.StringIO()
    with redirect_stdout(buf), redirect_stderr(err):
        code = main(["evaluate", str(session["recording"]), "--rig", str(session["rig"]),
                     "-o", str(out), "--json", "--compare-electrode-methods"])
    assert code == 0, err.getvalue()
    return {"json": json.loads(buf.getvalue()), "stderr": err.getvalue(), "out": out}


def test_json_has_every_figure_the_issue_lists(evaluated: dict[str, Any]) -> None:
    m = evaluated["json"]
    assert m["sensor"] == "ff" and m["presses"] == 40 and m["samples"] > 4000
    for name in ("original", "improved", "learned"):
        assert set(m["contact"][name]) >= {"mean_error_mm", "median_error_mm", "p95_error_mm"}
        assert 0.3 < m["contact"][name]["mean_error_mm"] < 6.0
    f = m["force"]
    for name in ("idw_true_contact", "idw_estimated_contact", "learned"):
        assert set(f[name]) >= {"mean_abs_error_n", "median_abs_error_n", "rmse_n",
                                "p95_abs_error_n"}
        assert set(f["all_forces"][name]) >= {"mean_abs_error_n", "rmse_n"}
    # the generator saturates pdc at 2.2 N (docs/model.md); the knee is found from the data
    assert f["linear_max_newton"] == pytest.approx(2.2, abs=0.3)
    assert set(m["electrode_methods"]) == {"none", "absolute", "partial", "minimum"}
    assert all(np.isfinite(v["heldout_mean_error_mm"]) for v in m["electrode_methods"].values())


def test_force_errors_are_held_to_the_thesis(evaluated: dict[str, Any]) -> None:
    f = evaluated["json"]["force"]
    # thesis 3.5.3: eq. 3.14 with the true contact, 0.33 N mean absolute error
    assert f["idw_true_contact"]["mean_abs_error_n"] <= 0.33
    # the estimated contact costs accuracy, the true one is the best case of eq. 3.14
    assert f["idw_estimated_contact"]["mean_abs_error_n"] >= f["idw_true_contact"][
        "mean_abs_error_n"] - 0.02
    # above the knee pdc saturates: the all-forces error is larger than the linear range's
    assert f["all_forces"]["idw_true_contact"]["rmse_n"] > f["idw_true_contact"]["rmse_n"]


def test_sensor_found_from_the_data_and_said(evaluated: dict[str, Any]) -> None:
    assert "probed sensor found from the data: ff" in evaluated["stderr"]


def test_run_reloads_and_redraws_the_same_figures(evaluated: dict[str, Any],
                                                  tmp_path: Path) -> None:
    out = evaluated["out"]
    again = EvaluateRun.load(out)
    printed = dict(evaluated["json"])
    assert printed.pop("messages")["read"] > 0  # --json also says what was read
    assert again.metrics == printed
    names = sorted(p.name for p in out.glob("*.png"))
    assert names == ["contact_errors.png", "electrode_methods.png", "force_errors.png",
                     "force_traces.png", "pdc_force_band.png", "pdc_vs_force.png"]
    plot_evaluate_run(again, tmp_path)
    for name in names:
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes(), name


def test_a_bad_calibration_is_one_line_and_leaves_nothing(session: dict[str, Path], tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "cal.yaml"
    bad.write_text("format: biotac-calib/1\nsensors:\n  ff:\n    pdc:\n      samples: 3\n")
    code, _, err = run_cli(["evaluate", str(session["recording"]), "--rig", str(session["rig"]),
                            "--calibration", str(bad), "-o", str(tmp_path / "o")], capsys)
    assert code == 1
    assert_one_line_error(err)
    assert "pdc" in err and "(line 4)" in err
    assert not (tmp_path / "o").exists()


def test_bad_options_are_usage_errors(session: dict[str, Path], tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(["evaluate", str(session["recording"]), "--rig", str(session["rig"]),
                            "--folds", "2", "-o", str(tmp_path / "o")], capsys)
    # the learned estimators choose on the other folds' own folds: 3 at least, refused early
    assert code == 2 and err.startswith("error: --folds must be an integer >= 3")
    assert not (tmp_path / "o").exists()


def test_a_calibration_of_this_recording_says_its_values_were_not_scored(
        session: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cal = tmp_path / "cal.yaml"
    code, _, err = run_cli(["fit-pdc", str(session["recording"]), "--rig", str(session["rig"]),
                            "-o", str(cal)], capsys)
    assert code == 0, err
    code, _, err = run_cli(["evaluate", str(session["recording"]), "--rig", str(session["rig"]),
                            "--calibration", str(cal), "-o", str(tmp_path / "o")], capsys)
    assert code == 0, err
    assert "its stored contact, pdc and learned values were not scored" in err
    # the stored numbers are still checked like any other file's, scored or not
    text = cal.read_text()
    gain = text.split("newtons_per_count:", 1)[1].split("[", 1)[1].split(",", 1)[0]
    cal.write_text(text.replace(f"[{gain},", "[1.0e+300,", 1))
    code, _, err = run_cli(["evaluate", str(session["recording"]), "--rig", str(session["rig"]),
                            "--calibration", str(cal), "-o", str(tmp_path / "o2")], capsys)
    assert code == 1 and "beyond any BioTac" in err and str(cal) in err
    assert_one_line_error(err)
    assert not (tmp_path / "o2").exists()
