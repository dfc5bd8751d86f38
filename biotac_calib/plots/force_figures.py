"""Plots of the normal-force estimation (thesis figs. 3.24-3.27). Agg backend, atomic PNGs.

``plot_pdc_run`` draws a ``PdcRun``'s figures; ``plot_force_traces`` and
``plot_force_error_histograms`` take plain arrays so ``evaluate`` draws its estimators with them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, REGIONS, SKIN_RADIUS_MM
from biotac_calib.core.saved_runs import thin
from biotac_calib.plots import save_png
from biotac_calib.plots.contact_figures import unroll

if TYPE_CHECKING:
    from biotac_calib.jobs.fit_pdc_job import PdcRun

DPI = 110
PANEL_POINTS = 1500
"""Samples of one electrode a pdc-vs-force panel scatters at most (a constant stride)."""
COLORS = {"true": "tab:red", "idw_true_contact": "tab:cyan", "idw_estimated_contact": "tab:green",
          "learned": "tab:purple", "plain_ridge": "tab:gray"}
LABELS = {"true": "F/T sensor (truth)", "idw_true_contact": "eq. 3.14 at the true contact",
          "idw_estimated_contact": "eq. 3.14 at the estimated contact",
          "plain_ridge": "plain quadratic ridge (baseline)"}


def plot_pdc_vs_force(run: PdcRun, path: str | Path) -> Path:
    """Fig. 3.25: pdc against the true force per region, each electrode location's samples and
    transfer line (over 0 N to the knee; dashed where it is its region's line) in its own
    colour, the knee dotted; last panel, the knee search's residuals."""
    fit = run.fit
    fig, axes = plt.subplots(2, 3, figsize=(14, 8.2))
    # a fixed layout: the constrained one costs seconds here
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.07, top=0.92, wspace=0.25, hspace=0.3)
    knee, f_max = fit.linear_max_newton, float(np.max(run.force_n, initial=fit.linear_max_newton))
    p_lo = min(0.0, float(np.min(run.pdc, initial=0.0)))
    p_hi = float(np.max(run.pdc, initial=1.0)) * 1.05
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (region, members) in zip(axes.flat, REGIONS.items(), strict=False):
        for j, e in enumerate(members):
            i, color = e - 1, cycle[j % len(cycle)]
            idx = np.flatnonzero(run.electrode == i)
            idx = idx[thin(idx.size, PANEL_POINTS)]
            ax.scatter(run.force_n[idx], run.pdc[idx], s=2, color=color, lw=0, alpha=0.35)
            f_line = np.array([0.0, knee])
            own = fit.source[i] == "electrode"
            ax.plot(f_line, fit.offset_counts[i] + fit.gain_counts_per_n[i] * f_line, color=color,
                    lw=1.8, ls="-" if own else "--",
                    label=f"E{e}: {fit.gain_counts_per_n[i]:.0f} counts/N (n="
                          f"{int(fit.samples[i])}{'' if own else ', ' + fit.source[i] + ' line'})")
        ax.axvline(knee, color="k", lw=0.8, ls=":")
        ax.set_xlim(0, f_max * 1.02)
        ax.set_ylim(p_lo, p_hi)
        ax.set_title(region.replace("_", " "), fontsize=10)
        ax.set_xlabel("normal force (N)")
        ax.set_ylabel("pdc (counts)")
        ax.legend(fontsize=7, loc="lower right")
        ax.grid(alpha=0.3)
    ax = axes.flat[5]
    ok = np.isfinite(fit.knee_sse)
    if ok.any():
        ax.plot(fit.knee_grid_n[ok], fit.knee_sse[ok] / float(np.min(fit.knee_sse[ok])),
                color="tab:blue")
    ax.axvline(knee, color="k", lw=0.8, ls=":")
    ax.set_title(f"knee {knee:.2f} N ({fit.knee_source}): two-segment fit residuals",
                 fontsize=10)
    ax.set_xlabel("knee (N)")
    ax.set_ylabel("residual sum of squares / its minimum")
    ax.grid(alpha=0.3)
    fig.suptitle(f"pdc transfer functions, sensor {run.options.sensor} (thesis fig. 3.25)")
    return save_png(fig, path, dpi=DPI)


