"""Physical units of the BioTac channels (thesis eq. 3.1-3.5), vectorized over numpy arrays."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]

PDC_KPA_PER_COUNT = 0.0365
"""Eq. 3.2: fluid pressure resolution, kPa per count."""
PAC_PA_PER_COUNT = 0.37
"""Eq. 3.3: dynamic pressure resolution, Pa per count."""
FULL_SCALE = 4095.0
"""12-bit ADC full scale."""


def electrode_impedance_ohm(counts: ArrayLike) -> FloatArray:
    """Eq. 3.1: electrode impedance Z = (4095 / E - 1) * 10 kOhm (inf at E = 0)."""
    e = np.asarray(counts, dtype=np.float64)
    with np.errstate(divide="ignore"):
        return (FULL_SCALE / e - 1.0) * 10_000.0


def pdc_kpa(counts: ArrayLike, offset: ArrayLike = 0.0) -> FloatArray:
    """Eq. 3.2: fluid pressure in kPa, (pdc - offset) * 0.0365."""
    return (np.asarray(counts, dtype=np.float64) - np.asarray(offset, np.float64)) * PDC_KPA_PER_COUNT


def pac_pa(counts: ArrayLike, offset: ArrayLike = 0.0) -> FloatArray:
    """Eq. 3.3: dynamic pressure in Pa, (pac - offset) * 0.37."""
    return (np.asarray(counts, dtype=np.float64) - np.asarray(offset, np.float64)) * PAC_PA_PER_COUNT


def _thermistor_log(counts: ArrayLike) -> FloatArray:
    x = np.asarray(counts, dtype=np.float64) / FULL_SCALE
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(np.log((155183.0 - 46555.0 * x) / x))


def tdc_celsius(counts: ArrayLike) -> FloatArray:
    """Eq. 3.4: thermistor temperature, 4025 / ln((155183 - 46555 x) / x) - 273.15, x = tdc/4095."""
    return 4025.0 / _thermistor_log(counts) - 273.15


def celsius_to_tdc(celsius: ArrayLike) -> FloatArray:
    """Inverse of eq. 3.4 (real-valued counts; round for a recording)."""
    t = np.asarray(celsius, dtype=np.float64) + 273.15
    q = np.exp(4025.0 / t)  # q = (155183 - 46555 x) / x
    return FULL_SCALE * 155183.0 / (q + 46555.0)


def tac_celsius_per_s(counts: ArrayLike) -> FloatArray:
    """Eq. 3.5: thermal flux, -41.07 / ln((155183 - 46555 x) / x), x = tac/4095."""
    return -41.07 / _thermistor_log(counts)
