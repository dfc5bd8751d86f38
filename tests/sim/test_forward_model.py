"""Forward model invariants: contact response, pdc, temperature, pac, noise, seeds."""

from __future__ import annotations

import numpy as np
import pytest

from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, REGIONS
from biotac_calib.core.units import tdc_celsius
from biotac_calib.ingest import FINGERS
from biotac_calib.sim.model import (
    DEFAULT_CONSTANTS,
    UNPLUGGED_PDC,
    UNPLUGGED_TAC,
    ContactTrack,
    SensorParams,
    electrode_pattern,
    pdc_gain_at,
    sample_hand,
    sample_sensor,
    simulate_sensor,
    temperature_celsius,
)

RATE = 100.0


def _press_track(n: int, force: np.ndarray, point_mm: np.ndarray, *, gain: float = 1.0,
                 object_c: float = 25.0, coupling: float = 0.0) -> ContactTrack:
    return ContactTrack(
        force_n=force, point_mm=np.broadcast_to(point_mm, (n, 3)).copy(),
        press_gain=np.full(n, gain), pdc_press_gain=np.ones(n), slide_mm_s=np.zeros(n),
        object_c=np.full(n, object_c), coupling_per_s=np.full(n, coupling))


@pytest.fixture(scope="module")
def params() -> SensorParams:
    # warm sensor: start at equilibrium so only the contact changes the signals
    p = sample_sensor("ff", 0, 7)
    return p


def test_press_drops_electrodes_under_contact_and_bulges_the_rest(params: SensorParams) -> None:
    n = 300
    t = 3600.0 + np.arange(n) / RATE
    target = 16  # E17, pad centre
    point = params.electrode_centre_mm[target]
    force = np.where((np.arange(n) >= 100) & (np.arange(n) < 250), 2.0, 0.0)
    idle = simulate_sensor(params, t, None, seed=1)
    pressed = simulate_sensor(params, t, _press_track(n, force, point), seed=1)
    delta = pressed.electrodes.astype(float) - idle.electrodes  # same seed: same noise
    held = delta[200:250].mean(axis=0)
    d = np.linalg.norm(params.electrode_centre_mm - point, axis=1)
    assert held[target] == held.min() and held[target] < -300
    # hand-computed: pattern at the sensitive centre = -drop, times sat(2 N) and sensitivity
    sat = 1 - np.exp(-2.0 / DEFAULT_CONSTANTS.force_scale_n)
    assert held[target] == pytest.approx(
        -DEFAULT_CONSTANTS.drop_counts * sat * params.sensitivity[target], rel=0.02, abs=2)
    far = d > 10.0
    assert far.sum() >= 5 and np.all(held[far] > 0)
    assert abs(held.min()) > held.max()
    # before the press nothing differs; pdc rises under the press
    assert np.all(delta[:100] == 0)
    assert pressed.pdc[200:250].mean() - idle.pdc[200:250].mean() > 100


def test_electrode_response_saturates_varies_per_press_and_lags(params: SensorParams) -> None:
    n = 400
    t = 3600.0 + np.arange(n) / RATE
    point = params.electrode_centre_mm[9]
    on = (np.arange(n) >= 50) & (np.arange(n) < 200)
    idle = simulate_sensor(params, t, None, seed=2).electrodes[:, 9].astype(float)

    def held(f: float, gain: float = 1.0) -> float:
        c = simulate_sensor(params, t, _press_track(n, np.where(on, f, 0.0), point, gain=gain),
                            seed=2)
        return float((c.electrodes[150:200, 9] - idle[150:200]).mean())

    r1, r2, r4 = held(1.0), held(2.0), held(4.0)
    assert r1 < 0 and r4 < r2 < r1
    assert r4 / r2 < 1.5 < 2.0  # saturating: doubling the force far less than doubles the drop
    assert held(2.0, gain=1.3) == pytest.approx(1.3 * r2, rel=0.02)
    # lag: 40 ms after release the drop is not gone; 2 s later it is (< 2 counts)
    c = simulate_sensor(params, t, _press_track(n, np.where(on, 2.0, 0.0), point), seed=2)
    after = c.electrodes[:, 9].astype(float) - idle
    assert after[204] < 0.3 * r2
    assert abs(after[399]) < 2
    # the rise lags too: 20 ms into the press the response is below half of the held value
    assert after[52] > 0.5 * r2


