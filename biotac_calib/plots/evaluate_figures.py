"""Figures of ``evaluate``, drawn from an ``EvaluateRun`` alone (a loaded run redraws them)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from biotac_calib.plots import save_png

if TYPE_CHECKING:
    from biotac_calib.jobs.evaluate_job import EvaluateRun

COLORS = {"original": "tab:red", "improved": "tab:blue", "learned": "tab:purple"}
DPI = 120


def trace_presses(run: EvaluateRun) -> np.ndarray:
    """The presses fig. 3.26 draws: ``options.traces`` of them, spread over the session."""
    ids = np.unique(run.press_id[run.press_id >= 0])
    if ids.size == 0:
        return ids
    pick = np.linspace(0, ids.size - 1, min(run.options.traces, ids.size)).round().astype(int)
    return np.asarray(ids[np.unique(pick)])


def back_to_back(t_s: np.ndarray, press_id: np.ndarray, shown: np.ndarray,
                 gap_s: float = 0.5) -> np.ndarray:
    """Times of the samples of the ``shown`` presses with the idle time between them cut to
    ``gap_s`` (the presses are seconds long, the pauses between them minutes)."""
    out: list[np.ndarray] = []
    start = 0.0
    for pid in shown:
        t = t_s[press_id == pid]
        if t.size:
            out.append(t - t[0] + start)
            start = float(out[-1][-1]) + gap_s
    return np.concatenate(out) if out else np.zeros(0)


def plot_contact_error_histograms(run: EvaluateRun, path: str | Path) -> Path:
    """Held-out contact errors of eq. 3.8, eq. 3.11 and the learned estimate."""
    errs = {k: v[run.contact_mask] for k, v in run.contact_errors_mm.items()}
    finite = np.concatenate([e[np.isfinite(e)] for e in errs.values()] or [np.zeros(1)])
    top = float(np.percentile(finite, 99)) if finite.size else 1.0
    bins = np.linspace(0.0, max(top, 1e-3), 41)
    fig, axes = plt.subplots(1, len(errs), figsize=(4.2 * len(errs), 3.6), sharey=True,
                             squeeze=False, constrained_layout=True)
    for ax, (name, e) in zip(axes[0], errs.items(), strict=True):
        e = e[np.isfinite(e)]
        ax.hist(np.clip(e, 0, bins[-1]), bins=bins, color=COLORS.get(name, "0.5"), alpha=0.85)
        mean = float(e.mean()) if e.size else float("nan")
        ax.axvline(mean, color="k", lw=1, ls="--")
        ax.set_title(f"{name}: mean {mean:.2f} mm, median "
                     f"{float(np.median(e)) if e.size else float('nan'):.2f} mm", fontsize=9)
        ax.set_xlabel("contact error (mm)")
    axes[0][0].set_ylabel("samples")
    fig.suptitle("Contact point, held-out presses" if run.held_out else
                 "Contact point, stored calibration")
    return save_png(fig, path, dpi=DPI)


def plot_force_traces_of(run: EvaluateRun, path: str | Path) -> Path:
    """Fig. 3.26 of an evaluation: ``options.traces`` presses back to back, truth and every
    held-out estimate."""
    from biotac_calib.plots.force_figures import plot_force_traces

    shown = trace_presses(run)
    sel = np.isin(run.press_id, shown)
    title = (f"{run.sensor}: normal force in {shown.size} presses, drawn back to back "
             "(fig. 3.26)")
    # the thesis' estimators and the learned one; the baseline is in the error histograms
    return plot_force_traces(back_to_back(run.t_s, run.press_id, shown), run.force_n[sel],
                             {k: v[sel] for k, v in run.force_estimates_n.items()
                              if k != "plain_ridge"}, path, title=title)


def plot_force_errors_of(run: EvaluateRun, path: str | Path) -> Path:
    """Fig. 3.27 of an evaluation: the held-out force error of every estimator."""
    from biotac_calib.plots.force_figures import plot_force_error_histograms

    errors = {k: np.abs(v - run.force_n) for k, v in run.force_estimates_n.items()}
    return plot_force_error_histograms(errors, path)


METHOD_POINTS = 6000
"""Contacts fig. 3.23 scatters per method (a seeded subset): four panels of all 16,000
samples cost seconds and show no more than 6,000 do."""


def plot_electrode_methods_of(run: EvaluateRun, path: str | Path) -> Path | None:
    """Fig. 3.23 of an evaluation (None when it compared no electrode methods)."""
    if not run.electrode_methods:
        return None
    from biotac_calib.plots.electrode_figures import plot_electrode_method_comparison

    return plot_electrode_method_comparison(
        run.electrode_methods, path, errors_mm=run.electrode_errors_mm or None,
        contact_mm=run.electrode_contact_mm if run.electrode_errors_mm else None,
        max_points=METHOD_POINTS)


def plot_evaluate_run(run: EvaluateRun, folder: str | Path) -> list[Path]:
    """Every figure of an evaluation into ``folder``; returns the files."""
    out = Path(folder)
    files = [plot_force_traces_of(run, out / "force_traces.png"),
             plot_force_errors_of(run, out / "force_errors.png"),
             plot_contact_error_histograms(run, out / "contact_errors.png")]
    if run.pdc is not None:
        from biotac_calib.plots.force_figures import plot_pdc_force_band, plot_pdc_vs_force

        files.append(plot_pdc_vs_force(run.pdc, out / "pdc_vs_force.png"))
        files.append(plot_pdc_force_band(run.pdc, out / "pdc_force_band.png"))
    methods = plot_electrode_methods_of(run, out / "electrode_methods.png")
    if methods is not None:
        files.append(methods)
    return files