def plot_pdc_force_band(run: PdcRun, path: str | Path, *, band_n: tuple[float, float] = (1.4, 1.5),
                        radius_mm: float = SKIN_RADIUS_MM) -> Path:
    """Fig. 3.24: the true contacts of the samples with a force in ``band_n`` coloured by
    their pdc on the unrolled skin, and the histogram of those pdc values in the same colours."""
    lo, hi = band_n
    sel = (run.force_n >= lo) & (run.force_n <= hi)
    p = run.pdc[sel]
    cmap = plt.get_cmap("viridis")
    vmin, vmax = (float(np.percentile(p, 1)), float(np.percentile(p, 99))) if p.size else (0, 1)
    norm = matplotlib.colors.Normalize(vmin, max(vmax, vmin + 1.0))
    fig, (ax, hx) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.3, 1]},
                                 constrained_layout=True)
    x, arc = unroll(run.contact_mm[sel], radius_mm)
    ax.scatter(x, arc, c=p, cmap=cmap, norm=norm, s=6, lw=0)
    ex, ea = unroll(ELECTRODE_SURFACE_MM * (radius_mm / SKIN_RADIUS_MM), radius_mm)
    ax.scatter(ex, ea, s=40, c="tab:red", zorder=3)
    for i, (xe, ae) in enumerate(zip(ex, ea, strict=True)):
        ax.annotate(str(i + 1), (xe, ae), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xlim(float(ex.min()) - 4.0, float(ex.max()) + 4.0)
    ax.set_ylim(float(ea.min()) - 6.0, float(ea.max()) + 6.0)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("arc from pad centre (mm)")
    ax.set_title(f"pdc at {lo:g}-{hi:g} N ({int(sel.sum())} samples)")
    counts, edges = np.histogram(np.clip(p, vmin, vmax), bins=30, range=(vmin, max(vmax, vmin + 1)))
    centres = 0.5 * (edges[1:] + edges[:-1])
    hx.bar(centres, counts, width=np.diff(edges), color=cmap(norm(centres)), edgecolor="none")
    hx.set_xlabel("pdc (counts)")
    hx.set_ylabel("samples")
    fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="pdc (counts)",
                 shrink=0.8)
    fig.suptitle("pdc depends on where the skin is pressed (thesis fig. 3.24)")
    return save_png(fig, path, dpi=DPI)


