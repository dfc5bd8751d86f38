"""What the contact point (eq. 3.8/3.11) rests on, on any machine (docs/guarantees.md, "Across
machines"): the weighted sums are IEEE float32 operations in a fixed order, so every CPU gives
them the same bits; numpy's float32 log and exp give an element the same bits at any array
length and layout (so one sample equals many on one machine) and are within 4 ulp of the
exact value (so two machines are 8 ulp apart at most, the premise of the bound in
tests/estimators/test_estimators.py); one pressed electrode, whose weights are exactly 0 and 1,
is the same point everywhere."""

from __future__ import annotations

import numpy as np
import pytest

from biotac_calib.core.geometry import ELECTRODE_POSITIONS_MM, project_to_surface
from biotac_calib.estimators.contact_point import contact_points, log_ratios, positions4, weighted_sums

LENGTHS = (1, 2, 3, 7, 8, 9, 15, 16, 17, 31, 32, 33, 64, 1000, 1001)
"""Array lengths around the SIMD widths (4, 8, 16 float32 lanes) and their tails."""
ULP_PER_MACHINE = 4.0
"""Largest error of a float32 log or exp, in ulp of the exact result: numpy's SIMD loops
document 3.83 (log) and 2.52 (exp), glibc's logf and expf are under 1."""


def _f32(x: float) -> float:
    return float(np.float32(x))


def _sums_by_hand(w: np.ndarray, p4: np.ndarray) -> np.ndarray:
    """sum_i w_i p_i in electrode order, each product and sum rounded to float32 by hand.

    A product of two float32 values is exact in float64; a sum of two is either exact or
    rounded once in float64 then once to float32, which gives the correctly rounded float32
    sum (53 >= 2 x 24 + 2 bits: the double rounding is harmless). So this is IEEE float32
    arithmetic, whatever the CPU and however numpy vectorizes its loops."""
    out = np.empty((4, w.shape[1]), dtype=np.float32)
    for j in range(w.shape[1]):
        for col in range(4):
            s = _f32(float(w[0, j]) * float(p4[0, col]))
            for i in range(1, 19):
                s = _f32(s + _f32(float(w[i, j]) * float(p4[i, col])))
            out[col, j] = s
    return out


def test_weighted_sums_are_ieee_float32_operations_in_electrode_order() -> None:
    rng = np.random.default_rng(5)
    p4 = positions4()
    for m in LENGTHS:
        w = rng.uniform(0, 1, (19, m)).astype(np.float32)
        w[rng.uniform(size=w.shape) < 0.3] = 0.0  # electrodes that do not count
        w[rng.integers(0, 19), :] = 1.0           # the largest weight is exactly 1
        w[:, ::5] *= np.float32(1e-30)            # and tiny weights
        got = weighted_sums(w, p4)
        cols = np.unique(np.r_[0:min(m, 40), m - 5:m].clip(0, m - 1))  # the tail, too
        np.testing.assert_array_equal(got[:, cols], _sums_by_hand(w[:, cols], p4),
                                      err_msg=f"{m} samples")


@pytest.mark.parametrize("func", ["log", "exp"])
def test_float32_log_and_exp_give_an_element_the_same_bits_at_any_length(func: str) -> None:
    """Alone, in a short tail, at any alignment, in place, laid out 19 x m or m x 19."""
    rng = np.random.default_rng(6)
    if func == "log":
        x = np.exp(rng.uniform(-30, 0, 19 * 2000)).astype(np.float32)
    else:
        x = rng.uniform(-60, 0, 19 * 2000).astype(np.float32)
    f = getattr(np, func)
    every = f(x)
    for k, length in enumerate(LENGTHS):
        start = (13 * k) % (x.size - length)
        part = x[start:start + length]
        np.testing.assert_array_equal(f(part), every[start:start + length], err_msg=str(length))
        in_place = part.copy()
        f(in_place, out=in_place)
        np.testing.assert_array_equal(in_place, every[start:start + length])
    rows = x.reshape(2000, 19)
    np.testing.assert_array_equal(f(np.ascontiguousarray(rows.T)).T, every.reshape(2000, 19))
    np.testing.assert_array_equal(np.array([f(r) for r in rows[:50]]), every[:950].reshape(50, 19))


def _ulps(approx: np.ndarray, exact: np.ndarray) -> np.ndarray:
    spacing = np.spacing(np.abs(exact).astype(np.float32)).astype(np.float64)
    return np.abs(approx.astype(np.float64) - exact) / spacing


def test_float32_log_and_exp_are_within_4_ulp_here() -> None:
    """Over the values the weights take: ratios |e_i| / max|e| down to 1e-12, and exponents
    n L down to -87 (below, the weight is under 1e-38 of the largest, which is 1)."""
    rng = np.random.default_rng(8)
    r = np.concatenate([np.exp(rng.uniform(-27.6, 0, 2_000_000)),
                        1 - rng.uniform(0, 1e-3, 100_000)]).astype(np.float32)
    r = r[(r > 0) & (r < 1)]
    log_err = _ulps(np.log(r), np.log(r.astype(np.float64)))
    t = rng.uniform(-87, 0, 2_000_000).astype(np.float32)
    exp_err = _ulps(np.exp(t), np.exp(t.astype(np.float64)))
    assert log_err.max() <= ULP_PER_MACHINE and exp_err.max() <= ULP_PER_MACHINE
    assert np.log(np.float32(1)) == 0 and np.exp(np.float32(0)) == 1  # the largest weight
    assert np.exp(np.float32(-np.inf)) == 0


@pytest.mark.parametrize("method", ["original", "improved"])
def test_one_pressed_electrode_is_the_same_point_on_every_machine(method: str) -> None:
    """Weights exactly 1 and 0: no rounded log or exp reaches the result, which is the float32
    electrode centre projected (IEEE sqrt and division on the sphere; libm's hypot, within an
    ulp of the exact value on any machine, on the cylinder)."""
    e = -60.0 * np.eye(19)
    lr = log_ratios(e, method=method)  # type: ignore[arg-type]
    assert set(np.unique(lr).tolist()) == {0.0, -np.inf}
    want = project_to_surface(ELECTRODE_POSITIONS_MM.astype(np.float32).astype(np.float64))
    for n in (0.3, 1.1, 2.4, 5.0):
        np.testing.assert_array_equal(contact_points(e, n, method=method),  # type: ignore[arg-type]
                                      want)
