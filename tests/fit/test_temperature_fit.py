"""Temperature coefficients (eq. 3.6) from cold starts, and the fit-temperature / replay commands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from builders import (
    assert_error_last,
    assert_one_line_error,
    cold_start,
    run_cli,
    sha256_of,
    snapshot,
    stream_from_arrays,
    write_hand,
)
from conftest import PENN, needs_penn

from biotac_calib.calibration import Calibration, alpha_for, load_calibration, save_calibration
from biotac_calib.core.errors import FitError, UnknownSensorError
from biotac_calib.fit.temperature_fit import fit_temperature, idle_mask
from biotac_calib.ingest.recording import FINGERS
from biotac_calib.sim import builtin


def test_alpha_recovered_from_a_hand_made_cold_start_with_presses() -> None:
    s, alpha = cold_start()
    fit = fit_temperature([s])
    f = fit.sensors["ff"]
    np.testing.assert_allclose(f.alpha, alpha, atol=0.005)
    # the presses (3 s every 40 s) and a guard around them are not idle
    assert 0.75 * len(s) < f.n_idle < 0.93 * len(s)
    assert not f.idle_masks[0][2500:2800].any()
    # residual: electrode noise 0.6 counts and rounding (1/12 count^2) and tdc noise * alpha
    expected = np.sqrt(0.6**2 + 1 / 12 + (0.5 * alpha) ** 2)
    np.testing.assert_allclose(f.residual_counts, expected, rtol=0.1)
    # R^2: the share of the idle variance that tdc explains, alpha^2 var(tdc) over the total
    tdc = s.tdc[f.idle_masks[0]].astype(float)
    signal = alpha**2 * tdc.var()
    np.testing.assert_allclose(f.r2, signal / (signal + expected**2), atol=0.005)
    # 400 * (1 - exp(-300 / 200)) = 311 counts of warm-up in 5 minutes
    assert 305 < f.tdc_range_counts < 320
    assert np.all(f.drift_before_counts > 0.9 * alpha * 311) and np.all(f.drift_after_counts < 1)
    assert fit.time_window_ns == (int(s.t_ns[0]), int(s.t_ns[-1]))


def test_alpha_of_three_samples_solved_on_paper() -> None:
    # Three idle samples (no checkpoint of the state machine yet: all idle), tdc 1000, 1010, 1050.
    # mean tdc 1020, centred x = (-20, -10, 30), sum x^2 = 400 + 100 + 900 = 1400.
    # E1 = 2000, 2010, 2020: mean 2010, centred y = (-10, 0, 10);
    #   sum x*y = 200 + 0 + 300 = 500, alpha = 500 / 1400 = 5/14;
    #   residuals y - 5/14 x = (-10 + 100/14, 50/14, 10 - 150/14) = (-40, 50, -10) / 14,
    #   sum of squares (1600 + 2500 + 100) / 196 = 150/7, RMS = sqrt(150/7 / 3) = sqrt(50/7);
    #   sum y^2 = 200, R^2 = 1 - (150/7) / 200 = 1 - 3/28 = 25/28.
    # E3 = 3000, 2990, 2950: centred y = (20, 10, -30) = -x, so alpha = -1, residual 0, R^2 = 1.
    # E2 (and the rest) constant: alpha 0, residual 0, R^2 undefined (NaN).
    tdc = np.array([1000, 1010, 1050])
    e = np.full((3, 19), 3000)
    e[:, 0] = [2000, 2010, 2020]
    e[:, 2] = [3000, 2990, 2950]
    f = fit_temperature([stream_from_arrays(e, np.full(3, 900), tdc)]).sensors["ff"]
    assert f.n_idle == 3 and f.tdc_range_counts == 50.0
    np.testing.assert_allclose(f.alpha[:3], [5 / 14, 0.0, -1.0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(f.residual_counts[:3], [np.sqrt(50 / 7), 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(f.r2[[0, 2]], [25 / 28, 1.0], rtol=1e-12)
    assert np.isnan(f.r2[1]) and np.isnan(f.r2[3:]).all()


def test_a_warm_up_not_linear_in_tdc_shows_its_misfit() -> None:
    # eq. 3.6 assumes e linear in tdc; here E1..E10 also bend with ((tdc - 1380) / 100)^2
    # (2 .. 20 counts per unit). The fit cannot follow the bend: it must say so in the residual,
    # R^2 and the drift left, while E11..E19 (linear) stay at the noise.
    rng = np.random.default_rng(4)
    n = 30_000
    t = np.arange(n) / 100.0
    x = 1180.0 + 400.0 * (1.0 - np.exp(-t / 200.0))
    alpha = rng.uniform(0.05, 0.6, 19)
    bend = np.zeros(19)
    bend[:10] = np.linspace(2.0, 20.0, 10)
    q = ((x - 1380.0) / 100.0) ** 2
    e = (rng.uniform(2300, 2900, 19) + np.multiply.outer(x, alpha) + np.multiply.outer(q, bend)
         + rng.normal(0, 0.6, (n, 19)))
    s = stream_from_arrays(e, 1500.0 + rng.normal(0, 0.45, n), x + rng.normal(0, 0.5, n))
    f = fit_temperature([s]).sensors["ff"]
    assert f.n_idle == n  # no contact: every sample is fitted
    # what least squares on [1, tdc] leaves of q, worked out on the noise-free tdc
    X = np.column_stack([np.ones(n), x])
    coef, *_ = np.linalg.lstsq(X, q, rcond=None)
    misfit = q - X @ coef
    # the slope absorbs the linear part of the bend (coef[1] per unit of bend), no more
    np.testing.assert_allclose(f.alpha, alpha + bend * coef[1], atol=1e-3)
    # residual: the bend's misfit (0.705 counts RMS per unit) on top of the noise of the
    # first test (electrode 0.6, rounding, tdc noise times alpha); measured within 2.5 %
    noise2 = 0.6**2 + 1 / 12 + (0.5 * alpha) ** 2
    expected = np.sqrt((bend * np.sqrt(np.mean(misfit**2))) ** 2 + noise2)
    np.testing.assert_allclose(f.residual_counts, expected, rtol=0.04)
    assert np.all(f.residual_counts[:10] > 2.0 * f.residual_counts[10:].max())
    # drift left: the peak-to-peak of the misfit's 1 s means (2.87 counts per unit); measured
    # within 2.5 %; the linear electrodes keep under 1 count
    means = misfit.reshape(-1, 100).mean(axis=1)
    np.testing.assert_allclose(f.drift_after_counts[:10], bend[:10] * np.ptp(means), rtol=0.04)
    assert np.all(f.drift_after_counts[10:] < 1.0)
    # R^2 is what the residual says of the electrode's variance
    var = s.electrodes.astype(float).var(axis=0)
    np.testing.assert_allclose(f.r2, 1.0 - f.residual_counts**2 / var, rtol=1e-9)
    assert f.r2[:10].min() < 0.2 and f.r2[10:].min() > 0.99


def test_streams_of_one_sensor_are_fitted_together_with_their_own_intercepts() -> None:
    a, alpha = cold_start(12_000, seed=1, presses=False, tdc_span=200)
    b, _ = cold_start(12_000, seed=1, presses=False, tdc_span=200, offset=-180.0)
    fit = fit_temperature([a, b])
    np.testing.assert_allclose(fit.sensors["ff"].alpha, alpha, atol=0.01)
    assert fit.sensors["ff"].n_samples == 24_000 and len(fit.sensors["ff"].idle_masks) == 2
    # one stream with a different electrode count is refused
    c = stream_from_arrays(np.zeros((10, 24)), np.zeros(10), np.arange(10))
    with pytest.raises(FitError, match="electrode count"):
        fit_temperature([a, c])


def test_idle_mask_guards_contacts() -> None:
    s, _ = cold_start(6000, presses=True)
    m = idle_mask(s)
    # press 25..28 s: samples 2500..2800 and 125 samples on both sides are not idle
    assert not m[2400:2900].any()
    assert m[:2300].all() and m[3100:].all()
    assert idle_mask(s, guard_samples=0)[2350:2450].all()


def test_single_sample_constant_tdc_small_range_no_idle_are_refused() -> None:
    one = stream_from_arrays(np.full((1, 19), 3000), [900], [1500])
    with pytest.raises(FitError, match="only 1 sample"):
        fit_temperature([one])
    n = 3000
    flat = stream_from_arrays(np.full((n, 19), 3000), np.full(n, 900), np.full(n, 1500))
    with pytest.raises(FitError, match=r"tdc is constant \(1500 counts\)"):
        fit_temperature([flat])
    ramp_tdc = np.linspace(1500, 1520, n)
    small = stream_from_arrays(3000 + np.multiply.outer(ramp_tdc, np.full(19, 0.3)),
                               np.full(n, 900), ramp_tdc)
    with pytest.raises(FitError, match="only 20 counts"):
        fit_temperature([small])
    assert fit_temperature([small], min_tdc_range=10).sensors["ff"].tdc_range_counts >= 10
    ramp = stream_from_arrays(np.full((n, 19), 3000), 900 + np.arange(n), 1200 + np.arange(n) / 10)
    with pytest.raises(FitError, match="no idle samples"):
        fit_temperature([ramp])
    with pytest.raises(UnknownSensorError, match=r"no sensor mf in the input \(sensors: ff\)"):
        fit_temperature([small], sensors=["mf"])
    with pytest.raises(FitError, match="no BioTac sensor"):
        fit_temperature([])


# ----------------------------------------------------------------- recordings and the CLI




@pytest.mark.parametrize("fmt", ["bag", "mcap"])
def test_fit_temperature_on_synth_coldstart_matches_the_truth(
    tmp_path: Path, fmt: str, capsys: pytest.CaptureFixture[str],
) -> None:
    rec = tmp_path / f"cold.{fmt}"
    code, _, err = run_cli(["synth", "coldstart", "-o", str(rec), "--minutes", "3", "--seed", "5"],
                       capsys)
    assert code == 0, err
    truth = yaml.safe_load((tmp_path / "cold.truth.yaml").read_text())
    out = tmp_path / "calibration.yaml"
    lab = tmp_path / "lab"
    code, stdout, err = run_cli(["fit-temperature", str(rec), "-o", str(out), "--json",
                             "--export-lab", str(lab)], capsys)
    assert code == 0, err
    data = json.loads(stdout)
    assert sorted(data["sensors"]) == sorted(FINGERS)
    cal = load_calibration(out)
    rows = np.asarray(yaml.safe_load((lab / "temperature_calibration.yaml").read_text())
                      ["temperature_calibration"])
    for k, sid in enumerate(FINGERS):
        true_alpha = np.asarray(truth["sensors"][sid]["alpha"])
        np.testing.assert_allclose(data["sensors"][sid]["alpha"], true_alpha, atol=0.01)
        fitted = alpha_for(cal, sid)
        assert fitted is not None, sid
        np.testing.assert_allclose(fitted, data["sensors"][sid]["alpha"], rtol=1e-8)
        np.testing.assert_allclose(rows[k], true_alpha, atol=0.01)
        assert len(data["sensors"][sid]["residual_counts"]) == 19
        assert max(data["sensors"][sid]["residual_counts"]) < 1.5
    prov = cal.provenance
    # the whole command line as given to main(), every resolved option (defaults included)
    # and every file read, with its size and sha256
    assert prov["command_line"] == ["biotac-calib", "fit-temperature", str(rec), "-o", str(out),
                                    "--json", "--export-lab", str(lab)]
    assert prov["options"] == {"sensors": None, "min_tdc_range": 30.0, "guard_samples": None,
                               "input": {"msg_dirs": [], "time_source": "header",
                                         "tactile_topics": [], "wrench_topic": None,
                                         "tag_topic": None}}
    assert prov["inputs"] == [{"name": rec.name, "size": rec.stat().st_size,
                               "sha256": sha256_of(rec)}]
    stamps = [truth["recording_start_t_ns"], truth["recording_start_t_ns"] + 179_990_000_000]
    assert prov["time_window_ns"] == stamps  # 3 minutes at 100 Hz: first and last sample


def test_fit_temperature_keeps_other_sections_and_plots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str],
) -> None:
    s, alpha = cold_start(6000, presses=False)
    rec = tmp_path / "hand.bag"
    write_hand(rec, s.electrodes, s.pdc, s.tdc)
    out = tmp_path / "calibration.yaml"
    contact = {"method": "improved", "exponent": 1.1, "radius_mm": 7.0}
    save_calibration(Calibration().with_section("ff", "contact", contact), out,
                     provenance={"command_line": ["sweep"]})
    code, stdout, err = run_cli(["fit-temperature", str(rec), "-o", str(out), "--sensor", "ff",
                             "--sensor", "th", "--plot", str(tmp_path / "plots")], capsys)
    assert code == 0, err
    assert stdout.startswith("ff: alpha ") and "\nth: alpha " in stdout
    cal = load_calibration(out)
    assert cal.provenance["command_line"] == [
        "biotac-calib", "fit-temperature", str(rec), "-o", str(out), "--sensor", "ff", "--sensor",
        "th", "--plot", str(tmp_path / "plots")]
    assert {k: v for k, v in cal.provenance["options"].items() if k != "input"} == {
        "sensors": ["ff", "th"], "min_tdc_range": 30.0, "guard_samples": None}
    assert cal.sensors["ff"]["contact"] == contact
    ff_alpha = alpha_for(cal, "ff")
    assert ff_alpha is not None
    np.testing.assert_allclose(ff_alpha, alpha, atol=0.01)
    assert alpha_for(cal, "mf") is None
    assert cal.provenance["history"][0]["command_line"] == ["sweep"]
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "alpha_layout.png", "compensation_ff.png", "compensation_th.png", "options.yaml",
        "results.npz"]


@pytest.mark.parametrize(("case", "match"), [
    ("single", "only 1 sample"),
    ("constant", "tdc is constant"),
    ("no_idle", "no idle samples"),
])
def test_fit_temperature_bad_recordings_exit_1_without_output(
    tmp_path: Path, case: str, match: str, capsys: pytest.CaptureFixture[str],
) -> None:
    n = 1 if case == "single" else 400
    e = np.full((n, 19), 3000)
    pdc = np.full(n, 900) if case != "no_idle" else 900 + 5 * np.arange(n)  # in 0..4095
    tdc = np.full(n, 1500) if case != "no_idle" else 1500 + np.arange(n)
    rec = tmp_path / "bad.bag"
    write_hand(rec, e, pdc, tdc)
    out = tmp_path / "out" / "calibration.yaml"
    code, stdout, err = run_cli(["fit-temperature", str(rec), "-o", str(out), "--export-lab",
                             str(tmp_path / "lab")], capsys)
    assert code == 1 and stdout == ""
    assert_one_line_error(err)
    assert match in err
    assert not out.exists() and not (tmp_path / "lab").exists()


def test_fit_temperature_refuses_a_foreign_output_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "calibration.yaml"
    out.write_text("temperature_calibration: [[0.0]]\n")
    code, _, err = run_cli(["fit-temperature", str(tmp_path / "missing.bag"), "-o", str(out)], capsys)
    assert code == 1
    assert_one_line_error(err)
    assert "format" in err
    assert out.read_text() == "temperature_calibration: [[0.0]]\n"


@pytest.mark.parametrize("late", ["export_lab", "plot"])
def test_fit_temperature_late_failure_leaves_the_outputs_as_they_were(
    late: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    s, _ = cold_start(6000, presses=False)
    rec = tmp_path / "hand.bag"
    write_hand(rec, s.electrodes, s.pdc, s.tdc)
    out = tmp_path / "out" / "calibration.yaml"
    save_calibration(Calibration().with_section("ff", "contact", {"method": "improved"}), out,
                     provenance={"command_line": ["sweep"]})
    (tmp_path / "plots").mkdir()
    (tmp_path / "plots" / "keep.txt").write_text("mine\n")
    before = snapshot(tmp_path)

    def fail(*args: object, **kwargs: object) -> None:
        raise FitError(f"{late} failed (forced)")

    import biotac_calib.calibration
    import biotac_calib.plots.temperature_figures

    if late == "export_lab":
        monkeypatch.setattr(biotac_calib.calibration, "export_lab_temperature", fail)
    else:
        monkeypatch.setattr(biotac_calib.plots.temperature_figures, "plot_temperature_fit", fail)
    code, stdout, err = run_cli(["fit-temperature", str(rec), "-o", str(out), "--sensor", "ff",
                                 "--export-lab", str(tmp_path / "lab"),
                                 "--plot", str(tmp_path / "plots")], capsys)
    assert code == 1 and stdout == ""
    assert_error_last(err)
    assert f"{late} failed (forced)" in err
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize(("args", "match"), [
    (["--min-tdc-range", "nan"], "--min-tdc-range must be a finite number > 0, not nan"),
    (["--min-tdc-range", "0"], "--min-tdc-range must be a finite number > 0"),
    (["--sensor", "ff", "--sensor", "zz"],
     "no BioTac sensor 'zz' in the recording (sensors: ff, mf, rf, lf, th)"),
    (["-o", "{tmp}/dir"], "-o {tmp}/dir is a folder; give the file to write, e.g. -o "
                          "{tmp}/dir/calibration.yaml"),
    (["--export-lab", "{tmp}/hand.bag"], "--export-lab {tmp}/hand.bag is the input"),
    (["--plot", "{tmp}/hand.bag/plots"], "--plot {tmp}/hand.bag/plots: {tmp}/hand.bag is a file"),
])
def test_fit_temperature_usage_errors_exit_2_without_output(
    args: list[str], match: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
) -> None:
    s, _ = cold_start(3000, presses=False)
    rec = tmp_path / "hand.bag"
    write_hand(rec, s.electrodes, s.pdc, s.tdc)
    (tmp_path / "dir").mkdir()
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    if "-o" not in args:
        args += ["-o", str(tmp_path / "calibration.yaml")]
    before = snapshot(tmp_path)
    code, stdout, err = run_cli(["fit-temperature", str(rec), *args], capsys)
    assert code == 2 and stdout == ""
    assert_error_last(err)
    assert match.replace("{tmp}", str(tmp_path)) in err
    assert snapshot(tmp_path) == before


def test_replay_writes_stages_and_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    s, alpha = cold_start(3000, presses=True)
    rec = tmp_path / "hand.mcap"
    write_hand(rec, s.electrodes, s.pdc, s.tdc, fmt="mcap")
    cal = tmp_path / "calibration.yaml"
    save_calibration(Calibration().with_section("ff", "temperature", {"alpha": alpha}), cal,
                     provenance={})
    out = tmp_path / "replay.csv"
    code, stdout, err = run_cli(["replay", str(rec), "--calibration", str(cal), "-o", str(out),
                             "--json", "--sensor", "ff", "--sensor", "mf",
                             "--stage", "raw", "--stage", "normalized",
                             "--plot", str(tmp_path / "plots")], capsys)
    assert code == 0, err
    assert "no temperature alpha for mf" in err
    data = json.loads(stdout)
    assert sorted(data["sensors"]) == ["ff", "mf"]
    ff = data["sensors"]["ff"]
    # the press 25..28 s
    assert len(ff["state_contacts_s"]) == 1
    start, end = ff["state_contacts_s"][0]
    assert 25.0 <= start <= 25.3 and 28.0 <= end <= 30.5
    assert ff["offset_resets"] > 10 and abs(ff["idle_pdc_median"]) < 1.0
    import pandas as pd

    table = pd.read_csv(out)
    assert list(table.columns[:5]) == ["sensor", "t_ns", "t_s", "contact", "offset_reset"]
    assert "raw_e19" in table and "normalized_pdc" in table and "filtered_pdc" not in table
    assert len(table) == 2 * 3000
    ff_rows = table[table.sensor == "ff"]
    np.testing.assert_array_equal(ff_rows.raw_e1.to_numpy(), s.electrodes[:, 0])
    assert ff_rows.offset_reset.sum() == ff["offset_resets"]
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "options.yaml", "replay_ff.png", "replay_mf.png", "results.npz"]


def test_replay_usage_and_calibration_errors(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    s, _ = cold_start(300, presses=False)
    rec = tmp_path / "hand.bag"
    write_hand(rec, s.electrodes, s.pdc, s.tdc)
    code, _, err = run_cli(["replay", str(rec), "-o", str(tmp_path / "x.txt")], capsys)
    assert code == 2 and ".parquet, .csv or .mcap" in err
    code, _, err = run_cli(["replay", str(rec), "-o", str(tmp_path / "x.csv"), "--stage", "bogus"],
                       capsys)
    assert code == 2 and "unknown --stage bogus" in err
    other = tmp_path / "other.yaml"
    save_calibration(Calibration().with_section("bt1", "temperature", {"alpha": [0.1] * 19}),
                     other, provenance={})
    out = tmp_path / "replay.parquet"
    code, stdout, err = run_cli(["replay", str(rec), "--calibration", str(other), "-o", str(out)],
                            capsys)
    assert code == 1 and stdout == ""
    assert_one_line_error(err)
    assert "sensors bt1, but the recording has ff, mf, rf, lf, th" in err
    assert not out.exists()


def test_replay_manual_reset_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    n = 1000
    e = np.full((n, 19), 3000)
    e[300:, 0] = 3040  # after 3 s electrode 1 stays 40 counts up: stuck in contact
    pdc = np.full(n, 900)
    rec = tmp_path / "hand.bag"
    write_hand(rec, e, pdc, np.full(n, 1500))
    out = tmp_path / "r.parquet"
    # the thesis' machine (no automatic reset of the stuck offset)
    code, stdout, _ = run_cli(["replay", str(rec), "-o", str(out), "--json", "--sensor", "ff",
                               "--no-auto-reset"], capsys)
    assert code == 0
    assert json.loads(stdout)["sensors"]["ff"]["state_contacts_s"][-1][1] == pytest.approx(9.99)
    code, stdout, _ = run_cli(["replay", str(rec), "-o", str(out), "--json", "--sensor", "ff",
                               "--no-auto-reset", "--reset-at", "5"], capsys)
    contacts = json.loads(stdout)["sensors"]["ff"]["state_contacts_s"]
    assert len(contacts) == 1 and contacts[0][1] < 5.0


@needs_penn
def test_replay_cli_on_a_real_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "metal.parquet"
    code, stdout, err = run_cli(["replay", str(PENN / "metal_bar_01"), "-o", str(out), "--json"],
                            capsys)
    assert code == 0, err
    data = json.loads(stdout)
    assert sorted(data["sensors"]) == ["bt1", "bt2"]
    for s in data["sensors"].values():
        assert len(s["state_contacts_s"]) >= 2 and abs(s["idle_pdc_median"]) < 1.0
    import pandas as pd

    assert len(pd.read_parquet(out)) == 2 * 4259


def test_fit_temperature_default_is_the_builtin_cold_start(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
    sample_cache: Path,
) -> None:
    monkeypatch.chdir(tmp_path)
    code, stdout, err = run_cli(["fit-temperature", "--json", "--sensor", "ff"], capsys)
    assert code == 0, err
    rec, _, truth_path = builtin.sample_paths("coldstart")
    assert rec.parent.parent == sample_cache  # the session's cache, never ~/.cache
    assert f"no recording given: using the built-in sample {rec}" in err
    truth = yaml.safe_load(truth_path.read_text())
    alpha = json.loads(stdout)["sensors"]["ff"]["alpha"]
    np.testing.assert_allclose(alpha, truth["sensors"]["ff"]["alpha"], atol=0.01)
    cal = load_calibration(tmp_path / "calibration.yaml")  # the default -o, in the cwd
    assert cal.provenance["inputs"] == [{"name": rec.name, "size": rec.stat().st_size,
                                         "sha256": sha256_of(rec)}]
    assert cal.provenance["command_line"] == ["biotac-calib", "fit-temperature", "--json",
                                              "--sensor", "ff"]


def test_several_cold_starts_of_one_hand_are_fitted_together(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``fit-temperature --each A B`` (or their folder) is one fit over both cold starts, an
    intercept each: the library's joint fit, near the generator's alpha, both inputs named."""
    from builders import run_cli

    from biotac_calib.fit.temperature_fit import fit_temperature_job
    from biotac_calib.ingest.reader import read_recording
    from biotac_calib.sim import scenarios

    folder = tmp_path / "colds"
    folder.mkdir()
    a = scenarios.coldstart(folder / "a.bag", seed=6, minutes=3.0)
    scenarios.coldstart(folder / "b.mcap", fmt="mcap", seed=6, minutes=1.5)
    outs: list[Calibration] = []
    for argv in (["--each", str(folder / "a.bag"), str(folder / "b.mcap")], [str(folder)]):
        out = tmp_path / f"cal{len(outs)}.yaml"
        code, _, err = run_cli(["fit-temperature", *argv, "-o", str(out)], capsys)
        assert code == 0, err
        assert "2 cold starts fitted together" in err
        outs.append(load_calibration(out))
    assert outs[0].sensors == outs[1].sensors
    assert [i["name"] for i in outs[0].provenance["inputs"]] == ["a.bag", "b.mcap"]
    joint = fit_temperature_job([read_recording([folder / "a.bag"]),
                                 read_recording([folder / "b.mcap"])])
    alpha = alpha_for(outs[0], "ff")
    assert alpha is not None
    np.testing.assert_allclose(np.asarray(alpha), np.asarray(joint.sensors["ff"].alpha),
                               rtol=1e-6)
    truth = yaml.safe_load(a.truth.read_text())["sensors"]["ff"]["alpha"]
    np.testing.assert_allclose(joint.sensors["ff"].alpha, truth, atol=0.02)
    # the joint fit holds both recordings' idle samples
    assert joint.sensors["ff"].n_idle > fit_temperature_job(
        read_recording([folder / "a.bag"])).sensors["ff"].n_idle
