"""The calibration file: format biotac-calib/1, merging, provenance, the lab export, and
byte-identical reruns under ``SOURCE_DATE_EPOCH``."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from builders import run_cli, snapshot, write_cold_start

from biotac_calib import __version__
from biotac_calib.calibration import (
    FORMAT,
    NO_TEMPERATURE,
    Calibration,
    alpha_for,
    export_lab_temperature,
    input_record,
    load_calibration,
    make_provenance,
    save_calibration,
    temperature_alphas,
)
from biotac_calib.core.errors import CalibrationFileError

ALPHA = np.arange(19) / 3.0  # 0, 0.333..., 0.666..., 1, ...


def _prov() -> dict[str, object]:
    return {"tool": "biotac-calib", "command_line": ["test"], "inputs": [], "utc": "fixed"}


def test_round_trip_with_fixed_precision_and_sorted_keys(tmp_path: Path) -> None:
    cal = Calibration().with_section("ff", "temperature", {"alpha": ALPHA})
    path = tmp_path / "calibration.yaml"
    save_calibration(cal, path, provenance=_prov())
    text = path.read_text()
    assert "0.333333333," in text and "5.66666667," in text  # 9 significant digits
    data = yaml.safe_load(text)
    assert data["format"] == FORMAT
    assert list(data) == sorted(data)
    back = load_calibration(path)
    back_alpha = alpha_for(back, "ff")
    assert back_alpha is not None
    np.testing.assert_allclose(back_alpha, ALPHA, rtol=1e-8)
    assert alpha_for(back, "mf") is None
    assert back.provenance["sections"] == ["ff.temperature"]
    # same calibration and provenance, same bytes
    other = tmp_path / "again.yaml"
    save_calibration(cal, other, provenance=_prov())
    assert other.read_bytes() == path.read_bytes()


def test_save_keeps_existing_sections_and_history(tmp_path: Path) -> None:
    path = tmp_path / "calibration.yaml"
    save_calibration(Calibration().with_section("ff", "temperature", {"alpha": ALPHA}), path,
                     provenance={**_prov(), "command_line": ["first"]})
    contact = {"method": "improved", "exponent": 1.1, "radius_mm": 7.0}
    save_calibration(Calibration().with_section("ff", "contact", contact), path,
                     provenance={**_prov(), "command_line": ["second"]})
    cal = load_calibration(path)
    assert cal.sensors["ff"]["contact"] == contact
    ff_alpha = alpha_for(cal, "ff")
    assert ff_alpha is not None
    np.testing.assert_allclose(ff_alpha, ALPHA, rtol=1e-8)
    assert cal.provenance["command_line"] == ["second"]
    assert cal.provenance["sections"] == ["ff.contact"]
    assert [h["command_line"] for h in cal.provenance["history"]] == [["first"]]
    # replacing a section is reported as a change, an identical one is not
    save_calibration(cal.with_section("ff", "temperature", {"alpha": ALPHA * 2}), path,
                     provenance=_prov())
    assert load_calibration(path).provenance["sections"] == ["ff.temperature"]


def test_with_section_is_a_copy_and_checks_known_sections() -> None:
    a = Calibration()
    b = a.with_section("th", "contact", {"exponent": np.float64(2.4)})
    assert a.sensors == {} and b.sensors == {"th": {"contact": {"exponent": 2.4}}}
    with pytest.raises(CalibrationFileError, match="19"):
        a.with_section("ff", "temperature", {"alpha": [0.1] * 5})
    with pytest.raises(CalibrationFileError, match="alpha"):
        a.with_section("ff", "temperature", [0.1] * 19)


@pytest.mark.parametrize(("text", "match"), [
    ("format: biotac-calib/1\nsensors: [1, 2\n", "not valid YAML"),
    ("- a\n- b\n", "no mapping"),
    ("format: biotac-calib/9\nsensors: {}\n", "format 'biotac-calib/9'"),
    ("sensors: {}\n", "no format key"),
    ("temperature_calibration: [[0.0]]\n", "no format key"),
    ("format: biotac-calib/1\nsensors: {ff: {temperature: {alpha: [1, 2]}}}\n", "2 values"),
    ("format: biotac-calib/1\nsensors: {ff: {temperature: {alpha: [a, b]}}}\n", "numbers"),
    ("format: biotac-calib/1\nsensors: {ff: 3}\n", "mapping of sections"),
    ("format: biotac-calib/1\nsensors: [ff]\n", "mapping of sensor ids"),
    # a tag the safe loader does not construct is named (never run), not called bad syntax
    ("format: biotac-calib/1\nsensors: !!python/object/apply:os.getcwd []\n",
     r": YAML tag !!python/object/apply:os\.getcwd is not allowed \(line 2\)"),
    ("format: biotac-calib/1\nsensors: !lab_tag {}\n", "YAML tag !lab_tag is not allowed"),
    # aliases would expand a small file into gigabytes: refused where they are used
    ("format: biotac-calib/1\nextra: &a [1, 2]\nmore: [*a, *a]\nsensors: {}\n",
     r"has an alias \(\*a\); YAML aliases are not allowed, write the values out \(line 3\)"),
    ("format: biotac-calib/1\nsensors: &s [*s]\n", r"has an alias \(\*s\).*\(line 2\)"),
    # the last of two keys would win without a word
    ("format: biotac-calib/1\nsensors:\n  ff:\n    pdc: {newtons_per_count: 0.01}\n"
     "    pdc: {newtons_per_count: 0.02}\n", r"has the key 'pdc' twice.*\(line 5\)"),
    ("format: biotac-calib/1\nsensors:\n  ff: {temperature: {alpha: [0]}}\n  ff: {}\n",
     r"has the key 'ff' twice.*\(line 4\)"),
    # deeper than any calibration: refused before the recursive composer overflows
    ("format: biotac-calib/1\nx: " + "[" * 3000 + "]" * 3000 + "\n", "nests deeper than 64"),
])
def test_bad_files_give_one_line_errors(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationFileError, match=match) as info:
        load_calibration(path)
    assert "\n" not in str(info.value)


def test_missing_file_and_no_overwrite_of_a_foreign_file(tmp_path: Path) -> None:
    with pytest.raises(CalibrationFileError, match="does not exist"):
        load_calibration(tmp_path / "nope.yaml")
    foreign = tmp_path / "calibration.yaml"
    foreign.write_text("temperature_calibration: [[0.0]]\n")
    with pytest.raises(CalibrationFileError):
        save_calibration(Calibration().with_section("ff", "temperature", {"alpha": ALPHA}),
                         foreign, provenance=_prov())
    assert foreign.read_text() == "temperature_calibration: [[0.0]]\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["calibration.yaml"]


def test_provenance_hashes_files_and_bag_folders(tmp_path: Path) -> None:
    f = tmp_path / "a.bag"
    f.write_bytes(b"hello")
    folder = tmp_path / "bag2"
    (folder / "sub").mkdir(parents=True)
    (folder / "metadata.yaml").write_bytes(b"meta")
    (folder / "sub" / "x.mcap").write_bytes(b"data!")
    prov = make_provenance(command_line=["biotac-calib", "fit-temperature", "a.bag"],
                           inputs=[f, folder], time_window_ns=(5, 9))
    assert prov["tool"] == "biotac-calib" and prov["version"] == __version__
    assert prov["command_line"] == ["biotac-calib", "fit-temperature", "a.bag"]
    assert prov["time_window_ns"] == [5, 9]
    assert prov["utc"].endswith("Z") and len(prov["utc"]) == 20
    first, second = prov["inputs"]
    assert first == {"name": "a.bag", "size": 5, "sha256": hashlib.sha256(b"hello").hexdigest()}
    h = hashlib.sha256()
    h.update(f"metadata.yaml\0{hashlib.sha256(b'meta').hexdigest()}\n".encode())
    h.update(f"sub/x.mcap\0{hashlib.sha256(b'data!').hexdigest()}\n".encode())
    assert second == {"name": "bag2", "size": 9, "sha256": h.hexdigest(), "folder": True}
    with pytest.raises(CalibrationFileError, match="does not exist"):
        input_record(tmp_path / "missing.bag")


def test_the_one_temperature_rule_for_every_command() -> None:
    cal = Calibration().with_section("ff", "temperature", {"alpha": ALPHA})
    got, notes = temperature_alphas(cal, {"ff": 19, "mf": 19}, source="cal.yaml")
    assert got["mf"] is None and notes == [f"no temperature alpha for mf in cal.yaml: "
                                           f"{NO_TEMPERATURE}"]
    ff_alpha = got["ff"]
    assert ff_alpha is not None
    np.testing.assert_allclose(ff_alpha, ALPHA)
    # another hand's file: both lists named
    with pytest.raises(CalibrationFileError,
                       match="sensors ff, but the recording has bt1, bt2: it is another hand"):
        temperature_alphas(cal, {"bt1": 19, "bt2": 19})
    # no temperature section at all is exactly no file: same alphas, same note
    contact_only = Calibration().with_section("ff", "contact", {"method": "improved"})
    assert temperature_alphas(contact_only, {"ff": 19}) == temperature_alphas(None, {"ff": 19})
    assert temperature_alphas(None, {"ff": 19})[1] == [
        f"no temperature alpha for ff: {NO_TEMPERATURE}"]
    # a BioTac SP's 24 electrodes against a file for 19
    with pytest.raises(CalibrationFileError, match="for 19 electrodes, but the recording's ff "
                                                   "has 24"):
        temperature_alphas(cal, {"ff": 24})
    with pytest.raises(CalibrationFileError, match="pdc section of sensor ff is for 19"):
        temperature_alphas(Calibration().with_section("ff", "pdc", {
            "newtons_per_count": [0.01] * 19, "intercept_newton": [0.0] * 19,
            "linear_max_newton": 2.0}), {"ff": 24})


def test_lab_export_rows_in_finger_order_with_zeros_for_missing(tmp_path: Path) -> None:
    cal = (Calibration()
           .with_section("th", "temperature", {"alpha": ALPHA})
           .with_section("ff", "temperature", {"alpha": ALPHA + 1})
           .with_section("bt1", "temperature", {"alpha": ALPHA + 2}))
    path, zeros = export_lab_temperature(cal, tmp_path / "lab")
    assert path == tmp_path / "lab" / "temperature_calibration.yaml"
    assert zeros == ["mf", "rf", "lf"]
    text = path.read_text()
    assert "# no fit for mf, rf, lf: rows of zeros" in text
    rows = np.asarray(yaml.safe_load(text)["temperature_calibration"])
    assert rows.shape == (5, 19)
    np.testing.assert_allclose(rows[0], ALPHA + 1, rtol=1e-8)
    np.testing.assert_allclose(rows[4], ALPHA, rtol=1e-8)
    assert np.all(rows[1:4] == 0)
    # a left hand by prefix; a file without any finger is refused
    left = Calibration().with_section("lh_mf", "temperature", {"alpha": ALPHA})
    _, zeros = export_lab_temperature(left, tmp_path / "left", prefix="lh_")
    assert zeros == ["ff", "rf", "lf", "th"]
    with pytest.raises(CalibrationFileError, match="Shadow hand"):
        export_lab_temperature(Calibration().with_section("bt1", "temperature",
                                                          {"alpha": ALPHA}), tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_fit_temperature_rerun_with_source_date_epoch_is_byte_identical(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    # README: SOURCE_DATE_EPOCH fixes the provenance time, so the same command on the same
    # inputs writes the same bytes (the second run writes a fresh file where the first was)
    rec = tmp_path / "cold.bag"
    write_cold_start(rec, 3000)
    out = tmp_path / "out" / "calibration.yaml"
    args = ["fit-temperature", str(rec), "-o", str(out), "--export-lab", str(tmp_path / "out")]
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    code, _, err = run_cli(args, capsys)
    assert code == 0, err
    first = snapshot(tmp_path / "out")
    shutil.rmtree(tmp_path / "out")
    code, _, err = run_cli(args, capsys)
    assert code == 0, err
    assert snapshot(tmp_path / "out") == first
    assert sorted(first) == ["calibration.yaml", "temperature_calibration.yaml"]
    prov = load_calibration(out).provenance
    assert prov["utc"] == "2023-11-14T22:13:20Z"
    # without it the time is now's (a second-resolution UTC stamp)
    monkeypatch.delenv("SOURCE_DATE_EPOCH")
    assert make_provenance(command_line=[], inputs=[])["utc"] != "2023-11-14T22:13:20Z"


@pytest.mark.parametrize(("key", "value", "match"), [
    ("newtons_per_count", 1e300, r"newtons_per_count \(line \d+\): E4 is 1e\+300, beyond any BioTac"),
    ("intercept_newton", -500.0, r"intercept_newton \(line \d+\): E4 is -500.0, beyond any BioTac"),
])
def test_an_absurd_pdc_line_is_refused_like_a_malformed_one(tmp_path: Path, key: str,
                                                           value: float, match: str) -> None:
    sec = {"newtons_per_count": [0.01] * 19, "intercept_newton": [0.0] * 19,
           "linear_max_newton": 2.0}
    sec[key] = [*sec[key][:3], value, *sec[key][4:]]  # type: ignore[index]
    path = tmp_path / "cal.yaml"
    path.write_text(yaml.safe_dump({"format": FORMAT, "sensors": {"ff": {"pdc": sec}}}))
    with pytest.raises(CalibrationFileError, match=match):
        load_calibration(path)
    sec[key] = [0.01 if key == "newtons_per_count" else 0.0] * 19
    path.write_text(yaml.safe_dump({"format": FORMAT, "sensors": {"ff": {"pdc": sec}}}))
    assert load_calibration(path).section("ff", "pdc") is not None  # the plausible one loads
