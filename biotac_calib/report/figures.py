"""The report's figures: every thesis figure a report run can draw, from the run alone.

``FIGURES`` lists them in report order with the thesis figure each reproduces and its
caption. ``draw_figures`` draws the ones the run's parts allow into ``plots/<part>/`` (PNG and
SVG) and gives, for each one it cannot draw, the reason (``DrawnFigures.missing``). With
``jobs`` above 1 the figures are drawn by forked worker processes, each from the same
in-memory run (nothing is pickled but the file names).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from biotac_calib.report.run import ReportRun

Draw = Callable[["ReportRun", Path], "Path | str"]
"""Draws one figure into a folder: the file written, or the reason it cannot be drawn."""


@dataclass(frozen=True)
class FigureSpec:
    """One figure of the report.

    Attributes:
        key: Stable name (also the file stem under ``plots/<part>/``).
        part: The report section it belongs to.
        thesis: The thesis figure it reproduces ("3.18"; "" for the tool's own figures).
        caption: What it shows.
        draw: Draws it, or returns why it cannot be drawn.
    """

    key: str
    part: str
    thesis: str
    caption: str
    draw: Draw


@dataclass
class DrawnFigures:
    """Figures drawn (key -> PNG) and figures not drawn (key -> reason)."""

    files: dict[str, Path] = field(default_factory=dict)
    missing: dict[str, str] = field(default_factory=dict)


SURFACE_POINTS = 8000
"""Contacts fig. 3.19 scatters per method in the report (a seeded subset of the sweep's)."""


def _only(path: Path | None, reason: str) -> Path | str:
    return path if path is not None else reason


def _needs(run: ReportRun, part: str) -> str | None:
    """Why the figures of ``part`` cannot be drawn (None: they can)."""
    if getattr(run, part, None):
        return None
    step = {"grasp_sims": "simulate_grasp"}.get(part, part)
    why = run.failed.get(step) or run.skipped.get(step)
    return why or f"the {step} step did not run"


def _temperature(draw: Callable[[Any, Path], Path | None], name: str) -> Draw:
    def inner(run: ReportRun, folder: Path) -> Path | str:
        why = _needs(run, "temperature")
        if why:
            return why
        return _only(draw(run.temperature, folder / f"{name}.png"),
                     "the temperature fit has no traces")
    return inner


def _alpha(run: ReportRun, folder: Path) -> Path | str:
    from biotac_calib.plots import save_png
    from biotac_calib.plots.temperature_figures import alpha_layout_figure

    why = _needs(run, "temperature")
    if why:
        return why
    assert run.temperature is not None
    return save_png(alpha_layout_figure({s: f.alpha for s, f in run.temperature.sensors.items()}),
                    folder / "alpha_layout.png")


def _compensation(run: ReportRun, folder: Path) -> Path | str:
    import numpy as np

    from biotac_calib.plots import save_png
    from biotac_calib.plots.temperature_figures import compensation_figure

    why = _needs(run, "temperature")
    if why:
        return why
    assert run.temperature is not None
    fit = run.temperature
    sensor = run.options.probed if run.options.probed in fit.traces else next(iter(fit.traces),
                                                                             None)
    if sensor is None:
        return "the temperature fit has no traces"
    f, tr = fit.sensors[sensor], fit.traces[sensor]
    fig = compensation_figure(
        tr.t_s, tr.tdc, tr.electrodes, f.alpha, idle=tr.idle,
        title=f"{sensor}: warm-up {f.tdc_range_counts:.0f} tdc counts, residual "
              f"{np.median(f.residual_counts):.2f} counts (median), drift left "
              f"{np.median(f.drift_after_counts):.1f} counts")
    return save_png(fig, folder / "compensation.png")


def _replay_sensor(run: ReportRun, folder: Path) -> Path | str:
    from biotac_calib.plots.pipeline_figures import plot_replay

    why = _needs(run, "replay")
    if why:
        return why
    assert run.replay is not None
    traces = run.replay.traces
    sensor = run.options.probed if run.options.probed in traces else next(iter(traces))
    return plot_replay(traces[sensor], folder / f"replay_{sensor}.png")


def _all_pdc(run: ReportRun, folder: Path) -> Path | str:
    from biotac_calib.plots.pipeline_figures import plot_all_pdc

    why = _needs(run, "replay")
    if why:
        return why
    assert run.replay is not None
    return plot_all_pdc(run.replay, folder / "all_pdc.png")


def _slide(run: ReportRun, folder: Path) -> Path | str:
    return ("the saved replay keeps no pac samples, and no sliding contact is detected: "
            "record a slide over the skin and export its pac with biotac-calib replay")


def _sweep(name: str) -> Draw:
    def inner(run: ReportRun, folder: Path) -> Path | str:
        why = _needs(run, "sweep")
        if why:
            return why
        from biotac_calib.plots import contact_figures as pc

        assert run.sweep is not None
        res, path = run.sweep.result, folder / pc.PLOT_FILES[name]
        if name == "error_vs_exponent":
            return pc.plot_error_vs_exponent(res, path)
        errs = run.sweep.errors_at_best()
        if name == "error_surface":
            return pc.plot_error_on_surface(run.sweep.contact_mm, errs,
                                            {k: m.best_n for k, m in res.methods.items()}, path,
                                            radius_mm=res.radius_mm, max_points=SURFACE_POINTS)
        return pc.plot_electrode_sum_histograms(
            run.sweep.electrodes_norm.sum(axis=1), errs["original"], path, method="original",
            exponent=res.methods["original"].best_n)
    return inner


def _contacts_3d(method: str) -> Draw:
    def inner(run: ReportRun, folder: Path) -> Path | str:
        why = _needs(run, "sweep")
        if why:
            return why
        from biotac_calib.plots.contact_figures import CONTACTS_3D_FILES, plot_contacts_3d

        assert run.sweep is not None
        return plot_contacts_3d(run.sweep, folder / CONTACTS_3D_FILES[method], method=method)
    return inner


def _electrodes(method: str) -> Draw:
    def inner(run: ReportRun, folder: Path) -> Path | str:
        if method not in run.electrodes:
            return (run.failed.get("electrodes") or run.skipped.get("electrodes")
                    or ("needs ground truth (a probe session with wrench and tags): "
                        "only the minimum method was fitted"))
        from biotac_calib.plots.electrode_figures import plot_electrode_run

        return plot_electrode_run(run.electrodes[method], folder / method)[0]
    return inner


def _evaluate(name: str) -> Draw:
    def inner(run: ReportRun, folder: Path) -> Path | str:
        why = _needs(run, "evaluate")
        if why:
            return why
        from biotac_calib.plots import evaluate_figures as pe
        from biotac_calib.plots import force_figures as pf

        ev = run.evaluate
        assert ev is not None
        path = folder / f"{name}.png"
        if name == "electrode_methods":
            return _only(pe.plot_electrode_methods_of(ev, path),
                         "the evaluation compared no electrode methods")
        if name in ("pdc_vs_force", "pdc_force_band"):
            if ev.pdc is None:
                return "the evaluation has no pdc fit"
            fn = pf.plot_pdc_vs_force if name == "pdc_vs_force" else pf.plot_pdc_force_band
            return fn(ev.pdc, path)
        if name == "force_traces":
            return pe.plot_force_traces_of(ev, path)
        if name == "force_errors":
            return pe.plot_force_errors_of(ev, path)
        return pe.plot_contact_error_histograms(ev, path)
    return inner


def _learned(name: str) -> Draw:
    def inner(run: ReportRun, folder: Path) -> Path | str:
        why = _needs(run, "learned")
        if why:
            return why
        from biotac_calib.plots import learned_figures as pl

        assert run.learned is not None
        fn = pl.plot_learned_force if name == "learned_force" else pl.plot_learned_contact
        return fn(run.learned, folder / f"{name}.png")
    return inner


def _grasp(run: ReportRun, folder: Path) -> Path | str:
    why = _needs(run, "grasp_sims")
    if why:
        return why
    from biotac_calib.plots.grasp_figures import plot_simulated_grasp

    return plot_simulated_grasp(run.grasp_sims[0], folder)["grasp"]


def _grasp_replay(run: ReportRun, folder: Path) -> Path | str:
    if run.grasp_replay is None:
        return (run.failed.get("replay_grasp") or run.skipped.get("replay_grasp")
                or "no grasp recording")
    from biotac_calib.plots.grasp_figures import plot_grasp_replay

    return plot_grasp_replay(run.grasp_replay, folder)["grasp_replay"]


def _figures() -> list[FigureSpec]:
    from biotac_calib.plots.temperature_figures import plot_coldstart_overview, plot_tdc_celsius

    return [
        FigureSpec("coldstart_overview", "temperature", "3.7",
                   "The cold start: thermistor temperature, pdc of every finger and the 19 raw "
                   "electrodes of the first finger.",
                   _temperature(plot_coldstart_overview, "coldstart_overview")),
        FigureSpec("tdc_celsius", "temperature", "3.5",
                   "Thermistor temperature in degrees C (eq. 3.4) of every finger over the "
                   "cold start; samples not counted as idle are shaded.",
                   _temperature(plot_tdc_celsius, "tdc_celsius")),
        FigureSpec("alpha_layout", "temperature", "3.8",
                   "The temperature coefficients alpha_i on the electrode layout, one panel "
                   "per finger, one colour scale.", _alpha),
        FigureSpec("compensation", "temperature", "3.9",
                   "The probed finger's electrodes over the warm-up, before and after the "
                   "compensation of eq. 3.6.", _compensation),
        FigureSpec("replay", "replay", "3.2",
                   "The probed finger's 19 electrodes and pdc, raw (left) and filtered and "
                   "normalized (right); contact() intervals shaded, the normalization's state "
                   "below.", _replay_sensor),
        FigureSpec("all_pdc", "replay", "3.3",
                   "The pdc of every finger, raw (left) and filtered and normalized (right).",
                   _all_pdc),
        FigureSpec("slide", "replay", "3.4", "pac and pdc during a sliding contact.", _slide),
        FigureSpec("contacts_3d_original", "contact", "3.16",
                   "True (green) and estimated (blue) contacts of eq. 3.8 at its best exponent, "
                   "electrodes in red; up to 2000 samples.", _contacts_3d("original")),
        FigureSpec("contacts_3d_improved", "contact", "3.17",
                   "True (green) and estimated (blue) contacts of eq. 3.11 at its best "
                   "exponent, electrodes in red; up to 2000 samples.", _contacts_3d("improved")),
        FigureSpec("error_vs_exponent", "contact", "3.18",
                   "Mean contact error over the exponent n for eq. 3.8 and eq. 3.11, minima "
                   "marked.", _sweep("error_vs_exponent")),
        FigureSpec("error_surface", "contact", "3.19",
                   "Contact error at the true contact on the unrolled skin, and its histogram, "
                   "for both methods.", _sweep("error_surface")),
        FigureSpec("electrode_sum", "contact", "3.20",
                   "Sum of the 19 normalized electrodes, errors below and above 4 mm "
                   "(eq. 3.8).", _sweep("electrode_sum")),
        FigureSpec("contact_errors", "contact", "",
                   "Held-out contact errors of every estimator (press folds).",
                   _evaluate("contact_errors")),
        FigureSpec("learned_contact", "contact", "",
                   "The learned contact estimator, held out per press fold.",
                   _learned("learned_contact")),
        FigureSpec("electrode_transfer_absolute", "electrodes", "3.21",
                   "Third-degree transfer functions of electrodes against the absolute force.",
                   _electrodes("absolute")),
        FigureSpec("electrode_transfer_partial", "electrodes", "3.21",
                   "Third-degree transfer functions against the partial force (eq. 3.12).",
                   _electrodes("partial")),
        FigureSpec("electrode_minima", "electrodes", "3.22",
                   "The 19 minima of the minimum method (eq. 3.13).", _electrodes("minimum")),
        FigureSpec("electrode_methods", "electrodes", "3.23",
                   "Contact error, uncalibrated against the three electrode methods, held out.",
                   _evaluate("electrode_methods")),
        FigureSpec("pdc_force_band", "force", "3.24",
                   "Contacts of the samples between 1.4 and 1.5 N coloured by their pdc: pdc "
                   "depends on where the skin is pressed.", _evaluate("pdc_force_band")),
        FigureSpec("pdc_vs_force", "force", "3.25",
                   "pdc against the true force per region, with the linear transfer functions.",
                   _evaluate("pdc_vs_force")),
        FigureSpec("force_traces", "force", "3.26",
                   "True normal force of four presses and the held-out estimates.",
                   _evaluate("force_traces")),
        FigureSpec("force_errors", "force", "3.27",
                   "Held-out force error of every estimator over the fitted range.",
                   _evaluate("force_errors")),
        FigureSpec("learned_force", "force", "",
                   "The learned force estimator, held out per press fold.",
                   _learned("learned_force")),
        FigureSpec("grasp", "grasp", "4.4",
                   "Simulated two-finger grasp with this calibration (first seed): joint "
                   "positions, pdc, force and object displacement over the five phases.",
                   _grasp),
        FigureSpec("grasp_replay", "grasp_replay", "4.4",
                   "The recorded grasp replayed: contact(), the force estimate and algorithm "
                   "1's phases.", _grasp_replay),
    ]


FIGURES: list[FigureSpec] = []
SPECS: dict[str, FigureSpec] = {}


def figure_specs() -> list[FigureSpec]:
    """``FIGURES``, built on first use (the plot modules are imported lazily)."""
    if not FIGURES:
        FIGURES.extend(_figures())
        SPECS.update({f.key: f for f in FIGURES})
    return FIGURES


def _draw_one(run: ReportRun, spec: FigureSpec, plots: Path, svg: bool = False
              ) -> tuple[str, str, bool]:
    from biotac_calib.plots import figure_formats

    folder = plots / spec.part
    folder.mkdir(parents=True, exist_ok=True)
    # the report embeds PNG; SVG (a third of the drawing time) only when asked for
    with figure_formats(("png", "svg") if svg else ("png",)):
        out = spec.draw(run, folder)
    if isinstance(out, Path):
        return spec.key, str(out), True
    return spec.key, out, False


_FORKED: ReportRun | None = None


def _draw_forked(key: str, plots: str, svg: bool) -> tuple[str, str, bool]:
    assert _FORKED is not None
    return _draw_one(_FORKED, SPECS[key], Path(plots), svg)


def draw_figures(run: ReportRun, plots: Path, *, jobs: int = 1,
                 keys: Sequence[str] | None = None,
                 progress: Callable[[str], None] | None = None,
                 svg: bool = False) -> DrawnFigures:
    """Draw every figure of ``run`` (or ``keys``) into ``plots`` as PNG (and SVG with
    ``svg``); the same files whatever ``jobs`` is."""
    import matplotlib

    matplotlib.use("Agg")
    specs = [s for s in figure_specs() if keys is None or s.key in keys]
    results: list[tuple[str, str, bool]] = []
    if jobs > 1 and len(specs) > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        global _FORKED
        _FORKED = run
        try:
            ctx = multiprocessing.get_context("fork")
            with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
                futures = [pool.submit(_draw_forked, s.key, str(plots), svg) for s in specs]
                for f in futures:
                    results.append(f.result())
                    if progress is not None:
                        progress(results[-1][0])
        finally:
            _FORKED = None
    else:
        for s in specs:
            results.append(_draw_one(run, s, plots, svg))
            if progress is not None:
                progress(s.key)
    drawn = DrawnFigures()
    for key, value, ok in results:
        if ok:
            drawn.files[key] = Path(value)
        else:
            drawn.missing[key] = value
    return drawn
