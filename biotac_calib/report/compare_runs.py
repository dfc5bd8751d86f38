"""``biotac-calib compare``: the figures of several report runs against a baseline run.

Each run folder holds the ``metrics.json`` that ``biotac-calib report`` writes (format
``biotac-calib-metrics/1``): per figure its value, unit, the direction that is better and its
noise. The last folder given is the baseline; every figure of every other run is compared with
it, and it got *worse* when it moved in its worse direction by more than
``sigma * sqrt(noise_run^2 + noise_baseline^2)`` (unknown noise counts as 0) plus a float floor
(``1e-9 + 1e-6 |baseline|``), so two equal runs never differ.

Two more changes fail the CI gate, for a figure with a direction (``better`` lower or
higher) whose baseline value is a finite number: the run *lost* it (absent, null, NaN or
infinite there: a broken run must not pass for "nothing got worse"), or its *unit changed*
(``mN`` against ``N``: the numbers are not compared at all, both units are named). A figure
the baseline does not have, or has not computed, is never a failure: there is nothing to
hold the run to.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from biotac_calib.core.errors import RecordingError
from biotac_calib.options import CompareOptions

METRICS_FORMAT = "biotac-calib-metrics/1"
"""The ``format`` of a run folder's ``metrics.json`` that this module reads."""
COMPARE_FORMAT = "biotac-calib-compare/1"
"""The ``format`` of ``CompareResult.to_json()``."""
BETTER = ("lower", "higher")
"""Directions a figure can improve in; a figure with ``better`` null is shown, never worse."""
WORSE, LOST, UNIT_CHANGED = "worse", "lost", "unit changed"
"""What fails the CI gate (``Cell.regression``): moved the wrong way beyond the noise;
finite in the baseline but absent, null, NaN or infinite in the run; another unit."""
SIGNIFICANT = 6
"""Significant digits of every float in ``to_json`` (same runs, same JSON)."""
WAY_OUT = "give a run folder `biotac-calib report` wrote (it holds metrics.json)"


def _round(x: float | None) -> float | None:
    return None if x is None else float(f"{x:.{SIGNIFICANT}g}")


@dataclass(frozen=True)
class Metric:
    """One figure of one run (an entry of ``metrics.json``'s ``metrics``)."""

    value: float | None
    unit: str = ""
    statistic: str = ""
    better: str | None = None
    noise: float = 0.0
    part: str = ""
    label: str = ""
    nonfinite: str = ""
    """``inf``, ``-inf`` or ``nan`` when the file held that (``value`` is None then)."""


@dataclass(frozen=True)
class RunMetrics:
    """A run folder's ``metrics.json``: where it is, its run info, verdicts and figures."""

    name: str
    path: Path
    sensor: str
    created_utc: str
    tool_version: str
    verdicts: dict[str, str]
    metrics: dict[str, Metric]


def _bad(path: Path, problem: str) -> RecordingError:
    return RecordingError(f"{path}: {problem}; {WAY_OUT}")


def _number(path: Path, where: str, x: Any, *, optional: bool) -> float | None:
    """A finite float; None (JSON null, NaN, infinity) only where the schema allows it."""
    if x is None and optional:
        return None
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise _bad(path, f"{where} must be a number{' or null' if optional else ''}, not {x!r}")
    return float(x) if math.isfinite(x) else None


def _metric(path: Path, key: str, entry: Any) -> Metric:
    if not isinstance(entry, Mapping) or "value" not in entry:
        raise _bad(path, f"metrics.{key} must be an object with a value")
    better = entry.get("better")
    if better is not None and better not in BETTER:
        raise _bad(path, f"metrics.{key}.better must be lower, higher or null, not {better!r}")
    noise = _number(path, f"metrics.{key}.noise", entry.get("noise"), optional=True)
    if noise is not None and noise < 0:
        raise _bad(path, f"metrics.{key}.noise must be >= 0, not {noise:g}")
    raw = entry["value"]
    value = _number(path, f"metrics.{key}.value", raw, optional=True)
    # kept apart from null: NaN or infinity is what a broken run writes, and the table says so
    nonfinite = "" if value is not None or raw is None else str(float(raw))
    return Metric(value=value, unit=str(entry.get("unit") or ""),
                  statistic=str(entry.get("statistic") or ""), better=better,
                  noise=noise or 0.0, part=str(entry.get("part") or ""),
                  label=str(entry.get("label") or ""), nonfinite=nonfinite)


