"""The calibration's ``learned`` section: plain data through the file and back to a model
that predicts exactly as the fitted one; malformed sections refused naming the key."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from biotac_calib.calibration import Calibration, load_calibration, save_calibration
from biotac_calib.calibration.sections.learned_section import (
    LearnedModel,
    learned_section,
    model_from_section,
)
from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM
from biotac_calib.fit.learned_ridge import cross_fit
from biotac_calib.fit.probe_samples import ProbeSamples
from biotac_calib.options import LearnedOptions


def _samples(presses: int = 15, per_press: int = 30, seed: int = 5) -> ProbeSamples:
    """Presses at electrode locations in turn: that electrode pressed, force rising with pdc."""
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(presses):
        i = p % 19
        f = rng.uniform(0.1, 3.0, per_press)
        e = rng.normal(0.0, 5.0, (per_press, 19))
        e[:, i] -= 400.0 * (1.0 - np.exp(-f / 1.5))
        pdc = 80.0 * np.minimum(f, 2.2) + rng.normal(0.0, 0.5, per_press)
        rows.append((e, pdc, np.tile(ELECTRODE_SURFACE_MM[i], (per_press, 1)), f,
                     np.full(per_press, p)))
    e, pdc, c, f, press = (np.concatenate(x) for x in zip(*rows, strict=True))
    return ProbeSamples(sensor_id="ff", t_ns=np.arange(f.size, dtype=np.int64), electrodes=e,
                        pdc=pdc, contact_mm=c, normal_force_n=f, press_id=press.astype(np.int64),
                        radius_mm=7.0)


@pytest.fixture(scope="module")
def model() -> LearnedModel:
    fitted = cross_fit(_samples(), LearnedOptions(ridge_alphas=(1e-3, 0.1))).model
    assert fitted is not None
    return fitted


def test_the_section_goes_through_the_file_and_predicts_exactly(model: LearnedModel,
                                                                 tmp_path: Path) -> None:
    path = tmp_path / "cal.yaml"
    cal = Calibration().with_section("ff", "learned", learned_section(model))
    save_calibration(cal, path, provenance={"tool": "test"})
    back = load_calibration(path).section("ff", "learned")
    assert back == learned_section(model)
    again = model_from_section(back)
    probe = _samples(presses=4, seed=9)
    np.testing.assert_array_equal(again.predict_force(probe.electrodes, probe.pdc),
                                  model.predict_force(probe.electrodes, probe.pdc))
    np.testing.assert_array_equal(again.predict_contact(probe.electrodes, probe.pdc),
                                  model.predict_contact(probe.electrodes, probe.pdc))
    assert again.heldout == model.heldout and again.force_range_n == model.force_range_n


def test_the_section_holds_plain_data_only(model: LearnedModel) -> None:
    section = learned_section(model)
    assert section["kind"] == "ridge-poly" and section["features"] == model.features
    assert len(section["coef_contact"]) == 3
    assert all(len(row) == len(section["features"]) for row in section["coef_contact"])

    def plain(v: Any) -> bool:
        if isinstance(v, dict):
            return all(isinstance(k, str) and plain(x) for k, x in v.items())
        if isinstance(v, list):
            return all(plain(x) for x in v)
        return v is None or isinstance(v, (str, int, float))

    assert plain(section)


def _broken(section: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    out = copy.deepcopy(section)
    if value is KeyError:
        del out[key]
    else:
        out[key] = value
    return out


@pytest.mark.parametrize(("key", "value", "named"), [
    ("coef_force", KeyError, "'coef_force'"),
    ("kind", "mlp", "learned.kind"),
    ("degree", 7, "learned.degree"),
    ("degree_force", 3, "learned.degree_force"),
    ("features", ["pdc"], "learned.features"),
    ("mean", [0.0, 1.0], "learned.mean"),
    ("scale", "x", "learned.scale"),
    ("coef_force", None, "learned.coef_force"),
    ("coef_contact", [[0.0]], "learned.coef_contact"),
    ("intercept_contact", [1.0, 2.0], "learned.intercept_contact"),
    ("alpha_force", -1.0, "learned.alpha_force"),
    ("intercept_force", float("nan"), "learned.intercept_force"),
    ("force_range_n", [0.1], "learned.force_range_n"),
    ("heldout", {"force_median_abs_error_n": "small"}, "learned.heldout"),
])
def test_a_malformed_section_is_refused_naming_the_key(model: LearnedModel, key: str,
                                                       value: Any, named: str) -> None:
    section = _broken(learned_section(model), key, value)
    with pytest.raises(CalibrationFileError, match=named.replace(".", r"\.")):
        model_from_section(section)


def test_a_bad_element_is_named_by_its_index(model: LearnedModel) -> None:
    section = learned_section(model)
    section["scale"][3] = 0.0
    with pytest.raises(CalibrationFileError, match=r"learned\.scale\[3\] must be > 0"):
        model_from_section(section)
    section = learned_section(model)
    section["coef_contact"][2] = section["coef_contact"][2][:-1]
    with pytest.raises(CalibrationFileError, match=r"learned\.coef_contact\[2\]"):
        model_from_section(section)


def test_loading_a_file_with_a_malformed_section_names_the_sensor_and_key(
        model: LearnedModel, tmp_path: Path) -> None:
    path = tmp_path / "cal.yaml"
    save_calibration(Calibration().with_section("ff", "learned", learned_section(model)), path,
                     provenance={"tool": "test"})
    text = path.read_text(encoding="utf-8").replace("kind: ridge-poly", "kind: forest")
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CalibrationFileError, match=r"sensors\.ff\.learned\.kind") as info:
        load_calibration(path)
    assert "\n" not in str(info.value)
    with pytest.raises(CalibrationFileError, match=r"sensors\.ff\.learned\.alpha_force"):
        Calibration().with_section("ff", "learned",
                                   _broken(learned_section(model), "alpha_force", 0))
