"""Analytical contact-point estimates (thesis 3.4.1-3.4.2), vectorized over samples and exponents.

Both estimators are weighted averages of the electrode centres (table 3.2) with weights
``|e_i|^n`` of the normalized (tared) electrode values ``e_i``, projected on the skin with
eq. 3.9/3.10 (radius included):

- ``original`` (eq. 3.8): every electrode weighs ``|e_i|^n``;
- ``improved`` (eq. 3.11): only electrodes with ``e_i < 0`` (pressed) count.

A sample whose weights are all zero has no estimate: all electrodes exactly zero for the
original method, no negative electrode for the improved one. Such samples come out as NaN
and are counted by ``undefined_mask``.

The weights are computed as ``exp(n * log(|e_i| / max_j |e_j|))``: the per-sample scale
cancels in the average, keeps every weight in [0, 1] (no overflow for large n) and lets one
``log`` serve every exponent.

The weighted sums are one float32 product and one float32 addition per electrode, in electrode
order, element by element (``weighted_sums``), not a BLAS product: IEEE arithmetic rounds each
of those operations alike on every CPU and for any number of samples, where a BLAS kernel sums
in an order (and with FMAs) that depends on the CPU and on the shape (one row goes through
gemv, many through gemm). So a sample's sums are the same bits alone or among many, and
``estimators.IdwEstimator`` repeats them for one sample to the bit. What still differs between
machines is numpy's float32 ``log`` and ``exp`` (its SIMD loops or libm, a few ulp apart): see
"Across machines" in ``docs/guarantees.md``.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Literal

import numpy as np
import numpy.typing as npt

from biotac_calib.calibration.sections.contact_section import CONTACT_METHODS
from biotac_calib.core.geometry import ELECTRODE_POSITIONS_MM, SKIN_RADIUS_MM, project_to_surface

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
Method = Literal["original", "improved"]
METHODS: tuple[str, ...] = CONTACT_METHODS
"""Estimator names: eq. 3.8 and eq. 3.11 (the ``contact`` section's methods)."""

def _check_method(method: str) -> None:
    if method not in METHODS:
        raise ValueError(f"unknown contact method {method!r}; choose one of {', '.join(METHODS)}")


def _as_electrodes(electrodes_norm: npt.ArrayLike) -> FloatArray:
    e = np.asarray(electrodes_norm, dtype=np.float64)
    if e.ndim == 1:
        e = e[None, :]
    if e.ndim != 2 or e.shape[1] != ELECTRODE_POSITIONS_MM.shape[0]:
        raise ValueError(f"electrodes must be n x 19, got shape {e.shape}")
    return e


def _as_exponents(exponents: npt.ArrayLike) -> FloatArray:
    n = np.atleast_1d(np.asarray(exponents, dtype=np.float64))
    if n.ndim != 1 or not np.all(np.isfinite(n)) or np.any(n <= 0):
        raise ValueError("exponents must be finite and > 0")
    return n


def undefined_mask(electrodes_norm: npt.ArrayLike, *, method: Method = "improved") -> BoolArray:
    """Samples that have no estimate: all weights zero (for any exponent n > 0).

    Args:
        electrodes_norm: n x 19 normalized electrode values.
        method: ``original`` (all electrodes zero) or ``improved`` (no negative electrode).

    Returns:
        Boolean mask, n.
    """
    _check_method(method)
    e = _as_electrodes(electrodes_norm)
    if method == "improved":
        return np.asarray(~np.any(e < 0, axis=1))
    return np.asarray(~np.any(e != 0, axis=1))


def log_ratios(electrodes_norm: npt.ArrayLike, *, method: Method = "original"
               ) -> npt.NDArray[np.float32]:
    """``log(|e_i| / max_j |e_j|)`` over the electrodes ``method`` counts, float32.

    The exponent-free part of the weights: ``|e_i|^n / max|e|^n = exp(n * L_i)``, so every
    weight lies in [0, 1] and the largest is exactly 1. Electrodes that do not count (zero, or
    not negative for ``improved``) get ``-inf`` (weight 0 for every n > 0); so does a whole
    undefined sample.
    """
    _check_method(method)
    e = _as_electrodes(electrodes_norm)
    a = np.abs(e) if method == "original" else np.where(e < 0, -e, 0.0)
    peak = a.max(axis=1, keepdims=True)
    r = a / np.where(peak > 0, peak, 1.0)
    with np.errstate(divide="ignore"):
        return np.log(r.astype(np.float32))


def positions4(positions_mm: npt.ArrayLike = ELECTRODE_POSITIONS_MM) -> npt.NDArray[np.float32]:
    """19 x 4 float32: the electrode centres and a column of ones (the weights' own sum)."""
    p4 = np.ones((19, 4), dtype=np.float32)
    p4[:, :3] = np.asarray(positions_mm, dtype=np.float32)
    return p4


def weighted_sums(weights_t: npt.NDArray[np.float32], p4: npt.NDArray[np.float32], *,
                  out: npt.NDArray[np.float32] | None = None,
                  work: npt.NDArray[np.float32] | None = None) -> npt.NDArray[np.float32]:
    """``sum_i w_i p4_i`` of every sample, in a fixed order of float32 operations.

    ``s = w_0 p_0``, then ``s = s + w_i p_i`` for i = 1..18: each one IEEE float32 multiply or
    add per element, which every CPU rounds alike whatever the number of samples or the SIMD
    width (a BLAS product sums in the order of its CPU's kernel and of the shape). One sample's
    sums are the same bits as ``np.add.accumulate(w[:, None] * p4, axis=0)[-1]``.

    Args:
        weights_t: 19 x m float32 weights (electrodes along the first axis).
        p4: 19 x 4 from ``positions4``.
        out: 4 x m float32 to write into.
        work: 4 x m float32 scratch.

    Returns:
        4 x m: sum(w x), sum(w y), sum(w z), sum(w) (``out`` when given).
    """
    m = weights_t.shape[1]
    acc = np.empty((4, m), dtype=np.float32) if out is None else out
    tmp = np.empty((4, m), dtype=np.float32) if work is None else work
    cols = p4[:, :, None]  # 19 x 4 x 1: electrode i's row broadcast over the samples
    np.multiply(cols[0], weights_t[0], out=acc)
    for i in range(1, weights_t.shape[0]):
        np.multiply(cols[i], weights_t[i], out=tmp)
        np.add(acc, tmp, out=acc)
    return acc


def iter_weighted_sums(
    log_ratio: npt.NDArray[np.float32],
    exponents: npt.ArrayLike,
    *,
    positions_mm: npt.ArrayLike = ELECTRODE_POSITIONS_MM,
    reanchor: int = 32,
) -> Iterator[npt.NDArray[np.float32]]:
    """Numerator and denominator of eq. 3.8 / 3.11 for each exponent, float32.

    The weights ``exp(n_k L)`` are updated as ``w_k = w_{k-1} * exp((n_k - n_{k-1}) L)``: on an
    evenly spaced grid that is one multiply per exponent instead of one ``exp`` (the step factor
    is computed once per distinct step). Every ``reanchor`` exponents, and always for the first,
    the weights are taken afresh as ``exp(n L)``, which bounds the float32 drift to
    ~``reanchor`` ulp. The sums are ``weighted_sums``'.

    Args:
        log_ratio: n x 19 from ``log_ratios``.
        exponents: k exponents > 0.
        positions_mm: 19 x 3 electrode centres.
        reanchor: Exponents between two exact ``exp`` evaluations.

    Yields:
        n x 4 per exponent: columns sum(w x), sum(w y), sum(w z), sum(w) (a transposed view
        of a C-contiguous 4 x n array, so each column is contiguous).
    """
    ns = _as_exponents(exponents)
    p4 = positions4(positions_mm)
    # 19 x n: each electrode's weights contiguous, as weighted_sums reads them
    lr = np.ascontiguousarray(np.asarray(log_ratio, dtype=np.float32).T)
    w = np.empty_like(lr)
    step_factor = np.empty_like(lr)
    work = np.empty((4, lr.shape[1]), dtype=np.float32)
    last_step = np.nan
    for k, n in enumerate(ns):
        step = n - ns[k - 1] if k else np.nan
        if k % reanchor == 0 or not step > 0:
            np.multiply(lr, np.float32(n), out=w)
            np.exp(w, out=w)
        else:
            if not abs(step - last_step) <= 1e-9 * step:
                np.multiply(lr, np.float32(step), out=step_factor)
                np.exp(step_factor, out=step_factor)
                last_step = step
            w *= step_factor
        yield weighted_sums(w, p4, work=work).T


def _finish(sums: npt.NDArray[np.float32], undefined: BoolArray, radius_mm: float,
            project: bool) -> FloatArray:
    with np.errstate(invalid="ignore", divide="ignore"):
        c = sums[:, :3].astype(np.float64) / sums[:, 3:4].astype(np.float64)
    c[undefined] = np.nan
    return project_to_surface(c, radius_mm) if project else c


def contact_points(
    electrodes_norm: npt.ArrayLike,
    exponents: npt.ArrayLike = 2.0,
    *,
    method: Method = "improved",
    radius_mm: float = SKIN_RADIUS_MM,
    project: bool = True,
) -> FloatArray:
    """Eq. 3.8 (``original``) or eq. 3.11 (``improved``), projected with eq. 3.9/3.10.

    Args:
        electrodes_norm: n x 19 normalized electrode values (negative under a press).
        exponents: One exponent n, or k of them.
        method: ``original`` (|e|^n of every electrode) or ``improved`` (negative e only).
        radius_mm: Skin radius of the projection.
        project: Project on the skin (default); else the raw weighted average.

    Returns:
        n x 3 contact points (mm) for a scalar exponent, k x n x 3 for k exponents; NaN rows for
        samples without an estimate (see ``undefined_mask``).
    """
    _check_method(method)
    scalar = np.ndim(exponents) == 0
    ns = _as_exponents(exponents)
    e = _as_electrodes(electrodes_norm)
    lr = log_ratios(e, method=method)
    undefined = undefined_mask(e, method=method)
    out = np.empty((ns.size, e.shape[0], 3))
    for k, sums in enumerate(iter_weighted_sums(lr, ns)):
        out[k] = _finish(sums, undefined, radius_mm, project)
    return out[0] if scalar else out


def contact_original(electrodes_norm: npt.ArrayLike, exponent: float = 2.0, *,
                     radius_mm: float = SKIN_RADIUS_MM) -> FloatArray:
    """Eq. 3.8 with eq. 3.9/3.10: ``sum |e_i|^n r_i / sum |e_i|^n`` projected on the skin."""
    return contact_points(electrodes_norm, float(exponent), method="original",
                          radius_mm=radius_mm)


def contact_improved(electrodes_norm: npt.ArrayLike, exponent: float = 1.1, *,
                     radius_mm: float = SKIN_RADIUS_MM) -> FloatArray:
    """Eq. 3.11 with eq. 3.9/3.10: eq. 3.8 over the negative electrodes only, projected."""
    return contact_points(electrodes_norm, float(exponent), method="improved",
                          radius_mm=radius_mm)


def iter_contact_sweep(
    electrodes_norm: npt.ArrayLike,
    exponents: npt.ArrayLike,
    *,
    radius_mm: float = SKIN_RADIUS_MM,
) -> Iterator[tuple[float, FloatArray, FloatArray]]:
    """Both estimates for each exponent (see ``iter_weighted_sums``).

    Yields:
        (n, original n x 3, improved n x 3), projected, NaN where undefined.
    """
    ns = _as_exponents(exponents)
    e = _as_electrodes(electrodes_norm)
    und_o = undefined_mask(e, method="original")
    und_i = undefined_mask(e, method="improved")
    it_o = iter_weighted_sums(log_ratios(e, method="original"), ns)
    it_i = iter_weighted_sums(log_ratios(e, method="improved"), ns)
    for n, s_o, s_i in zip(ns, it_o, it_i, strict=True):
        yield (float(n), _finish(s_o, und_o, radius_mm, True), _finish(s_i, und_i, radius_mm, True))
