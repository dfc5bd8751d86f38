"""The automatic reset of a stuck offset (issue 13; the thesis' situation 5, which it leaves to a
manual reset): the rule by hand, the fast machine equals the per-sample loop on random streams
with stuck offsets, the streaming pipeline equals replay with auto resets, 0 is the thesis'
machine as it was, and a release whose electrode baseline is shifted recovers within 2.5 s; the
replay job's two kinds of contact intervals and its figure."""

from __future__ import annotations

from collections import deque

import numpy as np
import numpy.typing as npt
import pytest
from builders import stream_from_arrays, synthetic_stream
from conftest import PENN, PENN_FILES, needs_penn
from hypothesis import given, settings
from hypothesis import strategies as st

from biotac_calib.core.errors import OptionError, UsageError
from biotac_calib.ingest import SensorStream
from biotac_calib.jobs.replay_job import ReplayTrace, auto_reset_notes, replay_summary, summary_text
from biotac_calib.options import ReplayOptions
from biotac_calib.pipeline import PipelineConfig, ReplayResult, contact_intervals, replay
from biotac_calib.pipeline.contact_detector import contact_states
from biotac_calib.pipeline.normalization import NormalizationResult, normalize, normalize_reference
from biotac_calib.pipeline.streaming import PipelineSample, StreamingPipeline

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)

THESIS = PipelineConfig(auto_reset_pushes=0)

FIELDS = ("electrodes", "pdc", "contact", "reset_indices", "manual_reset_indices",
          "auto_reset_indices", "offset_index")


def _both(e: np.ndarray, p: np.ndarray, config: PipelineConfig,
          t_ns: np.ndarray | None = None) -> NormalizationResult:
    """``normalize``, checked field by field against ``normalize_reference``."""
    fast = normalize(e, p, t_ns=t_ns, config=config)
    ref = normalize_reference(e, p, t_ns=t_ns, config=config)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name), err_msg=name)
    return fast


