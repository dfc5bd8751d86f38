"""Temperature-compensation figures (thesis fig. 3.5, 3.7, 3.8, 3.9).

* ``alpha_layout_figure``: alpha_i on the electrode layout, one panel per finger (fig. 3.8).
* ``compensation_figure``: temperature, and electrodes before / after eq. 3.6 over the
  warm-up (fig. 3.7 / 3.9).
* ``tdc_celsius_figure``: thermistor temperature of every sensor (fig. 3.5).
* ``coldstart_overview_figure``: temperature and pdc of every sensor, electrodes of the first
  (fig. 3.7).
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
from matplotlib.colors import Normalize

from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, N_ELECTRODES, SKIN_RADIUS_MM
from biotac_calib.core.saved_runs import FIGURE_POINTS, thin
from biotac_calib.core.units import tdc_celsius
from biotac_calib.plots import save_png
from biotac_calib.plots.pipeline_figures import (
    index_spans,
    plot_channels,
    sensor_colors,
    shade_spans,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.cm import ScalarMappable
    from matplotlib.figure import Figure

    from biotac_calib.fit.temperature_fit import CompensationTrace, TemperatureFit

FloatArray = npt.NDArray[np.float64]


def electrode_layout_mm() -> tuple[FloatArray, FloatArray]:
    """Flat layout of E1..E19: x along the finger and the arc around the x axis (mm).

    The electrode centres projected on the skin are unrolled about the finger axis: arc 0 is
    the pad centre line (E17-E19), negative arcs the E1-E6 side, positive the E11-E16 side,
    so the mirror symmetry of the alpha map (fig. 3.8) shows about the horizontal axis.
    """
    p = ELECTRODE_SURFACE_MM
    return p[:, 0].copy(), SKIN_RADIUS_MM * np.arctan2(p[:, 1], -p[:, 2])


def plot_alpha_layout(
    ax: Axes, alpha: npt.ArrayLike, *, norm: Normalize | None = None, title: str | None = None,
    cmap: str = "viridis",
) -> ScalarMappable:
    """Fig. 3.8 panel: each electrode a disc coloured by its alpha, numbered.

    A sensor with another electrode count than 19 (BioTac SP) is drawn as bars instead.

    Returns:
        The mappable for a colorbar.
    """
    a = np.asarray(alpha, dtype=np.float64)
    norm = norm or Normalize(vmin=float(a.min()), vmax=float(a.max()) or 1.0)
    if a.shape[0] != N_ELECTRODES:
        colors = plt.get_cmap(cmap)(norm(a))
        ax.bar(np.arange(1, a.shape[0] + 1), a, color=colors)
        ax.set_xlabel("electrode")
        ax.set_ylabel("alpha (counts / tdc count)")
        mappable = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    else:
        x, arc = electrode_layout_mm()
        mappable = ax.scatter(x, arc, c=a, s=380, cmap=cmap, norm=norm, edgecolors="k",
                              linewidths=0.6)
        for i in range(N_ELECTRODES):
            shade = float(norm(a[i]))
            label = ax.text(x[i], arc[i], str(i + 1), ha="center", va="center", fontsize=7,
                            color="k" if shade > 0.55 else "w")
            label.set_in_layout(False)  # inside the axes: the layout need not measure 19 x 5
        ax.set_xlabel("x (mm, toward the tip)")
        ax.set_ylabel("arc (mm)")
        ax.set_aspect("equal")
        ax.set_xlim(x.min() - 2.0, x.max() + 2.0)
        ax.set_ylim(arc.min() - 2.0, arc.max() + 2.0)
    if title:
        ax.set_title(title, fontsize=10)
    return mappable


def alpha_layout_figure(alphas: Mapping[str, npt.ArrayLike], *, cmap: str = "viridis") -> Figure:
    """Fig. 3.8: one alpha layout panel per sensor, one shared colour scale."""
    ids = list(alphas)
    if not ids:
        raise ValueError("no alpha to plot")
    values = np.concatenate([np.asarray(alphas[i], np.float64) for i in ids])
    norm = Normalize(vmin=float(values.min()), vmax=float(values.max()))
    cols = min(3, len(ids))
    rows = -(-len(ids) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.4 * rows), squeeze=False,
                             constrained_layout=True)
    mappables = [plot_alpha_layout(ax, alphas[sid], norm=norm, title=sid, cmap=cmap)
                 for ax, sid in zip(axes.flat, ids, strict=False)]
    for ax in list(axes.flat)[len(ids):]:
        ax.set_visible(False)
    fig.colorbar(mappables[0], ax=axes, label="alpha (electrode counts per tdc count)", shrink=0.8)
    fig.suptitle("Temperature coefficients on the electrode layout (eq. 3.6)")
    return fig


def plot_compensation(
    axes: tuple[Axes, Axes, Axes], t_s: npt.ArrayLike, tdc: npt.ArrayLike,
    electrodes: npt.ArrayLike, compensated: npt.ArrayLike, *,
    idle: npt.ArrayLike | None = None,
) -> None:
    """Fig. 3.7 / 3.9: thermistor temperature, electrodes before and after eq. 3.6.

    The electrodes are drawn relative to their first value (before) and to their first
    compensated value (after) so all 19 share one axis; non-idle samples are shaded.
    """
    from biotac_calib.pipeline.replay import contact_intervals

    e = np.asarray(electrodes, dtype=np.float64)
    c = np.asarray(compensated, dtype=np.float64)
    iv = (index_spans(t_s, contact_intervals(~np.asarray(idle, dtype=bool)))
          if idle is not None else np.zeros((0, 2)))
    plot_channels(axes[0], t_s, tdc_celsius(tdc), ylabel="temperature (°C)",
                  title="thermistor temperature (eq. 3.4)", spans_s=iv, color="tab:red",
                  label="tdc")
    plot_channels(axes[1], t_s, e - e[:1], ylabel="e - e(0) (counts)",
                  title="electrodes before compensation", spans_s=iv)
    plot_channels(axes[2], t_s, c - c[:1], ylabel="e' - e'(0) (counts)",
                  title="electrodes after compensation e' = e - tdc * alpha (eq. 3.6)",
                  spans_s=iv)
    axes[2].set_xlabel("time (s)")


def compensation_figure(
    t_s: npt.ArrayLike, tdc: npt.ArrayLike, electrodes: npt.ArrayLike, alpha: npt.ArrayLike,
    *, idle: npt.ArrayLike | None = None, title: str | None = None,
) -> Figure:
    """Fig. 3.7 / 3.9 for one sensor, compensating ``electrodes`` with ``alpha``."""
    from biotac_calib.pipeline.temperature_stage import subtract_temperature

    fig, axes = plt.subplots(3, 1, figsize=(10, 8.5), sharex=True, constrained_layout=True)
    comp = subtract_temperature(electrodes, tdc, alpha)
    plot_compensation((axes[0], axes[1], axes[2]), t_s, tdc, electrodes, comp, idle=idle)
    if title:
        fig.suptitle(title)
    return fig


def plot_temperature_fit(fit: TemperatureFit, folder: str | Path) -> list[Path]:
    """Write ``alpha_layout.png`` and ``compensation_<id>.png`` for a temperature fit.

    Draws from the fit alone (its traces), so a fit loaded from its run folder redraws the
    same figures.

    Args:
        fit: A ``biotac_calib.fit.temperature_fit.TemperatureFit`` from ``fit_temperature_job``.
        folder: Output folder.

    Returns:
        The files written.
    """
    out = Path(folder)
    written = [save_png(alpha_layout_figure({sid: f.alpha for sid, f in fit.sensors.items()}),
                        out / "alpha_layout.png")]
    for sid, f in fit.sensors.items():
        tr = fit.traces.get(sid)
        if tr is None:
            continue
        fig = compensation_figure(
            tr.t_s, tr.tdc, tr.electrodes, f.alpha, idle=tr.idle,
            title=f"{sid}: warm-up {f.tdc_range_counts:.0f} tdc counts, residual "
                  f"{np.median(f.residual_counts):.2f} counts (median), drift left "
                  f"{np.median(f.drift_after_counts):.1f} counts",
        )
        written.append(save_png(fig, out / f"compensation_{sid}.png"))
    return written


def _trace_ids(fit: TemperatureFit) -> list[str]:
    """Sensors with a trace, in the fit's sensor order (then any trace without a fit)."""
    ids = [sid for sid in fit.sensors if sid in fit.traces]
    return ids + [sid for sid in fit.traces if sid not in ids]


