"""simulate-grasp: the closed loop with the built-in sample calibration holds the target, in the
five phases, without pushing the object; a wrong calibration is detected; same seed, same run."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from builders import run_cli

from biotac_calib.calibration import Calibration, load_calibration, save_calibration
from biotac_calib.grasp.closed_loop import GraspSimRun, simulate_grasp_job
from biotac_calib.grasp.controller import PHASES
from biotac_calib.options import SimulateGraspOptions
from biotac_calib.outputs.sample_calibration import sample_calibration
from biotac_calib.plots.grasp_figures import plot_simulated_grasp

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)

JSON_KEYS = {"target_force_n", "steady_state_force_n", "steady_state_error_rel",
             "object_displacement_mm", "settling_time_s", "contact_latency_ms", "phases",
             "calibration_ok"}


@pytest.fixture(scope="module")
def cal() -> Calibration:
    return load_calibration(sample_calibration())


@pytest.fixture(scope="module")
def run(cal: Calibration) -> GraspSimRun:
    return simulate_grasp_job(cal, SimulateGraspOptions())


def _scaled_pdc(cal: Calibration, factor: float) -> Calibration:
    pdc = dict(cal.section("ff", "pdc") or {})
    pdc["newtons_per_count"] = [factor * v for v in pdc["newtons_per_count"]]
    if "blend_newtons_per_count" in pdc:  # the slopes the runtime uses at the estimated contact
        pdc["blend_newtons_per_count"] = [factor * v for v in pdc["blend_newtons_per_count"]]
    pdc["intercept_newton"] = [factor * v for v in pdc["intercept_newton"]]
    return cal.with_section("ff", "pdc", pdc)


def test_a_correct_calibration_holds_the_target_without_moving_the_object(
        run: GraspSimRun) -> None:
    m = run.metrics
    assert m["calibration_ok"], run.reasons
    assert m["steady_state_error_rel"] <= 0.10
    assert abs(m["steady_state_force_n"] - 1.0) <= 0.10
    assert m["object_displacement_mm"] < 2.0
    assert m["settling_time_s"] is not None and 0 < m["settling_time_s"] < 3.0
    # the controller sees its estimate at the target
    assert m["steady_state_estimate"] == pytest.approx(1.0, abs=0.05)


def test_the_five_phases_come_in_order(run: GraspSimRun) -> None:
    assert [p["name"] for p in run.phases] == list(PHASES)
    starts = [p["start_s"] for p in run.phases]
    assert None not in starts and starts == sorted(starts) and len(set(starts)) == 5


def test_the_first_finger_to_touch_waits_for_the_other(run: GraspSimRun) -> None:
    start = {p["name"]: p["start_s"] for p in run.phases}
    first = int(np.argmax(run.contact.any(axis=1)))
    who = int(np.flatnonzero(run.contact[first])[0])
    # from 30 ms after its touch until the other touches: it stands still, the object too
    wait = (run.t_s >= start["first_contact"] + 0.03) & (run.t_s < start["both_in_contact"])
    assert wait.sum() > 50
    assert np.ptp(run.q_rad[wait, who]) < 1e-3
    assert np.all(run.effort_nm[wait, who] == 0.0)
    assert np.ptp(run.object_mm[wait]) < 1e-3
    # the other finger is still closing under position control
    assert np.ptp(run.q_rad[wait, 1 - who]) > 0.01


def test_contact_is_seen_within_30_ms_of_the_touch(run: GraspSimRun) -> None:
    for finger, ms in run.metrics["contact_latency_ms"].items():
        assert ms is not None and 0 <= ms <= 30, finger


def test_pdc_gains_off_by_a_factor_are_detected(cal: Calibration) -> None:
    wrong = simulate_grasp_job(_scaled_pdc(cal, 2.0), SimulateGraspOptions())
    assert not wrong.calibration_ok
    # the estimate doubles, so the controller holds about half the target
    assert wrong.metrics["steady_state_force_n"] < 0.7
    assert any("force estimate is off" in r for r in wrong.reasons)


def test_the_learned_estimator_and_the_thesis_pdc_target(cal: Calibration) -> None:
    learned = simulate_grasp_job(cal, SimulateGraspOptions(estimator="learned"))
    assert learned.calibration_ok, learned.reasons
    pdc = simulate_grasp_job(cal, SimulateGraspOptions(target_force_n=None, target_pdc=150.0))
    assert pdc.calibration_ok, pdc.reasons
    assert pdc.metrics["steady_state_error_rel"] is None  # no newton target to judge
    assert pdc.metrics["steady_state_estimate"] == pytest.approx(150.0, rel=0.1)
    assert np.all(np.isnan(pdc.force_estimate_n))


def test_same_seed_same_run_another_seed_another(cal: Calibration, run: GraspSimRun) -> None:
    again = simulate_grasp_job(cal, SimulateGraspOptions())
    for name in ("q_rad", "true_force_n", "pdc", "force_estimate_n", "object_mm"):
        np.testing.assert_array_equal(getattr(again, name), getattr(run, name))
    assert again.metrics == run.metrics
    other = simulate_grasp_job(cal, SimulateGraspOptions(seed=1))
    assert not np.array_equal(other.pdc, run.pdc)


def test_a_fragile_object_breaks_under_a_high_target(cal: Calibration) -> None:
    crushed = simulate_grasp_job(cal, SimulateGraspOptions(object="fragile", target_force_n=3.0))
    assert crushed.metrics["object_broken"] and not crushed.calibration_ok
    assert any("broke" in r for r in crushed.reasons)
    held = simulate_grasp_job(cal, SimulateGraspOptions(object="rigid"))
    assert held.calibration_ok, held.reasons


def test_after_the_release_both_sensors_are_idle_again(cal: Calibration) -> None:
    r = simulate_grasp_job(cal, SimulateGraspOptions(duration_s=7.0, release_at_s=3.5))
    idle = r.metrics["idle_after_release_s"]
    assert r.calibration_ok, r.reasons
    # contact() lets go within a few samples, the state machine after its history (~1.25 s)
    assert idle["ff_contact"] < 0.5 and idle["th_contact"] < 0.5
    assert 1.0 < idle["ff_state"] < 3.0 and 1.0 < idle["th_state"] < 3.0
    assert not r.contact[-1].any() and not r.state_contact[-1].any()


def test_no_temperature_compensation_on_a_cold_start_leaves_the_grasp_as_it_is(
        cal: Calibration) -> None:
    # docs/decisions.md: the normalization re-tares the warm-up drift away while idle and in
    # contact the object's pull cancels the warm-up; the verdict cannot tell, and must not
    # pretend to
    plain = dataclasses.replace(cal, sensors={
        s: {k: v for k, v in secs.items() if k != "temperature"} for s, secs in cal.sensors.items()})
    opts = SimulateGraspOptions(cold_start=True, duration_s=20.0, release_at_s=15.0)
    with_t, without = simulate_grasp_job(cal, opts), simulate_grasp_job(plain, opts)
    assert any("no temperature alpha for ff, th: the temperature stage passes" in n
               for n in without.notes)
    assert without.metrics["steady_state_force_n"] == pytest.approx(
        with_t.metrics["steady_state_force_n"], rel=0.01)
    assert without.calibration_ok == with_t.calibration_ok


def test_the_saved_run_redraws_the_same_figure(run: GraspSimRun, tmp_path: Path) -> None:
    run.save(tmp_path / "run")
    back = GraspSimRun.load(tmp_path / "run")
    assert back.metrics == run.metrics and back.phases == run.phases
    a = plot_simulated_grasp(run, tmp_path / "a")["grasp"].read_bytes()
    b = plot_simulated_grasp(back, tmp_path / "b")["grasp"].read_bytes()
    assert a == b


def test_cli_json_and_verdict(cal: Calibration, tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(["simulate-grasp", "-o", str(tmp_path / "ok"), "--json"], capsys)
    assert code == 0, err
    data = json.loads(out)
    assert set(data) >= JSON_KEYS and set(data["contact_latency_ms"]) == {"ff", "th"}
    assert "built-in sample calibration" in err
    assert {p.name for p in (tmp_path / "ok").iterdir()} >= {
        "metrics.json", "results.npz", "options.yaml", "grasp.png"}
    wrong = tmp_path / "wrong.yaml"
    save_calibration(_scaled_pdc(cal, 2.0), wrong, provenance={})
    code, out, err = run_cli(["simulate-grasp", "--calibration", str(wrong), "-o",
                              str(tmp_path / "bad"), "--json"], capsys)
    assert code == 1
    assert json.loads(out)["calibration_ok"] is False
    assert "calibration not ok: the held force" in err
    code, _, err = run_cli(["simulate-grasp", "--target-force", "1", "--target-pdc", "150",
                            "-o", str(tmp_path / "x")], capsys)
    assert code == 2 and "--target-force and --target-pdc exclude each other" in err
