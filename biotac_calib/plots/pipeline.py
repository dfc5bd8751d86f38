"""Replay figures: raw vs. filtered and normalized data per sensor (thesis fig. 3.2/3.3).

Contact intervals detected by the normalization are shaded. The figures draw from a
``ReplayTrace`` (what a replay run keeps), never from the recording.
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
from biotac_calib.runs import FIGURE_POINTS

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from biotac_calib.pipeline.job import ReplayRun, ReplayTrace

FloatArray = npt.NDArray[np.float64]

MAX_POINTS = FIGURE_POINTS
"""Samples drawn per line at most (longer series are thinned by a constant stride)."""


def _stride(n: int, max_points: int = MAX_POINTS) -> int:
    return max(1, -(-n // max_points))


def shade_spans(
    ax: Axes, spans_s: npt.ArrayLike, *, color: str = "tab:orange", alpha: float = 0.18,
    label: str | None = "contact",
) -> None:
    """Shade time spans (first, last sample time in s; c x 2) on a time axis."""
    for i, (a, b) in enumerate(np.asarray(spans_s, dtype=np.float64).reshape(-1, 2)):
        ax.axvspan(a, b, color=color, alpha=alpha, lw=0, label=label if i == 0 else None)


def index_spans(t_s: npt.ArrayLike, intervals: Sequence[tuple[int, int]]) -> FloatArray:
    """Sample-index intervals ``[start, stop)`` as (first, last sample time) spans."""
    t = np.asarray(t_s, dtype=np.float64)
    rows = [(t[a], t[min(b, t.size) - 1]) for a, b in intervals if b > a and a < t.size]
    return np.array(rows, dtype=np.float64).reshape(-1, 2)


def plot_channels(
    ax: Axes, t_s: npt.ArrayLike, values: npt.ArrayLike, *, ylabel: str,
    title: str | None = None, spans_s: npt.ArrayLike = (), lw: float = 0.7,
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
    shade_spans(ax, spans_s)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)


def replay_figure(trace: ReplayTrace, *, title: str | None = None) -> Figure:
    """Fig. 3.2/3.3 for one sensor: left raw, right filtered and normalized; contacts shaded.

    Top row electrodes, bottom row pdc (raw with its EMA on the left).
    """
    t, iv = trace.t_s, trace.contacts_s
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True, constrained_layout=True)
    plot_channels(axes[0, 0], t, trace.raw_electrodes, ylabel="electrode (counts)",
                  title="raw electrodes", spans_s=iv)
    comp = " + temperature compensated" if trace.temperature_compensated else ""
    plot_channels(axes[0, 1], t, trace.normalized_electrodes, ylabel="electrode (counts)",
                  title=f"filtered{comp} + normalized electrodes", spans_s=iv)
    plot_channels(axes[1, 0], t, trace.raw_pdc, ylabel="pdc (counts)",
                  title="raw pdc and its EMA", spans_s=iv, color="0.6", label="raw")
    plot_channels(axes[1, 0], t, trace.filtered_pdc, ylabel="pdc (counts)", color="tab:blue",
                  label="filtered")
    axes[1, 0].legend(fontsize=8, loc="upper right")
    plot_channels(axes[1, 1], t, trace.normalized_pdc, ylabel="pdc (counts)",
                  title="normalized pdc", spans_s=iv, color="tab:blue", label="normalized")
    if trace.reset_t_s.size:
        axes[1, 1].plot(trace.reset_t_s, trace.reset_pdc, "|", color="tab:green",
                        ms=8, label="offset reset")
    axes[1, 1].legend(fontsize=8, loc="upper right")
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title or f"{trace.sensor_id}: {len(iv)} contact(s), "
                          f"{trace.reset_t_s.size} offset reset(s)")
    return fig


def plot_replay(trace: ReplayTrace, path: str | Path) -> Path:
    """Draw ``replay_figure`` and save it as PNG."""
    return save_png(replay_figure(trace), path)


def plot_replays(traces: Mapping[str, ReplayTrace] | ReplayRun, folder: str | Path) -> list[Path]:
    """``replay_<id>.png`` for every sensor of a replay run (or of its traces)."""
    items = traces if isinstance(traces, Mapping) else traces.traces
    out = Path(folder)
    return [plot_replay(tr, out / f"replay_{sid}.png") for sid, tr in items.items()]
