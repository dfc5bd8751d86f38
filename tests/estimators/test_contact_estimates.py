"""Eq. 3.8 / 3.11 with eq. 3.9/3.10 on hand-made electrode vectors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from biotac_calib.core.geometry import ELECTRODE_POSITIONS_MM, project_to_surface
from biotac_calib.estimators.contact_point import (
    contact_improved,
    contact_original,
    contact_points,
    iter_contact_sweep,
    undefined_mask,
)


def vec(**values: float) -> np.ndarray:
    """Electrode vector from 1-based names: vec(e7=-3, e17=5)."""
    e = np.zeros(19)
    for name, v in values.items():
        e[int(name[1:]) - 1] = v
    return e


def test_only_electrode_7_negative_gives_e7_projected() -> None:
    # E7 = (4.763, 0, -2.330): x >= 0, the sphere: scaled to 7 / |E7| = 7 / 5.30236.
    e = vec(e7=-40.0, e1=3.0, e11=5.0, e17=8.0, e18=2.0)
    expected = [4.763 * 7 / math.sqrt(4.763**2 + 2.33**2), 0.0,
                -2.330 * 7 / math.sqrt(4.763**2 + 2.33**2)]
    np.testing.assert_allclose(expected, [6.28797, 0.0, -3.07596], atol=1e-4)  # by hand
    for n in (0.3, 1.0, 2.4, 5.0):
        np.testing.assert_allclose(contact_improved(e[None], n)[0], expected, atol=1e-5)
    # The original method is pulled away by the positive (bulging) electrodes.
    orig = contact_original(e[None], 1.0)[0]
    assert np.linalg.norm(orig - expected) > 1.0


def test_two_equal_electrodes_average_on_the_cylinder() -> None:
    # |E17| = |E18|: the mean (-6.3, 0, -5.08) lies at x < 0: cylinder, (y, z) -> radius 7.
    e = vec(e17=-10.0, e18=10.0)
    for n in (0.5, 2.0):
        np.testing.assert_allclose(contact_original(e[None], n)[0], [-6.3, 0.0, -7.0], atol=1e-5)
    np.testing.assert_allclose(contact_points(e[None], 2.0, method="original", project=False)[0],
                               [-6.3, 0.0, -5.08], atol=1e-5)
    # improved: only E17 counts -> E17 projected: (-2.8, 0, -7).
    np.testing.assert_allclose(contact_improved(e[None], 2.0)[0], [-2.8, 0.0, -7.0], atol=1e-5)


def test_exponent_weights_by_hand() -> None:
    # e1 = -2, e2 = -1, n = 1: c = (2 E1 + E2) / 3 = (-0.238, -4.40767, -1.96733); x < 0:
    # r_yz = 4.82679, scale 7 / r_yz = 1.45024 -> (-0.238, -6.39218, -2.85310).
    e = vec(e1=-2.0, e2=-1.0)[None]
    np.testing.assert_allclose(contact_improved(e, 1.0)[0], [-0.238, -6.39218, -2.85310],
                               atol=2e-4)
    # n = 2: weights 4 and 1: c = (4 E1 + E2) / 5 = (0.2544, -4.5866, -1.6268): sphere,
    # |c| = 4.87316 -> scale 1.43644 -> (0.36543, -6.58838, -2.33680).
    np.testing.assert_allclose(contact_improved(e, 2.0)[0], [0.36543, -6.58838, -2.33680],
                               atol=2e-4)
    np.testing.assert_allclose(contact_original(e, 2.0)[0], contact_improved(e, 2.0)[0],
                               atol=1e-6)  # no positive electrode: both methods agree


def test_radius_of_the_projection() -> None:
    e = vec(e4=-5.0)[None]
    p = contact_points(e, 1.0, radius_mm=8.0)[0]
    np.testing.assert_allclose(p[0], -8.0, atol=1e-6)  # x kept on the cylinder
    assert math.hypot(p[1], p[2]) == pytest.approx(8.0, abs=1e-5)


def test_undefined_samples_are_nan_and_counted() -> None:
    e = np.stack([vec(e3=5.0, e9=1.0), np.zeros(19), vec(e3=-1.0)])
    imp = contact_improved(e, 1.5)
    org = contact_original(e, 1.5)
    assert np.isnan(imp[0]).all() and np.isnan(imp[1]).all() and np.isfinite(imp[2]).all()
    assert np.isfinite(org[0]).all() and np.isnan(org[1]).all()
    assert undefined_mask(e, method="improved").tolist() == [True, True, False]
    assert undefined_mask(e, method="original").tolist() == [False, True, False]


def test_vectorized_over_exponents_matches_direct_float64() -> None:
    rng = np.random.default_rng(3)
    e = rng.normal(0, 60, (500, 19))
    ns = np.round(np.arange(0.1, 5.0001, 0.1), 9)
    stacked = {m: contact_points(e, ns, method=m) for m in ("original", "improved")}
    assert stacked["original"].shape == (50, 500, 3)
    for k, n in enumerate(ns):
        for m in ("original", "improved"):
            w = np.abs(e) ** n if m == "original" else np.where(e < 0, -e, 0.0) ** n
            direct = project_to_surface((w @ ELECTRODE_POSITIONS_MM) / w.sum(1, keepdims=True))
            np.testing.assert_allclose(stacked[m][k], direct, atol=1e-4)
    for k, (n, org, imp) in enumerate(iter_contact_sweep(e, ns)):
        assert n == ns[k]
        np.testing.assert_array_equal(org, stacked["original"][k])
        np.testing.assert_array_equal(imp, stacked["improved"][k])


def test_scale_invariance_and_no_overflow() -> None:
    rng = np.random.default_rng(4)
    e = rng.normal(0, 1, (50, 19))
    a = contact_points(e, 3.0, method="original")
    b = contact_points(e * 4000.0, 3.0, method="original")
    np.testing.assert_allclose(a, b, atol=1e-5)
    big = contact_points(e * 4000.0, 60.0, method="improved")  # 4000^60 overflows float64
    assert np.isfinite(big).all()


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="n x 19"):
        contact_points(np.zeros((3, 18)), 1.0)
    with pytest.raises(ValueError, match="> 0"):
        contact_points(np.zeros((3, 19)), 0.0)
    with pytest.raises(ValueError, match="unknown contact method"):
        contact_points(np.zeros((3, 19)), 1.0, method="best")  # type: ignore[arg-type]


def test_unrolled_skin_coordinates() -> None:
    from biotac_calib.plots.contact_figures import unroll

    x, arc = unroll([[0.0, 0.0, -7.0], [-5.0, 7.0, 0.0], [-5.0, -7.0, 0.0]])
    np.testing.assert_allclose(x, [0.0, -5.0, -5.0])
    np.testing.assert_allclose(arc, [0.0, 7 * math.pi / 2, -7 * math.pi / 2])  # pad 0, sides
