"""Replay figures: raw vs. filtered and normalized data per sensor (thesis fig. 3.2/3.3).

The contacts of contact() (``pipeline.contact``) are shaded; the normalization state machine's
are a bar along the bottom of the pdc panels; the resets of a stuck offset have their own
marker. The figures draw from a ``ReplayTrace`` (what a replay run keeps), never from the
recording.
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

from biotac_calib.core.saved_runs import FIGURE_POINTS
from biotac_calib.plots import save_png

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from biotac_calib.jobs.replay_job import ReplayRun, ReplayTrace

FloatArray = npt.NDArray[np.float64]

MAX_POINTS = FIGURE_POINTS
"""Samples drawn per line at most (longer series are thinned by a constant stride)."""


def _stride(n: int, max_points: int = MAX_POINTS) -> int:
    return max(1, -(-n // max_points))


def shade_spans(
    ax: Axes, spans_s: npt.ArrayLike, *, color: str = "tab:orange", alpha: float = 0.18,
    label: str | None = "contact",
) -> None:
    """Shade time spans (first, last sample time in s; c x 2) on a time axis.

    One collection for all spans (full axes height): hundreds of contacts as one artist, not
    hundreds of patches to lay out and draw.
    """
    spans = np.asarray(spans_s, dtype=np.float64).reshape(-1, 2)
    if spans.size:
        ax.broken_barh([(a, b - a) for a, b in spans.tolist()], (0.0, 1.0),
                       transform=ax.get_xaxis_transform(), color=color, alpha=alpha, lw=0,
                       label=label)


def index_spans(t_s: npt.ArrayLike, intervals: Sequence[tuple[int, int]]) -> FloatArray:
    """Sample-index intervals ``[start, stop)`` as (first, last sample time) spans."""
    t = np.asarray(t_s, dtype=np.float64)
    rows = [(t[a], t[min(b, t.size) - 1]) for a, b in intervals if b > a and a < t.size]
    return np.array(rows, dtype=np.float64).reshape(-1, 2)


def state_bar(ax: Axes, spans_s: npt.ArrayLike, *, color: str = "tab:purple",
              label: str | None = "state machine contact") -> None:
    """The state machine's contact spans as a bar along the bottom of the axes."""
    spans = np.asarray(spans_s, dtype=np.float64).reshape(-1, 2)
    if spans.size:
        ax.broken_barh([(a, b - a) for a, b in spans.tolist()], (0.0, 0.035),
                       transform=ax.get_xaxis_transform(), color=color, alpha=0.8, lw=0,
                       label=label)


def plot_channels(
    ax: Axes, t_s: npt.ArrayLike, values: npt.ArrayLike, *, ylabel: str,
    title: str | None = None, spans_s: npt.ArrayLike = (), lw: float = 0.7,
    color: str | None = None, label: str | None = None, span_label: str = "contact",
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
    shade_spans(ax, spans_s, label=span_label)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)


def replay_figure(trace: ReplayTrace, *, title: str | None = None) -> Figure:
    """Fig. 3.2/3.3 for one sensor: left raw, right filtered and normalized.

    Top row electrodes, bottom row pdc (raw with its EMA on the left). contact()'s contacts
    are shaded, the state machine's are a bar under the pdc traces, offset resets are ticks
    on the normalized pdc and the resets of a stuck offset red triangles.
    """
    t, iv = trace.t_s, trace.contacts_s
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True, constrained_layout=True)
    plot_channels(axes[0, 0], t, trace.raw_electrodes, ylabel="electrode (counts)",
                  title="raw electrodes", spans_s=iv)
    comp = " + temperature compensated" if trace.temperature_compensated else ""
    plot_channels(axes[0, 1], t, trace.normalized_electrodes, ylabel="electrode (counts)",
                  title=f"filtered{comp} + normalized electrodes", spans_s=iv)
    plot_channels(axes[1, 0], t, trace.raw_pdc, ylabel="pdc (counts)",
                  title="raw pdc and its EMA", spans_s=iv, color="0.6", label="raw",
                  span_label="contact()")
    plot_channels(axes[1, 0], t, trace.filtered_pdc, ylabel="pdc (counts)", color="tab:blue",
                  label="filtered")
    axes[1, 0].legend(fontsize=8, loc="upper right")
    plot_channels(axes[1, 1], t, trace.normalized_pdc, ylabel="pdc (counts)",
                  title="normalized pdc", spans_s=iv, color="tab:blue", label="normalized",
                  span_label="contact()")
    if trace.reset_t_s.size:
        axes[1, 1].plot(trace.reset_t_s, trace.reset_pdc, "|", color="tab:green",
                        ms=8, label="offset reset")
    if trace.auto_reset_t_s.size:
        # the output at a reset sample is exactly 0
        axes[1, 1].plot(trace.auto_reset_t_s, np.zeros(trace.auto_reset_t_s.size), "v",
                        color="tab:red", ms=8, label="stuck offset reset")
    for ax in axes[1]:
        state_bar(ax, trace.state_contacts_s, label="state machine contact" if ax is axes[1, 1]
                  else None)
        ax.set_xlabel("time (s)")
    axes[1, 1].legend(fontsize=8, loc="upper right")
    stuck = f" ({trace.auto_reset_t_s.size} of a stuck offset)" if trace.auto_reset_t_s.size else ""
    fig.suptitle(title or f"{trace.sensor_id}: {len(iv)} contact(s), "
                          f"{len(trace.state_contacts_s)} of the state machine, "
                          f"{trace.reset_t_s.size} offset reset(s){stuck}")
    return fig


