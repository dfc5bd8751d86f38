"""contact(): hysteresis on the tared pdc, by hand; the streaming detector equals the batch
one; on simulated grasps it follows the true force within 30 ms (onset) and 100 ms (release);
on idle data, simulated and real, it does not fire."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from builders import stream_from_arrays
from conftest import PENN, PENN_FILES, needs_penn

from biotac_calib.core.errors import OptionError
from biotac_calib.pipeline import contact_intervals as index_intervals
from biotac_calib.pipeline import replay
from biotac_calib.pipeline.contact_detector import (
    DEFAULT_CONTACT,
    ContactConfig,
    ContactDetector,
    contact_intervals,
    contact_states,
)
from biotac_calib.pipeline.streaming import StreamingPipeline
from biotac_calib.sim.coldstart import build_coldstart
from biotac_calib.sim.grasp_scenario import build_grasp
from biotac_calib.sim.model import DEFAULT_CONSTANTS

T, F = True, False


def _both(x: list[float], config: ContactConfig) -> list[bool]:
    """The batch states, after checking the streaming detector gives the same."""
    batch = contact_states(np.asarray(x), config).tolist()
    det = ContactDetector(config)
    assert [det.step(v) for v in x] == batch
    return batch


# ---------------------------------------------------------------------------- by hand


def test_hysteresis_by_hand() -> None:
    plain = ContactConfig(on_counts=2.25, off_counts=1.5, min_contact_samples=0)
    x = [0.0, 2.0, 2.25, 1.6, 1.5, 1.49, 3.0, -4.0, 2.2, 2.3, float("nan"), 1.0]
    # 2.0 is in the band (no onset), 2.25 >= on; 1.6 and 1.5 hold, 1.49 < off releases;
    # -4 releases; 2.2 in the band stays released; NaN holds; 1.0 releases
    assert _both(x, plain) == [F, F, T, T, T, F, T, F, F, T, T, F]
    # held for 3 samples after an onset: 1.49 is 3 samples after the onset at 2 (released),
    # the negative -4 releases at any age, 1.0 is 2 samples after the onset at 9 (held)
    held = ContactConfig(on_counts=2.25, off_counts=1.5, min_contact_samples=3)
    assert _both(x, held) == [F, F, T, T, T, F, T, F, F, T, T, T]


def test_debounce_by_hand() -> None:
    cfg = ContactConfig(on_counts=2.5, off_counts=1.5, onset_samples=2, release_samples=2,
                        min_contact_samples=0)
    x = [3.0, 1.0, 3.0, 3.0, 1.0, 2.0, 1.0, 1.0, 3.0, -1.0, 3.0, 3.0]
    # one sample above is no onset, two are (at 3); 1, 2 (band), 1 is one below in a row,
    # the next 1 the second (release at 7); -1 is no contact; 3, 3 at 10, 11: onset at 11
    assert _both(x, cfg) == [F, F, F, T, T, T, T, F, F, F, F, T]


def test_negative_tared_pdc_is_never_contact() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 6.0, 5000)
    for cfg in (DEFAULT_CONTACT, ContactConfig(on_counts=4.0, off_counts=0.5, release_samples=5,
                                               min_contact_samples=20)):
        states = contact_states(x, cfg)
        assert states.any() and not states[x < 0].any()
        assert not contact_states(-np.abs(x), cfg).any()


def test_streaming_equals_batch_on_random_walks() -> None:
    rng = np.random.default_rng(11)
    for _ in range(200):
        n = int(rng.integers(1, 500))
        x = np.cumsum(rng.normal(0.0, 0.8, n))
        x[rng.random(n) < 0.02] = np.nan
        on = float(rng.uniform(0.5, 4.0))
        cfg = ContactConfig(on_counts=on, off_counts=float(rng.uniform(0.1, on * 0.99)),
                            onset_samples=int(rng.integers(1, 4)),
                            release_samples=int(rng.integers(1, 4)),
                            min_contact_samples=int(rng.integers(0, 8)))
        det = ContactDetector(cfg)
        stream = [det.step(v) for v in x.tolist()]
        np.testing.assert_array_equal(stream, contact_states(x, cfg))
        det.reset()
        assert det.contact is False and [det.step(v) for v in x[:20].tolist()] == stream[:20]
    assert contact_states(np.zeros(0)).shape == (0,)


@pytest.mark.parametrize(("field", "value", "match"), [
    ("on_counts", 0.0, "> 0"), ("on_counts", float("nan"), "finite"), ("on_counts", "3", "finite"),
    ("off_counts", -1.0, "> 0"), ("off_counts", 2.25, "below on_counts"),
    ("onset_samples", 0, "1..100"), ("release_samples", 1.5, "1..100"),
    ("min_contact_samples", -1, "0..100"), ("onset_samples", True, "1..100"),
])
def test_config_refuses_bad_values_naming_the_field(field: str, value: Any, match: str) -> None:
    with pytest.raises(OptionError, match=match) as err:
        ContactConfig(**{field: value})
    assert err.value.parameter == field and f"`{field}`" in str(err.value)


def test_contact_intervals_by_hand() -> None:
    t = np.array([0, 10, 20, 30, 40, 50], dtype=np.int64)
    assert contact_intervals([F, T, T, F, T, T], t) == [(10, 30), (40, None)]
    assert contact_intervals([T, F, F, F, F, F], t) == [(0, 10)]
    assert contact_intervals([F] * 6, t) == []
    assert contact_intervals(np.zeros(0, bool), np.zeros(0, np.int64)) == []
    with pytest.raises(ValueError, match="t_ns"):
        contact_intervals([T, F], t)


# ------------------------------------------------------------------- simulated grasps

TOUCH_N = DEFAULT_CONSTANTS.contact_threshold_n
"""0.05 N: the simulator's touch threshold, the latency reference."""