def read_run_metrics(folder: Path, *, name: str | None = None) -> RunMetrics:
    """A run folder's ``metrics.json``; ``RecordingError`` naming the file when it is missing,
    unreadable or not of ``METRICS_FORMAT``."""
    path = Path(folder) / "metrics.json"
    if not Path(folder).is_dir():
        raise _bad(Path(folder), "not a folder")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise _bad(path, "missing") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise _bad(path, f"unreadable ({type(exc).__name__}: {str(exc).splitlines()[0]})") from None
    if not isinstance(data, Mapping) or data.get("format") != METRICS_FORMAT:
        found = data.get("format") if isinstance(data, Mapping) else type(data).__name__
        raise _bad(path, f"format is {found!r}, not {METRICS_FORMAT!r}")
    metrics, verdicts, run = data.get("metrics"), data.get("verdicts") or {}, data.get("run") or {}
    if not isinstance(metrics, Mapping) or not isinstance(verdicts, Mapping) \
            or not isinstance(run, Mapping):
        raise _bad(path, "metrics must be an object (and verdicts, run objects when given)")
    return RunMetrics(
        name=name or Path(folder).name, path=Path(folder), sensor=str(run.get("sensor") or ""),
        created_utc=str(run.get("created_utc") or ""),
        tool_version=str(data.get("tool_version") or ""),
        verdicts={str(k): str(v.get("status")) if isinstance(v, Mapping) else str(v)
                  for k, v in sorted(verdicts.items())},
        metrics={str(k): _metric(path, str(k), v) for k, v in sorted(metrics.items())})


@dataclass(frozen=True)
class Cell:
    """One figure of one run against the baseline.

    Attributes:
        value: The run's value, None when missing.
        state: ``ok``, ``absent`` (no such figure in the run), ``not computed`` (null) or the
            value that is not a number: ``nan``, ``inf``, ``-inf``.
        unit: The run's unit of the figure ("" when absent).
        delta: value - baseline, None when either is missing or the units differ.
        ratio: value / baseline, None when either is missing, the units differ or the
            baseline is 0 (1 when both are 0).
        threshold: How far the figure may move in its worse direction before it is worse.
        regression: Why it fails the CI gate: ``WORSE``, ``LOST`` or
            ``UNIT_CHANGED``; None when it does not.
    """

    value: float | None
    state: str
    unit: str = ""
    delta: float | None = None
    ratio: float | None = None
    threshold: float | None = None
    regression: str | None = None

    @property
    def worse(self) -> bool:
        """Whether it fails the CI gate (got worse, was lost or changed its unit)."""
        return self.regression is not None

    def to_json(self) -> dict[str, Any]:
        return {"value": _round(self.value), "state": self.state, "unit": self.unit,
                "delta": _round(self.delta), "ratio": _round(self.ratio),
                "threshold": _round(self.threshold), "worse": self.worse,
                "regression": self.regression}

    def text(self) -> str:
        """The value as the table and the plot show it (``missing`` when absent)."""
        if self.value is None:
            return "missing" if self.state == "absent" else self.state
        return f"{self.value:.4g}"


def _unit_changed(cell: Cell, base: Cell) -> bool:
    """Both have a value, in different units (then they are not compared)."""
    return cell.value is not None and base.value is not None and cell.unit != base.unit


