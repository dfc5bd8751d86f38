"""Figures of the electrode calibration (thesis figs. 3.21-3.23). Agg backend, atomic PNGs.

They draw from an ``ElectrodeRun`` (fig. 3.21 transfer functions, fig. 3.22 minima) or from the
``electrode_method_comparison`` table and per-method errors (fig. 3.23); never from recordings.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, SKIN_RADIUS_MM
from biotac_calib.plots import save_png
from biotac_calib.plots.contact_figures import unroll

if TYPE_CHECKING:
    from biotac_calib.jobs.fit_electrodes_job import ElectrodeRun

DPI = 120
THESIS_ELECTRODES = (3, 14, 16)
"""The electrodes of fig. 3.21 (1-based)."""
METHOD_LABELS = {"none": "uncalibrated", "absolute": "absolute force",
                 "partial": "partial force (eq. 3.12)", "minimum": "minimum (eq. 3.13)"}
METHOD_COLORS = {"none": "0.45", "absolute": "tab:red", "partial": "tab:orange",
                 "minimum": "tab:green"}
PLOT_FILES = {"transfer": "electrode_transfer.png", "minima": "electrode_minima.png"}
"""File names ``plot_electrode_run`` writes."""


def shown_electrodes(run: ElectrodeRun, count: int = 3) -> list[int]:
    """Electrodes (1-based) fig. 3.21 shows: the thesis' 3, 14 and 16 where calibrated, filled
    up with the calibrated ones that have the most samples."""
    cal = run.fit.calibrated
    chosen = [i for i in THESIS_ELECTRODES if cal[i - 1]]
    by_samples = [int(i) + 1 for i in np.argsort(-run.fit.samples, kind="stable") if cal[i]]
    chosen += [i for i in by_samples if i not in chosen]
    return sorted(chosen[:count])


def plot_transfer_functions(run: ElectrodeRun, path: str | Path, *,
                            electrodes: Sequence[int] | None = None) -> Path:
    """Fig. 3.21: a few electrodes' normalized values against the force they were fitted to
    (absolute or partial), with the transfer polynomial.

    Args:
        run: A polynomial-method run with ground-truth samples.
        path: PNG file.
        electrodes: 1-based electrode numbers (default ``shown_electrodes``).
    """
    fit = run.fit
    chosen = list(electrodes) if electrodes is not None else shown_electrodes(run)
    cols = max(1, len(chosen))
    fig, axes = plt.subplots(1, cols, figsize=(4.2 * cols, 3.8), squeeze=False,
                             constrained_layout=True)
    force_label = ("partial force, eq. 3.12 (N)" if fit.method == "partial"
                   else "normal force (N)")
    for ax, number in zip(axes[0], chosen, strict=False):
        i = number - 1
        sel = run.assigned == i
        ax.scatter(run.assigned_value[sel], run.target_force_n[sel], s=2, lw=0, alpha=0.4,
                   color="tab:blue", label=f"{int(sel.sum())} samples, {int(fit.samples[i])} "
                                           "pressed (fitted)")
        p = fit.transfer(i)
        if p is not None:
            x = np.linspace(fit.domain[i, 0], fit.domain[i, 1], 200)
            ax.plot(x, p(x), color="tab:red", lw=2,
                    label=f"degree {fit.degree}, residual {fit.residual_n[i]:.2f} N")
        ax.set_title(f"E{number}" + ("" if p is not None else " (uncalibrated)"))
        ax.set_xlabel("normalized electrode value (counts)")
        ax.set_ylabel(force_label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    if not chosen:
        axes[0, 0].text(0.5, 0.5, "no calibrated electrode", ha="center", va="center",
                        transform=axes[0, 0].transAxes)
    fig.suptitle(f"Electrode transfer functions ({fit.method} force, sensor {run.options.sensor})")
    return save_png(fig, path, dpi=DPI)


def plot_minima(run: ElectrodeRun, path: str | Path) -> Path:
    """Fig. 3.22: the 19 minima of the minimum method (flagged electrodes marked)."""
    fit = run.fit
    numbers = np.arange(1, fit.minima.size + 1)
    values = np.where(fit.calibrated, fit.minima, 0.0)
    fig, ax = plt.subplots(figsize=(8.0, 3.6), constrained_layout=True)
    ax.bar(numbers, values, color=np.where(fit.calibrated, "tab:green", "0.7"))
    for n, ok in zip(numbers, fit.calibrated, strict=True):
        if not ok:
            ax.annotate("few samples", (n, 0), rotation=90, fontsize=7, ha="center",
                        va="top", color="0.4")
    ax.set_xticks(numbers)
    ax.set_xlabel("electrode")
    ax.set_ylabel("minimum normalized value (counts)")
    ax.set_title(f"Electrode minima e_min over {run.minima_samples} contact samples "
                 f"(sensor {run.options.sensor})")
    ax.grid(alpha=0.3, axis="y")
    return save_png(fig, path, dpi=DPI)


def plot_electrode_run(run: ElectrodeRun, folder: str | Path) -> list[Path]:
    """The run's figures into ``folder``: fig. 3.21 for the polynomial methods (when the run
    has ground-truth samples), fig. 3.22 for the minimum method."""
    folder = Path(folder)
    if run.fit.polynomial:
        return [plot_transfer_functions(run, folder / PLOT_FILES["transfer"])]
    return [plot_minima(run, folder / PLOT_FILES["minima"])]


def _fmt(x: Any) -> str:
    return "n/a" if x is None or not np.isfinite(float(x)) else f"{float(x):.2f}"


def _bars(ax: plt.Axes, table: Mapping[str, Mapping[str, Any]]) -> None:
    names = list(table)
    pos = np.arange(len(names))
    ins = [float(table[m]["mean_error_mm"]) for m in names]
    held = [np.nan if table[m].get("heldout_mean_error_mm") is None
            else float(table[m]["heldout_mean_error_mm"]) for m in names]
    colors = [METHOD_COLORS.get(m, "tab:blue") for m in names]
    ax.bar(pos - 0.2, ins, width=0.4, color=colors, label="in-sample")
    ax.bar(pos + 0.2, held, width=0.4, color=colors, alpha=0.5, hatch="//", label="held-out")
    for k, m in enumerate(names):
        ax.annotate(f"n = {table[m]['best_n']:g}\n{_fmt(ins[k])} / {_fmt(held[k])} mm",
                    (k, max(ins[k], np.nan_to_num(held[k]))), textcoords="offset points",
                    xytext=(0, 4), ha="center", fontsize=8)
    ax.set_xticks(pos, [METHOD_LABELS.get(m, m) for m in names], fontsize=8)
    ax.set_ylabel("mean contact error (mm)")
    top = np.nanmax([*ins, *held]) if names else 1.0
    ax.set_ylim(0, 1.3 * top)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Contact error of eq. 3.11 per electrode calibration, each at its best n")


def plot_electrode_method_comparison(
    table: Mapping[str, Mapping[str, Any]],
    path: str | Path,
    *,
    errors_mm: Mapping[str, npt.ArrayLike] | None = None,
    contact_mm: npt.ArrayLike | None = None,
    radius_mm: float = SKIN_RADIUS_MM,
    max_points: int = 20000,
    seed: int = 0,
) -> Path:
    """Fig. 3.23: uncalibrated vs. the calibration methods.

    A bar panel of the table (in-sample and held-out mean error, best n); with ``errors_mm``
    and ``contact_mm`` also, per method, the errors on the unrolled skin and their histogram
    on one colour scale (fig. 3.23's rows).

    Args:
        table: ``electrode_method_comparison(...).table``.
        path: PNG file.
        errors_mm: Per method, m errors at its best n (``MethodComparison.errors_mm``).
        contact_mm: The m true contacts they belong to.
        radius_mm: Skin radius.
        max_points: Scatter at most this many points (a seeded subset).
        seed: Seed of the subset.
    """
    rows = [m for m in table if errors_mm is not None and m in errors_mm]
    if contact_mm is None:
        rows = []
    fig = plt.figure(figsize=(11.0, 3.8 + 3.0 * len(rows)), constrained_layout=True)
    grid = fig.add_gridspec(1 + len(rows), 2, height_ratios=[1.1] + [1.0] * len(rows),
                            width_ratios=[1.6, 1])
    _bars(fig.add_subplot(grid[0, :]), table)
    if rows and errors_mm is not None and contact_mm is not None:
        truth = np.asarray(contact_mm, dtype=np.float64).reshape(-1, 3)
        errs = {m: np.asarray(errors_mm[m], dtype=np.float64) for m in rows}
        finite = np.concatenate([e[np.isfinite(e)] for e in errs.values()])
        top = float(max(np.percentile(finite, 99), 1e-6)) if finite.size else 1.0
        cmap, norm = plt.get_cmap("viridis"), matplotlib.colors.Normalize(0.0, top)
        rng = np.random.default_rng(seed)
        sel = (np.sort(rng.choice(truth.shape[0], max_points, replace=False))
               if truth.shape[0] > max_points else np.arange(truth.shape[0]))
        x, arc = unroll(truth[sel], radius_mm)
        ex, ea = unroll(ELECTRODE_SURFACE_MM * (radius_mm / SKIN_RADIUS_MM), radius_mm)
        bins = np.linspace(0.0, top, 31)
        for r, m in enumerate(rows, start=1):
            ax, hx = fig.add_subplot(grid[r, 0]), fig.add_subplot(grid[r, 1])
            e = errs[m]
            ok = np.isfinite(e[sel])
            ax.scatter(x[ok], arc[ok], c=e[sel][ok], cmap=cmap, norm=norm, s=3, lw=0)
            ax.scatter(ex, ea, s=50, facecolors="none", edgecolors="0.5", lw=1.0)
            ax.set_aspect("equal", adjustable="box")
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("arc from pad centre (mm)")
            ax.set_title(f"{METHOD_LABELS.get(m, m)}, n = {table[m]['best_n']:g}", fontsize=9)
            vals = e[np.isfinite(e)]
            counts, edges = np.histogram(np.clip(vals, 0, top), bins=bins)
            centres = 0.5 * (edges[1:] + edges[:-1])
            hx.bar(centres, counts, width=np.diff(edges), color=cmap(norm(centres)))
            mean = float(vals.mean()) if vals.size else float("nan")
            hx.axvline(mean, color="k", lw=1, ls="--")
            hx.set_title(f"mean {mean:.2f} mm", fontsize=9)
            hx.set_xlabel("distance error (mm)")
            hx.set_ylabel("samples")
    return save_png(fig, path, dpi=DPI)
