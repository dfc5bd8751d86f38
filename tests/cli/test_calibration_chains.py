"""Every chain of commands composes: each calibration writer's file is read by every command
that takes one, the fits give the same sections in any order, and the three refusals hold
(issue 20).

Small synthetic recordings of one hand (a 2-minute cold start, a 25-press probe session, a
3-grasp recording); the writers run once per module, the readers once per (file, reader).
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
from pathlib import Path
from typing import Any

import pytest
import yaml
from builders import assert_error_last

from biotac_calib.calibration import NO_TEMPERATURE
from biotac_calib.calibration.sections.pdc_section import blend_matches
from biotac_calib.sim import scenarios
from biotac_calib_cli._app import flags_in
from biotac_calib_cli.app import main

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)


def _cli(folder: Path, *argv: str) -> tuple[int, str, str]:
    """``biotac-calib ARGV`` run in ``folder``: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def _ok(folder: Path, *argv: str) -> str:
    code, _, err = _cli(folder, *argv)
    assert code == 0, f"{' '.join(argv)}: {err}"
    return err


PROBE_FITS = {
    "sweep": ["sweep-exponent", "probe.bag", "--rig", "probe.rig.yaml", "--no-plots",
              "-o", "sweep_{tag}", "--calibration-out", "{cal}"],
    "electrodes": ["fit-electrodes", "probe.bag", "--rig", "probe.rig.yaml", "--method",
                   "absolute", "-o", "{cal}"],
    "pdc": ["fit-pdc", "probe.bag", "--rig", "probe.rig.yaml", "-o", "{cal}"],
    "learned": ["fit-learned", "probe.bag", "--rig", "probe.rig.yaml", "-o", "{cal}"],
}
"""The probe fits, each writing into ``{cal}`` (and reading it when it exists)."""


def _fit(root: Path, name: str, cal: str, tag: str) -> None:
    argv = [a.format(cal=cal, tag=tag) for a in PROBE_FITS[name]]
    if (root / cal).exists():
        argv += ["--calibration", cal]
    _ok(root, *argv)


def _without_blend(sections: dict[str, Any]) -> dict[str, Any]:
    out = {sid: dict(secs) for sid, secs in sections.items()}
    out["ff"]["pdc"] = {k: v for k, v in out["ff"]["pdc"].items() if not k.startswith("blend_")}
    return out


def _sections(path: Path) -> dict[str, Any]:
    return dict(yaml.safe_load(path.read_text())["sensors"])


