"""Eq. 3.1-3.5 and the BioTac geometry against hand-computed values."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from biotac_calib.core import geometry as g
from biotac_calib.core import units as u
from biotac_calib.core.files import atomic_path, atomic_write_text


def test_tdc_to_celsius_by_hand() -> None:
    # x = 1772/4095 = 0.432723; q = (155183 - 46555 x)/x = 312073.5; 4025/ln(q) - 273.15 = 45.0
    assert u.tdc_celsius(1772) == pytest.approx(45.0, abs=0.01)
    assert u.tdc_celsius(1182) == pytest.approx(34.0, abs=0.01)
    np.testing.assert_allclose(u.tdc_celsius(u.celsius_to_tdc([20.0, 34.0, 45.0])), [20.0, 34.0, 45.0])
    assert u.celsius_to_tdc(45.0) == pytest.approx(1771.5, abs=0.1)


def test_pressure_and_impedance_by_hand() -> None:
    assert u.pdc_kpa(2100, 2000) == pytest.approx(3.65)
    np.testing.assert_allclose(u.pac_pa([2048, 2148], 2048), [0.0, 37.0])
    # Z = (4095/E - 1) * 10 kOhm: E = 2047.5 -> 10 kOhm, E = 4095 -> 0
    np.testing.assert_allclose(u.electrode_impedance_ohm([2047.5, 4095.0]), [10_000.0, 0.0])
    assert np.isinf(u.electrode_impedance_ohm(0))


def test_thermal_flux_by_hand() -> None:
    # x = 2000/4095 = 0.488400; q = (155183 - 46555 x)/x = 271182.2; ln q = 12.51055;
    # -41.07 / 12.51052 = -3.28283
    assert u.tac_celsius_per_s(2000) == pytest.approx(-3.28283, abs=1e-4)


def test_electrode_table_and_projection() -> None:
    assert g.ELECTRODE_POSITIONS_MM.shape == (19, 3)
    np.testing.assert_allclose(g.ELECTRODE_SURFACE_MM[0], [1.368, -6.690, -1.538], atol=1e-3)
    # Cylinder part (x < 0): x kept, (y, z) scaled to the radius (eq. 3.9 with r).
    np.testing.assert_allclose(g.project_to_surface([-5.0, 3.0, -4.0]), [-5.0, 4.2, -5.6])
    # Sphere part (x >= 0): the whole vector scaled (eq. 3.10).
    np.testing.assert_allclose(g.project_to_surface([2.0, 0.0, 0.0]), [7.0, 0.0, 0.0])
    assert np.all(np.isnan(g.project_to_surface([-3.0, 0.0, 0.0])))
    assert g.distance_to_surface([[-5.0, 0.0, -9.0], [0.0, 0.0, 7.0]]) == pytest.approx([2.0, 0.0])
    # Signed: positive outside, negative inside (same sphere / cylinder split).
    np.testing.assert_allclose(g.signed_distance_to_surface([[-5.0, 0.0, -9.0], [3.0, 0.0, 4.0],
                                                             [0.0, 0.0, 7.0]]), [2.0, -2.0, 0.0])
    np.testing.assert_allclose(g.signed_distance_to_surface([[1.0, 2.0, 2.0]], radius_mm=1.0), [2.0])


def test_surface_normals_radial_on_sphere_perpendicular_to_x_on_cylinder() -> None:
    rng = np.random.default_rng(4)
    sphere = g.project_to_surface(rng.normal(0, 1, (50, 3)) * [0, 1, 1] + [[0.5, 0, 0]]
                                  + np.abs(rng.normal(0, 1, (50, 1))) * [1, 0, 0])
    cylinder = g.project_to_surface(rng.normal(0, 1, (50, 3)) * [0, 1, 1] - [[8.0, 0, 0]])
    ns, nc = g.surface_normals(sphere), g.surface_normals(cylinder)
    np.testing.assert_allclose(np.linalg.norm(ns, axis=1), 1.0)
    np.testing.assert_allclose(np.linalg.norm(nc, axis=1), 1.0)
    np.testing.assert_allclose(ns, sphere / g.SKIN_RADIUS_MM, atol=1e-12)  # radial
    np.testing.assert_allclose(nc[:, 0], 0.0, atol=1e-12)  # perpendicular to x
    np.testing.assert_allclose(nc[:, 1:], cylinder[:, 1:] / g.SKIN_RADIUS_MM, atol=1e-12)
    # By hand; shapes kept (a single point, a grid); the axis has no normal.
    np.testing.assert_allclose(g.surface_normals([0.0, 3.0, -4.0]), [0.0, 0.6, -0.8])
    np.testing.assert_allclose(g.surface_normals([-5.0, 3.0, -4.0]), [0.0, 0.6, -0.8])
    np.testing.assert_allclose(g.surface_normals([7.0, 0.0, 0.0]), [1.0, 0.0, 0.0])
    assert g.surface_normals(np.ones((2, 4, 3))).shape == (2, 4, 3)
    assert np.all(np.isnan(g.surface_normals([-3.0, 0.0, 0.0])))


def test_nearest_electrodes_and_regions() -> None:
    idx, dist = g.nearest_electrodes(g.ELECTRODE_SURFACE_MM[[6, 16]], k=2)
    assert idx[:, 0].tolist() == [6, 16]
    np.testing.assert_allclose(dist[:, 0], 0.0, atol=1e-12)
    assert sorted(e for r in g.REGIONS.values() for e in r) == list(range(1, 20))
    assert g.region_of_electrode(7) == "fingertip"
    with pytest.raises(ValueError, match="not in 1..19"):
        g.region_of_electrode(20)


def test_atomic_path_mode_and_cleanup(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    atomic_write_text(target, "x")
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "half.txt") as tmp:
        tmp.write_text("partial")
        raise RuntimeError("boom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]
