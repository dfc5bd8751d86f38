"""The preprocessing pipeline (thesis 3.2): eq. 3.6, eq. 3.7, the 3.2.3 state machine, replay."""

from __future__ import annotations

import numpy as np
import pytest
from builders import stream_from_arrays, synthetic_stream
from conftest import PENN, PENN_FILES, REPO, needs_penn

from biotac_calib.core.errors import UsageError
from biotac_calib.ingest import SensorStream
from biotac_calib.pipeline import PipelineConfig, ReplayResult, contact_intervals, replay, replay_all
from biotac_calib.pipeline.calibration_stage import calibrate
from biotac_calib.pipeline.electrode_stage import steps_from_sections
from biotac_calib.pipeline.ema_filter import ema, ema_reference
from biotac_calib.pipeline.normalization import NormalizationResult, normalize, normalize_reference
from biotac_calib.pipeline.temperature_stage import subtract_temperature

# ---------------------------------------------------------------------------------- config


@pytest.mark.parametrize("kwargs", [
    {"ema_alpha": 0.0}, {"ema_alpha": 1.5}, {"skip": 0}, {"history": 0}, {"skip": 2.5},
    {"pdc_threshold": float("nan")},
])
def test_config_rejects_bad_values(kwargs: dict[str, float]) -> None:
    with pytest.raises(UsageError):
        PipelineConfig(**kwargs)  # type: ignore[arg-type]


def test_config_defaults_are_the_lab_runtime() -> None:
    c = PipelineConfig()
    assert (c.ema_alpha, c.skip, c.history, c.pdc_threshold, c.electrode_threshold) == (
        0.5, 25, 5, 5.0, 15.0)
    assert PipelineConfig(manual_resets_ns=(30, 10)).manual_resets_ns == (10, 30)


# ------------------------------------------------------------------------- eq. 3.6 temperature


def test_temperature_subtraction_by_hand() -> None:
    e = np.array([[100, 200], [110, 190]], dtype=np.int16)
    tdc = np.array([10, 20], dtype=np.int16)
    out = subtract_temperature(e, tdc, [0.5, -1.0])
    # e' = e - tdc * alpha: 100 - 5, 200 + 10; 110 - 10, 190 + 20
    np.testing.assert_array_equal(out, [[95.0, 210.0], [100.0, 210.0]])
    np.testing.assert_array_equal(subtract_temperature(e, tdc, None), e.astype(float))
    with pytest.raises(ValueError, match="3 values"):
        subtract_temperature(e, tdc, [1.0, 2.0, 3.0])


# ------------------------------------------------------------------------------- eq. 3.7 EMA


def test_ema_by_hand() -> None:
    # EMA_0 = x_0 = 4; 0.5 * 0 + 0.5 * 4 = 2; 0.5 * 8 + 0.5 * 2 = 5
    np.testing.assert_array_equal(ema([4.0, 0.0, 8.0], 0.5), [4.0, 2.0, 5.0])
    # alpha 0.25: 8; 0.25*0 + 0.75*8 = 6; 0.25*4 + 0.75*6 = 5.5
    np.testing.assert_array_equal(ema([8.0, 0.0, 4.0], 0.25), [8.0, 6.0, 5.5])
    np.testing.assert_array_equal(ema([3.0, 7.0], 1.0), [3.0, 7.0])
    assert ema(np.zeros((0, 3))).shape == (0, 3)


@pytest.mark.parametrize("alpha", [0.01, 0.3, 0.5, 0.9, 1.0])
def test_ema_equals_the_per_sample_loop(alpha: float) -> None:
    rng = np.random.default_rng(int(alpha * 100))
    x = rng.normal(2000, 300, (3000, 21))
    ref = ema_reference(x, alpha)
    np.testing.assert_allclose(ema(x, alpha), ref, rtol=1e-13, atol=1e-9)
    # the channel-major path the pipeline uses
    np.testing.assert_allclose(ema(x.T.copy(), alpha, axis=1).T, ref, rtol=1e-13, atol=1e-9)


