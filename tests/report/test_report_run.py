"""The main job end to end on small synthetic recordings whose true parameters are known: what
it writes agrees with ``fit-temperature``, ``sweep-exponent`` and ``replay`` run on the same
inputs, reruns give the same bytes, failures leave nothing, and it runs bare on the samples."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from builders import assert_error_last, run_cli, sha256_of, snapshot

from biotac_calib.calibration import Calibration, alpha_for, load_calibration, save_calibration
from biotac_calib.errors import FitError
from biotac_calib.fit.sweep import SweepRun
from biotac_calib.ingest.recording import FINGERS
from biotac_calib.sim import builtin, scenarios
from biotac_calib_cli.app import main

EPOCH = "1700000000"
"""``SOURCE_DATE_EPOCH`` of the reproducible runs: 2023-11-14T22:13:20Z."""

SWEEP_DEFAULTS = {"sensor": "ff", "n_min": 0.1, "n_max": 5.0, "n_step": 0.1, "min_force_n": 0.3,
                  "max_offset_mm": 5.0, "folds": 5, "seed": 0}
TEMPERATURE_DEFAULTS = {"sensors": None, "min_tdc_range": 30.0, "guard_samples": None}


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("report")
    cold = scenarios.coldstart(root / "cold.bag", seed=3, minutes=4.0)
    probe = scenarios.probe(root / "probe.mcap", fmt="mcap", seed=3, presses=40)
    return {"cold": cold.recording, "cold_truth": cold.truth, "probe": probe.recording,
            "rig": probe.rig, "root": root}


def _argv(recordings: dict[str, Path]) -> list[str]:
    """The report command of the reproducible runs: absolute inputs, a relative ``-o rep``, so
    two runs from two folders have the same command line."""
    return ["report", "--coldstart", str(recordings["cold"]), "--probe", str(recordings["probe"]),
            "-o", "rep"]


def _run_in(folder: Path, argv: list[str]) -> tuple[int, str, str]:
    """``main(argv)`` in ``folder`` with ``SOURCE_DATE_EPOCH`` set; (code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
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
    cwd.mkdir()
    code, stdout, stderr = _run_in(cwd, _argv(recordings))
    assert code == 0, stderr
    return {"folder": cwd / "rep", "stdout": stdout, "stderr": stderr}


def _method_row(name: str, m: Any) -> str:
    """A method's row of results.txt, formatted as the report formats it."""
    return (f"  {name:<9} {m.best_n:>7.2f} {m.best_mean_mm:>8.3f} {m.best_median_mm:>10.3f} "
            f"{m.best_p95_mm:>7.3f} {m.heldout_mean_mm:>16.3f}")


def test_report_end_to_end(recordings: dict[str, Path], first_run: dict[str, Any], tmp_path: Path,
                           capsys: pytest.CaptureFixture[str]) -> None:
    out: Path = first_run["folder"]
    stdout: str = first_run["stdout"]
    names = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert names == sorted([
        "calibration.yaml", "results.txt", "report.html", "sweep.csv", "presses.csv",
        "results.npz", "options.yaml", "lab/temperature_calibration.yaml",
        "plots/alpha_layout.png", *(f"plots/compensation_{sid}.png" for sid in FINGERS),
        "plots/error_vs_exponent.png", "plots/error_surface.png",
        "plots/electrode_sum_histograms.png", "plots/replay_ff.png"])
    cal = load_calibration(out / "calibration.yaml")
    truth = yaml.safe_load(recordings["cold_truth"].read_text())
    for sid in FINGERS:
        alpha = alpha_for(cal, sid)
        assert alpha is not None
        np.testing.assert_allclose(alpha, truth["sensors"][sid]["alpha"], atol=0.01)
    lab = yaml.safe_load((out / "lab" / "temperature_calibration.yaml").read_text())
    lab_rows = np.asarray(lab["temperature_calibration"])
    assert lab_rows.shape == (5, 19)
    for k, sid in enumerate(FINGERS):
        np.testing.assert_allclose(lab_rows[k], alpha_for(cal, sid), rtol=1e-8)  # type: ignore[arg-type]

    # provenance: the command line given to main(), every resolved option, every file read
    prov = cal.provenance
    assert prov["command_line"] == ["biotac-calib", *_argv(recordings)]
    assert prov["options"] == {"sensor": "ff", "min_tdc_range": 30.0, "min_force_n": 0.3,
                               "temperature": TEMPERATURE_DEFAULTS, "sweep": SWEEP_DEFAULTS,
                               "input": {"msg_dirs": [], "time_source": "header",
                                         "tactile_topics": [], "wrench_topic": None,
                                         "tag_topic": None}}
    files = [recordings["cold"], recordings["probe"], recordings["rig"]]
    assert prov["inputs"] == [{"name": p.name, "size": p.stat().st_size, "sha256": sha256_of(p)}
                              for p in files]
    assert prov["utc"] == "2023-11-14T22:13:20Z"  # SOURCE_DATE_EPOCH

    # the same inputs through sweep-exponent, with the calibration the report's fit gave: the
    # same exponents and errors, to the precision the report prints
    sw = tmp_path / "sweep"
    code, sweep_out, err = run_cli(["sweep-exponent", str(recordings["probe"]), "--rig",
                                    str(recordings["rig"]), "--calibration",
                                    str(out / "calibration.yaml"), "--no-plots", "-o", str(sw),
                                    "--json"], capsys)
    assert code == 0, err
    sweep = SweepRun.load(sw)
    assert sweep.temperature_compensated
    assert (sw / "sweep.csv").read_text() == (out / "sweep.csv").read_text()  # 4 decimals, every n
    assert (sw / "presses.csv").read_text() == (out / "presses.csv").read_text()
    sweep_cal = load_calibration(sw / "calibration.yaml")
    assert cal.section("ff", "contact") == sweep_cal.section("ff", "contact")
    assert json.loads(sweep_out)["samples"] == sweep.result.samples
    results = (out / "results.txt").read_text().splitlines()
    res = sweep.result
    for name, m in res.methods.items():
        assert _method_row(name, m) in results, name
        assert (f"contact ff {name}: best n = {m.best_n:g}, mean {m.best_mean_mm:.2f} mm "
                f"(held-out {m.heldout_mean_mm:.2f} mm)") in stdout.splitlines()
    assert f"chosen: {res.winner}, n = {res.methods[res.winner].best_n:g}" in results
    contact = cal.section("ff", "contact")
    assert contact is not None and res.winner == "improved" == contact["method"]
    c = sweep.counts
    assert (f"ground truth: {c['samples']} tactile samples, {sweep.presses} presses, "
            f"{c['valid']} valid; scored {res.samples} samples in {res.presses} presses; "
            "temperature compensated: True") in results

    # ... through fit-temperature: the same per-electrode table
    code, fit_out, err = run_cli(["fit-temperature", str(recordings["cold"]), "-o",
                                  str(tmp_path / "cal.yaml"), "--json"], capsys)
    assert code == 0, err
    fits = json.loads(fit_out)["sensors"]
    for sid in FINGERS:
        f = fits[sid]
        assert (f"sensor {sid}: idle {f['idle_samples']}/{f['samples']} samples, tdc range "
                f"{f['tdc_range_counts']:.0f} counts") in results
        for i in range(19):
            assert (f"  {i + 1:>9} {f['alpha'][i]:>8.4f} {f['residual_counts'][i]:>9.3f} "
                    f"{f['r2'][i]:>7.4f} {f['drift_before_counts'][i]:>13.2f} "
                    f"{f['drift_after_counts'][i]:>12.2f}") in results, (sid, i)

    # ... through replay with that calibration: the same contacts and offset resets
    code, replay_out, err = run_cli(["replay", str(recordings["probe"]), "--calibration",
                                     str(out / "calibration.yaml"), "--sensor", "ff", "--stage",
                                     "raw", "-o", str(tmp_path / "r.csv"), "--json"], capsys)
    assert code == 0, err
    r = json.loads(replay_out)["sensors"]["ff"]
    assert (f"sensor ff: {len(r['state_contacts_s'])} contact intervals, {r['offset_resets']} "
            f"offset resets, idle pdc median {r['idle_pdc_median']:.2f} counts") in results
    assert len(r["state_contacts_s"]) >= 40  # the generator's 40 presses (a few split in two)

    # the header: the command line and each input's sha256
    assert results[2] == "command: biotac-calib " + " ".join(_argv(recordings))
    for p in files:
        assert f"input: {p.name} {p.stat().st_size} bytes sha256 {sha256_of(p)}" in results
    html = (out / "report.html").read_text()
    for png in names:
        if png.endswith(".png"):
            assert f'<img src="{png}"' in html
    assert f"report: {Path('rep') / 'report.html'}" in stdout
    assert f"wrote {len(names)} files under rep" in first_run["stderr"]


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


def test_report_output_checks_keeps_other_files_and_reruns_byte_identical(
        recordings: dict[str, Path], first_run: dict[str, Any], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    args = ["report", "--coldstart", str(recordings["cold"]), "--probe", str(recordings["probe"])]
    (tmp_path / "afile").write_text("x")
    code = main([*args, "-o", str(tmp_path / "afile")])
    _, err = capsys.readouterr()
    assert code == 2 and "is a file" in err and len(err.strip().splitlines()) == 1
    # the same command again, from another folder whose rep/ holds a file of the user's
    folder = tmp_path / "rep"
    folder.mkdir()
    (folder / "canary.txt").write_text("keep me")
    code, _, err = _run_in(tmp_path, _argv(recordings))
    assert code == 0, err
    assert (folder / "canary.txt").read_text() == "keep me"  # a report never deletes a folder
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]  # no staging left
    # README: SOURCE_DATE_EPOCH fixes the provenance time, so the same inputs give the same
    # bytes: the calibration file, and every other file of the report too
    again = snapshot(folder)
    assert again.pop("canary.txt") == b"keep me"
    assert again == snapshot(first_run["folder"])


def test_report_late_failure_leaves_the_folder_as_it_was(
        recordings: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    # a report folder from an earlier run, with a file of the user's; the figures fail after
    # the fits, the sweep, the calibration and the lab file were written to the staging folder
    out = tmp_path / "rep"
    (out / "plots").mkdir(parents=True)
    save_calibration(Calibration().with_section("ff", "temperature", {"alpha": [0.1] * 19}),
                     out / "calibration.yaml", provenance={"command_line": ["earlier"]})
    (out / "results.txt").write_text("old results\n")
    (out / "plots" / "mine.png").write_bytes(b"not a png")
    before = snapshot(tmp_path)

    def fail(*args: object, **kwargs: object) -> None:
        raise FitError("plotting failed (forced)")

    import biotac_calib.plots.temperature

    monkeypatch.setattr(biotac_calib.plots.temperature, "plot_temperature_fit", fail)
    code = main(["report", "--coldstart", str(recordings["cold"]), "--probe",
                 str(recordings["probe"]), "-o", str(out)])
    stdout, err = capsys.readouterr()
    assert code == 1 and stdout == ""
    assert_error_last(err)
    assert "plotting failed (forced)" in err
    assert snapshot(tmp_path) == before  # the old files as they were, no staging folder left


def test_report_bare_runs_on_the_builtin_samples(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    # smaller samples than the shipped ones (a 4 min cold start of ff alone, 40 presses,
    # instead of 15 min of five fingers and 100 presses) in a cache of this test's own: the
    # command path is the same at a third of the run time (the figures of five fingers' warm-up
    # are most of a report's time)
    monkeypatch.setenv("BIOTAC_CALIB_CACHE", str(tmp_path / "cache"))
    monkeypatch.setitem(builtin.SAMPLE_SPECS, "coldstart",
                        {"minutes": 4.0, "unplugged": ("mf", "rf", "lf", "th")})
    monkeypatch.setitem(builtin.SAMPLE_SPECS, "probe", {"presses": 40})
    monkeypatch.chdir(tmp_path)
    code, stdout, err = run_cli(["report"], capsys)
    assert code == 0, err
    cold, _, cold_truth = builtin.sample_paths("coldstart")
    probe, rig, _ = builtin.sample_paths("probe")
    assert cold.parent == tmp_path / "cache" / cold.parent.name
    notes = err.splitlines()
    assert notes[:4] == [f"no recording given: using the built-in sample {cold}",
                         "warning: unplugged sensor(s) left out: mf, rf, lf, th",
                         f"no recording given: using the built-in sample {probe}",
                         f"using the rig file beside the recording: {rig}"]
    out = tmp_path / "reports" / "report"  # the default -o
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert files == sorted([
        "calibration.yaml", "results.txt", "report.html", "sweep.csv", "presses.csv",
        "results.npz", "options.yaml", "lab/temperature_calibration.yaml",
        "plots/alpha_layout.png", "plots/compensation_ff.png", "plots/error_vs_exponent.png",
        "plots/error_surface.png", "plots/electrode_sum_histograms.png", "plots/replay_ff.png"])
    wrote = notes.index(f"wrote {len(files)} files under reports/report")
    # then, the run done, what was read: the cold start and the probe session
    assert len(notes) == wrote + 3
    assert all(n.startswith("read ") and n.endswith(", skipped 0") for n in notes[wrote + 1:])
    lab = (out / "lab" / "temperature_calibration.yaml").read_text()
    assert "# no fit for mf, rf, lf, th: rows of zeros" in lab
    lines = stdout.splitlines()
    assert [line.split(":")[0] for line in lines] == [
        "temperature ff", "contact ff original", "contact ff improved", "report"]
    assert lines[-1] == "report: reports/report/report.html"
    cal = load_calibration(out / "calibration.yaml")
    assert cal.provenance["inputs"] == [
        {"name": p.name, "size": p.stat().st_size, "sha256": sha256_of(p)}
        for p in (cold, probe, rig)]
    assert cal.provenance["command_line"] == ["biotac-calib", "report"]
    truth = yaml.safe_load(cold_truth.read_text())
    assert sorted(cal.sensors) == ["ff"]
    np.testing.assert_allclose(alpha_for(cal, "ff"),  # type: ignore[arg-type]
                               truth["sensors"]["ff"]["alpha"], atol=0.01)
    contact = cal.section("ff", "contact")
    assert contact is not None and contact["method"] == "improved"
    assert f"contact ff improved: best n = {contact['exponent']:g}, " in stdout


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


def test_run_report_names_its_steps(recordings: dict[str, Path], tmp_path: Path,
                                    monkeypatch: pytest.MonkeyPatch) -> None:
    import biotac_calib.plots.contact
    import biotac_calib.plots.pipeline
    import biotac_calib.plots.temperature
    from biotac_calib.groundtruth import load_rig
    from biotac_calib.ingest import read_recording
    from biotac_calib.report import report_job, write_report_outputs

    # the figures are drawn (and checked) by the other tests; here they would be 80 % of the time
    monkeypatch.setattr(biotac_calib.plots.temperature, "plot_temperature_fit", lambda *a, **k: [])
    monkeypatch.setattr(biotac_calib.plots.pipeline, "plot_replays", lambda *a, **k: [])
    monkeypatch.setattr(biotac_calib.plots.contact, "plot_sweep", lambda *a, **k: {})
    steps: list[str] = []
    run = report_job(read_recording([recordings["cold"]]), read_recording([recordings["probe"]]),
                     load_rig(recordings["rig"]), progress=steps.append)
    written = write_report_outputs(run, tmp_path / "rep", provenance={"command_line": ["test"]},
                                   progress=steps.append)
    assert steps == ["temperature fit", "ground truth and exponent sweep", "calibration and plots"]
    assert (tmp_path / "rep" / "report.html") in written.files
