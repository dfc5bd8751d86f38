"""``evaluate``'s writer: metrics.json, the run and the figures of figs. 3.23-3.27."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from biotac_calib.jobs.evaluate_job import EvaluateRun


def write_evaluate_outputs(run: EvaluateRun, folder: Path) -> list[Path]:
    """``metrics.json``, ``results.npz`` + ``options.yaml`` and the figures into ``folder``."""
    import json

    from biotac_calib.core.files import atomic_write_text
    from biotac_calib.plots.evaluate_figures import plot_evaluate_run

    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "metrics.json", json.dumps(run.metrics, indent=2, sort_keys=True)
                      + "\n")
    return [folder / "metrics.json", *run.save(folder), *plot_evaluate_run(run, folder)]
