"""The sensor model's pieces against hand-computed values, its stepper, and its file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, N_ELECTRODES
from biotac_calib.sim.sensor_model import (
    CHANNELS,
    POINT_TERMS,
    SensorModel,
    SensorModelStepper,
    dump_sensor_model,
    features,
    force_features,
    lag_coefficient,
    load_sensor_model,
    point_features,
)

KNOTS = np.array([0.0, 0.75, 1.5])


def _model(**changes: object) -> SensorModel:
    """A hand-made model: every electrode drops 100 counts per N, pdc rises 50 per N, the same
    everywhere on the skin (weights on the kernels' own terms only)."""
    n_feat = N_ELECTRODES * POINT_TERMS * KNOTS.size
    w = np.zeros((n_feat, CHANNELS))
    own = np.arange(N_ELECTRODES) * POINT_TERMS * KNOTS.size  # kernel weight x (F - 0)
    w[own, :N_ELECTRODES] = -100.0
    w[own, N_ELECTRODES] = 50.0
    fields: dict[str, object] = dict(
        sensor="ff", kernel_mm=2.5, force_knots_n=KNOTS, max_force_n=3.0, weights=w,
        electrode_fast_s=0.04, electrode_slow_s=0.4, creep_fraction=0.25, pdc_lag_s=0.01,
        gain_spread=(0.1, 0.05), noise=np.zeros(CHANNELS + 1),
        idle=np.concatenate([np.full(N_ELECTRODES, 2000.0), [1500.0, 2500.0]]),
        press_points_mm=ELECTRODE_SURFACE_MM[[16, 9]].copy(),
        source={"presses": 2, "recording": "probe.bag"})
    fields.update(changes)
    return SensorModel(**fields)  # type: ignore[arg-type]


def test_point_kernels_sum_to_one_and_their_offsets_vanish_at_their_centre() -> None:
    rng = np.random.default_rng(3)
    pts = ELECTRODE_SURFACE_MM[rng.integers(0, N_ELECTRODES, 40)] + rng.normal(0, 2, (40, 3))
    ph = point_features(pts, 2.5).reshape(40, N_ELECTRODES, POINT_TERMS)
    np.testing.assert_allclose(ph[:, :, 0].sum(axis=1), 1.0, rtol=0, atol=1e-12)
    at = point_features(ELECTRODE_SURFACE_MM[[4]], 2.5).reshape(N_ELECTRODES, POINT_TERMS)
    np.testing.assert_array_equal(at[4, 1:], 0.0)
    # the offset terms are the weight times (p - c) / kernel
    k = 7
    np.testing.assert_allclose(ph[:, k, 1:], ph[:, k, :1] * (pts - ELECTRODE_SURFACE_MM[k]) / 2.5)


def test_force_hinges_by_hand() -> None:
    got = force_features([-1.0, 0.0, 1.0, 2.0, 6.0], KNOTS, 5.0)
    want = np.array([[0, 0, 0], [0, 0, 0], [1, 0.25, 0], [2, 1.25, 0.5], [5, 4.25, 3.5]])
    np.testing.assert_allclose(got, want)
    f = features(ELECTRODE_SURFACE_MM[[0]], [1.0], 2.5, KNOTS, 5.0)
    assert f.shape == (1, N_ELECTRODES * POINT_TERMS * KNOTS.size)
    # point-major: the first kernel's weight times each hinge
    w0 = point_features(ELECTRODE_SURFACE_MM[[0]], 2.5)[0, 0]
    np.testing.assert_allclose(f[0, :3], w0 * np.array([1.0, 0.25, 0.0]))


def test_static_response_of_the_hand_made_model() -> None:
    m = _model()
    r = m.response(ELECTRODE_SURFACE_MM[[3, 16]], [1.2, 4.0])
    np.testing.assert_allclose(r[0, :N_ELECTRODES], -120.0)
    np.testing.assert_allclose(r[0, N_ELECTRODES], 60.0)
    # 4 N is beyond the probed 3 N: clipped, never extrapolated
    np.testing.assert_allclose(r[1, N_ELECTRODES], 150.0)


def test_stepper_follows_the_lags_exactly_without_noise() -> None:
    m = _model()
    st = SensorModelStepper(m, seed=1, dt_s=0.01)
    a_f, a_s, a_p = (lag_coefficient(0.01, t) for t in (0.04, 0.4, 0.01))
    assert a_f == pytest.approx(math.exp(-0.25))
    pdc, e0 = [], []
    for _ in range(300):
        s = st.step(1.0, ELECTRODE_SURFACE_MM[16], press_gain=1.2, pdc_press_gain=0.9)
        pdc.append(s.pdc)
        e0.append(int(s.electrodes[0]))
    j = np.arange(1, 301)
    want_pdc = 1500 + 45.0 * (1 - a_p**j)
    want_e = 2000 - 120.0 * (0.75 * (1 - a_f**j) + 0.25 * (1 - a_s**j))
    np.testing.assert_array_equal(pdc, np.clip(np.rint(want_pdc), 0, 4095))
    np.testing.assert_array_equal(e0, np.rint(want_e))
    # released: the creep decays with the slow lag (the hysteresis of the model)
    after = [int(st.step(0.0, ELECTRODE_SURFACE_MM[16]).electrodes[0]) for _ in range(20)]
    assert after[-1] < 2000 and after[-1] > after[0]


def test_stepper_noise_has_the_models_spread_and_is_seeded() -> None:
    m = _model(noise=np.concatenate([np.full(N_ELECTRODES, 2.0), [3.0, 0.5]]))
    a = [SensorModelStepper(m, seed=5).step(0.0, ELECTRODE_SURFACE_MM[0]) for _ in range(1)]
    st = SensorModelStepper(m, seed=5)
    samples = np.array([st.step(0.0, ELECTRODE_SURFACE_MM[0]).pdc for _ in range(4000)])
    assert np.std(samples) == pytest.approx(math.sqrt(9 + 1 / 12), rel=0.08)
    assert a[0].pdc == SensorModelStepper(m, seed=5).step(0.0, ELECTRODE_SURFACE_MM[0]).pdc


def test_the_file_holds_the_model(tmp_path: Path) -> None:
    m = _model()
    path = tmp_path / "sensor_model.yaml"
    path.write_text(dump_sensor_model(m), encoding="utf-8")
    back = load_sensor_model(path)
    np.testing.assert_array_equal(back.weights, m.weights)
    np.testing.assert_array_equal(back.idle, m.idle)
    assert (back.electrode_fast_s, back.creep_fraction, back.gain_spread) == (0.04, 0.25,
                                                                               (0.1, 0.05))
    assert dump_sensor_model(back) == path.read_text(encoding="utf-8")
    assert "pickle" not in path.read_text(encoding="utf-8")


@pytest.mark.parametrize(("edit", "message"), [
    (lambda t: t.replace("biotac-calib-sensor-model/1", "other/9"), "has format 'other/9'"),
    (lambda t: t.replace("creep_fraction: 0.25", "creep_fraction: 3"),
     "dynamics.creep_fraction must be a number in 0..1"),
    (lambda t: t.replace("kernel_mm: 2.5", "kernel_mm: .nan"), "kernel_mm must be a number"),
    (lambda t: t.replace("electrodes: 19\n", "electrodes: 24\n"), "is for 24 electrodes"),
    (lambda t: t.replace("max_force_n: 3.0\n", ""), "has no max_force_n"),
    (lambda t: "a: &x 1\nb: *x\n", "alias"),
])
def test_a_bad_file_is_one_line_naming_the_entry(tmp_path: Path, edit: object,
                                                  message: str) -> None:
    path = tmp_path / "m.yaml"
    path.write_text(edit(dump_sensor_model(_model())), encoding="utf-8")  # type: ignore[operator]
    before = path.read_bytes()
    with pytest.raises(CalibrationFileError) as exc:
        load_sensor_model(path)
    text = str(exc.value)
    assert message in text and "\n" not in text and str(path) in text
    assert path.read_bytes() == before


def test_a_missing_or_folder_model_says_how_to_make_one(tmp_path: Path) -> None:
    for p in (tmp_path / "none.yaml", tmp_path):
        with pytest.raises(CalibrationFileError, match="make one with fit-sensor-model"):
            load_sensor_model(p)
