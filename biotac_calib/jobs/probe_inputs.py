"""A probe job's side inputs: the rig file (beside the recording by default), the temperature
alpha of a calibration file (checked against the sensor), and tag poses from camera images.

Resolving them is the same for ``sweep-exponent`` and the jobs that follow it, so it lives
here once; every file read is named in ``files`` for the provenance.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import UsageError, param
from biotac_calib.core.sidecars import sidecar_paths

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.groundtruth import Rig
    from biotac_calib.ingest.recording import Recording, TagPoses
    from biotac_calib.ingest.tags import CameraTagOptions

OptionsT = TypeVar("OptionsT")


def find_rig(rig: Path | None, recording: Path, *, what: str = "recording"
             ) -> tuple[Path | None, list[str]]:
    """The rig file: ``rig``, or ``<stem>.rig.yaml`` beside the recording (None: there is
    none); and a note when the one beside was taken (``what`` names the recording in it)."""
    if rig is not None:
        return rig, []
    beside = sidecar_paths(recording)[0]
    if beside.is_file():
        return beside, [f"using the rig file beside the {what}: {beside}"]
    return None, []


def resolve_rig(rig: Path | None, recording: Path) -> tuple[Path, list[str]]:
    """The rig file: ``rig``, or ``<stem>.rig.yaml`` beside the recording; and a note when the
    one beside was taken.

    Raises:
        UsageError: No rig given and none beside the recording.
    """
    path, notes = find_rig(rig, recording)
    if path is None:
        raise UsageError(f"no rig file: pass {param('rig')} RIG.yaml (none at "
                         f"{sidecar_paths(recording)[0]})")
    return path, notes


def rig_for(rig: Path | None, recording: Path) -> tuple[Rig, Path, list[str]]:
    """``resolve_rig`` and ``load_rig``: the rig, its file and the notes.

    Raises:
        UsageError: No rig file; RigError: a bad one.
    """
    from biotac_calib.groundtruth import load_rig

    path, notes = resolve_rig(rig, recording)
    return load_rig(path), path, notes


@dataclass(frozen=True)
class ProbeInputs:
    """What a probe job needs besides the recording.

    Attributes:
        rig: The rig (None for a job that needs none, such as the minimum electrode method).
        alpha: Temperature coefficients of the probed sensor (None: no temperature stage).
        base: The calibration file given (its sections are kept in the output), or None.
        tags: Tag poses detected in camera images (None: the recording's detections).
        files: Every file read: recordings, rig, calibration.
        time_window_ns: First and last sample of the probed sensor.
        notes: Things worth telling the user.
        reading: How the recording was read (for the provenance).
        sensor: The probed sensor (given, or found by ``resolve_sensor``).
    """

    rig: Rig | None
    alpha: npt.NDArray[np.float64] | None
    base: Calibration | None
    tags: dict[int, TagPoses] | None
    files: list[Path]
    time_window_ns: tuple[int, int]
    notes: list[str] = field(default_factory=list)
    reading: dict[str, Any] = field(default_factory=dict)
    sensor: str = "ff"

    def for_sensor(self, options: OptionsT) -> OptionsT:
        """``options`` with the probed sensor these inputs were resolved for."""
        return dataclasses.replace(options, sensor=self.sensor)  # type: ignore[type-var]

    def provenance(self, command_line: list[str], options: Any) -> dict[str, Any]:
        """The calibration's provenance: the command, every file read, the sensor's time
        window, the job's resolved options and (under ``input``) how the recording was read."""
        from biotac_calib.calibration import make_provenance
        from biotac_calib.options import options_dict

        opts = options_dict(options)
        if self.reading:
            opts["input"] = dict(self.reading)
        return make_provenance(command_line=command_line, inputs=self.files,
                               time_window_ns=self.time_window_ns, options=opts)


def resolve_sensor(recording: Recording, sensor: str | None) -> tuple[str, list[str]]:
    """The probed sensor: ``sensor`` when given (it must be in the recording), else the one
    the recording makes unambiguous, with a note saying how it was found.

    Without ``sensor``: ``ff`` when the recording has it (a Shadow hand's first finger), its
    only BioTac, or with an F/T stream the one in contact while the probe pressed.

    Raises:
        UnknownSensorError: ``sensor`` is not in the recording.
        UsageError: Several sensors, none of them ``ff``, and nothing tells which was probed.
    """
    if sensor is not None:
        recording.sensor(sensor)
        return sensor, []
    ids = list(recording.sensors)
    if "ff" in ids:
        return "ff", []
    if len(ids) == 1:
        return ids[0], [f"probed sensor: {ids[0]}, the recording's only BioTac"]
    if recording.wrench is not None and len(recording.wrench):
        from biotac_calib.evaluate.error_stats import probed_sensor

        found = probed_sensor(recording)
        return found, [f"probed sensor found from the data: {found} (in contact while the F/T "
                       f"sensor was pressed; of {', '.join(ids)}, choose with {param('sensor')})"]
    raise UsageError(f"the recording has the BioTacs {', '.join(ids) or 'none'}: choose the "
                     f"probed one with {param('sensor')}")


def probe_inputs(
    recording: Recording,
    *,
    sensor: str | None,
    rig: Rig | None = None,
    rig_path: Path | None = None,
    calibration: Path | None = None,
    camera: CameraTagOptions | None = None,
    reading: Mapping[str, Any] | None = None,
) -> ProbeInputs:
    """Load the calibration's alpha for ``sensor`` and detect camera tags if asked.

    ``reading`` says how the recording was read (``time_source``, ``msg_dirs``: the camera
    images are read the same way); it goes into the provenance's options under ``input``.

    Raises:
        UnknownSensorError: ``sensor`` is not in the recording.
        CalibrationFileError: A bad calibration file, or alphas for another electrode count.
        TopicError: Camera topics missing.
    """
    sensor, notes = resolve_sensor(recording, sensor)
    stream = recording.sensor(sensor)
    read_as = dict(reading or {})
    base = alpha = None
    files = [s.path for s in recording.sources] + ([rig_path] if rig_path is not None else [])
    from biotac_calib.calibration import load_calibration, temperature_alphas

    if calibration is not None:
        base = load_calibration(calibration)
        files.append(calibration)
    alphas, alpha_notes = temperature_alphas(base, {sensor: stream.n_electrodes},
                                             source=str(calibration))
    alpha = alphas[sensor]
    notes += alpha_notes
    tags = None
    if camera is not None:
        from biotac_calib.ingest.images import FrameCounts
        from biotac_calib.ingest.tags import tag_poses_from_camera

        assert camera.tag_size_m is not None
        frames = FrameCounts()
        tags = tag_poses_from_camera(
            [s.path for s in recording.sources], camera_info_topic=camera.camera_info_topic,
            image_topic=camera.image_topic, tag_size_m=camera.tag_size_m, family=camera.family,
            time_source=str(read_as.get("time_source", "header")),
            msg_dirs=tuple(Path(d) for d in read_as.get("msg_dirs") or ()), counts=frames)
        notes.append("tags detected in the camera images: " + (", ".join(
            f"id {k} ({len(v)} poses)" for k, v in tags.items()) or "none"))
        if frames.skipped:
            notes.append(f"{frames.skipped} of {frames.read} camera frames were damaged and "
                         f"skipped ({frames.first_skip})")
    window = (int(stream.t_ns[0]), int(stream.t_ns[-1]))
    return ProbeInputs(rig=rig, alpha=alpha, base=base, tags=tags, files=files,
                       time_window_ns=window, notes=notes, reading=read_as, sensor=sensor)
