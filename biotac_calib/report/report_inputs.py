"""What the report is given (``ReportInputs``), and its probed sensor and grasp fingers found
from the recordings when not given."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from biotac_calib.core.errors import param
from biotac_calib.options import ReportOptions

if TYPE_CHECKING:
    from biotac_calib.groundtruth import Rig
    from biotac_calib.ingest.recording import Recording


RECORD_COLDSTART = ("record a cold start: the hand idle and untouched for 30 minutes or more "
                    "from power-on (biotac-calib fit-temperature)")


RECORD_PROBE = ("record a probe session with the ATI Nano17 wrench and the AprilTags of the "
                "rig (thesis 3.3), and give it to the report as the probe session with its rig file")


RECORD_GRASP = "give the report a recorded grasp to replay it (replay-grasp)"


@dataclass(frozen=True)
class ReportInputs:
    """What ``report_job`` is given; every recording is optional.

    Attributes:
        coldstart: An idle warm-up recording (temperature fit of every sensor).
        probe: A probe session (with wrench and tags for the ground-truth steps).
        rig: The probe session's rig (None: no ground truth).
        grasp: A recorded grasp (replay-grasp).
        grasp_truth: The truth file of a synthetic grasp (None: none).
        builtin: The inputs are the built-in samples (said in the report).
    """

    coldstart: Recording | None = None
    probe: Recording | None = None
    rig: Rig | None = None
    grasp: Recording | None = None
    grasp_truth: Mapping[str, Any] | None = None
    builtin: bool = False

    def ground_truth(self) -> str | None:
        """Why the ground-truth steps cannot run (None: they can)."""
        if self.probe is None:
            return f"no probe session: {RECORD_PROBE}"
        if self.rig is None:
            return ("no rig file for the probe session: give its rig file (or put "
                    "<stem>.rig.yaml beside it)")
        if self.probe.wrench is None or not len(self.probe.wrench):
            return f"the probe session has no wrench stream: {RECORD_PROBE}"
        if not self.probe.tags:
            return f"the probe session has no AprilTag poses: {RECORD_PROBE}"
        return None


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
