"""Plots of the contact-point evaluation (thesis figs. 3.18-3.20). Agg backend, atomic PNGs.

The skin is drawn unrolled: horizontal the x axis of the BioTac frame (mm, fingertip right),
vertical the arc length around the x axis from the pad centre, ``r * atan2(y, -z)`` (mm; the
sides at about +/-11 mm).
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
from matplotlib.lines import Line2D

from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, SKIN_RADIUS_MM
from biotac_calib.plots import save_png

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from biotac_calib.fit.exponent import SweepResult
    from biotac_calib.jobs.sweep_exponent_job import SweepRun

COLORS = {"original": "tab:red", "improved": "tab:blue"}
LABELS = {"original": "original (eq. 3.8)", "improved": "improved (eq. 3.11)"}


DPI = 120
"""Resolution of the contact figures."""


def unroll(points_mm: npt.ArrayLike, radius_mm: float = SKIN_RADIUS_MM
           ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(x, arc) of skin points: x, and the arc length around the x axis from the pad centre."""
    p = np.asarray(points_mm, dtype=np.float64).reshape(-1, 3)
    return p[:, 0], radius_mm * np.arctan2(p[:, 1], -p[:, 2])


def plot_error_vs_exponent(result: SweepResult, path: str | Path, *, title: str | None = None
                           ) -> Path:
    """Fig. 3.18: mean distance error over the exponent n for both methods, minima marked."""
    fig, ax = plt.subplots(figsize=(7.0, 4.2), constrained_layout=True)
    for name, m in result.methods.items():
        c = COLORS.get(name)
        ax.plot(result.exponents, m.mean_mm, color=c, lw=2, label=f"{LABELS.get(name, name)} mean")
        ax.plot(result.exponents, m.median_mm, color=c, lw=1, ls=":", label=f"{name} median")
        ax.plot([m.best_n], [m.best_mean_mm], "o", color=c, ms=8, mfc="white", mew=2)
        held = (f", held-out {m.heldout_mean_mm:.2f} mm" if np.isfinite(m.heldout_mean_mm)
                else "")
        # Minima in the right half get their label on the left so it stays inside the axes.
        right_half = m.best_n > 0.5 * (result.exponents[0] + result.exponents[-1])
        ax.annotate(f"n = {m.best_n:g}: {m.best_mean_mm:.2f} mm{held}",
                    (m.best_n, m.best_mean_mm), textcoords="offset points",
                    xytext=(-8, 10) if right_half else (8, 10), ha="right" if right_half else "left",
                    color=c, fontsize=9)
    ax.set_xlabel("exponent n")
    ax.set_ylabel("distance error (mm)")
    ax.set_title(title or f"Contact error vs. exponent ({result.samples} samples, "
                          f"{result.presses} presses)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_png(fig, path, dpi=DPI)


def _draw_electrodes(ax: plt.Axes, radius_mm: float) -> None:
    ex, ea = unroll(ELECTRODE_SURFACE_MM * (radius_mm / SKIN_RADIUS_MM), radius_mm)
    ax.scatter(ex, ea, s=60, facecolors="none", edgecolors="0.5", lw=1.2, zorder=3)
    for i, (x, a) in enumerate(zip(ex, ea, strict=True)):
        ax.annotate(str(i + 1), (x, a), fontsize=6, color="0.35", ha="center", va="center")


def plot_error_on_surface(
    truth_contact_mm: npt.ArrayLike,
    errors_mm: Mapping[str, npt.ArrayLike],
    best_n: Mapping[str, float],
    path: str | Path,
    *,
    radius_mm: float = SKIN_RADIUS_MM,
    vmax_mm: float | None = None,
    max_points: int = 20000,
    seed: int = 0,
) -> Path:
    """Fig. 3.19: error at the true contact on the (unrolled) skin and its histogram, per method.

    Both rows share one colour scale; the histogram bars carry the colours of the map.

    Args:
        truth_contact_mm: m x 3 true contacts.
        errors_mm: Per method, m errors at its best exponent.
        best_n: Per method, that exponent (for the titles).
        path: PNG file.
        radius_mm: Skin radius.
        vmax_mm: Top of the colour scale (default: the 99th percentile over all methods).
        max_points: Scatter at most this many points (a seeded subset).
        seed: Seed of the subset.
    """
    truth = np.asarray(truth_contact_mm, dtype=np.float64).reshape(-1, 3)
    errs = {k: np.asarray(v, dtype=np.float64) for k, v in errors_mm.items()}
    allv = np.concatenate([e[np.isfinite(e)] for e in errs.values()]) if errs else np.zeros(1)
    top = float(vmax_mm if vmax_mm is not None else max(np.percentile(allv, 99), 1e-6))
    cmap = plt.get_cmap("viridis")
    norm = matplotlib.colors.Normalize(0.0, top)
    rng = np.random.default_rng(seed)
    sel = (np.sort(rng.choice(truth.shape[0], max_points, replace=False))
           if truth.shape[0] > max_points else np.arange(truth.shape[0]))
    x, arc = unroll(truth[sel], radius_mm)
    fig, axes = plt.subplots(len(errs), 2, figsize=(10, 4.2 * len(errs)), squeeze=False,
                             gridspec_kw={"width_ratios": [1.15, 1]}, constrained_layout=True)
    bins = np.linspace(0.0, top, 31)
    for row, (name, e) in enumerate(errs.items()):
        ax, hx = axes[row]
        ok = np.isfinite(e[sel])
        ax.scatter(x[ok], arc[ok], c=e[sel][ok], cmap=cmap, norm=norm, s=4, lw=0)
        _draw_electrodes(ax, radius_mm)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("arc from pad centre (mm)")
        ax.set_title(f"{LABELS.get(name, name)}, n = {best_n.get(name, float('nan')):g}")
        ex, _ = unroll(ELECTRODE_SURFACE_MM, radius_mm)
        lo_x = min(float(np.nanmin(x)) if x.size else 0.0, float(ex.min())) - 1.5
        hi_x = max(float(np.nanmax(x)) if x.size else 0.0, float(ex.max())) + 1.5
        ax.set_xlim(lo_x, hi_x)
        ea = unroll(ELECTRODE_SURFACE_MM, radius_mm)[1]
        ax.set_ylim(min(float(np.nanmin(arc)) if arc.size else 0.0, float(ea.min())) - 1.5,
                    max(float(np.nanmax(arc)) if arc.size else 0.0, float(ea.max())) + 1.5)
        ax.set_aspect("equal", adjustable="box")
        finite = e[np.isfinite(e)]
        counts, edges = np.histogram(np.clip(finite, 0, top), bins=bins)
        centres = 0.5 * (edges[1:] + edges[:-1])
        hx.bar(centres, counts, width=np.diff(edges), color=cmap(norm(centres)), edgecolor="none")
        mean = float(finite.mean()) if finite.size else float("nan")
        hx.axvline(mean, color="k", lw=1, ls="--")
        hx.set_title(f"mean {mean:.2f} mm, median {np.median(finite) if finite.size else 0:.2f} mm",
                     fontsize=9)
        hx.set_xlabel("distance error (mm)")
        hx.set_ylabel("samples")
    fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes[:, 0].tolist(),
                 label="error (mm)", shrink=0.8)
    return save_png(fig, path, dpi=DPI)


