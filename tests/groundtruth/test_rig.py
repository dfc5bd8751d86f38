"""Rig files and transforms: the example rig, hand-computed transforms, bad rig files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from biotac_calib.core.errors import RigError
from biotac_calib.groundtruth.rig import Transform, load_rig, rig_from_dict, rig_to_dict, rig_yaml_text

S2 = math.sqrt(0.5)
RIG_TEXT = """\
biotac_tag_id: 1
probe_tag_id: 9
T_biotactag_biotac: {translation: [0.0, -0.002, -0.009], rotation_xyzw: [0.0, 0.0, -0.7071068, 0.7071068]}
T_probetag_tip: {translation: [0.0, 0.0, 0.03], rotation_xyzw: [0.0, 0.0, 0.0, 1.0]}   # tip centre
T_probetag_ft: {translation: [0.0, 0.0, 0.012], rotation_xyzw: [0.0, 0.0, 0.0, 1.0]}
probe_tip_radius: 0.002   # m
biotac_radius: 0.007      # m
"""



def test_load_rig_example(tmp_path: Path) -> None:
    p = tmp_path / "x.rig.yaml"
    p.write_text(RIG_TEXT)
    rig = load_rig(p)
    assert (rig.biotac_tag_id, rig.probe_tag_id) == (1, 9)
    assert rig.probe_tip_radius_m == 0.002 and rig.biotac_radius_m == 0.007
    assert np.linalg.norm(rig.T_biotactag_biotac.rotation_xyzw) == pytest.approx(1.0, abs=1e-12)
    # -90 deg about z: the BioTac x axis is the tag's -y axis.
    np.testing.assert_allclose(rig.T_biotactag_biotac.rotation.apply([1, 0, 0]), [0, -1, 0],
                               atol=1e-6)
    again = rig_from_dict(rig_to_dict(rig))
    np.testing.assert_allclose(again.T_probetag_tip.translation_m, [0, 0, 0.03])
    text = rig_yaml_text(rig, title="a test rig")
    assert text.startswith("# a test rig\n") and "probe_tip_radius: 0.002   # m\n" in text
    assert "T_biotactag_biotac: {translation: [0.0, -0.002, -0.009], rotation_xyzw: " in text
    (tmp_path / "again.rig.yaml").write_text(text)
    written = load_rig(tmp_path / "again.rig.yaml")
    for key in ("T_biotactag_biotac", "T_probetag_tip", "T_probetag_ft"):
        np.testing.assert_allclose(getattr(written, key).as_matrix(), getattr(rig, key).as_matrix(),
                                   atol=1e-7)
    assert rig_to_dict(written)["biotac_radius"] == 0.007


def test_transform_compose_and_inverse_by_hand() -> None:
    a = Transform(np.array([1.0, 2.0, 3.0]), np.array([0, 0, S2, S2]))  # +90 deg about z
    b = Transform(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))
    # (1, 0, 0) rotated to (0, 1, 0), then shifted: (1, 3, 3).
    np.testing.assert_allclose(a.apply([1.0, 0.0, 0.0]), [1.0, 3.0, 3.0], atol=1e-12)
    np.testing.assert_allclose((a * b).translation_m, [1.0, 3.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(a.inverse().apply([1.0, 3.0, 3.0]), [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose((a * a.inverse()).as_matrix(), np.eye(4), atol=1e-12)


def test_bad_rig_files(tmp_path: Path) -> None:
    good = yaml.safe_load(RIG_TEXT)

    def write(data: object) -> Path:
        p = tmp_path / "bad.rig.yaml"
        p.write_text(yaml.safe_dump(data))
        return p

    missing = {k: v for k, v in good.items() if k != "probe_tag_id"}
    with pytest.raises(RigError, match="missing key probe_tag_id"):
        load_rig(write(missing))
    bad_q = dict(good, T_probetag_tip={"translation": [0, 0, 0.03], "rotation_xyzw": [0, 0, 0, 2]})
    with pytest.raises(RigError, match=r"T_probetag_tip\.rotation_xyzw has norm 2\.000000"):
        load_rig(write(bad_q))
    bad_shape = dict(good, T_probetag_ft={"translation": [0, 0], "rotation_xyzw": [0, 0, 0, 1]})
    with pytest.raises(RigError, match="translation must be a list of 3"):
        load_rig(write(bad_shape))
    with pytest.raises(RigError, match="not found"):
        load_rig(tmp_path / "nope.yaml")
    (tmp_path / "broken.yaml").write_text("a: [1, 2\n")
    with pytest.raises(RigError, match=r"not valid YAML \(line 2\); fix the syntax"):
        load_rig(tmp_path / "broken.yaml")
    (tmp_path / "tag.yaml").write_text("biotac_tag_id: !!python/name:os.system\n")
    with pytest.raises(RigError, match=r"tag\.yaml: YAML tag !!python/name:os\.system is not "
                                       r"allowed \(line 1\)"):
        load_rig(tmp_path / "tag.yaml")
    huge = dict(good, T_probetag_tip={"translation": [0, 0, 0.03],
                                      "rotation_xyzw": [0, 0, 1e300, 1e300]})
    with np.errstate(all="raise"), pytest.raises(RigError, match="norm inf"):
        load_rig(write(huge))
    # 1e-4 off unit: accepted and renormalized.
    near = dict(good, T_probetag_tip={"translation": [0, 0, 0.03],
                                      "rotation_xyzw": [0, 0, 0, 1.0001]})
    assert load_rig(write(near)).T_probetag_tip.rotation_xyzw[3] == 1.0
