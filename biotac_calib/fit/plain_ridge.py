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
    k = x.shape[1]
    out = np.empty((x.shape[0], k + k * (k + 1) // 2))
    out[:, :k] = x
    at = k
    for i in range(k):  # row i of the upper triangle: one broadcast, no index arrays
        out[:, at:at + k - i] = x[:, i:i + 1] * x[:, i:]
        at += k - i
    return out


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
    ids = np.unique(folds[folds >= 0]).tolist()
    # sums per fold: a training set's are the total less its fold's, so the products of the
    # features are formed once, not once per fold
    sums = {}
    for k in ids:
        m = fitted & (folds == k)
        xk, yk = x[m], f[m]
        sums[k] = (xk.T @ xk, xk.sum(axis=0), xk.T @ yk, float(yk.sum()), int(m.sum()))
    for k in ids:
        g, sx, sxy, sy, n = (sum(sums[j][i] for j in ids if j != k) for i in range(5))
        if n <= x.shape[1]:
            continue
        mu, y_mean = sx / n, sy / n
        cov = g / n - np.outer(mu, mu)
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        sd = np.where(sd > 0, sd, 1.0)
        # standardized: Z'Z = n D^-1 cov D^-1, Z'(y - mean) = D^-1 (sum x y - n mu mean)
        gram = n * cov / np.outer(sd, sd) + ridge * n * np.eye(x.shape[1])
        w = np.linalg.solve(gram, (sxy - n * mu * y_mean) / sd)
        test = folds == k
        out[test] = ((x[test] - mu) / sd) @ w + y_mean
    return out
