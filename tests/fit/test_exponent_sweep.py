"""Exponent sweep: recovery on arrays, held-out folds, the Done-when on synthetic probe
sessions, and ``sweep-exponent`` on the command line (outputs, bad rigs)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from builders import (
    assert_error_last,
    assert_one_line_error,
    run_cli,
    sha256_of,
    snapshot,
    synthetic_presses,
)

from biotac_calib.calibration import Calibration, make_provenance, save_calibration
from biotac_calib.core.errors import FitError
from biotac_calib.core.geometry import ELECTRODE_POSITIONS_MM, project_to_surface
from biotac_calib.estimators.contact_point import contact_improved
from biotac_calib.fit.exponent import errors_at, exponent_grid, press_folds, sweep_exponent
from biotac_calib.groundtruth import ground_truth, load_rig
from biotac_calib.ingest import read_recording
from biotac_calib.jobs.sweep_exponent_job import contact_section, sweep_recording
from biotac_calib.sim import builtin
from biotac_calib.sim.scenarios import probe

PRESSES = 40


def test_exponent_grid() -> None:
    g = exponent_grid(0.1, 5.0, 0.1)
    assert g.size == 50 and g[0] == 0.1 and g[-1] == 5.0 and g[22] == 2.3
    assert exponent_grid(1.0, 1.0, 0.5).tolist() == [1.0]
    with pytest.raises(ValueError):
        exponent_grid(0.0, 5.0, 0.1)


def _improved_by_hand(e: np.ndarray, n: float, radius_mm: float = 7.0) -> np.ndarray:
    """Eq. 3.11 written out in plain float64, with the projection of eq. 3.9/3.10 (sphere for
    x >= 0, cylinder about x for x < 0): not the library's float32 weights or projection."""
    w = np.where(e < 0, -e, 0.0) ** n
    c = (w @ ELECTRODE_POSITIONS_MM) / w.sum(axis=1, keepdims=True)
    on_sphere = c[:, 0] >= 0
    r = np.where(on_sphere, np.linalg.norm(c, axis=1), np.hypot(c[:, 1], c[:, 2]))
    out = c * (radius_mm / r)[:, None]
    out[:, 0] = np.where(on_sphere, out[:, 0], c[:, 0])  # the cylinder keeps x
    return out


def test_sweep_recovers_the_generating_exponent() -> None:
    e, _, press = synthetic_presses(6000, seed=2, presses=60)
    # the truth is eq. 3.11 at n = 1.5 computed by hand, so a fault in the library's estimate
    # (weights, projection) is not shared by the truth it is scored against
    truth = _improved_by_hand(e, 1.5)
    np.testing.assert_allclose(contact_improved(e, 1.5), truth, atol=1e-4)
    res = sweep_exponent(e, truth, press, exponents=exponent_grid(0.5, 3.0, 0.1))
    imp = res.methods["improved"]
    assert imp.best_n == pytest.approx(1.5)
    assert imp.best_mean_mm < 1e-3 and imp.heldout_mean_mm < 1e-3
    assert imp.fold_best_n == (1.5,) * 5
    assert res.methods["original"].best_mean_mm > 0.1
    assert res.winner == "improved"


def test_press_folds_and_heldout_against_a_plain_computation() -> None:
    e, truth, press = synthetic_presses(3000, seed=5, presses=12)
    grid = exponent_grid(0.5, 3.0, 0.5)
    folds = press_folds(press, folds=3, seed=7)
    # whole presses per fold, every press in exactly one fold, 4 presses each
    for p in np.unique(press):
        assert np.unique(folds[press == p]).size == 1
    assert sorted(np.bincount([folds[press == p][0] for p in np.unique(press)])) == [4, 4, 4]
    res = sweep_exponent(e, truth, press, exponents=grid, folds=3, seed=7)
    m = res.scored_mask
    assert m.all()  # every synthetic sample has a negative electrode
    # plain float64: error per exponent and sample, n chosen on the other folds
    w_all = [np.where(e < 0, -e, 0.0) ** n for n in grid]
    err = np.array([np.linalg.norm(project_to_surface(w @ ELECTRODE_POSITIONS_MM
                                                      / w.sum(1, keepdims=True)) - truth, axis=1)
                    for w in w_all])
    held, chosen = [], []
    for f in range(3):
        k = int(np.argmin(err[:, folds != f].mean(axis=1)))
        chosen.append(float(grid[k]))
        held.append(err[k, folds == f])
    imp = res.methods["improved"]
    assert imp.fold_best_n == tuple(chosen)
    assert imp.heldout_mean_mm == pytest.approx(np.concatenate(held).mean(), abs=1e-4)
    np.testing.assert_allclose(imp.mean_mm, err.mean(axis=1), atol=1e-4)
    np.testing.assert_allclose(imp.median_mm, np.median(err, axis=1), atol=1e-4)
    np.testing.assert_allclose(imp.p95_mm, np.percentile(err, 95, axis=1), atol=1e-4)
    one = errors_at(e, truth, 1.0)["improved"]
    np.testing.assert_allclose(one, err[1], atol=1e-4)


