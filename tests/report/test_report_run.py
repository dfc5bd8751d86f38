"""The main job end to end on small synthetic recordings whose true parameters are known.

One full run (cold start, probe session, rig, grasp) is shared by the module: every file of the
run folder, the calibration against the generator's truth and against the single commands,
metrics.json, render from the run folder alone, the browser test. Runs with missing inputs
check the "not calibrated" verdicts and that no built-in sample stands in for them.
"""

from __future__ import annotations

import base64
import contextlib
import io
import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from builders import assert_error_last, run_cli, sha256_of, snapshot

from biotac_calib.calibration import alpha_for, load_calibration
from biotac_calib.ingest.recording import FINGERS
from biotac_calib.report.verdicts import STATUSES
from biotac_calib.sim import scenarios
from biotac_calib_cli.app import main

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)

EPOCH = "1700000000"
"""``SOURCE_DATE_EPOCH`` of the reproducible runs: 2023-11-14T22:13:20Z."""

PARTS = ("temperature", "contact", "force", "grasp", "grasp_replay")


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("report")
    cold = scenarios.coldstart(root / "cold.bag", seed=3, minutes=4.0)
    probe = scenarios.probe(root / "probe.mcap", fmt="mcap", seed=3, presses=40)
    grasp = scenarios.grasp(root / "grasp.bag", seed=3, grasps=3)
    return {"cold": cold.recording, "cold_truth": cold.truth, "probe": probe.recording,
            "rig": probe.rig, "grasp": grasp.recording, "root": root}


def _argv(recordings: dict[str, Path], *extra: str) -> list[str]:
    """The report command of the reproducible runs: absolute inputs, a relative ``-o rep``."""
    return ["report", "--coldstart", str(recordings["cold"]), "--probe", str(recordings["probe"]),
            "--grasp", str(recordings["grasp"]), "--grasp-seeds", "3", "-o", "rep", *extra]


