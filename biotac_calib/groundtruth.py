"""Ground truth from the probe rig (thesis 3.3): contact point and force in the BioTac frame.

The rig (fig. 3.13): an AprilTag on the BioTac (``biotac_tag_id``), one on the probe
(``probe_tag_id``), both seen by a camera; an F/T sensor carrying a probe with a spherical tip.
Per tactile sample::

    T_cam_biotac = T_cam_biotactag(t) * T_biotactag_biotac
    tip_biotac   = inverse(T_cam_biotac) * T_cam_probetag(t) * T_probetag_tip * 0
    contact      = tip_biotac projected on the skin (eq. 3.9/3.10, radius ``biotac_radius``)
    force        = -(R_cam_biotac^-1 * R_cam_probetag(t) * R_probetag_ft * f_ft)

``f_ft`` is what the F/T sensor measures: the force the BioTac exerts on the probe; its
negative is the force the probe applies to the BioTac (``force_biotac_n``). The normal force
is that force's component along the inward skin normal at the contact (positive when pressing).

Tag poses (30 Hz) and wrenches (their own rate) are interpolated to the tactile stamps:
positions and forces linearly, rotations by spherical linear interpolation. Nothing is
extrapolated: a tactile stamp outside the common time span of the streams, or inside a gap of
a stream longer than ``max_gap_periods`` of its median period, has no truth; such samples are
counted and dropped.

Tag frame convention of ``detect_tags`` (camera images): OpenCV's, x right, y up, z out of the
tag toward the camera, origin at the tag centre.

Transforms ``T_a_b`` map frame-b coordinates to frame a (the pose of b in a), metres,
quaternions x, y, z, w.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from biotac_calib.errors import RecordingError, RigError, TopicError, UsageError
from biotac_calib.geometry import project_to_surface, signed_distance_to_surface, surface_normals
from biotac_calib.ingest.recording import TagPoses, Wrench
from biotac_calib.yamlio import format_float

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

    from biotac_calib.ingest.recording import Recording

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

QUATERNION_TOLERANCE = 1e-3
"""Largest accepted deviation of a rig quaternion's norm from 1."""

RIG_KEYS = ("biotac_tag_id", "probe_tag_id", "T_biotactag_biotac", "T_probetag_tip",
            "T_probetag_ft", "probe_tip_radius", "biotac_radius")
"""Keys every rig file needs."""


# --------------------------------------------------------------------------- transforms


