"""pdc transfer functions (thesis 3.5.2): one line from pdc to normal force per electrode location.

Every sample is assigned to the electrode nearest its TRUE contact point (on the skin). The
linear range ends at the knee, where pdc saturates (the thesis saw it at about 2 N): the knee
is found from the data with a two-segment (hinge) fit of pdc against force, pooled over the
electrodes with a gain, an intercept and a second slope per electrode,

    pdc = a_g + b_g min(F, K) + c_g max(F - K, 0),

``K`` chosen by least squares on a grid (``knee_grid``). Below ``linear_fraction * K`` each
electrode location gets its line, fitted as pdc = a + g F (the force is the exact variable: the
F/T noise is a few mN while pdc varies with the press) and inverted into the transfer
F = newtons_per_count * pdc + intercept_newton.

Sparse data falls back to the thesis' five regions (fig. 3.25): an electrode with fewer than
``min_samples`` linear-range samples takes the line of its region's pooled samples (its
``source`` says ``region``; ``all`` if even the region is too sparse), and the knee is then
found with one gain per region instead of per electrode (``knee_source: regions``). When the
data cannot place the knee (too few samples above it, the best knee on the grid's edge, or no
flattening above it) the thesis' 2 N is taken (``knee_source: thesis``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from biotac_calib.calibration.sections.pdc_section import (  # noqa: F401  (re-exported)
    KNEE_SOURCES,
    LINE_SOURCES,
    PLAUSIBLE_INTERCEPT_NEWTON,
    PLAUSIBLE_NEWTONS_PER_COUNT,
    check_pdc_section,
    transfer_arrays,
)
from biotac_calib.core.errors import FitError, param
from biotac_calib.core.geometry import N_ELECTRODES, REGIONS, nearest_electrodes
from biotac_calib.core.yamlio import json_floats

if TYPE_CHECKING:
    from biotac_calib.fit.probe_samples import ProbeSamples

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

THESIS_KNEE_N = 2.0
"""Where the thesis saw pdc saturate on every region (3.5.2); the knee when the data cannot
place one."""
REGION_NAMES: tuple[str, ...] = tuple(REGIONS)
REGION_OF: IntArray = np.zeros(N_ELECTRODES, dtype=np.int64)
"""Region index (into ``REGION_NAMES``) of each electrode, 0-based electrodes."""
for _r, _name in enumerate(REGION_NAMES):
    REGION_OF[[e - 1 for e in REGIONS[_name]]] = _r


@dataclass(frozen=True)
class PdcFit:
    """The 19 transfer functions and the knee.

    Attributes:
        newtons_per_count: Transfer slope per electrode location (N per pdc count), 19.
        intercept_newton: Transfer intercept (N), 19.
        gain_counts_per_n: The fitted pdc gain, 1 / newtons_per_count (counts per N), 19.
        offset_counts: pdc at 0 N of the fitted line (counts), 19.
        samples: The location's own samples in the fitted range, 19.
        rmse_newton: RMSE of the transfer on those samples (N; NaN without samples), 19.
        source: Per location ``electrode``, ``region`` or ``all`` (``LINE_SOURCES``).
        linear_max_newton: The knee: upper end of the linear range (N).
        fit_max_newton: Largest force the lines were fitted on (N).
        min_force_n: Smallest force of the samples (N).
        knee_source: ``data``, ``regions`` or ``thesis`` (``KNEE_SOURCES``).
        knee_grid_n: Knees tried (N).
        knee_sse: Hinge residual sum of squares at each (counts^2; NaN if not tried).
        blend_newtons_per_count: The slopes refitted for eq. 3.14's blend at the estimated
            contact (``blend_slopes``; None: not fitted), 19; ``newtons_per_count`` stays the
            location's own line, the sensor's gain there.
        blend_contact: The contact estimate (method, exponent) the blend's slopes were fitted
            at: the estimator uses them only with that estimate (``transfer_arrays``).
    """

    newtons_per_count: FloatArray
    intercept_newton: FloatArray
    gain_counts_per_n: FloatArray
    offset_counts: FloatArray
    samples: IntArray
    rmse_newton: FloatArray
    source: tuple[str, ...]
    linear_max_newton: float
    fit_max_newton: float
    min_force_n: float
    knee_source: str
    knee_grid_n: FloatArray
    knee_sse: FloatArray
    blend_newtons_per_count: FloatArray | None = None
    blend_contact: dict[str, Any] | None = None

    def transfer(self, pdc: npt.ArrayLike) -> FloatArray:
        """Force (N) of every location's transfer for each pdc: m x 19, unclipped."""
        p = np.asarray(pdc, dtype=np.float64).reshape(-1, 1)
        return np.asarray(p * self.newtons_per_count + self.intercept_newton)

    def fallbacks(self) -> list[int]:
        """1-based electrodes whose line is not their own."""
        return [i + 1 for i, s in enumerate(self.source) if s != "electrode"]


