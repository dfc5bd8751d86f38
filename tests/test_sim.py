"""Forward model invariants, scenario recordings read back exactly, determinism, synth CLI."""

from __future__ import annotations

import hashlib
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from biotac_calib.errors import UsageError
from biotac_calib.geometry import (
    ELECTRODE_SURFACE_MM,
    REGIONS,
    nearest_electrodes,
    project_to_surface,
)
from biotac_calib.ingest import FINGERS, Recording, read_recording
from biotac_calib.ingest.types import make_typestore
from biotac_calib.sim import builtin, scenarios
from biotac_calib.sim import serialize as ser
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
from biotac_calib.units import celsius_to_tdc, tdc_celsius

RATE = 100.0

Written = tuple[scenarios.Synthesis, dict[str, scenarios.SynthResult]]
"""A scenario and its recordings by container ("bag", "mcap")."""


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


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


# --------------------------------------------------------------------------- model invariants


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


# --------------------------------------------------------------------------- serialization


@pytest.mark.parametrize("cdr", [False, True])
def test_bulk_biotac_bytes_read_back_by_rosbags(cdr: bool) -> None:
    ts = make_typestore(ros2=cdr)
    rng = np.random.default_rng(0)
    n = 7
    arr = ser.biotac_all_layout(cdr=cdr, n_pac=20).new(n)
    stamps = 1_600_000_000_123_456_789 + np.arange(n) * 10_000_000
    ser.fill_stamp(arr, "header", stamps)
    values = {}
    for k in range(5):
        for f, shape in (("pac0", n), ("pac1", n), ("pdc", n), ("tac", n), ("tdc", n),
                         ("pac", (n, 20)), ("electrodes", (n, 19))):
            v = rng.integers(-32768, 32767, shape).astype(np.int16)
            arr[f"tactiles.{k}.{f}"] = v
            values[k, f] = v
    rows = ser.rows(arr)
    for i in range(n):
        raw = bytes(rows[i])
        # rosbags types its messages as object: they are classes built from the definitions
        msg: Any = (ts.deserialize_cdr(raw, scenarios.BIOTAC_ALL) if cdr
               else ts.deserialize_ros1(raw, scenarios.BIOTAC_ALL))
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamps[i]
        if not cdr:
            assert msg.header.seq == i
        for k in range(5):
            b = msg.tactiles[k]
            for f in ("pac0", "pac1", "pdc", "tac", "tdc"):
                assert getattr(b, f) == values[k, f][i]
            np.testing.assert_array_equal(b.pac, values[k, "pac"][i])
            np.testing.assert_array_equal(b.electrodes, values[k, "electrodes"][i])


@pytest.mark.parametrize("cdr", [False, True])
@pytest.mark.parametrize("frame", ["", "wireless_ft_3", "camera"])
def test_bulk_wrench_and_tag_bytes_read_back_by_rosbags(cdr: bool, frame: str) -> None:
    ts = make_typestore(ros2=cdr)
    arr = ser.wrench_stamped_layout(cdr=cdr, frame_id=frame).new(3)
    ser.fill_stamp(arr, "header", np.array([5, 10**9 + 7, 2 * 10**9]))
    force = np.array([[0.1, -2.5, 3.25], [1e-9, 2.0, -1.0], [4.0, 5.0, 6.0]])
    arr["force"] = force
    arr["torque"] = -force / 100
    msg: Any = (ts.deserialize_cdr if cdr else ts.deserialize_ros1)(bytes(ser.rows(arr)[1]),
                                                                    scenarios.WRENCH_STAMPED)
    assert msg.header.frame_id == frame and msg.header.stamp.nanosec == 7
    assert (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z) == (1e-9, 2.0, -1.0)
    assert msg.wrench.torque.z == 0.01
    for k in (0, 1, 2):
        tag = ser.apriltags_array_layout(cdr=cdr, n_detections=k, frame_id=frame).new(1)
        for j in range(k):
            tag[f"d{j}.id"] = 9 - j
            tag[f"d{j}.size"] = 0.015
            tag[f"d{j}.header.sec"] = 3
            tag[f"d{j}.position"] = [0.1 * j, 0.2, 0.3]
            tag[f"d{j}.orientation"] = [0.0, 0.0, 0.6, 0.8]
        m: Any = (ts.deserialize_cdr if cdr else ts.deserialize_ros1)(bytes(ser.rows(tag)[0]),
                                                                      scenarios.APRILTAGS_ARRAY)
        assert [d.id for d in m.detections] == [9 - j for j in range(k)]
        for j, d in enumerate(m.detections):
            assert d.pose.header.frame_id == frame and d.pose.header.stamp.sec == 3
            assert d.pose.pose.position.x == 0.1 * j and d.pose.pose.orientation.w == 0.8


