"""The report's inputs: the recordings given (or the built-in samples), the probe session's rig
and the grasp's truth file, read in the order that makes a bad small file cost no reading."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from biotac_calib.options import ReadingOptions

if TYPE_CHECKING:
    from biotac_calib.ingest.recording import Recording
    from biotac_calib.report.run import ReportInputs

BUILTIN_NOTE = ("no recording given: using the built-in samples (cold start, probe session, "
                "grasp)")


def read_report_inputs(
    coldstart: Sequence[Path] | None,
    probe: Sequence[Path] | None,
    grasp: Sequence[Path] | None,
    rig: Path | None,
    reading: ReadingOptions,
    *,
    read: Callable[[list[Path], ReadingOptions], Recording],
    say: Callable[[str], None],
) -> tuple[ReportInputs, list[Path], list[str]]:
    """Read what was given; the built-in samples only when no recording is given at all.

    The rig (given, or beside the probe session: none there leaves the ground-truth steps
    out) is loaded before any recording is read. Only the probe session is read with the
    wrench and tag topics of ``reading``.

    Args:
        coldstart, probe, grasp: The recordings of each role (None or empty: not given).
        rig: The rig file given.
        reading: How to read them.
        read: Reads one role's recordings (the caller says the warnings).
        say: Says a line at once (that the built-in samples stand in).

    Returns:
        The inputs, every file read (for the provenance) and notes for the user.
    """
    from biotac_calib.grasp.grasp_replay import grasp_truth
    from biotac_calib.groundtruth import load_rig
    from biotac_calib.jobs.probe_inputs import find_rig
    from biotac_calib.report.run import ReportInputs

    builtin = not (coldstart or probe or grasp)
    if builtin:
        from biotac_calib.sim.builtin import sample_recording

        coldstart, probe, grasp = ([sample_recording(k)] for k in ("coldstart", "probe",
                                                                   "grasp"))
        say(BUILTIN_NOTE)
    rig_path, notes = (find_rig(rig, probe[0], what="probe session") if probe
                       else (rig, []))
    rig_obj = load_rig(rig_path) if rig_path is not None else None  # a bad rig fails first
    plain = dataclasses.replace(reading, wrench_topic=None, tag_topic=None)
    cold = read(list(coldstart), plain) if coldstart else None
    probe_rec = read(list(probe), reading) if probe else None
    grasp_rec = read(list(grasp), plain) if grasp else None
    truth = grasp_truth(grasp[0]) if grasp else None
    files = [*(coldstart or []), *(probe or []), *([rig_path] if rig_path else []),
             *(grasp or [])]
    return (ReportInputs(coldstart=cold, probe=probe_rec, rig=rig_obj, grasp=grasp_rec,
                         grasp_truth=truth, builtin=builtin), files, notes)