@dataclass(frozen=True)
class CompareRow:
    """One figure across the runs: its description (the baseline's, else the last run's that
    has it) and one cell per run, baseline last."""

    key: str
    unit: str
    better: str | None
    label: str
    cells: tuple[Cell, ...]


def _state(m: Metric | None) -> str:
    if m is None:
        return "absent"
    return "ok" if m.value is not None else (m.nonfinite or "not computed")


def _cell(run: Metric | None, base: Metric | None, sigma: float) -> Cell:
    # only a figure with a direction and a finite baseline holds the run to anything
    held = base is not None and base.value is not None and base.better in BETTER
    if run is None or run.value is None:
        return Cell(value=None, state=_state(run), unit="" if run is None else run.unit,
                    regression=LOST if held else None)
    if base is None or base.value is None:
        return Cell(value=run.value, state="ok", unit=run.unit)
    if run.unit != base.unit:
        # 1200 mN against 1.2 N: any delta would be a made-up number, so none is given
        return Cell(value=run.value, state="ok", unit=run.unit,
                    regression=UNIT_CHANGED if held else None)
    b, v = base.value, run.value
    delta = v - b
    ratio = v / b if b != 0 else (1.0 if v == 0 else None)
    threshold = max(sigma * math.hypot(run.noise, base.noise), 1e-9 + 1e-6 * abs(b))
    worse_by = {"lower": delta, "higher": -delta}.get(base.better or "", -math.inf)
    return Cell(value=v, state="ok", unit=run.unit, delta=delta, ratio=ratio,
                threshold=threshold, regression=WORSE if worse_by > threshold else None)


