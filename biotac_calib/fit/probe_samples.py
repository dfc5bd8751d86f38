"""The scored samples of a probe session: ground truth joined with the preprocessed channels.

Every fit against the rig (contact exponent, electrode transfer functions, pdc transfer
functions, learned estimators) and ``evaluate`` start from the same samples: the probed
sensor's valid ground-truth samples (aligned, in a press, force >= ``min_force_n``, the tip on
the skin) with its normalized electrodes and pdc from the pipeline replay.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import FitError, TopicError, param

if TYPE_CHECKING:
    from biotac_calib.groundtruth import Rig, Truth
    from biotac_calib.ingest.recording import Recording, TagPoses
    from biotac_calib.pipeline.replay import ReplayResult

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class ProbeSamples:
    """The valid ground-truth samples of one probed sensor (m of them).

    Attributes:
        sensor_id: The sensor.
        t_ns: Sample times, m.
        electrodes: Normalized (tared) electrodes, m x k (counts; negative where the skin is
            pressed onto the electrode).
        pdc: Normalized pdc, m (counts).
        contact_mm: True contact points on the skin, m x 3 (BioTac frame).
        normal_force_n: True normal force, m (N).
        press_id: Press of each sample, m.
        radius_mm: Skin radius of the rig.
        counts: The ground truth's sample counts (``saturated``: samples left out for a
            saturated count, ``biotac_calib.ingest.quality``).
        truth: The whole ground truth (in memory only).
        replay: The pipeline replay the samples come from (in memory only).
    """

    sensor_id: str
    t_ns: IntArray
    electrodes: FloatArray
    pdc: FloatArray
    contact_mm: FloatArray
    normal_force_n: FloatArray
    press_id: IntArray
    radius_mm: float
    counts: dict[str, int] = field(default_factory=dict)
    truth: Truth | None = field(default=None, repr=False)
    replay: ReplayResult | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def subset(self, mask: npt.ArrayLike) -> ProbeSamples:
        """The samples where ``mask`` holds (no truth or replay attached)."""
        m = np.asarray(mask)
        return ProbeSamples(sensor_id=self.sensor_id, t_ns=self.t_ns[m],
                            electrodes=self.electrodes[m], pdc=self.pdc[m],
                            contact_mm=self.contact_mm[m], normal_force_n=self.normal_force_n[m],
                            press_id=self.press_id[m], radius_mm=self.radius_mm,
                            counts=dict(self.counts))


MIN_CONTACT_SHARE = 0.5
"""Least share of the valid ground-truth samples in which the probed sensor must be in its
normalization contact state (the probe touched it)."""


def _contact_share(stream_t_ns: npt.ArrayLike, contact: npt.ArrayLike, t_ns: npt.ArrayLike) -> float:
    """Share of the times ``t_ns`` at which a stream was in its contact state."""
    t = np.asarray(stream_t_ns)
    when = np.asarray(t_ns)
    if t.size == 0 or when.size == 0:
        return 0.0
    inside = (when >= t[0]) & (when <= t[-1])
    idx = np.clip(np.searchsorted(t, when[inside]), 0, t.size - 1)
    return float(np.asarray(contact)[idx].sum()) / when.size


def _check_pressed(recording: Recording, truth: Truth, sensor_id: str,
                   contact: npt.NDArray[np.bool_]) -> None:
    """FitError when ``sensor_id`` shows (almost) no contact in the presses: scoring it would
    write a calibration from a sensor the probe never touched. Names the sensors that do."""
    from biotac_calib.pipeline import replay

    valid = np.asarray(truth.valid, dtype=bool)
    share = float(contact[valid].mean()) if valid.any() else 0.0
    if share >= MIN_CONTACT_SHARE:
        return
    t_valid = np.asarray(truth.t_ns)[valid]
    pressed = [sid for sid, s in recording.sensors.items()
               if sid != sensor_id and _contact_share(s.t_ns, replay(s).contact, t_valid)
               >= MIN_CONTACT_SHARE]
    way_out = (f"the probe pressed {', '.join(pressed)}: pass {param('sensor_id')} {pressed[0]}" if pressed
               else "no sensor of the recording shows contact then; check the rig file and "
                    f"{param('tactile_topics')}")
    raise FitError(
        f"sensor {sensor_id} shows no contact in the presses (normalization state idle in "
        f"{100.0 * (1.0 - share):.0f}% of the {int(valid.sum())} valid ground-truth samples); "
        f"{way_out}"
    )


def probe_samples(
    recording: Recording,
    rig: Rig,
    *,
    sensor_id: str = "ff",
    alpha: npt.ArrayLike | None = None,
    tags: Mapping[int, TagPoses] | None = None,
    min_force_n: float = 0.3,
    max_offset_mm: float = 5.0,
) -> ProbeSamples:
    """Ground truth and pipeline replay of the probed sensor, joined on its valid samples.

    Samples with a saturated electrode or pdc (at 0 or 4095, ``quality.saturated_samples``)
    are never valid: they are left out and counted (``counts["saturated"]``).

    Args:
        recording: The probe session.
        rig: Its rig.
        sensor_id: The probed BioTac.
        alpha: Its temperature coefficients (None: no temperature stage).
        tags: Tag poses to use instead of the recording's (e.g. detected in camera images).
        min_force_n: Least force of a valid sample (and press threshold).
        max_offset_mm: Tip-to-skin limit while pressing.

    Raises:
        RigError, TopicError, RecordingError: From the ground truth.
        FitError: No valid sample, or the probe did not press the sensor.
    """
    from biotac_calib.groundtruth import RigStreams, ground_truth
    from biotac_calib.ingest.quality import saturated_samples
    from biotac_calib.pipeline import replay

    stream = recording.sensor(sensor_id)
    if tags is None:
        source: Recording | RigStreams = recording
    elif recording.wrench is None or len(recording.wrench) == 0:
        raise TopicError("no F/T wrench stream (geometry_msgs/WrenchStamped) in the recording; "
                         f"pick its topic with {param('wrench_topic')}")
    else:
        source = RigStreams(stream.t_ns, tags, recording.wrench, f"{stream.topic} ({sensor_id})")
    truth = ground_truth(source, rig, sensor_id=sensor_id, min_force_n=min_force_n,
                         max_offset_mm=max_offset_mm, exclude=saturated_samples(stream))
    if truth.counts["valid"] == 0:
        c = truth.counts
        saturated = f", {c['saturated']} saturated" if c["saturated"] else ""
        raise FitError(
            f"no valid ground-truth sample for {sensor_id}: {c['samples']} samples, "
            f"{c['aligned']} aligned, {c['in_press']} in presses, {c['below_force']} below "
            f"{min_force_n:g} N, {c['off_surface']} with the tip > {max_offset_mm:g} mm off the "
            f"skin{saturated}; check the rig file and {param('min_force_n')}"
        )
    res = replay(stream, alpha=None if alpha is None else np.asarray(alpha, dtype=np.float64))
    _check_pressed(recording, truth, sensor_id, np.asarray(res.contact, dtype=bool))
    sel = truth.valid
    e = np.asarray(res.normalized_electrodes, dtype=np.float64)[sel]
    c_mm = np.asarray(truth.contact_mm)[sel]
    press = np.asarray(truth.press_id)[sel]
    return ProbeSamples(
        sensor_id=sensor_id, t_ns=np.asarray(truth.t_ns)[sel], electrodes=e,
        pdc=np.asarray(res.normalized_pdc, dtype=np.float64)[sel], contact_mm=c_mm,
        normal_force_n=np.asarray(truth.normal_force_n, dtype=np.float64)[sel], press_id=press,
        radius_mm=rig.biotac_radius_m * 1000.0, counts=dict(truth.counts), truth=truth,
        replay=res)
