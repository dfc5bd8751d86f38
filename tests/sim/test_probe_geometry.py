"""The probe session's geometry follows the rig conventions the ground truth relies on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from biotac_calib.core.geometry import project_to_surface
from biotac_calib.ingest import read_recording
from biotac_calib.sim.probe import ProbeParams, build_probe
from biotac_calib.sim.synth_recording import DEFAULT_RIG, write_synthesis


def test_probe_geometry_matches_rig_conventions(tmp_path: Path) -> None:
    """inverse(T_cam_biotactag * T_biotactag_biotac) * T_cam_probetag * tip = contact + ..."""
    syn = build_probe(ProbeParams(seed=5, presses=19, tag_noise_m=0.0, tag_noise_deg=0.0,
                                  tag_dropout=0.0, ft_noise_n=0.0))
    assert syn.plan is not None
    res = write_synthesis(syn, tmp_path / "p.bag")
    rig = yaml.safe_load(res.rig.read_text())
    assert rig == DEFAULT_RIG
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