def plot_electrode_sum_histograms(
    electrode_sum: npt.ArrayLike,
    errors_mm: npt.ArrayLike,
    path: str | Path,
    *,
    threshold_mm: float = 4.0,
    method: str = "original",
    exponent: float | None = None,
) -> Path:
    """Fig. 3.20: histograms of the sum of the 19 normalized electrodes, error below / above 4 mm.

    Args:
        electrode_sum: m sums of the normalized electrodes.
        errors_mm: m distance errors of ``method`` at ``exponent``.
        path: PNG file.
        threshold_mm: The split.
        method: Method name for the title.
        exponent: Its exponent for the title.
    """
    s = np.asarray(electrode_sum, dtype=np.float64)
    e = np.asarray(errors_mm, dtype=np.float64)
    ok = np.isfinite(s) & np.isfinite(e)
    low, high = s[ok & (e < threshold_mm)], s[ok & (e >= threshold_mm)]
    both = np.concatenate([low, high]) if (low.size + high.size) else np.zeros(1)
    lo, hi = np.percentile(both, [0.5, 99.5]) if both.size > 1 else (-1.0, 1.0)
    bins = np.linspace(lo, hi if hi > lo else lo + 1.0, 41)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharex=True, constrained_layout=True)
    for ax, vals, label, color in ((axes[0], low, f"error < {threshold_mm:g} mm", "tab:green"),
                                   (axes[1], high, f"error >= {threshold_mm:g} mm", "tab:red")):
        ax.hist(np.clip(vals, bins[0], bins[-1]), bins=bins, color=color, alpha=0.85)
        med = float(np.median(vals)) if vals.size else float("nan")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_title(f"{label}: {vals.size} samples, median sum {med:.1f}", fontsize=10)
        ax.set_xlabel("sum of the 19 normalized electrodes (counts)")
        ax.set_ylabel("samples")
    n_txt = f", n = {exponent:g}" if exponent is not None else ""
    fig.suptitle(f"Electrode sums by contact error, {LABELS.get(method, method)}{n_txt}")
    return save_png(fig, path, dpi=DPI)


