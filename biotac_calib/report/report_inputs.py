"""The report's probed sensor and grasp fingers, found from its recordings when not given."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from biotac_calib.core.errors import param
from biotac_calib.options import ReportOptions

if TYPE_CHECKING:
    from biotac_calib.report.run import ReportInputs


def resolve_report_options(inputs: ReportInputs, options: ReportOptions
                           ) -> tuple[ReportOptions, list[str]]:
    """``options`` with the probed sensor and the grasp's fingers found from the recordings
    where they were not given, and notes saying how.

    The sensor comes from the probe session (or a cold start alone) as ``resolve_sensor``
    finds it; a cold start of several sensors and no ``ff`` takes its first. The fingers are
    ``ff`` and ``th`` when the grasp recording has both, else its two BioTacs when it has two
    (the probed one first); otherwise they stay unknown and replay-grasp is skipped.

    Raises:
        UsageError: No recording at all, or a given sensor the recordings do not have.
    """
    from biotac_calib.core.errors import UsageError
    from biotac_calib.jobs.probe_inputs import resolve_sensor

    if inputs.coldstart is None and inputs.probe is None and inputs.grasp is None:
        raise UsageError("no recording given: pass a cold start, a probe session or a grasp")
    notes: list[str] = []
    # the probe session is the one the sensor's figures come from; a cold start alone stands in
    main = inputs.probe if inputs.probe is not None else inputs.coldstart
    sensor = options.sensor
    if main is not None:
        try:
            sensor, notes = resolve_sensor(main, sensor)
        except UsageError:
            if sensor is not None or inputs.probe is not None or not main.sensors:
                raise
            sensor = next(iter(main.sensors))
            notes = [f"sensor: {sensor}, the first of the cold start's "
                     f"{', '.join(main.sensors)} (choose with {param('sensor')})"]
    fingers = options.fingers
    if fingers is None and inputs.grasp is not None:
        ids = list(inputs.grasp.sensors)
        if "ff" in ids and "th" in ids:
            fingers = ("ff", "th")
        elif len(ids) == 2:
            fingers = (ids[0], ids[1]) if sensor != ids[1] else (ids[1], ids[0])
            notes.append(f"grasp fingers: {fingers[0]} (first finger) and {fingers[1]} "
                         f"(thumb), the grasp recording's two BioTacs (choose with "
                         f"{param('fingers')})")
    if sensor is None and inputs.grasp is not None:
        sensor = fingers[0] if fingers else next(iter(inputs.grasp.sensors), None)
    return dataclasses.replace(options, sensor=sensor, fingers=fingers), notes
