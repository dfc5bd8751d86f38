"""Writer of ``fit-sensor-model``: the sensor model file."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from biotac_calib.outputs import Written

if TYPE_CHECKING:
    from biotac_calib.jobs.fit_sensor_model_job import SensorModelRun


def check_model_target(path: Path, *, option: str = "model_file") -> None:
    """UsageError when ``path`` exists and is not a sensor model file: the tool replaces only
    a file it wrote (its format says so)."""
    if not path.is_file():
        return
    from biotac_calib.core.errors import CalibrationFileError, UsageError
    from biotac_calib.sim.sensor_model import load_sensor_model

    try:
        load_sensor_model(path)
    except CalibrationFileError:
        raise UsageError(f"{option} {path} exists and is not a sensor model file; move it away "
                         "or choose another file (nothing was written)") from None


def write_sensor_model_outputs(run: SensorModelRun, model_file: Path) -> Written:
    """The model's file (``sim.sensor_model.dump_sensor_model``) at ``model_file``."""
    from biotac_calib.sim.sensor_model import dump_sensor_model

    model_file.write_text(dump_sensor_model(run.model), encoding="utf-8")
    out = Written()
    out.files.append(model_file)
    return out
