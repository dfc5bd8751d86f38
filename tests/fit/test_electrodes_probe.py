"""The electrode calibration on a synthetic probe session, held to the generator's truth
(docs/model.md) and to the thesis' fig. 3.23: the minima are the electrodes' peak drops, the
transfer functions grow with the drop, the four methods compare in one table with finite
in-sample and held-out errors, and a run saves, loads and redraws the same figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from builders import electrodes_probe

from biotac_calib.core.errors import UsageError
from biotac_calib.fit.electrode_fit import (
    COMPARED_METHODS,
    electrode_method_comparison,
    fit_electrodes,
    fit_targets,
)
from biotac_calib.fit.probe_samples import ProbeSamples, probe_samples
from biotac_calib.groundtruth import Rig, load_rig
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.recording import Recording
from biotac_calib.jobs.fit_electrodes_job import ElectrodeRun, fit_electrodes_job
from biotac_calib.options import ElectrodeOptions
from biotac_calib.outputs.electrodes_outputs import write_electrode_outputs
from biotac_calib.plots.electrode_figures import plot_electrode_method_comparison
from biotac_calib.sim.model import electrode_pattern

GRID = np.round(np.arange(0.3, 2.41, 0.3), 6)
"""A coarse exponent grid (the thesis' best n lie in 0.5 .. 2.4): keeps the comparison fast."""


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> tuple[Recording, Rig, dict]:
    path, rig, truth = electrodes_probe(tmp_path_factory.getbasetemp())
    return read_recording([path]), load_rig(rig), yaml.safe_load(truth.read_text())


@pytest.fixture(scope="module")
def samples(session: tuple[Recording, Rig, dict]) -> ProbeSamples:
    rec, rig, _ = session
    return probe_samples(rec, rig, sensor_id="ff", min_force_n=0.1)


def test_minima_are_the_generators_peak_drops(session: tuple[Recording, Rig, dict]) -> None:
    rec, rig, truth = session
    run = fit_electrodes_job(rec, None, ElectrodeOptions(method="minimum"))
    fit = run.fit
    assert fit.calibrated.all() and run.minima_samples > 0 and run.assigned.size == 0
    # The generator's deepest drop of each electrode: s_i k sat(F) P_i(contact) over the presses
    # (docs/model.md), at the true sensitive centres. The skin's 400 ms creep keeps the
    # recorded minima a little short of it (the holds last 0.2-1.2 s).
    ff = truth["sensors"]["ff"]
    presses = [p for p in truth["presses"] if p["sensor"] == "ff"]
    contact = np.array([p["contact_mm"] for p in presses])
    scale = np.array([p["press_gain"] * (1 - np.exp(-p["force_peak_n"]
                                                     / truth["model"]["force_scale_n"]))
                      for p in presses])
    pattern = electrode_pattern(contact, np.array(ff["electrode_centre_mm"]))
    deepest = (np.array(ff["sensitivity"]) * scale[:, None] * pattern).min(axis=0)
    ratio = fit.minima / deepest
    assert np.all((ratio > 0.92) & (ratio < 1.01)), np.round(ratio, 3)
    # a rig changes nothing for this method: the minima come from the replay's contacts
    with_rig = fit_electrodes_job(rec, rig, ElectrodeOptions(method="minimum"))
    np.testing.assert_array_equal(with_rig.fit.minima, fit.minima)
    assert with_rig.assigned.size > 0


def test_transfer_functions_grow_with_the_drop(samples: ProbeSamples) -> None:
    fit = fit_electrodes(samples, method="absolute")
    assert fit.calibrated.all()
    assert fit.samples.sum() <= len(samples) and fit.samples.min() >= 50
    # the generator's drop saturates with force but never shrinks: a deeper drop means more
    # force, so each transfer function ends higher at its deepest value than at its shallowest
    for i in range(19):
        p = fit.transfer(i)
        assert p is not None
        lo, hi = fit.domain[i]
        assert lo < hi < 0
        assert p(lo) > p(hi) + 0.5, i + 1
    # partial forces never exceed the measured force, and a residual is below the force spread
    part = fit_targets(samples, method="partial")
    assert np.all(part <= samples.normal_force_n + 1e-12) and np.all(part >= 0)
    spread = float(np.std(samples.normal_force_n))
    assert np.all(fit.residual_n < spread)


def test_the_four_methods_compare_in_one_table(samples: ProbeSamples, tmp_path: Path) -> None:
    comp = electrode_method_comparison(samples, exponents=GRID, folds=3, seed=0)
    table = comp.table
    assert list(table) == list(COMPARED_METHODS) == ["none", "absolute", "partial", "minimum"]
    assert comp.folds == 3 and comp.samples > 0.9 * len(samples)
    for name, row in table.items():
        assert set(row) == {"best_n", "mean_error_mm", "heldout_mean_error_mm"}
        held = row["heldout_mean_error_mm"]
        assert row["best_n"] in GRID
        assert held is not None and np.isfinite(held) and np.isfinite(row["mean_error_mm"])
        # each at its own best n, around the thesis' 2 mm; fitting on the scored presses
        # flatters little (whole presses held out)
        assert 1.0 < row["mean_error_mm"] < 3.0, name
        assert abs(held - row["mean_error_mm"]) < 0.3, name
        assert comp.errors_mm[name].shape == (comp.samples,)
    # thesis 3.4.5: the minimum normalization "is almost the same" as no calibration
    assert abs(table["minimum"]["mean_error_mm"] - table["none"]["mean_error_mm"]) < 0.3
    two = {k: comp.errors_mm[k] for k in ("none", "minimum")}  # rows cost seconds to draw
    path = plot_electrode_method_comparison(table, tmp_path / "fig323.png", errors_mm=two,
                                            contact_mm=comp.contact_mm, max_points=2000)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plot_electrode_method_comparison(table, tmp_path / "bars.png").is_file()


def test_run_saves_loads_and_redraws_the_same_figures(session: tuple[Recording, Rig, dict],
                                                      tmp_path: Path) -> None:
    rec, rig, _ = session
    opts = ElectrodeOptions(method="partial", min_samples=40)
    steps: list[str] = []
    run = fit_electrodes_job(rec, rig, opts, progress=steps.append)
    assert steps == ["ground truth and replay", "partial calibration"]
    written = write_electrode_outputs(run, tmp_path / "a", plots=tmp_path / "a")
    assert {p.name for p in written.files} == {"electrodes.csv", "results.npz", "options.yaml",
                                               "electrode_transfer.png"}
    again = ElectrodeRun.load(tmp_path / "a")
    assert again.options == opts
    assert again.section() == run.section()
    np.testing.assert_array_equal(again.assigned_value, run.assigned_value)
    write_electrode_outputs(again, tmp_path / "b", plots=tmp_path / "b")
    for name in ("electrodes.csv", "results.npz", "options.yaml", "electrode_transfer.png"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    rows = (tmp_path / "a" / "electrodes.csv").read_text().splitlines()
    assert rows[0] == "electrode,calibrated,samples,residual_n,domain_lo,domain_hi,minimum"
    assert len(rows) == 20 and rows[1].startswith("1,true,")


def test_fitting_methods_need_the_rig(session: tuple[Recording, Rig, dict]) -> None:
    rec, _, _ = session
    with pytest.raises(UsageError, match="`rig`"):
        fit_electrodes_job(rec, None, ElectrodeOptions(method="absolute"))
