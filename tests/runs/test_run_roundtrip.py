"""Every result object saves into a run folder, loads back, and redraws the same figures from
the loaded object alone (the PNG bytes are compared: Agg output is deterministic, so equal
bytes mean equal data series)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biotac_calib import api as jobs
from biotac_calib.core.errors import OptionError, RecordingError
from biotac_calib.core.saved_runs import load_run
from biotac_calib.groundtruth import load_rig
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.recording import Recording
from biotac_calib.options import options_dict
from biotac_calib.sim.scenarios import coldstart, probe

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)


@pytest.fixture(scope="module")
def sessions(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("sessions")
    # one sensor, two minutes: the figures are what is compared, and each costs seconds to draw
    cold = coldstart(root / "cold.bag", fmt="bag", minutes=2.0, seed=3,
                     unplugged=("mf", "rf", "lf", "th"))
    pr = probe(root / "probe.bag", fmt="bag", presses=24, seed=3)
    return {"cold": cold.recording, "probe": pr.recording, "rig": pr.rig}


@pytest.fixture(scope="module")
def cold(sessions: dict[str, Path]) -> Recording:
    return read_recording([sessions["cold"]])


@pytest.fixture(scope="module")
def probe_rec(sessions: dict[str, Path]) -> Recording:
    return read_recording([sessions["probe"]])


def _pngs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.png"))}


def test_temperature_fit_round_trip_redraws_the_same_figures(cold: Recording, tmp_path: Path) -> None:
    from biotac_calib.plots.temperature_figures import plot_temperature_fit

    opts = jobs.TemperatureOptions(min_tdc_range=20.0)
    fit = jobs.fit_temperature_job(cold, opts)
    fit.save(tmp_path / "run")
    again = jobs.TemperatureFit.load(tmp_path / "run")
    assert again.options == opts
    assert list(again.sensors) == list(fit.sensors)
    for sid, f in fit.sensors.items():
        np.testing.assert_array_equal(again.sensors[sid].alpha, f.alpha)
        np.testing.assert_array_equal(again.sensors[sid].drift_after_counts, f.drift_after_counts)
        assert again.sensors[sid].n_idle == f.n_idle
    plot_temperature_fit(fit, tmp_path / "a")
    plot_temperature_fit(again, tmp_path / "b")
    first, second = _pngs(tmp_path / "a"), _pngs(tmp_path / "b")
    assert sorted(first) == ["alpha_layout.png", *sorted(f"compensation_{s}.png" for s in fit.sensors)]
    assert first == second


def test_sweep_run_round_trip_redraws_the_same_figures(probe_rec: Recording, sessions: dict[str, Path],
                                                       tmp_path: Path) -> None:
    opts = jobs.SweepOptions(n_step=0.25, folds=3, seed=1)
    run = jobs.sweep_job(probe_rec, load_rig(sessions["rig"]), opts)
    written = jobs.write_sweep_outputs(run, tmp_path / "a", plots=tmp_path / "a")
    assert {p.name for p in written.files} >= {"sweep.csv", "presses.csv", "results.npz",
                                                "options.yaml", "error_vs_exponent.png"}
    again = jobs.SweepRun.load(tmp_path / "a")
    assert again.options == opts and again.truth is None
    assert again.result.winner == run.result.winner
    for name, m in run.result.methods.items():
        np.testing.assert_array_equal(again.result.methods[name].mean_mm, m.mean_mm)
        assert again.result.methods[name].heldout_mean_mm == m.heldout_mean_mm
        assert again.result.methods[name].fold_best_n == m.fold_best_n
    assert again.presses_csv == run.presses_csv and again.counts == run.counts
    jobs.write_sweep_outputs(again, tmp_path / "b", plots=tmp_path / "b")
    for name in ("sweep.csv", "presses.csv", "results.npz", "options.yaml"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert _pngs(tmp_path / "a") == _pngs(tmp_path / "b")


def test_replay_run_round_trip_redraws_the_same_figures(cold: Recording, tmp_path: Path) -> None:
    opts = jobs.ReplayOptions(sensors=("ff",), stages=("raw", "normalized"), reset_at_s=(5.0,))
    run = jobs.replay_job(cold, opts)
    jobs.write_replay_outputs(run, plots=tmp_path / "a")
    again = jobs.ReplayRun.load(tmp_path / "a")
    assert again.options == opts and again.summary == run.summary and not again.results
    jobs.write_replay_outputs(again, plots=tmp_path / "b")
    assert sorted(_pngs(tmp_path / "a")) == ["replay_ff.png"]
    assert _pngs(tmp_path / "a") == _pngs(tmp_path / "b")
    # the trace keeps the full-resolution resets: the manual one at 5 s is among them
    assert np.any(np.abs(again.traces["ff"].reset_t_s - 5.0) < 0.011)


def test_options_yaml_holds_every_resolved_default(probe_rec: Recording, sessions: dict[str, Path],
                                                   tmp_path: Path) -> None:
    run = jobs.sweep_job(probe_rec, load_rig(sessions["rig"]), jobs.SweepOptions(n_step=0.5))
    run.save(tmp_path)
    _, meta, options = load_run(tmp_path, kind="sweep")
    assert options == options_dict(jobs.SweepOptions(n_step=0.5))
    assert options["min_force_n"] == 0.3 and options["folds"] == 5  # defaults, not only n_step
    assert meta["kind"] == "sweep"


def test_a_run_of_another_kind_or_a_missing_folder_is_refused(cold: Recording, tmp_path: Path) -> None:
    jobs.replay_job(cold, jobs.ReplayOptions(sensors=("ff",))).save(tmp_path / "replay")
    with pytest.raises(RecordingError, match="holds a 'replay' run, not 'sweep'"):
        jobs.SweepRun.load(tmp_path / "replay")
    with pytest.raises(RecordingError, match="does not exist"):
        jobs.ReplayRun.load(tmp_path / "nowhere")


def test_save_is_byte_identical_for_the_same_result(cold: Recording, tmp_path: Path) -> None:
    run = jobs.replay_job(cold, jobs.ReplayOptions(sensors=("ff",)))
    run.save(tmp_path / "a")
    run.save(tmp_path / "b")
    for name in ("results.npz", "options.yaml"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


@pytest.mark.parametrize(("make", "parameter"), [
    (lambda: jobs.SweepOptions(n_min=0.1, n_max=1e9, n_step=0.1), "n_max"),
    (lambda: jobs.SweepOptions(n_min=0.1, n_max=900.0, n_step=0.01), "n_step"),
    (lambda: jobs.SweepOptions(min_force_n=float("nan")), "min_force_n"),
    (lambda: jobs.SweepOptions(folds=1), "folds"),
    (lambda: jobs.SweepOptions(n_min=2.0, n_max=1.0), "n_max"),
    (lambda: jobs.TemperatureOptions(min_tdc_range=0.0), "min_tdc_range"),
    (lambda: jobs.ReplayOptions(reset_at_s=(float("inf"),)), "reset_at_s"),
    (lambda: jobs.ReplayOptions(pdc_threshold=-1.0), "pdc_threshold"),
    (lambda: jobs.ReportOptions(min_force_n=-0.1), "min_force_n"),
    (lambda: jobs.CameraTagOptions(camera_info_topic="/cam/info"), "tag_size_m"),
])
def test_options_refuse_bad_values_naming_the_parameter(make: object, parameter: str) -> None:
    with pytest.raises(OptionError) as info:
        make()  # type: ignore[operator]
    assert info.value.parameter == parameter
    assert f"`{parameter}`" in str(info.value) and "--" not in str(info.value)
