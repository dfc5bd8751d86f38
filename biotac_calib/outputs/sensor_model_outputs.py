"""Writer of ``fit-sensor-model``: the sensor model file."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from biotac_calib.outputs import Written

if TYPE_CHECKING:
    from biotac_calib.jobs.fit_sensor_model_job import SensorModelRun


def write_sensor_model_outputs(run: SensorModelRun, model_file: Path) -> Written:
    """The model's file (``sim.sensor_model.dump_sensor_model``) at ``model_file``."""
    from biotac_calib.sim.sensor_model import dump_sensor_model

    model_file.write_text(dump_sensor_model(run.model), encoding="utf-8")
    out = Written()
    out.files.append(model_file)
    return out
