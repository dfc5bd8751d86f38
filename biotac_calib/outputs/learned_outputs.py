"""Writer of ``fit-learned``: the learned section into the calibration, the run and its figures."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from biotac_calib.outputs import Written

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.jobs.fit_learned_job import LearnedRun


def learned_calibration(run: LearnedRun, base: Calibration | None = None) -> Calibration:
    """``base`` (or an empty calibration) with the run's ``learned`` section for its sensor."""
    from biotac_calib.outputs import with_sections

    return with_sections(run, base)


def write_learned_outputs(
    run: LearnedRun,
    folder: Path | None = None,
    *,
    calibration: Path | None = None,
    provenance: Mapping[str, Any] | None = None,
    base: Calibration | None = None,
    plots: Path | None = None,
) -> Written:
    """The learned section into ``calibration`` (merged into the file there), ``results.npz`` +
    ``options.yaml`` into ``folder`` and the held-out figures (``learned_force.png``,
    ``learned_contact.png``) into ``plots`` (each when given)."""
    out = Written()
    if calibration is not None:
        from biotac_calib.calibration import save_calibration

        save_calibration(learned_calibration(run, base), calibration, provenance=provenance or {})
        out.files.append(calibration)
    if folder is not None:
        out.files += run.save(folder)
    if plots is not None:
        from biotac_calib.plots.learned_figures import plot_learned_run

        out.files += list(plot_learned_run(run, plots).values())
    return out