def _slope(f: np.ndarray, t_s: np.ndarray, a: int, b: int) -> float:
    """Mean rate of the force from sample a to b (N/s)."""
    return float((f[b] - f[a]) / (t_s[b] - t_s[a]))


@pytest.mark.parametrize("seed", [0, 5])
def test_latency_on_simulated_grasps(seed: int) -> None:
    """Latency reference: the first sample time whose true force exceeds 0.05 N (the sim holds
    the force constant over a sample period) and, at the release, the first sample time whose
    force is back at or below it. Onset latency = the first sample time contact() says
    contact minus the former; release latency = the first sample time it says no contact
    minus the latter. A rise counts as fast (>= 1 N/s) by its mean rate over the 40 ms from
    the sample before the reference on; the raised-cosine rises start slowly."""
    syn = build_grasp(seed=seed, grasps=12)
    t_ns = syn.stamps_ns
    t_s = (t_ns - t_ns[0]) / 1e9
    onset_ms: list[float] = []
    release_ms: list[float] = []
    for sid in ("ff", "th"):
        c, force = syn.counts[sid], syn.contacts[sid].force_n
        alpha = np.asarray(syn.truth["sensors"][sid]["alpha"])
        pipe, det = StreamingPipeline(alpha=alpha), ContactDetector()
        states, machine = np.zeros(len(c), bool), np.zeros(len(c), bool)
        for i in range(len(c)):  # the controller's path: pipeline -> contact() per sample
            out = pipe.step(c.electrodes[i], int(c.pdc[i]), int(c.tdc[i]), int(t_ns[i]))
            states[i] = det.step(out.normalized_pdc)
            machine[i] = out.state_contact
        r = replay(stream_from_arrays(c.electrodes, c.pdc, c.tdc, t_ns=t_ns), alpha=alpha)
        np.testing.assert_array_equal(states, contact_states(r.normalized_pdc))

        touches = index_intervals(force > TOUCH_N)
        truth = [p for p in syn.truth["presses"] if p["sensor"] == sid]
        assert len(touches) == len(truth) == 12
        found = index_intervals(states)
        assert len(found) == 12  # one per press: no split, no false onset between presses
        for (a, b), (s, e), press in zip(touches, found, truth, strict=True):
            assert press["start_t_ns"] <= t_ns[a] and t_ns[b] <= press["end_t_ns"] + 20_000_000
            lat_on = (t_ns[s] - t_ns[a]) / 1e6
            lat_off = (t_ns[e] - t_ns[b]) / 1e6
            if _slope(force, t_s, a - 1, a + 3) >= 1.0:
                assert lat_on <= 30.0, (sid, press["grasp"], lat_on)
                onset_ms.append(lat_on)
            assert 0.0 <= lat_off <= 100.0, (sid, press["grasp"], lat_off)
            release_ms.append(lat_off)
            # the state machine flags the same press later and lets it go much later
            m = [iv for iv in index_intervals(machine) if iv[0] < b + 200 and a - 20 < iv[1]]
            assert m and m[0][0] >= s and m[-1][1] > e + 50
    assert len(onset_ms) >= 18  # most rises are fast; the latency bound was checked on them
    assert np.median(onset_ms) <= 10.0 and np.median(release_ms) <= 60.0