@pytest.fixture(scope="module")
def hand(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The recordings and one calibration file per writer, plus the fits in two orders."""
    import biotac_calib.report.figures as figures

    root = tmp_path_factory.mktemp("chains")
    scenarios.coldstart(root / "cold.bag", seed=6, minutes=2.0)
    scenarios.probe(root / "probe.bag", seed=6, presses=25)
    scenarios.grasp(root / "grasp.bag", seed=6, grasps=3)
    files: dict[str, str] = {}
    _ok(root, "fit-temperature", "cold.bag", "-o", "temperature.yaml")
    files["fit-temperature"] = "temperature.yaml"
    for name in PROBE_FITS:  # each alone, no temperature section: the issue's first file
        _fit(root, name, f"{name}_only.yaml", f"{name}_only")
        files[name] = f"{name}_only.yaml"
    orders = {"forward": ["sweep", "electrodes", "pdc", "learned"],
              "backward": ["learned", "pdc", "electrodes", "sweep"]}
    for base in ("", "temperature"):
        for order, names in orders.items():
            cal = f"chain_{base or 'none'}_{order}.yaml"
            if base:
                shutil.copy(root / "temperature.yaml", root / cal)
            for name in names:
                _fit(root, name, cal, cal[:-5])
    # the temperature fit last: it adds its section and keeps every other as it was
    shutil.copy(root / "chain_none_forward.yaml", root / "temperature_last.yaml")
    _ok(root, "fit-temperature", "cold.bag", "-o", "temperature_last.yaml")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(figures, "figure_specs", lambda: [])  # only the calibration file matters
        _ok(root, "report", "--coldstart", "cold.bag", "--probe", "probe.bag", "--grasp",
            "grasp.bag", "--grasp-seeds", "1", "-o", "rep")
    files["report"] = "rep/calibration.yaml"
    files["chain"] = "chain_temperature_forward.yaml"
    return {"root": root, "files": files}


def test_the_fits_give_the_same_sections_in_any_order(hand: dict[str, Any]) -> None:
    root = hand["root"]
    for base in ("none", "temperature"):
        forward = _sections(root / f"chain_{base}_forward.yaml")
        backward = _sections(root / f"chain_{base}_backward.yaml")
        # one key depends on the order: fit-pdc fits the blend's slopes only at a contact
        # section it is given, and they name it; a blend of another contact is never used
        for secs in (forward, backward):
            pdc, contact = secs["ff"]["pdc"], secs["ff"]["contact"]
            if "blend_newtons_per_count" in pdc:
                assert blend_matches(pdc, contact)
        assert "blend_newtons_per_count" in forward["ff"]["pdc"]
        assert _without_blend(forward) == _without_blend(backward), base
        assert set(forward["ff"]) >= {"contact", "electrodes", "pdc", "learned"}
    # provenance aside: it lists every step that touched the file
    history = yaml.safe_load((root / "chain_temperature_backward.yaml").read_text())[
        "provenance"]["history"]
    assert [h["command_line"][1] for h in history] == [
        "fit-temperature", "fit-learned", "fit-pdc", "fit-electrodes"]


def test_every_writer_keeps_the_sections_it_does_not_fit(hand: dict[str, Any]) -> None:
    root = hand["root"]
    without, last = _sections(root / "chain_none_forward.yaml"), _sections(
        root / "temperature_last.yaml")
    temperature = _sections(root / "temperature.yaml")
    assert set(last) == set(temperature)  # every finger of the cold start
    for sid, secs in last.items():
        assert secs["temperature"] == temperature[sid]["temperature"]
        assert {k: v for k, v in secs.items() if k != "temperature"} == without.get(sid, {})
    with_t = _sections(root / "chain_temperature_forward.yaml")
    assert {sid: s["temperature"] for sid, s in with_t.items()} == {
        sid: s["temperature"] for sid, s in temperature.items()}
    for name in PROBE_FITS:  # one file per writer, only its own section
        only = _sections(root / f"{name}_only.yaml")
        assert list(only) == ["ff"] and len(only["ff"]) == 1


READERS = {
    "replay": ["replay", "probe.bag", "-o", "{out}.parquet"],
    "sweep-exponent": ["sweep-exponent", "probe.bag", "--rig", "probe.rig.yaml", "--no-plots",
                       "-o", "{out}", "--calibration-out", "{out}.yaml"],
    "fit-electrodes": ["fit-electrodes", "probe.bag", "--method", "minimum", "-o",
                       "{out}.yaml"],
    "fit-pdc": ["fit-pdc", "probe.bag", "--rig", "probe.rig.yaml", "-o", "{out}.yaml"],
    "fit-learned": ["fit-learned", "probe.bag", "--rig", "probe.rig.yaml", "-o", "{out}.yaml"],
    "evaluate": ["evaluate", "probe.bag", "--rig", "probe.rig.yaml", "-o", "{out}"],
    "simulate-grasp": ["simulate-grasp", "--target-pdc", "150", "--duration", "3", "-o",
                       "{out}"],
    "replay-grasp": ["replay-grasp", "grasp.bag", "-o", "{out}"],
}
"""Every command that takes ``--calibration``, on this hand's recordings."""
WRITERS = ["fit-temperature", *PROBE_FITS, "chain", "report"]


@pytest.mark.parametrize("writer", WRITERS)
@pytest.mark.parametrize("reader", list(READERS))
def test_every_reader_takes_every_writers_file(hand: dict[str, Any], writer: str, reader: str,
                                               tmp_path: Path) -> None:
    root, cal = hand["root"], hand["root"] / hand["files"][writer]
    before = cal.read_bytes()
    out = str(tmp_path / "out")
    argv = [a.format(out=out) for a in READERS[reader]] + ["--calibration", str(cal)]
    code, _, err = _cli(root, *argv)
    assert code == 0, f"{writer} -> {reader}: {err}"
    assert cal.read_bytes() == before
    # the temperature stage passes through exactly when the file has no temperature section
    has_temperature = writer in ("fit-temperature", "chain", "report")
    assert (flags_in(NO_TEMPERATURE) in err) != has_temperature, err


@pytest.mark.parametrize("reader", list(READERS))
def test_another_hands_file_is_refused_naming_both_sensor_lists(
        hand: dict[str, Any], reader: str, tmp_path: Path) -> None:
    root = hand["root"]
    cal = tmp_path / "penn.yaml"
    cal.write_text("format: biotac-calib/1\nsensors:\n"
                   + "".join(f"  {s}: {{temperature: {{alpha: {[0.1] * 19}}}}}\n"
                             for s in ("bt1", "bt2")))
    out = str(tmp_path / "out")
    code, _, err = _cli(root, *[a.format(out=out) for a in READERS[reader]],
                        "--calibration", str(cal))
    assert code == 1, err
    assert_error_last(err)
    assert "temperature coefficients for sensors bt1, bt2, but" in err
    assert "another hand's file" in err and "ff" in err.splitlines()[-1]
    assert not any(p.name.startswith("out") for p in tmp_path.iterdir())


@pytest.mark.parametrize("reader", ["replay", "fit-pdc", "evaluate"])
def test_a_section_for_another_electrode_count_is_refused_naming_both(
        hand: dict[str, Any], reader: str, tmp_path: Path) -> None:
    cal = tmp_path / "sp.yaml"  # a BioTac SP's 24 alphas for a BioTac's 19 electrodes
    cal.write_text(f"format: biotac-calib/1\nsensors:\n  ff: {{temperature: {{alpha: "
                   f"{[0.1] * 24}}}}}\n")
    out = str(tmp_path / "out")
    code, _, err = _cli(hand["root"], *[a.format(out=out) for a in READERS[reader]],
                        "--calibration", str(cal))
    assert code == 1, err
    assert_error_last(err)
    assert "the temperature section of sensor ff is for 24 electrodes, but the recording's ff " \
           "has 19" in err


def test_a_file_without_temperature_is_exactly_no_file(hand: dict[str, Any]) -> None:
    root = hand["root"]
    docs = []
    for extra in (["--calibration", "electrodes_only.yaml"], [],
                  ["--calibration", "sweep_only.yaml"]):
        code, out, err = _cli(root, "fit-pdc", "probe.bag", "--rig", "probe.rig.yaml", "-o",
                              "nt.yaml", "--json", *extra)
        assert code == 0, err
        (root / "nt.yaml").unlink()
        docs.append(json.loads(out))
    note = f"no temperature alpha for ff: {flags_in(NO_TEMPERATURE)}"
    assert all(note in d["notes"] for d in docs)
    drop = ("outputs", "notes")
    assert {k: v for k, v in docs[0].items() if k not in drop} == {
        k: v for k, v in docs[1].items() if k not in drop}
    # and the file's other sections are used: the sweep's contact scores eq. 3.14 there
    assert "idw_estimated_contact" in docs[2]["force"]
    assert "idw_estimated_contact" not in docs[1]["force"]
