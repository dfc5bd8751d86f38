"""Fit a sensor model (``sim.sensor_model``) to a probe session, and score it on held-out presses.

What is fitted, from the probed sensor's raw counts and the rig's ground truth:

1. **Press windows.** Each press from 0.6 s before its first sample to 1.2 s after its last
   (clipped halfway to the neighbouring presses), so the rise from 0 N and the creep after
   the release are in it. The response is the raw count minus its mean over the window's
   first 0.2 s (the probe not touching yet: a press whose force is above 0.05 N there is
   left out and counted). The force is the truth's normal force (NaN, negative: 0), the
   contact point the truth's, or the press's mean where a sample has none.
2. **Static weights** by ridge least squares of the response on the features, at first
   without lags.
3. **Dynamics** by a grid search: for each fast and slow electrode lag the creep fraction
   is the least-squares one (the prediction is linear in it), clipped to 0..0.8; pdc's lag
   on its own grid. Then the weights once more on the lagged features, and the lags once
   more on those weights.
4. **Press-to-press spread**: per press, the gain that scales the prediction onto the data
   (least squares over the samples above 0.3 N); the spread is the robust (MAD) standard
   deviation of its log, for the electrodes and for pdc.
5. **Noise and idle counts** from the idle samples at least 1 s away from any press window:
   the noise is the standard deviation of first differences over sqrt(2) (blind to slow
   drift), less the rounding's 1/12 count^2 variance; the idle counts are the medians.

Fidelity (``fidelity``): with the dynamics fixed, the weights are fitted again on all but one
press fold and the held-out fold predicted, at each ridge penalty of ``RIDGE_GRID``; the one
with the least held-out error (electrodes and pdc each) gives the model's weights. Per
channel, the root-mean-square error over the held-out samples in contact (force > 0.05 N),
next to the sensor's noise and next to a constant response (the training presses' mean
response in contact).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from biotac_calib.core.errors import FitError, param
from biotac_calib.core.geometry import N_ELECTRODES
from biotac_calib.core.yamlio import load_yaml
from biotac_calib.sim.sensor_model import (
    CHANNELS,
    SensorModel,
    dump_sensor_model,
    features,
    lag_coefficient,
)

if TYPE_CHECKING:
    from biotac_calib.fit.probe_samples import ProbeSamples

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

PRE_S = 0.6
POST_S = 1.2
BASE_S = 0.2
TOUCH_N = 0.05
SCORE_N = 0.3
IDLE_GAP_S = 1.0
FAST_GRID_S = (0.0, 0.01, 0.02, 0.03, 0.05, 0.08, 0.12)
SLOW_GRID_S = (0.15, 0.25, 0.4, 0.6, 1.0, 1.6)
PDC_GRID_S = (0.0, 0.005, 0.01, 0.02, 0.04, 0.08)
MAX_CREEP = 0.8
QUANTIZATION_VAR = 1.0 / 12.0
DEFAULT_KNOTS_N = (0.0, 0.75, 1.5, 2.25, 3.0)
RIDGE_GRID = (1e-5, 1e-4, 1e-3, 1e-2, 1e-1)
"""Ridge penalties tried (relative to the mean feature energy): few presses need more."""


@dataclass(frozen=True)
class _Windows:
    """The press windows, concatenated: response y (n x 20), force, points, window bounds."""

    y: FloatArray
    force_n: FloatArray
    points_mm: FloatArray
    bounds: IntArray          # w x 2, start/stop rows in the concatenation
    press: IntArray           # w, the press index of each window
    dt_s: float


def _press_windows(samples: ProbeSamples, presses: npt.ArrayLike | None
                   ) -> tuple[_Windows, FloatArray, dict[str, int]]:
    truth, rep = samples.truth, samples.replay
    if truth is None or rep is None:
        raise FitError("the probe samples carry no ground truth or replay; take them with "
                       "probe_samples")
    t = np.asarray(truth.t_ns, dtype=np.int64)
    dt = float(np.median(np.diff(t))) * 1e-9 if t.size > 1 else 0.01
    raw = np.column_stack([np.asarray(rep.raw_electrodes, np.float64),
                           np.asarray(rep.raw_pdc, np.float64)])
    if raw.shape[1] != CHANNELS:
        raise FitError(f"sensor {samples.sensor_id} has {raw.shape[1] - 1} electrodes; a "
                       f"sensor model needs a {N_ELECTRODES}-electrode BioTac")
    force = np.nan_to_num(np.asarray(truth.normal_force_n, np.float64), nan=0.0)
    force = np.maximum(force, 0.0)
    contact = np.asarray(truth.contact_mm, np.float64)
    wanted = None if presses is None else {int(p) for p in np.asarray(presses).ravel()}
    pre, post, base = round(PRE_S / dt), round(POST_S / dt), max(2, round(BASE_S / dt))
    plist = truth.presses
    ys, fs, ps, bounds, ids = [], [], [], [], []
    counts = {"presses": 0, "left_out_touching": 0, "left_out_no_point": 0}
    row = 0
    for k, pr in enumerate(plist):
        if wanted is not None and pr.index not in wanted:
            continue
        lo_lim = 0 if k == 0 else (plist[k - 1].last + pr.first) // 2
        hi_lim = raw.shape[0] if k == len(plist) - 1 else (pr.last + plist[k + 1].first) // 2
        a, b = max(lo_lim, pr.first - pre), min(hi_lim, pr.last + 1 + post)
        mean_point = np.asarray(pr.mean_contact_mm, np.float64)
        if not np.all(np.isfinite(mean_point)):
            counts["left_out_no_point"] += 1
            continue
        if b - a < 2 * base or np.any(force[a:a + base] > TOUCH_N):
            counts["left_out_touching"] += 1
            continue
        y = raw[a:b] - raw[a:a + base].mean(axis=0)
        pts = contact[a:b].copy()
        bad = ~np.all(np.isfinite(pts), axis=1)
        pts[bad] = mean_point
        ys.append(y)
        fs.append(force[a:b])
        ps.append(pts)
        bounds.append((row, row + b - a))
        ids.append(pr.index)
        row += b - a
        counts["presses"] += 1
    if not ys:
        raise FitError(f"no press of sensor {samples.sensor_id} to fit a sensor model on "
                       f"({counts['left_out_touching']} touching at their start, "
                       f"{counts['left_out_no_point']} without a contact point)")
    windows = _Windows(y=np.concatenate(ys), force_n=np.concatenate(fs),
                       points_mm=np.concatenate(ps), bounds=np.asarray(bounds, np.int64),
                       press=np.asarray(ids, np.int64), dt_s=dt)
    idle = np.ones(raw.shape[0], dtype=bool)
    gap = round(IDLE_GAP_S / dt)
    for pr in plist:
        idle[max(0, pr.first - pre - gap):pr.last + 1 + post + gap] = False
    idle &= force < 0.02
    tdc = np.asarray(rep.raw_tdc, np.float64)
    return windows, np.column_stack([raw, tdc])[idle], counts


def _lagged(x: FloatArray, bounds: IntArray, a: float) -> FloatArray:
    """First-order lag of the columns of ``x``, each window starting at rest."""
    if a == 0.0:
        return x
    out = np.empty_like(x)
    for s, e in bounds.tolist():
        out[s:e] = lfilter([1.0 - a], [1.0, -a], x[s:e], axis=0)
    return out


def _solve(g: FloatArray, b: FloatArray, ridge: float) -> FloatArray:
    """Ridge solution from the Gram matrix, the penalty relative to its mean diagonal."""
    lam = ridge * float(np.trace(g)) / g.shape[0]
    out: FloatArray = np.linalg.solve(g + lam * np.eye(g.shape[0]), b)
    return out


def _ridge(x: FloatArray, y: FloatArray, ridge: float) -> FloatArray:
    return _solve(x.T @ x, x.T @ y, ridge)


@dataclass(frozen=True)
class _Dynamics:
    fast_s: float
    slow_s: float
    creep: float
    pdc_s: float


def _fit_dynamics(pred: FloatArray, w: _Windows) -> _Dynamics:
    """The lags that bring the static prediction closest to the data (grid search; the creep
    fraction in closed form, the prediction being linear in it)."""
    e, ye = pred[:, :N_ELECTRODES], w.y[:, :N_ELECTRODES]
    fast = {t: _lagged(e, w.bounds, lag_coefficient(w.dt_s, t)) for t in FAST_GRID_S}
    slow = {t: _lagged(e, w.bounds, lag_coefficient(w.dt_s, t)) for t in SLOW_GRID_S}
    best = (np.inf, 0.0, SLOW_GRID_S[0], 0.0)
    for tf, lf in fast.items():
        r = ye - lf
        for ts, ls in slow.items():
            d = ls - lf
            den = float(np.sum(d * d))
            c = float(np.clip(np.sum(d * r) / den, 0.0, MAX_CREEP)) if den > 0 else 0.0
            err = float(np.sum((r - c * d) ** 2))
            if err < best[0]:
                best = (err, tf, ts, c)
    p, yp = pred[:, N_ELECTRODES:], w.y[:, N_ELECTRODES:]
    errs = [float(np.sum((yp - _lagged(p, w.bounds, lag_coefficient(w.dt_s, tau))) ** 2))
            for tau in PDC_GRID_S]
    return _Dynamics(fast_s=best[1], slow_s=best[2], creep=best[3],
                     pdc_s=PDC_GRID_S[int(np.argmin(errs))])


@dataclass(frozen=True)
class _Design:
    """The lagged features of the electrodes and of pdc for one set of lags."""

    electrodes: FloatArray
    pdc: FloatArray


def _design(x: FloatArray, w: _Windows, dyn: _Dynamics) -> _Design:
    lagged: dict[float, FloatArray] = {}

    def lag(tau: float) -> FloatArray:
        # the features are the bulk of the work: each lag of them once
        if tau not in lagged:
            lagged[tau] = _lagged(x, w.bounds, lag_coefficient(w.dt_s, tau))
        return lagged[tau]

    xe = lag(dyn.fast_s) if dyn.creep == 0 else (
        (1.0 - dyn.creep) * lag(dyn.fast_s) + dyn.creep * lag(dyn.slow_s))
    return _Design(electrodes=xe, pdc=lag(dyn.pdc_s))


def _predict(d: _Design, weights: FloatArray) -> FloatArray:
    return np.column_stack([d.electrodes @ weights[:, :N_ELECTRODES],
                            d.pdc @ weights[:, N_ELECTRODES:]])


def _rows_of(w: _Windows, keep: npt.NDArray[np.bool_]) -> IntArray:
    """Rows of the windows where ``keep`` (per window) holds."""
    parts = [np.arange(s, e) for (s, e), k in zip(w.bounds.tolist(), keep.tolist(),
                                                   strict=True) if k]
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)


def _gain_spread(pred: FloatArray, w: _Windows) -> tuple[float, float]:
    logs: list[list[float]] = [[], []]
    for s, e in w.bounds.tolist():
        on = w.force_n[s:e] > SCORE_N
        for j, cols in enumerate((slice(0, N_ELECTRODES), slice(N_ELECTRODES, CHANNELS))):
            p, y = pred[s:e][on, cols].ravel(), w.y[s:e][on, cols].ravel()
            den = float(p @ p)
            g = float(p @ y) / den if den > 0 else 0.0
            if g > 0:
                logs[j].append(float(np.log(g)))
    out = []
    for v in logs:
        arr = np.asarray(v)
        out.append(float(1.4826 * np.median(np.abs(arr - np.median(arr)))) if arr.size >= 3
                   else 0.0)
    return out[0], out[1]


def _noise_and_idle(idle: FloatArray) -> tuple[FloatArray, FloatArray]:
    if idle.shape[0] < 50:
        raise FitError(f"only {idle.shape[0]} idle samples away from the presses; record "
                       "a few seconds without contact before or after the presses")
    var = np.var(np.diff(idle, axis=0), axis=0) / 2.0
    noise = np.sqrt(np.maximum(var - QUANTIZATION_VAR, 0.0))
    return noise, np.median(idle, axis=0)


def _fold_fits(d: _Design, w: _Windows, folds: int, seed: int
               ) -> tuple[FloatArray, FloatArray, FloatArray, tuple[float, float]]:
    """The ridge penalty of the electrodes and of pdc (each the one of ``RIDGE_GRID`` with
    the least held-out error in contact), the weights on all presses at it, and each press
    fold's held-out prediction and constant baseline (from the other folds)."""
    from biotac_calib.fit.exponent import press_folds

    fold = press_folds(w.press, folds=folds, seed=seed)
    pred = np.full_like(w.y, np.nan)
    const = np.full_like(w.y, np.nan)
    touch = w.force_n > TOUCH_N
    rows = [_rows_of(w, fold == k) for k in range(folds)]
    scored = [k for k in range(folds) if 0 < rows[k].size < w.y.shape[0]]
    groups = ((d.electrodes, slice(0, N_ELECTRODES)), (d.pdc, slice(N_ELECTRODES, CHANNELS)))
    weights, chosen = [], []
    for x, cols in groups:
        # one Gram matrix per fold: a training set's is the total less its fold's
        per_fold = [(x[r].T @ x[r], x[r].T @ w.y[r, cols]) for r in rows]
        g_all = np.sum([g for g, _ in per_fold], axis=0)
        b_all = np.sum([b for _, b in per_fold], axis=0)
        best: tuple[float, float, dict[int, FloatArray]] = (np.inf, RIDGE_GRID[0], {})
        for ridge in RIDGE_GRID:
            held: dict[int, FloatArray] = {}
            sse = 0.0
            for k in scored:
                coef = _solve(g_all - per_fold[k][0], b_all - per_fold[k][1], ridge)
                held[k] = x[rows[k]] @ coef
                on = touch[rows[k]]
                sse += float(np.sum((held[k][on] - w.y[rows[k]][on][:, cols]) ** 2))
            if sse < best[0]:
                best = (sse, ridge, held)
        for k, values in best[2].items():
            pred[rows[k], cols] = values
        chosen.append(best[1])
        weights.append(_solve(g_all, b_all, best[1]))
    for k in scored:
        train = np.concatenate([rows[j] for j in range(folds) if j != k])
        const[rows[k]] = w.y[train][touch[train]].mean(axis=0)
    return np.column_stack(weights), pred, const, (chosen[0], chosen[1])


