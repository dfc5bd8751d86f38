"""The learned estimators' pieces by hand: features of a small pattern, the ridge solution of
a two-point case, a noiseless linear law recovered through the press-fold cross fit, the grid's
choice, refusals of too few presses and bad options."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from biotac_calib.calibration.sections.learned_section import (
    feature_names,
    features,
    model_columns,
    n_features,
)
from biotac_calib.core.errors import FitError, OptionError
from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM
from biotac_calib.fit.learned_ridge import _ridge_path, _Stats, cross_fit
from biotac_calib.fit.probe_samples import ProbeSamples
from biotac_calib.options import LearnedOptions


def test_features_of_a_pattern_worked_by_hand() -> None:
    # e1 = -3, e2 = 4, the rest 0: |e| = 5, u = (-0.6, 0.8, 0, ...)
    e = np.zeros((2, 19))
    e[0, :2] = [-3.0, 4.0]
    x = features(e, [10.0, 7.0], 2)
    col = {n: i for i, n in enumerate(feature_names(2))}
    assert x.shape == (2, n_features(2)) == (2, 2 + 57 * 2 + 171)
    expect = {"pdc": 10.0, "mag": 5.0, "u1": -0.6, "u2": 0.8, "u3": 0.0, "pdc*u1": -6.0,
              "mag*u2": 4.0, "u1^2": 0.36, "pdc*u2^2": 6.4, "mag*u1^2": 1.8, "u1*u2": -0.48,
              "u1*u3": 0.0}
    for name, value in expect.items():
        assert x[0, col[name]] == pytest.approx(value, abs=1e-12), name
    # all electrodes at 0: no direction, every u column 0
    assert x[1, col["pdc"]] == 7.0 and np.all(x[1, 1:] == 0.0)
    # the same input gives the same bytes; a lower degree's columns lead a higher degree's
    assert features(e, [10.0, 7.0], 2).tobytes() == x.tobytes()
    x3 = features(e, [10.0, 7.0], 3)
    np.testing.assert_array_equal(x3[:, model_columns("contact", 2, 3)], x)
    assert feature_names(1) == feature_names(3)[:n_features(1)]
    assert "u1*u2" not in feature_names(1) and n_features(1) == 59


def test_the_force_model_uses_no_electrode_products() -> None:
    names = feature_names(3)
    force = [names[i] for i in model_columns("force", 3, 3)]
    contact = [names[i] for i in model_columns("contact", 2, 3)]
    products = [n for n in names if re.fullmatch(r"u\d+\*u\d+", n)]
    assert len(products) == 171 and not set(products) & set(force) and "pdc*u4^3" in force
    assert "u18*u19" in contact and "u1^3" not in contact


def test_ridge_of_two_points_worked_by_hand() -> None:
    # x = -1, 1 (mean 0, sd 1), y = 3, 7: slope 2, intercept 5; ridge on the standardized
    # column: b = cov(x, y) / (var x + alpha) = 2 / (1 + alpha)
    x, y = np.array([[-1.0], [1.0]]), np.array([[3.0], [7.0]])
    st = _Stats.of(x, y, np.ones(2))
    coefs, icpt = _ridge_path(st, np.array([1e-12, 1.0, 3.0]))
    np.testing.assert_allclose(coefs[:, 0, 0], [2.0, 1.0, 0.5], rtol=1e-9)
    np.testing.assert_allclose(icpt[:, 0], [5.0, 5.0, 5.0], rtol=1e-12)
    # weights move the mean: w = (1, 3) gives mean x 0.5, var 0.75, cov(x, y) 1.5; the
    # slope is still 2 without a penalty and the line passes through the weighted means
    coefs, icpt = _ridge_path(_Stats.of(x, y, np.array([1.0, 3.0])), np.array([1e-12]))
    assert coefs[0, 0, 0] == pytest.approx(2.0) and icpt[0, 0] == pytest.approx(5.0)


def _linear_samples(presses: int = 12, per_press: int = 40) -> ProbeSamples:
    """Presses whose force is exactly 0.01 pdc + 0.003 mag and whose contact is a point moved
    with the pattern: a law inside the features (pdc, mag, u) for the ridge to give back."""
    rng = np.random.default_rng(3)
    n = presses * per_press
    e = rng.normal(0.0, 1.0, (n, 19)) * 50.0
    e[:, 16] -= 300.0
    pdc = rng.uniform(20.0, 200.0, n)
    mag = np.linalg.norm(e, axis=1)
    force = 0.01 * pdc + 0.003 * mag
    contact = np.tile(ELECTRODE_SURFACE_MM[16], (n, 1))
    return ProbeSamples(sensor_id="ff", t_ns=np.arange(n, dtype=np.int64), electrodes=e, pdc=pdc,
                        contact_mm=contact, normal_force_n=force,
                        press_id=np.repeat(np.arange(presses), per_press).astype(np.int64),
                        radius_mm=7.0)


def test_a_noiseless_linear_law_is_given_back_on_held_out_presses() -> None:
    samples = _linear_samples()
    opts = LearnedOptions(degrees=(1,), ridge_alphas=(1e-9, 1.0), max_force_n=100.0)
    fit = cross_fit(samples, opts)
    assert fit.fold_choices[0][:2] == (1, 1e-9)  # the least penalty wins on exact data
    np.testing.assert_allclose(fit.force_n, samples.normal_force_n, atol=1e-5)
    model = fit.model
    assert model is not None
    col = {n: i for i, n in enumerate(model.features)}
    # back on the raw columns: coef / scale; every other column ~0
    raw = model.coef_force / model.scale
    assert raw[col["pdc"]] == pytest.approx(0.01, rel=1e-5)
    assert raw[col["mag"]] == pytest.approx(0.003, rel=1e-5)
    assert np.max(np.abs(np.delete(raw, [col["pdc"], col["mag"]]))) < 1e-5
    np.testing.assert_allclose(model.predict_contact(samples.electrodes, samples.pdc),
                               samples.contact_mm, atol=1e-6)


def test_beyond_max_fit_samples_every_kth_is_fitted_and_every_sample_predicted() -> None:
    samples = _linear_samples(presses=12, per_press=200)  # 2400 samples: every 3rd is fitted
    opts = LearnedOptions(degrees=(1,), ridge_alphas=(1e-9,), max_force_n=100.0,
                          max_fit_samples=1000)
    fit = cross_fit(samples, opts)
    assert fit.model is not None and fit.model.samples == 800
    np.testing.assert_allclose(fit.force_n, samples.normal_force_n, atol=1e-5)
    assert np.all(fit.fold >= 0)


def test_the_cross_validation_table_holds_every_degree_and_alpha() -> None:
    samples = _linear_samples()
    opts = LearnedOptions(degrees=(1, 2), ridge_alphas=(1e-9, 0.1, 10.0), max_force_n=100.0)
    fit = cross_fit(samples, opts)
    assert fit.cv_force.shape == fit.cv_contact.shape == (2, 3)
    assert np.all(np.isfinite(fit.cv_force))
    # the penalty shrinks the exact law: the error grows with alpha
    assert fit.cv_force[0, 0] < fit.cv_force[0, 1] < fit.cv_force[0, 2]
    assert len(fit.fold_choices) == 5


def test_fewer_than_three_press_folds_are_refused() -> None:
    with pytest.raises(FitError, match="at least 3 folds"):
        cross_fit(_linear_samples(presses=2), LearnedOptions(max_force_n=100.0))
    with pytest.raises(FitError, match="`max_force_n`"):
        cross_fit(_linear_samples(), LearnedOptions(max_force_n=0.2, min_force_n=0.1))


@pytest.mark.parametrize(("field", "value"), [
    ("folds", 2), ("folds", 21), ("seed", -1), ("degrees", (0,)), ("degrees", (5,)),
    ("degrees", ()), ("ridge_alphas", (0.0,)), ("ridge_alphas", (math.nan,)),
    ("ridge_alphas", ()), ("ridge_alphas", tuple(float(i + 1) for i in range(51))),
    ("min_force_n", 0.0), ("max_force_n", 0.05), ("max_offset_mm", -1.0), ("sensor", ""),
    ("max_fit_samples", 999),
])
def test_learned_options_refuse_bad_values_naming_the_parameter(field: str,
                                                               value: object) -> None:
    with pytest.raises(OptionError) as info:
        LearnedOptions(**{field: value})  # type: ignore[arg-type]
    assert info.value.parameter == field


def test_learned_options_sort_their_grids() -> None:
    opts = LearnedOptions(degrees=(2, 1, 2), ridge_alphas=(1.0, 0.01, 1))
    assert opts.degrees == (1, 2) and opts.ridge_alphas == (0.01, 1.0)