def test_pdc_linear_to_about_2n_then_saturates(params: SensorParams) -> None:
    n = 1000
    t = 3600.0 + np.arange(n) / RATE
    ramp = np.linspace(0.0, 5.0, n)
    point = ELECTRODE_SURFACE_MM[17]  # E18, pad centre
    idle = simulate_sensor(params, t, None, seed=3)
    c = simulate_sensor(params, t, _press_track(n, ramp, point), seed=3)
    dp = c.pdc.astype(float) - idle.pdc
    gain = pdc_gain_at(point, params.pdc_gain_nodes, DEFAULT_CONSTANTS.pdc_kernel_mm)[0]
    low = (ramp > 0.2) & (ramp < 1.5)
    high = ramp > 2.6
    slope_low = np.polyfit(ramp[low], dp[low], 1)[0]
    slope_high = np.polyfit(ramp[high], dp[high], 1)[0]
    assert slope_low == pytest.approx(gain, rel=0.03)
    assert abs(slope_high) < 0.05 * slope_low
    assert dp[high].mean() == pytest.approx(gain * DEFAULT_CONSTANTS.pdc_saturation_n, rel=0.03)


def test_pdc_gain_lower_on_fingertip_and_sides() -> None:
    for seed in range(5):
        p = sample_sensor("ff", 0, seed)
        g = pdc_gain_at(ELECTRODE_SURFACE_MM, p.pdc_gain_nodes, DEFAULT_CONSTANTS.pdc_kernel_mm)
        region = {name: g[[e - 1 for e in members]].mean() for name, members in REGIONS.items()}
        for weak in ("fingertip", "fingertip_side", "finger_side"):
            assert region[weak] < region["pad_centre"]
            assert region[weak] < region["centre_side"]


def test_cold_start_temperature_curve() -> None:
    p = sample_sensor("mf", 1, 4)
    t = np.arange(0, 45 * 60 * RATE) / RATE
    c = simulate_sensor(p, t, None, seed=5)
    # hand-computed first-order warm-up
    assert c.celsius[0] == pytest.approx(p.start_c, abs=1e-9)
    k = round(p.warmup_tau_s * RATE)
    assert c.celsius[k] == pytest.approx(p.end_c + (p.start_c - p.end_c) * np.exp(-k / RATE
                                                                               / p.warmup_tau_s))
    assert np.all(np.diff(c.celsius) > 0)
    assert 33 < c.celsius[0] < 35.5 and 43 < c.celsius[-1] < 47
    # tdc is eq. 3.4 inverted: converting the counts back gives the temperature within 0.05 C
    assert np.abs(tdc_celsius(c.tdc) - c.celsius).max() < 0.05
    assert c.tdc[-1] - c.tdc[0] > 400
    # tac follows tdc changes: positive while warming fast, back to the offset at the end
    assert c.tac[:3000].mean() - p.tac_offset > 10
    assert abs(c.tac[-3000:].mean() - p.tac_offset) < 2


def test_electrodes_follow_eq_3_6_during_cold_start() -> None:
    p = sample_sensor("rf", 2, 11)
    t = np.arange(0, 20 * 60 * RATE) / RATE
    c = simulate_sensor(p, t, None, seed=6)
    tdc = c.tdc.astype(float)
    slopes = np.array([np.polyfit(tdc, c.electrodes[:, i].astype(float), 1)[0]
                       for i in range(19)])
    np.testing.assert_allclose(slopes, p.alpha, atol=0.01)
    # pdc has only the small temperature term
    assert np.polyfit(tdc, c.pdc.astype(float), 1)[0] == pytest.approx(p.pdc_temp_coeff, abs=0.005)
    assert abs(p.pdc_temp_coeff) < 0.15
    # the recorded counts minus alpha * tdc are flat (compensation of eq. 3.6 works)
    comp = c.electrodes - np.asarray(p.alpha)[None, :] * tdc[:, None]
    assert np.abs(comp[:6000].mean(axis=0) - comp[-6000:].mean(axis=0)).max() < 1.0


