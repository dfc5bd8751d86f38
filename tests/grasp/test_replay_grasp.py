"""replay-grasp on the built-in grasp sample (12 grasps, truth beside it): contact() finds every
true touch within 30 ms and every release within 100 ms, the phases follow algorithm 1, a
finger without a force calibration keeps its contacts, the run saves and reloads."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from builders import assert_one_line_error, run_cli
from conftest import PENN, needs_penn

from biotac_calib.calibration import load_calibration
from biotac_calib.grasp.controller import PHASES
from biotac_calib.grasp.grasp_replay import GraspReplayRun, grasp_truth, replay_grasp_job
from biotac_calib.ingest import read_recording
from biotac_calib.outputs.sample_calibration import sample_calibration
from biotac_calib.sim.builtin import sample_recording

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)


@pytest.fixture(scope="module")
def grasp_path() -> Path:
    return sample_recording("grasp")


@pytest.fixture(scope="module")
def run(grasp_path: Path) -> GraspReplayRun:
    cal = load_calibration(sample_calibration())
    return replay_grasp_job(read_recording([grasp_path]), cal, truth=grasp_truth(grasp_path))


def test_every_true_touch_is_found_within_30_ms(run: GraspReplayRun) -> None:
    for finger in ("ff", "th"):
        s = run.summary["fingers"][finger]
        assert len(s["contact_onsets_s"]) == 12 == len(s["contact_releases_s"])
        onset, release = s["onset_error_ms"], s["release_error_ms"]
        assert onset["events"] == 12 and onset["missed"] == 0
        assert onset["max_abs"] <= 30.0, onset
        assert release["missed"] == 0 and release["max_abs"] <= 100.0, release


def test_phases_follow_algorithm_1(run: GraspReplayRun) -> None:
    names = [p["name"] for p in run.phases]
    assert names[0] == "open" and names[-1] == "open"
    assert "closing" not in names  # a tactile recording has no gripper command
    order = {name: i for i, name in enumerate(PHASES)}
    for a, b in itertools.pairwise(names):
        # from open only a first touch (or both at once); holding only after both touched
        if a == "open":
            assert b in ("first_contact", "both_in_contact"), (a, b)
        if b == "holding":
            assert a == "both_in_contact", (a, b)
        assert a != b and order[a] >= 0
    assert names.count("holding") >= 12
    starts = [p["start_s"] for p in run.phases]
    assert starts == sorted(starts)


def test_the_offline_controller_stops_one_finger_and_squeezes_with_both(
        run: GraspReplayRun) -> None:
    one = run.contact.sum(axis=1) == 1
    both = run.contact.all(axis=1)
    assert one.any() and both.any()
    touching = run.contact[one]
    assert np.all(run.mode[one][touching] == 1) and np.all(run.effort_nm[one][touching] == 0.0)
    assert np.all(run.mode[both] == 2) and np.all(np.isfinite(run.effort_nm[both]))
    assert np.all(run.mode[~run.contact.any(axis=1)] == 0)


def test_a_finger_without_force_calibration_keeps_its_contacts(run: GraspReplayRun) -> None:
    assert np.all(np.isnan(run.force_estimate_n[:, 1]))  # th: temperature only
    assert any(n.startswith("th: no contact or pdc section") for n in run.notes)
    assert run.contact[:, 1].any()
    ff = run.summary["fingers"]["ff"]
    assert ff["force_error_n"]["median_abs"] < 0.5  # below and above the 2.2 N pdc knee


def test_the_state_machine_contacts_are_reported_beside_and_later(run: GraspReplayRun) -> None:
    ff = run.summary["fingers"]["ff"]
    state_on = [a for a, _ in ff["state_contacts_s"]]
    assert len(state_on) >= 12
    # each contact() onset precedes the state machine's (checkpoints every 25 samples)
    for t in ff["contact_onsets_s"]:
        later = [s for s in state_on if s >= t - 0.011]
        assert later and later[0] - t <= 0.3


def test_saved_run_loads_back(run: GraspReplayRun, tmp_path: Path) -> None:
    run.save(tmp_path)
    back = GraspReplayRun.load(tmp_path)
    assert back.summary == run.summary and back.fingers == run.fingers
    np.testing.assert_array_equal(back.phase, run.phase)


def test_cli_json_and_the_calibration_rule(grasp_path: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(["replay-grasp", "-o", str(tmp_path / "a"), "--json"], capsys)
    assert code == 0, err
    data = json.loads(out)
    assert set(data["fingers"]) == {"ff", "th"}
    assert {"contact_onsets_s", "contact_releases_s"} <= set(data["fingers"]["th"])
    assert data["phases"][0] == {"name": "open", "start_s": 0.0}
    assert "built-in sample" in err
    # a recording of the user's with no calibration: the sample's must not stand in
    code, _, err = run_cli(["replay-grasp", str(grasp_path), "-o", str(tmp_path / "b")], capsys)
    assert code == 2
    assert_one_line_error(err)
    assert "--calibration" in err and not (tmp_path / "b").exists()


@needs_penn
def test_a_real_recording_replays_with_its_own_finger_names(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]
                                                           ) -> None:
    shadow = sample_calibration()  # temperature of the Shadow fingers only: another hand's
    rec = str(PENN / "cork_01.bag")
    code, _, err = run_cli(["replay-grasp", rec, "--calibration", str(shadow), "--fingers",
                            "bt1,bt2", "-o", str(tmp_path / "x")], capsys)
    assert code == 1 and "sensors ff, lf, mf, rf, th, but the recording has bt1, bt2" in err
    assert_one_line_error(err)
    cal = tmp_path / "penn.yaml"  # this hand's file, without a cold start: no temperature
    cal.write_text("format: biotac-calib/1\nsensors:\n  bt1: {}\n  bt2: {}\n")
    code, out, err = run_cli(["replay-grasp", rec, "--calibration", str(cal), "--fingers",
                              "bt1,bt2", "-o", str(tmp_path / "a"), "--json"], capsys)
    assert code == 0, err
    data = json.loads(out)
    # the press at ~14-31 s and the one at ~38-43 s, on both sensors
    for f in ("bt1", "bt2"):
        onsets = data["fingers"][f]["contact_onsets_s"]
        assert any(13.5 < t < 14.5 for t in onsets) and any(38.0 < t < 38.8 for t in onsets)
    assert "no temperature alpha for bt1, bt2: the temperature stage passes" in err
    assert "no force estimate" in err
    code, _, err = run_cli(["replay-grasp", rec, "--calibration", str(cal), "-o",
                            str(tmp_path / "b")], capsys)
    assert code == 2 and "--fingers" in err and "bt1, bt2" in err
