"""The runtime estimators: one sample at a time equals the array functions on every sample of a
synthetic probe session (150 presses; sections fitted by fit_pdc, sweep_exponent and
fit_learned), for both kinds and both contact methods, the idw contact point to the bit at any
number of samples; models of other degrees; samples without an estimate; missing and malformed
sections; the idw estimate under another machine's float32 log and exp (docs/guarantees.md,
"Across machines")."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from builders import pdc_probe

from biotac_calib.calibration import Calibration
from biotac_calib.calibration.sections.learned_section import LearnedModel, learned_section, n_features
from biotac_calib.core.errors import CalibrationFileError, OptionError
from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM
from biotac_calib.estimators import ForceEstimator, IdwEstimator, LearnedEstimator
from biotac_calib.estimators.force_idw import estimated_contact, normal_force_idw
from biotac_calib.fit.exponent import sweep_exponent
from biotac_calib.fit.learned_ridge import fit_learned
from biotac_calib.fit.pdc_fit import fit_pdc, pdc_section
from biotac_calib.fit.probe_samples import ProbeSamples, probe_samples
from biotac_calib.groundtruth import load_rig
from biotac_calib.ingest import read_recording
from biotac_calib.jobs.sweep_exponent_job import contact_section
from biotac_calib.options import LearnedOptions

SINGLE_TOL = 1e-9
"""Single-sample path against the array path where both are float64 sums in another order (N
and mm): eq. 3.14 (measured 7e-16 N) and the learned models (2e-15 N, 2e-14 mm). Such a sum
of p terms is off by at most ~p x 1.1e-16 x the sum of the terms' sizes, on any CPU's BLAS:
below 1e-11 here. The idw contact point is not among them: it is the same float32 and float64
operations in the same order on both paths, and compared to the bit."""

OTHER_MACHINE_ULP = 8
"""How far another machine's float32 log or exp may be from this one's: each within 4 ulp of
the exact value (numpy's SIMD loops: 3.83 ulp log, 2.52 ulp exp; glibc's logf/expf under 1
ulp; ``tests/estimators/test_across_machines.py`` checks this machine's), so 8 ulp apart."""
FORCE_ACROSS_MACHINES_N = 1e-5
"""Eq. 3.14 on two machines, where the contact's three nearest electrodes are the same on both
(measured 6e-7 N on the probe session with simulated 8-ulp log and exp differences)."""


@pytest.fixture(scope="module")
def samples(tmp_path_factory: pytest.TempPathFactory) -> ProbeSamples:
    rec_path, rig_path, _ = pdc_probe(tmp_path_factory.getbasetemp())
    return probe_samples(read_recording([rec_path]), load_rig(rig_path), sensor_id="ff",
                         min_force_n=0.1)


@pytest.fixture(scope="module")
def sections(samples: ProbeSamples) -> dict[str, Any]:
    """A sensor's sections as the fit commands write them."""
    sweep = sweep_exponent(samples.electrodes, samples.contact_mm, samples.press_id,
                           radius_mm=samples.radius_mm)
    return {"contact": contact_section(sweep), "pdc": pdc_section(fit_pdc(samples)),
            "learned": learned_section(fit_learned(samples, LearnedOptions()))}


def _single(est: ForceEstimator, electrodes: np.ndarray, pdc: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    out = [est.estimate(electrodes[i], float(pdc[i])) for i in range(pdc.shape[0])]
    return np.array([f for f, _ in out]), np.array([c for _, c in out])


def _assert_single_equals_many(est: ForceEstimator, electrodes: np.ndarray, pdc: np.ndarray
                               ) -> None:
    force, contact = est.estimate_many(electrodes, pdc)
    f1, c1 = _single(est, electrodes, pdc)
    assert c1.shape == contact.shape == (pdc.shape[0], 3) and f1.shape == force.shape
    np.testing.assert_array_equal(np.isnan(f1), np.isnan(force))
    np.testing.assert_array_equal(np.isnan(c1), np.isnan(contact))
    np.testing.assert_allclose(f1, force, rtol=0, atol=SINGLE_TOL)
    if isinstance(est, IdwEstimator):
        np.testing.assert_array_equal(c1, contact)  # the same operations: the same bits
    else:
        np.testing.assert_allclose(c1, contact, rtol=0, atol=SINGLE_TOL)


def test_idw_is_evaluates_estimated_contact_force(samples: ProbeSamples,
                                                  sections: dict[str, Any]) -> None:
    """The idw kind builds ``evaluate``'s idw_estimated_contact figure: eq. 3.8/3.11 on the
    normalized electrodes, eq. 3.14 with the pdc section at that point."""
    est = ForceEstimator.from_calibration(sections, kind="idw")
    assert isinstance(est, IdwEstimator) and est.kind == "idw"
    force, contact = est.estimate_many(samples.electrodes, samples.pdc)
    ref_contact = estimated_contact(samples.electrodes, sections["contact"])
    np.testing.assert_array_equal(contact, ref_contact)
    np.testing.assert_array_equal(
        force, normal_force_idw(samples.pdc, ref_contact, sections["pdc"]))
    # a working estimate, not NaNs agreeing with NaNs
    ok = np.isfinite(force)
    assert ok.mean() > 0.95
    small = ok & (samples.normal_force_n < 1.5)
    assert np.median(np.abs(force[small] - samples.normal_force_n[small])) < 0.3


@pytest.mark.parametrize("method", ["winner", "original", "improved"])
def test_idw_single_sample_equals_the_array_path(samples: ProbeSamples,
                                                 sections: dict[str, Any], method: str) -> None:
    contact = dict(sections["contact"])
    if method != "winner":
        contact.update(method=method, exponent=contact["methods"][method]["exponent"])
    est = ForceEstimator.from_calibration({**sections, "contact": contact}, kind="idw")
    _assert_single_equals_many(est, samples.electrodes, samples.pdc)


LENGTHS = (1, 2, 3, 7, 8, 9, 15, 16, 17, 31, 32, 33, 64, 1000, 1001)
"""Numbers of samples around the SIMD widths (4, 8 and 16 float32 lanes) and their tails, and
one row (which a BLAS product takes through gemv, many rows through gemm)."""


@pytest.mark.parametrize("method", ["original", "improved"])
def test_idw_contact_is_the_same_bits_at_any_number_of_samples(
        samples: ProbeSamples, sections: dict[str, Any], method: str) -> None:
    """A sample's contact point alone, among 1001 or among all 25,000, at any offset: with
    the weighted sums as a BLAS product this failed on an AMD EPYC (7e-7 mm, one row against
    many) and passed on the machine the tolerance was measured on."""
    contact = {**sections["contact"], "method": method,
               "exponent": sections["contact"]["methods"][method]["exponent"]}
    est = ForceEstimator.from_calibration({**sections, "contact": contact}, kind="idw")
    assert isinstance(est, IdwEstimator)
    every = estimated_contact(samples.electrodes, contact)
    assert np.isfinite(every).all(axis=1).mean() > 0.95
    for k, length in enumerate(LENGTHS):
        start = (37 * k) % (len(samples) - length)  # any alignment within the SIMD blocks
        rows = slice(start, start + length)
        part = estimated_contact(samples.electrodes[rows], contact)
        np.testing.assert_array_equal(part, every[rows], err_msg=f"{length} samples")
        np.testing.assert_array_equal(est.estimate_many(samples.electrodes[rows],
                                                        samples.pdc[rows])[1], part)
        for i in range(start, start + min(length, 40)):
            np.testing.assert_array_equal(est.contact(samples.electrodes[i]), every[i],
                                          err_msg=f"sample {i} of {length}")


def _shift_ulps(x: np.ndarray, ulps: np.ndarray) -> np.ndarray:
    """``x`` (float32) moved by ``ulps`` units in the last place each, with the values every
    implementation gives exactly kept: log(1) = 0, exp(0) = 1, log(0) = -inf, exp(-inf) = 0."""
    out = x.copy()
    moves = np.isfinite(x) & (x != 0) & (x != 1)
    for step in range(1, int(np.abs(ulps).max()) + 1):
        out = np.where(moves & (ulps >= step), np.nextafter(out, np.float32(np.inf)), out)
        out = np.where(moves & (-ulps >= step), np.nextafter(out, np.float32(-np.inf)), out)
    return out


def _raw_average(electrodes: np.ndarray, contact: dict[str, Any],
                 rng: np.random.Generator | None = None) -> np.ndarray:
    """Eq. 3.8/3.11 before the projection, as ``contact.contact_points`` computes it, with
    another machine's float32 log and exp: each result up to ``OTHER_MACHINE_ULP`` ulp from this
    machine's, drawn by ``rng`` (without it, this machine's)."""
    from biotac_calib.estimators.contact_point import log_ratios, positions4, undefined_mask, weighted_sums

    def there(x: np.ndarray) -> np.ndarray:
        if rng is None:
            return x
        return _shift_ulps(x, rng.integers(-OTHER_MACHINE_ULP, OTHER_MACHINE_ULP + 1, x.shape))

    method = contact["method"]
    w = there(np.exp(there(log_ratios(electrodes, method=method))
                     * np.float32(contact["exponent"])))
    sums = weighted_sums(np.ascontiguousarray(w.T), positions4()).T.astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = sums[:, :3] / sums[:, 3:]
    c[undefined_mask(electrodes, method=method)] = np.nan
    return c


def contact_bound_mm(raw_average_mm: np.ndarray, radius_mm: float) -> np.ndarray:
    """How far one sample's contact point may move between two machines whose float32 log and
    exp are each within 4 ulp of the exact value (u = 2^-24), at one exponent n:

    - a weight w = exp(n L) moves by at most 16u w (two exps 8 ulp apart) plus w |n L| 18u (two
      logs 8 ulp = 16u |L| apart, and n L rounded), below 23u as w |n L| <= 1/e; the largest
      weight is exactly 1 on both (log 1 = 0, exp 0 = 1), so the weights sum to W >= 1;
    - the weighted average c then moves by sum_i |dw_i| |p_i - c| / W <= 19 x 23u x D, D = 18.9
      mm the widest pair of electrode centres (c lies in their hull): 4.9e-4 mm;
    - each machine's float32 sums (20 roundings) are within 20u of the exact ones relative to
      sum_i w_i |p_i|, so c within 20u (max |p| + |c|) <= 40u max |p| of its exact value, 14.5 mm
      the largest |p|: 3.5e-5 mm, twice for two machines;
    - the projection on the skin magnifies a move by at most max(1, R / rho), rho the average's
      distance from the x axis (the cylinder) or the centre (the sphere).

    Returns:
        The bound per sample (mm; NaN without an estimate): 5.6e-4 mm x max(1, R / rho).
    """
    from biotac_calib.core.geometry import ELECTRODE_POSITIONS_MM as P

    u = 2.0**-24
    widest = np.linalg.norm(P[:, None] - P[None], axis=2).max()
    raw = 19 * 23 * u * widest + 2 * 40 * u * np.linalg.norm(P, axis=1).max()
    c = raw_average_mm
    rho = np.where(c[:, 0] >= 0, np.linalg.norm(c, axis=1), np.hypot(c[:, 1], c[:, 2]))
    with np.errstate(invalid="ignore", divide="ignore"):  # an average on the axis: none
        magnified = np.where(rho > raw, np.maximum(1.0, radius_mm / (rho - raw)), np.inf)
    return raw * magnified + 1e-12  # + the float64 steps


@pytest.mark.parametrize("exponent", ["fitted", 0.3, 5.0])
@pytest.mark.parametrize("method", ["original", "improved"])
def test_idw_estimate_under_another_machines_log_and_exp(
        samples: ProbeSamples, sections: dict[str, Any], method: str, exponent: Any) -> None:
    """What another CPU (AVX-512, AVX2 or neither, or another numpy) changes: its float32 log
    and exp, a few ulp from these. The contact point stays within ``contact_bound_mm`` (below
    3e-3 mm on this session at these exponents; measured 7e-6 mm), and eq. 3.14 within
    ``FORCE_ACROSS_MACHINES_N`` wherever the three nearest electrodes stay the same."""
    from biotac_calib.core.geometry import project_to_surface
    from biotac_calib.estimators.force_idw import idw_neighbours

    n = sections["contact"]["methods"][method]["exponent"] if exponent == "fitted" else exponent
    contact = {**sections["contact"], "method": method, "exponent": n}
    radius = contact["radius_mm"]
    here = estimated_contact(samples.electrodes, contact)
    raw = _raw_average(samples.electrodes, contact)
    np.testing.assert_array_equal(project_to_surface(raw, radius), here)  # the real thing
    bound = contact_bound_mm(raw, radius)
    ok = np.isfinite(bound)
    assert ok.mean() > 0.95 and bound[ok].max() < 3e-3
    force_here = normal_force_idw(samples.pdc, here, sections["pdc"])
    near_here = np.sort(idw_neighbours(here)[0], axis=1)
    rng = np.random.default_rng(7)
    for _ in range(2):
        there = project_to_surface(_raw_average(samples.electrodes, contact, rng), radius)
        np.testing.assert_array_equal(np.isnan(there), np.isnan(here))
        moved = np.linalg.norm(there - here, axis=1)[ok]
        assert 0 < moved.max() < 1e-4 and np.all(moved <= bound[ok])
        same = np.all(np.sort(idw_neighbours(there)[0], axis=1) == near_here, axis=1) & ok
        assert same.sum() > 0.999 * ok.sum()
        force_there = normal_force_idw(samples.pdc, there, sections["pdc"])
        np.testing.assert_allclose(force_there[same], force_here[same], rtol=0,
                                   atol=FORCE_ACROSS_MACHINES_N)


def test_learned_single_sample_equals_the_array_path(samples: ProbeSamples,
                                                     sections: dict[str, Any]) -> None:
    est = ForceEstimator.from_calibration(sections, kind="learned")
    assert isinstance(est, LearnedEstimator) and est.kind == "learned"
    force, contact = est.estimate_many(samples.electrodes, samples.pdc)
    np.testing.assert_array_equal(force, est.model.predict_force(samples.electrodes, samples.pdc))
    np.testing.assert_array_equal(contact,
                                  est.model.predict_contact(samples.electrodes, samples.pdc))
    _assert_single_equals_many(est, samples.electrodes, samples.pdc)
    small = samples.normal_force_n < 1.5
    assert np.median(np.abs(force[small] - samples.normal_force_n[small])) < 0.2


def _random_model(degree: int, seed: int) -> LearnedModel:
    rng = np.random.default_rng(seed)
    p = n_features(degree)
    return LearnedModel(
        degree=degree, mean=rng.normal(0, 0.3, p), scale=rng.uniform(0.2, 2.0, p),
        alpha_force=0.1, coef_force=rng.normal(0, 0.2, p), intercept_force=0.4,
        alpha_contact=0.1, coef_contact=rng.normal(0, 1.0, (3, p)),
        intercept_contact=np.array([-4.0, 0.0, -5.0]), degree_force=1, degree_contact=degree)


@pytest.mark.parametrize("degree", [1, 2, 3, 4])
def test_learned_models_of_every_degree(samples: ProbeSamples, degree: int) -> None:
    """Models as the section holds them (through learned_section), coefficients drawn at
    random: every power block and the products' quadratic form of the single-sample path."""
    est = ForceEstimator.from_calibration({"learned": learned_section(_random_model(degree, 3))},
                                          kind="learned")
    rows = np.arange(0, len(samples), 7)
    electrodes = np.vstack([samples.electrodes[rows], np.zeros((1, 19))])  # and |e| = 0
    pdc = np.append(samples.pdc[rows], 0.0)
    _assert_single_equals_many(est, electrodes, pdc)
    force, _ = est.estimate_many(electrodes, pdc)
    assert np.any(force == 0.0) and np.any(force > 0.1)  # the clip at 0 was exercised


def _hand_sections(method: str = "improved") -> dict[str, Any]:
    return {"contact": {"method": method, "exponent": 1.3, "radius_mm": 7.0},
            "pdc": {"newtons_per_count": [0.01 * (i + 1) for i in range(19)],
                    "intercept_newton": [0.02] * 19, "linear_max_newton": 2.5}}


def test_samples_without_an_estimate_and_edge_cases() -> None:
    est = ForceEstimator.from_calibration(_hand_sections(), kind="idw")
    assert isinstance(est, IdwEstimator)
    rng = np.random.default_rng(0)
    e = np.vstack([
        np.zeros(19),                      # nothing pressed: no contact, no force
        np.abs(rng.normal(0, 30, 19)),     # only bulging electrodes: eq. 3.11 has none
        -np.eye(19)[16] * 80.0,            # one electrode (E17): the contact on its location
        rng.normal(0, 60, (5, 19)),
        np.where(np.arange(19) == 5, np.nan, -np.eye(19)[9] * 50.0),  # a NaN electrode
    ])
    pdc = np.array([10.0, 50.0, 100.0, 80.0, 300.0, -20.0, 0.0, float("nan"), 40.0])
    _assert_single_equals_many(est, e, pdc)
    force, contact = est.estimate(e[0], 10.0)
    assert math.isnan(force) and np.all(np.isnan(contact))
    assert np.all(np.isnan(est.estimate(e[1], 50.0)[1]))
    f17, c17 = est.estimate(e[2], 10.0)
    np.testing.assert_allclose(c17, ELECTRODE_SURFACE_MM[16], atol=1e-6)
    assert f17 == pytest.approx(0.17 * 10 + 0.02)  # E17's transfer alone (d_1 = 0)
    assert math.isnan(est.estimate(e[3], float("nan"))[0])
    # eq. 3.11 counts only pressed electrodes: a NaN one is not, eq. 3.8 has no estimate
    np.testing.assert_allclose(est.estimate(e[-1], 40.0)[1], ELECTRODE_SURFACE_MM[9], atol=1e-6)
    # a transfer clipped at linear_max_newton and at 0
    assert est.force_at(1e4, ELECTRODE_SURFACE_MM[3]) == 2.5
    assert est.force_at(-1e4, ELECTRODE_SURFACE_MM[3]) == 0.0
    # the original method: bulging electrodes count, all-zero still has no estimate
    orig = ForceEstimator.from_calibration(_hand_sections("original"), kind="idw")
    _assert_single_equals_many(orig, e, pdc)
    assert np.all(np.isfinite(orig.estimate(e[1], 50.0)[1]))
    assert np.all(np.isnan(orig.estimate(e[-1], 40.0)[1]))
    with pytest.raises(ValueError, match="19 values"):
        est.estimate(np.zeros(18), 1.0)


def test_missing_sections_name_the_command_that_writes_them(sections: dict[str, Any]) -> None:
    for kind, present, missing, writer in (
            ("idw", {"pdc": sections["pdc"]}, "contact", "sweep-exponent"),
            ("idw", {"contact": sections["contact"]}, "pdc", "fit-pdc"),
            ("learned", {"contact": sections["contact"], "pdc": sections["pdc"]}, "learned",
             "fit-learned")):
        with pytest.raises(CalibrationFileError) as info:
            ForceEstimator.from_calibration(present, kind=kind,  # type: ignore[arg-type]
                                            sensor_id="th")
        msg = str(info.value)
        assert f"no {missing} section for sensor th" in msg and f"biotac-calib {writer}" in msg
        assert "\n" not in msg
    cal = Calibration().with_section("ff", "pdc", sections["pdc"])
    with pytest.raises(CalibrationFileError, match="no contact section for sensor ff; write it "
                                                   "with biotac-calib sweep-exponent"):
        ForceEstimator.for_sensor(cal, "ff", kind="idw")
    cal = cal.with_section("ff", "contact", sections["contact"])
    assert isinstance(ForceEstimator.for_sensor(cal, "ff", kind="idw"), IdwEstimator)
    with pytest.raises(OptionError, match="`kind`"):
        ForceEstimator.from_calibration(sections, kind="eq314")  # type: ignore[arg-type]


def test_malformed_sections_are_refused(sections: dict[str, Any]) -> None:
    contact = {k: v for k, v in sections["contact"].items() if k != "exponent"}
    with pytest.raises(CalibrationFileError, match="exponent"):
        ForceEstimator.from_calibration({**sections, "contact": contact}, kind="idw")
    with pytest.raises(CalibrationFileError, match="exponent"):
        ForceEstimator.from_calibration(
            {**sections, "contact": {**sections["contact"], "exponent": -1.0}}, kind="idw")
    with pytest.raises(CalibrationFileError, match="newtons_per_count"):
        ForceEstimator.from_calibration(
            {**sections, "pdc": {**sections["pdc"], "newtons_per_count": [1.0] * 3}},
            kind="idw")
    with pytest.raises(CalibrationFileError, match="coef_force"):
        ForceEstimator.from_calibration(
            {"learned": {k: v for k, v in sections["learned"].items() if k != "coef_force"}},
            kind="learned")


def test_sections_through_a_calibration_file(tmp_path: Path, sections: dict[str, Any],
                                             samples: ProbeSamples) -> None:
    """Sections read back from calibration.yaml (9 significant digits): the estimator of the
    file estimates as the one of the sections it was written from, to those digits."""
    from biotac_calib.calibration import load_calibration, save_calibration

    cal = Calibration()
    for name, sec in sections.items():
        cal = cal.with_section("ff", name, sec)
    save_calibration(cal, tmp_path / "calibration.yaml", provenance={})
    loaded = load_calibration(tmp_path / "calibration.yaml")
    rows = np.arange(0, len(samples), 11)
    for kind in ("idw", "learned"):
        a = ForceEstimator.from_calibration(sections, kind=kind)
        b = ForceEstimator.for_sensor(loaded, "ff", kind=kind)
        fa, ca = a.estimate_many(samples.electrodes[rows], samples.pdc[rows])
        fb, cb = b.estimate_many(samples.electrodes[rows], samples.pdc[rows])
        np.testing.assert_allclose(fb, fa, atol=1e-6)
        np.testing.assert_allclose(cb, ca, atol=1e-5)