@dataclass(frozen=True)
class CompareResult:
    """Every figure of every run against the baseline (the last run), rows sorted by key."""

    runs: tuple[RunMetrics, ...]
    rows: tuple[CompareRow, ...]
    options: CompareOptions = field(default_factory=CompareOptions)

    @property
    def names(self) -> list[str]:
        """The runs' names (folder names), baseline last."""
        return [r.name for r in self.runs]

    @property
    def baseline(self) -> str:
        return self.runs[-1].name

    def worse(self) -> list[tuple[str, str]]:
        """(run, metric key) of every figure that fails the CI gate (got worse, was
        lost or changed its unit), in row then run order."""
        return [(run, row.key) for run, row, _ in self.regressions()]

    def regressions(self) -> list[tuple[str, CompareRow, Cell]]:
        """(run, row, cell) of every figure that fails the CI gate, in row then run
        order."""
        return [(self.runs[i].name, row, c) for row in self.rows
                for i, c in enumerate(row.cells) if c.worse]

    def why(self, row: CompareRow, cell: Cell, run: str) -> str:
        """How a failing figure of ``run`` fails, for people: ``worse``, ``lost (was 2, now
        inf)``, ``unit changed (N in base, mN in run)``."""
        base = row.cells[-1]
        if cell.regression == LOST:
            return f"lost (was {base.text()}, now {cell.text()})"
        if _unit_changed(cell, base):
            return (f"unit changed ({base.unit or 'no unit'} in {self.baseline}, "
                    f"{cell.unit or 'no unit'} in {run})")
        return str(cell.regression)

    def table_header(self) -> list[str]:
        """The table's columns: the metric, its unit, then one per run (the baseline marked)."""
        return ["metric", "unit", *self.names[:-1], f"{self.baseline} (baseline)"]

    def table_rows(self) -> list[list[str]]:
        """One row per metric: key, unit, then per run its value, the delta to the baseline
        and ``worse`` when it got worse; ``missing`` / ``not computed`` / ``nan`` / ``inf``
        when it has none (``(lost) worse`` when the baseline has one); its own unit and
        ``(unit changed)`` when that differs from the baseline's."""
        out = []
        for row in self.rows:
            cells = []
            for i, c in enumerate(row.cells):
                text = c.text()
                if i < len(row.cells) - 1:
                    # every failing cell ends in " worse" (what a terminal shows in red)
                    if c.delta is not None:
                        text += f" ({c.delta:+.3g})" + (" worse" if c.worse else "")
                    elif c.regression == LOST:
                        text += " (lost) worse"
                    elif _unit_changed(c, row.cells[-1]):
                        text += f" {c.unit or '(no unit)'} (unit changed)" + (
                            " worse" if c.worse else "")
                cells.append(text)
            out.append([row.key, row.unit, *cells])
        return out

    def worse_line(self) -> str:
        """One line naming what got worse, or saying nothing did."""
        worse = self.worse()
        if not worse:
            return f"nothing got worse than {self.baseline} (sigma {self.options.sigma:g})"
        return (f"worse than {self.baseline} (sigma {self.options.sigma:g}): "
                + ", ".join(f"{row.key} in {run}"
                            + ("" if c.regression == WORSE else f" {self.why(row, c, run)}")
                            for run, row, c in self.regressions()))

    def summary_lines(self) -> list[str]:
        """The table as aligned text (what ``compare`` prints off a terminal) and the line of
        what got worse."""
        table = [self.table_header(), *self.table_rows()]
        widths = [max(len(r[i]) for r in table) for i in range(len(table[0]))]
        return ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
                for r in table] + [self.worse_line()]

    def json_summary(self) -> dict[str, Any]:
        """The JSON ``compare`` prints (``to_json``)."""
        return self.to_json()

    def notes(self) -> list[str]:
        """None: what got worse is in the summary lines and the JSON."""
        return []

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """None: a comparison writes no calibration."""
        return {}

    def to_json(self) -> dict[str, Any]:
        """Stable keys, floats at ``SIGNIFICANT`` significant digits, runs baseline last."""
        names = self.names
        return {
            "format": COMPARE_FORMAT, "sigma": _round(self.options.sigma),
            "baseline": self.baseline,
            "runs": [{"name": r.name, "path": str(r.path), "sensor": r.sensor,
                      "created_utc": r.created_utc, "tool_version": r.tool_version,
                      "verdicts": dict(r.verdicts)} for r in self.runs],
            "metrics": [{"key": row.key, "unit": row.unit, "better": row.better,
                         "label": row.label,
                         "runs": {n: c.to_json() for n, c in zip(names, row.cells, strict=True)}}
                        for row in self.rows],
            "worse": [{"run": run, "metric": row.key, "regression": c.regression,
                       "why": self.why(row, c, run)} for run, row, c in self.regressions()],
        }


def _names(folders: Sequence[Path]) -> list[str]:
    """Folder names; the paths as given when two runs share a name (columns stay apart)."""
    names = [Path(f).name or str(f) for f in folders]
    return names if len(set(names)) == len(names) else [str(f) for f in folders]


def compare_job(run_dirs: Sequence[Path], options: CompareOptions | None = None,
                progress: Callable[[str], None] | None = None) -> CompareResult:
    """Read each run folder's ``metrics.json`` and compare every figure with the last run's.

    Raises:
        UsageError: fewer than two run folders.
        RecordingError: a folder without a readable ``metrics.json`` of ``METRICS_FORMAT``.
    """
    from biotac_calib.core.errors import UsageError

    options = options or CompareOptions()
    if len(run_dirs) < 2:
        raise UsageError(f"compare needs at least 2 run folders (the last is the baseline), "
                         f"got {len(run_dirs)}")
    runs = []
    for folder, name in zip(run_dirs, _names(run_dirs), strict=True):
        if progress is not None:
            progress(name)
        runs.append(read_run_metrics(Path(folder), name=name))
    base = runs[-1]
    rows = []
    for key in sorted({k for r in runs for k in r.metrics}):
        about = base.metrics.get(key) or next(r.metrics[key] for r in reversed(runs)
                                              if key in r.metrics)
        cells = [_cell(r.metrics.get(key), base.metrics.get(key), options.sigma)
                 for r in runs[:-1]]
        b = base.metrics.get(key)
        cells.append(Cell(value=b.value if b is not None else None, state=_state(b),
                          unit=b.unit if b is not None else ""))
        rows.append(CompareRow(key=key, unit=about.unit, better=about.better, label=about.label,
                               cells=tuple(cells)))
    return CompareResult(runs=tuple(runs), rows=tuple(rows), options=options)