def test_layout_mismatch_is_caught() -> None:
    ts = make_typestore(ros2=True)
    arr = ser.wrench_stamped_layout(cdr=True, frame_id="abc").new(1)
    v = ts.types["geometry_msgs/msg/Vector3"]
    msg = ts.types[scenarios.WRENCH_STAMPED](
        header=ts.types["std_msgs/msg/Header"](
            stamp=ts.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="abd"),
        wrench=ts.types["geometry_msgs/msg/Wrench"](force=v(x=0., y=0., z=0.),
                                                   torque=v(x=0., y=0., z=0.)))
    with pytest.raises(AssertionError):
        ser.check_against_rosbags(ser.rows(arr)[0], msg, scenarios.WRENCH_STAMPED, ts, cdr=True)


# --------------------------------------------------------------------------- recordings


@pytest.fixture(scope="module")
def cold(tmp_path_factory: pytest.TempPathFactory) -> Written:
    d = tmp_path_factory.mktemp("cold")
    syn = scenarios.build_coldstart(seed=3, minutes=0.5, unplugged=("rf",))
    res = {fmt: scenarios.write_synthesis(syn, d / f"cold.{fmt}", fmt=fmt)
           for fmt in ("bag", "mcap")}
    return syn, res


@pytest.fixture(scope="module")
def probe_rec(tmp_path_factory: pytest.TempPathFactory) -> Written:
    d = tmp_path_factory.mktemp("probe")
    syn = scenarios.build_probe(seed=2, presses=24)
    res = {fmt: scenarios.write_synthesis(syn, d / f"probe.{fmt}", fmt=fmt)
           for fmt in ("bag", "mcap")}
    return syn, res


def _assert_sensors_equal(rec: Recording, syn: scenarios.Synthesis,
                          unplugged: tuple[str, ...] = ()) -> None:
    assert set(rec.sensors) == set(FINGERS) - set(unplugged)
    assert tuple(rec.unplugged) == tuple(unplugged)
    for s, stream in rec.sensors.items():
        c = syn.counts[s]
        np.testing.assert_array_equal(stream.t_ns, syn.stamps_ns)
        np.testing.assert_array_equal(stream.electrodes, c.electrodes)
        np.testing.assert_array_equal(stream.pdc, c.pdc)
        np.testing.assert_array_equal(stream.tdc, c.tdc)
        np.testing.assert_array_equal(stream.tac, c.tac)
        np.testing.assert_array_equal(stream.pac0, c.pac0)
        np.testing.assert_array_equal(stream.pac1, c.pac1)
        np.testing.assert_array_equal(stream.pac, c.pac)


def test_coldstart_reads_back_exactly_in_both_containers(cold: Written) -> None:
    syn, res = cold
    for fmt in ("bag", "mcap"):
        rec = read_recording([res[fmt].recording])
        _assert_sensors_equal(rec, syn, unplugged=("rf",))
        # log times are the receive times: after the stamps
        log = read_recording([res[fmt].recording], time_source="log")
        np.testing.assert_array_equal(log.sensors["ff"].t_ns, syn.log_ns)
        assert np.all(syn.log_ns > syn.stamps_ns)
    assert res["bag"].messages == res["mcap"].messages == {scenarios.TACTILE_TOPIC: 3000}


def test_probe_reads_back_exactly_in_both_containers(probe_rec: Written) -> None:
    syn, res = probe_rec
    assert syn.wrench is not None and syn.tags is not None
    recs = {fmt: read_recording([res[fmt].recording]) for fmt in ("bag", "mcap")}
    for rec in recs.values():
        _assert_sensors_equal(rec, syn)
        w = rec.wrench
        assert w is not None and w.frame_id == scenarios.FT_FRAME
        np.testing.assert_array_equal(w.t_ns, syn.wrench.stamps_ns)
        np.testing.assert_array_equal(w.force_n, syn.wrench.force_n)
        np.testing.assert_array_equal(w.torque_nm, syn.wrench.torque_nm)
        assert set(rec.tags) == {1, 9}
        for j, tag_id in enumerate(syn.tags.ids):
            seen = syn.tags.seen[:, j]
            tp = rec.tags[tag_id]
            assert tp.frame_id == scenarios.CAMERA_FRAME
            np.testing.assert_array_equal(tp.t_ns, syn.tags.stamps[seen])
            np.testing.assert_array_equal(tp.translation_m, syn.tags.position[seen, j])
            np.testing.assert_array_equal(tp.quaternion_xyzw, syn.tags.quat_xyzw[seen, j])
    a, b = recs["bag"], recs["mcap"]
    for s in FINGERS:
        np.testing.assert_array_equal(a.sensors[s].electrodes, b.sensors[s].electrodes)
    assert a.wrench is not None and b.wrench is not None
    np.testing.assert_array_equal(a.wrench.force_n, b.wrench.force_n)