@pytest.mark.parametrize("alpha", [0.05, 0.5, 1.0])
@pytest.mark.parametrize("n", [1, 2, 7, 8, 9, 20_000])  # 7, 8, 9: around a block of 8 samples
def test_ema_equals_the_loop_for_short_and_long_inputs(n: int, alpha: float) -> None:
    rng = np.random.default_rng(n)
    x = rng.normal(3000.0, 400.0, (n, 5))
    ref = ema_reference(x, alpha)
    np.testing.assert_allclose(ema(x, alpha), ref, rtol=1e-9, atol=0)
    np.testing.assert_allclose(ema(x.T.copy(), alpha, axis=1).T, ref, rtol=1e-9, atol=0)
    np.testing.assert_allclose(ema(x[:, 0], alpha), ref[:, 0], rtol=1e-9, atol=0)


@pytest.mark.parametrize("alpha", [0.05, 0.3, 0.7])
def test_ema_first_output_is_exactly_the_first_sample(alpha: float) -> None:
    # alpha * x_0 + (1 - alpha) * x_0 is not always x_0 in floating point; EMA_0 = x_0 is
    x = np.random.default_rng(11).normal(3000.0, 500.0, (500, 2))
    for start in range(0, 499, 7):
        np.testing.assert_array_equal(ema(x[start:start + 2], alpha)[0], x[start])
        np.testing.assert_array_equal(ema(x[start:start + 2].T, alpha, axis=1)[:, 0], x[start])


# ----------------------------------------------------------------- 3.2.3 normalization by hand

SMALL = PipelineConfig(skip=2, history=2, pdc_threshold=5.0, electrode_threshold=15.0,
                       auto_reset_pushes=0)
"""Checkpoints at samples 1, 3, 5, ...; a full history after two pushes; the thesis' machine
(no automatic reset of a stuck offset: tests/pipeline/test_auto_reset.py has that)."""


def _norm(e: np.ndarray, p: np.ndarray, config: PipelineConfig = SMALL,
          t_ns: np.ndarray | None = None) -> NormalizationResult:
    fast = normalize(e, p, t_ns=t_ns, config=config)
    ref = normalize_reference(e, p, t_ns=t_ns, config=config)
    # the fast machine is the reference loop, exactly
    for name in ("electrodes", "pdc", "contact", "reset_indices", "manual_reset_indices",
                 "offset_index"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name), err_msg=name)
    return fast


def _const_e(n: int, values: tuple[float, float] = (50.0, 60.0)) -> np.ndarray:
    return np.tile(np.asarray(values, float), (n, 1))


def test_situations_1_and_2_idle_start_and_drift_is_tared_away() -> None:
    n = 10
    p = 100.0 + np.arange(n)  # slow drift, 1 count per sample
    r = _norm(_const_e(n), p)
    # pushes: cp1 -> [1]; cp3 -> [1, 3] mean 2 < 5 -> reset at 3; cp5 -> [2]; cp7 -> [2, 4] -> 7
    np.testing.assert_array_equal(r.reset_indices, [3, 7])
    np.testing.assert_array_equal(r.pdc, [0, 1, 2, 0, 1, 2, 3, 0, 1, 2])
    np.testing.assert_array_equal(r.offset_index, [0, 0, 0, 3, 3, 3, 3, 7, 7, 7])
    assert not r.contact.any()
    assert np.all(r.electrodes == 0)


def test_situation_3_contact_holds_the_offset_and_release_resets_it() -> None:
    n = 16
    p = np.full(n, 100.0)
    p[4:10] = 150.0
    e = _const_e(n)
    e[4:10] = (20.0, 80.0)
    r = _norm(e, p)
    # reset at 3 (idle); pushes 50 at 5, 7, 9 fail; cp11 [50, 0] mean 25 fails; cp13 [0, 0] resets
    np.testing.assert_array_equal(r.reset_indices, [3, 13])
    assert contact_intervals(r.contact) == [(5, 13)]
    np.testing.assert_array_equal(r.pdc[4:10], 50.0)
    np.testing.assert_array_equal(r.electrodes[4:10], np.tile([-30.0, 20.0], (6, 1)))
    assert np.all(r.pdc[10:] == 0) and np.all(r.pdc[:4] == 0)


