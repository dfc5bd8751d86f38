"""The report's progress display: one line per step with its own count.

On a terminal a rich live display shows every step (waiting, running with a spinner, done
with its count and time, skipped with why); without a terminal (CI logs, pipes) it prints one
plain line per finished step on stderr, no bars and no colour.
"""

from __future__ import annotations

import sys
import time
from typing import Any

STEP_NAMES = {"read": "read the recordings", "figures": "figures and report"}


class ReportSteps:
    """``ReportProgress`` for ``report_job`` plus the read and figure steps of the command."""

    def __init__(self) -> None:
        from rich.console import Console

        self.console = Console(stderr=True)
        self.live = self.console.is_terminal
        self.rows: dict[str, list[str]] = {}
        self.t0: dict[str, float] = {}
        self.figures = 0
        self._live: Any = None

    def __enter__(self) -> ReportSteps:
        if self.live:
            from rich.live import Live

            self._live = Live(self._table(), console=self.console, refresh_per_second=8,
                              transient=False)
            self._live.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._live is not None:
            self._live.update(self._table())
            self._live.__exit__(None, None, None)

    def _title(self, step: str) -> str:
        from biotac_calib.report.run import STEP_TITLES

        return STEP_NAMES.get(step) or STEP_TITLES.get(step, step)

    def _table(self) -> Any:
        from rich.table import Table

        table = Table(show_header=False, box=None, pad_edge=False)
        table.add_column(width=2)
        table.add_column(no_wrap=True)
        table.add_column(overflow="fold")
        for step, (mark, text) in self.rows.items():
            table.add_row(mark, self._title(step), text)
        return table

    def _set(self, step: str, mark: str, text: str) -> None:
        self.rows[step] = [mark, text]
        if self._live is not None:
            self._live.update(self._table())
        elif mark != "…":
            print(f"{self._title(step)}: {text}", file=sys.stderr)

    def start(self, step: str) -> None:
        self.t0[step] = time.perf_counter()
        self._set(step, "…", "running")

    def done(self, step: str, count: str, seconds: float | None = None) -> None:
        if seconds is None:
            seconds = time.perf_counter() - self.t0.get(step, time.perf_counter())
        self._set(step, "✓", f"{count} ({seconds:.1f} s)")

    def skip(self, step: str, reason: str) -> None:
        self._set(step, "–", f"not run: {reason}")

    def figure(self, key: str) -> None:
        """One figure drawn (``draw_figures``' progress)."""
        if "figures" not in self.t0:
            self.start("figures")
        self.figures += 1
        if self._live is not None:
            self.rows["figures"] = ["…", f"{self.figures} figures ({key})"]
            self._live.update(self._table())
