"""Replay figures: raw vs. filtered and normalized data per sensor (thesis fig. 3.2/3.3).

Contact intervals detected by the normalization are shaded.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from biotac_calib.plots import save_png

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from biotac_calib.pipeline.replay import ReplayResult

MAX_POINTS = 20_000
"""Samples drawn per line at most (longer series are thinned by a constant stride)."""


def _stride(n: int, max_points: int = MAX_POINTS) -> int:
    return max(1, -(-n // max_points))


def shade_intervals(
    ax: Axes, t_s: npt.ArrayLike, intervals: Sequence[tuple[int, int]], *,
    color: str = "tab:orange", alpha: float = 0.18, label: str | None = "contact",
) -> None:
    """Shade sample-index intervals ``[start, stop)`` on a time axis."""
    t = np.asarray(t_s, dtype=np.float64)
    for i, (a, b) in enumerate(intervals):
        if b <= a or a >= t.size:
            continue
        ax.axvspan(t[a], t[min(b, t.size) - 1], color=color, alpha=alpha, lw=0,
                   label=label if i == 0 else None)


def plot_channels(
    ax: Axes, t_s: npt.ArrayLike, values: npt.ArrayLike, *, ylabel: str,
    title: str | None = None, intervals: Sequence[tuple[int, int]] = (), lw: float = 0.7,
    color: str | None = None, label: str | None = None,
) -> None:
    """Plot one channel (n) or several (n x k) over time, thinned to ``MAX_POINTS``."""
    t = np.asarray(t_s, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    step = _stride(t.size)
    if v.ndim == 1:
        ax.plot(t[::step], v[::step], lw=lw, color=color, label=label)
    else:
        colors = plt.get_cmap("tab20")(np.linspace(0, 1, v.shape[1], endpoint=False))
        for i in range(v.shape[1]):
            ax.plot(t[::step], v[::step, i], lw=lw, color=colors[i],
                    label=f"E{i + 1}" if label is None else None)
    shade_intervals(ax, t, intervals)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)


def replay_figure(result: ReplayResult, *, t0_ns: int | None = None,
                  title: str | None = None) -> Figure:
    """Fig. 3.2/3.3 for one sensor: left raw, right filtered and normalized; contacts shaded.

    Top row electrodes, bottom row pdc (raw with its EMA on the left).
    """
    from biotac_calib.pipeline.replay import contact_intervals

    t0 = int(result.t_ns[0]) if t0_ns is None and len(result) else int(t0_ns or 0)
    t = (result.t_ns - t0) / 1e9
    iv = contact_intervals(result)
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True, constrained_layout=True)
    plot_channels(axes[0, 0], t, result.raw_electrodes, ylabel="electrode (counts)",
                  title="raw electrodes", intervals=iv)
    comp = " + temperature compensated" if result.temperature_compensated else ""
    plot_channels(axes[0, 1], t, result.normalized_electrodes, ylabel="electrode (counts)",
                  title=f"filtered{comp} + normalized electrodes", intervals=iv)
    plot_channels(axes[1, 0], t, result.raw_pdc, ylabel="pdc (counts)",
                  title="raw pdc and its EMA", intervals=iv, color="0.6", label="raw")
    plot_channels(axes[1, 0], t, result.filtered_pdc, ylabel="pdc (counts)", color="tab:blue",
                  label="filtered")
    axes[1, 0].legend(fontsize=8, loc="upper right")
    plot_channels(axes[1, 1], t, result.normalized_pdc, ylabel="pdc (counts)",
                  title="normalized pdc", intervals=iv, color="tab:blue", label="normalized")
    resets = result.offset_reset_indices
    if resets.size:
        axes[1, 1].plot(t[resets], result.normalized_pdc[resets], "|", color="tab:green",
                        ms=8, label="offset reset")
    axes[1, 1].legend(fontsize=8, loc="upper right")
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title or f"{result.sensor_id}: {len(iv)} contact(s), "
                          f"{resets.size} offset reset(s)")
    return fig


def plot_replay(result: ReplayResult, path: str | Path, *, t0_ns: int | None = None) -> Path:
    """Draw ``replay_figure`` and save it as PNG."""
    return save_png(replay_figure(result, t0_ns=t0_ns), path)


def plot_replays(results: Mapping[str, ReplayResult], folder: str | Path, *,
                 t0_ns: int | None = None) -> list[Path]:
    """``replay_<id>.png`` for every sensor, on a common time origin (default: earliest)."""
    if t0_ns is None:
        starts = [int(r.t_ns[0]) for r in results.values() if len(r)]
        t0_ns = min(starts) if starts else 0
    out = Path(folder)
    return [plot_replay(r, out / f"replay_{sid}.png", t0_ns=t0_ns) for sid, r in results.items()]