def test_situation_4_small_transient_taken_as_offset_is_re_taken_after_it() -> None:
    n = 14
    p = np.full(n, 100.0)
    e = _const_e(n)
    p[6:8] = 104.0  # a moving hand: below both thresholds
    e[6:8] = (55.0, 60.0)
    r = _norm(e, p)
    # cp3 resets (idle); cp5 [0]; cp7 [0, 4] mean 2 -> reset at 7 takes the transient as offset;
    # afterwards tared pdc -4 and electrodes -5: cp9 [-4]; cp11 [-4, -4] mean -4 -> reset at 11
    np.testing.assert_array_equal(r.reset_indices, [3, 7, 11])
    np.testing.assert_array_equal(r.pdc[8:11], -4.0)
    np.testing.assert_array_equal(r.electrodes[8:11], np.tile([-5.0, 0.0], (3, 1)))
    assert np.all(r.pdc[11:] == 0) and np.all(r.electrodes[11:] == 0)
    assert not r.contact.any()


def test_situation_5_stuck_in_contact_until_a_manual_reset() -> None:
    n = 20
    p = np.full(n, 100.0)
    p[4:8] = 150.0
    e = _const_e(n)
    e[4:8] = (20.0, 80.0)
    e[8:] = (50.0, 80.0)  # after the contact one electrode stays 20 counts off: range 20 >= 15
    r = _norm(e, p)
    np.testing.assert_array_equal(r.reset_indices, [3])
    assert contact_intervals(r.contact) == [(5, n)]  # never back to idle on its own
    np.testing.assert_array_equal(r.electrodes[-1], [0.0, 20.0])

    t_ns = np.arange(n, dtype=np.int64) * 10
    manual = PipelineConfig(skip=2, history=2, manual_resets_ns=(115,),  # -> sample 12
                            auto_reset_pushes=0)
    m = _norm(e, p, manual, t_ns)
    np.testing.assert_array_equal(m.reset_indices, [3, 12, 15, 19])
    np.testing.assert_array_equal(m.manual_reset_indices, [12])
    assert contact_intervals(m.contact) == [(5, 12)]
    assert np.all(m.electrodes[12:] == 0) and np.all(m.pdc[12:] == 0)


def test_situation_1_start_in_contact() -> None:
    n = 14
    # (a) pdc only: the false offset is re-taken by the negative history mean after release
    p = np.full(n, 100.0)
    p[:6] = 150.0
    r = _norm(_const_e(n), p)
    # cp3 [0, 0] resets at 3 (still the contact); release at 6; cp5 [0]; cp7 [0, -50] mean -25
    np.testing.assert_array_equal(r.reset_indices, [3, 7, 11])
    np.testing.assert_array_equal(r.pdc[6], -50.0)
    assert np.all(r.pdc[7:] == 0) and not r.contact.any()
    # (b) with the electrodes deformed too: detected as contact after the release, stuck
    # (situation 5) until a manual reset
    e = _const_e(n)
    e[:6] = (20.0, 80.0)
    s = _norm(e, p)
    np.testing.assert_array_equal(s.reset_indices, [3])
    assert contact_intervals(s.contact) == [(7, n)]


def test_situation_6_slow_soft_contact_falsely_idle_then_negative_pdc_resets() -> None:
    n = 18
    p = np.full(n, 100.0)
    p[4:14] = 100.0 + np.arange(1, 11)  # 1 count per sample: below the threshold per window
    r = _norm(_const_e(n), p)
    # the contact is tared away at 7 and 11 (false idle); at 14 the release leaves tared pdc
    # 100 - 108 = -8; cp15 pushes -8 onto [2]: mean -3 < 5 -> reset at 15
    np.testing.assert_array_equal(r.reset_indices, [3, 7, 11, 15])
    assert not r.contact.any()
    assert r.pdc[4:14].max() == 3.0  # a 10-count contact normalized away
    np.testing.assert_array_equal(r.pdc[14], -8.0)
    assert np.all(r.pdc[15:] == 0)


