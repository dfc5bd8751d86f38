"""The plain baseline of the learned force: ridge regression on quadratic features, no search.

Features: the 19 tared electrodes and the tared pdc, every one of them and every product of
two (squares included: 20 + 210), standardized on the training samples; one ridge penalty
``PLAIN_RIDGE`` per training sample on the standardized features (``lambda n``), no
cross-validated choice of degree or penalty. It is what anyone writes in ten lines, so
``evaluate`` and the report show it beside the learned estimator: a learned model that loses
to it is not worth its search.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

PLAIN_RIDGE = 1e-3
"""Ridge penalty per training sample on standardized features."""


def quadratic_features(electrodes: npt.ArrayLike, pdc: npt.ArrayLike) -> FloatArray:
    """m x (k + 1) inputs (electrodes, pdc), then their pairwise products (upper triangle)."""
    x = np.column_stack([np.asarray(electrodes, np.float64), np.asarray(pdc, np.float64)])
    i, j = np.triu_indices(x.shape[1])
    return np.column_stack([x, x[:, i] * x[:, j]])


def plain_ridge_heldout(electrodes: npt.ArrayLike, pdc: npt.ArrayLike, force_n: npt.ArrayLike,
                        fold: npt.ArrayLike, *, min_force_n: float, max_force_n: float,
                        ridge: float = PLAIN_RIDGE) -> FloatArray:
    """Each sample's force predicted by the baseline fitted on the other folds' samples with
    a force in [``min_force_n``, ``max_force_n``]; NaN where the fold is negative (never held
    out) or a fold has no training sample."""
    x = quadratic_features(electrodes, pdc)
    f = np.asarray(force_n, np.float64)
    folds = np.asarray(fold)
    fitted = (f >= min_force_n) & (f <= max_force_n) & np.all(np.isfinite(x), axis=1)
    out = np.full(f.size, np.nan)
    for k in np.unique(folds[folds >= 0]).tolist():
        train = fitted & (folds != k) & (folds >= 0)
        test = folds == k
        if train.sum() <= x.shape[1]:
            continue
        mu = x[train].mean(axis=0)
        sd = x[train].std(axis=0)
        sd = np.where(sd > 0, sd, 1.0)
        z = (x[train] - mu) / sd
        y = f[train]
        gram = z.T @ z + ridge * z.shape[0] * np.eye(z.shape[1])
        w = np.linalg.solve(gram, z.T @ (y - y.mean()))
        out[test] = ((x[test] - mu) / sd) @ w + y.mean()
    return out
