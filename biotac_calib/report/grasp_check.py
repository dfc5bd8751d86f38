"""The report's grasp check on the user's sensor: a calibration under test and a sensor model
fitted on disjoint halves of the probe session's presses."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from biotac_calib.report.calibration_parts import build_calibration

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.fit.temperature_fit import TemperatureFit
    from biotac_calib.groundtruth import Rig
    from biotac_calib.ingest.recording import Recording
    from biotac_calib.options import ReportOptions
    from biotac_calib.sim.sensor_model import SensorModel


def grasp_check_parts(probe: Recording, rig: Rig, sensor: str, alpha: Any,
                      temperature: TemperatureFit | None, options: ReportOptions
                      ) -> tuple[Calibration, SensorModel, dict[str, Any]]:
    """The grasp check's calibration under test and sensor model, fitted on disjoint halves
    of the probe's presses (a seeded press split): a model fitted on the presses the
    calibration was fitted on would share their errors and pass any calibration of them.
    The calibration the report writes is still fitted on every press.

    Returns:
        The calibration under test (temperature, and contact and pdc from one half), the
        sensor model (from the other half) and what the report says of the split.

    Raises:
        FitError: A half the sweep, the pdc fit or the sensor model cannot be fitted on.
    """
    from biotac_calib.fit.exponent import exponent_grid, press_folds, sweep_exponent
    from biotac_calib.fit.probe_samples import probe_samples
    from biotac_calib.fit.sensor_model_fit import fit_sensor_model
    from biotac_calib.jobs.fit_pdc_job import pdc_run
    from biotac_calib.jobs.sweep_exponent_job import contact_section

    so, po = options.sweep(), options.pdc()
    samples = probe_samples(probe, rig, sensor_id=sensor, alpha=alpha,
                            min_force_n=min(so.min_force_n, po.min_force_n),
                            max_offset_mm=po.max_offset_mm)
    presses = np.unique(samples.press_id)
    half = press_folds(presses, folds=2, seed=options.seed)
    mine, theirs = presses[half == 0], presses[half == 1]
    part = samples.subset(np.isin(samples.press_id, mine))
    scored = part.subset(part.normal_force_n >= so.min_force_n)
    sweep = sweep_exponent(scored.electrodes, scored.contact_mm, scored.press_id,
                           exponents=exponent_grid(so.n_min, so.n_max, so.n_step),
                           radius_mm=samples.radius_mm, folds=so.folds, seed=so.seed)
    contact = contact_section(sweep)
    pdc = pdc_run(part.subset(part.normal_force_n >= po.min_force_n), po, contact=contact)
    model = fit_sensor_model(samples, presses=theirs, source={
        "recording": ", ".join(sorted(s.path.name for s in probe.sources))})
    cal = build_calibration(sensor, temperature=temperature, contact=contact, pdc=pdc,
                            learned=None)
    check = {"sensor_model": model.describe(), "calibration_presses": int(mine.size),
             "model_presses": int(model.source.get("presses", theirs.size)),
             "estimator": "idw", "contact_exponent": contact["exponent"],
             "fidelity": {k: v for k, v in model.fidelity.items() if k != "channels"}}
    return cal, model, check


@dataclass(frozen=True)
class Plain:
    """A task's result that is plain data already (crosses from a worker as it is)."""

    data: Any


def grasp_check_plain(probe: Recording, rig: Rig, sensor: str, alpha: Any,
                       temperature: TemperatureFit | None, options: ReportOptions) -> Plain:
    """``grasp_check.grasp_check_parts`` as plain data (it may run in a worker)."""
    cal, model, check = grasp_check_parts(probe, rig, sensor, alpha, temperature, options)
    return Plain({"sensors": cal.sensors, "model": model.to_dict(), "check": check})


def grasp_check_parts_from(found: Plain | None
                       ) -> tuple[Calibration, SensorModel, dict[str, Any]] | None:
    """The calibration under test, the sensor model and the check, from the task's data."""
    if found is None:
        return None
    from biotac_calib.calibration import Calibration
    from biotac_calib.sim.sensor_model import SensorModel

    data = found.data
    return (Calibration(sensors=data["sensors"]), SensorModel.from_dict(data["model"]),
            dict(data["check"]))