def test_manual_reset_coinciding_with_a_checkpoint_and_out_of_range() -> None:
    n = 10
    p = np.full(n, 100.0)
    p[2:] = 140.0  # contact from 2 on: no automatic reset after 0
    t_ns = np.arange(n, dtype=np.int64) * 10
    cfg = PipelineConfig(skip=2, history=2, manual_resets_ns=(50, 51, 10_000),
                         auto_reset_pushes=0)
    r = _norm(_const_e(n), p, cfg, t_ns)
    # 50 -> sample 5 (a checkpoint: its push fails first, then the manual reset); 51 -> sample 6;
    # then cp7 [0], cp9 [0, 0] reset automatically; 10_000 is after the end
    np.testing.assert_array_equal(r.reset_indices, [5, 6, 9])
    np.testing.assert_array_equal(r.manual_reset_indices, [5, 6])
    assert contact_intervals(r.contact) == [(3, 5)]
    with pytest.raises(ValueError, match="t_ns"):
        normalize(_const_e(n), p, config=cfg)


def test_fast_machine_equals_reference_on_random_traces() -> None:
    rng = np.random.default_rng(7)
    for _ in range(60):
        n = int(rng.integers(1, 1500))
        k = int(rng.integers(1, 4))
        p = np.cumsum(rng.integers(-1, 2, n)).astype(float)
        e = np.cumsum(rng.integers(-1, 2, (n, k)), axis=0).astype(float)
        for _ in range(int(rng.integers(0, 5))):
            s, length = int(rng.integers(0, n)), int(rng.integers(1, 300))
            p[s : s + length] += rng.integers(-20, 80)
            e[s : s + length, 0] += rng.integers(-40, 40)
        t_ns = np.arange(n, dtype=np.int64) * 10
        cfg = PipelineConfig(
            skip=int(rng.integers(1, 30)), history=int(rng.integers(1, 7)),
            pdc_threshold=float(rng.integers(1, 10)),
            electrode_threshold=float(rng.integers(3, 30)),
            manual_resets_ns=tuple(int(x) for x in rng.integers(0, n * 10, rng.integers(0, 3))),
        )
        _norm(e, p, cfg, t_ns)


def test_contact_intervals_by_hand() -> None:
    c = np.array([False, True, True, False, True])
    assert contact_intervals(c) == [(1, 3), (4, 5)]
    assert contact_intervals(np.zeros(0, bool)) == []
    assert contact_intervals(np.ones(3, bool)) == [(0, 3)]


# ---------------------------------------------------------------------------------- replay


def _stream(n: int = 600, seed: int = 0) -> tuple[SensorStream, np.ndarray]:
    rng = np.random.default_rng(seed)
    tdc = np.linspace(1200, 1300, n).round()
    alpha = rng.uniform(0.1, 0.6, 19)
    e = 3000 + np.multiply.outer(tdc, alpha) + rng.normal(0, 1, (n, 19))
    e[300:400] -= 200.0
    pdc = 900 + rng.normal(0, 0.5, n)
    pdc[300:400] += 150.0
    return stream_from_arrays(e.round(), pdc.round(), tdc, sensor_id="ff"), alpha


def test_replay_composes_the_stages_in_the_thesis_order() -> None:
    s, alpha = _stream()
    r = replay(s, alpha=alpha)
    assert r.temperature_compensated
    temp = s.electrodes - np.multiply.outer(s.tdc.astype(float), alpha)
    np.testing.assert_allclose(r.temp_electrodes, temp, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.filtered_electrodes, ema_reference(temp, 0.5), atol=1e-9)
    np.testing.assert_allclose(r.filtered_pdc, ema_reference(s.pdc.astype(float)), atol=1e-9)
    np.testing.assert_allclose(r.filtered_tdc, ema_reference(s.tdc.astype(float)), atol=1e-9)
    ref = normalize_reference(ema_reference(temp), ema_reference(s.pdc.astype(float)),
                              t_ns=s.t_ns)
    np.testing.assert_array_equal(r.contact, ref.contact)
    np.testing.assert_array_equal(r.offset_reset_indices, ref.reset_indices)
    np.testing.assert_allclose(r.normalized_electrodes, ref.electrodes, atol=1e-9)
    np.testing.assert_allclose(r.normalized_pdc, ref.pdc, atol=1e-9)
    # calibration stage: identity for now
    np.testing.assert_array_equal(r.calibrated_electrodes, r.normalized_electrodes)
    np.testing.assert_array_equal(r.calibrated_pdc, r.normalized_pdc)
    # the press at 300..400 is the only contact
    iv = contact_intervals(r)
    assert len(iv) == 1 and 300 <= iv[0][0] <= 300 + 25 and 400 <= iv[0][1] <= 400 + 200
    assert not r.normalized_electrodes.flags.writeable