def _fidelity(w: _Windows, pred: FloatArray, const: FloatArray, noise: FloatArray, folds: int
              ) -> dict[str, Any]:
    touch = w.force_n > TOUCH_N
    m = touch & np.all(np.isfinite(pred), axis=1)
    if not m.any():
        raise FitError("no held-out sample in contact to score the sensor model on; record "
                       "more presses")
    rmse = np.sqrt(np.mean((pred[m] - w.y[m]) ** 2, axis=0))
    base = np.sqrt(np.mean((const[m] - w.y[m]) ** 2, axis=0))
    names = [f"E{i + 1}" for i in range(N_ELECTRODES)] + ["pdc"]
    e = slice(0, N_ELECTRODES)
    return {
        "folds": folds,
        "samples": int(m.sum()),
        "channels": {n: {"rmse": round(float(r), 3), "constant_rmse": round(float(b), 3),
                         "noise": round(float(s), 3)}
                     for n, r, b, s in zip(names, rmse, base, noise[:CHANNELS], strict=True)},
        "electrodes_median_rmse": round(float(np.median(rmse[e])), 3),
        "electrodes_median_constant_rmse": round(float(np.median(base[e])), 3),
        "electrodes_median_noise": round(float(np.median(noise[e])), 3),
        "pdc_rmse": round(float(rmse[N_ELECTRODES]), 3),
        "pdc_constant_rmse": round(float(base[N_ELECTRODES]), 3),
        "pdc_noise": round(float(noise[N_ELECTRODES]), 3),
    }


