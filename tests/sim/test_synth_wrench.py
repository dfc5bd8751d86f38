"""``synth grasp --wrench`` (an instrumented object) and ``--noise-scale`` (issue 22)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from builders import assert_one_line_error, run_cli

from biotac_calib.ingest import read_recording
from biotac_calib.sim.common import noise_scaled
from biotac_calib.sim.grasp_scenario import build_grasp
from biotac_calib.sim.model import DEFAULT_CONSTANTS


def test_noise_scaled_scales_only_the_noise_constants() -> None:
    c = noise_scaled(2.0)
    assert (c.noise_pdc, c.noise_electrode, c.noise_tdc, c.noise_tac, c.noise_pac) == (
        0.9, 1.2, 1.0, 2.0, 7.0)
    same = {k: v for k, v in c.to_dict().items() if not k.startswith("noise_")}
    assert same == {k: v for k, v in DEFAULT_CONSTANTS.to_dict().items()
                    if not k.startswith("noise_")}
    assert noise_scaled(1.0) is DEFAULT_CONSTANTS


def test_the_wrench_measures_the_grip_and_leaves_the_tactile_data_as_they_were() -> None:
    plain = build_grasp(seed=2, grasps=2)
    inst = build_grasp(seed=2, grasps=2, wrench=True)
    assert plain.wrench is None and inst.wrench is not None
    for f, c in plain.counts.items():  # its own random stream
        np.testing.assert_array_equal(c.pdc, inst.counts[f].pdc)
        np.testing.assert_array_equal(c.electrodes, inst.counts[f].electrodes)
    w, truth = inst.wrench, inst.truth["wrench"]
    assert np.all(np.diff(w.stamps_ns) == 4_000_000)  # 250 Hz
    # along the axis, less the bias: the mean of the two fingertip forces, within the noise
    t_rel = (w.stamps_ns - inst.stamps_ns[0]) * 1e-9
    t_tac = (inst.stamps_ns - inst.stamps_ns[0]) * 1e-9
    grip = np.mean([np.interp(t_rel, t_tac, inst.contacts[f].force_n) for f in ("ff", "th")],
                   axis=0)
    normal = (w.force_n - np.asarray(truth["bias_force_n"])) @ np.asarray(truth["axis"])
    assert np.max(grip) > 0.5
    # 0.01 N per axis; interpolating the 100 Hz tracks costs a little on the rises
    assert np.std(normal - grip) < 0.02 and abs(np.mean(normal - grip)) < 0.005
    assert truth["noise_force_n"] == 0.01 and "mean of the ff and th" in truth["meaning"]


def test_cli_synth_grasp_wrench_and_noise_scale(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "g.bag"
    code, _, err = run_cli(["synth", "grasp", "-o", str(out), "--presses", "2", "--wrench",
                            "--noise-scale", "2", "--seed", "4"], capsys)
    assert code == 0, err
    rec = read_recording([out])
    assert rec.wrench is not None and rec.wrench.topic == "/wireless_ft/wrench_3"
    truth = yaml.safe_load(out.with_suffix(".truth.yaml").read_text())
    assert truth["grasp"]["noise_scale"] == 2.0 and truth["model"]["noise_pdc"] == 0.9
    assert truth["wrench"]["messages"] == len(rec.wrench)
    for args in (["synth", "probe", "-o", str(tmp_path / "p.bag"), "--noise-scale", "2"],
                 ["synth", "coldstart", "-o", str(tmp_path / "c.bag"), "--wrench"],
                 ["synth", "grasp", "-o", str(tmp_path / "x.bag"), "--noise-scale", "0"]):
        code, _, err = run_cli(args, capsys)
        assert code == 2, args
        assert_one_line_error(err)
    assert "--noise-scale does not apply to probe" in run_cli(
        ["synth", "probe", "-o", str(tmp_path / "p.bag"), "--noise-scale", "2"], capsys)[2]
    assert not list(tmp_path.glob("[pcx].*"))
