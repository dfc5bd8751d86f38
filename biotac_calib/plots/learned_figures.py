"""Figures of the learned estimators, drawn from a ``LearnedRun`` only. Agg backend, atomic PNGs.

``learned_force.png``: held-out predicted against true normal force (learned, and the single
pdc line for reference), the fitted range marked. ``learned_contact.png``: histograms of the
held-out contact errors, learned against eq. 3.11 at its held-out exponent.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from biotac_calib.plots import save_png

if TYPE_CHECKING:
    from biotac_calib.jobs.fit_learned_job import LearnedRun

DPI = 110
SCATTER_POINTS = 20_000
"""Samples the force scatter draws at most (a constant stride)."""


def plot_learned_force(run: LearnedRun, path: str | Path) -> Path:
    """Held-out predicted vs true force, learned and the single pdc line."""
    m = run.metrics()["force"]
    true = run.force_n
    step = max(1, -(-true.size // SCATTER_POINTS))
    fig, ax = plt.subplots(figsize=(6.4, 5.6), constrained_layout=True)
    ax.scatter(true[::step], run.baseline_force_n[::step], s=2, color="0.7", alpha=0.4,
               label=f"one pdc line (median {m['linear_pdc']['median_abs_error_n']:.3f} N)",
               rasterized=True)
    ax.scatter(true[::step], run.heldout_force_n[::step], s=2, color="tab:purple", alpha=0.4,
               label=f"learned (median {m['learned']['median_abs_error_n']:.3f} N, RMSE "
                     f"{m['learned']['rmse_n']:.3f} N)", rasterized=True)
    top = float(np.nanmax(np.concatenate([true, run.heldout_force_n]))) if true.size else 1.0
    ax.plot([0, top], [0, top], color="k", lw=1)
    ax.axvline(run.options.max_force_n, color="0.4", ls="--", lw=1)
    ax.annotate(f"fitted up to {run.options.max_force_n:g} N", (run.options.max_force_n, 0),
                xytext=(4, 4), textcoords="offset points", fontsize=8, color="0.3")
    ax.set_xlabel("true normal force (N)")
    ax.set_ylabel("held-out estimate (N)")
    ax.set_title(f"Learned force, held out by press ({run.options.folds} folds, "
                 f"{m['samples']} samples <= {m['max_force_n']:g} N)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, markerscale=4, loc="upper left")
    return save_png(fig, path, dpi=DPI)


def plot_learned_contact(run: LearnedRun, path: str | Path) -> Path:
    """Histograms of the held-out contact errors: learned and eq. 3.11."""
    m = run.metrics()["contact"]
    learned, analytic = run.learned_contact_error_mm, run.analytic_error_mm
    both = np.isfinite(learned) & np.isfinite(analytic)
    top = float(np.percentile(np.concatenate([learned[both], analytic[both]]), 99)) if both.any() \
        else 1.0
    bins = [float(b) for b in np.linspace(0.0, max(top, 1e-3), 60)]
    fig, ax = plt.subplots(figsize=(7.0, 4.2), constrained_layout=True)
    for errs, name, color, stats in (
            (analytic, "eq. 3.11 (improved)", "tab:blue", m["improved"]),
            (learned, "learned", "tab:purple", m["learned"])):
        ax.hist(errs[both], bins=bins, histtype="stepfilled", alpha=0.35, color=color,
                label=f"{name}: mean {stats['mean_error_mm']:.2f}, median "
                      f"{stats['median_error_mm']:.2f}, p95 {stats['p95_error_mm']:.2f} mm")
        ax.axvline(stats["mean_error_mm"], color=color, lw=1.5)
    ax.set_xlabel("contact error on the skin (mm)")
    ax.set_ylabel("samples")
    ax.set_title(f"Contact error held out by press ({m['samples']} samples)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_png(fig, path, dpi=DPI)


def plot_learned_run(run: LearnedRun, folder: str | Path) -> dict[str, Path]:
    """Both figures into ``folder`` (created)."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    return {"learned_force": plot_learned_force(run, out / "learned_force.png"),
            "learned_contact": plot_learned_contact(run, out / "learned_contact.png")}
