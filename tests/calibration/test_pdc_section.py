"""The pdc calibration section (round trip, malformed files named by key), the lab runtime's
force_calibration.yaml, and the PdcRun round trip (saved, loaded, the same figures)."""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from builders import pdc_samples

from biotac_calib.calibration import Calibration, load_calibration, save_calibration
from biotac_calib.calibration.lab_export import export_lab_force
from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.fit.pdc_fit import PdcFit, fit_pdc, pdc_section, transfer_arrays
from biotac_calib.jobs.fit_pdc_job import PdcRun, pdc_run
from biotac_calib.options import PdcOptions


@pytest.fixture(scope="module")
def fit() -> PdcFit:
    return fit_pdc(pdc_samples(presses=60, seed=2))


def _write(path: Path, section: Any) -> Path:
    doc = {"format": "biotac-calib/1", "provenance": {}, "sensors": {"ff": {"pdc": section}}}
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def test_the_section_survives_the_calibration_file(fit: PdcFit, tmp_path: Path) -> None:
    section = pdc_section(fit)
    assert set(section) >= {"newtons_per_count", "intercept_newton", "linear_max_newton",
                            "samples", "rmse_newton", "knee_source"}
    cal = Calibration().with_section("ff", "pdc", section)
    save_calibration(cal, tmp_path / "cal.yaml", provenance={"tool": "test"})
    again = load_calibration(tmp_path / "cal.yaml").section("ff", "pdc")
    assert again == section
    npc, intercept, top = transfer_arrays(again)
    np.testing.assert_allclose(npc, fit.newtons_per_count, rtol=1e-8)
    np.testing.assert_allclose(intercept, fit.intercept_newton, rtol=1e-8, atol=1e-12)
    assert top == fit.linear_max_newton


@pytest.mark.parametrize(("change", "key"), [
    (lambda s: s.pop("newtons_per_count"), "newtons_per_count"),
    (lambda s: s.__setitem__("newtons_per_count", [0.01] * 18), "newtons_per_count"),
    (lambda s: s["newtons_per_count"].__setitem__(3, -0.01), "newtons_per_count: E4"),
    (lambda s: s["intercept_newton"].__setitem__(0, "x"), "intercept_newton: E1"),
    (lambda s: s.__setitem__("linear_max_newton", 0), "linear_max_newton"),
    (lambda s: s["samples"].__setitem__(5, -1), "samples: E6"),
    (lambda s: s.__setitem__("knee_source", "guess"), "knee_source"),
    (lambda s: s.__setitem__("source", ["electrode"] * 19 + ["x"]), "source"),
    (lambda s: s.__setitem__("rmse_newton", "none"), "rmse_newton"),
])
def test_a_malformed_section_is_refused_naming_its_key(fit: PdcFit, tmp_path: Path, change: Any,
                                                       key: str) -> None:
    section = copy.deepcopy(pdc_section(fit))
    change(section)
    path = _write(tmp_path / "bad.yaml", section)
    with pytest.raises(CalibrationFileError) as info:
        load_calibration(path)
    # the calibration file adds the key's line: "sensors.ff.pdc.samples (line 30): E6 is -1 ..."
    message = re.sub(r" \(line \d+\)", "", str(info.value))
    assert f"sensors.ff.pdc.{key}" in message or f"sensors.ff.pdc has no {key}" in message, message
    assert "\n" not in message


def test_a_section_that_is_no_mapping_is_refused(tmp_path: Path) -> None:
    with pytest.raises(CalibrationFileError, match=r"sensors\.ff\.pdc( \(line \d+\))? must be a mapping"):
        load_calibration(_write(tmp_path / "bad.yaml", [1, 2]))


def test_the_lab_file_holds_19_newtons_per_count(fit: PdcFit, tmp_path: Path) -> None:
    path = export_lab_force(pdc_section(fit), tmp_path)
    assert path == tmp_path / "force_calibration.yaml"
    text = path.read_text(encoding="utf-8")
    doc = yaml.safe_load(text)
    assert list(doc) == ["pdc_calibration"]
    values = doc["pdc_calibration"]
    assert len(values) == 19 and all(isinstance(v, float) for v in values)
    np.testing.assert_allclose(values, fit.newtons_per_count, rtol=1e-8)
    header = [line for line in text.splitlines() if line.startswith("#")]
    assert header and "newtons per pdc count" in header[0]
    assert f"linear up to {fit.linear_max_newton:.3g} N" in text
    with pytest.raises(CalibrationFileError, match="linear_max_newton"):
        export_lab_force({**pdc_section(fit), "linear_max_newton": -1.0}, tmp_path)


def test_a_pdc_run_saves_loads_and_redraws_the_same_figures(tmp_path: Path) -> None:
    from biotac_calib.plots.force_figures import plot_pdc_vs_force

    contact = {"method": "improved", "exponent": 1.0, "radius_mm": 7.0}
    run = pdc_run(pdc_samples(presses=40, seed=4), PdcOptions(min_samples=20), contact=contact)
    run.save(tmp_path / "run")
    again = PdcRun.load(tmp_path / "run")
    assert again.options == run.options and again.contact == contact
    assert again.section() == run.section()
    # every array and value the figures draw from comes back exactly ...
    arrays, meta = run.to_arrays()
    arrays_again, meta_again = again.to_arrays()
    assert sorted(arrays) == sorted(arrays_again) and meta == meta_again
    for name, value in arrays.items():
        np.testing.assert_array_equal(arrays_again[name], value, err_msg=name)
    assert "idw_estimated_n" in arrays
    # ... so a figure redraws to the same bytes (one is drawn: each costs seconds here)
    first = plot_pdc_vs_force(run, tmp_path / "a.png")
    assert plot_pdc_vs_force(again, tmp_path / "b.png").read_bytes() == first.read_bytes()
