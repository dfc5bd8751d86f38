"""Ground truth per tactile sample: contact point and force in the BioTac frame (thesis 3.3).

Per tactile sample (rig transforms from the rig file, tag poses aligned to the tactile stamps)::

    T_cam_biotac = T_cam_biotactag(t) * T_biotactag_biotac
    tip_biotac   = inverse(T_cam_biotac) * T_cam_probetag(t) * T_probetag_tip * 0
    contact      = tip_biotac projected on the skin (eq. 3.9/3.10, radius ``biotac_radius``)
    force        = -(R_cam_biotac^-1 * R_cam_probetag(t) * R_probetag_ft * f_ft)

``f_ft`` is what the F/T sensor measures: the force the BioTac exerts on the probe; its
negative is the force the probe applies to the BioTac (``force_biotac_n``). The normal force
is that force's component along the inward skin normal at the contact (positive when pressing).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import RecordingError, TopicError, param
from biotac_calib.core.geometry import project_to_surface, signed_distance_to_surface, surface_normals
from biotac_calib.groundtruth.align import interpolate_poses, interpolate_vectors
from biotac_calib.groundtruth.presses import Press, segment_presses, wrench_bias
from biotac_calib.groundtruth.rig import Rig
from biotac_calib.ingest.recording import TagPoses, Wrench
from biotac_calib.options import check_positive

if TYPE_CHECKING:
    from biotac_calib.ingest.recording import Recording

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class RigStreams:
    """What ground truth needs from a recording, as arrays.

    Attributes:
        t_ns: Tactile sample stamps, n.
        tags: Tag poses by id (camera frame).
        wrench: The F/T stream (force in the F/T sensor frame).
        tactile_name: How messages name the tactile stream.
    """

    t_ns: IntArray
    tags: Mapping[int, TagPoses]
    wrench: Wrench
    tactile_name: str = "tactile"

    @classmethod
    def from_recording(cls, recording: Recording, sensor_id: str) -> RigStreams:
        """Pick the sensor's stamps, the tags and the wrench of ``recording``.

        Raises:
            TopicError: The sensor, the wrench or any tag pose is missing.
        """
        stream = recording.sensor(sensor_id)
        if recording.wrench is None or len(recording.wrench) == 0:
            raise TopicError("no F/T wrench stream (geometry_msgs/WrenchStamped) in the "
                             f"recording; pick its topic with {param('wrench_topic')}")
        if not recording.tags:
            raise TopicError("no AprilTag poses in the recording (detections or /tf tag "
                             f"frames); pick the topic with {param('tag_topic')}")
        return cls(stream.t_ns, recording.tags, recording.wrench,
                   f"{stream.topic} ({sensor_id})")


@dataclass(frozen=True)
class Truth:
    """Ground truth per tactile sample (``ground_truth``).

    Attributes:
        sensor_id: Sensor the truth belongs to.
        t_ns: Tactile stamps, n.
        contact_mm: True contact on the skin (tip centre projected), n x 3, BioTac frame; NaN
            where the streams could not be aligned.
        tip_mm: Probe tip centre in the BioTac frame, n x 3.
        tip_offset_mm: Radial distance of the tip sphere's surface from the skin, n (negative:
            the tip is pressed into the skin).
        force_biotac_n: Force the probe applies to the BioTac, BioTac frame, n x 3.
        normal_force_n: Its component along the inward skin normal at the contact, n.
        force_magnitude_n: |force| from the wrench alone (NaN in wrench gaps), n.
        press_id: Press index per sample, -1 outside presses.
        valid: Samples fit for scoring: aligned, in a press, force >= ``min_force_n``, tip within
            ``max_offset_mm`` of the surface.
        presses: The presses.
        wrench_bias_n: F/T bias subtracted (F/T frame), zeros when not tared.
        counts: Sample counts: ``samples``, ``outside_overlap``, ``tag_gap``, ``wrench_gap``,
            ``aligned``, ``in_press``, ``below_force``, ``off_surface``, ``saturated`` (left
            out by ``exclude``), ``valid``, ``presses``; and the stream samples dropped before
            the alignment, ``nonfinite_wrench`` (NaN or infinite force) and ``nonfinite_tags``
            (NaN, infinite or zero quaternion poses).
        min_force_n: Force threshold used.
        max_offset_mm: Offset limit used.
    """

    sensor_id: str
    t_ns: IntArray
    contact_mm: FloatArray
    tip_mm: FloatArray
    tip_offset_mm: FloatArray
    force_biotac_n: FloatArray
    normal_force_n: FloatArray
    force_magnitude_n: FloatArray
    press_id: IntArray
    valid: BoolArray
    presses: tuple[Press, ...]
    wrench_bias_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    counts: dict[str, int] = field(default_factory=dict)
    min_force_n: float = 0.3
    max_offset_mm: float = 5.0

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def presses_csv(self) -> str:
        """The presses as CSV (times in s from the first tactile sample, fixed precision)."""
        t0 = int(self.t_ns[0]) if len(self) else 0
        lines = ["press,start_s,stop_s,samples,valid_samples,peak_force_n,mean_normal_force_n,"
                 "contact_x_mm,contact_y_mm,contact_z_mm"]
        for p in self.presses:
            c = p.mean_contact_mm
            lines.append(f"{p.index},{(p.start_ns - t0) / 1e9:.3f},{(p.stop_ns - t0) / 1e9:.3f},"
                         f"{p.samples},{p.valid_samples},{p.peak_force_n:.4f},"
                         f"{p.mean_normal_force_n:.4f},{c[0]:.3f},{c[1]:.3f},{c[2]:.3f}")
        return "\n".join(lines) + "\n"

    def summary(self) -> dict[str, object]:
        """JSON-ready counts and press list (times in s from the first tactile sample)."""
        t0 = int(self.t_ns[0]) if len(self) else 0
        return {
            "counts": dict(self.counts),
            "wrench_bias_n": [round(v, 5) for v in self.wrench_bias_n],
            "presses": [
                {"index": p.index, "start_s": round((p.start_ns - t0) / 1e9, 3),
                 "stop_s": round((p.stop_ns - t0) / 1e9, 3), "samples": p.samples,
                 "valid_samples": p.valid_samples, "peak_force_n": round(p.peak_force_n, 4),
                 "mean_contact_mm": [round(v, 3) for v in p.mean_contact_mm]}
                for p in self.presses
            ],
        }


def _finite_poses(tag: TagPoses) -> tuple[TagPoses, int]:
    """The poses with finite positions and finite, non-zero quaternions; how many were not."""
    q = np.asarray(tag.quaternion_xyzw)
    ok = (np.isfinite(tag.translation_m).all(axis=1) & np.isfinite(q).all(axis=1)
          & (np.abs(q).sum(axis=1) > 0))
    if ok.all():
        return tag, 0
    return TagPoses(tag.tag_id, tag.frame_id, tag.t_ns[ok], tag.translation_m[ok], q[ok]), int(
        (~ok).sum())


def _span(t: npt.ArrayLike) -> tuple[int, int]:
    a = np.asarray(t, dtype=np.int64)
    return int(a.min()), int(a.max())


def _check_overlap(spans: dict[str, tuple[int, int]]) -> None:
    lo = max(s[0] for s in spans.values())
    hi = min(s[1] for s in spans.values())
    if lo <= hi:
        return
    t0 = min(s[0] for s in spans.values())
    desc = "; ".join(f"{name} {(a - t0) / 1e9:.3f}..{(b - t0) / 1e9:.3f} s"
                     for name, (a, b) in spans.items())
    raise RecordingError(
        f"no overlap in time between the streams ({desc}); record tactile, wrench and tags "
        f"together, or try {param('time_source')} log if the header stamps are on different "
        "clocks"
    )


def ground_truth(
    source: Recording | RigStreams,
    rig: Rig,
    *,
    sensor_id: str = "ff",
    min_force_n: float = 0.3,
    max_offset_mm: float = 5.0,
    max_gap_periods: float = 3.0,
    release_fraction: float = 0.5,
    min_press_s: float = 0.1,
    tare_wrench: bool = True,
    exclude: npt.ArrayLike | None = None,
) -> Truth:
    """Contact point and force per tactile sample from the rig (thesis 3.3).

    Args:
        source: A ``Recording`` (the sensor ``sensor_id``, its wrench and tags are used) or
            ``RigStreams``.
        rig: The rig geometry.
        sensor_id: BioTac the probe presses.
        min_force_n: Press start threshold and the least force of a valid sample.
        max_offset_mm: Samples in a press whose tip lies farther off the surface are dropped.
        max_gap_periods: Gap limit of the alignment, in median periods of each stream.
        release_fraction: A press ends when the force drops below this fraction of
            ``min_force_n`` (hysteresis).
        min_press_s: Shorter presses are discarded.
        tare_wrench: Subtract the F/T bias (``wrench_bias`` with the release threshold as the
            idle limit) before anything else.
        exclude: n flags of tactile samples that are never valid (saturated counts, see
            ``biotac_calib.ingest.quality``), counted as ``saturated``.

    F/T samples with a NaN or infinite force, and tag poses that are not finite, are dropped
    before the alignment (counted): the tactile samples in the gaps they leave have no truth,
    and a press is segmented around such a gap, not split by it.

    Returns:
        The ``Truth``.

    Raises:
        OptionError: ``min_force_n`` or ``max_offset_mm`` is not > 0.
        RigError: A rig tag id is not in the recording.
        TopicError: The sensor, wrench or tags are missing.
        RecordingError: The streams do not overlap in time.
    """
    from scipy.spatial.transform import Rotation

    check_positive(min_force_n=min_force_n, max_offset_mm=max_offset_mm)  # NaN refused too
    streams = source if isinstance(source, RigStreams) else RigStreams.from_recording(
        source, sensor_id)
    rig.check_tags(streams.tags)
    (bt, bt_bad), (pr, pr_bad) = (_finite_poses(streams.tags[rig.biotac_tag_id]),
                                  _finite_poses(streams.tags[rig.probe_tag_id]))
    wr = streams.wrench
    w_ok = np.isfinite(np.asarray(wr.force_n)).all(axis=1)
    w_t, w_f = np.asarray(wr.t_ns)[w_ok], np.asarray(wr.force_n)[w_ok]
    t = np.asarray(streams.t_ns, dtype=np.int64)
    n = t.size
    if n == 0 or len(bt) == 0 or len(pr) == 0 or w_t.size == 0:
        empty = [name for name, k in ((streams.tactile_name, n), (f"tag {rig.biotac_tag_id}",
                 len(bt)), (f"tag {rig.probe_tag_id}", len(pr)), (wr.topic, w_t.size)) if k == 0]
        raise RecordingError(f"no (finite) samples in {', '.join(empty)}; the ground truth "
                             "needs all four streams")
    _check_overlap({streams.tactile_name: _span(t), f"tag {rig.biotac_tag_id}": _span(bt.t_ns),
                    f"tag {rig.probe_tag_id}": _span(pr.t_ns), wr.topic or "wrench": _span(w_t)})

    b_pos, b_q = interpolate_poses(bt.t_ns, bt.translation_m, bt.quaternion_xyzw, t,
                                   max_gap_periods=max_gap_periods)
    p_pos, p_q = interpolate_poses(pr.t_ns, pr.translation_m, pr.quaternion_xyzw, t,
                                   max_gap_periods=max_gap_periods)
    bias = wrench_bias(w_f, idle_n=release_fraction * min_force_n) if tare_wrench else None
    f_ft = w_f - (bias if bias is not None else 0.0)
    force = interpolate_vectors(w_t, f_ft, t, max_gap_periods=max_gap_periods)
    # Gaps that only the dropped samples open: the F/T was there, a press goes on across them.
    bridge = (interpolate_vectors(wr.t_ns, np.zeros((len(wr), 1)), t,
                                  max_gap_periods=max_gap_periods).ok & ~force.ok
              if not w_ok.all() else None)
    inside = b_pos.inside & p_pos.inside & force.inside
    tags_ok = b_pos.ok & p_pos.ok
    aligned = inside & tags_ok & force.ok

    tip_mm = np.full((n, 3), np.nan)
    force_bt = np.full((n, 3), np.nan)
    j = np.flatnonzero(aligned)
    if j.size:
        r_cam_btag = Rotation.from_quat(b_q[j])
        r_cam_bt = r_cam_btag * rig.T_biotactag_biotac.rotation
        p_cam_bt = b_pos.values[j] + r_cam_btag.apply(np.array(rig.T_biotactag_biotac.translation_m))
        r_cam_ptag = Rotation.from_quat(p_q[j])
        p_cam_tip = p_pos.values[j] + r_cam_ptag.apply(np.array(rig.T_probetag_tip.translation_m))
        tip_mm[j] = r_cam_bt.inv().apply(p_cam_tip - p_cam_bt) * 1000.0
        f_cam = (r_cam_ptag * rig.T_probetag_ft.rotation).apply(force.values[j])
        force_bt[j] = -r_cam_bt.inv().apply(f_cam)

    radius_mm = rig.biotac_radius_m * 1000.0
    with np.errstate(invalid="ignore"):
        contact = project_to_surface(tip_mm, radius_mm)
        offset = signed_distance_to_surface(tip_mm, radius_mm) - rig.probe_tip_radius_m * 1000.0
        normal_force = -np.einsum("ij,ij->i", force_bt, surface_normals(contact))
    # |f| is the same in every frame: segment on the wrench alone, so that tag dropouts do not
    # split presses (their samples are invalid all the same).
    magnitude = np.where(force.ok, np.linalg.norm(np.nan_to_num(force.values), axis=1), np.nan)

    press = segment_presses(t, magnitude, on_n=min_force_n,
                            off_n=release_fraction * min_force_n, min_duration_s=min_press_s,
                            bridge=bridge)
    in_press = press >= 0
    with np.errstate(invalid="ignore"):
        strong = in_press & (magnitude >= min_force_n)
        near = np.abs(offset) <= max_offset_mm
    fit = strong & aligned & near & np.all(np.isfinite(contact), axis=1)
    left_out = np.zeros(n, dtype=bool) if exclude is None else np.asarray(exclude, dtype=bool)
    if left_out.shape != (n,):
        raise ValueError(f"exclude has {left_out.size} flags for {n} tactile samples")
    valid = fit & ~left_out

    presses = []
    n_press = int(press.max()) + 1 if n else 0
    if n_press:
        idx = np.arange(n)
        first = np.full(n_press, n, dtype=np.int64)
        last = np.full(n_press, -1, dtype=np.int64)
        np.minimum.at(first, press[in_press], idx[in_press])
        np.maximum.at(last, press[in_press], idx[in_press])
        for k in range(n_press):
            a, b = int(first[k]), int(last[k])
            v = valid[a : b + 1]
            mean_c = (tuple(float(x) for x in contact[a : b + 1][v].mean(axis=0)) if v.any()
                      else (math.nan, math.nan, math.nan))
            presses.append(Press(
                index=k, start_ns=int(t[a]), stop_ns=int(t[b]), first=a, last=b,
                samples=b - a + 1, valid_samples=int(v.sum()),
                peak_force_n=float(np.nanmax(magnitude[a : b + 1])),
                mean_contact_mm=(mean_c[0], mean_c[1], mean_c[2]),
                mean_normal_force_n=float(normal_force[a : b + 1][v].mean()) if v.any()
                else math.nan,
            ))
    counts = {
        "samples": n,
        "outside_overlap": int((~inside).sum()),
        "tag_gap": int((inside & ~tags_ok).sum()),
        "wrench_gap": int((inside & tags_ok & ~force.ok).sum()),
        "aligned": int(aligned.sum()),
        "in_press": int(in_press.sum()),
        "below_force": int((in_press & aligned & ~strong).sum()),
        "off_surface": int((strong & aligned & ~near).sum()),
        "saturated": int((fit & left_out).sum()),
        "valid": int(valid.sum()),
        "presses": n_press,
        "nonfinite_wrench": int((~w_ok).sum()),
        "nonfinite_tags": bt_bad + pr_bad,
    }
    for arr in (contact, tip_mm, offset, force_bt, normal_force, magnitude, press, valid):
        arr.setflags(write=False)
    return Truth(
        sensor_id=sensor_id, t_ns=t, contact_mm=contact, tip_mm=tip_mm, tip_offset_mm=offset,
        force_biotac_n=force_bt, normal_force_n=normal_force, force_magnitude_n=magnitude,
        press_id=press, valid=valid, presses=tuple(presses), counts=counts,
        wrench_bias_n=(0.0, 0.0, 0.0) if bias is None else (float(bias[0]), float(bias[1]),
                                                            float(bias[2])),
        min_force_n=float(min_force_n), max_offset_mm=float(max_offset_mm),
    )
