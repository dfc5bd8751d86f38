"""Writer of ``fit-electrodes``: the electrodes section into the calibration file (merged),
``electrodes.csv`` with the run's ``results.npz`` / ``options.yaml``, and figs. 3.21/3.22."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from biotac_calib.outputs import Written

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.jobs.fit_electrodes_job import ElectrodeRun

CSV_FILE = "electrodes.csv"


def electrode_calibration(run: ElectrodeRun, base: Calibration | None = None) -> Calibration:
    """``base`` with the run's ``sensors.<id>.electrodes`` section."""
    from biotac_calib.outputs import with_sections

    return with_sections(run, base)


def write_electrode_outputs(
    run: ElectrodeRun,
    folder: Path | None,
    *,
    calibration: Path | None = None,
    provenance: Mapping[str, Any] | None = None,
    base: Calibration | None = None,
    plots: Path | None = None,
) -> Written:
    """The run's files.

    Args:
        run: The electrode calibration.
        folder: Where ``electrodes.csv``, ``results.npz`` and ``options.yaml`` go (None: not
            written).
        calibration: The calibration file to merge the electrodes section into (None: none).
        provenance: Its provenance.
        base: Sections to keep besides the file's own (e.g. the input calibration's).
        plots: Folder of fig. 3.21 (polynomial methods) or fig. 3.22 (minimum).
    """
    from biotac_calib.core.files import atomic_write_text

    out = Written()
    if calibration is not None:
        from biotac_calib.calibration import save_calibration

        save_calibration(electrode_calibration(run, base), calibration,
                         provenance=provenance or {})
        out.files.append(calibration)
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_text(folder / CSV_FILE, run.csv_text())
        out.files.append(folder / CSV_FILE)
        out.files += run.save(folder)
    if plots is not None:
        from biotac_calib.plots.electrode_figures import plot_electrode_run

        plots.mkdir(parents=True, exist_ok=True)
        out.files += plot_electrode_run(run, plots)
    return out