def test_csv_and_summary_shape() -> None:
    e, truth, press = synthetic_presses(2000, seed=1, presses=20)
    res = sweep_exponent(e, truth, press, exponents=exponent_grid(0.5, 1.5, 0.5))
    lines = res.csv_text().splitlines()
    assert lines[0] == "method,exponent,mean_error_mm,median_error_mm,p95_error_mm,samples"
    assert len(lines) == 1 + 2 * 3
    assert lines[1].startswith("original,0.5000,") and lines[4].startswith("improved,0.5000,")
    assert all(len(c.split(".")[1]) == 4 for c in lines[1].split(",")[1:5])
    s = res.summary()
    assert s["samples"] == 2000
    original = s["original"]
    assert isinstance(original, dict)
    assert set(original) >= {"best_n", "best_mean_error_mm", "heldout_mean_error_mm"}


def test_contact_section_has_the_best_n_of_every_method() -> None:
    e, truth, press = synthetic_presses(2000, seed=1, presses=20)
    res = sweep_exponent(e, truth, press, exponents=exponent_grid(0.5, 1.5, 0.5))
    sec = contact_section(res)
    assert sec["method"] == res.winner and sec["exponent"] == res.methods[res.winner].best_n
    assert sorted(sec["methods"]) == ["improved", "original"]
    for name, m in res.methods.items():
        assert sec["methods"][name] == {"exponent": m.best_n,
                                        "mean_error_mm": round(m.best_mean_mm, 4)}
    cal = Calibration().with_section("ff", "contact", sec)  # plain YAML data
    assert cal.section("ff", "contact") == sec


def test_undefined_samples_are_left_out_of_both_methods() -> None:
    e, truth, press = synthetic_presses(1000, seed=3, presses=10)
    e = e.copy()
    e[:25] = np.abs(e[:25])  # no negative electrode: no improved estimate
    res = sweep_exponent(e, truth, press, exponents=[1.0, 2.0])
    assert res.samples == 975 and res.dropped_undefined == 25
    assert res.methods["improved"].undefined == 25 and res.methods["original"].undefined == 0


# --------------------------------------------------------------------------- synthetic sessions


@pytest.fixture(scope="module")
def sessions(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Any]:
    folder = tmp_path_factory.mktemp("probe")
    return {seed: probe(folder / f"probe{seed}.bag", seed=seed, presses=PRESSES)
            for seed in (1, 2)}


@pytest.fixture(scope="module")
def runs(sessions: dict[int, Any]) -> dict[int, Any]:
    """Sweeps with the generating temperature alpha (what fit-temperature recovers), as the
    pipeline runs on a calibrated hand."""
    out = {}
    for seed, s in sessions.items():
        rec = read_recording([s.recording])
        alpha = np.array(s.truth_data["sensors"]["ff"]["alpha"])
        out[seed] = (rec, sweep_recording(rec, load_rig(s.rig), sensor_id="ff", alpha=alpha))
    return out


