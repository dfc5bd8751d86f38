"""pdc transfer functions on a synthetic probe session, held to the generator's truth and to
the thesis' figures (3.5.2-3.5.3); the fall-backs of sparse data."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import yaml
from builders import pdc_probe, pdc_samples

from biotac_calib.fit.pdc_fit import fit_pdc, nearest_electrode
from biotac_calib.fit.probe_samples import ProbeSamples, probe_samples
from biotac_calib.groundtruth import load_rig
from biotac_calib.ingest import read_recording
from biotac_calib.jobs.fit_pdc_job import PdcRun, pdc_run
from biotac_calib.options import PdcOptions
from biotac_calib.sim.model import pdc_gain_at

THESIS_MEAN_ERROR_TRUE_N = 0.328
"""Thesis 3.5.3 / fig. 3.27: mean |error| of eq. 3.14 with the true contact (32,700 samples)."""
THESIS_MEAN_ERROR_ESTIMATED_N = 0.356
"""The same with the contact estimated from the electrodes."""


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> tuple[ProbeSamples, dict[str, Any]]:
    rec_path, rig_path, truth_path = pdc_probe(tmp_path_factory.getbasetemp())
    samples = probe_samples(read_recording([rec_path]), load_rig(rig_path), sensor_id="ff",
                            min_force_n=PdcOptions.min_force_n)
    return samples, yaml.safe_load(truth_path.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def run(session: tuple[ProbeSamples, dict[str, Any]]) -> PdcRun:
    # the generator's best exponent for eq. 3.11 (docs/model.md: n = 1.0)
    return pdc_run(session[0], PdcOptions(), contact={"method": "improved", "exponent": 1.0})


def _gain_tolerance(run: PdcRun, truth: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(truth gain, allowed |relative error|) per electrode location, from the generator.

    The generator varies the pdc response from press to press twice: each press has its own
    gain factor (``pdc_press_gain``, exp(N(0, 0.05))) and its own contact point (N(0, 2.5 mm)
    around the target electrode) on a gain field that changes by up to 2x between regions
    (``pdc_gain_nodes``, Gaussian kernel ``pdc_kernel_mm``). A location's line sees its presses'
    true gains g_p, weighted by their leverage W_p = sum (F - mean F)^2 in the fitted range, so
    its relative error has the spread sigma / sqrt(n_eff), sigma the W-weighted RMS of
    g_p / g_true - 1 and n_eff = (sum W)^2 / sum W^2. Allowed: 3.5 of that spread (19
    locations: a 1 % chance that any exceeds it under normal errors).
    """
    sensor = truth["sensors"]["ff"]
    g_true = np.asarray(sensor["pdc_gain_counts_per_n"])
    nodes, kernel = np.asarray(sensor["pdc_gain_nodes"]), truth["model"]["pdc_kernel_mm"]
    presses = {p["index"]: p for p in truth["presses"]}
    fitted = run.force_n <= run.fit.fit_max_newton
    tol = np.empty(19)
    for i in range(19):
        sel = fitted & (run.electrode == i)
        f, press = run.force_n[sel], run.press_id[sel]
        ids = np.unique(press)
        w = np.array([np.sum((f[press == p] - f.mean()) ** 2) for p in ids])
        g = np.array([pdc_gain_at(np.asarray(presses[int(p)]["contact_mm"]), nodes, kernel)[0]
                      * presses[int(p)]["pdc_press_gain"] for p in ids])
        sigma = np.sqrt(np.sum(w * (g / g_true[i] - 1.0) ** 2) / w.sum())
        tol[i] = 3.5 * sigma / np.sqrt(w.sum() ** 2 / np.sum(w**2))
    return g_true, tol


def test_fitted_gains_match_the_generator_within_its_press_to_press_spread(
        run: PdcRun, session: tuple[ProbeSamples, dict[str, Any]]) -> None:
    g_true, tol = _gain_tolerance(run, session[1])
    rel = run.fit.gain_counts_per_n / g_true - 1.0
    assert run.fit.source == ("electrode",) * 19
    assert np.all(np.abs(rel) <= tol), {f"E{i + 1}": (round(r, 3), round(t, 3))
                                        for i, (r, t) in enumerate(zip(rel, tol, strict=True))
                                        if abs(r) > t}
    # and no common bias: the mean over the 19 within the spread of a mean of 19
    assert abs(rel.mean()) <= np.sqrt(np.sum((tol / 3.5) ** 2)) / 19 * 3.5
    np.testing.assert_allclose(1.0 / run.fit.newtons_per_count, run.fit.gain_counts_per_n)


