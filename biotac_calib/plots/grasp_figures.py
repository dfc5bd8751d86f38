"""Grasp figures after thesis fig. 4.4: joint positions, pdc and force over the five phases.

The thesis' figure has two panels (the controlled joints' positions, the fingers' pdc); the
simulation adds the force (true vs the calibration's estimate, with the target) and the
object's displacement, the two things the verification judges. Drawn from a result object.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from biotac_calib.plots import save_png

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from biotac_calib.grasp.closed_loop import GraspSimRun

FINGER_COLORS = {"ff": "tab:blue", "th": "tab:red"}
JOINT_NAMES = {"ff": "ffj3", "th": "thj5"}


def mark_phases(axes: Sequence[Axes], phases: Sequence[dict[str, Any]], *, label: bool = True
                ) -> None:
    """Dashed lines at each phase start, its name over the top panel."""
    for p in phases:
        if p.get("start_s") is None:
            continue
        for ax in axes:
            ax.axvline(p["start_s"], color="0.5", lw=0.8, ls="--")
        if label:
            axes[0].annotate(p["name"].replace("_", " "), (p["start_s"], 1.0),
                             xycoords=("data", "axes fraction"), xytext=(2, 2),
                             textcoords="offset points", fontsize=7, rotation=30,
                             ha="left", va="bottom")


def _finger_lines(ax: Axes, t: npt.ArrayLike, values: npt.ArrayLike, *, fingers: Sequence[str],
                  style: str = "-", suffix: str = "", lw: float = 1.0) -> None:
    v = np.asarray(values, dtype=np.float64).reshape(len(np.asarray(t)), -1)
    for i, f in enumerate(fingers):
        ax.plot(t, v[:, i], style, color=FINGER_COLORS.get(f), lw=lw, label=f"{f}{suffix}")


def plot_simulated_grasp(run: GraspSimRun, folder: Path) -> dict[str, Path]:
    """``grasp.png``: fig. 4.4's joint and pdc panels plus force and object displacement."""
    from biotac_calib.grasp.closed_loop import FINGERS

    folder.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(4, 1, figsize=(8.0, 9.0), sharex=True,
                             gridspec_kw={"height_ratios": [1.0, 1.0, 1.2, 0.6]})
    ax_q, ax_p, ax_f, ax_x = axes
    for i, f in enumerate(FINGERS):
        ax_q.plot(run.t_s, run.q_rad[:, i], color=FINGER_COLORS[f], lw=1.0, label=JOINT_NAMES[f])
    ax_q.set_ylabel("joint position (rad)")
    _finger_lines(ax_p, run.tactile_t_s, run.pdc, fingers=FINGERS)
    if run.options.target_pdc is not None:
        ax_p.axhline(run.options.target_pdc, color="k", lw=0.8, ls=":", label="target")
    ax_p.set_ylabel("normalized pdc (counts)")
    _finger_lines(ax_f, run.t_s, run.true_force_n, fingers=FINGERS, suffix=" true", lw=1.2)
    _finger_lines(ax_f, run.tactile_t_s, run.force_estimate_n, fingers=FINGERS, style="--",
                  suffix=" estimate", lw=0.9)
    if run.options.target_force_n is not None:
        t = run.options.target_force_n
        tol = run.options.tolerance_rel
        ax_f.axhspan(t * (1 - tol), t * (1 + tol), color="0.85", lw=0,
                     label=f"target +-{100 * tol:.0f} %")
    ax_f.set_ylabel("normal force (N)")
    ax_x.plot(run.t_s, run.object_mm, color="k", lw=1.0)
    ax_x.axhspan(-run.options.max_displacement_mm, run.options.max_displacement_mm,
                 color="0.9", lw=0)
    ax_x.set_ylabel("object (mm)")
    ax_x.set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, lw=0.3, alpha=0.5)
    for ax in (ax_q, ax_p, ax_f):
        ax.legend(loc="upper left", fontsize=7, ncol=3)
    mark_phases(axes, run.phases)
    m = run.metrics
    verdict = "calibration ok" if m["calibration_ok"] else "calibration NOT ok"
    target = (f"{run.options.target_force_n:g} N" if run.options.target_force_n is not None
              else f"pdc {run.options.target_pdc:g}")
    fig.suptitle(f"Simulated two-finger grasp (fig. 4.4), {run.options.object} object, target "
                 f"{target}: {verdict}", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return {"grasp": save_png(fig, folder / "grasp.png")}


def plot_grasp_replay(run: Any, folder: Path) -> dict[str, Path]:
    """``grasp_replay.png``: per finger pdc with contact() shaded and the state machine's
    contact drawn beneath, the force estimate (and the truth where known), and the phases."""
    from biotac_calib.grasp.controller import PHASES
    from biotac_calib.plots.pipeline_figures import shade_spans

    folder.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 1, figsize=(10.0, 7.5), sharex=True,
                             gridspec_kw={"height_ratios": [1.2, 1.2, 0.5]})
    ax_p, ax_f, ax_ph = axes
    t = np.asarray(run.t_s)
    for i, f in enumerate(run.fingers):
        color = FINGER_COLORS.get(f, f"C{i}")
        ax_p.plot(t, run.pdc[:, i], color=color, lw=0.8, label=f"{f} pdc")
        d = np.diff(np.concatenate([[0], run.contact[:, i].astype(np.int8), [0]]))
        spans = np.stack([t[np.flatnonzero(d == 1)],
                          t[np.minimum(np.flatnonzero(d == -1), t.size) - 1]], axis=1)
        shade_spans(ax_p, spans, color=color, alpha=0.12, label=f"{f} contact()")
        lo = np.nanmin(run.pdc) if np.isfinite(run.pdc).any() else 0.0
        ax_p.fill_between(t, lo - (i + 1) * 6, lo - i * 6 - 1, where=run.state_contact[:, i],
                          color=color, alpha=0.6, lw=0, label=f"{f} state machine")
        if np.isfinite(run.force_estimate_n[:, i]).any():
            ax_f.plot(t, run.force_estimate_n[:, i], color=color, lw=0.9, label=f"{f} estimate")
        if np.isfinite(run.true_force_n[:, i]).any():
            ax_f.plot(t, run.true_force_n[:, i], color=color, lw=0.8, ls=":", label=f"{f} true")
    ax_p.set_ylabel("normalized pdc (counts)")
    ax_f.set_ylabel("normal force (N)")
    ax_ph.step(t, run.phase, where="post", color="k", lw=0.9)
    ax_ph.set_yticks(range(len(PHASES)), [p.replace("_", " ") for p in PHASES], fontsize=7)
    ax_ph.set_xlabel("time (s from the recording's first message)")
    if not ax_f.lines:
        ax_f.text(0.5, 0.5, "no force calibration for these fingers", transform=ax_f.transAxes,
                  ha="center", va="center", fontsize=9, color="0.4")
    for ax in (ax_p, ax_f):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=7, ncol=3)
        ax.grid(True, lw=0.3, alpha=0.5)
    fig.suptitle("Replayed grasp: contact(), force estimate and algorithm 1's phases (fig. 4.4)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return {"grasp_replay": save_png(fig, folder / "grasp_replay.png")}
