"""Fitting the learned estimators (``estimators.learned_model``): ridge regression chosen and
scored on held-out presses.

Ridge: minimise ``sum w (y - z b - c)^2 / sum w + alpha |b|^2`` over feature columns ``z``
standardized on the fitting rows, in closed form: for the cross validation through
``scipy.linalg.eigh`` of their covariance (every alpha of the grid from one decomposition), for
a model at its chosen alpha by one Cholesky solve. The sums behind it (``sum w x x'`` ...) are
taken once per press fold (``fit.exponent.press_folds``), so the fit of any union of folds is a
sum of them, and each union's decomposition is made once; each fold is scored once under every
union that predicts it.

Each model chooses its degree and alpha from the grid by cross validation over press folds
(force: least mean absolute error over the fitted force range; contact: least mean distance on
the skin). Held-out figures come from nested cross validation: each fold is predicted by a
model whose degree and alpha were chosen on the other folds alone (leave one fold out among
them), so no number the user sees was tuned on the presses it scores.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from biotac_calib.calibration.sections.learned_section import (
    LearnedModel,
    check_inputs,
    features,
    linear_predict,
    model_columns,
    n_features,
    rounded,
)
from biotac_calib.core.errors import FitError, param
from biotac_calib.core.geometry import project_to_surface
from biotac_calib.fit.exponent import press_folds

if TYPE_CHECKING:
    from biotac_calib.fit.probe_samples import ProbeSamples
    from biotac_calib.options import LearnedOptions

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class _Stats:
    """Weighted sums over a block of rows: sum w, sum w x, sum w x x', sum w x y', sum w y."""

    n: float
    sx: FloatArray
    gram: FloatArray
    sxy: FloatArray
    sy: FloatArray

    @classmethod
    def of(cls, x: FloatArray, y: FloatArray, w: FloatArray | None = None) -> _Stats:
        """The sums of rows ``x`` (m x p), targets ``y`` (m x t) and weights ``w`` (m; None:
        every row weighs 1)."""
        if w is None:
            # x' x of one operand: numpy computes it as a symmetric product (syrk), half the
            # work of a general one
            return cls(float(x.shape[0]), x.sum(axis=0), x.T @ x, x.T @ y, y.sum(axis=0))
        sw = np.sqrt(w)[:, None]  # sum w x x' = (sqrt(w) x)' (sqrt(w) x): symmetric again
        xs = x * sw
        return cls(float(w.sum()), w @ x, xs.T @ xs, xs.T @ (y * sw), w @ y)

    def __add__(self, other: _Stats) -> _Stats:
        return _Stats(self.n + other.n, self.sx + other.sx, self.gram + other.gram,
                      self.sxy + other.sxy, self.sy + other.sy)

    def cols(self, cols: IntArray) -> _Stats:
        """The sums of the columns ``cols``."""
        return _Stats(self.n, self.sx[cols], self.gram[np.ix_(cols, cols)], self.sxy[cols],
                      self.sy)


def _standardized(st: _Stats) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                                        FloatArray]:
    """Means of the columns and targets, the columns' sds, their covariance and the right-hand
    side on the columns standardized over the (weighted) rows of ``st``."""
    n = st.n
    mu, ybar = st.sx / n, st.sy / n
    sd = np.sqrt(np.maximum(np.diag(st.gram) / n - mu * mu, 0.0))
    sd = np.where(sd > 1e-12, sd, 1.0)  # a constant column: its covariance is 0, no weight
    cov = (st.gram / n - np.outer(mu, mu)) / np.outer(sd, sd)
    rhs = (st.sxy / n - np.outer(mu, ybar)) / sd[:, None]
    return mu, ybar, sd, cov, rhs


def _ridge_path(st: _Stats, alphas: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Ridge on columns standardized over the (weighted) rows of ``st``, every alpha at once.

    Returns:
        (coefficients of the columns as given, a x p x t; intercepts, a x t).
    """
    from scipy.linalg import eigh

    mu, ybar, sd, cov, rhs = _standardized(st)
    lam, vec = eigh(cov, driver="evd")  # divide and conquer: the fastest LAPACK driver here
    proj = vec.T @ rhs
    lam = np.maximum(lam, 0.0)
    coefs = np.stack([(vec @ (proj / (lam + a)[:, None])) / sd[:, None] for a in alphas])
    return coefs, ybar[None, :] - np.einsum("p,apt->at", mu, coefs)


