"""The ``electrodes`` section (thesis 3.4.4): its keys, their checks, and the calibration it
describes (``ElectrodeCalibration``: per electrode a polynomial or a minimum, and the values
that replace e* in eq. 3.8/3.11; ``pipeline.electrode_stage`` applies it)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import CalibrationFileError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


N_ELECTRODES = 19


METHODS: tuple[str, ...] = ("absolute", "partial", "minimum")
"""Calibration methods of 3.4.4: absolute force, partial force (eq. 3.12), minimum (eq. 3.13)."""


POLYNOMIAL_METHODS: tuple[str, ...] = ("absolute", "partial")


MAX_DEGREE = 9


_KEYS = ("method", "degree", "min_samples", "calibrated", "samples", "residual", "domain",
         "coef", "minima")


@dataclass(frozen=True)
class ElectrodeCalibration:
    """One sensor's electrode calibration (19 electrodes).

    Attributes:
        method: ``absolute``, ``partial`` or ``minimum``.
        degree: Polynomial degree (kept for the minimum method too).
        min_samples: Fewest samples an electrode needed to be calibrated.
        calibrated: Which electrodes have a transfer function (or a minimum), 19.
        samples: Samples each electrode was fitted on (minimum: its negative samples), 19.
        residual_n: RMS residual of each fit (N); NaN for the minimum method and uncalibrated
            electrodes, 19.
        domain: Polynomial domain [lo, hi] of each electrode (counts), 19 x 2; NaN rows where
            uncalibrated or for the minimum method.
        coef: Polynomial coefficients in the window [-1, 1], 19 x (degree + 1); NaN likewise.
        minima: e_i,min (negative counts) for the minimum method, else NaN, 19.
    """

    method: str
    degree: int
    min_samples: int
    calibrated: BoolArray
    samples: IntArray
    residual_n: FloatArray
    domain: FloatArray
    coef: FloatArray
    minima: FloatArray

    @property
    def polynomial(self) -> bool:
        """Whether the method stores transfer functions (absolute, partial)."""
        return self.method in POLYNOMIAL_METHODS

    def transfer(self, i: int) -> np.polynomial.Polynomial | None:
        """The transfer function of electrode ``i`` (0-based), or None."""
        if not (self.polynomial and self.calibrated[i]):
            return None
        return np.polynomial.Polynomial(self.coef[i], domain=self.domain[i], window=[-1.0, 1.0])

    def factors(self) -> FloatArray:
        """Per electrode the factor of values the rule scales linearly: g_i (N per count) for
        bulges of the polynomial methods, 1/|e_min| for the minimum method; uncalibrated
        electrodes get the median of the calibrated ones (1 when none is calibrated)."""
        out = np.full(N_ELECTRODES, np.nan)
        for i in np.flatnonzero(self.calibrated):
            if self.polynomial:
                lo = float(self.domain[i, 0])
                p = self.transfer(int(i))
                assert p is not None
                g = max(float(p(lo)), 0.0) / abs(lo)
                out[i] = g if g > 0 else np.nan
            else:
                out[i] = 1.0 / abs(float(self.minima[i]))
        ok = np.isfinite(out)
        out[~ok] = float(np.median(out[ok])) if ok.any() else 1.0
        return out

    def values(self, electrodes_norm: npt.ArrayLike) -> FloatArray:
        """The calibrated values that replace e* in eq. 3.8/3.11 (see the module doc).

        Args:
            electrodes_norm: m x 19 (or 19) normalized electrodes.

        Returns:
            m x 19 (or 19) calibrated values, negative where the electrode is pressed.
        """
        e = np.asarray(electrodes_norm, dtype=np.float64)
        one = e.ndim == 1
        e2 = e[None, :] if one else e
        if e2.ndim != 2 or e2.shape[1] != N_ELECTRODES:
            raise ValueError(f"electrodes must be m x {N_ELECTRODES}, got shape {e.shape}")
        factor = self.factors()
        out = e2 * factor  # uncalibrated electrodes and bulges; pressed ones replaced below
        for i in np.flatnonzero(self.calibrated):
            x = e2[:, i]
            pressed = x < 0
            if self.polynomial:
                p = self.transfer(int(i))
                assert p is not None
                lo, hi = self.domain[i]
                force = p(np.clip(x[pressed], lo, hi))
                out[pressed, i] = -np.maximum(force, 0.0)
            else:
                out[pressed, i] = x[pressed] / abs(float(self.minima[i]))
        return out[0] if one else out


def _num(x: float) -> float | None:
    return None if not math.isfinite(float(x)) else float(x)


def section_of(cal: ElectrodeCalibration) -> dict[str, Any]:
    """The ``sensors.<id>.electrodes`` section (plain data; nulls where not calibrated)."""
    poly = cal.polynomial
    return {
        "method": cal.method,
        "degree": int(cal.degree),
        "min_samples": int(cal.min_samples),
        "calibrated": [bool(c) for c in cal.calibrated],
        "samples": [int(n) for n in cal.samples],
        "residual": [_num(r) if c else None for r, c in zip(cal.residual_n, cal.calibrated,
                                                            strict=True)] if poly else None,
        "domain": [[float(d[0]), float(d[1])] if c else None
                   for d, c in zip(cal.domain, cal.calibrated, strict=True)] if poly else None,
        "coef": [[float(v) for v in k] if c else None
                 for k, c in zip(cal.coef, cal.calibrated, strict=True)] if poly else None,
        "minima": None if poly else [float(m) if c else None
                                     for m, c in zip(cal.minima, cal.calibrated, strict=True)],
    }


def _is_num(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _list19(value: Any, key: str, where: str) -> list[Any]:
    if not isinstance(value, list) or len(value) != N_ELECTRODES:
        got = f"{len(value)} entries" if isinstance(value, list) else type(value).__name__
        raise CalibrationFileError(f"{where}.{key} must be a list of {N_ELECTRODES} entries "
                                   f"(one per electrode), not {got}")
    return value


def _int(value: Any, key: str, where: str, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low or (
            high is not None and value > high):
        span = f"{low}..{high}" if high is not None else f">= {low}"
        raise CalibrationFileError(f"{where}.{key} must be an integer {span}, not {value!r}")
    return value


def _numbers(value: Any, n: int, key: str, where: str) -> list[float]:
    if not isinstance(value, list) or len(value) != n or not all(_is_num(v) for v in value):
        raise CalibrationFileError(f"{where}.{key} must be {n} finite numbers, not {value!r}")
    return [float(v) for v in value]


def from_section(section: Any, *, where: str = "electrodes") -> ElectrodeCalibration:
    """Read and check an ``electrodes`` section.

    Raises:
        CalibrationFileError: A missing or bad key, named with ``where``.
    """
    if not isinstance(section, Mapping):
        raise CalibrationFileError(f"{where} must be a mapping with the keys {', '.join(_KEYS)}")
    missing = [k for k in _KEYS if k not in section]
    if missing:
        raise CalibrationFileError(f"{where}.{missing[0]} is missing (an electrodes section "
                                   f"has {', '.join(_KEYS)}); write it with fit-electrodes")
    method = section["method"]
    if method not in METHODS:
        raise CalibrationFileError(f"{where}.method must be one of {', '.join(METHODS)}, not "
                                   f"{method!r}")
    degree = _int(section["degree"], "degree", where, 1, MAX_DEGREE)
    min_samples = _int(section["min_samples"], "min_samples", where, 1)
    calibrated = _list19(section["calibrated"], "calibrated", where)
    if not all(isinstance(c, bool) for c in calibrated):
        raise CalibrationFileError(f"{where}.calibrated must hold true or false per electrode")
    samples = [_int(n, f"samples[{i}]", where, 0)
               for i, n in enumerate(_list19(section["samples"], "samples", where))]
    nan19, cal = np.full(N_ELECTRODES, np.nan), np.asarray(calibrated, dtype=bool)
    residual, minima = nan19.copy(), nan19.copy()
    domain = np.full((N_ELECTRODES, 2), np.nan)
    coef = np.full((N_ELECTRODES, degree + 1), np.nan)
    poly = method in POLYNOMIAL_METHODS
    unused = ("minima",) if poly else ("residual", "domain", "coef")
    for key in unused:
        v = section[key]
        if v is not None and not (isinstance(v, list) and all(x is None for x in v)):
            raise CalibrationFileError(f"{where}.{key} must be null for the {method} method")
    if poly:
        res = _list19(section["residual"], "residual", where)
        dom = _list19(section["domain"], "domain", where)
        cof = _list19(section["coef"], "coef", where)
        for i in np.flatnonzero(cal):
            if res[i] is not None:
                residual[i] = _numbers([res[i]], 1, f"residual[{i}]", where)[0]
            lo, hi = _numbers(dom[i], 2, f"domain[{i}]", where)
            if not lo < min(hi, 0.0):
                raise CalibrationFileError(f"{where}.domain[{i}] must have lo < hi and lo < 0 "
                                           f"(a pressed electrode is negative), not {dom[i]!r}")
            domain[i] = (lo, hi)
            coef[i] = _numbers(cof[i], degree + 1, f"coef[{i}]", where)
    else:
        mins = _list19(section["minima"], "minima", where)
        for i in np.flatnonzero(cal):
            m = _numbers([mins[i]], 1, f"minima[{i}]", where)[0]
            if m >= 0:
                raise CalibrationFileError(f"{where}.minima[{i}] must be negative (the "
                                           f"electrode's least normalized value), not {m:g}")
            minima[i] = m
    return ElectrodeCalibration(
        method=method, degree=degree, min_samples=min_samples, calibrated=cal,
        samples=np.asarray(samples, dtype=np.int64), residual_n=residual, domain=domain,
        coef=coef, minima=minima)


def check_electrodes_section(value: Any, *, where: str) -> None:
    """Validator of ``sensors.<id>.electrodes`` (``calibration.SECTION_CHECKS``).

    Raises:
        CalibrationFileError: Naming ``where`` and the bad key.
    """
    from_section(value, where=where)