def test_cold_object_pulls_temperature_and_tac(params: SensorParams) -> None:
    n = 2000
    t = 3600.0 + np.arange(n) / RATE
    on = (np.arange(n) >= 500) & (np.arange(n) < 1500)
    point = ELECTRODE_SURFACE_MM[16]
    c = simulate_sensor(params, t, _press_track(n, np.where(on, 2.0, 0.0), point, object_c=15.0,
                                                coupling=1 / 100.0), seed=7)
    idle = temperature_celsius(params, t)
    drop = idle - c.celsius
    assert np.all(np.abs(drop[:500]) < 1e-9)
    # hand-computed: dT/dt = (end - T)/tau + k (15 - T); sample j's contact state holds over
    # (t_{j-1}, t_j], so samples 500..1499 in contact pull from t_499 to t_1499 (10 s)
    a_h, a_c = 1 / params.warmup_tau_s, 1 / 100.0
    t0 = idle[499]
    teq = (a_h * params.end_c + a_c * 15.0) / (a_h + a_c)
    expect = teq + (t0 - teq) * np.exp(-(a_h + a_c) * 10.0)
    assert c.celsius[1499] == pytest.approx(expect, abs=1e-9)
    assert drop[1499] > 2.0
    assert c.tac[600:1500].mean() < params.tac_offset - 20
    # after release it warms back up
    assert c.celsius[-1] > c.celsius[1499]


def test_pac_bursts_at_contact_edges(params: SensorParams) -> None:
    n = 600
    t = 3600.0 + np.arange(n) / RATE
    on = (np.arange(n) >= 200) & (np.arange(n) < 400)
    c = simulate_sensor(params, t, _press_track(n, np.where(on, 1.0, 0.0),
                                                ELECTRODE_SURFACE_MM[16]), seed=8)
    pac = c.pac.astype(float) - params.pac_offset
    idle_std = pac[:150].std()
    assert idle_std == pytest.approx(DEFAULT_CONSTANTS.noise_pac, rel=0.1)
    assert np.abs(pac[199:203]).max() > 10 * idle_std
    assert np.abs(pac[399:403]).max() > 10 * idle_std
    assert np.array_equal(c.pac0, c.pac[:, -2]) and np.array_equal(c.pac1, c.pac[:, -1])


def test_unplugged_and_quantization() -> None:
    hand = sample_hand(3, unplugged=("lf",))
    t = np.arange(200) / RATE
    c = simulate_sensor(hand["lf"], t, None, seed=0)
    assert np.all(c.pdc == UNPLUGGED_PDC) and np.all(c.tac == UNPLUGGED_TAC)
    assert not c.electrodes.any()
    ok = simulate_sensor(hand["ff"], t, None, seed=0)
    for arr in (ok.electrodes, ok.pdc, ok.tdc, ok.tac, ok.pac):
        assert arr.dtype == np.int16 and arr.min() >= 0 and arr.max() <= 4095


def test_same_seed_same_hand_and_noise() -> None:
    a, b = sample_hand(5), sample_hand(5)
    for s in FINGERS:
        np.testing.assert_array_equal(a[s].alpha, b[s].alpha)
    assert not np.array_equal(a["ff"].alpha, sample_hand(6)["ff"].alpha)
    # fingers are independent of which ones are unplugged
    np.testing.assert_array_equal(sample_hand(5, unplugged=("mf",))["ff"].alpha, a["ff"].alpha)
    # alpha is mirror symmetric up to the small asymmetric part
    d = np.array([a["ff"].alpha[i - 1] - a["ff"].alpha[j - 1] for i, j in ((1, 11), (2, 12),
                                                                            (4, 14), (8, 9))])
    assert np.abs(d).max() < 0.1


def test_electrode_pattern_hand_computed() -> None:
    point = ELECTRODE_SURFACE_MM[0]
    pat = electrode_pattern(point)[0]
    assert pat[0] == pytest.approx(-DEFAULT_CONSTANTS.drop_counts)
    d = np.linalg.norm(ELECTRODE_SURFACE_MM[10] - point)  # E11, mirror side
    c = DEFAULT_CONSTANTS
    w = np.exp(-d**2 / (2 * c.kernel_mm**2))
    q = d**2 / c.bulge_ring_mm**2
    expect = -c.drop_counts * w + (c.bulge_counts + c.bulge_ring_counts * q * np.exp(1 - q)) * (1 - w)
    assert pat[10] == pytest.approx(expect)