def test_replay_without_alpha_passes_the_temperature_stage_through() -> None:
    s, _ = _stream()
    r = replay(s)
    assert not r.temperature_compensated
    np.testing.assert_array_equal(r.temp_electrodes, s.electrodes.astype(float))
    np.testing.assert_array_equal(r.raw_pdc, s.pdc)
    with pytest.raises(ValueError, match="18 values"):
        replay(s, alpha=np.zeros(18))


def test_replay_all_matches_replay_per_sensor() -> None:
    streams = {}
    alphas = {}
    for i, sid in enumerate(("ff", "mf", "rf")):
        s, a = _stream(seed=i)
        streams[sid] = stream_from_arrays(s.electrodes, s.pdc, s.tdc, sensor_id=sid)
        alphas[sid] = a
    both = replay_all(streams, alphas=alphas, workers=2)
    assert list(both) == ["ff", "mf", "rf"]
    for sid, s in streams.items():
        one = replay(s, alpha=alphas[sid])
        np.testing.assert_array_equal(both[sid].normalized_electrodes, one.normalized_electrodes)
        np.testing.assert_array_equal(both[sid].contact, one.contact)


def test_calibration_stage_hook_applies_steps_in_order() -> None:
    e = np.ones((3, 2))
    p = np.arange(3.0)
    assert steps_from_sections({"temperature": {"alpha": [0.0] * 19}}) == []
    e2, p2 = calibrate(e, p)
    assert e2 is e and p2 is p

    def double(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return a * 2, b * 2

    def shift(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return a + 1, b + 1

    e3, p3 = calibrate(e, p, steps=[double, shift])
    np.testing.assert_array_equal(e3, 3.0)
    np.testing.assert_array_equal(p3, [1.0, 3.0, 5.0])


def test_bench_pipeline_reports_and_checks_the_ema(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(REPO / "bench"))
    from bench_pipeline import bench_pipeline  # bench/ is a folder of scripts, not a package

    out = bench_pipeline(minutes=0.5, repeats=1)
    assert out["samples"] == 3000 and out["recording_s"] == 30.0  # 30 s at 100 Hz
    assert out["ema_equal"] == 1.0 and out["ema_max_abs_diff"] <= 1e-9
    # the figures are what it measured: recorded time over the timings it reports
    assert out["realtime_factor"] == pytest.approx(out["recording_s"] / out["threaded_s"])
    assert out["serial_realtime_factor"] == pytest.approx(out["recording_s"] / out["serial_s"])
    assert 0 < out["threaded_s"] < 60 and 0 < out["serial_s"] < 60
    # and what it replayed: the first finger's stream of the same seed, replayed here
    s, alpha = synthetic_stream("ff", minutes=0.5, seed=0)
    r = replay(s, alpha=alpha)
    assert out["offset_resets"] == r.offset_reset_indices.size > 0
    assert out["contacts"] == len(contact_intervals(r)) == 1  # the press at 20 .. 24 s


def test_synthetic_bench_stream_gives_its_presses_as_contacts() -> None:
    s, alpha = synthetic_stream("ff", minutes=2.0, seed=3)
    r = replay(s, alpha=alpha)
    # a 4 s press every 30 s: 20..24, 50..54, 80..84, 110..114 s
    starts = [r.t_ns[a] / 1e9 for a, _ in contact_intervals(r)]
    assert len(starts) == 4
    np.testing.assert_allclose(starts, [20, 50, 80, 110], atol=0.3)


# ------------------------------------------------------------------------ real recordings


def _truth_contacts(pdc: np.ndarray, *, threshold: float = 15.0, min_len: int = 5
                    ) -> list[tuple[int, int]]:
    """Contacts from the raw pdc alone: above the first 2 s median by ``threshold`` counts."""
    base = np.median(pdc[:200])
    return [(a, b) for a, b in contact_intervals(pdc - base > threshold) if b - a >= min_len]


def _overlaps(a: tuple[int, int], intervals: list[tuple[int, int]]) -> bool:
    return any(s < a[1] and a[0] < e for s, e in intervals)


Penn = dict[str, dict[str, tuple[SensorStream, ReplayResult]]]
"""Recording name -> sensor id -> (stream, its replay)."""


@pytest.fixture(scope="module")
def penn() -> Penn:
    from biotac_calib.ingest import read_recording

    out: Penn = {}
    for name in sorted(PENN_FILES):
        rec = read_recording([PENN / name])
        out[name] = {sid: (s, replay(s)) for sid, s in rec.sensors.items()}
    return out


@needs_penn
def test_real_recordings_idle_near_zero_before_contact_and_after_release(
    penn: Penn,
) -> None:
    for name, sensors in penn.items():
        assert list(sensors) == ["bt1", "bt2"], name
        for sid, (s, r) in sensors.items():
            truth = _truth_contacts(s.pdc.astype(float))
            assert len(truth) >= 2, (name, sid)
            pre = slice(0, truth[0][0] - 10)  # up to 0.1 s before pdc rose 15 counts
            assert np.abs(r.normalized_pdc[pre]).max() <= 3.0, (name, sid)
            assert np.abs(r.normalized_electrodes[pre]).max() <= 5.0, (name, sid)
            post = slice(truth[-1][1] + 150, len(r))  # 1.5 s after the release
            assert post.stop - post.start > 100, (name, sid)
            assert np.abs(r.normalized_pdc[post]).max() <= 3.0, (name, sid)
            tail = np.abs(r.normalized_electrodes[post])
            assert np.median(tail) <= 2.0 and tail.max() <= 12.0, (name, sid)
            assert abs(np.median(r.normalized_pdc[~r.contact])) <= 1.0


@needs_penn
def test_real_recordings_contacts_detected(penn: Penn) -> None:
    for name, sensors in penn.items():
        for sid, (s, r) in sensors.items():
            truth = _truth_contacts(s.pdc.astype(float))
            long = [t for t in truth if t[1] - t[0] >= 25]
            detected = contact_intervals(r)
            # every press of at least SKIP samples is seen (shorter taps may fall between two
            # checkpoints); nothing is seen without a press
            assert len(long) >= 2, (name, sid)
            assert all(_overlaps(t, detected) for t in long), (name, sid, truth, detected)
            assert all(_overlaps(d, truth) for d in detected), (name, sid, truth, detected)
            # the state flags a contact within two pushes of the pdc rise (the first push after
            # the onset may still pass: the history mean averages in the idle values)
            for t in long:
                first = min(d[0] for d in detected if _overlaps(t, [d]))
                assert first <= t[0] + 2 * 25, (name, sid, t, first)


@needs_penn
def test_real_recording_situation_5_and_the_manual_reset(
    penn: Penn,
) -> None:
    s, _ = penn["bouncy_foam_01.bag"]["bt1"]
    thesis = PipelineConfig(auto_reset_pushes=0)  # without the automatic reset of issue 13
    r = replay(s, config=thesis)
    # after the last squeeze one electrode stays ~17 counts off the others: the machine keeps
    # assuming contact to the end (situation 5) ...
    assert r.contact[-1]
    last = contact_intervals(r)[-1]
    assert last[1] == len(r)
    # ... until the runtime's reset service is called, here 46 s into the recording
    t_reset = int(s.t_ns[0]) + 46_000_000_000
    m = replay(s, config=PipelineConfig(manual_resets_ns=(t_reset,), auto_reset_pushes=0))
    i = int(np.searchsorted(s.t_ns, t_reset))
    np.testing.assert_array_equal(m.manual_reset_indices, [i])
    assert not m.contact[i:].any()
    assert np.abs(m.normalized_electrodes[i:]).max() <= 3.0
    assert np.abs(m.normalized_pdc[i:]).max() <= 2.0