PLOT_FILES = {"error_vs_exponent": "error_vs_exponent.png", "error_surface": "error_surface.png",
              "electrode_sum": "electrode_sum_histograms.png"}
"""File names ``plot_sweep`` writes in its folder."""


def plot_sweep(run: SweepRun, folder: str | Path) -> dict[str, Path]:
    """Write figs. 3.18, 3.19 and 3.20 of a ``SweepRun`` into ``folder``; returns the paths."""
    folder = Path(folder)
    res = run.result
    errs = run.errors_at_best()
    out = {"error_vs_exponent": plot_error_vs_exponent(res, folder / PLOT_FILES["error_vs_exponent"])}
    out["error_surface"] = plot_error_on_surface(
        run.contact_mm, errs, {k: m.best_n for k, m in res.methods.items()},
        folder / PLOT_FILES["error_surface"], radius_mm=res.radius_mm)
    out["electrode_sum"] = plot_electrode_sum_histograms(
        run.electrodes_norm.sum(axis=1), errs["original"], folder / PLOT_FILES["electrode_sum"],
        method="original", exponent=res.methods["original"].best_n)
    return out


FIG_3D = {"original": "3.16", "improved": "3.17"}
"""The thesis figure of each method's 3-D contact plot."""

CONTACTS_3D_FILES = {"original": "contacts_3d_original.png", "improved": "contacts_3d_improved.png"}
"""File names ``plot_contacts_3d_pair`` writes in its folder."""


def contact_subset(m: int, max_points: int, seed: int) -> npt.NDArray[np.int64]:
    """Indices of at most ``max_points`` of ``m`` samples: a seeded subset, sorted."""
    if m <= max_points:
        return np.arange(m, dtype=np.int64)
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(m, max_points, replace=False)).astype(np.int64)


