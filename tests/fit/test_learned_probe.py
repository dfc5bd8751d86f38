"""Learned estimators on a synthetic probe session (150 presses), every figure held out by
press: the force against eq. 3.14 (at the estimated and at the true contact) and against one
pdc line, the contact against eq. 3.11 at its best exponent; the run saves and loads, the
stored model predicts as the fitted one."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from builders import pdc_probe

from biotac_calib.calibration.sections.learned_section import learned_section, model_from_section
from biotac_calib.estimators.force_idw import estimated_contact, normal_force_idw
from biotac_calib.fit.exponent import press_folds, sweep_exponent
from biotac_calib.fit.learned_ridge import force_metrics, heldout_predictions
from biotac_calib.fit.pdc_fit import fit_pdc, pdc_section
from biotac_calib.fit.probe_samples import ProbeSamples, probe_samples
from biotac_calib.groundtruth import load_rig
from biotac_calib.ingest import read_recording
from biotac_calib.jobs.fit_learned_job import LearnedRun, heldout_linear_force, learned_run
from biotac_calib.jobs.sweep_exponent_job import contact_section
from biotac_calib.options import LearnedOptions

THESIS_MEAN_ERROR_TRUE_N = 0.328
"""Thesis 3.5.3 / fig. 3.27: mean |error| of eq. 3.14 with the true contact."""
OPTIONS = LearnedOptions()


@pytest.fixture(scope="module")
def samples(tmp_path_factory: pytest.TempPathFactory) -> ProbeSamples:
    rec_path, rig_path, _ = pdc_probe(tmp_path_factory.getbasetemp())
    return probe_samples(read_recording([rec_path]), load_rig(rig_path), sensor_id="ff",
                         min_force_n=OPTIONS.min_force_n)


@pytest.fixture(scope="module")
def run(samples: ProbeSamples) -> LearnedRun:
    return learned_run(samples, OPTIONS)


@pytest.fixture(scope="module")
def idw(samples: ProbeSamples, run: LearnedRun) -> dict[str, np.ndarray]:
    """Eq. 3.14 at the true contact and at the estimated one (eq. 3.8/3.11 at the sweep's
    winner), each fold's transfer functions and exponent fitted on the other folds (the
    learned model's folds)."""
    out = {"true": np.full(len(samples), np.nan), "estimated": np.full(len(samples), np.nan)}
    for k in range(OPTIONS.folds):
        test, train = run.fold == k, samples.subset(run.fold != k)
        section = pdc_section(fit_pdc(train))
        contact = contact_section(sweep_exponent(train.electrodes, train.contact_mm,
                                                 train.press_id, radius_mm=train.radius_mm))
        estimate = estimated_contact(samples.electrodes[test], contact)
        out["true"][test] = normal_force_idw(samples.pdc[test], samples.contact_mm[test], section)
        out["estimated"][test] = normal_force_idw(samples.pdc[test], estimate, section)
    return out


def test_a_press_is_predicted_without_its_own_truth(samples: ProbeSamples,
                                                   run: LearnedRun) -> None:
    np.testing.assert_array_equal(run.fold, press_folds(samples.press_id, folds=5, seed=0))
    assert np.all(np.isfinite(run.heldout_force_n)) and np.all(np.isfinite(run.heldout_contact_mm))
    # fold 0's truth made nonsense: its predictions stay the same (the degree and alpha it was
    # predicted with were chosen on the other folds too); fold 1's change
    fold0 = run.fold == 0
    spoiled = dataclasses.replace(
        samples, normal_force_n=np.where(fold0, 10.0 * samples.normal_force_n, samples.normal_force_n),
        contact_mm=np.where(fold0[:, None], -samples.contact_mm, samples.contact_mm))
    force, contact = heldout_predictions(spoiled, OPTIONS)
    np.testing.assert_array_equal(force[fold0], run.heldout_force_n[fold0])
    np.testing.assert_array_equal(contact[fold0], run.heldout_contact_mm[fold0])
    assert not np.allclose(force[run.fold == 1], run.heldout_force_n[run.fold == 1])