def thesis_machine(e: npt.ArrayLike, p: npt.ArrayLike, *, config: PipelineConfig,
                   t_ns: npt.ArrayLike | None = None) -> dict[str, np.ndarray]:
    """The state machine as it was before issue 13 (``normalize_reference`` at 106c30b, kept
    here verbatim in its decisions): what ``auto_reset_pushes = 0`` must reproduce."""
    e = np.asarray(e, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    n = p.shape[0]
    manual: set[int] = set()
    if config.manual_resets_ns:
        idx = np.searchsorted(np.asarray(t_ns), np.asarray(config.manual_resets_ns), side="left")
        manual = set(idx[idx < n].tolist())
    contact = np.zeros(n, dtype=bool)
    offset_index = np.zeros(n, dtype=np.int64)
    resets: list[int] = []
    history: deque[float] = deque(maxlen=config.history)
    state, off = False, 0
    for i in range(n):
        reset = False
        if (i + 1) % config.skip == 0:
            tared_e = e[i] - e[off]
            history.append(float(p[i] - p[off]))
            ok = (sum(history) / len(history) < config.pdc_threshold
                  and float(tared_e.max() - tared_e.min()) < config.electrode_threshold)
            if not ok:
                state = True
            elif len(history) == config.history:
                reset = True
        if i in manual:
            reset = True
        if reset:
            off = i
            history.clear()
            state = False
            resets.append(i)
        contact[i] = state
        offset_index[i] = off
    return {"contact": contact, "reset_indices": np.asarray(resets, np.int64),
            "offset_index": offset_index}


# --------------------------------------------------------------------------- the option


@pytest.mark.parametrize("bad", [-1, 2.5, True, float("nan"), "6"])
def test_auto_reset_pushes_must_be_a_count(bad: object) -> None:
    with pytest.raises(UsageError, match="`auto_reset_pushes`"):
        PipelineConfig(auto_reset_pushes=bad)  # type: ignore[arg-type]
    with pytest.raises((UsageError, OptionError), match="auto_reset_pushes"):
        ReplayOptions(auto_reset_pushes=bad)  # type: ignore[arg-type]


def test_the_default_is_six_pushes_everywhere() -> None:
    assert PipelineConfig().auto_reset_pushes == ReplayOptions().auto_reset_pushes == 6
    assert PipelineConfig(auto_reset_pushes=3.0).auto_reset_pushes == 3  # type: ignore[arg-type]
    assert ReplayOptions(auto_reset_pushes=0).config(0).auto_reset_pushes == 0


# ------------------------------------------------------------------------------ by hand

SMALL = PipelineConfig(skip=2, history=2, pdc_threshold=5.0, electrode_threshold=15.0,
                       auto_reset_pushes=3)
"""Checkpoints at samples 1, 3, 5, ...; a full history after two pushes; 3 stuck pushes."""


def _stuck(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A press at samples 4..9 (pdc +50, electrode 1 +100), after it electrode 1 stays +40."""
    p = np.full(n, 100.0)
    p[4:10] = 150.0
    e = np.tile([50.0, 60.0], (n, 1))
    e[4:10, 0] += 100.0
    e[10:, 0] += 40.0
    return e, p


def test_a_stuck_offset_is_reset_after_k_pushes_by_hand() -> None:
    n = 24
    e, p = _stuck(n)
    r = _both(e, p, SMALL)
    # cp3 [0, 0] resets (idle); cp5..cp11 the pdc part fails (means 50, 50, 50, 25); cp13 [0, 0]
    # passes while electrode 1 is 40 off: 1; cp15: 2; cp17: 3 -> reset at 17, as a manual one;
    # the offset holds the +40, so cp21 [0, 0] passes both parts: the thesis' reset
    np.testing.assert_array_equal(r.reset_indices, [3, 17, 21])
    np.testing.assert_array_equal(r.auto_reset_indices, [17])
    assert r.manual_reset_indices.size == 0
    assert contact_intervals(r.contact) == [(5, 17)]
    assert np.all(r.electrodes[17:] == 0) and np.all(r.pdc[17:] == 0)
    # 0: the thesis' machine, stuck to the end
    off = _both(e, p, PipelineConfig(skip=2, history=2, auto_reset_pushes=0))
    np.testing.assert_array_equal(off.reset_indices, [3])
    assert off.auto_reset_indices.size == 0 and contact_intervals(off.contact) == [(5, n)]


def test_a_push_whose_pdc_part_fails_starts_the_count_again() -> None:
    n = 26
    e, p = _stuck(n)
    p[15] = 120.0  # cp15 [0, 20] mean 10 fails, cp17 [20, 0] fails; cp19, 21, 23 -> 23
    r = _both(e, p, SMALL)
    np.testing.assert_array_equal(r.auto_reset_indices, [23])
    assert contact_intervals(r.contact) == [(5, 23)]
    # a negative mean counts as passing (situation 6)
    q = p.copy()
    q[10:] = 60.0
    neg = _both(e, q, SMALL)
    np.testing.assert_array_equal(neg.auto_reset_indices, [17])
    np.testing.assert_array_equal(neg.pdc[10:17], -40.0)


def test_a_manual_reset_at_the_same_sample_is_the_manual_one() -> None:
    n = 24
    e, p = _stuck(n)
    t_ns = np.arange(n, dtype=np.int64) * 10
    cfg = PipelineConfig(skip=2, history=2, auto_reset_pushes=3, manual_resets_ns=(170,))
    r = _both(e, p, cfg, t_ns)
    np.testing.assert_array_equal(r.reset_indices, [3, 17, 21])
    np.testing.assert_array_equal(r.manual_reset_indices, [17])
    assert r.auto_reset_indices.size == 0
    # a manual reset before the count is reached starts a new history: no auto reset
    early = PipelineConfig(skip=2, history=2, auto_reset_pushes=3, manual_resets_ns=(140,))
    m = _both(e, p, early, t_ns)
    np.testing.assert_array_equal(m.reset_indices, [3, 14, 17, 21])
    np.testing.assert_array_equal(m.manual_reset_indices, [14])
    assert m.auto_reset_indices.size == 0


# ------------------------------------------------------------------- random stuck streams


def _random_stream(seed: int, n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Idle noise with presses, pdc steps and electrode baseline shifts (stuck offsets)."""
    rng = np.random.default_rng(seed)
    p = rng.normal(0.0, 1.0, n)
    e = rng.normal(0.0, 1.0, (n, k))
    level_p, level_e, i = 0.0, np.zeros(k), 0
    while i < n:
        length, kind = int(rng.integers(1, 80)), int(rng.integers(0, 4))
        if kind == 1:
            level_p = float(rng.normal(0.0, 8.0))
        elif kind == 2:
            level_e = level_e + rng.normal(0.0, 12.0, k)
        elif kind == 3:
            p[i:i + length] += rng.uniform(5.0, 80.0)
            e[i:i + length] += rng.normal(0.0, 30.0, k)
        p[i:i + length] += level_p
        e[i:i + length] += level_e
        i += length
    return e, p


@settings(max_examples=250, deadline=None, derandomize=True, database=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 900), k=st.integers(1, 4),
       skip=st.integers(1, 6), history=st.integers(1, 6), pushes=st.integers(0, 12),
       e_th=st.floats(5.0, 25.0), manual=st.lists(st.integers(0, 900), max_size=3))
def test_fast_machine_equals_the_loop_on_random_stuck_streams(
        seed: int, n: int, k: int, skip: int, history: int, pushes: int, e_th: float,
        manual: list[int]) -> None:
    e, p = _random_stream(seed, n, k)
    t_ns = np.arange(n, dtype=np.int64) * 10
    cfg = PipelineConfig(skip=skip, history=history, electrode_threshold=e_th,
                         auto_reset_pushes=pushes, manual_resets_ns=tuple(10 * m for m in manual))
    _both(e, p, cfg, t_ns)


def test_random_streams_have_auto_resets_and_long_counts() -> None:
    # the property above is not vacuous: stuck offsets occur, also past the 32-push Python
    # scan of the fast machine (skip 1, counts of up to 300 pushes)
    found = 0
    for seed in range(40):
        e, p = _random_stream(seed, 3000, 3)
        cfg = PipelineConfig(skip=1, history=2, electrode_threshold=10.0,
                             auto_reset_pushes=int(np.random.default_rng(seed).integers(1, 300)))
        found += _both(e, p, cfg).auto_reset_indices.size
    assert found > 100


def test_zero_is_the_thesis_machine_as_it_was_on_random_streams() -> None:
    for seed in range(30):
        e, p = _random_stream(seed, 2000, 3)
        cfg = PipelineConfig(skip=1 + seed % 5, history=1 + seed % 6, auto_reset_pushes=0)
        r = normalize(e, p, config=cfg)
        old = thesis_machine(e, p, config=cfg)
        for name, want in old.items():
            np.testing.assert_array_equal(getattr(r, name), want, err_msg=name)
        assert r.auto_reset_indices.size == 0


# ------------------------------------------------------- a synthetic stuck release, replayed

RELEASE_S = 24.0
"""``synthetic_stream``'s first press ends here (a 4 s press every 30 s from 20 s)."""


def _shifted_release(seed: int = 3) -> tuple[SensorStream, np.ndarray]:
    """One minute of ``synthetic_stream`` whose electrodes 3, 8 and 12 settle about 20 counts
    away from their old baseline after the release at 24 s, for good."""
    s, alpha = synthetic_stream("ff", minutes=1.0, seed=seed)
    t = (s.t_ns - s.t_ns[0]) / 1e9
    e = s.electrodes.astype(np.float64)
    e[np.ix_(t >= RELEASE_S, [2, 7, 11])] += [20.0, -18.0, 22.0]
    return stream_from_arrays(e, s.pdc, s.tdc, sensor_id="ff"), alpha


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_shifted_electrode_baseline_recovers_within_2_5_s_of_the_release(seed: int) -> None:
    s, alpha = _shifted_release(seed)
    t = (s.t_ns - s.t_ns[0]) / 1e9
    stuck = replay(s, alpha=alpha, config=THESIS)
    # the thesis' machine: in contact from the first press to the end (situation 5)
    assert contact_intervals(stuck)[-1][1] == len(s)
    assert stuck.offset_reset_indices.size and t[stuck.offset_reset_indices[-1]] < 20.5
    r = replay(s, alpha=alpha)
    assert r.auto_reset_indices.size == 1
    i = int(r.auto_reset_indices[0])
    # the history refills (HISTORY - 1 pushes), then K pushes, one push of phase at most
    assert RELEASE_S < t[i] <= RELEASE_S + 2.5
    assert not r.contact[i:np.searchsorted(t, 50.0)].any()
    quiet = (t >= t[i]) & (t < 50.0)
    assert np.abs(r.normalized_electrodes[quiet]).max() <= 4.0
    assert np.abs(r.normalized_pdc[quiet]).max() <= 3.0
    # the second press is seen by both, and contact() has both presses as they happen
    assert len(contact_intervals(r)) == 2
    touch = [(t[a], t[b]) for a, b in contact_intervals(contact_states(r.normalized_pdc))]
    for start, stop in ((20.0, 24.0), (50.0, 54.0)):
        assert any(start <= a <= start + 0.1 and stop <= b <= stop + 0.1 for a, b in touch)


def _samples(s: SensorStream, pipe: StreamingPipeline) -> list[PipelineSample]:
    return [pipe.step(s.electrodes[i], int(s.pdc[i]), int(s.tdc[i]), int(s.t_ns[i]))
            for i in range(len(s))]


def assert_stream_is_replay(out: list[PipelineSample], r: ReplayResult) -> None:
    """Every sample of the streaming pipeline equals replay's, the auto resets included."""
    for name, want in (("normalized_pdc", r.normalized_pdc), ("state_contact", r.contact)):
        np.testing.assert_array_equal([getattr(o, name) for o in out], want, err_msg=name)
    np.testing.assert_array_equal(np.array([o.normalized_electrodes for o in out]),
                                  r.normalized_electrodes)
    np.testing.assert_array_equal(np.flatnonzero([o.offset_reset for o in out]),
                                  r.offset_reset_indices)
    np.testing.assert_array_equal(np.flatnonzero([o.auto_reset for o in out]),
                                  r.auto_reset_indices)


@pytest.mark.parametrize("pushes", [0, 1, 3, 6])
def test_the_streaming_pipeline_resets_a_stuck_offset_as_replay_does(pushes: int) -> None:
    s, alpha = _shifted_release()
    cfg = PipelineConfig(auto_reset_pushes=pushes)
    r = replay(s, alpha=alpha, config=cfg)
    assert (r.auto_reset_indices.size > 0) == (pushes > 0)
    assert_stream_is_replay(_samples(s, StreamingPipeline(alpha=alpha, config=cfg)), r)


def test_the_streaming_pipeline_with_a_manual_reset_on_the_auto_reset() -> None:
    s, alpha = _shifted_release()
    i = int(replay(s, alpha=alpha).auto_reset_indices[0])
    cfg = PipelineConfig(manual_resets_ns=(int(s.t_ns[i]),))
    r = replay(s, alpha=alpha, config=cfg)
    np.testing.assert_array_equal(r.manual_reset_indices, [i])
    assert r.auto_reset_indices.size == 0
    assert_stream_is_replay(_samples(s, StreamingPipeline(alpha=alpha, config=cfg)), r)


# ------------------------------------------------------------- the job's summary and figure


def test_summary_and_trace_report_both_kinds_of_contacts_and_the_auto_reset() -> None:
    s, alpha = _shifted_release()
    r = replay(s, alpha=alpha)
    t0 = int(s.t_ns[0])
    t = (s.t_ns - t0) / 1e9
    out = replay_summary(r, t0_ns=t0)
    touch = contact_intervals(contact_states(r.normalized_pdc))
    assert out["contacts_s"] == [[round(float(t[a]), 6), round(float(t[b - 1]), 6)]
                                 for a, b in touch]
    assert out["state_contacts_s"] == [[round(float(t[a]), 6), round(float(t[b - 1]), 6)]
                                       for a, b in contact_intervals(r)]
    # contact() releases the first press within 0.1 s; the state machine 2.5 s later
    assert out["contacts_s"][0][1] < RELEASE_S + 0.1
    assert out["state_contacts_s"][0][1] > RELEASE_S + 1.0
    assert out["auto_resets"] == 1
    assert out["auto_reset_s"] == [round(float(t[r.auto_reset_indices[0]]), 6)]
    assert out["offset_resets"] == r.offset_reset_indices.size
    notes = auto_reset_notes({"ff": out}, pushes=6)
    assert len(notes) == 1 and notes[0].startswith(
        f"warning: ff: stuck offset reset at {out['auto_reset_s'][0]:.3f} s")
    lines = summary_text({"ff": out}).splitlines()
    assert lines[0].startswith(f"ff: {len(touch)} contact(s), 2 of the state machine, "
                               f"{r.offset_reset_indices.size} offset reset(s) (1 of a stuck "
                               "offset), idle pdc median")
    assert sum(line.startswith("    contact ") for line in lines) == len(touch)
    assert sum(line.startswith("    state ") for line in lines) == 2
    tr = ReplayTrace.of(r, t0_ns=t0)
    np.testing.assert_array_equal(tr.contacts_s, np.asarray(out["contacts_s"]))
    np.testing.assert_array_equal(tr.state_contacts_s, np.asarray(out["state_contacts_s"]))
    np.testing.assert_array_equal(tr.auto_reset_t_s, t[r.auto_reset_indices])
    back = ReplayTrace.from_arrays("ff", tr.to_arrays())
    np.testing.assert_array_equal(back.state_contacts_s, tr.state_contacts_s)
    np.testing.assert_array_equal(back.auto_reset_t_s, tr.auto_reset_t_s)


def test_the_figure_shades_contact_marks_the_state_and_the_auto_reset() -> None:
    from matplotlib.collections import PolyCollection

    from biotac_calib.plots.pipeline_figures import replay_figure

    s, alpha = _shifted_release()
    tr = ReplayTrace.of(replay(s, alpha=alpha), t0_ns=int(s.t_ns[0]))
    fig = replay_figure(tr)
    ax = fig.axes[3]  # normalized pdc
    shaded = [c for c in ax.collections if c.get_label() == "contact()"]
    assert len(shaded) == 1  # one legend entry: the spans are one collection
    assert len(shaded[0].get_paths()) == len(tr.contacts_s)
    spans = [c for c in ax.collections if isinstance(c, PolyCollection)
             and c.get_label() == "state machine contact"]
    assert len(spans) == 1 and len(spans[0].get_paths()) == len(tr.state_contacts_s) == 2
    stuck = [line for line in ax.lines if line.get_label() == "stuck offset reset"]
    assert len(stuck) == 1 and stuck[0].get_marker() == "v"
    np.testing.assert_array_equal(stuck[0].get_xdata(), tr.auto_reset_t_s)
    assert fig.get_suptitle() == (f"ff: {len(tr.contacts_s)} contact(s), 2 of the state machine, "
                                  f"{tr.reset_t_s.size} offset reset(s) (1 of a stuck offset)")
    import matplotlib.pyplot as plt

    plt.close(fig)


# -------------------------------------------------------------------- the Penn recordings

REST_BAND = 3.0
"""Counts above the rest level the raw pdc may be and still be at rest: its idle noise spans -1
to +2 counts around the median of the first 2 s on all ten Penn sensors."""
CLEAR = 15.0
"""Counts above the first 2 s median that are a press whatever the rest level did since."""
EDGE = 10
"""Samples (0.1 s) around a press that are not idle: the EMA's tail and the pdc's first rise."""
MIN_PRESS_S = 0.25


def rest_mask(pdc: npt.ArrayLike) -> np.ndarray:
    """Samples where the raw pdc is within its rest noise.

    The rest level drifts by a few counts (after a long hold the pdc settles up to 5 counts
    below its start, and creeps back), so each stretch between two clear presses (more than
    ``CLEAR`` above the median of the first 2 s) has its own: the median raw pdc over it. At
    rest is at most ``REST_BAND`` above it; a clear press is never at rest.
    """
    p = np.asarray(pdc, np.float64)
    clear = contact_intervals(p - np.median(p[:200]) > CLEAR)
    level = np.full(p.size, -np.inf)
    edges = [0, *[x for ab in clear for x in ab], p.size]
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if b > a:
            level[a:b] = np.median(p[a:b])
    return np.asarray(p <= level + REST_BAND)


def presses(rest: np.ndarray, t_s: np.ndarray) -> list[tuple[int, int]]:
    """The raw pdc's presses of at least ``MIN_PRESS_S``: ``[onset, release)`` sample ranges,
    the release being the first sample back at rest."""
    return [(a, b) for a, b in contact_intervals(~rest)
            if (t_s[b] if b < t_s.size else t_s[-1]) - t_s[a] >= MIN_PRESS_S]


def release_lag_s(touch: np.ndarray, rest: np.ndarray, t_s: np.ndarray) -> list[float]:
    """Per contact() contact, how long it lasted past the moment the raw pdc was back at rest
    (past its own onset if it began at rest; 0 if it ended before the rest)."""
    idx = np.arange(rest.size)
    rest_since = np.maximum.accumulate(np.where(rest, 0, idx + 1))
    out = []
    for a, b in contact_intervals(touch):
        end = t_s[b] if b < t_s.size else t_s[-1]
        out.append(float(end - t_s[max(rest_since[b - 1], a)]) if rest[b - 1] else 0.0)
    return out


def quiet(rest: np.ndarray) -> np.ndarray:
    """At rest, and ``EDGE`` samples or more from any sample that is not."""
    from scipy.ndimage import binary_erosion

    return np.asarray(binary_erosion(rest, structure=np.ones(2 * EDGE + 1, bool),
                                     border_value=1))


PennRun = dict[tuple[str, str], tuple[SensorStream, ReplayResult, ReplayResult]]
"""(recording, sensor) -> (stream, replay with the auto reset, replay without)."""


@pytest.fixture(scope="module")
def penn_runs() -> PennRun:
    from biotac_calib.ingest import read_recording

    out: PennRun = {}
    for name in sorted(PENN_FILES):
        rec = read_recording([PENN / name])
        for sid, s in rec.sensors.items():
            out[name, sid] = (s, replay(s), replay(s, config=THESIS))
    return out


def _t(s: SensorStream) -> np.ndarray:
    return np.asarray((s.t_ns - s.t_ns[0]) / 1e9)


@needs_penn
def test_penn_every_press_of_a_quarter_second_is_found(penn_runs: PennRun) -> None:
    for key, (s, r, _) in penn_runs.items():
        t = _t(s)
        pressed = presses(rest_mask(s.pdc), t)
        assert len(pressed) >= 2, key  # a hold and a squeeze on every sensor
        touch = contact_intervals(contact_states(r.normalized_pdc))
        for a, b in pressed:
            assert any(x < b and a < y for x, y in touch), (key, t[a], t[b - 1])


@needs_penn
def test_penn_no_contact_lasts_half_a_second_past_the_raw_release(penn_runs: PennRun) -> None:
    for key, (s, r, off) in penn_runs.items():
        rest, t = rest_mask(s.pdc), _t(s)
        for run in (r, off):
            assert max(release_lag_s(contact_states(run.normalized_pdc), rest, t)) <= 0.5, key


@needs_penn
def test_penn_idle_normalized_pdc_stays_within_3_counts(penn_runs: PennRun) -> None:
    worst_thesis = 0.0
    for key, (s, r, off) in penn_runs.items():
        rest, t = rest_mask(s.pdc), _t(s)
        q = quiet(rest)
        last_release = np.full(t.size, -np.inf)
        for _, b in presses(rest, t):
            last_release[b:] = t[b] if b < t.size else np.inf
        # idle: at rest, and the 2.5 s a stuck offset takes to be reset are over
        settled = q & (t - last_release >= 2.5)
        assert settled.sum() > 0.3 * t.size, key
        assert np.abs(r.normalized_pdc[settled]).max() <= 3.0, key
        worst_thesis = max(worst_thesis, float(np.abs(off.normalized_pdc[settled]).max()))
        # where the state machine says idle, with or without the auto reset
        for run in (r, off):
            assert np.abs(run.normalized_pdc[q & ~run.contact]).max() <= 3.0, key
    # without it, cork_01.bag bt1 rests ~15 counts below its stuck offset for 6 s
    assert worst_thesis > 10.0


@needs_penn
def test_penn_stuck_offsets_are_reset_within_2_5_s_of_the_release(penn_runs: PennRun) -> None:
    stuck_sensors = []
    for key, (s, r, off) in penn_runs.items():
        rest, t = rest_mask(s.pdc), _t(s)
        releases = [b for _, b in presses(rest, t) if b < t.size]
        # the thesis' machine stuck after a release: still in contact 2.5 s later
        stuck = [b for b in releases if off.contact[b:np.searchsorted(t, t[b] + 2.5)].all()]
        autos = r.auto_reset_indices.tolist()
        assert len(autos) == len(stuck), (key, [t[b] for b in stuck], t[autos])
        for b, i in zip(stuck, autos, strict=True):
            assert t[b] < t[i] <= t[b] + 2.5, (key, t[b], t[i])
        # with the auto reset the state machine is idle within 2.5 s of every release
        for b in releases:
            assert not r.contact[b:].all() and t[b + int(np.argmin(r.contact[b:]))] <= t[b] + 2.5
        if stuck:
            stuck_sensors.append(key)
    assert ("bouncy_foam_01.bag", "bt1") in stuck_sensors
    # the known case: the third press of bouncy_foam_01.bag bt1 ends at ~44 s, never idle again
    s, r, off = penn_runs["bouncy_foam_01.bag", "bt1"]
    t = _t(s)
    assert off.contact[-1] and contact_intervals(off)[-1][1] == len(s)
    assert r.auto_reset_indices.size == 1 and 43.7 < t[r.auto_reset_indices[0]] < 46.3
    assert not r.contact[r.auto_reset_indices[0]:].any()
    assert np.abs(r.normalized_electrodes[r.auto_reset_indices[0]:]).max() <= 3.0


@needs_penn
def test_penn_no_auto_reset_reproduces_todays_state_intervals(penn_runs: PennRun) -> None:
    for key, (_, _, off) in penn_runs.items():
        old = thesis_machine(off.filtered_electrodes, off.filtered_pdc, config=THESIS)
        for name, want in old.items():
            got = off.offset_reset_indices if name == "reset_indices" else getattr(off, name)
            np.testing.assert_array_equal(got, want, err_msg=f"{key} {name}")
        assert contact_intervals(off) == contact_intervals(old["contact"])
        assert off.auto_reset_indices.size == 0


@needs_penn
def test_penn_streaming_pipeline_equals_replay_with_auto_resets(penn_runs: PennRun) -> None:
    autos = 0
    for (_name, _sid), (s, r, _) in penn_runs.items():
        assert_stream_is_replay(_samples(s, StreamingPipeline(alpha=None)), r)
        autos += r.auto_reset_indices.size
    assert autos >= 1
