"""Time alignment: linear and slerp interpolation, gaps and the common span."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builders import hand_rig, hand_streams, wrench_of
from scipy.spatial.transform import Rotation

from biotac_calib.groundtruth.align import interpolate_poses
from biotac_calib.groundtruth.truth import RigStreams, ground_truth
from biotac_calib.ingest.recording import TagPoses


def test_interpolation_and_slerp_between_detections() -> None:
    t = np.array([0, 100_000_000], dtype=np.int64)
    q = Rotation.from_rotvec([[0, 0, 0], [0, 0, math.pi / 2]]).as_quat()
    trans, quat = interpolate_poses(t, [[0.0, 0.0, 0.0], [1.0, 2.0, 0.0]], q,
                                    np.array([25_000_000, 50_000_000, 150_000_000]))
    np.testing.assert_allclose(trans.values[:2], [[0.25, 0.5, 0], [0.5, 1.0, 0]])
    angle = Rotation.from_quat(quat[1]).as_euler("xyz", degrees=True)[2]
    assert angle == pytest.approx(45.0, abs=1e-9)
    assert trans.ok.tolist() == [True, True, False]  # never extrapolated
    assert np.isnan(quat[2]).all()


def test_gaps_and_span_are_dropped_and_counted() -> None:
    st = hand_streams(tactile_s=3.0)  # tags and wrench end at 2.1 s
    bt = st.tags[9]
    keep = (bt.t_ns < 500_000_000) | (bt.t_ns > 900_000_000)  # 0.4 s hole > 3 periods (0.1 s)
    tags = {1: st.tags[1], 9: TagPoses(9, "camera", bt.t_ns[keep], bt.translation_m[keep],
                                       bt.quaternion_xyzw[keep])}
    w = st.wrench
    wkeep = (w.t_ns < 1_500_000_000) | (w.t_ns > 1_520_000_000)  # 20 ms hole > 3 x 2 ms
    truth = ground_truth(RigStreams(st.t_ns, tags, wrench_of(w.t_ns[wkeep], w.force_n[wkeep])),
                         hand_rig())
    c = truth.counts
    last_tag = int(st.tags[1].t_ns[-1])
    assert c["outside_overlap"] == int((st.t_ns > last_tag).sum()) == 90  # 2.10 .. 2.99 s
    hole = (st.t_ns > bt.t_ns[~keep][0] - 33_333_333) & (st.t_ns < bt.t_ns[~keep][-1] + 33_333_334)
    assert c["tag_gap"] == int(hole.sum()) and c["tag_gap"] > 40
    assert c["wrench_gap"] == 3  # 1.50, 1.51, 1.52 s lie in the 1.498 .. 1.522 s bracket
    assert np.all(np.isnan(truth.contact_mm[~truth.valid & (st.t_ns > last_tag)]))
    assert c["valid"] == c["samples"] - c["outside_overlap"] - c["tag_gap"] - c["wrench_gap"]
    # Presses are cut by force alone: the tag hole does not split the press, nor does the
    # short wrench hole (unknown force for < 0.5 s keeps the state).
    assert len(truth.presses) == 1
