"""Statistics and helpers of ``evaluate``, against hand-computed values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biotac_calib.calibration import Calibration, make_provenance
from biotac_calib.evaluate.error_stats import contact_stats, fitted_on, force_stats, probed_sensor
from biotac_calib.ingest import read_recording
from biotac_calib.sim.scenarios import probe


def test_force_stats_by_hand() -> None:
    # errors 0.1, -0.2, 0.3, -0.4 (and a NaN estimate, left out)
    s = force_stats([1.1, 0.8, 1.3, 0.6, np.nan], [1.0, 1.0, 1.0, 1.0, 1.0])
    assert s["samples"] == 4
    assert s["mean_abs_error_n"] == pytest.approx(0.25)
    assert s["median_abs_error_n"] == pytest.approx(0.25)
    assert s["rmse_n"] == pytest.approx(np.sqrt((0.01 + 0.04 + 0.09 + 0.16) / 4), abs=1e-4)
    # 95th percentile, linear interpolation between 0.3 and 0.4 at 0.85 of the way
    assert s["p95_abs_error_n"] == pytest.approx(0.385, abs=1e-4)


def test_contact_stats_by_hand_and_empty() -> None:
    s = contact_stats([1.0, 2.0, 3.0, np.inf])
    assert (s["mean_error_mm"], s["median_error_mm"], s["samples"]) == (2.0, 2.0, 3)
    assert s["rmse_mm"] == pytest.approx(np.sqrt(14 / 3), abs=1e-4)
    assert contact_stats([])["mean_error_mm"] is None


def test_probed_sensor_and_fitted_on(tmp_path: Path) -> None:
    res = probe(tmp_path / "p.bag", fmt="bag", presses=8, seed=2, sensor="mf")
    rec = read_recording([res.recording])
    assert probed_sensor(rec) == "mf"
    other = tmp_path / "other.txt"
    other.write_text("x")
    cal = Calibration(provenance=make_provenance(command_line=["t"], inputs=[res.recording]))
    assert fitted_on(cal, [res.recording])
    assert not fitted_on(cal, [other])
    older = Calibration(provenance={"inputs": [], "history": [cal.provenance]})
    assert fitted_on(older, [res.recording])