def test_the_knee_is_within_0_3_n_of_the_generator(
        run: PdcRun, session: tuple[ProbeSamples, dict[str, Any]]) -> None:
    assert run.fit.knee_source == "data"
    assert abs(run.fit.linear_max_newton - session[1]["model"]["pdc_saturation_n"]) <= 0.3


def test_idw_force_error_is_at_or_below_the_thesis(run: PdcRun) -> None:
    # The thesis' statistic is the mean absolute error (3.5.3: 0.328 N with the true contact,
    # 0.356 N with the estimated one). Scored over the linear range the transfers are defined
    # on (minimum force to the knee): above it pdc is saturated and every estimate stops at
    # the knee, so the all-forces figure measures the force distribution, not the method.
    errors = run.force_errors()
    assert errors["idw_true_contact"]["linear"]["mean_abs_error_n"] <= THESIS_MEAN_ERROR_TRUE_N
    assert (errors["idw_estimated_contact"]["linear"]["mean_abs_error_n"]
            <= THESIS_MEAN_ERROR_ESTIMATED_N)
    assert errors["idw_true_contact"]["all"]["samples"] == run.force_n.size


def test_sparse_electrodes_fall_back_to_their_region_and_say_so(
        session: tuple[ProbeSamples, dict[str, Any]]) -> None:
    samples = session[0]
    near = nearest_electrode(samples.contact_mm)
    keep = ~np.isin(near, [6, 7]) | (np.arange(len(samples)) % 400 == 0)  # E7, E8 nearly empty
    run = pdc_run(samples.subset(keep), PdcOptions())
    fit = run.fit
    assert fit.knee_source == "regions" and fit.fallbacks() == [7, 8]
    assert fit.source[6] == fit.source[7] == "region" and fit.source[8] == "electrode"
    # both take the fingertip line: the pooled samples of E7-E10
    assert fit.newtons_per_count[6] == fit.newtons_per_count[7]
    assert abs(fit.linear_max_newton - session[1]["model"]["pdc_saturation_n"]) <= 0.3
    notes = " ".join(run.notes())
    assert "electrodes 7, 8 have fewer than 50 samples" in notes and "per region" in notes


def test_without_forces_above_the_knee_the_thesis_knee_is_taken(
        session: tuple[ProbeSamples, dict[str, Any]]) -> None:
    samples = session[0]
    run = pdc_run(samples.subset(samples.normal_force_n <= 1.5), PdcOptions())
    assert run.fit.knee_source == "thesis" and run.fit.linear_max_newton == 2.0
    assert any("thesis' 2 N" in n for n in run.notes())


def test_noiseless_hinge_data_give_the_knee_and_gains_back() -> None:
    gains = 60.0 + 5.0 * np.arange(19)
    fit = fit_pdc(pdc_samples(knee_n=2.2, gains=gains))
    assert fit.knee_source == "data" and fit.linear_max_newton == pytest.approx(2.2)
    np.testing.assert_allclose(fit.gain_counts_per_n, gains, rtol=5e-3)
    np.testing.assert_allclose(fit.intercept_newton, 0.0, atol=0.01)


def test_pdc_options_refuse_bad_values_naming_the_parameter() -> None:
    from biotac_calib.core.errors import OptionError

    for kwargs, name in (({"knee_max_n": 0.5}, "knee_max_n"), ({"linear_fraction": 1.5},
                         "linear_fraction"), ({"min_samples": 1}, "min_samples"),
                         ({"knee_min_n": 0.05}, "knee_min_n"), ({"knee_step_n": 1e-6},
                         "knee_step_n")):
        with pytest.raises(OptionError) as info:
            PdcOptions(**kwargs)
        assert f"`{name}`" in str(info.value)


