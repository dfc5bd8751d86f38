"""Arguments naming the wrong files, and damaged rig and calibration files (docs/guarantees.md,
"Files").

- ``-o`` (or ``--plot``, ``--export-lab``, ``--calibration-out``) equal to an input recording,
  a link to it, or a path inside an input bag folder is refused as such, before anything is
  read: exit 2, one line, the input unchanged (before, a codec error about the calibration
  file, or the recording overwritten).
- A YAML tag the safe loader does not construct (``!!python/object/apply``) is named as that,
  not as bad syntax, and never run.
- Rig files with non-unit quaternions, missing keys or wrong types, and calibration files of
  another format version, with missing sections or wrong lengths, are a one-line error (exit 1)
  or a correct result (hypothesis: every case, in the library and through the command line).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from builders import (
    assert_error_last,
    assert_one_line_error,
    run_cli,
    sha256_of,
    snapshot,
    write_biotac_all,
    write_cold_start,
)

from biotac_calib.calibration import Calibration, load_calibration
from biotac_calib.core.errors import CalibrationFileError, RigError
from biotac_calib.groundtruth import QUATERNION_TOLERANCE, load_rig
from biotac_calib.sim.synth_recording import DEFAULT_RIG

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A small recording, a ROS2 (sqlite3) bag folder, a link to the recording, a rig, and a
    short cold start."""
    root = tmp_path_factory.mktemp("files")
    write_biotac_all(root / "rec.bag", n=40)
    write_biotac_all(root / "bagdir", fmt="sqlite3", n=40)
    (root / "link.bag").symlink_to(root / "rec.bag")
    (root / "rec.rig.yaml").write_text(yaml.safe_dump(DEFAULT_RIG), encoding="utf-8")
    write_cold_start(root / "cold.bag", n=6000)
    return {"rec": root / "rec.bag", "dir": root / "bagdir", "link": root / "link.bag",
            "rig": root / "rec.rig.yaml", "cold": root / "cold.bag", "root": root}


SAME = [  # (command line with {rec} {dir} {link} {rig}, the flag the error names)
    ("fit-temperature {rec} -o {rec}", "-o"),
    ("fit-temperature {rec} -o {link}", "-o"),
    ("fit-temperature {dir} --export-lab {dir}", "--export-lab"),
    ("fit-temperature {dir} -o {dir}/calibration.yaml", "-o"),
    ("sweep-exponent {rec} --rig {rig} -o {rec}", "-o"),
    ("sweep-exponent {rec} --rig {rig} --calibration-out {rig}", "--calibration-out"),
    ("fit-pdc {rec} --rig {rig} -o {rec}", "-o"),
    ("fit-pdc {rec} --rig {rig} -o {rig}", "-o"),
    ("fit-electrodes {rec} --rig {rig} -o {rec}", "-o"),
    ("fit-electrodes {dir} --method minimum -o {dir}/calibration.yaml", "-o"),
    ("fit-learned {rec} --rig {rig} -o {rec}", "-o"),
    ("fit-learned {dir} --rig {rig} --plot {dir}", "--plot"),
    ("evaluate {dir} --rig {rig} -o {dir}", "-o"),
    ("report --coldstart {rec} --probe {dir} -o {dir}", "-o"),
]