def test_same_seed_same_bytes(tmp_path: Path, cold: Written) -> None:
    _, res = cold
    for fmt in ("bag", "mcap"):
        again = scenarios.coldstart(tmp_path / f"again.{fmt}", fmt=fmt, seed=3, minutes=0.5,
                                    unplugged=("rf",))
        assert _sha(again.recording) == _sha(res[fmt].recording)
        assert again.truth.read_text() == res[fmt].truth.read_text()
        assert again.rig.read_text() == res[fmt].rig.read_text()
    other = scenarios.coldstart(tmp_path / "other.bag", seed=4, minutes=0.5, unplugged=("rf",))
    assert _sha(other.recording) != _sha(res["bag"].recording)


def test_probe_same_seed_same_bytes(tmp_path: Path) -> None:
    a = scenarios.probe(tmp_path / "a.mcap", fmt="mcap", seed=9, presses=3)
    b = scenarios.probe(tmp_path / "b.mcap", fmt="mcap", seed=9, presses=3)
    assert _sha(a.recording) == _sha(b.recording)
    assert a.truth.read_text() == b.truth.read_text()


def test_truth_file_holds_generating_parameters(cold: Written) -> None:
    _, res = cold
    text = res["bag"].truth.read_text()
    truth = yaml.safe_load(text)
    assert truth == res["bag"].truth_data
    assert truth["seed"] == 3 and truth["scenario"] == "coldstart"
    assert truth["model_version"] == scenarios.MODEL_VERSION
    assert truth["unplugged"] == ["rf"]
    hand = sample_hand(3, unplugged=("rf",))
    for s in FINGERS:
        sec = truth["sensors"][s]
        assert len(sec["alpha"]) == 19 and len(sec["pdc_gain_counts_per_n"]) == 19
        # the model used exactly the values in the file (parameters are rounded at sampling)
        assert sec["alpha"] == hand[s].alpha.tolist()
        assert sec["electrode_base"] == hand[s].electrode_base.tolist()
        assert sec["sensitivity"] == hand[s].sensitivity.tolist()
        assert sec["tdc_start"] == pytest.approx(float(celsius_to_tdc(hand[s].start_c)), abs=1e-6)
    # sorted keys, fixed precision: no float with more than 6 decimals
    top = [ln.split(":")[0] for ln in text.splitlines() if ln and ln[0].isalpha()]
    assert top == sorted(top)
    import re

    assert not re.search(r"\d\.\d{7,}", text)
    assert "e-" not in text.replace("model_version", "")