@dataclass(frozen=True)
class Transform:
    """A rigid transform ``T_a_b`` (pose of frame b in frame a).

    Attributes:
        translation_m: Origin of b in a, metres, 3.
        rotation_xyzw: Unit quaternion of b's axes in a, x y z w.
    """

    translation_m: FloatArray
    rotation_xyzw: FloatArray

    def __post_init__(self) -> None:
        self.translation_m.setflags(write=False)
        self.rotation_xyzw.setflags(write=False)

    @classmethod
    def identity(cls) -> Transform:
        """The identity transform."""
        return cls(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))

    @classmethod
    def from_rotation(cls, rotation: Rotation, translation_m: npt.ArrayLike) -> Transform:
        """Build from a scipy ``Rotation`` and a translation."""
        return cls(np.asarray(translation_m, dtype=np.float64).reshape(3).copy(),
                   np.asarray(rotation.as_quat(), dtype=np.float64).reshape(4))

    @property
    def rotation(self) -> Rotation:
        """The rotation as a scipy ``Rotation``."""
        from scipy.spatial.transform import Rotation

        return Rotation.from_quat(np.array(self.rotation_xyzw))

    def apply(self, points_b: npt.ArrayLike) -> FloatArray:
        """Map points (... x 3, frame b) to frame a."""
        p = np.array(points_b, dtype=np.float64)  # a writable copy: scipy rejects read-only
        return np.asarray(self.rotation.apply(p.reshape(-1, 3)).reshape(p.shape)
                          + self.translation_m)

    def inverse(self) -> Transform:
        """``T_b_a``."""
        inv = self.rotation.inv()
        return Transform.from_rotation(inv, -inv.apply(np.array(self.translation_m)))

    def __mul__(self, other: Transform) -> Transform:
        """Compose: ``T_a_b * T_b_c = T_a_c``."""
        return Transform.from_rotation(self.rotation * other.rotation,
                                       self.apply(other.translation_m))

    def as_matrix(self) -> FloatArray:
        """4 x 4 homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3] = self.rotation.as_matrix()
        m[:3, 3] = self.translation_m
        return m


@dataclass(frozen=True)
class Rig:
    """The fixed geometry of the ground-truth rig (rig file, see ``load_rig``).

    Attributes:
        biotac_tag_id: Id of the tag on the BioTac.
        probe_tag_id: Id of the tag on the probe.
        T_biotactag_biotac: BioTac frame in the BioTac tag's frame.
        T_probetag_tip: Probe tip sphere centre frame in the probe tag's frame.
        T_probetag_ft: F/T sensor frame in the probe tag's frame.
        probe_tip_radius_m: Radius of the probe's spherical tip.
        biotac_radius_m: Skin radius used for the projection.
        source: File the rig was read from.
    """

    biotac_tag_id: int
    probe_tag_id: int
    T_biotactag_biotac: Transform
    T_probetag_tip: Transform
    T_probetag_ft: Transform
    probe_tip_radius_m: float
    biotac_radius_m: float
    source: Path | None = None

    @property
    def name(self) -> str:
        """How messages refer to the rig."""
        return f"rig file {self.source}" if self.source else "rig"

    def check_tags(self, available: Iterable[int]) -> None:
        """Raise a RigError when a rig tag id has no poses.

        Args:
            available: Tag ids with poses in the recording.
        """
        have = sorted(int(i) for i in available)
        missing = [i for i in (self.biotac_tag_id, self.probe_tag_id) if i not in have]
        if missing:
            ids = ", ".join(str(i) for i in have) or "none"
            raise RigError(
                f"{self.name}: tag id {', '.join(map(str, missing))} not in the recording "
                f"(tag ids found: {ids}); set biotac_tag_id / probe_tag_id to these"
            )


def _fail(where: str, message: str) -> RigError:
    return RigError(f"{where}: {message}")


def _number(data: Mapping[str, Any], key: str, where: str, *, positive: bool) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(where, f"{key} must be a number, got {value!r}")
    if positive and value <= 0:
        raise _fail(where, f"{key} must be > 0 (metres), got {value!r}")
    return float(value)


def _tag_id(data: Mapping[str, Any], key: str, where: str) -> int:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise _fail(where, f"{key} must be a non-negative integer tag id, got {value!r}")
    return int(value)


def _vector(value: Any, size: int, what: str, where: str) -> FloatArray:
    ok = isinstance(value, (list, tuple)) and len(value) == size and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    arr = np.asarray(value, dtype=np.float64) if ok else None
    if arr is None or not np.all(np.isfinite(arr)):
        raise _fail(where, f"{what} must be a list of {size} numbers, got {value!r}")
    return arr


def transform_from_dict(value: Any, *, key: str = "transform", where: str = "rig") -> Transform:
    """Parse ``{translation: [x, y, z], rotation_xyzw: [x, y, z, w]}``.

    Raises:
        RigError: Missing keys, bad shapes, non-finite numbers, or a quaternion whose norm is
            off 1 by more than ``QUATERNION_TOLERANCE`` (it is renormalized otherwise).
    """
    if not isinstance(value, Mapping):
        raise _fail(where, f"{key} must be a mapping with translation and rotation_xyzw")
    for sub in ("translation", "rotation_xyzw"):
        if sub not in value:
            raise _fail(where, f"{key} is missing {sub!r} (needs translation, rotation_xyzw)")
    t = _vector(value["translation"], 3, f"{key}.translation", where)
    q = _vector(value["rotation_xyzw"], 4, f"{key}.rotation_xyzw", where)
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise _fail(where, f"{key}.rotation_xyzw has norm {norm:.6f}, not a unit quaternion "
                           f"(x, y, z, w; tolerance {QUATERNION_TOLERANCE:g})")
    return Transform(t, q / norm)


def rig_from_dict(data: Any, *, source: Path | None = None) -> Rig:
    """Build a ``Rig`` from parsed YAML; see ``load_rig``."""
    where = f"rig file {source}" if source else "rig"
    if not isinstance(data, Mapping):
        raise _fail(where, "must be a YAML mapping with " + ", ".join(RIG_KEYS))
    missing = [k for k in RIG_KEYS if k not in data]
    if missing:
        raise _fail(where, f"missing key{'s' if len(missing) > 1 else ''} "
                           f"{', '.join(missing)} (a rig file needs {', '.join(RIG_KEYS)})")
    biotac_id = _tag_id(data, "biotac_tag_id", where)
    probe_id = _tag_id(data, "probe_tag_id", where)
    if biotac_id == probe_id:
        raise _fail(where, f"biotac_tag_id and probe_tag_id are both {biotac_id}; "
                           "the two tags need different ids")
    return Rig(
        biotac_tag_id=biotac_id,
        probe_tag_id=probe_id,
        T_biotactag_biotac=transform_from_dict(data["T_biotactag_biotac"],
                                               key="T_biotactag_biotac", where=where),
        T_probetag_tip=transform_from_dict(data["T_probetag_tip"], key="T_probetag_tip",
                                           where=where),
        T_probetag_ft=transform_from_dict(data["T_probetag_ft"], key="T_probetag_ft",
                                          where=where),
        probe_tip_radius_m=_number(data, "probe_tip_radius", where, positive=True),
        biotac_radius_m=_number(data, "biotac_radius", where, positive=True),
        source=source,
    )


def load_rig(path: str | Path) -> Rig:
    """Read a rig file (YAML; format in docs and the synthetic-recordings issue).

    Raises:
        RigError: The file is missing or unreadable, or has missing keys, bad shapes,
            non-unit quaternions or non-positive radii.
    """
    import yaml

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise RigError(f"rig file {p} not found; pass the rig with --rig") from None
    except OSError as exc:
        raise RigError(f"rig file {p} cannot be read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise RigError(f"rig file {p} is not a text (YAML) file; pass the rig with --rig") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        at = f" at line {line + 1}" if line is not None else ""
        raise RigError(f"rig file {p} is not valid YAML{at}; fix the syntax") from None
    return rig_from_dict(data, source=p)


def rig_to_dict(rig: Rig) -> dict[str, Any]:
    """The rig as a rig-file mapping (inverse of ``rig_from_dict``)."""
    def tf(t: Transform) -> dict[str, list[float]]:
        return {"translation": [float(v) for v in t.translation_m],
                "rotation_xyzw": [float(v) for v in t.rotation_xyzw]}

    return {
        "biotac_tag_id": rig.biotac_tag_id, "probe_tag_id": rig.probe_tag_id,
        "T_biotactag_biotac": tf(rig.T_biotactag_biotac), "T_probetag_tip": tf(rig.T_probetag_tip),
        "T_probetag_ft": tf(rig.T_probetag_ft), "probe_tip_radius": rig.probe_tip_radius_m,
        "biotac_radius": rig.biotac_radius_m,
    }


_RIG_COMMENTS = {
    "T_probetag_tip": "probe tip sphere centre",
    "T_probetag_ft": "F/T sensor frame",
    "probe_tip_radius": "m",
    "biotac_radius": "m",
}
RIG_DECIMALS = 7
"""Decimals of the numbers in a written rig file (0.1 um, 1e-7 of a quaternion)."""


def rig_yaml_text(rig: Rig, *, title: str = "Rig of the ground-truth setup.") -> str:
    """The rig file text ``load_rig`` reads: keys in ``RIG_KEYS`` order, one line each
    (flow-style transforms), numbers with ``RIG_DECIMALS`` decimals, units in comments.

    Args:
        rig: The rig.
        title: First comment line.
    """
    def num(x: float) -> str:
        return format_float(x, digits=RIG_DECIMALS, fixed_point=True)

    def vec(v: Sequence[float]) -> str:
        return "[" + ", ".join(num(x) for x in v) + "]"

    data = rig_to_dict(rig)
    lines = [f"# {title}",
             "# T_a_b is the pose of frame b in frame a (maps b coordinates to a); metres;"
             " quaternions x, y, z, w."]
    for key in RIG_KEYS:
        v = data[key]
        if isinstance(v, dict):
            text = (f"{key}: {{translation: {vec(v['translation'])}, "
                    f"rotation_xyzw: {vec(v['rotation_xyzw'])}}}")
        elif isinstance(v, float):
            text = f"{key}: {num(v)}"
        else:
            text = f"{key}: {v}"
        if key in _RIG_COMMENTS:
            text += f"   # {_RIG_COMMENTS[key]}"
        lines.append(text)
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- alignment


def _unique_times(t_ns: npt.ArrayLike) -> tuple[IntArray, IntArray]:
    """Strictly increasing times and, per time, the index of its last sample."""
    t = np.asarray(t_ns, dtype=np.int64)
    order = np.argsort(t, kind="stable")
    ts = t[order]
    last = np.r_[ts[1:] != ts[:-1], True]
    return ts[last], order[last]


def _brackets(t_src: IntArray, t_query: IntArray, max_gap_ns: float
              ) -> tuple[IntArray, FloatArray, BoolArray, BoolArray]:
    """Left index, fraction, in-span mask and no-gap mask of each query in ``t_src``."""
    n = t_src.size
    inside = (t_query >= t_src[0]) & (t_query <= t_src[-1]) if n else np.zeros(t_query.shape, bool)
    i = np.clip(np.searchsorted(t_src, t_query, side="right") - 1, 0, max(n - 2, 0))
    if n < 2:
        return i, np.zeros(t_query.shape), inside, inside.copy()
    dt = (t_src[i + 1] - t_src[i]).astype(np.float64)
    frac = np.clip((t_query - t_src[i]) / dt, 0.0, 1.0)
    exact = t_query == t_src[i]  # a sample right at a source stamp needs no bracket
    exact |= t_query == t_src[i + 1]
    no_gap = inside & ((dt <= max_gap_ns) | exact)
    return i, frac, inside, no_gap


def median_period_ns(t_ns: npt.ArrayLike) -> float:
    """Median spacing of distinct stamps (0 for fewer than two)."""
    t = np.unique(np.asarray(t_ns, dtype=np.int64))
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


@dataclass(frozen=True)
class Aligned:
    """Values of one stream at query stamps.

    Attributes:
        values: n x d interpolated values (NaN where not ``ok``).
        inside: Query within the stream's first..last stamp.
        ok: Inside and not in a gap longer than the limit.
    """

    values: FloatArray
    inside: BoolArray
    ok: BoolArray


def interpolate_vectors(
    t_src: npt.ArrayLike, values: npt.ArrayLike, t_query: npt.ArrayLike, *,
    max_gap_periods: float = 3.0,
) -> Aligned:
    """Linear interpolation of ``values`` (m x d) to ``t_query``, never past a gap.

    Args:
        t_src: m source stamps (ns; duplicates keep the last sample).
        values: m x d values.
        t_query: n query stamps (ns).
        max_gap_periods: A bracket longer than this many median periods (plus half a period
            of jitter allowance) is a gap: at 3, two missed samples in a row are bridged, three
            are not.
    """
    ts, idx = _unique_times(t_src)
    v = np.asarray(values, dtype=np.float64)[idx]
    tq = np.asarray(t_query, dtype=np.int64)
    i, frac, inside, ok = _brackets(ts, tq, (max_gap_periods + 0.5) * median_period_ns(ts))
    out = np.full((tq.size, v.shape[1]), np.nan)
    if ts.size >= 2:
        j = np.flatnonzero(ok)
        f = frac[j, None]
        out[j] = v[i[j]] * (1.0 - f) + v[i[j] + 1] * f
    elif ts.size == 1:
        out[ok] = v[0]
    return Aligned(out, inside, ok)


def interpolate_poses(
    t_src: npt.ArrayLike, translation_m: npt.ArrayLike, quaternion_xyzw: npt.ArrayLike,
    t_query: npt.ArrayLike, *, max_gap_periods: float = 3.0,
) -> tuple[Aligned, FloatArray]:
    """Poses at ``t_query``: translations linearly, rotations by slerp (scipy ``Slerp``).

    Returns:
        (translations as ``Aligned``, n x 4 quaternions x y z w, NaN where not ok).
    """
    from scipy.spatial.transform import Rotation, Slerp

    ts, idx = _unique_times(t_src)
    q = np.asarray(quaternion_xyzw, dtype=np.float64)[idx]
    tq = np.asarray(t_query, dtype=np.int64)
    trans = interpolate_vectors(ts, np.asarray(translation_m, dtype=np.float64)[idx], tq,
                                max_gap_periods=max_gap_periods)
    quat = np.full((tq.size, 4), np.nan)
    j = np.flatnonzero(trans.ok)
    if j.size and ts.size >= 2:
        # Slerp on times relative to the first stamp (float64 keeps ns resolution there).
        slerp = Slerp((ts - ts[0]).astype(np.float64), Rotation.from_quat(q))
        quat[j] = slerp((tq[j] - ts[0]).astype(np.float64)).as_quat()
    elif j.size:
        quat[j] = Rotation.from_quat(q[0]).as_quat()
    return trans, quat


# --------------------------------------------------------------------------- presses


@dataclass(frozen=True)
class Press:
    """One press of the probe (force above the threshold).

    Attributes:
        index: Press number, 0-based, in time order.
        start_ns, stop_ns: First and last sample stamp.
        first, last: First and last tactile sample index (inclusive).
        samples: Tactile samples in the press.
        valid_samples: Of those, samples with valid truth.
        peak_force_n: Largest force magnitude.
        mean_contact_mm: Mean true contact over the valid samples (NaN if none).
        mean_normal_force_n: Mean normal force over the valid samples (NaN if none).
    """

    index: int
    start_ns: int
    stop_ns: int
    first: int
    last: int
    samples: int
    valid_samples: int
    peak_force_n: float
    mean_contact_mm: tuple[float, float, float]
    mean_normal_force_n: float


def segment_presses(
    t_ns: npt.ArrayLike, force_n: npt.ArrayLike, *, on_n: float, off_n: float | None = None,
    min_duration_s: float = 0.1, max_unknown_s: float = 0.5,
) -> IntArray:
    """Press id per sample by force threshold with hysteresis (-1 outside presses).

    A press starts where the force exceeds ``on_n`` and lasts until it drops below ``off_n``
    (default ``on_n / 2``). Unknown force (NaN: a gap in the wrench) keeps the state for runs
    up to ``max_unknown_s`` and ends a press after longer ones. Presses shorter than
    ``min_duration_s`` are discarded. Ids count 0.. in time order.

    Args:
        t_ns: n stamps.
        force_n: n force magnitudes (N).
        on_n: Start threshold.
        off_n: Release threshold (<= ``on_n``).
        min_duration_s: Shortest press kept.
        max_unknown_s: Longest run of unknown force that does not end a press.
    """
    t = np.asarray(t_ns, dtype=np.int64)
    f = np.asarray(force_n, dtype=np.float64)
    off = on_n / 2.0 if off_n is None else off_n
    if off > on_n:
        raise ValueError("the release threshold must not exceed the start threshold")
    unknown = np.isnan(f)
    with np.errstate(invalid="ignore"):
        hi = f > on_n
        lo = f < off
    if unknown.any():  # long runs of unknown force release, short ones keep the state
        edges_u = np.diff(np.r_[0, unknown.astype(np.int8), 0])
        u0, u1 = np.flatnonzero(edges_u == 1), np.flatnonzero(edges_u == -1) - 1
        before = t[np.maximum(u0 - 1, 0)]
        after = t[np.minimum(u1 + 1, t.size - 1)]
        for a, b in zip(u0[(after - before) > max_unknown_s * 1e9],
                        u1[(after - before) > max_unknown_s * 1e9], strict=True):
            lo[a : b + 1] = True
    event = np.where(hi, 1, np.where(lo, 0, -1))
    marks = np.where(event >= 0, np.arange(f.size), -1)
    last_mark = np.maximum.accumulate(marks) if f.size else marks
    state = np.where(last_mark >= 0, event[np.maximum(last_mark, 0)], 0).astype(bool)
    press = np.full(f.size, -1, dtype=np.int64)
    if not state.any():
        return press
    edges = np.diff(np.r_[0, state.astype(np.int8), 0])
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1) - 1
    keep = (t[stops] - t[starts]) >= min_duration_s * 1e9
    for k, (a, b) in enumerate(zip(starts[keep], stops[keep], strict=True)):
        press[a : b + 1] = k
    return press


def wrench_bias(force_n: npt.ArrayLike, *, idle_n: float, min_samples: int = 20
                ) -> FloatArray | None:
    """Constant F/T bias: the median force of the idle samples (|f - bias| < ``idle_n``).

    Two passes, starting from zero bias; None (no tare) when fewer than ``min_samples``
    samples look idle, e.g. a bias larger than ``idle_n`` or no free time between presses.
    """
    f = np.asarray(force_n, dtype=np.float64)
    bias = np.zeros(3)
    for _ in range(2):
        idle = np.linalg.norm(f - bias, axis=1) < idle_n
        if int(idle.sum()) < min_samples:
            return None
        bias = np.median(f[idle], axis=0)
    return np.asarray(bias)


# --------------------------------------------------------------------------- ground truth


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
                             "recording; pick its topic with --wrench-topic")
        if not recording.tags:
            raise TopicError("no AprilTag poses in the recording (detections or /tf tag "
                             "frames); pick the topic with --tag-topic")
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
            ``aligned``, ``in_press``, ``below_force``, ``off_surface``, ``valid``.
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
        "together, or try --time-source log if the header stamps are on different clocks"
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

    Returns:
        The ``Truth``.

    Raises:
        RigError: A rig tag id is not in the recording.
        TopicError: The sensor, wrench or tags are missing.
        RecordingError: The streams do not overlap in time.
    """
    from scipy.spatial.transform import Rotation

    if min_force_n <= 0 or max_offset_mm <= 0:
        raise UsageError("--min-force and the offset limit must be > 0")
    streams = source if isinstance(source, RigStreams) else RigStreams.from_recording(
        source, sensor_id)
    rig.check_tags(streams.tags)
    bt, pr, wr = streams.tags[rig.biotac_tag_id], streams.tags[rig.probe_tag_id], streams.wrench
    t = np.asarray(streams.t_ns, dtype=np.int64)
    n = t.size
    if n == 0 or len(bt) == 0 or len(pr) == 0 or len(wr) == 0:
        empty = [name for name, k in ((streams.tactile_name, n), (f"tag {rig.biotac_tag_id}",
                 len(bt)), (f"tag {rig.probe_tag_id}", len(pr)), (wr.topic, len(wr))) if k == 0]
        raise RecordingError(f"no samples in {', '.join(empty)}; the ground truth needs all "
                             "four streams")
    _check_overlap({streams.tactile_name: _span(t), f"tag {rig.biotac_tag_id}": _span(bt.t_ns),
                    f"tag {rig.probe_tag_id}": _span(pr.t_ns), wr.topic or "wrench": _span(wr.t_ns)})

    b_pos, b_q = interpolate_poses(bt.t_ns, bt.translation_m, bt.quaternion_xyzw, t,
                                   max_gap_periods=max_gap_periods)
    p_pos, p_q = interpolate_poses(pr.t_ns, pr.translation_m, pr.quaternion_xyzw, t,
                                   max_gap_periods=max_gap_periods)
    bias = (wrench_bias(wr.force_n, idle_n=release_fraction * min_force_n) if tare_wrench
            else None)
    f_ft = np.asarray(wr.force_n) - (bias if bias is not None else 0.0)
    force = interpolate_vectors(wr.t_ns, f_ft, t, max_gap_periods=max_gap_periods)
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
                            off_n=release_fraction * min_force_n, min_duration_s=min_press_s)
    in_press = press >= 0
    with np.errstate(invalid="ignore"):
        strong = in_press & (magnitude >= min_force_n)
        near = np.abs(offset) <= max_offset_mm
    valid = strong & aligned & near & np.all(np.isfinite(contact), axis=1)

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
        "valid": int(valid.sum()),
        "presses": n_press,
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