def _not_idle_spans(tr: CompensationTrace) -> FloatArray:
    """The trace's non-idle samples as (first, last sample time) spans."""
    from biotac_calib.pipeline.replay import contact_intervals

    idle = np.asarray(tr.idle, dtype=bool)
    if idle.shape != tr.t_s.shape:
        return np.zeros((0, 2))
    return index_spans(tr.t_s, contact_intervals(~idle))


def _draw_celsius(ax: Axes, fit: TemperatureFit, ids: list[str], colors: Mapping[str, str],
                  *, shade: bool) -> None:
    """Eq. 3.4 temperature of every sensor, optionally its non-idle spans shaded in its colour."""
    for sid in ids:
        tr = fit.traces[sid]
        sel = thin(tr.t_s.size, FIGURE_POINTS)
        ax.plot(tr.t_s[sel], tdc_celsius(tr.tdc[sel]), lw=1.0, color=colors[sid], label=sid)
        if shade:
            shade_spans(ax, _not_idle_spans(tr), color=colors[sid], alpha=0.15,
                        label=f"{sid} not idle")
    ax.set_ylabel("temperature (°C)")
    ax.grid(alpha=0.3)


def tdc_celsius_figure(fit: TemperatureFit) -> Figure | None:
    """Fig. 3.5: thermistor temperature (eq. 3.4, °C) of every sensor over the cold start.

    The samples the fit did not count as idle (contacts and their guard) are shaded in the
    sensor's colour. None when the fit has no traces.
    """
    ids = _trace_ids(fit)
    if not ids:
        return None
    colors = sensor_colors(ids)
    fig, ax = plt.subplots(figsize=(10, 4.4), constrained_layout=True)
    _draw_celsius(ax, fit, ids, colors, shade=True)
    ax.set_xlabel("time since the sensor's first sample (s)")
    ax.legend(fontsize=8, loc="lower right", ncol=2)
    ax.set_title("Fig. 3.5: thermistor temperature (eq. 3.4) of every sensor")
    return fig