def test_probe_geometry_matches_rig_conventions(tmp_path: Path) -> None:
    """inverse(T_cam_biotactag * T_biotactag_biotac) * T_cam_probetag * tip = contact + ..."""
    syn = scenarios.build_probe(seed=5, presses=19, tag_noise_m=0.0, tag_noise_deg=0.0,
                                tag_dropout=0.0, ft_noise_n=0.0)
    assert syn.plan is not None
    res = scenarios.write_synthesis(syn, tmp_path / "p.bag")
    rig = yaml.safe_load(res.rig.read_text())
    assert rig == scenarios.DEFAULT_RIG
    truth = res.truth_data
    assert truth["probed_sensor"] == "ff"
    rec = read_recording([res.recording])
    bt, pt = rec.tags[rig["biotac_tag_id"]], rec.tags[rig["probe_tag_id"]]
    R_tb = Rotation.from_quat(rig["T_biotactag_biotac"]["rotation_xyzw"])
    t_tb = np.array(rig["T_biotactag_biotac"]["translation"])
    tip = np.array(rig["T_probetag_tip"]["translation"])
    R_cam_bt = Rotation.from_quat(bt.quaternion_xyzw) * R_tb
    p_cam_bt = bt.translation_m + Rotation.from_quat(bt.quaternion_xyzw).apply(t_tb)
    p_cam_tip = pt.translation_m + Rotation.from_quat(pt.quaternion_xyzw).apply(tip)
    tip_bt_mm = R_cam_bt.inv().apply(p_cam_tip - p_cam_bt) * 1000
    t_rel = (bt.t_ns - truth["recording_start_t_ns"]) / 1e9
    force, k = syn.plan.force(t_rel)
    r_tip = rig["probe_tip_radius"] * 1000
    for i, press in enumerate(truth["presses"]):
        at = np.flatnonzero(k == i)
        assert at.size > 5
        c = np.array(press["contact_mm"])
        nrm = np.array(press["normal"])
        indent = syn.plan.indentation_m(force[at]) * 1000
        expect = c + (r_tip - indent)[:, None] * nrm
        np.testing.assert_allclose(tip_bt_mm[at], expect, atol=1e-5)  # truth: 6 decimals
        np.testing.assert_allclose(project_to_surface(tip_bt_mm[at]), np.broadcast_to(c, (at.size, 3)),
                                   atol=1e-5)
    # wrench: force on the probe, rotated into the BioTac frame, is F along the outward normal
    w = rec.wrench
    assert w is not None
    R_pf = Rotation.from_quat(rig["T_probetag_ft"]["rotation_xyzw"])
    q9 = Rotation.from_quat(pt.quaternion_xyzw[0])
    fw, kw = syn.plan.force((w.t_ns - truth["recording_start_t_ns"]) / 1e9)
    m = kw >= 0
    f_bt = np.empty((m.sum(), 3))
    for i in np.unique(kw[m]):
        sel = kw[m] == i
        R = syn.plan.R_cam_biotac[int(i)]
        f_bt[sel] = (R.inv() * q9 * R_pf).apply(w.force_n[m][sel] - truth["wrench"]["bias_force_n"])
    normals = np.array([p["normal"] for p in truth["presses"]])[kw[m]]
    np.testing.assert_allclose(np.einsum("ij,ij->i", f_bt, normals), fw[m], atol=1e-5)


def test_probe_presses_cover_regions_and_forces(probe_rec: Written) -> None:
    syn, res = probe_rec
    presses = res["bag"].truth_data["presses"]
    assert len(presses) == 24
    near = {p["nearest_electrode"] for p in presses}
    for members in REGIONS.values():
        assert near & set(members)
    forces = np.array([p["force_peak_n"] for p in presses])
    assert forces.min() >= 0.3 and forces.max() <= 5.0 and forces.max() > 3.0
    for p in presses:
        c = np.array(p["contact_mm"])
        np.testing.assert_allclose(project_to_surface(c), c, atol=1e-5)
        assert nearest_electrodes(c)[0][0, 0] + 1 == p["nearest_electrode"]
        assert p["start_t_ns"] - p["start_rel_ns"] == scenarios.START_T_NS
        assert p["end_rel_ns"] > p["start_rel_ns"]
    # the probed finger sees the presses, the others do not
    ff = syn.counts["ff"].pdc.astype(float)
    mf = syn.counts["mf"].pdc.astype(float)
    assert np.ptp(ff) > 150 and np.ptp(mf) < 30


def test_probe_with_ground_truth_extraction(probe_rec: Written) -> None:
    """The other side of the rig convention: biotac_calib.groundtruth recovers the contacts."""
    from biotac_calib.groundtruth import ground_truth, load_rig

    syn, res = probe_rec
    assert syn.plan is not None
    rec = read_recording([res["bag"].recording])
    gt = ground_truth(rec, load_rig(res["bag"].rig), sensor_id="ff")
    truth = res["bag"].truth_data
    assert gt.counts["presses"] == len(truth["presses"])
    t_rel = (gt.t_ns - truth["recording_start_t_ns"]) / 1e9
    force, k = syn.plan.force(t_rel)
    v = gt.valid & (k >= 0)
    contact = np.array([p["contact_mm"] for p in truth["presses"]])[k[v]]
    err = np.linalg.norm(gt.contact_mm[v] - contact, axis=1)
    assert err.mean() < 1.0  # tag noise 0.3 mm / 0.3 deg
    assert np.abs(gt.normal_force_n[v] - force[v]).mean() < 0.03


def test_grasp_scenario(tmp_path: Path) -> None:
    syn = scenarios.build_grasp(seed=1, grasps=3)
    res = scenarios.write_synthesis(syn, tmp_path / "g.mcap", fmt="mcap")
    rec = read_recording([res.recording])
    _assert_sensors_equal(rec, syn)
    presses = res.truth_data["presses"]
    assert {p["sensor"] for p in presses} == {"ff", "th"} and len(presses) == 6
    for s in ("ff", "th"):
        assert np.ptp(syn.counts[s].pdc) > 60
    assert np.ptp(syn.counts["rf"].pdc) < 30
    assert rec.wrench is None and not rec.tags


