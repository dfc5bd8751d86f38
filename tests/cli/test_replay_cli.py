"""Command-line behaviour shared by the commands: failed runs leave no output behind, option
checks (NaN, ranges, unknown sensors, folders given for files), manual resets and the built-in
sample, here for ``replay``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from builders import assert_error_last, assert_one_line_error, run_cli, snapshot, write_hand

from biotac_calib.calibration import NO_TEMPERATURE
from biotac_calib.core.errors import FitError
from biotac_calib.ingest import read_recording
from biotac_calib.sim import builtin
from biotac_calib_cli._app import flags_in


@pytest.fixture()
def hand(tmp_path: Path) -> Path:
    """A 10 s idle recording of a hand (ff mf rf lf th), 100 Hz."""
    n = 1000
    rec = tmp_path / "hand.bag"
    write_hand(rec, np.full((n, 19), 3000), np.full(n, 900), np.full(n, 1500))
    return rec


def test_replay_plot_failure_leaves_the_outputs_as_they_were(
        hand: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "replay.csv").write_text("old table\n")
    (out / "plots").mkdir()
    (out / "plots" / "keep.txt").write_text("mine\n")
    before = snapshot(tmp_path)

    def fail(*args: object, **kwargs: object) -> None:
        raise FitError("plotting failed (forced)")

    import biotac_calib.plots.pipeline_figures

    monkeypatch.setattr(biotac_calib.plots.pipeline_figures, "plot_replays", fail)
    code, stdout, err = run_cli(["replay", str(hand), "-o", str(out / "replay.csv"),
                                 "--plot", str(out / "plots" / "new")], capsys)
    assert code == 1 and stdout == ""
    assert_error_last(err)
    assert "plotting failed (forced)" in err
    assert snapshot(tmp_path) == before  # no table, no plot folder, no staging left


def test_replay_success_moves_table_and_plots_into_place(
        hand: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plots = tmp_path / "plots"
    plots.mkdir()
    (plots / "keep.txt").write_text("mine\n")
    out = tmp_path / "new" / "replay.csv"
    code, stdout, err = run_cli(["replay", str(hand), "-o", str(out), "--sensor", "ff",
                                 "--plot", str(plots)], capsys)
    assert code == 0, err
    assert out.read_text().startswith("sensor,t_ns,")
    assert sorted(p.name for p in plots.iterdir()) == ["keep.txt", "options.yaml", "replay_ff.png",
                                                      "results.npz"]
    assert f"wrote: {out}, {plots / 'replay_ff.png'}, {plots / 'results.npz'}" in stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hand.bag", "new", "plots"]


@pytest.mark.parametrize(("args", "match"), [
    (["--reset-at", "10.5"], "--reset-at 10.5: outside the recording (0 .. 9.990 s"),
    (["--reset-at", "2", "--reset-at", "-1"], "--reset-at -1: outside the recording"),
    (["--reset-at", "nan"], "--reset-at nan"),
    (["--pdc-threshold", "nan"], "--pdc-threshold must be a finite number > 0"),
    (["--pdc-threshold", "0"], "--pdc-threshold must be a finite number > 0"),
    (["--electrode-threshold", "inf"], "--electrode-threshold must be a finite number > 0"),
    (["--ema-alpha", "nan"], "--ema-alpha must be a finite number > 0"),
    (["--sensor", "zz"], "no BioTac sensor 'zz' in the recording (sensors: ff, mf, rf, lf, th)"),
    (["--plot", "{tmp}/hand.bag"], "--plot {tmp}/hand.bag is a file"),
    (["-o", "{tmp}/dir.csv"], "-o {tmp}/dir.csv is a folder; give the file to write"),
])
def test_replay_usage_errors_exit_2_without_output(
        args: list[str], match: str, hand: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "dir.csv").mkdir()
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    if "-o" not in args:
        args += ["-o", str(tmp_path / "r.csv")]
    before = snapshot(tmp_path)
    code, stdout, err = run_cli(["replay", str(hand), *args], capsys)
    assert code == 2 and stdout == ""
    assert_one_line_error(err)
    assert match.replace("{tmp}", str(tmp_path)) in err
    assert snapshot(tmp_path) == before


def test_replay_reset_at_the_ends_and_between_samples(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # 990 idle samples at 100 Hz (0 .. 9.89 s): the automatic resets fall every 125 samples
    # (HISTORY * SKIP) from 124 on, so none is at 0, 501 or 989 and the manual ones show
    n = 990
    rec = tmp_path / "idle.bag"
    write_hand(rec, np.full((n, 19), 3000), np.full(n, 900), np.full(n, 1500))
    auto = [124, 249, 374, 499, 624, 749, 874]

    def resets(*extra: str) -> tuple[list[int], int]:
        out = tmp_path / "r.csv"
        code, stdout, err = run_cli(["replay", str(rec), "-o", str(out), "--json", "--sensor",
                                     "ff", "--stage", "raw", *extra], capsys)
        assert code == 0, err
        table = pd.read_csv(out)
        assert (table.sensor == "ff").all() and len(table) == n
        return (np.flatnonzero(table.offset_reset.to_numpy()).tolist(),
                json.loads(stdout)["sensors"]["ff"]["offset_resets"])

    assert resets() == (auto, len(auto))
    # a manual reset lands on the first sample at or after its time: 0 -> sample 0, 5.002 s ->
    # sample 501 (5.01 s; the nearest would be 500), 9.89 s (the last sample) -> 989
    got, count = resets("--reset-at", "0", "--reset-at", "5.002", "--reset-at", "9.89")
    assert got == sorted([*auto, 0, 501, 989]) and count == len(auto) + 3


def test_replay_bare_runs_on_the_builtin_cold_start(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
        sample_cache: Path) -> None:
    # no recording: the built-in cold start (shared by the session, see conftest), into the
    # default -o reports/replay.parquet; one sensor and two stages keep the table small
    monkeypatch.chdir(tmp_path)
    code, stdout, err = run_cli(["replay", "--sensor", "ff", "--stage", "raw", "--stage",
                                 "normalized"], capsys)
    assert code == 0, err
    rec = builtin.sample_paths("coldstart")[0]
    assert rec.parent.parent == sample_cache
    assert err.splitlines() == [
        f"no recording given: using the built-in sample {rec}",
        f"no temperature alpha for ff: {flags_in(NO_TEMPERATURE)}",
        "read 90000 messages, used 90000, skipped 0"]
    out = Path("reports") / "replay.parquet"
    table = pd.read_parquet(tmp_path / out)
    minutes = builtin.SAMPLE_SPECS["coldstart"]["minutes"]
    n = round(minutes * 60 * 100)
    assert len(table) == n and (table.sensor == "ff").all()
    assert "raw_e19" in table and "normalized_pdc" in table and "filtered_pdc" not in table
    sample = read_recording([rec]).sensors["ff"]
    np.testing.assert_array_equal(table.raw_e1.to_numpy(), sample.electrodes[:, 0])
    resets = int(table.offset_reset.sum())
    # an idle warm-up: no contact, an offset reset every 1.25 s (HISTORY * SKIP samples)
    assert resets == n // 125
    assert stdout.splitlines()[0].startswith(f"ff: 0 contact(s), 0 of the state machine, "
                                             f"{resets} offset reset(s) (0 of a stuck offset), "
                                             "idle pdc median ")
    assert stdout.splitlines()[-1] == f"wrote: {out}"


def test_replay_resets_a_stuck_offset_with_a_warning_unless_told_not_to(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # a press at 3..5 s (pdc +60, electrode 1 -150); after it electrodes 2 and 3 settle 20
    # counts off their old baseline: the thesis' machine stays in contact to the end
    n = 1200
    e = np.full((n, 19), 3000)
    e[300:500, 0] -= 150
    e[500:, 1] += 20
    e[500:, 2] -= 20
    pdc = np.full(n, 900)
    pdc[300:500] += 60
    rec = tmp_path / "stuck.bag"
    write_hand(rec, e, pdc, np.full(n, 1500))

    def run(*extra: str) -> tuple[dict[str, Any], str, str]:
        code, stdout, err = run_cli(["replay", str(rec), "-o", str(tmp_path / "r.csv"),
                                     "--sensor", "ff", "--stage", "raw", *extra], capsys)
        assert code == 0, err
        return (json.loads(stdout)["sensors"]["ff"] if "--json" in extra else {}), stdout, err

    ff, _, err = run("--json")
    # contact(): the press as it happens (first and last contact sample: the EMA's tail of
    # 60 / 2^5 = 1.9 counts at 5.04 s is above the 1.5 release); the state machine flags it at
    # its first push (3.24 s) and ends it with the stuck offset's reset
    assert ff["contacts_s"] == [[3.0, 5.04]]
    assert ff["auto_resets"] == 1
    at = float(ff["auto_reset_s"][0])
    assert len(ff["auto_reset_s"]) == 1
    assert 5.0 < at <= 7.5  # within 2.5 s of the release
    assert ff["state_contacts_s"] == [[3.24, round(at - 0.01, 6)]]
    warnings = [line for line in err.splitlines() if "stuck offset" in line]
    assert warnings == [f"warning: ff: stuck offset reset at {at:.3f} s (the pdc was back at rest "
                        "for 6 history pushes in a row while the electrodes stayed off their "
                        "offset; situation 5 of the thesis, which leaves it to a manual reset)"]
    thesis, _, err = run("--json", "--no-auto-reset")
    assert thesis["contacts_s"] == ff["contacts_s"]
    assert thesis["auto_resets"] == 0 and thesis["auto_reset_s"] == []
    assert thesis["state_contacts_s"] == [[3.24, 11.99]]  # to the end (situation 5)
    assert "stuck offset" not in err
    _, stdout, _ = run()
    lines = stdout.splitlines()
    assert lines[0].startswith("ff: 1 contact(s), 1 of the state machine, ")
    assert "(1 of a stuck offset)" in lines[0]
    assert lines[1:3] == ["    contact     3.000 s ..     5.040 s",
                          f"    state       3.240 s .. {at - 0.01:9.3f} s"]


def test_replay_says_which_sections_it_applied_and_the_json_has_the_notes(
        hand: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from biotac_calib.calibration import Calibration, save_calibration

    cal = tmp_path / "cal.yaml"
    minima = [-100.0] * 19
    save_calibration(Calibration()
                     .with_section("ff", "temperature", {"alpha": [0.1] * 19})
                     .with_section("ff", "electrodes", {
                         "method": "minimum", "degree": 1, "min_samples": 1,
                         "calibrated": [True] * 19, "samples": [10] * 19,
                         "residual": [None] * 19, "domain": [None] * 19, "coef": [None] * 19,
                         "minima": minima}), cal, provenance={"tool": "test"})
    code, out, err = run_cli(["replay", str(hand), "--calibration", str(cal), "-o",
                              str(tmp_path / "r.parquet"), "--json"], capsys)
    assert code == 0, err
    applied = f"{cal} applied: temperature for ff; calibration stage: ff electrodes (minimum)"
    missing = f"no temperature alpha for mf, rf, lf, th in {cal}: {flags_in(NO_TEMPERATURE)}"
    assert applied in err.splitlines() and missing in err.splitlines()
    assert json.loads(out)["notes"][:2] == [missing, applied]
    # a file with no temperature section: exactly as no file, for that stage
    bare = tmp_path / "bare.yaml"
    save_calibration(Calibration().with_section("ff", "contact", {"method": "improved"}), bare,
                     provenance={"tool": "test"})
    notes = []
    for extra in (["--calibration", str(bare)], []):
        code, out, err = run_cli(["replay", str(hand), *extra, "-o",
                                  str(tmp_path / "b.parquet"), "--json"], capsys)
        assert code == 0, err
        notes.append(json.loads(out)["notes"][0])
    assert notes[0] == notes[1] == (f"no temperature alpha for ff, mf, rf, lf, th: "
                                    f"{flags_in(NO_TEMPERATURE)}")