def plot_tdc_celsius(fit: TemperatureFit, path: str | Path) -> Path | None:
    """Draw ``tdc_celsius_figure`` (fig. 3.5) and save it; None (nothing written) without
    traces (a fit from ``fit_temperature`` rather than ``fit_temperature_job``)."""
    fig = tdc_celsius_figure(fit)
    return None if fig is None else save_png(fig, path)


def coldstart_overview_figure(fit: TemperatureFit) -> Figure | None:
    """Fig. 3.7: the cold start, three panels over one time axis.

    Top the thermistor temperature (eq. 3.4) of every sensor, middle the raw pdc of every
    sensor, bottom the 19 raw electrodes of the first sensor. Sensors whose trace has no pdc
    (a run saved before the traces kept it) are left out of the middle panel, which says
    "no pdc" when none has one. None when the fit has no traces.
    """
    ids = _trace_ids(fit)
    if not ids:
        return None
    colors = sensor_colors(ids)
    fig, axes = plt.subplots(3, 1, figsize=(11, 5.8), sharex=True, constrained_layout=True)
    _draw_celsius(axes[0], fit, ids, colors, shade=False)
    axes[0].set_title("thermistor temperature (eq. 3.4)", fontsize=10)
    with_pdc = [sid for sid in ids if fit.traces[sid].pdc.size == fit.traces[sid].t_s.size > 0]
    for sid in with_pdc:
        tr = fit.traces[sid]
        sel = thin(tr.t_s.size, FIGURE_POINTS)
        axes[1].plot(tr.t_s[sel], tr.pdc[sel], lw=0.8, color=colors[sid], label=sid)
    axes[1].set_title("raw pdc", fontsize=10)
    if not with_pdc:
        axes[1].text(0.5, 0.5, "no pdc in this run (saved before the traces kept it)",
                     transform=axes[1].transAxes, ha="center", va="center", color="0.4")
        axes[1].set_yticks([])
    axes[1].set_ylabel("pdc (counts)")
    axes[1].grid(alpha=0.3)
    first = fit.traces[ids[0]]
    plot_channels(axes[2], first.t_s, first.electrodes, ylabel="electrode (counts)",
                  title=f"the {first.electrodes.shape[1]} raw electrodes of {ids[0]}")
    axes[2].set_xlabel("time since the sensor's first sample (s)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=8, title="sensor",
               title_fontsize=8)
    fig.suptitle("Fig. 3.7: cold start, temperature, pdc and electrodes")
    return fig


def plot_coldstart_overview(fit: TemperatureFit, path: str | Path) -> Path | None:
    """Draw ``coldstart_overview_figure`` (fig. 3.7) and save it; None (nothing written)
    without traces."""
    fig = coldstart_overview_figure(fit)
    return None if fig is None else save_png(fig, path)