@pytest.mark.parametrize(("line", "flag"), SAME, ids=[s[0][:48] for s in SAME])
def test_an_output_that_is_an_input_is_refused_as_such(
        line: str, flag: str, inputs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    before = snapshot(inputs["root"])
    args = line.format(**{k: str(v) for k, v in inputs.items()}).split()
    code, out, err = run_cli(args, capsys)
    assert code == 2 and out == "", err
    assert_one_line_error(err)
    assert err.startswith(f"error: {flag} ") and (" is the input " in err
                                                  or " is inside the input folder " in err), err
    assert snapshot(inputs["root"]) == before  # nothing written, nothing changed


EVIL = "!!python/object/apply:os.system"


@pytest.mark.parametrize("where", ["rig", "calibration", "output"])
def test_a_python_tag_is_named_and_never_run(where: str, inputs: dict[str, Path], tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    marker = tmp_path / "ran"
    text = (f"biotac_tag_id: {EVIL} ['touch {marker}']\n" if where == "rig" else
            f"format: biotac-calib/1\nsensors: {EVIL} ['touch {marker}']\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text, encoding="utf-8")
    out_dir = tmp_path / "out"
    args = {"rig": ["sweep-exponent", str(inputs["rec"]), "--rig", str(bad), "-o", str(out_dir)],
            "calibration": ["simulate-grasp", "--calibration", str(bad), "-o", str(out_dir)],
            "output": ["fit-temperature", str(inputs["cold"]), "-o", str(bad)]}[where]
    code, _, err = run_cli(args, capsys)
    assert code == 1, err
    assert_error_last(err)
    assert f"YAML tag {EVIL} is not allowed" in err and "not valid YAML" not in err
    assert not marker.exists() and not out_dir.exists()
    assert bad.read_text(encoding="utf-8") == text


# ------------------------------------------------------------------------------- rig files

KEY = st.sampled_from(sorted(DEFAULT_RIG))
JUNK = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.text(max_size=5),
                 st.floats(allow_nan=True, allow_infinity=True),
                 st.lists(st.floats(-1e3, 1e3), max_size=5))
UNIT = st.tuples(*[st.floats(-1, 1)] * 4).map(
    lambda q: np.asarray(q) / np.linalg.norm(q) if np.linalg.norm(q) > 0.1 else np.eye(4)[3])
QUAT = st.one_of(
    # unit within twice the tolerance: renormalized or refused
    st.tuples(UNIT, st.floats(1 - 2 * QUATERNION_TOLERANCE, 1 + 2 * QUATERNION_TOLERANCE)).map(
        lambda qs: [float(v) * qs[1] for v in qs[0]]),
    st.tuples(*[st.floats(-3, 3)] * 4).map(list),  # any norm, zero included
    st.tuples(*[st.floats(allow_nan=True, allow_infinity=True)] * 4).map(list),
    st.lists(st.floats(-1, 1), max_size=6))


@st.composite
def rig_texts(draw: st.DrawFn) -> str:
    """The default rig, then keys removed, values replaced by junk, quaternions of any norm."""
    rig: dict[str, Any] = copy.deepcopy(DEFAULT_RIG)
    if draw(st.booleans()):  # else only the quaternions change
        for key in draw(st.lists(KEY, max_size=2, unique=True)):
            del rig[key]
        for key in draw(st.lists(KEY, max_size=2, unique=True)):
            rig[key] = draw(JUNK)
    for key in draw(st.lists(st.sampled_from(["T_biotactag_biotac", "T_probetag_tip",
                                              "T_probetag_ft"]), max_size=3, unique=True)):
        if isinstance(rig.get(key), dict):
            rig[key]["rotation_xyzw"] = draw(QUAT)
    return yaml.safe_dump(rig)


@settings(max_examples=80, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=rig_texts())
def test_any_rig_file_loads_correctly_or_is_a_rig_error(text: str, tmp_path: Path) -> None:
    path = tmp_path / "rig.yaml"
    path.write_text(text, encoding="utf-8")
    try:
        rig = load_rig(path)
    except RigError as exc:
        hypothesis.event("refused")
        assert str(path) in str(exc) and "\n" not in str(exc)
        return
    hypothesis.event("loaded")
    data = yaml.safe_load(text)
    for key in ("T_biotactag_biotac", "T_probetag_tip", "T_probetag_ft"):
        q_in = np.asarray(data[key]["rotation_xyzw"], dtype=float)
        assert abs(np.linalg.norm(q_in) - 1.0) <= QUATERNION_TOLERANCE
        assert abs(np.linalg.norm(getattr(rig, key).rotation_xyzw) - 1.0) < 1e-12
    assert rig.biotac_tag_id != rig.probe_tag_id and rig.probe_tip_radius_m > 0


# ------------------------------------------------------------------------ calibration files

ALPHA = [0.1 + 0.01 * i for i in range(19)]
GOOD: dict[str, Any] = {
    "format": "biotac-calib/1",
    "provenance": {"tool": "biotac-calib", "command_line": ["biotac-calib", "x"]},
    "sensors": {"ff": {"temperature": {"alpha": ALPHA},
                       "contact": {"method": "improved", "exponent": 1.2, "radius_mm": 7.0}},
                "mf": {"temperature": {"alpha": ALPHA}}},
}
SECTION = st.sampled_from(["temperature", "contact", "pdc", "electrodes", "learned", "extra"])


@st.composite
def calibration_texts(draw: st.DrawFn) -> str:
    """A valid calibration, then another format version, sections missing or replaced by junk,
    alpha lists of other lengths or with non-numbers."""
    cal: dict[str, Any] = copy.deepcopy(GOOD)
    if draw(st.booleans()):
        cal["format"] = draw(st.sampled_from(["biotac-calib/2", "biotac-calib/0", "biotac-calib",
                                              1, None, "BIOTAC-CALIB/1"]))
    for top in draw(st.lists(st.sampled_from(["format", "sensors", "provenance"]), max_size=1)):
        del cal[top]
    sensors = cal.get("sensors", {})
    for sid in draw(st.lists(st.sampled_from(["ff", "mf"]), max_size=2, unique=True)):
        name = draw(SECTION)
        sections = sensors.get(sid, {})
        choice = draw(st.integers(0, 3))
        if choice == 0:
            sections.pop(name, None)
        elif choice == 1:
            sections[name] = draw(JUNK)
        elif choice == 2:
            sections["temperature"] = {"alpha": draw(st.lists(
                st.floats(allow_nan=True, allow_infinity=True), max_size=30))}
        else:
            sections[name] = {"alpha": draw(st.lists(JUNK, max_size=20)), "method": draw(JUNK)}
    if draw(st.booleans()):
        cal["sensors" if "sensors" in cal else "provenance"] = draw(JUNK)
    return yaml.safe_dump(cal)


@settings(max_examples=100, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=calibration_texts())
def test_any_calibration_file_loads_correctly_or_is_a_calibration_error(text: str,
                                                                        tmp_path: Path) -> None:
    path = tmp_path / "calibration.yaml"
    path.write_text(text, encoding="utf-8")
    try:
        cal = load_calibration(path)
    except CalibrationFileError as exc:
        hypothesis.event("refused")
        assert str(path) in str(exc) and "\n" not in str(exc)
        return
    hypothesis.event("loaded")
    assert isinstance(cal, Calibration) and cal.format == "biotac-calib/1"
    for sections in cal.sensors.values():
        if "temperature" in sections:
            alpha = np.asarray(sections["temperature"]["alpha"], dtype=float)
            assert alpha.shape in ((19,), (24,)) and np.isfinite(alpha).all()


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=calibration_texts())
def test_fit_temperature_into_any_calibration_file_is_a_result_or_one_line(
        text: str, inputs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> None:
    import io
    from contextlib import redirect_stderr, redirect_stdout

    from biotac_calib_cli.app import main

    folder = tmp_path_factory.mktemp("cal")
    path = folder / "calibration.yaml"
    path.write_text(text, encoding="utf-8")
    before = sha256_of(inputs["cold"])
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(["fit-temperature", str(inputs["cold"]), "-o", str(path), "--sensor", "ff"])
    assert sha256_of(inputs["cold"]) == before
    assert "Traceback" not in err.getvalue()
    hypothesis.event("merged" if code == 0 else "refused")
    if code == 0:  # merged: a valid calibration with the new alpha and the others' sections
        assert load_calibration(path).section("ff", "temperature") is not None
    else:
        assert code == 1 and out.getvalue() == "", err.getvalue()
        assert_error_last(err.getvalue())
        assert path.read_text(encoding="utf-8") == text  # left as it was
    assert sorted(p.name for p in folder.iterdir()) == ["calibration.yaml"]  # no staging left


@pytest.mark.parametrize(("text", "match"), [
    ("biotac_tag_id: 1\nbiotac_tag_id: 2\n", "has the key 'biotac_tag_id' twice"),
    ("a: &x {translation: [0, 0, 0]}\nb: *x\n", "has an alias"),
    ("x: " + "{a: " * 2000 + "1" + "}" * 2000 + "\n", "nests deeper than 64"),
])
def test_a_rig_file_with_aliases_duplicates_or_depth_is_one_line(
        text: str, match: str, inputs: dict[str, Path], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    rig = tmp_path / "bad.rig.yaml"
    rig.write_text(text)
    code, _, err = run_cli(["fit-pdc", str(inputs["rec"]), "--rig", str(rig), "-o",
                            str(tmp_path / "cal.yaml")], capsys)
    assert code == 1 and match in err and str(rig) in err
    assert_error_last(err)
    assert not (tmp_path / "cal.yaml").exists()


def test_an_alias_bomb_calibration_is_refused_fast_and_writes_nothing(
        inputs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # five levels of 20 aliases each: 3.2 million nodes if expanded (issue 19: 14 MB out, 870 MB)
    lines = ["format: biotac-calib/1", "sensors: {}", "unknown:", "  l0: &l0 [0.1, 0.2, 0.3]"]
    for lvl in range(1, 6):
        lines.append(f"  l{lvl}: &l{lvl} [" + ", ".join([f"*l{lvl - 1}"] * 20) + "]")
    cal = tmp_path / "bomb.yaml"
    cal.write_text("\n".join(lines) + "\n")
    before = cal.read_bytes()
    code, _, err = run_cli(["fit-electrodes", str(inputs["rec"]), "--method", "minimum",
                            "--calibration", str(cal), "-o", str(cal)], capsys)
    assert code == 1 and "has an alias (*l0)" in err and "(line 5)" in err
    assert_error_last(err)
    assert cal.read_bytes() == before
