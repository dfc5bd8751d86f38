"""Electrode calibration (thesis 3.4.4) on hand-made samples: eq. 3.12 and 3.13 worked out on
paper, a polynomial fit that recovers a known cubic, too few samples flagged, and the rule by
which calibrated values replace e* in eq. 3.11."""

from __future__ import annotations

import numpy as np
import pytest

from biotac_calib.core.errors import OptionError
from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM
from biotac_calib.estimators.contact_point import contact_improved, undefined_mask
from biotac_calib.fit.electrode_fit import (
    assign_electrodes,
    calibrated_values,
    electrode_minima,
    electrode_section,
    fit_electrodes,
    partial_forces,
)
from biotac_calib.fit.probe_samples import ProbeSamples


def _samples(e: np.ndarray, contact: np.ndarray, force: np.ndarray) -> ProbeSamples:
    m = e.shape[0]
    return ProbeSamples(sensor_id="ff", t_ns=np.arange(m, dtype=np.int64), electrodes=e,
                        pdc=np.zeros(m), contact_mm=contact, normal_force_n=force,
                        press_id=np.arange(m, dtype=np.int64) // 10, radius_mm=7.0)


def test_partial_force_eq_3_12_by_hand() -> None:
    e = np.zeros((3, 19))
    e[0, [0, 1, 2]] = [-30.0, -10.0, 25.0]  # E3 bulges: not part of the sum
    e[1, 5] = -4.0                           # one electrode dropped: it takes the whole force
    e[2, 7] = 12.0                           # nothing dropped: no partial force anywhere
    f = partial_forces(e, [2.0, 1.5, 3.0])
    # sample 0: F_1 = -30 * 2 / (-40) = 1.5 N, F_2 = -10 * 2 / (-40) = 0.5 N, F_3 = 0
    assert f[0, 0] == pytest.approx(1.5) and f[0, 1] == pytest.approx(0.5)
    assert f[0, 2] == 0.0 and f[0].sum() == pytest.approx(2.0)
    assert f[1, 5] == pytest.approx(1.5) and f[1].sum() == pytest.approx(1.5)
    assert np.all(f[2] == 0.0)


def test_minimum_eq_3_13_by_hand() -> None:
    e = np.zeros((60, 19))
    e[:, :] = -1.0                      # every electrode negative in all 60 samples
    e[10, 0], e[20, 1] = -200.0, -50.0  # their minima
    e[:, 18] = 5.0                      # E19 never drops: flagged
    fit = electrode_minima(e, min_samples=50)
    assert fit.method == "minimum"
    assert fit.minima[0] == -200.0 and fit.minima[1] == -50.0
    assert not fit.calibrated[18] and np.isnan(fit.minima[18]) and fit.samples[18] == 0
    assert fit.samples[0] == 60
    x = np.zeros((1, 19))
    x[0, :3] = [-100.0, -50.0, 20.0]
    v = calibrated_values(x, electrode_section(fit))
    # e / |e_min|: -100 / 200 = -0.5, -50 / 50 = -1, bulge 20 / |e_min(E3)| = 20 / 1
    assert v[0, 0] == pytest.approx(-0.5) and v[0, 1] == pytest.approx(-1.0)
    assert v[0, 2] == pytest.approx(20.0)
    # E19 uncalibrated: scaled by the median 1/|e_min| of the others (1 here), sign kept
    assert v[0, 18] == 0.0
    assert calibrated_values(np.full((1, 19), -2.0), electrode_section(fit))[0, 18] == (
        pytest.approx(-2.0))


def _at_electrode(i: int, m: int, rng: np.random.Generator) -> np.ndarray:
    """m contacts within 0.5 mm of electrode i on the skin."""
    return ELECTRODE_SURFACE_MM[i] + rng.normal(0, 0.2, (m, 3))


def test_polynomial_fit_recovers_a_known_cubic() -> None:
    rng = np.random.default_rng(0)
    m = 400
    contact = np.concatenate([_at_electrode(i, m, rng) for i in range(19)])
    assert np.array_equal(assign_electrodes(contact), np.repeat(np.arange(19), m))
    e = rng.normal(0, 5, (19 * m, 19))
    x = -rng.uniform(5, 600, 19 * m)
    own = np.repeat(np.arange(19), m)
    e[np.arange(19 * m), own] = x
    # F = 0.2 + 4e-3 |x| + 3e-6 x^2 - 1e-9 x^3, the same for every electrode
    cubic = np.polynomial.Polynomial([0.2, -4e-3, 3e-6, -1e-9])
    fit = fit_electrodes(_samples(e, contact, cubic(x)), method="absolute")
    assert fit.calibrated.all() and np.all(fit.samples == m)
    assert np.all(fit.residual_n < 1e-9)
    for i in range(19):
        p = fit.transfer(i)
        assert p is not None
        assert np.allclose(p.convert().coef, cubic.coef, rtol=1e-6, atol=1e-12)
        assert p.window.tolist() == [-1.0, 1.0]
        assert fit.domain[i, 0] == pytest.approx(x[own == i].min())
    sec = electrode_section(fit)
    assert sec["method"] == "absolute" and sec["degree"] == 3 and sec["minima"] is None
    assert len(sec["coef"][0]) == 4


def test_too_few_samples_are_flagged_not_fitted() -> None:
    rng = np.random.default_rng(1)
    counts = [60] * 18 + [7]  # E19 pressed only 7 times
    contact = np.concatenate([_at_electrode(i, n, rng) for i, n in enumerate(counts)])
    own = np.repeat(np.arange(19), counts)
    e = np.zeros((own.size, 19))
    x = -rng.uniform(10, 300, own.size)
    e[np.arange(own.size), own] = x
    fit = fit_electrodes(_samples(e, contact, 0.01 * -x), method="partial", min_samples=50)
    assert fit.calibrated[:18].all() and not fit.calibrated[18]
    assert fit.samples[18] == 7
    assert np.isnan(fit.coef[18]).all() and np.isnan(fit.residual_n[18])
    sec = electrode_section(fit)
    assert sec["calibrated"][18] is False and sec["samples"][18] == 7
    assert sec["coef"][18] is None and sec["domain"][18] is None and sec["residual"][18] is None
    with pytest.raises(OptionError, match="`min_samples`"):
        fit_electrodes(_samples(e, contact, -x), method="absolute", min_samples=3)
    with pytest.raises(OptionError, match="`method`"):
        fit_electrodes(_samples(e, contact, -x), method="cubic")


def test_calibrated_values_keep_eq_3_11_meaningful() -> None:
    rng = np.random.default_rng(2)
    m = 100
    contact = np.concatenate([_at_electrode(i, m, rng) for i in range(19)])
    own = np.repeat(np.arange(19), m)
    e = np.zeros((19 * m, 19))
    x = -rng.uniform(10, 500, 19 * m)
    e[np.arange(19 * m), own] = x
    gain = np.linspace(0.002, 0.02, 19)  # N per count, a different one per electrode
    fit = fit_electrodes(_samples(e, contact, gain[own] * -x), method="absolute")
    sec = electrode_section(fit)
    lo = fit.domain[:, 0]
    probe = np.zeros((4, 19))
    probe[0, :3] = [-100.0, -100.0, 30.0]   # pressed, pressed, bulging
    probe[1, 0] = -5000.0                    # beyond the fitted domain: clamped to lo
    probe[2, 0] = 1.0                        # nothing pressed
    probe[3, 5] = -100.0
    v = calibrated_values(probe, sec)
    assert v[0, 0] == pytest.approx(-0.2) and v[0, 1] == pytest.approx(-0.3)  # -f_i(e)
    assert v[0, 2] == pytest.approx(30.0 * gain[2], rel=1e-6)  # bulge * f(lo) / |lo|
    assert v[1, 0] == pytest.approx(-gain[0] * -lo[0])
    # eq. 3.11 still reads the pressed electrodes (negative), and only them
    assert list(undefined_mask(v, method="improved")) == [False, False, True, False]
    assert np.allclose(contact_improved(v[3:], 1.0)[0], ELECTRODE_SURFACE_MM[5], atol=1e-9)
    # with the gains equalized, two electrodes pressed equally hard in counts now weigh by
    # their force: E2 (0.3 N) pulls the estimate more than E1 (0.2 N)
    c = contact_improved(v[:1], 1.0)[0]
    d1, d2 = (np.linalg.norm(c - ELECTRODE_SURFACE_MM[k]) for k in (0, 1))
    assert d2 < d1