def _run_in(folder: Path, argv: list[str]) -> tuple[int, str, str]:
    """``main(argv)`` in ``folder`` with ``SOURCE_DATE_EPOCH`` set; (code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    folder.mkdir(parents=True, exist_ok=True)
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        mp.setenv("SOURCE_DATE_EPOCH", EPOCH)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def first_run(recordings: dict[str, Path]) -> dict[str, Any]:
    """One report run (the slow part of this module), shared by the tests that read it."""
    cwd = recordings["root"] / "first"
    code, stdout, stderr = _run_in(cwd, _argv(recordings, "--jobs", "2", "--json", "--svg"))
    assert code == 0, stderr
    return {"folder": cwd / "rep", "stdout": stdout, "stderr": stderr}


def _only_figures(monkeypatch: pytest.MonkeyPatch, *keys: str) -> None:
    """Draw only these figures (the full set is drawn and checked by the first run)."""
    import biotac_calib.report.figures as figures

    every = figures.figure_specs()
    monkeypatch.setattr(figures, "figure_specs", lambda: [s for s in every if s.key in keys])


def test_the_run_folder_holds_every_file(first_run: dict[str, Any]) -> None:
    out: Path = first_run["folder"]
    top = sorted(p.name for p in out.iterdir())
    assert top == sorted([
        "calibration.yaml", "lab", "metrics.json", "results.txt", "sensor_model.yaml",
        "sweep.csv", "presses.csv",
        "electrodes_absolute.csv", "electrodes_partial.csv", "electrodes_minimum.csv",
        "grasp_seeds.csv", "results.npz", "options.yaml", "plots", "run.log", "report.html",
        "report.pdf"])
    assert sorted(p.name for p in (out / "lab").iterdir()) == [
        "force_calibration.yaml", "temperature_calibration.yaml"]
    pngs = sorted(out.rglob("plots/**/*.png"))
    # every thesis figure these inputs allow, each as PNG and (--svg) SVG (fig. 3.4 needs a
    # slide)
    assert len(pngs) == 24
    for png in pngs:
        assert png.with_suffix(".svg").is_file(), png
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "report.pdf").read_bytes()[:5] == b"%PDF-"
    log = (out / "run.log").read_text()
    for step in ("fit-temperature", "sweep-exponent", "fit-electrodes", "fit-pdc", "fit-learned",
                 "evaluate", "simulate-grasp", "replay-grasp"):
        assert step in log
    assert "failed" not in log and "skipped" not in log


def test_the_calibration_recovers_the_truth_and_matches_the_single_commands(
        recordings: dict[str, Path], first_run: dict[str, Any], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    out: Path = first_run["folder"]
    cal = load_calibration(out / "calibration.yaml")
    truth = yaml.safe_load(recordings["cold_truth"].read_text())
    for sid in FINGERS:
        np.testing.assert_allclose(alpha_for(cal, sid),  # type: ignore[arg-type]
                                   truth["sensors"][sid]["alpha"], atol=0.01)
    for section in ("contact", "pdc", "learned"):
        assert cal.section("ff", section) is not None, section
    prov = cal.provenance
    assert prov["command_line"] == ["biotac-calib", *_argv(recordings, "--jobs", "2", "--json",
                                                           "--svg")]
    files = [recordings["cold"], recordings["probe"], recordings["rig"], recordings["grasp"]]
    assert prov["inputs"] == [{"name": p.name, "size": p.stat().st_size, "sha256": sha256_of(p)}
                              for p in files]
    assert prov["utc"] == "2023-11-14T22:13:20Z"
    assert prov["options"]["steps"]["sweep"]["folds"] == 5
    # the same inputs through sweep-exponent with the report's calibration: the same sweep
    code, _, err = run_cli(["sweep-exponent", str(recordings["probe"]), "--rig",
                            str(recordings["rig"]), "--calibration", str(out / "calibration.yaml"),
                            "--no-plots", "-o", str(tmp_path / "sw")], capsys)
    assert code == 0, err
    assert (tmp_path / "sw" / "sweep.csv").read_text() == (out / "sweep.csv").read_text()
    assert (tmp_path / "sw" / "presses.csv").read_text() == (out / "presses.csv").read_text()
    sweep_cal = load_calibration(tmp_path / "sw" / "calibration.yaml")
    assert sweep_cal.section("ff", "contact") == cal.section("ff", "contact")
    lab = yaml.safe_load((out / "lab" / "force_calibration.yaml").read_text())
    assert len(lab["pdc_calibration"]) == 19


def test_metrics_json_has_every_headline_figure_and_the_verdicts(
        first_run: dict[str, Any]) -> None:
    from biotac_calib.report import ReportRun

    out: Path = first_run["folder"]
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["format"] == "biotac-calib-metrics/1"
    assert sorted(doc["verdicts"]) == sorted(PARTS)
    assert all(v["status"] in STATUSES for v in doc["verdicts"].values())
    m = doc["metrics"]
    assert list(m) == sorted(m)
    for key, entry in m.items():
        assert set(entry) == {"value", "unit", "statistic", "better", "noise", "part", "label"}
        assert entry["better"] in ("lower", "higher", None), key
    run = ReportRun.load(out)
    from biotac_calib.report.verdicts import headline_metrics

    assert list(m) == list(headline_metrics(ReportRun()))  # an empty run has the same keys
    assert run.evaluate is not None
    ev = run.evaluate.metrics
    assert m["contact.improved.mean_error_mm"]["value"] == pytest.approx(
        ev["contact"]["improved"]["mean_error_mm"], abs=1e-6)
    assert m["force.idw_estimated_contact.mean_abs_error_n"]["value"] == pytest.approx(
        ev["force"]["idw_estimated_contact"]["mean_abs_error_n"], abs=1e-6)
    noise = m["contact.improved.mean_error_mm"]["noise"]
    assert noise is not None and 0 < noise < 0.5 * m["contact.improved.mean_error_mm"]["value"]
    assert m["grasp.success_rate"]["value"] == pytest.approx(
        np.mean([s.calibration_ok for s in run.grasp_sims]))
    # the --json the command printed is metrics.json plus the run folder and the messages read
    printed = json.loads(first_run["stdout"])
    assert printed.pop("run_dir") == "rep"
    messages = printed.pop("messages")
    assert set(messages) == {"coldstart", "probe", "grasp"}
    assert all(m["read"] == m["used"] + m["skipped"] > 0 for m in messages.values())
    assert printed == doc
    # the verdict follows its figure and target
    v = doc["verdicts"]["contact"]
    assert v["value"] == m["contact.improved.mean_error_mm"]["value"]
    assert (v["status"] == "pass") == (v["value"] <= 2.5)


def test_a_loaded_run_saves_the_same_bytes_and_renders_the_same_figures(
        first_run: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    from biotac_calib.report import ReportRun

    out: Path = first_run["folder"]
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    shutil.rmtree(copy / "plots")
    (copy / "report.html").unlink()
    (copy / "report.pdf").unlink()
    ReportRun.load(copy).save(tmp_path / "again")
    assert (tmp_path / "again" / "results.npz").read_bytes() == (out / "results.npz").read_bytes()

    # no recording can be read while rendering: everything comes from the run folder
    def no_recordings(*args: object, **kwargs: object) -> None:
        raise AssertionError("render read a recording")

    import biotac_calib.ingest

    monkeypatch.setattr(biotac_calib.ingest, "read_recording", no_recordings)
    # one figure of each part (all of them are drawn by the first run, with the same code)
    shown = ("tdc_celsius", "all_pdc", "error_vs_exponent", "contacts_3d_improved",
             "electrode_minima", "force_traces", "grasp", "grasp_replay")
    _only_figures(monkeypatch, *shown)
    code, stdout, err = run_cli(["render", str(copy), "--jobs", "2", "--svg"], capsys)
    assert code == 0, err
    assert stdout.startswith("rendered ")
    again = sorted(p.relative_to(copy) for p in copy.rglob("plots/**/*") if p.is_file())
    assert len(again) == 2 * len(shown)
    html = (copy / "report.html").read_text()
    for rel in again:
        # SVG holds every drawn series (fixed ids, no date): equal files, equal data
        assert (copy / rel).read_bytes() == (out / rel).read_bytes(), rel
        if rel.suffix == ".png":
            assert base64.b64encode((out / rel).read_bytes()).decode() in html
    code, _, err = run_cli(["render", str(copy), "-o", str(tmp_path / "pdf"), "--format", "pdf"],
                           capsys)
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "pdf").iterdir()) == ["plots", "report.pdf"]
    assert not list((tmp_path / "pdf").rglob("*.svg"))  # SVG only when asked for


def test_the_report_opens_in_chromium_with_every_figure(first_run: dict[str, Any],
                                                        tmp_path: Path) -> None:
    from chromium import find_chromium, inspect_page, screenshot

    if find_chromium() is None:
        pytest.skip("no Chromium: install Debian's chromium (.ci/run does) for the browser test")
    page = first_run["folder"] / "report.html"
    facts = inspect_page(page)
    assert facts["verdicts"] == {"found": True, "rows": len(PARTS)}
    images = facts["images"]
    assert len(images) == 24
    assert all(i["src_kind"] == "data-uri" and i["naturalWidth"] > 0 for i in images), images
    shot = screenshot(page, tmp_path / "top.png")
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_two_seeds_and_a_worse_run(recordings: dict[str, Path],
                                           first_run: dict[str, Any], tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    _only_figures(monkeypatch)
    code, _, err = _run_in(tmp_path / "seed1", _argv(recordings, "--seed", "1", "--jobs", "2"))
    assert code == 0, err
    base, other = first_run["folder"], tmp_path / "seed1" / "rep"
    code, stdout, err = run_cli(["compare", str(other), str(base)], capsys)
    assert code == 0, err
    assert "contact.improved.mean_error_mm" in stdout
    # a deliberately worse run: its contact error doubled
    worse = tmp_path / "worse"
    shutil.copytree(base, worse, ignore=shutil.ignore_patterns("plots", "*.npz", "*.pdf"))
    doc = json.loads((worse / "metrics.json").read_text())
    doc["metrics"]["contact.improved.mean_error_mm"]["value"] *= 2
    (worse / "metrics.json").write_text(json.dumps(doc))
    code, stdout, err = run_cli(["compare", str(worse), str(base), "--fail-if-worse"], capsys)
    assert code == 1
    assert "contact.improved.mean_error_mm" in stdout.splitlines()[-1]
    code, _, err = run_cli(["compare", str(other), str(other), "--fail-if-worse"], capsys)
    assert code == 0, err


def test_only_a_cold_start_calibrates_what_it_can(recordings: dict[str, Path], tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    _only_figures(monkeypatch, "alpha_layout", "error_vs_exponent")
    code, _, err = _run_in(tmp_path, ["report", "--coldstart", str(recordings["cold"]),
                                           "-o", "rep", "--fail-on", "not-calibrated",
                                           "--grasp-seeds", "1"])
    # the run folder is whole, then --fail-on says a part is not calibrated
    assert code == 1, err
    assert "built-in" not in err  # no sample stands in for the missing probe session
    out = tmp_path / "rep"
    doc = json.loads((out / "metrics.json").read_text())
    status = {k: v["status"] for k, v in doc["verdicts"].items()}
    assert status == {"temperature": "pass", "contact": "not calibrated",
                      "force": "not calibrated", "grasp": "built-in sensor"}
    assert "record a probe session" in doc["verdicts"]["grasp"]["advice"]
    assert list(out.rglob("*.png")) and not list(out.rglob("*.svg"))  # SVG only with --svg
    assert "probe session" in doc["verdicts"]["force"]["advice"]
    cal = load_calibration(out / "calibration.yaml")
    assert sorted(cal.sensors) == sorted(FINGERS)
    assert cal.provenance["inputs"] == [{"name": "cold.bag",
                                         "size": recordings["cold"].stat().st_size,
                                         "sha256": sha256_of(recordings["cold"])}]
    contact = cal.section("ff", "contact")
    assert contact is not None and contact["exponent"] == 1.1 and "thesis" in contact["source"]
    assert cal.section("ff", "pdc") is None
    html = (out / "report.html").read_text()
    assert "Figures not drawn for these inputs" in html and "fig. 3.18" in html
    assert (out / "plots" / "temperature" / "alpha_layout.png").is_file()
    assert (out / "report.pdf").is_file() and not (out / "sweep.csv").exists()
    # the simulated grasp holds a pdc target without a force calibration
    assert "pdc target" in html


def test_an_existing_run_folder_needs_force_and_latest_points_to_the_run(
        recordings: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _only_figures(monkeypatch)  # figures are checked above; here only the folder handling
    argv = ["report", "--coldstart", str(recordings["cold"]), "--grasp-seeds", "1"]
    code, _, err = _run_in(tmp_path, argv)
    assert code == 0, err
    runs = [p for p in (tmp_path / "reports").iterdir() if p.name != "latest"]
    assert len(runs) == 1 and runs[0].name.startswith("cold-")
    assert (tmp_path / "reports" / "latest").resolve() == runs[0].resolve()
    assert runs[0].stat().st_mode & 0o755 == 0o755  # not the staging folder's private mode
    (runs[0] / "mine.txt").write_text("x")
    code, _, err = _run_in(tmp_path, [*argv, "-o", str(runs[0])])
    assert code == 2 and "exists; pass --force" in err
    code, _, err = _run_in(tmp_path, [*argv, "-o", str(runs[0]), "--force"])
    assert code == 2 and "would delete" in err and "mine.txt" in err  # never a user's file
    (runs[0] / "mine.txt").unlink()
    (runs[0] / "sweep.csv").write_text("of an earlier run")
    code, _, err = _run_in(tmp_path, [*argv, "-o", str(runs[0]), "--force"])
    assert code == 0, err
    assert not (runs[0] / "sweep.csv").exists()  # replaced whole: no file of an earlier run
    assert not [p for p in runs[0].parent.iterdir() if p.name.startswith(".")]


def test_a_late_failure_leaves_nothing(recordings: dict[str, Path], tmp_path: Path,
                                       monkeypatch: pytest.MonkeyPatch,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    from biotac_calib.core.errors import FitError

    def fail(*args: object, **kwargs: object) -> None:
        raise FitError("plotting failed (forced)")

    import biotac_calib.report.writer

    _only_figures(monkeypatch, "alpha_layout")
    monkeypatch.setattr(biotac_calib.report.writer, "write_documents", fail)
    before = snapshot(tmp_path)
    code = main(["report", "--coldstart", str(recordings["cold"]), "--grasp-seeds", "1",
                 "-o", str(tmp_path / "rep")])
    stdout, err = capsys.readouterr()
    assert code == 1 and stdout == ""
    assert_error_last(err)
    assert snapshot(tmp_path) == before


def test_bad_inputs_are_one_line_and_write_nothing(recordings: dict[str, Path], tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.rig.yaml"
    bad.write_text("biotac_tag_id: 1\n")
    code = main(["report", "--probe", str(recordings["probe"]), "--rig", str(bad), "-o",
                 str(tmp_path / "rep")])
    _, err = capsys.readouterr()
    assert code == 1 and len(err.strip().splitlines()) == 1 and err.startswith("error: ")
    code = main(["report", "--coldstart", str(recordings["cold"]), "--sensor", "xx", "-o",
                 str(tmp_path / "rep")])
    _, err = capsys.readouterr()
    assert code == 2 and "--sensor" in err
    code = main(["report", "--coldstart", str(recordings["cold"]), "--fail-on", "maybe"])
    _, err = capsys.readouterr()
    assert code == 2 and "--fail-on" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.rig.yaml"]