def write_compare_plot(result: CompareResult, path: Path) -> Path:
    """One figure: per metric a group of horizontal bars, each run's value over the
    baseline's (ratio, baseline = 1), the ones that got worse red; missing ones named."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from biotac_calib.plots import save_png

    others = result.names[:-1]
    n_rows, n_runs = len(result.rows), len(others)
    fig, ax = plt.subplots(figsize=(9.0, 1.6 + 0.32 * max(1, n_rows) * (n_runs + 0.6)))
    greys = plt.get_cmap("Blues")
    height = 0.8 / n_runs
    ratios = [c.ratio for row in result.rows for c in row.cells[:-1] if c.ratio is not None]
    lo, hi = min([1.0, *ratios]), max([1.0, *ratios])
    pad = 0.08 * max(hi - lo, 0.1)
    for y, row in enumerate(result.rows):
        for j, cell in enumerate(row.cells[:-1]):
            yy = y + (j - (n_runs - 1) / 2) * height
            if cell.ratio is None:
                if cell.regression == LOST or _unit_changed(cell, row.cells[-1]):
                    why = result.why(row, cell, others[j])
                elif cell.value is None:
                    why = cell.text()
                else:  # a baseline of 0
                    why = (f"{cell.value:.3g}{' worse' if cell.worse else ''}, no baseline "
                           "value to divide by")
                ax.text(1.0, yy, f"  {others[j]}: {why}", va="center", ha="left", fontsize=7,
                        color="#d62728" if cell.worse else "0.4", style="italic")
                continue
            color = "#d62728" if cell.worse else greys(0.45 + 0.4 * j / max(1, n_runs - 1))
            ax.barh(yy, cell.ratio - 1.0, left=1.0, height=height * 0.9, color=color)
            ax.text(cell.ratio, yy, f" {cell.value:.3g}{' worse' if cell.worse else ''} ",
                    va="center", ha="left" if cell.ratio >= 1 else "right", fontsize=7,
                    color="#d62728" if cell.worse else "0.2")
    ax.axvline(1.0, color="black", lw=1)
    labels = []
    for row in result.rows:
        base = row.cells[-1].value
        better = {"lower": "lower better", "higher": "higher better"}.get(row.better or "", "")
        labels.append(f"{row.key}\nbaseline {'missing' if base is None else f'{base:.3g}'}"
                      f"{' ' + row.unit if row.unit and base is not None else ''}"
                      f"{', ' + better if better else ''}")
    ax.set_yticks(range(n_rows), labels, fontsize=7)
    ax.set_ylim(n_rows - 0.5, -0.5)
    ax.set_xlim(lo - pad * 3, hi + pad * 3)
    ax.set_xlabel(f"value / baseline ({result.baseline})")
    handles = [plt.Rectangle((0, 0), 1, 1, color=greys(0.45 + 0.4 * j / max(1, n_runs - 1)))
               for j in range(n_runs)] + [plt.Rectangle((0, 0), 1, 1, color="#d62728")]
    # below the axes: inside, it would hide the bars or the notes of the last metric
    ax.legend(handles, [*others, f"worse (> {result.options.sigma:g} sigma)"], fontsize=7,
              loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=min(4, n_runs + 1),
              frameon=False)
    ax.set_title(f"runs against the baseline {result.baseline} (= 1)", fontsize=10)
    ax.grid(axis="x", color="0.9")
    ax.set_axisbelow(True)
    fig.tight_layout()
    return save_png(fig, path)