def nearest_electrode(contact_mm: npt.ArrayLike) -> IntArray:
    """0-based electrode nearest each contact point (on the skin), m."""
    return nearest_electrodes(np.asarray(contact_mm, dtype=np.float64), 1)[0][:, 0]


def _hinge_normal(f: FloatArray, y: FloatArray, g: IntArray, n_groups: int, knees: FloatArray
                  ) -> tuple[FloatArray, FloatArray]:
    """Per knee and group the normal equations of pdc = a + b min(F, K) + c max(F - K, 0):
    (k x G x 3 x 3 matrices, k x G x 3 right-hand sides).

    From prefix sums of 1, F, F^2, y, F y over each group's samples sorted by force: below
    a knee min(F, K) = F and max(F - K, 0) = 0, above them K and F - K, so every sum splits at
    the knee's place in the sorted forces (one sort instead of a pass per knee).
    """
    m = np.zeros((knees.size, n_groups, 3, 3))
    v = np.zeros((knees.size, n_groups, 3))
    order = np.lexsort((f, g))
    fs, ys, gs = f[order], y[order], g[order]
    bounds = np.searchsorted(gs, np.arange(n_groups + 1))
    k = knees
    for grp in range(n_groups):
        lo, hi = int(bounds[grp]), int(bounds[grp + 1])
        if hi == lo:
            continue
        ff, yy = fs[lo:hi], ys[lo:hi]
        cum = np.zeros((5, ff.size + 1))
        cum[:, 1:] = np.cumsum(np.stack([np.ones_like(ff), ff, ff * ff, yy, ff * yy]), axis=1)
        below = cum[:, np.searchsorted(ff, k, side="right")]
        n_b, f_b, f2_b, y_b, fy_b = below
        n_a, f_a, f2_a, y_a, fy_a = cum[:, -1:] - below
        x2 = f_a - k * n_a
        m[:, grp, 0, 0] = n_b + n_a
        m[:, grp, 0, 1] = m[:, grp, 1, 0] = f_b + k * n_a
        m[:, grp, 0, 2] = m[:, grp, 2, 0] = x2
        m[:, grp, 1, 1] = f2_b + k * k * n_a
        m[:, grp, 1, 2] = m[:, grp, 2, 1] = k * x2
        m[:, grp, 2, 2] = f2_a - 2.0 * k * f_a + k * k * n_a
        v[:, grp, 0] = y_b + y_a
        v[:, grp, 1] = fy_b + k * y_a
        v[:, grp, 2] = fy_a - k * y_a
    return m, v


