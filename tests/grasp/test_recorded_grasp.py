"""Recorded grasps (issue 22): contact() on sensors other than the built-in one, the phase track's
hysteresis, the wrench of an instrumented object, and a recording with no force truth.

The recordings are ``synth grasp`` sessions (12 grasps, truth beside them): the built-in hand
(seed 0), two other hands (seeds 1 and 2), and seed 0's hand with twice and half the built-in
sensor's noise (``noise_scale``). Targets: no false contact (contacts found == true touches per
finger), onsets within 30 ms and releases within 100 ms of the truth; the noisier sensor's
slowest, lowest-gain rises miss the 30 ms (its thresholds are at 5 sigmas: 0.05 N is about 3 of
its sigmas there), so it is held to 50 ms (docs/decisions.md, "Recorded grasps").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biotac_calib.calibration import Calibration, load_calibration
from biotac_calib.grasp.controller import PHASES
from biotac_calib.grasp.grasp_replay import (
    HOLD_WINDOW_S,
    NO_FORCE_TRUTH,
    GraspReplayRun,
    _phase_list,
    _phase_track,
    grasp_truth,
    replay_grasp_job,
)
from biotac_calib.grasp.grasp_wrench import wrench_events, wrench_normal_force
from biotac_calib.ingest import read_recording
from biotac_calib.outputs.sample_calibration import sample_calibration
from biotac_calib.pipeline.contact_detector import DEFAULT_CONTACT
from biotac_calib.sim.grasp_scenario import grasp

pytestmark = pytest.mark.slow  # end to end on synthetic recordings (docs/decisions.md)

VARIANTS = {"builtin": (0, 1.0), "seed1": (1, 1.0), "seed2": (2, 1.0), "noisy": (0, 2.0),
            "quiet": (0, 0.5)}
ONSET_MAX_MS = {"builtin": 30.0, "seed1": 30.0, "seed2": 30.0, "noisy": 50.0, "quiet": 30.0}


@pytest.fixture(scope="module")
def calibration() -> Calibration:
    return load_calibration(sample_calibration())


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("grasps")
    return {name: grasp(root / f"{name}.bag", seed=seed, noise_scale=scale,
                        wrench=name == "seed1").recording
            for name, (seed, scale) in VARIANTS.items()}


@pytest.fixture(scope="module")
def runs(recordings: dict[str, Path], calibration: Calibration) -> dict[str, GraspReplayRun]:
    return {name: replay_grasp_job(read_recording([p]), calibration, truth=grasp_truth(p))
            for name, p in recordings.items()}


@pytest.mark.parametrize("name", list(VARIANTS))
def test_no_false_contact_and_onsets_and_releases_near_the_truth(
        name: str, runs: dict[str, GraspReplayRun]) -> None:
    run = runs[name]
    assert run.summary["scored_by"] == "truth file"
    for finger in ("ff", "th"):
        s = run.summary["fingers"][finger]
        onset, release = s["onset_error_ms"], s["release_error_ms"]
        # every true touch found, and nothing else
        assert onset["events"] == 12 and onset["missed"] == 0, (name, finger, onset)
        assert len(s["contact_onsets_s"]) == 12 == len(s["contact_releases_s"]), (name, finger)
        assert onset["max_abs"] <= ONSET_MAX_MS[name], (name, finger, onset)
        assert onset["median_abs"] <= 30.0, (name, finger, onset)
        assert release["missed"] == 0 and release["max_abs"] <= 100.0, (name, finger, release)


def test_the_thresholds_follow_each_sensors_noise(runs: dict[str, GraspReplayRun]) -> None:
    def thresholds(name: str, finger: str) -> dict[str, float]:
        return dict(runs[name].summary["fingers"][finger]["contact_thresholds"])

    for finger in ("ff", "th"):
        quiet, builtin, noisy = (thresholds(n, finger) for n in ("quiet", "builtin", "noisy"))
        assert quiet["idle_noise_counts"] < builtin["idle_noise_counts"] < noisy[
            "idle_noise_counts"]
        # the quieter sensor keeps the defaults; the noisier one is at 5 of its sigmas
        assert (quiet["on_counts"], quiet["off_counts"]) == (DEFAULT_CONTACT.on_counts,
                                                             DEFAULT_CONTACT.off_counts)
        assert noisy["on_counts"] == pytest.approx(5 * noisy["idle_noise_counts"], abs=2e-3)
        assert noisy["on_counts"] > 3.0
        # the built-in sensor: the defaults or within 10 % above them
        assert DEFAULT_CONTACT.on_counts <= builtin["on_counts"] <= 1.1 * 2.25
    assert any("contact() thresholds raised" in n for n in runs["noisy"].notes)
    assert "contact() thresholds on" in "\n".join(runs["noisy"].summary_lines())


def test_the_noisy_sensor_blipped_with_the_default_thresholds(
        recordings: dict[str, Path]) -> None:
    """The complaint, reproduced: the fixed defaults see contacts where nothing touches."""
    from biotac_calib.options.pipeline_config import DEFAULT_CONFIG
    from biotac_calib.pipeline.contact_detector import contact_intervals, contact_states
    from biotac_calib.pipeline.replay import replay

    rec = read_recording([recordings["noisy"]])
    for finger in ("ff", "th"):
        s = rec.sensor(finger)
        r = replay(s, alpha=None, config=DEFAULT_CONFIG)
        found = contact_intervals(contact_states(np.asarray(r.normalized_pdc)), s.t_ns)
        assert len(found) > 12 + 3, (finger, len(found))


def _phases(contact: np.ndarray, grip: np.ndarray) -> list[tuple[str, float]]:
    hold_n = round(HOLD_WINDOW_S / 0.01)
    phase = _phase_track(contact, grip, 0.05, hold_n)
    t_s = np.arange(grip.size, dtype=np.float64) * 0.01
    return [(p["name"], p["start_s"]) for p in _phase_list(phase, t_s)]


def test_the_phase_track_holds_a_noisy_grip_and_leaves_on_a_sustained_change() -> None:
    # both fingers in contact for 6 s at 100 Hz; the grip ramps over the first second (0.9 N
    # at 2 s, so sample 99 is at 0.45 N), then holds 0.9 N with +-3 % of ripple (period 7
    # samples: each sample is up to 6 % off the one 0.3 s before, the old rule's band was 5 %)
    n = 600
    k = np.arange(n)
    grip = np.where(k < 100, 0.9 * k / 200, 0.9 * (1 + 0.03 * np.sin(2 * np.pi * k / 7)))
    both = np.ones((n, 2), dtype=bool)
    # the first window wholly in the hold is samples 100..129: holding from 1.29 s, to the end
    assert _phases(both, grip) == [("both_in_contact", 0.0), ("holding", 1.29)]
    # a dip to 0.6 N from 3.00 to 3.49 s: outside twice the band from sample 300, for 30
    # samples at 329 (holding ends there), back in the band at 350 and held again at 379
    dipped = grip.copy()
    dipped[300:350] = 0.6
    assert _phases(both, dipped) == [("both_in_contact", 0.0), ("holding", 1.29),
                                     ("both_in_contact", 3.29), ("holding", 3.79)]
    # a short dip (20 samples) out of the wide band does not end holding
    short = grip.copy()
    short[300:320] = 0.6
    assert _phases(both, short) == [("both_in_contact", 0.0), ("holding", 1.29)]
    # within twice the band (8 % low for 1 s) the grip is still held: hysteresis
    low = grip.copy()
    low[300:400] = 0.9 * 0.92
    assert _phases(both, low) == [("both_in_contact", 0.0), ("holding", 1.29)]
    # the thumb lets go at 4 s: holding ends at once; it touches again at 4.5 s
    released = both.copy()
    released[400:450, 1] = False
    assert _phases(released, grip) == [("both_in_contact", 0.0), ("holding", 1.29),
                                       ("first_contact", 4.0), ("both_in_contact", 4.5),
                                       ("holding", 4.79)]


def test_recorded_grasps_change_phase_once_per_grasp_stage(
        runs: dict[str, GraspReplayRun]) -> None:
    for name, run in runs.items():
        names = [p["name"] for p in run.phases]
        # 12 grasps: open -> contact(s) -> holding -> ... -> open; a slip may leave holding
        # for a while, never back and forth every few samples
        assert 12 <= names.count("holding") <= 18, (name, names.count("holding"))
        assert len(names) <= 12 * 7 + 1, (name, len(names))
        assert names.count("holding") == len([
            i for i in range(1, len(names)) if names[i] == "holding"])
        assert set(names) <= set(PHASES) - {"closing"}


def test_the_normal_force_is_tared_along_the_grip_axis_by_hand() -> None:
    # a grip of 0, 1 and 2 N along a tilted axis, with a bias: exactly the grip back
    axis = np.array([0.6, 0.0, -0.8])
    grip = np.r_[np.zeros(150), np.ones(50), np.full(50, 2.0), np.zeros(150)]
    force = grip[:, None] * axis + np.array([0.3, -0.2, 1.1])
    idle = grip == 0
    got = wrench_normal_force(force, idle, ~idle)
    assert got is not None
    normal, found = got
    np.testing.assert_allclose(found, axis, atol=1e-12)  # compression counts positive
    np.testing.assert_allclose(normal, grip, atol=1e-12)
    assert wrench_normal_force(force[:120], idle[:120], ~idle[:120]) is None  # nothing loaded

    # a rise to 1 N: noise 0.01 N (sigma), threshold max(0.05, 5 sigma) = 0.05 N; the rise is
    # walked back to the first sample above 2 sigma = 0.02 N, the fall forward to the first at
    # or below it
    x = np.tile([0.01, -0.01], 100)
    ramp = np.array([0.015, 0.025, 0.04, 0.08, 0.3, 1.0])
    load = np.r_[x, ramp, np.ones(20), ramp[::-1], x]
    events = wrench_events(load, np.abs(load) < 0.012, 250.0)
    assert events is not None
    rises, falls, sigma, threshold = events
    assert sigma == pytest.approx(0.01) and threshold == pytest.approx(0.05)
    assert rises == [201] and falls == [200 + 6 + 20 + 5]
    # a spike of one sample (4 ms) above the threshold is no rise: a rise needs 20 ms
    spike = np.r_[x, 0.5, x]
    spiked = wrench_events(spike, np.abs(spike) < 0.012, 250.0)
    assert spiked is not None and spiked[0] == []


def test_a_recording_with_a_wrench_is_scored_against_it(
        recordings: dict[str, Path], calibration: Calibration) -> None:
    # the truth file left out: the instrumented object is all there is
    run = replay_grasp_job(read_recording([recordings["seed1"]]), calibration, truth=None)
    assert run.summary["scored_by"] == "wrench"
    w = run.summary["wrench"]
    assert w["rises"] == 12 and w["rate_hz"] == pytest.approx(250.0)
    assert w["noise_n"] == pytest.approx(0.01, rel=0.1)  # ft_noise_n
    ge = w["grip_error_n"]
    assert np.isfinite(ge["mean_abs"]) and ge["samples"] > 1000
    for key in ("onset_error_ms", "release_error_ms"):
        assert w[key]["events"] == 12 and w[key]["missed"] == 0, (key, w[key])
    assert w["onset_error_ms"]["median_abs"] <= 30.0
    assert w["release_error_ms"]["max_abs"] <= 100.0
    assert "onset_error_ms" not in run.summary["fingers"]["ff"]  # no truth per finger
    assert not any(NO_FORCE_TRUTH in n for n in run.notes)
    lines = "\n".join(run.summary_lines())
    assert "grip vs the wrench while holding" in lines and NO_FORCE_TRUTH not in lines

    from biotac_calib.report.run import ReportRun
    from biotac_calib.report.verdicts import ATTENTION, PASS, headline_metrics, verdicts

    report = ReportRun(grasp_replay=run)
    m = headline_metrics(report)
    assert set(m) == set(headline_metrics(ReportRun()))  # the same keys in every run
    assert m["grasp_replay.wrench_grip_error_n"].value == pytest.approx(ge["mean_abs"])
    assert m["grasp_replay.wrench_onset_error_ms"].value == w["onset_error_ms"]["median_abs"]
    assert m["grasp_replay.onset_error_ms"].value is None
    v = {x.part: x for x in verdicts(report, m)}["grasp_replay"]
    assert v.figure == "grasp_replay.wrench_grip_error_n" and v.status in (PASS, ATTENTION)
    assert (v.status == PASS) == (ge["mean_abs"] <= 0.356)


def test_a_recording_without_truth_or_wrench_says_so(
        recordings: dict[str, Path], calibration: Calibration) -> None:
    run = replay_grasp_job(read_recording([recordings["builtin"]]), calibration, truth=None)
    assert run.summary["scored_by"] is None and run.summary["wrench"] is None
    assert NO_FORCE_TRUTH in run.notes and run.summary_lines()[-1] == NO_FORCE_TRUTH
    assert NO_FORCE_TRUTH == ("no force truth in this recording: record with an instrumented "
                              "object to score it")
    # still replayed and shown: the contacts are the same as with the truth beside it
    assert len(run.summary["fingers"]["th"]["contact_onsets_s"]) == 12

    from biotac_calib.report.run import ReportRun
    from biotac_calib.report.verdicts import NOT_SCORED, headline_metrics, verdicts

    report = ReportRun(grasp_replay=run)
    v = {x.part: x for x in verdicts(report, headline_metrics(report))}["grasp_replay"]
    assert v.status == NOT_SCORED and v.value is None
    assert v.advice == NO_FORCE_TRUTH
    assert "give the report a recorded grasp" not in v.advice


def test_a_grip_that_settles_at_another_level_is_held_again_a_window_later() -> None:
    n = 600
    k = np.arange(n)
    grip = np.where(k < 100, 0.9 * k / 200, np.where(k < 300, 0.9, 0.6))
    both = np.ones((n, 2), dtype=bool)
    # 0.6 N from sample 300: out of the held level for 30 samples at 329, held again on the
    # window 330..359
    assert _phases(both, grip) == [("both_in_contact", 0.0), ("holding", 1.29),
                                   ("both_in_contact", 3.29), ("holding", 3.59)]


def test_a_wrench_without_a_force_calibration_is_scored_on_its_onsets(
        recordings: dict[str, Path], tmp_path: Path) -> None:
    from biotac_calib.report.run import ReportRun
    from biotac_calib.report.verdicts import PASS, headline_metrics, verdicts

    cal = tmp_path / "temperature-only.yaml"
    cal.write_text("format: biotac-calib/1\nsensors:\n  ff: {}\n  th: {}\n")
    run = replay_grasp_job(read_recording([recordings["seed1"]]), load_calibration(cal),
                           truth=None)
    w = run.summary["wrench"]
    assert w["grip_error_n"] is None and w["onset_error_ms"]["missed"] == 0
    report = ReportRun(grasp_replay=run)
    v = {x.part: x for x in verdicts(report, headline_metrics(report))}["grasp_replay"]
    assert v.figure == "grasp_replay.wrench_onset_error_ms"
    assert v.value == w["onset_error_ms"]["median_abs"] <= 30.0
    assert v.status == PASS and "no force calibration" in v.target and v.advice == ""