def fit_sensor_model(samples: ProbeSamples, *, presses: npt.ArrayLike | None = None,
                     kernel_mm: float = 2.5, force_knots_n: Sequence[float] = DEFAULT_KNOTS_N,
                     ridge: float = 1e-4, folds: int = 5, seed: int = 0,
                     source: dict[str, Any] | None = None) -> SensorModel:
    """A sensor model of the probed sensor (see the module docstring for the steps).

    Args:
        samples: The probe session's samples with their truth and replay (``probe_samples``).
        presses: The press indices to fit on (None: all): ``report`` fits the model on
            presses disjoint from those of the calibration it verifies.
        kernel_mm: Width of the point kernels.
        force_knots_n: Hinge knots of the force part (rising from 0).
        ridge: Ridge penalty of the first two fits, which only steer the lags (relative to the
            mean feature energy); the final weights take the one of ``RIDGE_GRID`` with the
            least held-out error (chosen on the fidelity's own folds: a mild optimism of the
            fidelity, five candidates on thousands of samples).
        folds: Press folds of the held-out fidelity.
        seed: Seed of the press folds.
        source: Provenance to store in the model.

    Raises:
        FitError: No press to fit on, too few idle samples, no held-out sample in contact.
    """
    knots = np.asarray(force_knots_n, dtype=np.float64)
    if knots.ndim != 1 or knots.size == 0 or knots[0] != 0 or np.any(np.diff(knots) <= 0):
        raise FitError(f"{param('force_knots_n')} must rise from 0, not {list(force_knots_n)}")
    w, idle, counts = _press_windows(samples, presses)
    if w.press.size < 2 * folds:
        raise FitError(f"only {w.press.size} presses to fit a sensor model on; it needs at "
                       f"least {2 * folds} (two per fold of {param('folds')})")
    max_force = float(np.max(w.force_n))
    x = features(w.points_mm, w.force_n, kernel_mm, knots, max_force)
    # the first two fits only steer the lags: every third sample is enough for them
    sub = np.arange(0, x.shape[0], 3)
    static = x @ _ridge(x[sub], w.y[sub], ridge)
    dyn = _fit_dynamics(static, w)
    first = _design(x, w, dyn)
    weights = np.column_stack([_ridge(first.electrodes[sub], w.y[sub, :N_ELECTRODES], ridge),
                               _ridge(first.pdc[sub], w.y[sub, N_ELECTRODES:], ridge)])
    dyn = _fit_dynamics(x @ weights, w)
    design = _design(x, w, dyn)
    weights, held_pred, held_const, ridges = _fold_fits(design, w, folds, seed)
    spread = _gain_spread(_predict(design, weights), w)
    noise, idle_counts = _noise_and_idle(idle)
    fidelity = _fidelity(w, held_pred, held_const, noise, folds)
    fidelity["ridge"] = {"electrodes": ridges[0], "pdc": ridges[1]}
    points = np.asarray([p.mean_contact_mm for p in samples.truth.presses  # type: ignore[union-attr]
                         if p.index in set(w.press.tolist())], np.float64)
    src = dict(source or {})
    src.update({"presses": int(w.press.size), "samples": int(w.y.shape[0]), **{
        k: v for k, v in counts.items() if k != "presses"}})
    model = SensorModel(
        sensor=samples.sensor_id, kernel_mm=float(kernel_mm), force_knots_n=knots,
        max_force_n=round(max_force, 4), weights=weights,
        electrode_fast_s=dyn.fast_s, electrode_slow_s=dyn.slow_s,
        creep_fraction=round(dyn.creep, 4), pdc_lag_s=dyn.pdc_s,
        gain_spread=(round(spread[0], 4), round(spread[1], 4)), noise=np.round(noise, 4),
        idle=np.round(idle_counts, 2), press_points_mm=np.round(points, 3),
        fidelity=fidelity, source=src)
    # the model in memory is the one its file holds (6 significant digits)
    return SensorModel.from_dict(load_yaml(dump_sensor_model(model)))