def test_ground_truth_matches_the_generators_press_list(sessions: dict[int, Any],
                                                        runs: dict[int, Any]) -> None:
    for seed, s in sessions.items():
        truth = runs[seed][1].truth
        gen = s.truth_data["presses"]
        assert len(truth.presses) == len(gen) == PRESSES
        starts = np.array([g["start_t_ns"] for g in gen])
        ends = np.array([g["end_t_ns"] for g in gen])
        for p in truth.presses:
            mid = (p.start_ns + p.stop_ns) // 2
            (k,) = np.flatnonzero((starts <= mid) & (ends >= mid))
            assert k == p.index  # one detected press per generated press, in order
            assert starts[k] - 20_000_000 <= p.start_ns and p.stop_ns <= ends[k] + 20_000_000
            g = gen[k]
            assert np.linalg.norm(np.subtract(p.mean_contact_mm, g["contact_mm"])) < 0.5  # mm
            sl = slice(p.first, p.last + 1)
            peak = np.nanmax(np.where(truth.valid[sl], truth.normal_force_n[sl], np.nan))
            assert peak == pytest.approx(g["force_peak_n"], abs=0.05)
        # every valid sample lies inside a generated press; per sample within ~1 mm (tag noise)
        k = np.searchsorted(starts, truth.t_ns, side="right") - 1
        v = truth.valid
        assert np.all(truth.t_ns[v] <= ends[k[v]])
        contacts = np.array([g["contact_mm"] for g in gen])
        d = np.linalg.norm(truth.contact_mm[v] - contacts[k[v]], axis=1)
        assert np.median(d) < 0.7 and np.percentile(d, 95) < 1.5
        np.testing.assert_allclose(truth.wrench_bias_n, s.truth_data["wrench"]["bias_force_n"],
                                   atol=0.003)
        assert truth.counts["valid"] > 0.8 * truth.counts["in_press"]


SEED_FIGURES = {  # seed -> method -> (best n, best mean error mm, held-out mean error mm)
    1: {"improved": (0.7, 2.1278, 2.1552), "original": (3.8, 2.5685, 2.6547)},
    2: {"improved": (0.6, 2.3401, 2.3527), "original": (4.1, 3.1042, 3.1271)},
}
"""Measured on the 40-press sessions with the generating alpha (docs/contact.md: "40 presses:
improved 0.7 / 0.6 at 2.13 / 2.34 mm, original 3.8 / 4.1 at 2.57 / 3.10 mm")."""

ERROR_TOL_MM = 0.02
"""Seed to seed the best mean error moves by 0.21 mm (improved) and 0.54 mm (original): a
tenth of the smaller spread still tells the seeds apart, and is 40x what the temperature stage
changes (0.0005 mm with and without alpha)."""


def test_each_seed_gives_its_own_figures(runs: dict[int, Any]) -> None:
    for seed, (_, run) in runs.items():
        r = run.result
        assert r.winner == "improved"
        for name, (n, mean, held) in SEED_FIGURES[seed].items():
            m = r.methods[name]
            assert m.best_mean_mm == pytest.approx(mean, abs=ERROR_TOL_MM), (seed, name)
            assert m.heldout_mean_mm == pytest.approx(held, abs=ERROR_TOL_MM), (seed, name)
            # improved: the error curve rises >= 3e-4 mm to the next n, far above the 1e-5 mm
            # of the float32 weights, so n is exact; original: flat to 2e-5 mm about its
            # minimum (3.8 / 3.9 of seed 1, 4.1 / 4.2 of seed 2), so one grid step either way
            assert m.best_n == pytest.approx(n, abs=1e-9 if name == "improved" else 0.1 + 1e-9)
        imp, org = r.methods["improved"], r.methods["original"]
        assert imp.best_mean_mm < org.best_mean_mm and imp.heldout_mean_mm < org.heldout_mean_mm
        assert imp.heldout_mean_mm >= imp.best_mean_mm  # held out is never flattering here


