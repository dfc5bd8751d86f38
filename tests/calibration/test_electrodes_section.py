"""The ``electrodes`` section: it round-trips through the calibration file, a malformed one is
refused with a one-line message naming the key (and its line), and the pipeline's calibration
stage applies it."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from builders import stream_from_arrays

from biotac_calib.calibration import Calibration, load_calibration, save_calibration
from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM
from biotac_calib.fit.electrode_fit import (
    calibrated_values,
    electrode_minima,
    electrode_section,
    fit_electrodes,
    fit_from_section,
)
from biotac_calib.fit.probe_samples import ProbeSamples
from biotac_calib.pipeline import replay
from biotac_calib.pipeline.electrode_stage import steps_from_sections


def _poly_section(method: str = "absolute") -> dict[str, Any]:
    rng = np.random.default_rng(3)
    counts = [80] * 17 + [0, 12]  # E18 never pressed, E19 too rarely: both flagged
    contact = np.concatenate([ELECTRODE_SURFACE_MM[i] + rng.normal(0, 0.2, (n, 3))
                              for i, n in enumerate(counts)])
    own = np.repeat(np.arange(19), counts)
    e = rng.normal(0, 2, (own.size, 19))
    x = -rng.uniform(10, 400, own.size)
    e[np.arange(own.size), own] = x
    s = ProbeSamples(sensor_id="ff", t_ns=np.arange(own.size), electrodes=e,
                     pdc=np.zeros(own.size), contact_mm=contact, normal_force_n=0.01 * -x,
                     press_id=np.arange(own.size) // 20, radius_mm=7.0)
    return electrode_section(fit_electrodes(s, method=method))


def _min_section() -> dict[str, Any]:
    e = -np.abs(np.random.default_rng(4).normal(0, 100, (500, 19)))
    e[:, 4] = 3.0
    return electrode_section(electrode_minima(e))


@pytest.mark.parametrize("make", [_poly_section, _min_section])
def test_section_round_trips_through_the_calibration_file(tmp_path: Path, make: Any) -> None:
    sec = make()
    path = tmp_path / "calibration.yaml"
    cal = Calibration().with_section("ff", "temperature", {"alpha": [0.1] * 19})
    save_calibration(cal.with_section("ff", "electrodes", sec), path,
                     provenance={"command_line": ["test"]})
    back = load_calibration(path).section("ff", "electrodes")
    assert back is not None and back["method"] == sec["method"]
    assert back["calibrated"] == sec["calibrated"] and back["samples"] == sec["samples"]
    assert load_calibration(path).section("ff", "temperature") == {"alpha": [0.1] * 19}
    e = np.random.default_rng(5).normal(-50, 80, (200, 19))
    # 9 significant digits in the file: the same values to that precision
    np.testing.assert_allclose(calibrated_values(e, back), calibrated_values(e, sec),
                               rtol=1e-7, atol=1e-9)
    fit = fit_from_section(back)
    assert electrode_section(fit)["calibrated"] == sec["calibrated"]


def _broken(key: str, value: Any, *, method: str = "absolute") -> dict[str, Any]:
    sec = copy.deepcopy(_poly_section(method) if method != "minimum" else _min_section())
    if value is KeyError:
        del sec[key]
    elif "[" in key:
        name, idx = key.rstrip("]").split("[")
        sec[name][int(idx)] = value
    else:
        sec[key] = value
    return sec


BROKEN = [
    ("method", "cubic", "electrodes.method must be one of absolute, partial, minimum"),
    ("coef", KeyError, "electrodes.coef is missing"),
    ("degree", 3.5, "electrodes.degree must be an integer"),
    ("calibrated", [True] * 18, "electrodes.calibrated must be a list of 19 entries"),
    ("samples[2]", -1, r"electrodes.samples\[2\] must be an integer >= 0"),
    ("coef[0]", [1.0, 2.0], r"electrodes.coef\[0\] must be 4 finite numbers"),
    ("domain[1]", [5.0, 10.0], r"electrodes.domain\[1\] must have lo < hi and lo < 0"),
    ("minima", [-1.0] * 19, "electrodes.minima must be null for the absolute method"),
]


@pytest.mark.parametrize(("key", "value", "match"), BROKEN)
def test_malformed_section_is_refused_naming_the_key(tmp_path: Path, key: str, value: Any,
                                                     match: str) -> None:
    sec = _broken(key, value)
    with pytest.raises(CalibrationFileError, match=f"sensors.ff.{match}") as info:
        Calibration().with_section("ff", "electrodes", sec)
    assert "\n" not in str(info.value)
    # in a file: the message names the file, the key and its line
    good = tmp_path / "good.yaml"
    save_calibration(Calibration().with_section("ff", "electrodes", _poly_section()), good,
                     provenance={})
    text = good.read_text()
    import yaml

    data = yaml.safe_load(text)
    data["sensors"]["ff"]["electrodes"] = sec
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data, sort_keys=True))
    with pytest.raises(CalibrationFileError) as info:
        load_calibration(bad)
    msg = str(info.value)
    assert msg.startswith(f"{bad}: sensors.ff.electrodes") and "(line " in msg
    assert "\n" not in msg


def test_minimum_section_refuses_a_positive_minimum() -> None:
    sec = _min_section()
    sec["minima"][0] = 12.0
    with pytest.raises(CalibrationFileError, match=r"electrodes.minima\[0\] must be negative"):
        Calibration().with_section("ff", "electrodes", sec)


def test_the_calibration_stage_applies_the_stored_method() -> None:
    sec = _poly_section("partial")
    assert steps_from_sections({"temperature": {"alpha": [0.0] * 19}}) == []
    steps = steps_from_sections({"temperature": {"alpha": [0.0] * 19}, "electrodes": sec})
    assert len(steps) == 1
    rng = np.random.default_rng(6)
    n = 600
    e = 3000.0 + rng.normal(0, 0.6, (n, 19))
    e[300:400, 2] -= 150.0  # a press on E3
    pdc = 1500.0 + rng.normal(0, 0.4, n)
    pdc[300:400] += 200.0
    stream = stream_from_arrays(e, pdc, np.full(n, 1500.0))
    plain = replay(stream)
    res = replay(stream, calibration_steps=steps)
    np.testing.assert_array_equal(res.normalized_electrodes, plain.normalized_electrodes)
    np.testing.assert_array_equal(res.calibrated_pdc, plain.calibrated_pdc)
    np.testing.assert_allclose(res.calibrated_electrodes,
                               calibrated_values(plain.normalized_electrodes, sec))
    assert res.calibrated_electrodes[350, 2] < 0  # the pressed electrode stays negative
    with pytest.raises(CalibrationFileError, match="electrodes.method"):
        steps_from_sections({"electrodes": {**sec, "method": "cubic"}})