def hinge_fit(force_n: npt.ArrayLike, pdc: npt.ArrayLike, groups: npt.ArrayLike,
              knees_n: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The two-segment fit at each knee, pooled over groups.

    Per group g: pdc = a_g + b_g min(F, K) + c_g max(F - K, 0), by least squares (normal
    equations per group; a pseudo-inverse where a group has no sample above K).

    Args:
        force_n: Forces, m.
        pdc: Normalized pdc, m.
        groups: Group index of each sample (0-based), m.
        knees_n: Knees K to try (N), k.

    Returns:
        (k sums of squared residuals (counts^2), k x G x 3 coefficients a, b, c).
    """
    f = np.asarray(force_n, dtype=np.float64)
    y = np.asarray(pdc, dtype=np.float64)
    g = np.asarray(groups, dtype=np.int64)
    n_groups = int(g.max()) + 1 if g.size else 0
    knees = np.asarray(knees_n, dtype=np.float64).reshape(-1)
    m, v = _hinge_normal(f, y, g, n_groups, knees)
    coef = np.einsum("kgij,kgj->kgi", np.linalg.pinv(m, hermitian=True), v)
    sse = float(np.dot(y, y)) - np.einsum("kgi,kgi->k", coef, v)
    return np.asarray(sse, dtype=np.float64), np.asarray(coef, dtype=np.float64)


SATURATED_SLOPE_RATIO = 0.5
"""Above a real knee pdc rises at most this share of its slope below (the generator: ~0; a
straight line: 1). A best knee with a steeper second segment is noise, not saturation."""


def detect_knee(force_n: npt.ArrayLike, pdc: npt.ArrayLike, groups: npt.ArrayLike,
                knees_n: npt.ArrayLike, *, min_samples: int) -> tuple[float, bool, FloatArray]:
    """The knee of the two-segment fit over the grid (``hinge_fit``).

    Returns:
        (knee in N, whether the data placed it, the SSE per grid knee). Not placed: fewer than
        ``min_samples`` samples above the best knee, the best knee on the grid's edge, or no
        flattening there (second slope above ``SATURATED_SLOPE_RATIO`` of the first, samples
        weighted); the knee is then ``THESIS_KNEE_N``.
    """
    f = np.asarray(force_n, dtype=np.float64)
    g = np.asarray(groups, dtype=np.int64)
    grid = np.asarray(knees_n, dtype=np.float64).reshape(-1)
    if grid.size < 3 or int(np.count_nonzero(f > grid[0])) < min_samples:
        return THESIS_KNEE_N, False, np.full(grid.size, np.nan)
    sse, coef = hinge_fit(f, pdc, g, grid)
    best = int(np.argmin(sse))
    knee = float(grid[best])
    above = np.bincount(g[f > knee], minlength=coef.shape[1])
    b, c = coef[best, :, 1], coef[best, :, 2]
    ok = (above > 0) & (b > 0)
    ratio = float(np.sum(above[ok] * c[ok] / b[ok]) / max(int(above[ok].sum()), 1))
    if (best in (0, grid.size - 1) or int(above.sum()) < min_samples or not ok.any()
            or ratio > SATURATED_SLOPE_RATIO):
        return THESIS_KNEE_N, False, sse
    return knee, True, sse


LOW_RANGE_N = 1.0
"""The first lines of the residual knee are fitted up to here (every BioTac is linear there)."""
KNEE_BIN_N = 0.1
"""Width of the force bins the residual is followed in."""
MIN_BIN_PRESSES = 3


def _grouped_medians(values: FloatArray, keys: IntArray) -> tuple[IntArray, FloatArray]:
    """The median of ``values`` per distinct key (sorted keys): one sort, no loop."""
    order = np.lexsort((values, keys))
    k, v = keys[order], values[order]
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    counts = np.diff(np.r_[starts, k.size])
    lo = starts + (counts - 1) // 2
    hi = starts + counts // 2
    return k[starts], 0.5 * (v[lo] + v[hi])


def residual_knee(force_n: npt.ArrayLike, pdc: npt.ArrayLike, groups: npt.ArrayLike,
                  press_id: npt.ArrayLike, *, max_knee_n: float = 4.0) -> float | None:
    """The force above which pdc falls below its line by more than the press-to-press spread.

    Every press rises through the low forces, so each press gets its own line on
    [0.3 N, ``LOW_RANGE_N``] (one location, one press gain); a sample's deficit is
    ``1 - pdc / line(F)`` of its press. The press-to-press spread is the robust standard
    deviation of the log of the presses' slopes about their group's median slope: below the
    knee eq. 3.14's error is that spread, above it saturation costs more. In bins of
    ``KNEE_BIN_N`` the median over presses (at least ``MIN_BIN_PRESSES``) of their median
    deficit is followed up the forces; the knee is the lower edge of the first bin from
    which it exceeds the spread in every bin above. None: it never does (no saturation in the
    data, or too few presses).
    """
    f = np.asarray(force_n, dtype=np.float64)
    p = np.asarray(pdc, dtype=np.float64)
    g = np.asarray(groups, dtype=np.int64)
    press = np.asarray(press_id, dtype=np.int64)
    low = (f >= 0.3) & (f <= LOW_RANGE_N) & (press >= 0)
    # each press's least-squares line from its sums (one pass, not one solve a press)
    n_p = int(press.max()) + 1 if press.size else 1
    pl, fl, yl = press[low], f[low], p[low]
    cnt = np.bincount(pl, minlength=n_p).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        mf = np.bincount(pl, fl, n_p) / cnt
        my = np.bincount(pl, yl, n_p) / cnt
        sxx = np.bincount(pl, fl * fl, n_p) - cnt * mf * mf
        sxy = np.bincount(pl, fl * yl, n_p) - cnt * mf * my
        b_all = sxy / sxx
    # each press's location: the group most of its low-force samples are nearest
    n_g = int(g.max()) + 1 if g.size else 1
    pairs, counts = np.unique(pl * n_g + g[low], return_counts=True)
    order = np.lexsort((-counts, pairs // n_g))
    first = order[np.r_[True, np.diff((pairs // n_g)[order]) != 0]]
    g_of = np.zeros(n_p, np.int64)
    g_of[pairs[first] // n_g] = pairs[first] % n_g
    lines: dict[int, tuple[float, float, int]] = {
        i: (float(my[i] - b_all[i] * mf[i]), float(b_all[i]), int(g_of[i]))
        for i in np.flatnonzero((cnt >= 10) & (sxx > 0) & (b_all > 0)).tolist()}
    if len(lines) < 3 * MIN_BIN_PRESSES:
        return None
    ids = np.array(list(lines), dtype=np.int64)
    slope = np.array([lines[i][1] for i in ids.tolist()])
    group = np.array([lines[i][2] for i in ids.tolist()])
    rel = np.log(slope)
    for k in np.unique(group).tolist():
        rel[group == k] -= np.median(rel[group == k])
    spread = max(1.4826 * float(np.median(np.abs(rel - np.median(rel)))), 0.01)
    has = np.isin(press, ids)
    offset = np.zeros(int(press.max()) + 1 if press.size else 1)
    gain = np.ones_like(offset)
    offset[ids], gain[ids] = [lines[i][0] for i in ids.tolist()], slope
    deficit = np.where(has, 1.0 - p / np.maximum(offset[np.maximum(press, 0)]
                                                 + gain[np.maximum(press, 0)] * f, 1e-9), np.nan)
    edges = np.arange(LOW_RANGE_N, min(max_knee_n, float(f.max())), KNEE_BIN_N)
    above = []
    inside = has & (f >= LOW_RANGE_N) & (f < LOW_RANGE_N + edges.size * KNEE_BIN_N)
    if inside.any():
        # every (bin, press) median at once, then the median over the presses of each bin
        b = np.minimum(((f[inside] - LOW_RANGE_N) / KNEE_BIN_N).astype(np.int64),
                       edges.size - 1)
        keys, med = _grouped_medians(deficit[inside], b * (int(press.max()) + 1)
                                     + press[inside])
        bins = keys // (int(press.max()) + 1)
        for j in np.unique(bins).tolist():
            of_bin = med[bins == j]
            if of_bin.size >= MIN_BIN_PRESSES:
                above.append((float(edges[j]), float(np.median(of_bin)) > spread))
    for i, (lo, exceeds) in enumerate(above):
        if exceeds and all(e for _, e in above[i:]):
            return round(lo, 6)
    return None


def _line(force_n: FloatArray, pdc: FloatArray) -> tuple[float, float] | None:
    """(offset counts, gain counts/N) of pdc = a + g F, or None if g is not > 0."""
    if force_n.size < 2 or np.ptp(force_n) <= 0:
        return None
    a = np.stack([np.ones_like(force_n), force_n], axis=1)
    (offset, gain), *_ = np.linalg.lstsq(a, pdc, rcond=None)
    return (float(offset), float(gain)) if gain > 0 and math.isfinite(gain) else None


def fit_pdc(
    samples: ProbeSamples,
    *,
    min_samples: int = 50,
    knee_grid_n: Sequence[float] | npt.ArrayLike | None = None,
    linear_fraction: float = 0.9,
    electrode: npt.ArrayLike | None = None,
) -> PdcFit:
    """Knee and the 19 transfer functions from pdc to normal force (thesis 3.5.2).

    Args:
        samples: The probe samples (``fit.samples.probe_samples``); their smallest force is
            the bottom of the linear range.
        min_samples: Least own linear-range samples of a location for its own line.
        knee_grid_n: Knees to try (N; default 1.0 .. 4.0 by 0.05).
        linear_fraction: Lines are fitted on forces up to this share of the knee.
        electrode: The 0-based electrode nearest each sample's true contact, if known
            (default: ``nearest_electrode`` of the samples' contacts).

    Raises:
        FitError: Fewer than ``min_samples`` samples in the fitted range altogether.
    """
    grid = (np.round(np.arange(1.0, 4.0 + 1e-9, 0.05), 9) if knee_grid_n is None
            else np.asarray(knee_grid_n, dtype=np.float64))
    f = np.asarray(samples.normal_force_n, dtype=np.float64)
    p = np.asarray(samples.pdc, dtype=np.float64)
    near = (nearest_electrode(samples.contact_mm) if electrode is None
            else np.asarray(electrode, dtype=np.int64))
    per_electrode = np.bincount(near, minlength=N_ELECTRODES)
    dense = bool(np.all(per_electrode >= min_samples))
    groups = near if dense else REGION_OF[near]
    knee, placed, sse = detect_knee(f, p, groups, grid, min_samples=min_samples)
    # the knee: where the residual outgrows the press-to-press spread (the hinge of the two
    # lines' intersection is later than that on a soft saturation); the hinge where it cannot
    found = residual_knee(f, p, groups, samples.press_id, max_knee_n=float(grid[-1]))
    if found is not None:
        knee, placed = found, True
    knee_source = "thesis" if not placed else "data" if dense else "regions"
    top = linear_fraction * knee
    low = float(f.min()) if f.size else 0.0
    lin = f <= top
    if int(lin.sum()) < min_samples:
        raise FitError(f"only {int(lin.sum())} samples between {low:.2f} "
                       f"and {top:.2f} N for the pdc transfers; record more presses below the "
                       f"knee or lower {param('min_samples')}")
    pooled = _line(f[lin], p[lin])
    if pooled is None:
        raise FitError("pdc does not rise with the force in the linear range; check that "
                       f"{param('sensor_id')} is the probed sensor")
    lines: list[tuple[float, float]] = []
    source: list[str] = []
    for i in range(N_ELECTRODES):
        own = lin & (near == i)
        line = _line(f[own], p[own]) if int(own.sum()) >= min_samples else None
        src = "electrode"
        if line is None:
            region = lin & (REGION_OF[near] == REGION_OF[i])
            line = _line(f[region], p[region]) if int(region.sum()) >= min_samples else None
            src = "region"
        if line is None:
            line, src = pooled, "all"
        lines.append(line)
        source.append(src)
    offset = np.array([a for a, _ in lines])
    gain = np.array([g for _, g in lines])
    npc, intercept = 1.0 / gain, -offset / gain
    own_n = np.bincount(near[lin], minlength=N_ELECTRODES).astype(np.int64)
    resid = (npc[near] * p + intercept[near] - f)[lin]
    sq = np.bincount(near[lin], weights=resid**2, minlength=N_ELECTRODES)
    with np.errstate(invalid="ignore", divide="ignore"):
        rmse = np.where(own_n > 0, np.sqrt(sq / np.maximum(own_n, 1)), np.nan)
    return PdcFit(newtons_per_count=npc, intercept_newton=intercept, gain_counts_per_n=gain,
                  offset_counts=offset, samples=own_n, rmse_newton=rmse, source=tuple(source),
                  linear_max_newton=float(knee), fit_max_newton=float(top),
                  min_force_n=low, knee_source=knee_source,
                  knee_grid_n=grid, knee_sse=sse)


BLEND_MIN_WEIGHT = 20.0
"""Least summed blend weight (in samples) of a location for its slope to be refitted."""


def blend_slopes(fit: PdcFit, pdc: npt.ArrayLike, force_n: npt.ArrayLike,
                 contact_mm: npt.ArrayLike, contact: Mapping[str, Any]) -> PdcFit:
    """``fit`` with the slopes refitted for eq. 3.14's blend at the contacts it will be given
    (``blend_newtons_per_count``; the per-location lines are kept).

    Eq. 3.14 blends the transfers of the 3 electrodes nearest the contact by inverse
    distance, but ``fit_pdc`` fits each location's line on the samples nearest it: where the
    gain field peaks (the pad centre) or falls (the tip), the blend of those lines is biased,
    by 10-20 % at the pad centre on the simulated sensors. Here the 19 slopes (the intercepts
    kept) are the least-squares ones of the blended force on the linear-range samples, with
    the blend weights at ``contact_mm`` (the contact the runtime estimates from the
    electrodes, when the calibration has a contact section). A location blended into less
    than ``BLEND_MIN_WEIGHT`` samples, or whose refitted slope is not positive, keeps its own.

    Args:
        fit: The per-location fit.
        pdc, force_n: The samples' normalized pdc and true normal force.
        contact_mm: The contact of each sample eq. 3.14 is to be used at (m x 3).
        contact: The contact section that estimated ``contact_mm`` (its method and exponent
            are kept with the slopes).
    """
    from biotac_calib.estimators.force_idw import idw_neighbours, idw_weights

    p = np.asarray(pdc, dtype=np.float64).reshape(-1)
    f = np.asarray(force_n, dtype=np.float64).reshape(-1)
    idx, dist = idw_neighbours(contact_mm)
    lin = (f >= fit.min_force_n) & (f <= fit.fit_max_newton) & np.all(np.isfinite(dist), axis=1)
    idx, dist, p, f = idx[lin], dist[lin], p[lin], f[lin]
    w = idw_weights(dist)
    w /= w.sum(axis=1, keepdims=True)
    m = p.size
    design = np.zeros((m, N_ELECTRODES))
    rows = np.repeat(np.arange(m), idx.shape[1])
    np.add.at(design, (rows, idx.ravel()), (w * p[:, None]).ravel())
    weight = np.zeros(N_ELECTRODES)
    np.add.at(weight, idx.ravel(), w.ravel())
    target = f - np.sum(w * fit.intercept_newton[idx], axis=1)
    free = weight >= BLEND_MIN_WEIGHT
    import dataclasses

    npc = fit.newtons_per_count.copy()
    if free.any():
        fixed = design[:, ~free] @ npc[~free]
        sol, *_ = np.linalg.lstsq(design[:, free], target - fixed, rcond=None)
        ok = np.isfinite(sol) & (sol > 0) & (sol <= PLAUSIBLE_NEWTONS_PER_COUNT)
        npc[np.flatnonzero(free)[ok]] = sol[ok]
    return dataclasses.replace(fit, blend_newtons_per_count=npc,
                               blend_contact=blend_key(contact))


def blend_key(contact: Mapping[str, Any]) -> dict[str, Any]:
    """What of a contact section the blend's slopes depend on: its method and exponent."""
    return {"method": str(contact["method"]), "exponent": round(float(contact["exponent"]), 6)}


def pdc_section(fit: PdcFit) -> dict[str, Any]:
    """The ``sensors.<id>.pdc`` section: the 19 transfers (F = newtons_per_count * pdc +
    intercept_newton), the knee, the samples and RMSE per location, and where each came from."""
    return {
        "newtons_per_count": json_floats(fit.newtons_per_count),
        "intercept_newton": json_floats(fit.intercept_newton),
        "linear_max_newton": round(fit.linear_max_newton, 6),
        "fit_max_newton": round(fit.fit_max_newton, 6),
        "min_force_n": round(fit.min_force_n, 6),
        "samples": [int(n) for n in fit.samples],
        "rmse_newton": json_floats(fit.rmse_newton, 6),
        "knee_source": fit.knee_source,
        "source": list(fit.source),
        **({"blend_newtons_per_count": json_floats(fit.blend_newtons_per_count),
            "blend_contact": dict(fit.blend_contact or {})}
           if fit.blend_newtons_per_count is not None else {}),
    }








