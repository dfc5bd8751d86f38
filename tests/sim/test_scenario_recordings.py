"""Scenario recordings: read back exactly in both containers, same seed same bytes, truth."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from biotac_calib.core.geometry import REGIONS, nearest_electrodes, project_to_surface
from biotac_calib.core.units import celsius_to_tdc
from biotac_calib.ingest import FINGERS, Recording, read_recording
from biotac_calib.sim.coldstart import ColdstartParams, build_coldstart, coldstart
from biotac_calib.sim.grasp_scenario import GraspParams, build_grasp
from biotac_calib.sim.model import MODEL_VERSION, sample_hand
from biotac_calib.sim.probe import ProbeParams, build_probe, probe
from biotac_calib.sim.synth_recording import (
    CAMERA_FRAME,
    FT_FRAME,
    START_T_NS,
    TACTILE_TOPIC,
    Synthesis,
    SynthResult,
    write_synthesis,
)

Written = tuple[Synthesis, dict[str, SynthResult]]
"""A scenario and its recordings by container ("bag", "mcap")."""


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()



@pytest.fixture(scope="module")
def cold(tmp_path_factory: pytest.TempPathFactory) -> Written:
    d = tmp_path_factory.mktemp("cold")
    syn = build_coldstart(ColdstartParams(seed=3, minutes=0.5, unplugged=("rf",)))
    res = {fmt: write_synthesis(syn, d / f"cold.{fmt}", fmt=fmt)
           for fmt in ("bag", "mcap")}
    return syn, res


@pytest.fixture(scope="module")
def probe_rec(tmp_path_factory: pytest.TempPathFactory) -> Written:
    d = tmp_path_factory.mktemp("probe")
    syn = build_probe(ProbeParams(seed=2, presses=24))
    res = {fmt: write_synthesis(syn, d / f"probe.{fmt}", fmt=fmt)
           for fmt in ("bag", "mcap")}
    return syn, res


def _assert_sensors_equal(rec: Recording, syn: Synthesis,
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
    assert res["bag"].messages == res["mcap"].messages == {TACTILE_TOPIC: 3000}


def test_probe_reads_back_exactly_in_both_containers(probe_rec: Written) -> None:
    syn, res = probe_rec
    assert syn.wrench is not None and syn.tags is not None
    recs = {fmt: read_recording([res[fmt].recording]) for fmt in ("bag", "mcap")}
    for rec in recs.values():
        _assert_sensors_equal(rec, syn)
        w = rec.wrench
        assert w is not None and w.frame_id == FT_FRAME
        np.testing.assert_array_equal(w.t_ns, syn.wrench.stamps_ns)
        np.testing.assert_array_equal(w.force_n, syn.wrench.force_n)
        np.testing.assert_array_equal(w.torque_nm, syn.wrench.torque_nm)
        assert set(rec.tags) == {1, 9}
        for j, tag_id in enumerate(syn.tags.ids):
            seen = syn.tags.seen[:, j]
            tp = rec.tags[tag_id]
            assert tp.frame_id == CAMERA_FRAME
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
        again = coldstart(tmp_path / f"again.{fmt}", fmt=fmt, seed=3, minutes=0.5,
                                    unplugged=("rf",))
        assert _sha(again.recording) == _sha(res[fmt].recording)
        assert again.truth.read_text() == res[fmt].truth.read_text()
        assert again.rig.read_text() == res[fmt].rig.read_text()
    other = coldstart(tmp_path / "other.bag", seed=4, minutes=0.5, unplugged=("rf",))
    assert _sha(other.recording) != _sha(res["bag"].recording)


def test_probe_same_seed_same_bytes(tmp_path: Path) -> None:
    a = probe(tmp_path / "a.mcap", fmt="mcap", seed=9, presses=3)
    b = probe(tmp_path / "b.mcap", fmt="mcap", seed=9, presses=3)
    assert _sha(a.recording) == _sha(b.recording)
    assert a.truth.read_text() == b.truth.read_text()


def test_truth_file_holds_generating_parameters(cold: Written) -> None:
    _, res = cold
    text = res["bag"].truth.read_text()
    truth = yaml.safe_load(text)
    assert truth == res["bag"].truth_data
    assert truth["seed"] == 3 and truth["scenario"] == "coldstart"
    assert truth["model_version"] == MODEL_VERSION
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
    assert not re.search(r"\d\.\d{7,}", text)
    assert "e-" not in text.replace("model_version", "")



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
        assert p["start_t_ns"] - p["start_rel_ns"] == START_T_NS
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
    syn = build_grasp(GraspParams(seed=1, grasps=3))
    res = write_synthesis(syn, tmp_path / "g.mcap", fmt="mcap")
    rec = read_recording([res.recording])
    _assert_sensors_equal(rec, syn)
    presses = res.truth_data["presses"]
    assert {p["sensor"] for p in presses} == {"ff", "th"} and len(presses) == 6
    for s in ("ff", "th"):
        assert np.ptp(syn.counts[s].pdc) > 60
    assert np.ptp(syn.counts["rf"].pdc) < 30
    assert rec.wrench is None and not rec.tags

