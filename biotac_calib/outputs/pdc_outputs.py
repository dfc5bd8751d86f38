"""Writer of ``fit-pdc``: the pdc section into the calibration, the lab file, the run and figures."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from biotac_calib.outputs import Written

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.jobs.fit_pdc_job import PdcRun


def pdc_calibration(run: PdcRun, base: Calibration | None = None) -> Calibration:
    """``base`` (or an empty calibration) with the run's ``pdc`` section for its sensor."""
    from biotac_calib.outputs import with_sections

    return with_sections(run, base)


def write_pdc_outputs(
    run: PdcRun,
    folder: Path | None = None,
    *,
    calibration: Path | None = None,
    provenance: Mapping[str, Any] | None = None,
    base: Calibration | None = None,
    lab: Path | None = None,
    plots: Path | None = None,
) -> Written:
    """The pdc section into ``calibration`` (merged into the file there), the lab runtime's
    ``force_calibration.yaml`` into ``lab``, ``results.npz`` + ``options.yaml`` into
    ``folder`` and figs. 3.24-3.27 into ``plots`` (each when given)."""
    out = Written()
    if calibration is not None:
        from biotac_calib.calibration import save_calibration

        save_calibration(pdc_calibration(run, base), calibration, provenance=provenance or {})
        out.files.append(calibration)
    if lab is not None:
        from biotac_calib.calibration.lab_export import export_lab_force

        lab.mkdir(parents=True, exist_ok=True)
        out.files.append(export_lab_force(run.section(), lab))
        largest = max(abs(float(b)) for b in run.fit.intercept_newton)
        if largest > 0.05:
            out.notes.append("force_calibration.yaml holds no intercepts (F = pdc * k); the "
                             f"largest of this fit is {largest:.2f} N")
    if folder is not None:
        out.files += run.save(folder)
    if plots is not None:
        from biotac_calib.plots.force_figures import plot_pdc_run

        out.files += list(plot_pdc_run(run, plots).values())
    return out