def test_scenario_argument_errors(tmp_path: Path) -> None:
    with pytest.raises(UsageError):
        scenarios.synthesize("nope", tmp_path / "x.bag")
    with pytest.raises(UsageError):
        scenarios.coldstart(tmp_path / "x.bag", fmt="zip")
    with pytest.raises(UsageError):
        scenarios.coldstart(tmp_path / "x.bag", minutes=-1)
    with pytest.raises(UsageError):
        scenarios.probe(tmp_path / "x.bag", presses=0)
    with pytest.raises(UsageError):
        scenarios.synthesize("probe", tmp_path / "x.bag", minutes=3)
    with pytest.raises(UsageError):
        scenarios.coldstart(tmp_path / "x.bag", unplugged=("xx",))
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- CLI and samples


def test_cli_synth_writes_three_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from biotac_calib_cli.app import main

    out = tmp_path / "sub" / "cs.mcap"
    assert main(["synth", "coldstart", "-o", str(out), "--minutes", "0.1", "--seed", "2"]) == 0
    files = sorted(p.name for p in out.parent.iterdir())
    assert files == ["cs.mcap", "cs.rig.yaml", "cs.truth.yaml"]
    assert f"recording: {out}" in capsys.readouterr().out
    rec = read_recording([out])
    assert len(rec.sensors["ff"]) == 600
    truth = yaml.safe_load((tmp_path / "sub" / "cs.truth.yaml").read_text())
    assert truth["seed"] == 2
    assert main(["synth", "probe", "-o", str(tmp_path / "p.bag"), "--presses", "2", "--json"]) == 0
    assert '"/wireless_ft/wrench_3"' in capsys.readouterr().out


@pytest.mark.parametrize("args", [
    ["synth", "bogus", "-o", "{d}/x.bag"],
    ["synth", "coldstart", "-o", "{d}/x.bag", "--format", "zip"],
    ["synth", "coldstart", "-o", "{d}/x.bag", "--format", "mcap"],
    ["synth", "coldstart", "-o", "{d}/x.bag", "--presses", "4"],
    ["synth", "probe", "-o", "{d}/x.bag", "--minutes", "1"],
    ["synth", "probe", "-o", "{d}/x.bag", "--presses", "-3"],
    ["synth", "coldstart", "-o", "{d}/x.bag", "--unplugged", "toe"],
    ["synth", "coldstart"],
    ["synth", "probe", "-o", "{d}/x.txt"],
])
def test_cli_synth_bad_arguments_exit_2_and_leave_nothing(tmp_path: Path, args: list[str]) -> None:
    from biotac_calib_cli.app import main

    assert main([a.replace("{d}", str(tmp_path)) for a in args]) == 2
    assert list(tmp_path.iterdir()) == []


def test_sample_recording_generated_once_and_concurrently(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("BIOTAC_CALIB_CACHE", str(tmp_path / "cache"))
    monkeypatch.setitem(builtin.SAMPLE_SPECS, "grasp", {"grasps": 2})
    paths: list[Path] = []
    errors: list[BaseException] = []

    def use() -> None:
        try:
            paths.append(builtin.sample_recording("grasp"))
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=use) for _ in range(3)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors and len(set(paths)) == 1
    path = paths[0]
    assert path.parent == tmp_path / "cache" / f"m{scenarios.MODEL_VERSION}"
    assert path.with_name("grasp.rig.yaml").is_file() and path.with_name("grasp.truth.yaml").is_file()
    assert sorted(p.name for p in path.parent.iterdir() if not p.name.startswith(".")) == [
        "grasp.bag", "grasp.rig.yaml", "grasp.truth.yaml"]
    assert not [p for p in path.parent.iterdir() if p.is_dir()]  # temporary folders are gone
    mtime = path.stat().st_mtime_ns
    assert builtin.sample_recording("grasp") == path and path.stat().st_mtime_ns == mtime
    # deterministic: the cached sample equals a fresh generation with the sample seed
    fresh = scenarios.grasp(tmp_path / "fresh.bag", seed=builtin.SAMPLE_SEED, grasps=2)
    assert _sha(fresh.recording) == _sha(path)
    with pytest.raises(UsageError):
        builtin.sample_recording("nope")


def test_cache_dir_default(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from biotac_calib import __version__

    monkeypatch.delenv("BIOTAC_CALIB_CACHE", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert builtin.cache_dir() == tmp_path / ".cache" / "biotac-calib" / __version__