def _ridge_at(st: _Stats, alpha: float) -> tuple[FloatArray, FloatArray] | None:
    """``_ridge_path`` at one alpha by a Cholesky solve (p x t, t), or None where the
    penalised covariance is not numerically positive definite (the path clamps it)."""
    from scipy.linalg import LinAlgError, solve

    mu, ybar, sd, cov, rhs = _standardized(st)
    cov[np.diag_indices_from(cov)] += alpha
    try:
        coef = solve(cov, rhs, assume_a="pos") / sd[:, None]
    except LinAlgError:
        return None
    return coef, ybar - mu @ coef


FORCE_WEIGHT_OFFSET_N = 0.1
"""Force samples weigh ``1 / (F + 0.1 N)`` in the force fit: the spread of the force at a
given pdc grows with the force (press-to-press gain), so unweighted the hard presses decide;
measured on two synthetic sessions: median held-out error 0.061 -> 0.057 N and 0.045 N alike."""

_TARGETS = ("force", "contact")


@dataclass
class _Problem:
    """What the cross validation needs, computed once: the features at the grid's highest
    degree, rows sorted by press fold, and their weighted sums per fold and target."""

    x: FloatArray               # m x P, standardized over every row (conditioning only)
    mean: FloatArray
    scale: FloatArray
    force: FloatArray
    contact: FloatArray
    force_rows: BoolArray       # rows of the force fit (force <= max_force_n)
    fold: IntArray              # sorted; -1: fitted always, never held out
    bounds: dict[int, tuple[int, int]]
    n_folds: int
    degree: int                 # the features' (the grid's highest)
    radius_mm: float
    used: dict[str, IntArray] = field(default_factory=dict)  # per target: the columns of x
    # its sums hold (those of its models of the grid's degrees), ascending
    stats: dict[tuple[str, int], _Stats] = field(default_factory=dict)
    paths: dict[tuple[str, frozenset[int], int], tuple[FloatArray, FloatArray]] = field(
        default_factory=dict)
    scores: dict[tuple[str, int, frozenset[int], int], tuple[FloatArray, int]] = field(
        default_factory=dict)

    def rows(self, k: int) -> slice:
        lo, hi = self.bounds.get(k, (0, 0))
        return slice(lo, hi)

    def sums(self, target: str, train: frozenset[int], degree: int) -> _Stats:
        """The sums of ``target``'s model of ``degree`` over the folds ``train`` (and the
        always-fitted rows)."""
        parts = [self.stats[(target, k)] for k in (*sorted(train), -1)
                 if (target, k) in self.stats]
        if not parts:
            raise FitError("no sample to fit the learned force model on in a press fold; "
                           f"record more presses or raise {param('max_force_n')}")
        total = parts[0]
        for st in parts[1:]:
            total = total + st
        cols = model_columns(target, degree, self.degree)
        return total.cols(np.searchsorted(self.used[target], cols))

    def path(self, target: str, train: frozenset[int], degree: int, alphas: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
        """The ridge path of ``target`` on the folds ``train`` (and the always-fitted rows)."""
        key = (target, train, degree)
        if key not in self.paths:
            self.paths[key] = _ridge_path(self.sums(target, train, degree), alphas)
        return self.paths[key]

    def score(self, target: str, k: int, degree: int, trains: list[frozenset[int]],
              alphas: FloatArray) -> list[tuple[FloatArray, int]]:
        """Fold ``k``'s summed errors per alpha (and their count) under the path of each
        training set of ``trains``; those not scored yet are scored together."""
        todo = [tr for tr in dict.fromkeys(trains) if (target, degree, tr, k) not in self.scores]
        if todo:
            sums, count = _fold_errors(self, target, k, degree,
                                       [self.path(target, tr, degree, alphas) for tr in todo])
            for tr, row in zip(todo, sums, strict=True):
                self.scores[(target, degree, tr, k)] = (row, count)
        return [self.scores[(target, degree, tr, k)] for tr in trains]

    def fit_at(self, target: str, train: frozenset[int], degree: int, alphas: FloatArray,
               alpha: float) -> tuple[FloatArray, FloatArray]:
        """``path`` at one alpha (p x t, t), by one solve (the path where it fails). Always
        solved, whether the path is at hand or not: a fold's model comes out the same bits
        with or without the final model's fit."""
        one = _ridge_at(self.sums(target, train, degree), alpha)
        if one is not None:
            return one
        coefs, icpt = self.path(target, train, degree, alphas)
        j = int(np.flatnonzero(alphas == alpha)[0])
        return coefs[j], icpt[j]


def _problem(samples: ProbeSamples, *, degrees: tuple[int, ...], max_force_n: float,
             folds: int, seed: int, max_fit_samples: int) -> tuple[_Problem, IntArray, IntArray]:
    """The problem over the fitted rows; every valid sample's index and fold."""
    max_degree = max(degrees)
    e, p = check_inputs(samples.electrodes, samples.pdc)
    force = np.asarray(samples.normal_force_n, dtype=np.float64)
    contact = np.asarray(samples.contact_mm, dtype=np.float64)
    press = np.asarray(samples.press_id, dtype=np.int64)
    ok = np.flatnonzero(np.all(np.isfinite(e), axis=1) & np.isfinite(p) & np.isfinite(force)
                        & np.all(np.isfinite(contact), axis=1))
    fold_ok = press_folds(press[ok], folds=folds, seed=seed)
    n_folds = int(fold_ok.max()) + 1 if fold_ok.size else 0
    if n_folds < 3:
        presses = np.unique(press[ok][press[ok] >= 0]).size
        raise FitError(f"the learned estimators need presses in at least 3 folds to be chosen "
                       f"and scored on held-out presses; {presses} presses among {ok.size} "
                       f"valid samples (set {param('folds')} >= 3, record more presses)")
    # 100 Hz samples of one press are near copies: beyond max_fit_samples every k-th one
    # carries the same presses at a fraction of the cost (measured on 96,740 samples, every
    # 4th: held-out errors within 1 %)
    stride = max(1, -(-ok.size // max_fit_samples))
    fit, fold = ok[::stride], fold_ok[::stride]
    order = np.argsort(fold, kind="stable")
    idx, fold = fit[order], fold[order]
    x = features(e[idx], p[idx], max_degree)
    mean = x.mean(axis=0)
    x -= mean
    # x.std(axis=0) bit for bit (numpy's own steps: the mean, the centred squares' mean) on
    # the centred x itself, one pass and one m x P temporary fewer
    scale = np.sqrt(np.square(x).sum(axis=0) / x.shape[0])
    scale = np.where(scale > 0, scale, 1.0)
    x /= scale
    f, c = force[idx], contact[idx]
    rows_f = f <= max_force_n
    if not rows_f.any():
        raise FitError(f"no sample at or below {param('max_force_n')} {max_force_n:g} N to fit "
                       "the force model on")
    starts = np.searchsorted(fold, np.arange(-1, n_folds), side="left")
    ends = np.searchsorted(fold, np.arange(-1, n_folds), side="right")
    bounds = {k: (int(a), int(b)) for k, a, b in zip(range(-1, n_folds), starts, ends,
                                                     strict=True) if b > a}
    used = {t: np.unique(np.concatenate([model_columns(t, d, max_degree) for d in degrees]))
            for t in _TARGETS}
    prob = _Problem(x=x, mean=mean, scale=scale, force=f, contact=c, force_rows=rows_f,
                    fold=fold, bounds=bounds, n_folds=n_folds, degree=max_degree,
                    radius_mm=samples.radius_mm, used=used)
    weight_f = 1.0 / (np.maximum(f, 0.0) + FORCE_WEIGHT_OFFSET_N)
    for k in bounds:
        r = prob.rows(k)
        rf = rows_f[r]
        if rf.any():
            prob.stats[("force", k)] = _Stats.of(_columns(x[r][rf], used["force"]),
                                                 f[r][rf, None], weight_f[r][rf])
        prob.stats[("contact", k)] = _Stats.of(_columns(x[r], used["contact"]), c[r])
    return prob, ok, fold_ok


def _columns(x: FloatArray, cols: IntArray) -> FloatArray:
    """``x[:, cols]``, without a copy when ``cols`` are all of them in order."""
    if cols.size == x.shape[1] and np.array_equal(cols, np.arange(x.shape[1])):
        return x
    return x[:, cols]


def _runs(cols: IntArray) -> list[tuple[int, int, int]]:
    """``cols`` (ascending) as runs of consecutive columns: (first column, end column, place
    of the first in ``cols``)."""
    breaks = np.flatnonzero(np.diff(cols) != 1) + 1
    starts = np.concatenate([[0], breaks])
    ends = np.concatenate([breaks, [cols.size]])
    return [(int(cols[a]), int(cols[b - 1]) + 1, int(a)) for a, b in zip(starts, ends,
                                                                         strict=True)]


def _fold_errors(prob: _Problem, target: str, k: int, degree: int,
                 paths: list[tuple[FloatArray, FloatArray]]) -> tuple[FloatArray, int]:
    """Summed errors per alpha of fold ``k``'s rows (N or mm) predicted by each of the ridge
    ``paths`` (coefficients a x p x t, intercepts a x t): n x a, and how many rows they are
    over.

    One product serves every path (a wide matrix multiplies at BLAS' full speed, a thin one
    at a third of it): the predictions are laid out (n t a) x m, a row per path, output and
    alpha. The force is clipped at 0 and scored against the true force over the force range;
    the contact is projected on the skin (eq. 3.9/3.10, as ``geometry.project_to_surface``)
    and scored by its distance to the true contact. Every error sum runs along a contiguous
    row.
    """
    r = prob.rows(k)
    x = prob.x[r]
    a, p, t = paths[0][0].shape
    n = len(paths)
    # row (i t + j) a + l: path i, output j, alpha l
    b = np.concatenate([c.transpose(2, 0, 1).reshape(t * a, p) for c, _ in paths])
    y: FloatArray | None = None
    # (n t a x p) @ (p x m) on runs of consecutive columns of x (views, no copy of x)
    for lo, hi, at in _runs(model_columns(target, degree, prob.degree)):
        part = b[:, at:at + hi - lo] @ x[:, lo:hi].T
        y = part if y is None else y + part
    assert y is not None
    y += np.concatenate([i.T.reshape(t * a) for _, i in paths])[:, None]
    if target == "force":
        rf = prob.force_rows[r]
        e = np.maximum(y[:, rf], 0.0)
        e -= prob.force[r][rf]
        np.abs(e, out=e)
        return e.sum(axis=1).reshape(n, a), int(rf.sum())
    yy = y.reshape(n, t, a, -1)
    px, py, pz = yy[:, 0], yy[:, 1], yy[:, 2]
    truth = prob.contact[r].T
    sphere = px >= 0
    with np.errstate(invalid="ignore", divide="ignore"):
        # |p| on the sphere, |(y, z)| on the cylinder; a point the projection cannot place
        # comes out NaN, and its distance too
        r2 = py * py
        r2 += pz * pz
        scale = np.sqrt(np.where(sphere, px * px + r2, r2))
        np.divide(prob.radius_mm, scale, out=scale)
        dx = np.where(sphere, px * scale, px)
        dx -= truth[0]
        dy = py * scale
        dy -= truth[1]
        dz = pz * scale
        dz -= truth[2]
        d = dx * dx
        d += dy * dy
        d += dz * dz
        np.sqrt(d, out=d)
    return np.nansum(d, axis=-1), int(r.stop - r.start)


@dataclass(frozen=True)
class _Choice:
    """Degree and alpha per target, and the cross-validation errors behind them."""

    degree: dict[str, int]
    alpha: dict[str, float]
    cv: dict[str, FloatArray]  # degrees x alphas: mean abs force error (N), contact (mm)


def _choose(prob: _Problem, train: frozenset[int], degrees: tuple[int, ...],
            alphas: FloatArray) -> _Choice:
    """Each target's degree and alpha by cross validation over the folds ``train``: each is
    predicted by the others (the least mean error; the lowest degree and alpha on ties)."""
    degree: dict[str, int] = {}
    alpha: dict[str, float] = {}
    cv: dict[str, FloatArray] = {}
    for target in _TARGETS:
        err = np.zeros((len(degrees), alphas.size))
        count = 0
        for g in sorted(train):
            for i, d in enumerate(degrees):
                ((s, n),) = prob.score(target, g, d, [train - {g}], alphas)
                err[i] += s
            count += n
        cv[target] = err / max(count, 1)
        best_d, best_a = np.unravel_index(int(np.argmin(cv[target])), cv[target].shape)
        degree[target], alpha[target] = int(degrees[best_d]), float(alphas[best_a])
    return _Choice(degree=degree, alpha=alpha, cv=cv)


def _coefficients(prob: _Problem, train: frozenset[int], choice: _Choice,
                  alphas: FloatArray) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Each target's coefficients on the columns of ``features(.., degree)`` (p x t, zero on
    the columns it does not use), degree the higher of the two, and its intercepts (t),
    fitted on the folds ``train`` at the chosen alpha."""
    degree = max(choice.degree.values())
    out: dict[str, tuple[FloatArray, FloatArray]] = {}
    for target in _TARGETS:
        d = choice.degree[target]
        coef, icpt = prob.fit_at(target, train, d, alphas, choice.alpha[target])
        b = np.zeros((n_features(degree), coef.shape[1]))
        b[model_columns(target, d, degree)] = coef
        out[target] = (b, icpt)
    return out


def _columns_of(degree: int, of_degree: int) -> IntArray:
    """Columns of ``features(.., degree)`` inside ``features(.., of_degree)`` (the contact
    model uses all of them)."""
    return model_columns("contact", degree, of_degree)


# ---------------------------------------------------------------------------------------------
# fitting and held-out scoring


@dataclass(frozen=True)
class CrossFit:
    """``cross_fit``: the model on every press, the held-out predictions and the choices.

    Attributes:
        model: Fitted on every sample, degrees and alphas by cross validation over all folds
            (None when not asked for).
        force_n, contact_mm: Held-out predictions of every sample (NaN: never held out).
        fold: Press fold of every sample (-1: never held out).
        degrees, alphas: The grid.
        cv_force, cv_contact: The final choice's cross-validation errors, degrees x alphas
            (mean absolute force error in N over the force range, mean contact error in mm;
            NaN without a final model).
        fold_choices: Per held-out fold ``(degree_force, alpha_force, degree_contact,
            alpha_contact)`` chosen on the other folds.
    """

    model: LearnedModel | None
    force_n: FloatArray
    contact_mm: FloatArray
    fold: IntArray
    degrees: tuple[int, ...]
    alphas: FloatArray
    cv_force: FloatArray
    cv_contact: FloatArray
    fold_choices: tuple[tuple[int, float, int, float], ...]


def cross_fit(samples: ProbeSamples, options: LearnedOptions, *, folds: int | None = None,
              seed: int | None = None, final: bool = True) -> CrossFit:
    """Nested press-fold cross validation, and the final model.

    Each fold is predicted by models fitted on the other folds, with degrees and alphas chosen
    by cross validation over those folds only. The final model (``final``) is fitted on every
    fold, degrees and alphas chosen over all of them.

    Args:
        samples: The probe samples (tared electrodes, pdc, true force and contact, presses).
        options: Grid (``degrees``, ``ridge_alphas``) and the force range (``max_force_n``).
        folds, seed: Instead of ``options.folds`` / ``options.seed``.
        final: Also fit the model on every press.

    Raises:
        FitError: Fewer than 3 press folds, or no sample in the force range.
    """
    k = options.folds if folds is None else folds
    s = options.seed if seed is None else seed
    degrees = tuple(sorted(options.degrees))
    alphas = np.asarray(sorted(options.ridge_alphas), np.float64)
    prob, ok, fold_ok = _problem(samples, degrees=degrees,
                                 max_force_n=options.max_force_n, folds=k, seed=s,
                                 max_fit_samples=options.max_fit_samples)
    m = len(samples)
    force_pred = np.full(m, np.nan)
    contact_pred = np.full((m, 3), np.nan)
    every = frozenset(range(prob.n_folds))
    for g in sorted(every):
        # every training set fold g is ever predicted by: the other folds less one (each
        # held-out fold's choice) and, for the final choice, all the other folds
        trains = [every - {f, g} for f in sorted(every - {g})] + ([every - {g}] if final else [])
        for target in _TARGETS:
            for d in degrees:
                prob.score(target, g, d, trains, alphas)
    fold_choices: list[tuple[int, float, int, float]] = []
    for f in sorted(every):
        train = every - {f}
        choice = _choose(prob, train, degrees, alphas)
        coef = _coefficients(prob, train, choice, alphas)
        rows = ok[fold_ok == f]  # every sample of the fold, fitted on or not
        degree = max(choice.degree.values())
        cols = _columns_of(degree, prob.degree)
        y = linear_predict(
            samples.electrodes[rows], samples.pdc[rows], degree, mean=prob.mean[cols],
            scale=prob.scale[cols], coef=np.hstack([coef["force"][0], coef["contact"][0]]),
            intercept=np.concatenate([coef["force"][1], coef["contact"][1]]))
        force_pred[rows] = np.maximum(y[:, 0], 0.0)
        contact_pred[rows] = project_to_surface(y[:, 1:], prob.radius_mm)
        fold_choices.append((choice.degree["force"], choice.alpha["force"],
                             choice.degree["contact"], choice.alpha["contact"]))
    model = None
    cv = {t: np.full((len(degrees), alphas.size), np.nan) for t in _TARGETS}
    if final:  # without a final model there is no final choice to make
        choice = _choose(prob, every, degrees, alphas)
        coef = _coefficients(prob, every, choice, alphas)
        model = _model(prob, coef, choice, samples=samples, heldout=heldout_summary(
            force_pred, contact_pred, samples, max_force_n=options.max_force_n))
        cv = choice.cv
    fold_all = np.full(m, -1, dtype=np.int64)
    fold_all[ok] = fold_ok
    return CrossFit(model=model, force_n=force_pred, contact_mm=contact_pred, fold=fold_all,
                    degrees=degrees, alphas=alphas, cv_force=cv["force"],
                    cv_contact=cv["contact"], fold_choices=tuple(fold_choices))


def _model(prob: _Problem, coef: dict[str, tuple[FloatArray, FloatArray]], choice: _Choice, *,
           samples: ProbeSamples, heldout: dict[str, float | None]) -> LearnedModel:
    degree = max(choice.degree.values())
    cols = _columns_of(degree, prob.degree)
    press = np.asarray(samples.press_id)
    fitted = prob.force[prob.force_rows]
    return LearnedModel(
        degree=degree, mean=rounded(prob.mean[cols]), scale=rounded(prob.scale[cols]),
        alpha_force=float(rounded(choice.alpha["force"])),
        coef_force=rounded(coef["force"][0][:, 0]),
        intercept_force=float(rounded(coef["force"][1][0])),
        alpha_contact=float(rounded(choice.alpha["contact"])),
        coef_contact=rounded(coef["contact"][0].T), intercept_contact=rounded(coef["contact"][1]),
        degree_force=choice.degree["force"], degree_contact=choice.degree["contact"],
        radius_mm=float(rounded(prob.radius_mm)),
        force_range_n=(float(rounded(fitted.min())), float(rounded(fitted.max()))),
        samples=int(prob.x.shape[0]), presses=int(np.unique(press[press >= 0]).size),
        heldout=heldout)


def force_metrics(pred_n: npt.ArrayLike, true_n: npt.ArrayLike) -> dict[str, float | None]:
    """``mean_abs_error_n``, ``median_abs_error_n``, ``rmse_n``, ``p95_abs_error_n`` over the
    finite pairs (None without any)."""
    from biotac_calib.evaluate.error_stats import error_figures

    f = error_figures(np.abs(np.asarray(pred_n, np.float64) - np.asarray(true_n, np.float64)))
    keys = ("mean_abs_error_n", "median_abs_error_n", "rmse_n", "p95_abs_error_n")
    return dict.fromkeys(keys) if f is None else dict(zip(keys, f[:4], strict=True))


def contact_metrics(errors_mm: npt.ArrayLike) -> dict[str, float | None]:
    """``mean_error_mm``, ``median_error_mm``, ``p95_error_mm`` over the finite errors."""
    from biotac_calib.evaluate.error_stats import error_figures

    f = error_figures(errors_mm)
    keys = ("mean_error_mm", "median_error_mm", "p95_error_mm")
    return dict.fromkeys(keys) if f is None else dict(zip(keys, (f[0], f[1], f[3]), strict=True))


def heldout_summary(force_pred: FloatArray, contact_pred: FloatArray, samples: ProbeSamples, *,
                    max_force_n: float) -> dict[str, float | None]:
    """The section's ``heldout`` figures: force over the fitted range (up to ``max_force_n``)
    and contact over every sample."""
    force = np.asarray(samples.normal_force_n, np.float64)
    in_range = force <= max_force_n
    fm = force_metrics(force_pred[in_range], force[in_range])
    cm = contact_metrics(np.linalg.norm(contact_pred - samples.contact_mm, axis=1))
    out: dict[str, float | None] = {
        f"force_{k}": (None if v is None else round(v, 6)) for k, v in fm.items()}
    out.update({f"contact_{k}": (None if v is None else round(v, 4)) for k, v in cm.items()})
    return out


def fit_learned(samples: ProbeSamples, options: LearnedOptions) -> LearnedModel:
    """The force and contact models on every press, with their held-out figures
    (``fit.learned.cross_fit``).

    Raises:
        FitError: Fewer than 3 press folds, or no sample in the force range.
    """
    model = cross_fit(samples, options).model
    assert model is not None
    return model


def heldout_predictions(samples: ProbeSamples, options: LearnedOptions, *, folds: int = 5,
                        seed: int = 0) -> tuple[FloatArray, FloatArray]:
    """Force (m, N) and contact (m x 3, mm, on the skin) of every sample, each press
    predicted by models fitted without it (degrees and alphas chosen without it too).

    Samples never held out (press id -1, non-finite values) come out NaN.

    Raises:
        FitError: Fewer than 3 press folds, or no sample in the force range.
    """
    fit = cross_fit(samples, options, folds=folds, seed=seed, final=False)
    return fit.force_n, fit.contact_mm
