"""The report's thesis figures 3.3, 3.5, 3.7, 3.16 and 3.17 draw what their result objects hold.

Inputs: a short grasp replay and a small probe sweep of the simulator (the jobs the report
runs), and a hand-made two-sensor cold start with presses (so the idle marking has something
to mark). Every figure is checked on the data of its artists, not on pixels.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from builders import cold_start
from matplotlib.collections import PolyCollection

from biotac_calib.core.errors import OptionError
from biotac_calib.core.saved_runs import save_run
from biotac_calib.core.units import tdc_celsius
from biotac_calib.estimators.contact_point import contact_points
from biotac_calib.fit.temperature_fit import CompensationTrace, TemperatureFit, fit_temperature
from biotac_calib.groundtruth.rig import load_rig
from biotac_calib.ingest.reader import read_recording
from biotac_calib.jobs.replay_job import ReplayRun, replay_job
from biotac_calib.jobs.sweep_exponent_job import SweepRun, sweep_job
from biotac_calib.options import SweepOptions
from biotac_calib.pipeline.replay import contact_intervals
from biotac_calib.plots.contact_figures import (
    CONTACTS_3D_FILES,
    contact_subset,
    contacts_3d_data,
    contacts_3d_figure,
    plot_contacts_3d,
    plot_contacts_3d_pair,
)
from biotac_calib.plots.pipeline_figures import all_pdc_figure, plot_all_pdc
from biotac_calib.plots.temperature_figures import (
    coldstart_overview_figure,
    plot_coldstart_overview,
    plot_tdc_celsius,
    tdc_celsius_figure,
)
from biotac_calib.sim import scenarios

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def replay_run(tmp_path_factory: pytest.TempPathFactory) -> ReplayRun:
    syn = scenarios.grasp(tmp_path_factory.mktemp("grasp") / "grasp.bag", seed=3, grasps=3)
    return replay_job(read_recording([syn.recording]))


@pytest.fixture(scope="module")
def sweep_run(tmp_path_factory: pytest.TempPathFactory) -> SweepRun:
    syn = scenarios.probe(tmp_path_factory.mktemp("probe") / "probe.bag", seed=3, presses=15)
    return sweep_job(read_recording([syn.recording]), load_rig(syn.rig),
                     SweepOptions(n_min=0.5, n_max=3.5, n_step=0.5))


@pytest.fixture(scope="module")
def cold_fit() -> TemperatureFit:
    """Two sensors warming up for 2 minutes, pressed at 25-28 s of every 40 s."""
    streams = [cold_start(12_000, seed=k, sensor_id=sid)[0] for k, sid in enumerate(("ff", "th"))]
    fit = fit_temperature(streams)
    traces = {s.id: CompensationTrace.of(s, fit.sensors[s.id].idle_masks[0]) for s in streams}
    return TemperatureFit(sensors=fit.sensors, time_window_ns=fit.time_window_ns, traces=traces)


def _lines(ax: plt.Axes) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float))
            for ln in ax.get_lines()]


# ------------------------------------------------------------------------------- fig. 3.3


def test_all_pdc_draws_raw_and_normalized_pdc_of_every_sensor(replay_run: ReplayRun,
                                                              tmp_path: Path) -> None:
    traces = replay_run.traces
    fig = all_pdc_figure(traces)
    raw_ax, norm_ax = fig.axes
    for ax, field in ((raw_ax, "raw_pdc"), (norm_ax, "normalized_pdc")):
        lines = _lines(ax)
        assert len(lines) == len(traces) == 5
        for (x, y), tr in zip(lines, traces.values(), strict=True):
            np.testing.assert_array_equal(x, tr.t_s)
            np.testing.assert_array_equal(y, getattr(tr, field))
    legend = raw_ax.get_legend()
    assert legend is not None
    assert [t.get_text() for t in legend.get_texts()] == list(traces)
    # one bar row per sensor with contacts, one bar per contact() interval
    bars = [c for c in norm_ax.collections if isinstance(c, PolyCollection)]
    touched = {sid: tr.contacts_s for sid, tr in traces.items() if len(tr.contacts_s)}
    assert len(touched) >= 1 and len(bars) == len(touched)
    for bar, spans in zip(bars, touched.values(), strict=True):
        starts = sorted(float(np.asarray(p.vertices)[:, 0].min()) for p in bar.get_paths())
        np.testing.assert_allclose(starts, np.sort(spans[:, 0]))
    plt.close(fig)
    # a run and its traces give the same figure
    a = plot_all_pdc(replay_run, tmp_path / "run.png")
    b = plot_all_pdc(traces, tmp_path / "traces.png")
    assert a == tmp_path / "run.png" and a.read_bytes()[:8] == PNG
    assert a.read_bytes() == b.read_bytes()
    with pytest.raises(OptionError, match="`traces`"):
        plot_all_pdc({}, tmp_path / "none.png")
    assert not (tmp_path / "none.png").exists()


# -------------------------------------------------------------------- pdc of the cold start


def test_compensation_trace_keeps_the_pdc_through_save_and_load(tmp_path: Path) -> None:
    s, _ = cold_start(45_000, presses=False)  # more than FIGURE_POINTS: thinned by 3
    fit = fit_temperature([s])
    tr = CompensationTrace.of(s, fit.sensors["ff"].idle_masks[0])
    np.testing.assert_array_equal(tr.pdc, s.pdc[::3].astype(np.float64))
    assert tr.pdc.shape == tr.tdc.shape == tr.t_s.shape
    run = TemperatureFit(sensors=fit.sensors, time_window_ns=fit.time_window_ns,
                         traces={"ff": tr})
    run.save(tmp_path / "new")
    np.testing.assert_array_equal(TemperatureFit.load(tmp_path / "new").traces["ff"].pdc, tr.pdc)
    # a run saved before the traces kept the pdc: it loads, with an empty pdc
    arrays, meta = run.to_arrays()
    del arrays["trace/ff/pdc"]
    save_run(tmp_path / "old", kind=TemperatureFit.KIND, arrays=arrays, meta=meta,
             options=run.options_data())
    old = TemperatureFit.load(tmp_path / "old")
    assert old.traces["ff"].pdc.size == 0
    np.testing.assert_array_equal(old.traces["ff"].tdc, tr.tdc)
    # ... and its overview says so instead of drawing a pdc
    fig = coldstart_overview_figure(old)
    assert fig is not None
    assert _lines(fig.axes[1]) == []
    assert any("no pdc" in t.get_text() for t in fig.axes[1].texts)
    plt.close(fig)


# ------------------------------------------------------------------------------- fig. 3.7


def test_coldstart_overview_draws_temperature_pdc_and_first_electrodes(
        cold_fit: TemperatureFit, tmp_path: Path) -> None:
    fig = coldstart_overview_figure(cold_fit)
    assert fig is not None
    top, mid, bottom = fig.axes[:3]
    traces = list(cold_fit.traces.values())
    for (x, y), tr in zip(_lines(top), traces, strict=True):
        np.testing.assert_array_equal(x, tr.t_s)
        np.testing.assert_allclose(y, tdc_celsius(tr.tdc))
    assert 30.0 < float(_lines(top)[0][1].mean()) < 50.0  # degrees C, not counts
    mid_lines = _lines(mid)
    assert len(mid_lines) == 2
    for (_, y), tr in zip(mid_lines, traces, strict=True):
        np.testing.assert_array_equal(y, tr.pdc)
    electrodes = _lines(bottom)
    assert len(electrodes) == 19
    for i, (_, y) in enumerate(electrodes):
        np.testing.assert_array_equal(y, cold_fit.traces["ff"].electrodes[:, i])
    assert top.get_shared_x_axes().joined(top, bottom)
    assert "3.7" in fig.get_suptitle()
    plt.close(fig)
    out = plot_coldstart_overview(cold_fit, tmp_path / "overview.png")
    assert out == tmp_path / "overview.png" and out.read_bytes()[:8] == PNG
    bare = TemperatureFit(sensors=cold_fit.sensors, time_window_ns=cold_fit.time_window_ns)
    assert plot_coldstart_overview(bare, tmp_path / "bare.png") is None
    assert not (tmp_path / "bare.png").exists()


# ------------------------------------------------------------------------------- fig. 3.5


def test_tdc_celsius_draws_every_sensor_and_shades_what_is_not_idle(
        cold_fit: TemperatureFit, tmp_path: Path) -> None:
    fig = tdc_celsius_figure(cold_fit)
    assert fig is not None
    (ax,) = fig.axes
    lines = _lines(ax)
    assert len(lines) == len(cold_fit.traces) == 2
    for (x, y), tr in zip(lines, cold_fit.traces.values(), strict=True):
        np.testing.assert_array_equal(x, tr.t_s)
        np.testing.assert_allclose(y, tdc_celsius(tr.tdc))
    # one shaded span per run of non-idle samples of each sensor (the three presses)
    expected = sum(len(contact_intervals(~tr.idle)) for tr in cold_fit.traces.values())
    assert expected >= 2 * 3
    # shade_spans draws each sensor's spans as one collection of bars
    assert sum(len(c.get_paths()) for c in ax.collections) == expected
    assert "3.5" in ax.get_title()
    plt.close(fig)
    out = plot_tdc_celsius(cold_fit, tmp_path / "tdc.png")
    assert out is not None and out.read_bytes()[:8] == PNG
    bare = TemperatureFit(sensors=cold_fit.sensors, time_window_ns=cold_fit.time_window_ns)
    assert plot_tdc_celsius(bare, tmp_path / "bare.png") is None
    assert not (tmp_path / "bare.png").exists()


# ------------------------------------------------------------------------ fig. 3.16 / 3.17


def test_contact_subset_is_seeded_sorted_and_capped() -> None:
    a = contact_subset(1000, 100, seed=4)
    assert a.size == 100 and np.all(np.diff(a) > 0) and a.max() < 1000
    np.testing.assert_array_equal(a, contact_subset(1000, 100, seed=4))
    assert not np.array_equal(a, contact_subset(1000, 100, seed=5))
    np.testing.assert_array_equal(contact_subset(50, 100, seed=4), np.arange(50))


@pytest.mark.parametrize("method", ["original", "improved"])
def test_contacts_3d_estimates_are_the_sweeps_at_its_best_exponent(
        sweep_run: SweepRun, method: str) -> None:
    m = sweep_run.electrodes_norm.shape[0]
    assert m > 300
    electrodes, truth, est, sel = contacts_3d_data(sweep_run, method=method, max_points=300,
                                                   seed=1)
    np.testing.assert_array_equal(sel, contact_subset(m, 300, 1))
    np.testing.assert_array_equal(truth, sweep_run.contact_mm[sel])
    best = sweep_run.result.methods[method].best_n
    np.testing.assert_array_equal(est, contact_points(sweep_run.electrodes_norm[sel], best,
                                                      method=method))  # type: ignore[arg-type]
    # the distance to the truth is the error the sweep scored at that exponent
    np.testing.assert_allclose(np.linalg.norm(est - truth, axis=1),
                               sweep_run.best_errors_mm[method][sel], atol=1e-3)
    # electrodes on the skin: 7 mm from the x axis (cylinder) or the origin (sphere)
    r = np.where(electrodes[:, 0] >= 0, np.linalg.norm(electrodes, axis=1),
                 np.hypot(electrodes[:, 1], electrodes[:, 2]))
    np.testing.assert_allclose(r, sweep_run.result.radius_mm)
    fig = contacts_3d_figure(sweep_run, method=method, max_points=300, seed=1)
    (ax,) = fig.axes
    drawn = [np.column_stack(c._offsets3d) for c in ax.collections]  # type: ignore[attr-defined]
    assert len(drawn) == 3
    np.testing.assert_allclose(drawn[0], truth)
    np.testing.assert_allclose(drawn[1], est)
    np.testing.assert_allclose(drawn[2], electrodes)
    assert ax.get_title().startswith({"original": "Fig. 3.16", "improved": "Fig. 3.17"}[method])
    plt.close(fig)


def test_contacts_3d_pair_writes_both_files_and_refuses_bad_input(
        sweep_run: SweepRun, tmp_path: Path) -> None:
    written = plot_contacts_3d_pair(sweep_run, tmp_path)
    assert written == [tmp_path / CONTACTS_3D_FILES[m] for m in ("original", "improved")]
    assert [p.name for p in written] == ["contacts_3d_original.png", "contacts_3d_improved.png"]
    assert all(p.read_bytes()[:8] == PNG for p in written)
    assert written[0].read_bytes() != written[1].read_bytes()
    with pytest.raises(OptionError, match="`method`"):
        plot_contacts_3d(sweep_run, tmp_path / "x.png", method="learned")
    with pytest.raises(OptionError, match="`max_points`"):
        plot_contacts_3d(sweep_run, tmp_path / "x.png", method="original", max_points=0)
    assert not (tmp_path / "x.png").exists()
