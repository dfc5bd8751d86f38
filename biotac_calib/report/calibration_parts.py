"""The calibration of a report run from its parts: the same sections the single commands write."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.fit.temperature_fit import TemperatureFit
    from biotac_calib.jobs.fit_learned_job import LearnedRun
    from biotac_calib.jobs.fit_pdc_job import PdcRun


def build_calibration(sensor: str, *, temperature: TemperatureFit | None,
                      contact: Mapping[str, Any], pdc: PdcRun | None,
                      learned: LearnedRun | None) -> Calibration:
    """The calibration of a report run from its parts (the same sections the single commands
    write)."""
    from biotac_calib.calibration import Calibration
    from biotac_calib.outputs import temperature_calibration
    from biotac_calib.outputs.learned_outputs import learned_calibration
    from biotac_calib.outputs.pdc_outputs import pdc_calibration

    cal = Calibration()
    if temperature is not None:
        cal = temperature_calibration(temperature, cal)
    if contact:
        cal = cal.with_section(sensor, "contact", dict(contact))
    if pdc is not None:
        cal = pdc_calibration(pdc, cal)
    if learned is not None:
        cal = learned_calibration(learned, cal)
    return cal