def test_alignment_drops_nothing_it_should_keep(runs: dict[int, Any]) -> None:
    rec, run = runs[1]
    c = run.truth.counts
    # the generator's 2 % tag dropout leaves a few 3-frame holes at most
    assert c["tag_gap"] < 0.005 * c["samples"] and c["wrench_gap"] == 0
    # only the few tactile samples before the first / after the last detection (30 Hz)
    first = max(int(t.t_ns[0]) for t in rec.tags.values())
    last = min(int(t.t_ns[-1]) for t in rec.tags.values())
    t = run.truth.t_ns
    assert c["outside_overlap"] == int(((t < first) | (t > last)).sum()) <= 8
    rig = load_rig(Path(str(rec.sources[0].path)).with_name("probe1.rig.yaml"))
    again = ground_truth(rec, rig, sensor_id="ff")
    np.testing.assert_array_equal(again.valid, run.truth.valid)  # deterministic


# --------------------------------------------------------------------------- command line



def test_cli_sweep_writes_csv_calibration_plots_and_json(
        sessions: dict[int, Any], runs: dict[int, Any], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    s = sessions[1]
    out = tmp_path / "out"
    code, stdout, err = run_cli(["sweep-exponent", str(s.recording), "--rig", str(s.rig),
                                 "--n-min", "0.5", "--n-max", "3.0", "--n-step", "0.5",
                                 "-o", str(out), "--json"], capsys)
    assert code == 0, err
    data = json.loads(stdout)
    # scored: the valid ground truth less the samples without a negative electrode; the valid
    # samples are the generator's press samples above 0.3 N: measured 6422 of the 7581 tactile
    # samples inside the generated presses (85 %; the rest is the rise and fall below 0.3 N)
    rec, run = runs[1]
    t = rec.sensors["ff"].t_ns
    inside = sum(int(((t >= g["start_t_ns"]) & (t <= g["end_t_ns"])).sum())
                 for g in s.truth_data["presses"])
    assert data["samples"] + data["dropped"]["undefined"] == run.truth.counts["valid"]
    assert 0.8 * inside <= run.truth.counts["valid"] <= 0.9 * inside
    assert data["samples"] == run.result.samples  # undefined samples do not depend on alpha
    assert data["dropped"]["undefined"] == run.result.dropped_undefined
    for m in ("original", "improved"):
        assert set(data[m]) >= {"best_n", "best_mean_error_mm"}
    # the coarse grid 0.5 .. 3.0 scores each of its exponents as the fine grid of ``runs`` did
    # (there with alpha, which moves the errors by 0.0005 mm): its best n is the fine curve's
    # least point among 0.5, 1.0, ..., 3.0
    fine = run.result
    coarse = np.flatnonzero(np.isin(np.round(fine.exponents, 6), [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]))
    for m in ("original", "improved"):
        curve = fine.methods[m].mean_mm[coarse]
        assert data[m]["best_n"] == pytest.approx(fine.exponents[coarse[np.argmin(curve)]])
        assert data[m]["best_mean_error_mm"] == pytest.approx(curve.min(), abs=0.002)
    assert data["improved"]["best_mean_error_mm"] < data["original"]["best_mean_error_mm"]
    rows = (out / "sweep.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 6
    assert all(r.endswith(f",{data['samples']}") for r in rows[1:])
    presses = (out / "presses.csv").read_text().splitlines()
    assert len(presses) == 1 + PRESSES and presses[1].startswith("0,")
    first = s.truth_data["presses"][0]
    x, y, z = (float(v) for v in presses[1].split(",")[-3:])
    assert np.linalg.norm(np.subtract([x, y, z], first["contact_mm"])) < 0.5
    for png in ("error_vs_exponent.png", "error_surface.png", "electrode_sum_histograms.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    cal = yaml.safe_load((out / "calibration.yaml").read_text())
    contact = cal["sensors"]["ff"]["contact"]
    assert contact == {
        "method": "improved", "exponent": data["improved"]["best_n"], "radius_mm": 7.0,
        "methods": {m: {"exponent": data[m]["best_n"],
                        "mean_error_mm": data[m]["best_mean_error_mm"]}
                    for m in ("original", "improved")}}
    assert "no temperature alpha" in err  # no --calibration: said on stderr
    assert not list(out.glob(".*.tmp"))


def _bad_rig_cases(rig_path: Path) -> dict[str, tuple[dict[str, Any], str]]:
    good = yaml.safe_load(rig_path.read_text())
    no_key = {k: v for k, v in good.items() if k != "T_probetag_tip"}
    bad_q = dict(good, T_biotactag_biotac={"translation": [0, 0, 0],
                                           "rotation_xyzw": [0.1, 0.0, 0.0, 0.9]})
    unknown = dict(good, probe_tag_id=7)
    return {"missing": (no_key, "missing key T_probetag_tip"),
            "quaternion": (bad_q, "not a unit quaternion"),
            "unknown_tag": (unknown, "tag id 7 not in the recording (tag ids found: 1, 9)")}


@pytest.mark.parametrize("case", ["missing", "quaternion", "unknown_tag"])
def test_cli_bad_rig_files(case: str, sessions: dict[int, Any], tmp_path: Path,
                           capsys: pytest.CaptureFixture[str]) -> None:
    s = sessions[1]
    data, message = _bad_rig_cases(s.rig)[case]
    rig = tmp_path / "bad.rig.yaml"
    rig.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    code, stdout, err = run_cli(["sweep-exponent", str(s.recording), "--rig", str(rig),
                                 "-o", str(out)], capsys)
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]
    assert "Traceback" not in err and stdout == ""
    assert not out.exists()


def _write_shifted(path: Path, *, tag_shift_s: float) -> None:
    """Tactile + wrench for 2 s; tags of ids 1 and 9 shifted by ``tag_shift_s``."""
    from biotac_calib.ingest.recording_writer import RecordingWriter

    t0 = 1_600_000_000_000_000_000
    with RecordingWriter(path, fmt="bag") as w:
        w.add_topic("/rh/tactile", "sr_robot_msgs/msg/BiotacAll")
        w.add_topic("/wireless_ft/wrench_3", "geometry_msgs/msg/WrenchStamped")
        w.add_topic("/tag_detections", "apriltags_ros/msg/AprilTagDetectionArray")
        vec = "geometry_msgs/msg/Vector3"
        for i in range(200):
            t = t0 + i * 10_000_000
            bts = [w.msg("sr_robot_msgs/msg/Biotac", pac0=0, pac1=0, pac=np.zeros(2, np.int16),
                         pdc=2000, tac=2000, tdc=1500,
                         electrodes=np.full(19, 3000 - (i % 7), np.int16)) for _ in range(5)]
            w.write("/rh/tactile", t, w.msg("sr_robot_msgs/msg/BiotacAll",
                                           header=w.header(t, "rh", i), tactiles=bts))
            wr = w.msg("geometry_msgs/msg/Wrench", force=w.msg(vec, x=0.0, y=0.0, z=1.0),
                       torque=w.msg(vec, x=0.0, y=0.0, z=0.0))
            w.write("/wireless_ft/wrench_3", t + 1000, w.msg(
                "geometry_msgs/msg/WrenchStamped", header=w.header(t + 1000, "ft", i), wrench=wr))
            if i % 3 == 0:
                ts = t + int(tag_shift_s * 1e9)
                dets = []
                for tag in (1, 9):
                    pose = w.msg("geometry_msgs/msg/Pose",
                                 position=w.msg("geometry_msgs/msg/Point", x=0.0, y=0.0, z=0.3),
                                 orientation=w.msg("geometry_msgs/msg/Quaternion", x=0.0, y=0.0,
                                                   z=0.0, w=1.0))
                    dets.append(w.msg("apriltags_ros/msg/AprilTagDetection", id=tag, size=0.015,
                                      pose=w.msg("geometry_msgs/msg/PoseStamped",
                                                 header=w.header(ts, "camera", i), pose=pose)))
                w.write("/tag_detections", ts, w.msg("apriltags_ros/msg/AprilTagDetectionArray",
                                                     detections=dets))


def test_cli_no_time_overlap(sessions: dict[int, Any], tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "late_tags.bag"
    _write_shifted(bag, tag_shift_s=100.0)
    out = tmp_path / "out"
    code, stdout, err = run_cli(["sweep-exponent", str(bag), "--rig", str(sessions[1].rig),
                                 "-o", str(out)], capsys)
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no overlap in time between the streams")
    assert "tag 1 100.000..101.980 s" in lines[0]
    assert "Traceback" not in err and stdout == "" and not out.exists()


def test_cli_with_a_temperature_calibration(sessions: dict[int, Any], tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    from biotac_calib.calibration import Calibration, make_provenance, save_calibration

    s = sessions[2]
    cal_in = tmp_path / "cal.yaml"
    alpha = s.truth_data["sensors"]["ff"]["alpha"]
    save_calibration(Calibration().with_section("ff", "temperature", {"alpha": alpha}), cal_in,
                     provenance=make_provenance(command_line=["test"], inputs=[]))
    cal_out = tmp_path / "elsewhere" / "cal_out.yaml"
    code, stdout, err = run_cli(["sweep-exponent", str(s.recording), "--calibration", str(cal_in),
                                 "--calibration-out", str(cal_out), "--no-plots",
                                 "-o", str(tmp_path / "out"), "--json"], capsys)
    assert code == 0, err
    assert "no temperature alpha" not in err and "rig file beside the recording" in err
    data = json.loads(stdout)
    cal = yaml.safe_load(cal_out.read_text())
    ff = cal["sensors"]["ff"]
    np.testing.assert_allclose(ff["temperature"]["alpha"], alpha, rtol=1e-8)  # kept
    assert ff["contact"]["exponent"] == data["improved"]["best_n"]
    # seed 2 with its generating alpha: the figures of SEED_FIGURES (docs/contact.md)
    n, mean, _ = SEED_FIGURES[2]["improved"]
    assert data["improved"]["best_n"] == pytest.approx(n)
    assert data["improved"]["best_mean_error_mm"] == pytest.approx(mean, abs=ERROR_TOL_MM)
    assert not (tmp_path / "out" / "calibration.yaml").exists()
    # provenance: the command line given to main(), every resolved option (defaults included),
    # and every file read: the recording, the rig found beside it, the calibration given
    prov = cal["provenance"]
    assert prov["command_line"] == [
        "biotac-calib", "sweep-exponent", str(s.recording), "--calibration", str(cal_in),
        "--calibration-out", str(cal_out), "--no-plots", "-o", str(tmp_path / "out"), "--json"]
    assert prov["options"] == {"sensor": "ff", "n_min": 0.1, "n_max": 5.0, "n_step": 0.1,
                               "min_force_n": 0.3, "max_offset_mm": 5.0, "folds": 5, "seed": 0,
                               # how the recording was read changes the result as much
                               "input": {"msg_dirs": [], "time_source": "header",
                                         "tactile_topics": [], "wrench_topic": None,
                                         "tag_topic": None, "camera": None}}
    assert prov["inputs"] == [{"name": f.name, "size": f.stat().st_size, "sha256": sha256_of(f)}
                              for f in (s.recording, s.rig, cal_in)]
    assert not list((tmp_path / "out").glob("*.png"))


def test_cli_detects_tags_in_camera_images(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from builders import camera_rig, write_camera_recording

    from biotac_calib.groundtruth import rig_to_dict

    bag = tmp_path / "cam.bag"
    write_camera_recording(bag)
    rig = tmp_path / "cam.rig.yaml"
    rig.write_text(yaml.safe_dump(rig_to_dict(camera_rig())))
    code, _, err = run_cli(["sweep-exponent", str(bag), "-o", str(tmp_path / "x")], capsys)
    assert code == 1 and "no AprilTag poses in the recording" in err
    assert not (tmp_path / "x").exists()
    code, stdout, err = run_cli(["sweep-exponent", str(bag), "--camera-info",
                                 "/camera/camera_info", "--tag-size", "0.04", "--tag-family",
                                 "36h11", "--n-min", "1", "--n-max", "2", "--n-step", "1",
                                 "--no-plots", "-o", str(tmp_path / "out"), "--json"], capsys)
    assert code == 0, err
    assert "tags detected in the camera images: id 1 (31 poses), id 9 (31 poses)" in err
    data = json.loads(stdout)
    assert data["presses"] == 1 and data["folds"] == 0  # one press: no held-out score
    assert data["improved"]["heldout_mean_error_mm"] is None
    # only E17 is pressed (E4 bulges +20 counts): the improved estimate (negative electrodes
    # only) is E17 on the skin, (-2.8, 0, -7), for every scored sample; the original at n = 1
    # is E17 and E4 weighted 200 : 20, projected
    rows = (tmp_path / "out" / "presses.csv").read_text().splitlines()
    truth = np.array([float(v) for v in rows[1].split(",")[-3:]])
    e17 = project_to_surface(ELECTRODE_POSITIONS_MM[16])
    assert np.allclose(e17, [-2.8, 0.0, -7.0])
    both = project_to_surface((200 * ELECTRODE_POSITIONS_MM[16] + 20 * ELECTRODE_POSITIONS_MM[3])
                              / 220)
    # presses.csv has 3 decimals: 0.001 mm
    assert data["improved"]["best_mean_error_mm"] == pytest.approx(
        np.linalg.norm(e17 - truth), abs=0.001)
    assert data["original"]["best_n"] == 1.0 and data["original"]["best_mean_error_mm"] == (
        pytest.approx(np.linalg.norm(both - truth), abs=0.001))
    # the tip sits at BioTac (-5, 0, -9) mm, on the skin (-5, 0, -7): the camera's tag poses put
    # it within 0.5 mm of there (measured 0.40 mm), so the improved error is 2.2 mm within that
    assert np.linalg.norm(truth - [-5.0, 0.0, -7.0]) < 0.5
    assert data["improved"]["best_mean_error_mm"] == pytest.approx(2.2, abs=0.5)


def test_cli_runs_on_the_builtin_sample(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                        capsys: pytest.CaptureFixture[str],
                                        sample_cache: Path) -> None:
    monkeypatch.chdir(tmp_path)
    code, stdout, err = run_cli(["sweep-exponent", "--n-min", "0.5", "--n-max", "2.5",
                                 "--n-step", "1.0", "--no-plots"], capsys)
    assert code == 0, err
    rec, rig, _ = builtin.sample_paths("probe")
    assert rec.parent.parent == sample_cache  # the session's cache, never ~/.cache
    assert f"no recording given: using the built-in sample {rec}" in err
    assert f"using the rig file beside the recording: {rig}" in err
    out = tmp_path / "reports" / "sweep-exponent"
    assert (out / "sweep.csv").exists() and (out / "calibration.yaml").exists()
    assert "improved  best n = " in stdout
    prov = yaml.safe_load((out / "calibration.yaml").read_text())["provenance"]
    assert [i["name"] for i in prov["inputs"]] == ["probe.bag", "probe.rig.yaml"]


def test_cli_rerun_with_source_date_epoch_is_byte_identical(
        sessions: dict[int, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    # README: SOURCE_DATE_EPOCH fixes the provenance time, so the same inputs give the same
    # calibration bytes; the second run writes a fresh file where the first one was
    s = sessions[1]
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    out = tmp_path / "out"
    args = ["sweep-exponent", str(s.recording), "--rig", str(s.rig), *FAST, "--no-plots",
            "-o", str(out)]
    first = {}
    for _ in range(2):
        if out.exists():
            first = snapshot(out)
            shutil.rmtree(out)
        code, _, err = run_cli(args, capsys)
        assert code == 0, err
    assert snapshot(out) == first and "calibration.yaml" in first
    prov = yaml.safe_load((out / "calibration.yaml").read_text())["provenance"]
    assert prov["utc"] == "2023-11-14T22:13:20Z"


FAST = ["--n-min", "1", "--n-max", "2", "--n-step", "1"]


def _cal_file(path: Path, sensor: str, alpha: list[float]) -> Path:
    save_calibration(Calibration().with_section(sensor, "temperature", {"alpha": alpha}), path,
                     provenance=make_provenance(command_line=["test"], inputs=[]))
    return path


def test_cli_foreign_calibration_out_fails_before_writing(
        sessions: dict[int, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    s = sessions[1]
    foreign = tmp_path / "f.yaml"
    foreign.write_text("foo: 1\n")
    before = snapshot(tmp_path)
    import biotac_calib.jobs.sweep_exponent_job

    def no_sweep(*args: object, **kwargs: object) -> None:
        raise AssertionError("the sweep ran before the targets were checked")

    monkeypatch.setattr(biotac_calib.jobs.sweep_exponent_job, "sweep_recording", no_sweep)
    code, stdout, err = run_cli(["sweep-exponent", str(s.recording), "--rig", str(s.rig),
                                 "-o", str(tmp_path / "out"), "--calibration-out", str(foreign)],
                                capsys)
    assert code == 1 and stdout == ""
    assert_one_line_error(err)
    assert f"{foreign} has no format key" in err
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("own_calibration_out", [False, True])
def test_cli_late_failure_leaves_the_output_folder_as_it_was(
        own_calibration_out: bool, sessions: dict[int, Any], tmp_path: Path,
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    s = sessions[1]
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.csv").write_text("old sweep\n")
    _cal_file(out / "calibration.yaml", "ff", [0.1] * 19)
    cal_out = tmp_path / "cals" / "cal.yaml" if own_calibration_out else out / "calibration.yaml"
    before = snapshot(tmp_path)

    def fail(*args: object, **kwargs: object) -> None:
        raise FitError("plotting failed (forced)")

    import biotac_calib.plots.contact_figures

    monkeypatch.setattr(biotac_calib.plots.contact_figures, "plot_sweep", fail)
    code, stdout, err = run_cli(["sweep-exponent", str(s.recording), "--rig", str(s.rig), *FAST,
                                 "-o", str(out), "--calibration-out", str(cal_out)], capsys)
    assert code == 1 and stdout == ""
    assert_error_last(err)
    assert "plotting failed (forced)" in err
    assert snapshot(tmp_path) == before


def test_cli_calibration_for_other_sensors_is_refused(
        sessions: dict[int, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    s = sessions[1]
    other = _cal_file(tmp_path / "other.yaml", "bt1", [0.1] * 19)
    before = snapshot(tmp_path)
    code, stdout, err = run_cli(["sweep-exponent", str(s.recording), "--rig", str(s.rig), *FAST,
                                 "--calibration", str(other), "-o", str(tmp_path / "out")],
                                capsys)
    assert code == 1 and stdout == ""
    assert_error_last(err)
    assert "has temperature coefficients for sensors bt1, but the recording has ff" in err
    assert snapshot(tmp_path) == before


def test_cli_sensor_the_probe_did_not_press_is_refused(
        sessions: dict[int, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    s = sessions[1]
    code, stdout, err = run_cli(["sweep-exponent", str(s.recording), "--rig", str(s.rig), *FAST,
                                 "--sensor", "mf", "-o", str(tmp_path / "out")], capsys)
    assert code == 1 and stdout == ""
    assert_error_last(err)
    assert "sensor mf shows no contact in the presses" in err
    assert "the probe pressed ff: pass --sensor ff" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("args", "match"), [
    (["--min-force", "nan"], "--min-force must be a finite number > 0, not nan"),
    (["--max-offset", "nan"], "--max-offset must be a finite number > 0, not nan"),
    (["--max-offset", "-1"], "--max-offset must be a finite number > 0"),
    (["--n-step", "inf"], "--n-step must be a finite number > 0, not inf"),
    (["--n-max", "nan"], "--n-max must be a finite number > 0"),
    (["--camera-info", "/cam/info", "--tag-size", "nan"], "--tag-size must be a finite number"),
    (["--sensor", "zz"], "no BioTac sensor 'zz' in the recording (sensors: ff, mf, rf, lf, th)"),
    (["--calibration-out", "{tmp}"], "--calibration-out {tmp} is a folder; give the file"),
    (["-o", "{tmp}/file.txt"], "-o {tmp}/file.txt is a file; give a folder"),
])
def test_cli_usage_errors_exit_2_without_output(
        args: list[str], match: str, sessions: dict[int, Any], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    s = sessions[1]
    (tmp_path / "file.txt").write_text("x\n")
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    if "-o" not in args:
        args += ["-o", str(tmp_path / "out")]
    before = snapshot(tmp_path)
    code, stdout, err = run_cli(["sweep-exponent", str(s.recording), "--rig", str(s.rig), *FAST,
                                 *args], capsys)
    assert code == 2 and stdout == ""
    assert_error_last(err)
    assert match.replace("{tmp}", str(tmp_path)) in err
    assert snapshot(tmp_path) == before