def contacts_3d_data(run: SweepRun, *, method: str, max_points: int = 2000, seed: int = 0
                     ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64],
                                npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """What fig. 3.16 / 3.17 draws: electrodes on the skin, true and estimated contacts.

    The estimates are eq. 3.8 (``original``) or eq. 3.11 (``improved``) at the method's best
    exponent of the sweep, from the run's normalized electrodes, projected with eq. 3.9/3.10
    on the sweep's skin radius (``contact.contact_points``, the weighted sums the sweep scores).

    Returns:
        (electrodes 19 x 3, truth s x 3, estimates s x 3, the s scored-sample indices).

    Raises:
        OptionError: An unknown method, one the sweep did not score, or ``max_points`` < 1.
    """
    from biotac_calib.core.errors import OptionError
    from biotac_calib.core.geometry import ELECTRODE_POSITIONS_MM, project_to_surface
    from biotac_calib.estimators.contact_point import METHODS, contact_points

    if method not in METHODS:
        raise OptionError("method", f"is {method!r}; choose one of {', '.join(METHODS)}")
    if method not in run.result.methods:
        raise OptionError("method", f"{method!r} was not scored by this sweep (it has "
                                    f"{', '.join(run.result.methods) or 'none'})")
    if max_points < 1:
        raise OptionError("max_points", f"is {max_points}; give at least 1")
    radius = run.result.radius_mm
    sel = contact_subset(run.electrodes_norm.shape[0], max_points, seed)
    est = contact_points(run.electrodes_norm[sel], run.result.methods[method].best_n,
                         method=method, radius_mm=radius)  # type: ignore[arg-type]
    electrodes = project_to_surface(ELECTRODE_POSITIONS_MM, radius)
    return electrodes, np.asarray(run.contact_mm[sel], np.float64), est, sel


def contacts_3d_figure(run: SweepRun, *, method: str, max_points: int = 2000, seed: int = 0
                       ) -> Figure:
    """Fig. 3.16 (``original``) / fig. 3.17 (``improved``): contacts on the skin in 3-D.

    Red the electrode centres projected on the skin, green the true contacts, blue the
    estimates at the method's best exponent (``contacts_3d_data``), for up to ``max_points``
    scored samples (a subset fixed by ``seed``); equal axis scales.

    Raises:
        OptionError: See ``contacts_3d_data``.
    """
    electrodes, truth, est, sel = contacts_3d_data(run, method=method, max_points=max_points,
                                                   seed=seed)
    fig = plt.figure(figsize=(8.0, 5.6), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    ok = np.all(np.isfinite(est), axis=1)
    ax.scatter(*truth.T, s=4, color="tab:green", alpha=0.45, lw=0, depthshade=False)
    ax.scatter(*est[ok].T, s=8, color="tab:blue", alpha=0.8, lw=0, depthshade=False)
    ax.scatter(*electrodes.T, s=45, color="tab:red", depthshade=False)
    for i, p in enumerate(electrodes):
        ax.text(*p, f" {i + 1}", fontsize=6, color="darkred")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm, toward the tip)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    # from below the pad (the electrodes face -z), the fingertip to the right
    ax.view_init(elev=-40, azim=-70)
    handles = [Line2D([], [], ls="", marker="o", ms=ms, color=c, label=lab) for c, ms, lab in (
        ("tab:red", 6, "electrodes on the skin"), ("tab:green", 4, "true contact"),
        ("tab:blue", 4, f"estimated, {LABELS.get(method, method)}"))]
    ax.legend(handles=handles, fontsize=8, loc="upper left")
    best = run.result.methods[method].best_n
    ax.set_title(f"Fig. {FIG_3D.get(method, '?')}: {sel.size} contacts, "
                 f"{LABELS.get(method, method)} at n = {best:g}", fontsize=11)
    return fig


def plot_contacts_3d(run: SweepRun, path: str | Path, *, method: str, max_points: int = 2000,
                     seed: int = 0) -> Path:
    """Draw ``contacts_3d_figure`` (fig. 3.16 / 3.17) and save it as PNG.

    Raises:
        OptionError: See ``contacts_3d_data``.
    """
    return save_png(contacts_3d_figure(run, method=method, max_points=max_points, seed=seed),
                    path, dpi=DPI)


def plot_contacts_3d_pair(run: SweepRun, folder: str | Path) -> list[Path]:
    """Figs. 3.16 and 3.17 of a sweep: ``contacts_3d_original.png``, ``contacts_3d_improved.png``.

    Raises:
        OptionError: The sweep did not score both methods.
    """
    folder = Path(folder)
    return [plot_contacts_3d(run, folder / name, method=method)
            for method, name in CONTACTS_3D_FILES.items()]
