"""Eq. 3.14 by hand: an exact electrode hit, three equidistant electrodes, an unequal blend; the
clipping, the estimated contact and the error summary."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, nearest_electrodes
from biotac_calib.estimators.force_idw import (
    estimated_contact,
    normal_force_idw,
    transfer_forces,
)
from biotac_calib.evaluate.error_stats import force_error_summary


def _section(top: float = 10.0, intercept: float = 0.0) -> dict[str, Any]:
    # electrode i (1-based) has k_i = 0.01 i N per count: at pdc 100 its transfer gives i N
    return {"newtons_per_count": [0.01 * (i + 1) for i in range(19)],
            "intercept_newton": [intercept] * 19, "linear_max_newton": top}


def test_an_exact_electrode_hit_uses_that_electrode_alone() -> None:
    contact = ELECTRODE_SURFACE_MM[[4, 16]]  # E5 and E17 exactly
    f = normal_force_idw([100.0, 50.0], contact, _section())
    np.testing.assert_allclose(f, [5.0, 0.5 * 17.0], rtol=1e-12)


def test_three_equidistant_electrodes_give_the_mean_of_their_transfers() -> None:
    # the circumcentre of E8, E9, E10 on the skin: 2.7917 mm from each, E7 next at 2.8169 mm
    a, b, c = ELECTRODE_SURFACE_MM[[7, 8, 9]]
    ab, ac = b - a, c - a
    n = np.cross(ab, ac)
    centre = a + (np.cross(n, ab) * (ac @ ac) + np.cross(ac, n) * (ab @ ab)) / (2 * (n @ n))
    idx, dist = nearest_electrodes(centre, 4)
    assert sorted(idx[0, :3]) == [7, 8, 9] and np.ptp(dist[0, :3]) < 1e-9
    assert dist[0, 3] > dist[0, 2] + 0.02
    f = normal_force_idw([100.0], centre[None, :], _section())
    assert f[0] == pytest.approx((8.0 + 9.0 + 10.0) / 3, rel=1e-12)


def test_an_unequal_blend_worked_by_hand() -> None:
    # Midway between E8 and E9 on the skin: M = (4.3238, 0, -4.7504). Skin positions (table
    # 3.2 projected on r = 7 mm): E7 (6.2879, 0, -3.0760), E8/E9 (4.3238, -/+2.7818, -4.7504).
    # d7 = hypot(1.9641, 1.6744) = 2.5810 mm, d8 = d9 = 2.7818 mm (E10 is 3.03 mm away).
    # At pdc 100 the transfers give 7, 8, 9 N:
    # F = (7/2.5810 + 8/2.7818 + 9/2.7818) / (1/2.5810 + 2/2.7818) = 7.9747 N
    mid = 0.5 * (ELECTRODE_SURFACE_MM[7] + ELECTRODE_SURFACE_MM[8])
    f = normal_force_idw([100.0], mid[None, :], _section())
    assert f[0] == pytest.approx(7.9747, abs=2e-4)
    # with k = 1 it is E7's transfer alone
    assert normal_force_idw([100.0], mid[None, :], _section(), k=1)[0] == pytest.approx(7.0)


def test_transfers_are_clipped_to_the_linear_range_and_nan_contacts_give_nan() -> None:
    sec = _section(top=2.0, intercept=-0.1)
    t = transfer_forces([0.0, 1e6], sec)
    assert np.all(t[0] == 0.0) and np.all(t[1] == 2.0)
    contact = np.vstack([ELECTRODE_SURFACE_MM[0], [np.nan] * 3])
    f = normal_force_idw([1e6, 100.0], contact, sec)
    assert f[0] == 2.0 and math.isnan(f[1])
    with pytest.raises(ValueError, match="contact points"):
        normal_force_idw([1.0, 2.0], contact[:1], sec)


def test_the_estimated_contact_follows_the_contact_section() -> None:
    e = np.zeros((2, 19))
    e[0, 11] = -300.0  # only E12 pressed: eq. 3.11 puts the contact on E12's skin position
    e[1, 3] = 50.0     # nothing pressed: no estimate for the improved method
    section = {"method": "improved", "exponent": 1.0, "radius_mm": 7.0}
    c = estimated_contact(e, section)
    np.testing.assert_allclose(c[0], ELECTRODE_SURFACE_MM[11], atol=1e-9)
    assert np.all(np.isnan(c[1]))
    f = normal_force_idw([50.0, 50.0], c, _section())
    assert f[0] == pytest.approx(6.0, rel=1e-9) and math.isnan(f[1])
    with pytest.raises(CalibrationFileError, match="no exponent.*sweep-exponent"):
        estimated_contact(e, {"method": "improved"})


def test_force_error_summary_by_hand() -> None:
    s = force_error_summary([1.0, 2.0, 3.0, np.nan], [1.0, 1.0, 1.0, 1.0])
    # errors 0, 1, 2: mean 1, median 1, RMSE sqrt(5/3), p95 1.9 (linear interpolation)
    assert s == pytest.approx({"mean_abs_error_n": 1.0, "median_abs_error_n": 1.0,
                               "rmse_n": math.sqrt(5 / 3), "p95_abs_error_n": 1.9,
                               "samples": 3, "undefined": 1})
