"""A sensor model fitted on a probe session of a hand that is not the built-in one (seed 7),
held to the generator's known parameters, and the grasp verdicts it gives three calibrations.

The verdicts are the issue's acceptance: on the user's own sensor model, the user's own
calibration (fitted on the other half of the presses) is verified, the built-in sample
calibration (another hand) is not, and the user's calibration with its pdc gains doubled is
not.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, N_ELECTRODES
from biotac_calib.sim.model import DEFAULT_CONSTANTS, pdc_force_term, pdc_gain_at, sample_hand

pytestmark = pytest.mark.slow

USER_HAND = 7
"""Not the built-in samples' hand (seed 0)."""
PRESSES = 320


@dataclass(frozen=True)
class Probe:
    path: Path
    recording: Any
    rig: Any
    samples: Any


@pytest.fixture(scope="module")
def probe(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Probe]:
    from biotac_calib.fit.probe_samples import probe_samples
    from biotac_calib.groundtruth.rig import load_rig
    from biotac_calib.ingest.reader import read_recording
    from biotac_calib.sim.probe import ProbeParams
    from biotac_calib.sim.probe import probe as write_probe

    folder = tmp_path_factory.mktemp("user_probe")
    path = folder / "probe.bag"
    write_probe(path, params=ProbeParams(seed=USER_HAND, presses=PRESSES))
    rec = read_recording([path])
    rig = load_rig(folder / "probe.rig.yaml")
    yield Probe(path, rec, rig, probe_samples(rec, rig, sensor_id="ff"))


@pytest.fixture(scope="module")
def model(probe: Probe) -> Any:
    from biotac_calib.fit.sensor_model_fit import fit_sensor_model

    return fit_sensor_model(probe.samples)


def test_the_fit_finds_the_generators_noise_lags_and_spread(probe: Probe, model: Any) -> None:
    c = DEFAULT_CONSTANTS
    assert np.median(model.noise[:N_ELECTRODES]) == pytest.approx(c.noise_electrode, rel=0.15)
    assert model.noise[N_ELECTRODES] == pytest.approx(c.noise_pdc, rel=0.15)
    assert model.pdc_lag_s in (0.005, 0.01, 0.02)  # the generator's 10 ms and its neighbours
    assert 0.02 <= model.electrode_fast_s <= 0.08  # 40 ms
    assert model.creep_fraction > 0.05  # the creep (0.2) shows: hysteresis is modelled
    assert 0.01 <= model.gain_spread[1] <= 0.1  # pdc press-to-press gains, 5 %
    assert model.max_force_n == pytest.approx(
        float(np.nanmax(probe.samples.truth.normal_force_n)), rel=1e-3)


def test_held_out_it_beats_a_constant_response(model: Any) -> None:
    f = model.fidelity
    assert f["pdc_rmse"] < 0.3 * f["pdc_constant_rmse"]
    assert f["electrodes_median_rmse"] < 0.4 * f["electrodes_median_constant_rmse"]
    assert set(f["channels"]) == {f"E{i}" for i in range(1, 20)} | {"pdc"}


def test_near_the_pad_it_responds_as_the_true_sensor(model: Any) -> None:
    from biotac_calib.sim.model import electrode_pattern, electrode_saturation

    truth = sample_hand(USER_HAND)["ff"]
    pad = ELECTRODE_SURFACE_MM[16]
    near = model.press_points_mm[np.argsort(np.linalg.norm(model.press_points_mm - pad,
                                                           axis=1))[:10]]
    r = model.response(near, np.ones(len(near)))
    true_pdc = pdc_gain_at(near, truth.pdc_gain_nodes, DEFAULT_CONSTANTS.pdc_kernel_mm) * \
        pdc_force_term(1.0)
    assert np.median(np.abs(r[:, N_ELECTRODES] / true_pdc - 1.0)) < 0.08
    true_e = (electrode_pattern(near, truth.electrode_centre_mm) * truth.sensitivity
              * electrode_saturation(1.0))
    err = np.sqrt(np.mean((r[:, :N_ELECTRODES] - true_e) ** 2))
    assert err < 0.2 * np.sqrt(np.mean(true_e**2))


def _verified(cal: Any, model: Any, seeds: int = 5) -> list[float]:
    from biotac_calib.grasp.closed_loop import simulate_grasp_job
    from biotac_calib.options import SimulateGraspOptions

    runs = [simulate_grasp_job(cal, SimulateGraspOptions(seed=s), sensor_model=model)
            for s in range(seeds)]
    assert all(r.metrics["sensor"].startswith("a model of sensor ff") for r in runs)
    return [r.metrics["steady_state_force_n"] for r in runs if r.calibration_ok]


def test_the_grasp_verdict_comes_out_both_ways_on_the_users_sensor(probe: Probe) -> None:
    from biotac_calib.calibration import load_calibration
    from biotac_calib.options import ReportOptions
    from biotac_calib.outputs.sample_calibration import sample_calibration
    from biotac_calib.report.grasp_check import grasp_check_parts

    cal, model, check = grasp_check_parts(probe.recording, probe.rig, "ff", None, None,
                                          ReportOptions())
    assert check["calibration_presses"] + check["model_presses"] >= PRESSES - 2
    assert model.source["presses"] == check["model_presses"]
    own = _verified(cal, model)
    assert len(own) >= 4, own
    sample = _verified(load_calibration(sample_calibration()), model)
    assert len(sample) <= 3, sample
    pdc = cal.section("ff", "pdc")
    assert pdc is not None
    # twice the counts per newton: every slope halved, the blend's too
    doubled = cal.with_section("ff", "pdc", {**pdc, **{
        key: [v / 2.0 for v in pdc[key]]
        for key in ("newtons_per_count", "blend_newtons_per_count")}})
    assert len(_verified(doubled, model)) <= 3


def test_fit_sensor_model_and_simulate_grasp_on_it(probe: Probe, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    from builders import assert_one_line_error, run_cli

    out = tmp_path / "sensor_model.yaml"
    code, stdout, _ = run_cli(["fit-sensor-model", str(probe.path), "-o", str(out), "--json"],
                              capsys)
    assert code == 0
    doc = json.loads(stdout)
    assert doc["sensor"] == "ff" and doc["fidelity"]["pdc_rmse"] > 0
    assert doc["fidelity"]["pdc_rmse"] < doc["fidelity"]["pdc_constant_rmse"]
    code, stdout, _ = run_cli(["simulate-grasp", "--sensor-model", str(out), "-o",
                               str(tmp_path / "g"), "--json"], capsys)
    assert json.loads(stdout)["sensor"].startswith("a model of sensor ff fitted from")
    # without one, every output says the grasp ran on the built-in hand
    code, stdout, _ = run_cli(["simulate-grasp", "-o", str(tmp_path / "b"), "--json"], capsys)
    assert json.loads(stdout)["sensor"] == "built-in hand (seed 0)"
    # the model file is the tool's, so it is replaced; a user's file is not
    code, _, _ = run_cli(["fit-sensor-model", str(probe.path), "-o", str(out)], capsys)
    assert code == 0
    mine = tmp_path / "notes.yaml"
    mine.write_text("my: notes\n", encoding="utf-8")
    code, _, err = run_cli(["fit-sensor-model", str(probe.path), "-o", str(mine)], capsys)
    assert code == 2 and "is not a sensor model file" in err
    assert_one_line_error(err)
    assert mine.read_text(encoding="utf-8") == "my: notes\n"
