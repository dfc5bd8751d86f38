"""The stepped forward model against the batch one: the same counts with the noise off (a
press, a release, a slide, thermal coupling, two grasp scenarios), the same noise laws with it
on, pac bursts where the batch puts them, determinism, unplugged fingers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from biotac_calib.core.geometry import project_to_surface
from biotac_calib.sim import model
from biotac_calib.sim.grasp_scenario import build_grasp
from biotac_calib.sim.model import (
    DEFAULT_CONSTANTS,
    N_PAC,
    UNPLUGGED_PDC,
    UNPLUGGED_TAC,
    ContactTrack,
    ModelConstants,
    SensorParams,
    sample_hand,
    sample_sensor,
    simulate_sensor,
)
from biotac_calib.sim.sensor_stream import NOISE_BLOCK, SensorStepper

QUIET = dataclasses.replace(DEFAULT_CONSTANTS, noise_electrode=0.0, noise_pdc=0.0, noise_tdc=0.0,
                            noise_tac=0.0, noise_pac=0.0)
"""Every noise constant 0 (bursts and sliding noise stay: they are not white noise)."""
SILENT_PAC = dataclasses.replace(QUIET, burst_counts=0.0, slide_counts_per_n_mm_s=0.0)
FLOAT_TOL = {"electrodes": 1e-8, "pdc": 1e-8, "tdc": 1e-9, "tac": 1e-8, "pac": 1e-6}
"""Largest stepped-vs-batch difference of the values before rounding (counts). Measured on the
tracks below: electrodes 2.5e-9 an hour after power-on (1e-10 within minutes: the batch's
period t[1] - t[0] carries the rounding of t, ~t 1e-16 / dt relative), pdc 1.4e-10, tdc_true
5e-12, tac 5e-10 (98 x tdc's), pac 8e-8 (the batch interpolates pdc at 2 kHz between those t)."""
RATE = 100.0


def _batch_floats(params: SensorParams, t: np.ndarray, track: ContactTrack | None,
                  constants: ModelConstants, monkeypatch: pytest.MonkeyPatch
                  ) -> model.SensorCounts:
    """``simulate_sensor`` with its rounding taken out: the values it quantizes."""
    with monkeypatch.context() as m:
        m.setattr(model, "_quantize", lambda x: np.asarray(x, dtype=np.float64))
        return simulate_sensor(params, t, track, seed=1, constants=constants)


def _quantize(x: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(x), 0, 4095)


def _step_all(params: SensorParams, t0: float, track: ContactTrack, *, seed: int = 1,
              constants: ModelConstants = DEFAULT_CONSTANTS
              ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Every sample of a stepped run over ``track``: the counts and the noise-free values."""
    n = track.force_n.shape[0]
    st = SensorStepper(params, seed=seed, t0_s=t0, constants=constants)
    out: dict[str, list[object]] = {k: [] for k in ("electrodes", "pdc", "tdc", "tac", "pac",
                                                    "celsius", "tdc_true")}
    free = np.empty((n, 19 + 3 + N_PAC))
    for i in range(n):
        s = st.step(track.force_n[i], track.point_mm[i], press_gain=track.press_gain[i],
                    pdc_press_gain=track.pdc_press_gain[i], object_c=track.object_c[i],
                    coupling_per_s=track.coupling_per_s[i], slide_mm_s=track.slide_mm_s[i])
        for k in out:
            out[k].append(getattr(s, k))
        free[i] = st.noise_free
    assert st.samples == n and st.t_s == pytest.approx(t0 + n / RATE)
    return {k: np.asarray(v) for k, v in out.items()}, free


def _track(n: int, force: np.ndarray, point: np.ndarray, *, gain: float = 1.0,
           slide: np.ndarray | None = None, object_c: float = 25.0, coupling: float = 0.0
           ) -> ContactTrack:
    return ContactTrack(
        force_n=force, point_mm=np.broadcast_to(point, (n, 3)).copy(),
        press_gain=np.full(n, gain), pdc_press_gain=np.full(n, 0.97),
        slide_mm_s=np.zeros(n) if slide is None else slide, object_c=np.full(n, object_c),
        coupling_per_s=np.full(n, coupling))


def _tracks(params: SensorParams) -> dict[str, tuple[float, ContactTrack]]:
    """(t0, track) of a press and release, a slide, a cold start with a cold object held, a
    start in the middle of a press, an idle warm-up."""
    i = np.arange(600)
    press = np.clip(np.minimum(i - 100, 400 - i) / 60.0, 0, 1) * 3.0  # ramp, hold, release
    centre = params.electrode_centre_mm[16]
    slide_n = 500
    k = np.arange(slide_n)
    moving = np.clip((k - 150) / 100.0, 0, 1)[:, None] * np.array([2.5, 0.0, 0.0])
    points = project_to_surface(params.electrode_centre_mm[9] + moving)
    slide = _track(slide_n, np.where((k > 50) & (k < 420), 1.2, 0.0), points[0], gain=1.1,
                   slide=np.where((k > 150) & (k < 250), 25.0, 0.0))
    slide = dataclasses.replace(slide, point_mm=points)
    cold_n = 3000
    held = np.where((np.arange(cold_n) > 200) & (np.arange(cold_n) < 2500), 2.0, 0.0)
    return {
        "press and release": (3600.0, _track(600, press, centre, gain=0.8)),
        "slide": (1800.0, slide),
        "cold object held": (5.0, _track(cold_n, held, params.electrode_centre_mm[3],
                                         object_c=12.0, coupling=1.0 / 60.0)),
        "starts pressed": (900.0, _track(300, np.where(i[:300] < 150, 1.5, 0.0), centre)),
        "idle": (0.0, ContactTrack.idle(500)),
    }


def _assert_same_counts(name: str, stepped: np.ndarray, batch_float: np.ndarray,
                        tol: float) -> None:
    """Equal counts, except by 1 where the batch's value is within ``tol`` of a rounding
    boundary (x.5), which a difference of ``tol`` may round either way."""
    diff = np.abs(stepped.astype(np.float64) - _quantize(batch_float))
    edge = np.abs(np.abs(batch_float - np.floor(batch_float)) - 0.5) <= tol
    assert np.all(diff <= 1), name
    assert not np.any((diff == 1) & ~edge), name


@pytest.mark.parametrize("case", ["press and release", "slide", "cold object held",
                                  "starts pressed", "idle"])
def test_noise_off_gives_the_batch_counts(case: str, monkeypatch: pytest.MonkeyPatch) -> None:
    params = sample_sensor("ff", 0, 4)
    t0, track = _tracks(params)[case]
    n = track.force_n.shape[0]
    t = t0 + np.arange(n) / RATE
    counts, free = _step_all(params, t0, track, constants=QUIET)
    ref = _batch_floats(params, t, track, QUIET, monkeypatch)
    refq = simulate_sensor(params, t, track, seed=1, constants=QUIET)
    np.testing.assert_allclose(counts["celsius"], ref.celsius, rtol=0, atol=1e-12)
    np.testing.assert_allclose(counts["tdc_true"], ref.tdc_true, rtol=0, atol=FLOAT_TOL["tdc"])
    for name, col in (("electrodes", slice(0, 19)), ("pdc", 19), ("tdc", 20), ("tac", 21)):
        batch = getattr(ref, name) if name != "tdc" else ref.tdc_true
        np.testing.assert_allclose(free[:, col], batch, rtol=0, atol=FLOAT_TOL[name], err_msg=name)
        _assert_same_counts(name, counts[name], batch, FLOAT_TOL[name])
        # and the batch's own counts, where no value sits on a boundary
        edge = np.abs(np.abs(batch - np.floor(batch)) - 0.5) <= FLOAT_TOL[name]
        np.testing.assert_array_equal(np.where(edge, 0, counts[name]),
                                      np.where(edge, 0, getattr(refq, name)), err_msg=name)
    if case != "idle":  # the contact moved the signals: the comparison was not idle vs idle
        assert np.ptp(counts["pdc"]) > 50 and np.ptp(counts["electrodes"], axis=0).max() > 30
    if case == "cold object held":  # the object cooled the thermistor, tac saw it
        assert counts["celsius"][2499] < counts["celsius"][200] - 0.5
        assert counts["tac"][210:2400].mean() < params.tac_offset - 1


def test_pac_without_bursts_and_sliding_is_the_batch_pac(monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    params = sample_sensor("th", 4, 9)
    for t0, track in _tracks(params).values():
        n = track.force_n.shape[0]
        _, free = _step_all(params, t0, track, constants=SILENT_PAC)
        ref = _batch_floats(params, t0 + np.arange(n) / RATE, track, SILENT_PAC, monkeypatch)
        np.testing.assert_allclose(free[:, 22:], ref.pac, rtol=0, atol=FLOAT_TOL["pac"])


def test_grasp_scenario_tracks_give_the_batch_counts(monkeypatch: pytest.MonkeyPatch) -> None:
    """The scenario's own times (on_before_s + j / rate): the batch takes its period from
    them, the stepper from dt_s."""
    syn = build_grasp(grasps=3, seed=6, on_before_s=1200.0)
    hand = sample_hand(6)
    t = 1200.0 + np.arange(len(syn.stamps_ns)) / RATE
    for s in ("ff", "th"):
        track = syn.contacts[s]
        counts, free = _step_all(hand[s], 1200.0, track, constants=SILENT_PAC)
        ref = _batch_floats(hand[s], t, track, SILENT_PAC, monkeypatch)
        for name, col in (("electrodes", slice(0, 19)), ("pdc", 19), ("tac", 21)):
            np.testing.assert_allclose(free[:, col], getattr(ref, name), rtol=0,
                                       atol=FLOAT_TOL[name])
            _assert_same_counts(name, counts[name], getattr(ref, name), FLOAT_TOL[name])
        np.testing.assert_allclose(free[:, 22:], ref.pac, rtol=0, atol=FLOAT_TOL["pac"])
        assert np.any(track.slide_mm_s > 0) and counts["pdc"].max() - counts["pdc"].min() > 100


def test_bursts_ring_where_the_batch_rings(monkeypatch: pytest.MonkeyPatch) -> None:
    """Noise off, bursts on: the stepped pac differs from the burst-free batch pac exactly in
    the 2 kHz samples after each make and break of contact (from the middle of that message)."""
    params = sample_sensor("ff", 0, 2)
    t0, track = _tracks(params)["press and release"]
    n = track.force_n.shape[0]
    _, free = _step_all(params, t0, track, constants=dataclasses.replace(
        QUIET, slide_counts_per_n_mm_s=0.0))
    ref = _batch_floats(params, t0 + np.arange(n) / RATE, track, SILENT_PAC, monkeypatch)
    with_bursts = _batch_floats(params, t0 + np.arange(n) / RATE, track,
                                dataclasses.replace(QUIET, slide_counts_per_n_mm_s=0.0),
                                monkeypatch)
    touching = track.force_n > DEFAULT_CONSTANTS.contact_threshold_n
    edges = np.flatnonzero(np.diff(touching.astype(int))) + 1
    assert edges.size == 2
    width = int(np.ceil(6 * DEFAULT_CONSTANTS.burst_decay_s / (1 / RATE / N_PAC)))
    ringing = np.zeros(n * N_PAC, bool)
    for e in edges:
        ringing[e * N_PAC + N_PAC // 2: e * N_PAC + N_PAC // 2 + width] = True
    for pac in (free[:, 22:].ravel(), with_bursts.pac.ravel()):
        burst = np.abs(pac - ref.pac.ravel())
        assert np.all(burst[~ringing] < FLOAT_TOL["pac"])
        for e in edges:
            window = burst[e * N_PAC + N_PAC // 2: e * N_PAC + N_PAC // 2 + 40]
            assert window.max() > 5.0  # ~120 counts, exp(N(0, 0.4)) spread


def _residual_std(counts: np.ndarray, free: np.ndarray) -> float:
    return float(np.std(counts.astype(np.float64) - free))


def test_noise_has_the_batch_laws(monkeypatch: pytest.MonkeyPatch) -> None:
    """Residuals (counts minus the noise-free values) of a held press with a slide: the same std
    per channel as the batch's (white noise, rounding, sliding noise on pac)."""
    params = sample_sensor("mf", 1, 3)
    n = 6 * NOISE_BLOCK + 17
    slide = np.full(n, 8.0)
    track = _track(n, np.full(n, 1.5), params.electrode_centre_mm[6], slide=slide)
    t0 = 3000.0
    t = t0 + np.arange(n) / RATE
    counts, free = _step_all(params, t0, track, seed=11)
    batch = simulate_sensor(params, t, track, seed=11)
    exact = _batch_floats(params, t, track, SILENT_PAC, monkeypatch)
    pac_std = np.hypot(DEFAULT_CONSTANTS.noise_pac, 6.0 * 1.5 * 8.0)
    for name, col, expected in (
            ("electrodes", slice(0, 19), DEFAULT_CONSTANTS.noise_electrode),
            ("pdc", 19, DEFAULT_CONSTANTS.noise_pdc), ("tdc", 20, DEFAULT_CONSTANTS.noise_tdc),
            ("tac", 21, DEFAULT_CONSTANTS.noise_tac), ("pac", slice(22, None), pac_std)):
        stepped = _residual_std(counts[name], free[:, col])
        ref = exact.tdc_true if name == "tdc" else getattr(exact, name)
        batched = _residual_std(getattr(batch, name), ref)
        assert stepped == pytest.approx(batched, rel=0.05), name
        # white noise plus rounding (variance 1/12)
        assert stepped == pytest.approx(np.sqrt(expected**2 + 1 / 12), rel=0.05), name
        r = counts[name].astype(np.float64) - free[:, col]
        lag1 = np.corrcoef(r[:-1].ravel(), r[1:].ravel())[0, 1]
        assert abs(lag1) < 0.05, name


def test_a_seed_gives_the_same_run_and_another_seed_another() -> None:
    params = sample_sensor("ff", 0, 5)
    t0, track = _tracks(params)["slide"]
    a, _ = _step_all(params, t0, track, seed=3)
    b, _ = _step_all(params, t0, track, seed=3)
    c, _ = _step_all(params, t0, track, seed=4)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    assert not np.array_equal(a["electrodes"], c["electrodes"])
    assert not np.array_equal(a["pac"], c["pac"])
    np.testing.assert_array_equal(a["celsius"], c["celsius"])  # the truth has no noise


def test_unplugged_and_bad_times() -> None:
    params = dataclasses.replace(sample_sensor("lf", 3, 1), unplugged=True)
    st = SensorStepper(params, seed=0, t0_s=10.0)
    s = st.step(2.0, np.zeros(3))
    ref = model.unplugged_counts(1)
    assert (s.pdc, s.tac, s.tdc) == (UNPLUGGED_PDC, UNPLUGGED_TAC, 0)
    np.testing.assert_array_equal(s.electrodes, ref.electrodes[0])
    np.testing.assert_array_equal(s.pac, ref.pac[0])
    assert np.isnan(s.celsius) and st.samples == 1
    for kwargs in ({"t0_s": -1.0}, {"t0_s": float("nan")}, {"t0_s": 0.0, "dt_s": 0.0}):
        with pytest.raises(ValueError, match="t0_s|dt_s"):
            SensorStepper(params, seed=0, **kwargs)  # type: ignore[arg-type]
