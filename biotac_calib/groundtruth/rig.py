"""The rig file: fixed geometry of the ground-truth rig, and rigid transforms (thesis 3.3).

The rig (fig. 3.13): an AprilTag on the BioTac (``biotac_tag_id``), one on the probe
(``probe_tag_id``), both seen by a camera; an F/T sensor carrying a probe with a spherical tip.
The rig file holds the transforms from each tag to what it carries (``T_biotactag_biotac``,
``T_probetag_tip``, ``T_probetag_ft``) and the two radii.

Transforms ``T_a_b`` map frame-b coordinates to frame a (the pose of b in a), metres,
quaternions x, y, z, w.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import RigError, param
from biotac_calib.core.yamlio import format_float, load_yaml, yaml_error_text

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

FloatArray = npt.NDArray[np.float64]

QUATERNION_TOLERANCE = 1e-3
"""Largest accepted deviation of a rig quaternion's norm from 1."""

RIG_KEYS = ("biotac_tag_id", "probe_tag_id", "T_biotactag_biotac", "T_probetag_tip",
            "T_probetag_ft", "probe_tip_radius", "biotac_radius")
"""Keys every rig file needs."""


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
    with np.errstate(over="ignore"):  # 1e300 components: an infinite norm, refused below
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
    if p.exists() and not p.is_dir() and not p.is_file():
        # a device or a FIFO: /dev/zero would be read until memory runs out
        raise RigError(f"rig file {p} is not a regular file; pass the rig with {param('rig')}")
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise RigError(f"rig file {p} not found; pass the rig with {param('rig')}") from None
    except OSError as exc:
        raise RigError(f"rig file {p} cannot be read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise RigError(f"rig file {p} is not a text (YAML) file; pass the rig with "
                       f"{param('rig')}") from None
    try:
        data = load_yaml(text)
    except yaml.YAMLError as exc:
        raise RigError(f"rig file {p}{yaml_error_text(exc, way_out='fix the syntax')}") from None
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
