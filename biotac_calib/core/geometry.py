"""BioTac geometry: electrode table (thesis table 3.2), skin surface, nearest electrodes.

Coordinates are millimetres in the BioTac frame (x toward the fingertip). The skin is a
sphere of radius 7 mm about the origin for x >= 0 and a cylinder of the same radius about the
x axis for x < 0 (eq. 3.9/3.10 with the radius the published cylinder formula forgot).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

SKIN_RADIUS_MM = 7.0
N_ELECTRODES = 19

_TABLE = np.array(
    [
        # x, y, z (mm), nx, ny, nz
        [0.993, -4.855, -1.116, 0.196, -0.956, -0.220],
        [-2.700, -3.513, -3.670, 0.000, -0.692, -0.722],
        [-6.200, -3.513, -3.670, 0.000, -0.692, -0.722],
        [-8.000, -4.956, -1.116, 0.000, -0.976, -0.220],
        [-10.500, -3.513, -3.670, 0.000, -0.692, -0.722],
        [-13.400, -4.956, -1.116, 0.000, -0.976, -0.220],
        [4.763, 0.000, -2.330, 0.500, 0.000, -0.866],
        [3.031, -1.950, -3.330, 0.500, 0.000, -0.866],
        [3.031, 1.950, -3.330, 0.500, 0.000, -0.866],
        [1.299, 0.000, -4.330, 0.500, 0.000, -0.866],
        [0.993, 4.855, -1.116, 0.196, 0.956, -0.220],
        [-2.700, 3.513, -3.670, 0.000, 0.692, -0.722],
        [-6.200, 3.513, -3.670, 0.000, 0.692, -0.722],
        [-8.000, 4.956, -1.116, 0.000, 0.976, -0.220],
        [-10.500, 3.513, -3.670, 0.000, 0.692, -0.722],
        [-13.400, 4.956, -1.116, 0.000, 0.976, -0.220],
        [-2.800, 0.000, -5.080, 0.000, 0.000, -1.000],
        [-9.800, 0.000, -5.080, 0.000, 0.000, -1.000],
        [-13.600, 0.000, -5.080, 0.000, 0.000, -1.000],
    ],
    dtype=np.float64,
)

ELECTRODE_POSITIONS_MM: FloatArray = _TABLE[:, :3].copy()
"""Electrode centres E1..E19, 19 x 3, mm (row i is electrode i + 1)."""
ELECTRODE_NORMALS: FloatArray = _TABLE[:, 3:].copy()
"""Electrode normals as published (not exactly unit length), 19 x 3."""
EXCITATION_POSITIONS_MM: FloatArray = np.array(
    [[-3.7, -4.956, -1.116], [-15.9, -3.589, -3.595], [-3.7, 4.956, -1.116], [-15.9, 3.589, -3.595]]
)
"""Excitation electrodes X1..X4, mm."""
ELECTRODE_POSITIONS_MM.setflags(write=False)
ELECTRODE_NORMALS.setflags(write=False)
EXCITATION_POSITIONS_MM.setflags(write=False)

REGIONS: dict[str, tuple[int, ...]] = {
    "centre_side": (2, 3, 5, 12, 13, 15),
    "fingertip": (7, 8, 9, 10),
    "fingertip_side": (1, 11),
    "finger_side": (4, 6, 14, 16),
    "pad_centre": (17, 18, 19),
}
"""Force-response regions of thesis fig. 3.25, by 1-based electrode number."""


def project_to_surface(points_mm: npt.ArrayLike, radius_mm: float = SKIN_RADIUS_MM) -> FloatArray:
    """Eq. 3.9/3.10: project points radially onto the skin surface.

    Points with x >= 0 go onto the sphere about the origin, points with x < 0 onto the
    cylinder about the x axis (x kept). A point on the axis itself has no direction and
    maps to NaN.

    Args:
        points_mm: ... x 3 points in mm.
        radius_mm: Skin radius.

    Returns:
        Projected points, same shape.
    """
    p = np.asarray(points_mm, dtype=np.float64)
    out = np.empty_like(p)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    sphere = x >= 0
    with np.errstate(invalid="ignore", divide="ignore"):
        # |p| summed as np.linalg.norm sums it (bit for bit) without its m x 3 temporaries;
        # one scale per point, the sphere's or the cylinder's
        norm3 = np.sqrt(x * x + y * y + z * z)
        norm_yz = np.hypot(y, z)
        scale = np.where(sphere, radius_mm / norm3, radius_mm / norm_yz)
        out[..., 0] = np.where(sphere, x * scale, x)
        np.multiply(y, scale, out=out[..., 1])
        np.multiply(z, scale, out=out[..., 2])
    undefined = np.where(sphere, norm3 == 0, norm_yz == 0)
    out[undefined] = np.nan
    return out


def signed_distance_to_surface(points_mm: npt.ArrayLike, radius_mm: float = SKIN_RADIUS_MM
                               ) -> FloatArray:
    """Distance of points to the skin surface (mm): positive outside, negative inside.

    Measured from the sphere centre for x >= 0 and from the x axis for x < 0, minus the radius.
    """
    p = np.asarray(points_mm, dtype=np.float64)
    r = np.where(p[..., 0] >= 0, np.linalg.norm(p, axis=-1), np.hypot(p[..., 1], p[..., 2]))
    return np.asarray(r - radius_mm)


def distance_to_surface(points_mm: npt.ArrayLike, radius_mm: float = SKIN_RADIUS_MM) -> FloatArray:
    """Unsigned distance of points to the skin surface (mm)."""
    return np.asarray(np.abs(signed_distance_to_surface(points_mm, radius_mm)))


def surface_normals(points_mm: npt.ArrayLike) -> FloatArray:
    """Outward unit skin normals at points (... x 3, mm): radial on the sphere (x >= 0), else
    perpendicular to the x axis (cylinder). A point on the axis itself maps to NaN."""
    p = np.asarray(points_mm, dtype=np.float64)
    n = np.where((p[..., 0] >= 0)[..., None], p, p * np.array([0.0, 1.0, 1.0]))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(n / np.linalg.norm(n, axis=-1, keepdims=True))


ELECTRODE_SURFACE_MM: FloatArray = project_to_surface(ELECTRODE_POSITIONS_MM)
"""Electrode centres projected on the skin (E1 -> 1.368, -6.690, -1.538)."""
ELECTRODE_SURFACE_MM.setflags(write=False)


def nearest_electrodes(
    points_mm: npt.ArrayLike, k: int = 1, *, on_surface: bool = True
) -> tuple[IntArray, FloatArray]:
    """The k nearest electrodes of each point.

    Args:
        points_mm: n x 3 points in mm.
        k: How many electrodes per point.
        on_surface: Measure to the electrodes projected on the skin (default), else to the
            electrode centres on the core.

    Returns:
        (indices n x k, 0-based and nearest first; distances n x k in mm).
    """
    p = np.atleast_2d(np.asarray(points_mm, dtype=np.float64))
    ref = ELECTRODE_SURFACE_MM if on_surface else ELECTRODE_POSITIONS_MM
    # 19 x n per coordinate (long inner loops, no n x 19 x 3 temporary), summed in the order
    # np.linalg.norm sums them, so the distances are its own bit for bit
    pt = p.T
    d = ref[:, 0:1] - pt[0]
    d *= d
    t = ref[:, 1:2] - pt[1]
    t *= t
    d += t
    np.subtract(ref[:, 2:3], pt[2], out=t)
    t *= t
    d += t
    np.sqrt(d, out=d)
    if k == 1:  # argmin: the first of equal distances, as the stable sort takes it
        idx = d.argmin(axis=0)[:, None]
        return idx.astype(np.int64), np.take_along_axis(d.T, idx, axis=1)
    dm = np.ascontiguousarray(d.T)
    idx = np.argsort(dm, axis=1, kind="stable")[:, :k]
    return idx.astype(np.int64), np.take_along_axis(dm, idx, axis=1)


def region_of_electrode(electrode: int) -> str:
    """Force-response region name of a 1-based electrode number."""
    for name, members in REGIONS.items():
        if electrode in members:
            return name
    raise ValueError(f"electrode {electrode} is not in 1..19")