def _median_errors(a: np.ndarray, b: np.ndarray, samples: ProbeSamples) -> tuple[float, float]:
    """Median |error| of two estimates over the samples both have (eq. 3.11 has no contact
    without a pressed electrode), on the model's fitted range: up to max_force_n = 2 N, below
    every knee this session gives (eq. 3.14 clips at its knee: above it neither is a force
    sensor)."""
    f = samples.normal_force_n
    both = (f <= OPTIONS.max_force_n) & np.isfinite(a) & np.isfinite(b)
    return float(np.median(np.abs(a - f)[both])), float(np.median(np.abs(b - f)[both]))


def test_learned_force_beats_eq_3_14_at_the_estimated_contact(
        samples: ProbeSamples, run: LearnedRun, idw: dict[str, np.ndarray]) -> None:
    # like for like: neither is told where the press is (measured 0.065 vs 0.072 N)
    learned, analytic = _median_errors(run.heldout_force_n, idw["estimated"], samples)
    assert learned < analytic
    f = samples.normal_force_n
    lin = f <= OPTIONS.max_force_n
    assert np.abs(run.heldout_force_n - f)[lin].mean() < THESIS_MEAN_ERROR_TRUE_N
    assert run.metrics()["force"]["learned"] == force_metrics(run.heldout_force_n[lin], f[lin])


def test_learned_force_matches_eq_3_14_given_the_true_contact(
        samples: ProbeSamples, run: LearnedRun, idw: dict[str, np.ndarray]) -> None:
    # eq. 3.14 at the rig's contact is near this simulator's floor (the 5 % press-to-press pdc
    # gain): the learned model, which must find the contact itself, ties it here (0.0657 vs
    # 0.0664 N) and beat it on another session (0.046 vs 0.063 N, seed 0, 120 presses)
    learned, analytic = _median_errors(run.heldout_force_n, idw["true"], samples)
    assert learned <= 1.05 * analytic


def test_learned_force_beats_one_pdc_line(samples: ProbeSamples, run: LearnedRun) -> None:
    f = samples.normal_force_n
    lin = f <= OPTIONS.max_force_n
    line = heldout_linear_force(samples, run.fold, max_force_n=OPTIONS.max_force_n)
    np.testing.assert_array_equal(line, run.baseline_force_n)
    # the gain differs by up to 2x between regions (docs/model.md): one line misses that
    assert (np.median(np.abs(run.heldout_force_n - f)[lin])
            < 0.5 * np.median(np.abs(line - f)[lin]))


def test_learned_contact_beats_the_improved_estimate_at_its_best_exponent(
        samples: ProbeSamples, run: LearnedRun) -> None:
    sweep = sweep_exponent(samples.electrodes, samples.contact_mm, samples.press_id,
                           radius_mm=samples.radius_mm, folds=OPTIONS.folds, seed=OPTIONS.seed)
    improved = sweep.methods["improved"]
    learned = run.learned_contact_error_mm[sweep.scored_mask]
    assert learned.mean() < improved.heldout_mean_mm
    assert np.median(learned) < improved.heldout_median_mm
    # the run's own comparison (eq. 3.11 held out on the same folds) agrees with the sweep's
    assert run.metrics()["contact"]["improved"]["mean_error_mm"] == pytest.approx(
        improved.heldout_mean_mm, rel=0.02)


def test_heldout_predictions_are_the_runs(samples: ProbeSamples, run: LearnedRun) -> None:
    force, contact = heldout_predictions(samples, OPTIONS, folds=OPTIONS.folds, seed=OPTIONS.seed)
    np.testing.assert_array_equal(force, run.heldout_force_n)
    np.testing.assert_array_equal(contact, run.heldout_contact_mm)


def test_the_model_from_its_section_predicts_as_the_fitted_one(samples: ProbeSamples,
                                                                run: LearnedRun) -> None:
    again = model_from_section(learned_section(run.model))
    for name in ("predict_force", "predict_contact"):
        np.testing.assert_array_equal(getattr(again, name)(samples.electrodes, samples.pdc),
                                      getattr(run.model, name)(samples.electrodes, samples.pdc))
    held = run.model.heldout
    assert held["force_median_abs_error_n"] == pytest.approx(
        run.metrics()["force"]["learned"]["median_abs_error_n"], abs=1e-6)


def test_the_run_saves_and_loads(run: LearnedRun, tmp_path: Path) -> None:
    run.save(tmp_path)
    back = LearnedRun.load(tmp_path)
    assert back.metrics() == run.metrics()
    assert back.options == run.options and back.fold_choices == run.fold_choices
    assert learned_section(back.model) == learned_section(run.model)