def _broken(t: npt.NDArray[np.float64], y: npt.NDArray[np.float64]
            ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``t`` and ``y`` with NaN at gaps (> 5 median steps), so lines do not join presses."""
    if t.size < 3:
        return t, y
    dt = np.diff(t)
    gap = np.flatnonzero(dt > 5 * max(float(np.median(dt)), 1e-9)) + 1
    return np.insert(t, gap, np.nan), np.insert(y, gap, np.nan)


def plot_force_traces(t_s: npt.ArrayLike, true_n: npt.ArrayLike,
                      estimates: Mapping[str, npt.ArrayLike], path: str | Path, *,
                      title: str | None = None) -> Path:
    """Fig. 3.26: the true normal force over time and each estimate (lines break at gaps).

    Args:
        t_s: Sample times (s), m.
        true_n: True force, m (N).
        estimates: Name -> estimated force, m (N); ``idw_true_contact``,
            ``idw_estimated_contact`` and ``learned`` get the thesis' colours.
        path: PNG file.
        title: Figure title.
    """
    t = np.asarray(t_s, dtype=np.float64)
    fig, ax = plt.subplots(figsize=(10, 4.2), constrained_layout=True)
    ax.plot(*_broken(t, np.asarray(true_n, dtype=np.float64)), color=COLORS["true"], lw=2,
            label=LABELS["true"])
    for name, est in estimates.items():
        ax.plot(*_broken(t, np.asarray(est, dtype=np.float64)), color=COLORS.get(name), lw=1.2,
                label=LABELS.get(name, name))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("normal force (N)")
    ax.set_title(title or "Normal force estimation (thesis fig. 3.26)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_png(fig, path, dpi=DPI)


def plot_force_error_histograms(errors: Mapping[str, npt.ArrayLike], path: str | Path, *,
                                title: str | None = None, bins: int = 40) -> Path:
    """Fig. 3.27: one histogram of |estimate - truth| per estimator, its mean marked.

    Args:
        errors: Name -> absolute (or signed; drawn as absolute) errors (N).
        path: PNG file.
        title: Figure title.
        bins: Bins per histogram (shared edges).
    """
    errs = {k: np.abs(np.asarray(v, dtype=np.float64)) for k, v in errors.items()}
    errs = {k: v[np.isfinite(v)] for k, v in errs.items()}
    allv = np.concatenate([*errs.values(), np.zeros(1)])
    edges = np.linspace(0.0, max(float(np.percentile(allv, 99)), 1e-3), bins + 1)
    fig, axes = plt.subplots(1, max(len(errs), 1), figsize=(5 * max(len(errs), 1), 3.8),
                             squeeze=False, sharey=True, constrained_layout=True)
    for ax, (name, e) in zip(axes[0], errs.items(), strict=False):
        ax.hist(np.clip(e, 0, edges[-1]), bins=edges, color=COLORS.get(name, "0.5"))
        mean = float(e.mean()) if e.size else float("nan")
        ax.axvline(mean, color="k", ls="--", lw=1)
        ax.set_title(f"{LABELS.get(name, name)}\nmean {mean:.3f} N, median "
                     f"{float(np.median(e)) if e.size else float('nan'):.3f} N", fontsize=9)
        ax.set_xlabel("|force error| (N)")
    axes[0][0].set_ylabel("samples")
    fig.suptitle(title or "Normal force error (thesis fig. 3.27)")
    return save_png(fig, path, dpi=DPI)


def trace_presses(run: PdcRun, count: int = 4) -> npt.NDArray[np.int64]:
    """``count`` presses spread over the session, one per quarter, for fig. 3.26."""
    ids = np.unique(run.press_id)
    if ids.size <= count:
        return ids
    return ids[np.linspace(0, ids.size - 1, count).round().astype(int)]


def _back_to_back(t_ns: npt.NDArray[np.int64], press_id: npt.NDArray[np.int64],
                  gap_s: float = 0.5) -> npt.NDArray[np.float64]:
    """Times (s) with every press starting ``gap_s`` after the previous one ends."""
    t = np.empty(t_ns.size)
    start = 0.0
    for p in np.unique(press_id):
        m = press_id == p
        rel = (t_ns[m] - t_ns[m].min()) / 1e9
        t[m] = start + rel
        start += float(rel.max()) + gap_s
    return t


def plot_pdc_run(run: PdcRun, folder: str | Path) -> dict[str, Path]:
    """A ``PdcRun``'s figures: ``pdc_vs_force.png`` (3.25), ``pdc_force_band.png`` (3.24),
    ``force_traces.png`` (3.26, four presses) and ``force_errors.png`` (3.27)."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    files = {"pdc_vs_force": plot_pdc_vs_force(run, out / "pdc_vs_force.png"),
             "pdc_force_band": plot_pdc_force_band(run, out / "pdc_force_band.png")}
    estimates = {"idw_true_contact": run.idw_true_n}
    if run.idw_estimated_n is not None:
        estimates["idw_estimated_contact"] = run.idw_estimated_n
    sel = np.isin(run.press_id, trace_presses(run))
    files["force_traces"] = plot_force_traces(
        _back_to_back(run.t_ns[sel], run.press_id[sel]), run.force_n[sel],
        {k: v[sel] for k, v in estimates.items()}, out / "force_traces.png",
        title="Normal force of four presses, placed back to back (thesis fig. 3.26)")
    lin = run.force_n <= run.fit.linear_max_newton
    files["force_errors"] = plot_force_error_histograms(
        {k: (v - run.force_n)[lin] for k, v in estimates.items()}, out / "force_errors.png",
        title="Normal force error on the fitted samples up to the knee "
              f"({run.fit.linear_max_newton:.2f} N) (thesis fig. 3.27)")
    return files
