"""The plain quadratic ridge baseline: its features by hand, an exact quadratic recovered held
out, and the folds it leaves out."""

from __future__ import annotations

import numpy as np

from biotac_calib.fit.plain_ridge import plain_ridge_heldout, quadratic_features


def test_quadratic_features_by_hand() -> None:
    f = quadratic_features([[2.0, 3.0]], [5.0])
    # x = (2, 3, 5); then x_i x_j for i <= j: 4, 6, 10, 9, 15, 25
    np.testing.assert_array_equal(f, [[2, 3, 5, 4, 6, 10, 9, 15, 25]])
    assert quadratic_features(np.zeros((1, 19)), [0.0]).shape == (1, 20 + 210)


def test_an_exact_quadratic_is_recovered_held_out() -> None:
    rng = np.random.default_rng(0)
    e = rng.normal(0, 50, (3000, 19))
    p = rng.uniform(0, 300, 3000)
    force = 0.004 * p + 1e-6 * p**2 - 0.001 * e[:, 16] + 2e-6 * e[:, 16] * p
    fold = np.repeat(np.arange(5), 600)
    fold[:10] = -1  # never held out
    pred = plain_ridge_heldout(e, p, force, fold, min_force_n=-10.0, max_force_n=10.0,
                               ridge=1e-9)
    assert np.isnan(pred[:10]).all()
    np.testing.assert_allclose(pred[10:], force[10:], atol=1e-5)
    # a penalty shrinks toward the mean force: the error grows with it
    err = [np.nanmean(np.abs(plain_ridge_heldout(e, p, force, fold, min_force_n=-10.0,
                                                 max_force_n=10.0, ridge=r) - force))
           for r in (1e-6, 1e-3, 1e-1)]
    assert err[0] < err[1] < err[2]


def test_only_the_force_range_is_fitted() -> None:
    rng = np.random.default_rng(1)
    e = rng.normal(0, 50, (2000, 19))
    p = rng.uniform(0, 400, 2000)
    force = np.minimum(0.01 * p, 2.0)  # saturates at 2 N
    fold = np.arange(2000) % 4
    inside = plain_ridge_heldout(e, p, force, fold, min_force_n=0.0, max_force_n=1.9)
    lin = force < 1.9
    # fitted on the line only, the baseline extrapolates the line beyond the knee
    assert np.mean(np.abs(inside[lin] - force[lin])) < 0.02
    assert np.mean(inside[~lin] - force[~lin]) > 0.3
