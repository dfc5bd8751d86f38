"""Ground truth per sample: hand-computed contacts and forces, off-surface drops, rig errors."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from builders import hand_rig, hand_streams, tags_static, wrench_of

from biotac_calib.core.errors import RecordingError, RigError
from biotac_calib.groundtruth.rig import rig_from_dict, rig_to_dict
from biotac_calib.groundtruth.truth import RigStreams, ground_truth
from biotac_calib.ingest.recording import TagPoses


def test_ground_truth_hand_computed_90_degrees() -> None:
    truth = ground_truth(hand_streams(), hand_rig(), sensor_id="ff", min_force_n=0.3)
    assert truth.counts["valid"] == truth.counts["samples"] == 200
    np.testing.assert_allclose(truth.tip_mm[truth.valid], np.tile([-5.0, 0.0, -9.0], (200, 1)),
                               atol=1e-9)
    # x < 0: the cylinder, x kept, (y, z) scaled to 7 mm.
    np.testing.assert_allclose(truth.contact_mm[truth.valid], np.tile([-5, 0, -7], (200, 1)),
                               atol=1e-9)
    np.testing.assert_allclose(truth.tip_offset_mm, 0.0, atol=1e-9)  # 9 - 7 - 2
    # F/T z flipped about x: measured +2 z is -2 z on the probe tag = camera; the probe pushes
    # the BioTac with +2 N camera z = BioTac z (a rotation about z keeps z).
    np.testing.assert_allclose(truth.force_biotac_n, np.tile([0, 0, 2.0], (200, 1)), atol=1e-9)
    np.testing.assert_allclose(truth.normal_force_n, 2.0, atol=1e-9)  # inward normal is +z
    assert len(truth.presses) == 1 and truth.presses[0].samples == 200
    np.testing.assert_allclose(truth.presses[0].mean_contact_mm, [-5, 0, -7], atol=1e-9)


def test_ground_truth_sphere_side_and_lateral_force() -> None:
    # Tip at BioTac (9, 0, 0) mm = camera (0.1, 0.019, 0.5): the fingertip sphere.
    st = hand_streams(np.tile([0.0, -1.5, 0.0], (1050, 1)))
    tags = dict(st.tags)
    tags[9] = tags_static(tags[9].t_ns, 9, [0.1, 0.019, 0.47], [0, 0, 0, 1])
    truth = ground_truth(RigStreams(st.t_ns, tags, st.wrench), hand_rig())
    np.testing.assert_allclose(truth.contact_mm[truth.valid][0], [7.0, 0.0, 0.0], atol=1e-9)
    # F/T y flipped by the 180 deg x rotation: the probe feels +1.5 N camera y = BioTac +x
    # (pushed out of the skin), so it pushes the BioTac with -1.5 N x: inward, +1.5 N normal.
    np.testing.assert_allclose(truth.force_biotac_n[truth.valid][0], [-1.5, 0, 0], atol=1e-9)
    np.testing.assert_allclose(truth.normal_force_n[truth.valid], 1.5, atol=1e-9)


def test_off_surface_samples_are_dropped() -> None:
    st = hand_streams()
    tags = dict(st.tags)
    # Probe 6 mm lower: tip centre 15 mm from the axis, 6 mm off the skin (15 - 7 - 2).
    tags[9] = tags_static(tags[9].t_ns, 9, [0.1, 0.005, 0.455], [0, 0, 0, 1])
    truth = ground_truth(RigStreams(st.t_ns, tags, st.wrench), hand_rig(), max_offset_mm=5.0)
    np.testing.assert_allclose(truth.tip_offset_mm, 6.0, atol=1e-9)
    assert truth.counts["off_surface"] == 200 and truth.counts["valid"] == 0
    ok = ground_truth(RigStreams(st.t_ns, tags, st.wrench), hand_rig(), max_offset_mm=6.5)
    assert ok.counts["valid"] == 200


def test_excluded_samples_are_counted_as_saturated_and_never_valid() -> None:
    st = hand_streams()
    exclude = np.zeros(st.t_ns.size, dtype=bool)
    exclude[50:90] = True
    truth = ground_truth(st, hand_rig(), exclude=exclude)
    assert truth.counts["saturated"] == 40 and truth.counts["valid"] == 160
    assert not truth.valid[exclude].any() and truth.valid[~exclude].all()
    assert len(truth.presses) == 1 and truth.presses[0].valid_samples == 160
    with pytest.raises(ValueError, match="exclude has 3 flags"):
        ground_truth(st, hand_rig(), exclude=np.zeros(3, dtype=bool))


def test_non_finite_wrench_and_tag_poses_are_dropped_and_counted() -> None:
    st = hand_streams()
    force = np.array(st.wrench.force_n)
    force[400:500] = np.nan  # 0.2 s of the 500 Hz F/T, in the middle of the press
    force[700, 1] = -np.inf
    tags = dict(st.tags)
    q = np.array(tags[9].quaternion_xyzw)
    q[10] = np.nan
    q[20] = 0.0  # not a rotation
    tags[9] = TagPoses(9, "camera", tags[9].t_ns, tags[9].translation_m, q)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        truth = ground_truth(RigStreams(st.t_ns, tags, wrench_of(st.wrench.t_ns, force)),
                             hand_rig())
    c = truth.counts
    assert c["nonfinite_wrench"] == 101 and c["nonfinite_tags"] == 2
    assert c["wrench_gap"] > 0 and c["valid"] == 200 - c["wrench_gap"] - c["tag_gap"]
    assert len(truth.presses) == 1  # not split by the 0.2 s of NaN
    assert np.isfinite(truth.normal_force_n[truth.valid]).all()
    only_bad = np.full_like(force, np.nan)
    with pytest.raises(RecordingError, match=r"no \(finite\) samples in /wireless_ft/wrench_3"):
        ground_truth(RigStreams(st.t_ns, st.tags, wrench_of(st.wrench.t_ns, only_bad)),
                     hand_rig())


def test_unknown_tag_ids_and_no_overlap() -> None:
    rig = rig_from_dict(dict(rig_to_dict(hand_rig()), probe_tag_id=4))
    with pytest.raises(RigError, match=r"tag id 4 not in the recording \(tag ids found: 1, 9\)"):
        ground_truth(hand_streams(), rig)
    st = hand_streams()
    late = RigStreams(st.t_ns + 10_000_000_000, st.tags, st.wrench)
    with pytest.raises(RecordingError, match="no overlap in time"):
        ground_truth(late, hand_rig())


OLD_NAMES = ("QUATERNION_TOLERANCE", "RIG_DECIMALS", "RIG_KEYS", "TAG_FAMILIES", "Aligned",
             "BoolArray", "FloatArray", "IntArray", "Press", "Rig", "RigStreams", "Transform",
             "Truth", "detect_tags", "ground_truth", "interpolate_poses", "interpolate_vectors",
             "load_rig", "median_period_ns", "rig_from_dict", "rig_to_dict", "rig_yaml_text",
             "segment_presses", "tag_poses_from_camera", "tag_poses_from_images",
             "transform_from_dict", "wrench_bias")


def test_package_keeps_the_old_names_without_importing_opencv() -> None:
    # The public names of the former groundtruth.py module; the camera ones load on first use.
    code = ("import sys, biotac_calib.groundtruth as g\n"
            "assert 'cv2' not in sys.modules\n"
            f"missing = [n for n in {OLD_NAMES!r} if not hasattr(g, n)]\n"
            "assert not missing, missing\n"
            "assert sorted(g.__all__) == sorted(" + repr(OLD_NAMES) + ")\n"
            "from biotac_calib.ingest import tags\n"
            "assert g.detect_tags is tags.detect_tags\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