def plot_replay(trace: ReplayTrace, path: str | Path) -> Path:
    """Draw ``replay_figure`` and save it as PNG."""
    return save_png(replay_figure(trace), path)


def plot_replays(traces: Mapping[str, ReplayTrace] | ReplayRun, folder: str | Path) -> list[Path]:
    """``replay_<id>.png`` for every sensor of a replay run (or of its traces)."""
    items = traces if isinstance(traces, Mapping) else traces.traces
    out = Path(folder)
    return [plot_replay(tr, out / f"replay_{sid}.png") for sid, tr in items.items()]


def sensor_colors(ids: Sequence[str]) -> dict[str, str]:
    """One tab10 colour per sensor, in the given order (the same sensor order gives the same
    colours in every multi-sensor figure)."""
    return {sid: f"C{i % 10}" for i, sid in enumerate(ids)}


def all_pdc_figure(traces: Mapping[str, ReplayTrace]) -> Figure:
    """Fig. 3.3: the pdc of every sensor, raw (left) and filtered + normalized (right).

    One line per sensor in its own colour; under the normalized lines each sensor with
    contacts gets a row of thin bars in its colour, its contact() intervals, which shows
    the contacts without hiding the other sensors' lines the way shading would.

    Raises:
        OptionError: ``traces`` has no sensor.
    """
    from biotac_calib.core.errors import OptionError

    if not traces:
        raise OptionError("traces", "has no sensor to draw; give a replay run with at least "
                                    "one sensor")
    colors = sensor_colors(list(traces))
    fig, (raw_ax, norm_ax) = plt.subplots(1, 2, figsize=(11, 4.6), sharex=True,
                                          constrained_layout=True)
    for sid, tr in traces.items():
        step = _stride(tr.t_s.size)
        raw_ax.plot(tr.t_s[::step], tr.raw_pdc[::step], lw=0.8, color=colors[sid], label=sid)
        norm_ax.plot(tr.t_s[::step], tr.normalized_pdc[::step], lw=0.8, color=colors[sid],
                     label=sid)
    with_contacts = {sid: np.asarray(tr.contacts_s, np.float64).reshape(-1, 2)
                     for sid, tr in traces.items() if np.size(tr.contacts_s)}
    if with_contacts:
        lo, hi = norm_ax.get_ylim()
        row = 0.04 * (hi - lo)
        for k, (sid, spans) in enumerate(with_contacts.items()):
            # one row per sensor below the lowest line, first sensor on top
            norm_ax.broken_barh([(a, b - a) for a, b in spans.tolist()],
                                (lo - (k + 1) * row, 0.7 * row), color=colors[sid], lw=0)
        norm_ax.set_ylim(lo - (len(with_contacts) + 0.3) * row, hi)
    raw_ax.set_title("raw pdc", fontsize=10)
    norm_ax.set_title("filtered + normalized pdc (bars: each sensor's contact() intervals)",
                      fontsize=10)
    raw_ax.set_ylabel("pdc (counts)")
    norm_ax.set_ylabel("pdc - offset (counts)")
    for ax in (raw_ax, norm_ax):
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    raw_ax.legend(fontsize=8, loc="best", title="sensor", title_fontsize=8)
    fig.suptitle("Fig. 3.3: pdc of every BioTac during rest and contacts")
    return fig


def plot_all_pdc(traces: Mapping[str, ReplayTrace] | ReplayRun, path: str | Path) -> Path:
    """Draw ``all_pdc_figure`` (fig. 3.3) of a replay run (or of its traces) and save it.

    Raises:
        OptionError: No sensor in the run.
    """
    items = traces if isinstance(traces, Mapping) else traces.traces
    return save_png(all_pdc_figure(items), path)