def test_no_onset_on_simulated_idle_fingers() -> None:
    # a warm-up from power-on (the fastest drift of the tared pdc between offset resets) and
    # the fingers that stay idle during the grasps
    cold = build_coldstart(seed=2, minutes=5.0)
    grasps = build_grasp(seed=0, grasps=12)
    minutes = 0.0
    for syn, fingers in ((cold, ("ff", "mf", "rf", "lf", "th")), (grasps, ("mf", "rf", "lf"))):
        for sid in fingers:
            c = syn.counts[sid]
            r = replay(stream_from_arrays(c.electrodes, c.pdc, c.tdc, t_ns=syn.stamps_ns))
            assert not contact_states(r.normalized_pdc).any(), sid
            assert np.abs(r.normalized_pdc).max() > 1.0  # the noise is there
            minutes += len(c) / 6000
    assert minutes > 30


# --------------------------------------------------------------------- real recordings


def _idle_stretches(pdc: np.ndarray, machine: np.ndarray) -> np.ndarray:
    """Samples of a real recording taken as idle: the state machine idle, not in the 1 s
    before its contacts, and neither 1 s before nor 0.5 s after a tared pdc of 10 counts or
    more (a touch the machine missed between checkpoints, or its approach)."""
    ok = ~machine
    for a, _ in index_intervals(machine):
        ok[max(0, a - 100):a] = False
    for i in np.flatnonzero(np.abs(pdc) >= 10.0).tolist():
        ok[max(0, i - 100):i + 50] = False
    return ok


@needs_penn
def test_no_false_onset_on_idle_real_recordings_and_every_contact_found() -> None:
    from biotac_calib.ingest import read_recording

    idle_samples = 0
    for name in sorted(PENN_FILES):
        for sid, s in read_recording([PENN / name]).sensors.items():
            r = replay(s)
            states = contact_states(r.normalized_pdc)
            idle = _idle_stretches(r.normalized_pdc, r.contact)
            onsets = np.flatnonzero(np.diff(states.astype(np.int8), prepend=np.int8(0)) == 1)
            assert not idle[onsets].any(), (name, sid, s.t_ns[onsets[idle[onsets]]])
            idle_samples += int(idle.sum())
            # every contact the state machine flags, contact() has too, and earlier
            ours = index_intervals(states)
            for a, b in index_intervals(r.contact):
                hits = [iv for iv in ours if iv[0] < b and a < iv[1]]
                assert hits and hits[0][0] <= a, (name, sid, a)
    assert idle_samples / 6000 > 2.5  # minutes of idle data looked at