# --------------------------------------------------------------------------- camera images


_FAMILIES = {"16h5": "DICT_APRILTAG_16h5", "36h11": "DICT_APRILTAG_36h11"}
TAG_FAMILIES: tuple[str, ...] = tuple(_FAMILIES)
"""AprilTag families ``detect_tags`` knows."""


def _family_key(family: str) -> str:
    key = family.lower().removeprefix("dict_apriltag_").removeprefix("tag")
    if key not in _FAMILIES:
        raise UsageError(f"unknown AprilTag family {family!r}; choose one of "
                         f"{', '.join(TAG_FAMILIES)}")
    return key


def detect_tags(
    image: npt.NDArray[Any],
    *,
    camera_matrix: npt.ArrayLike,
    dist_coeffs: npt.ArrayLike | None = None,
    tag_size_m: float | Mapping[int, float],
    family: str = "16h5",
) -> list[tuple[int, FloatArray, FloatArray]]:
    """Detect AprilTags in an image and estimate their poses in the camera frame.

    OpenCV's aruco AprilTag dictionaries find the tags; ``cv2.solvePnP`` (IPPE square) gives the
    pose of each. The tag frame is OpenCV's: origin at the tag centre, x right, y up, z out of
    the tag toward the camera; ``tag_size_m`` is the side of the black square.

    Args:
        image: Grey (h x w) or BGR (h x w x 3) image, uint8.
        camera_matrix: 3 x 3 intrinsics K (``sensor_msgs/CameraInfo.k``).
        dist_coeffs: Distortion coefficients (``CameraInfo.d``), default none.
        tag_size_m: Tag side in metres, or per tag id (ids not listed are skipped).
        family: ``16h5`` or ``36h11``.

    Returns:
        ``(tag_id, translation_m (3), quaternion_xyzw (4))`` per detected tag, sorted by id.
    """
    import cv2
    from scipy.spatial.transform import Rotation

    key = _family_key(family)
    img = np.asarray(image)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if img.dtype != np.uint8:
        img = cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, _FAMILIES[key]))
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary, params).detectMarkers(img)
    if ids is None:
        return []
    K = np.asarray(camera_matrix, dtype=np.float64).reshape(3, 3)
    D = np.zeros(5) if dist_coeffs is None else np.asarray(dist_coeffs, dtype=np.float64)
    found: list[tuple[int, FloatArray, FloatArray]] = []
    for c, tag in zip(corners, ids.ravel(), strict=True):
        size = (tag_size_m.get(int(tag)) if isinstance(tag_size_m, Mapping)
                else float(tag_size_m))
        if size is None:
            continue
        h = size / 2.0
        obj = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
        ok, rvec, tvec = cv2.solvePnP(obj, c.reshape(4, 2).astype(np.float64), K, D,
                                      flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            continue
        q = Rotation.from_rotvec(rvec.ravel()).as_quat()
        found.append((int(tag), tvec.ravel().astype(np.float64), np.asarray(q, np.float64)))
    return sorted(found, key=lambda x: x[0])


def tag_poses_from_images(
    t_ns: npt.ArrayLike,
    images: Iterable[npt.NDArray[Any]],
    *,
    camera_matrix: npt.ArrayLike,
    dist_coeffs: npt.ArrayLike | None = None,
    tag_size_m: float | Mapping[int, float],
    family: str = "16h5",
    frame_id: str = "camera",
) -> dict[int, TagPoses]:
    """Run ``detect_tags`` on every image and collect the poses per tag id.

    Args:
        t_ns: Image stamps (one per image).
        images: The images, in the order of ``t_ns``.
        camera_matrix, dist_coeffs, tag_size_m, family: See ``detect_tags``.
        frame_id: Camera frame name of the result.
    """
    stamps = np.asarray(t_ns, dtype=np.int64)
    rows: dict[int, list[tuple[int, FloatArray, FloatArray]]] = {}
    count = 0
    for k, img in enumerate(images):
        count += 1
        for tag, trans, quat in detect_tags(img, camera_matrix=camera_matrix,
                                            dist_coeffs=dist_coeffs, tag_size_m=tag_size_m,
                                            family=family):
            rows.setdefault(tag, []).append((int(stamps[k]), trans, quat))
    if count != stamps.size:
        raise ValueError(f"{stamps.size} stamps for {count} images")
    return {
        tag: TagPoses(tag_id=tag, frame_id=frame_id,
                      t_ns=np.array([r[0] for r in rs], dtype=np.int64),
                      translation_m=np.array([r[1] for r in rs]).reshape(-1, 3),
                      quaternion_xyzw=np.array([r[2] for r in rs]).reshape(-1, 4))
        for tag, rs in sorted(rows.items())
    }


def tag_poses_from_camera(
    paths: Sequence[Path | str],
    *,
    camera_info_topic: str,
    image_topic: str | None = None,
    tag_size_m: float | Mapping[int, float],
    family: str = "16h5",
    time_source: str = "header",
    msg_dirs: Sequence[Path] = (),
) -> dict[int, TagPoses]:
    """Detect the tags in a recording's camera images (no detections recorded).

    The frames and intrinsics come from ``biotac_calib.ingest.images.read_camera`` (one frame
    in memory at a time); each frame goes through ``detect_tags``.

    Raises:
        TopicError: The camera info or image topic is missing.
    """
    from biotac_calib.ingest.images import read_camera

    camera, frames = read_camera(paths, camera_info_topic=camera_info_topic, image_topic=image_topic,
                                 time_source=time_source, msg_dirs=msg_dirs)
    rows: dict[int, list[tuple[int, FloatArray, FloatArray]]] = {}
    for t_ns, img in frames:
        for tag, trans, quat in detect_tags(img, camera_matrix=camera.camera_matrix,
                                            dist_coeffs=camera.dist_coeffs, tag_size_m=tag_size_m,
                                            family=family):
            rows.setdefault(tag, []).append((t_ns, trans, quat))
    out: dict[int, TagPoses] = {}
    for tag, rs in sorted(rows.items()):
        rs.sort(key=lambda r: r[0])
        out[tag] = TagPoses(tag_id=tag, frame_id=camera.frame_id,
                            t_ns=np.array([r[0] for r in rs], dtype=np.int64),
                            translation_m=np.array([r[1] for r in rs]).reshape(-1, 3),
                            quaternion_xyzw=np.array([r[2] for r in rs]).reshape(-1, 4))
    return out
