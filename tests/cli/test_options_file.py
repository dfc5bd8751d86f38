"""``--options FILE``: a run's options.yaml given back is the defaults of the command's options
(issue 21). A run made with non-default flags, run again with only ``--options`` of its folder,
gives the same options.yaml and the same outputs; a flag given as well changes its own option
only; a file of another kind of run, or with an entry that is no option, is refused.

Small synthetic recordings of one hand (a 2-minute cold start, a 25-press probe session, a
3-grasp recording), as in test_calibration_chains.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Any

import pytest
import yaml
from builders import assert_one_line_error

from biotac_calib.sim import scenarios
from biotac_calib_cli.app import main


def _cli(folder: Path, *argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def hand(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The recordings, and a calibration with temperature, contact and pdc sections."""
    root = tmp_path_factory.mktemp("options-file")
    scenarios.coldstart(root / "cold.bag", seed=7, minutes=2.0)
    scenarios.probe(root / "probe.bag", seed=7, presses=25)
    scenarios.grasp(root / "grasp.bag", seed=7, grasps=3)
    for argv in (["fit-temperature", "cold.bag", "-o", "full.yaml"],
                 ["sweep-exponent", "probe.bag", "--calibration", "full.yaml", "--no-plots",
                  "-o", "sweep", "--calibration-out", "full.yaml"],
                 ["fit-pdc", "probe.bag", "--calibration", "full.yaml", "-o", "full.yaml"]):
        code, _, err = _cli(root, *argv)
        assert code == 0, err
    return root


CASES: dict[str, tuple[list[str], list[str], tuple[str, str, str, Any]]] = {
    # command: (the first run's arguments, with {run} its run folder; its non-default flags;
    #           a flag given over the saved options: (flag, value, option, its new value))
    "fit-temperature": (["fit-temperature", "cold.bag", "-o", "{run}/t.yaml", "--plot", "{run}"],
                        ["--min-tdc-range", "20", "--sensor", "ff", "--sensor", "th"],
                        ("--min-tdc-range", "25", "min_tdc_range", 25.0)),
    "replay": (["replay", "cold.bag", "--calibration", "full.yaml", "-o", "{run}/r.csv",
                "--plot", "{run}"],
               ["--ema-alpha", "0.3", "--skip", "20", "--no-auto-reset", "--stage", "raw",
                "--stage", "normalized", "--reset-at", "1.5", "--sensor", "ff"],
               ("--history", "4", "history", 4)),
    "sweep-exponent": (["sweep-exponent", "probe.bag", "--calibration", "full.yaml",
                        "--no-plots", "-o", "{run}"],
                       ["--n-step", "0.5", "--folds", "3", "--min-force", "0.4"],
                       ("--seed", "2", "seed", 2)),
    "fit-electrodes": (["fit-electrodes", "probe.bag", "--calibration", "full.yaml",
                        "-o", "{run}/e.yaml", "--plot", "{run}"],
                       ["--method", "partial", "--degree", "2", "--max-offset", "4"],
                       ("--min-samples", "40", "min_samples", 40)),
    "fit-pdc": (["fit-pdc", "probe.bag", "--calibration", "full.yaml", "-o", "{run}/p.yaml",
                 "--plot", "{run}"],
                ["--knee-step-n", "0.1", "--min-samples", "30"],
                ("--knee-max-n", "3.5", "knee_max_n", 3.5)),
    "fit-learned": (["fit-learned", "probe.bag", "--calibration", "full.yaml",
                     "-o", "{run}/l.yaml", "--plot", "{run}"],
                    ["--degree", "1", "--ridge-alpha", "0.1", "--ridge-alpha", "1",
                     "--folds", "3"],
                    ("--max-force", "2.5", "max_force_n", 2.5)),
    "evaluate": (["evaluate", "probe.bag", "--calibration", "full.yaml", "-o", "{run}"],
                 ["--folds", "3", "--seed", "1", "--sensor", "ff"],
                 ("--folds", "4", "folds", 4)),
    "simulate-grasp": (["simulate-grasp", "--calibration", "full.yaml", "-o", "{run}"],
                       ["--target-pdc", "150", "--seed", "2", "--duration", "4",
                        "--object", "rigid"],
                       ("--seed", "3", "seed", 3)),
    "replay-grasp": (["replay-grasp", "grasp.bag", "--calibration", "full.yaml", "-o", "{run}"],
                     ["--fingers", "th,ff"],
                     ("--fingers", "ff,th", "fingers", ["ff", "th"])),
}

CHANGED_BY_THE_RUN = {"t.yaml", "e.yaml", "p.yaml", "l.yaml", "calibration.yaml"}
"""Calibration files: their provenance holds the command line and the time."""


def _run(root: Path, name: str, run: str, *extra: str) -> tuple[int, str, str]:
    argv = [a.format(run=run) for a in CASES[name][0]]
    return _cli(root, *argv, *extra)


def _files(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def _options(folder: Path) -> dict[str, Any]:
    return dict(yaml.safe_load((folder / "options.yaml").read_text())["options"])


@pytest.mark.parametrize("name", list(CASES))
def test_a_saved_run_given_back_runs_again_the_same(hand: Path, name: str) -> None:
    flags, (flag, value, option, changed) = CASES[name][1], CASES[name][2]
    first = _run(hand, name, f"{name}-a", *flags)
    assert first[0] in (0, 1), first[2]  # simulate-grasp exits 1 when its verdict fails
    again = _run(hand, name, f"{name}-b", "--options", f"{name}-a/options.yaml")
    assert again[0] == first[0], again[2]
    a, b = _files(hand / f"{name}-a"), _files(hand / f"{name}-b")
    assert b["options.yaml"] == a["options.yaml"]
    assert sorted(a) == sorted(b)
    assert [k for k in a if k not in CHANGED_BY_THE_RUN and a[k] != b[k]] == []
    for k in CHANGED_BY_THE_RUN & set(a):
        assert yaml.safe_load(a[k])["sensors"] == yaml.safe_load(b[k])["sensors"], k
    # a flag given as well wins, and changes its own option only
    code, _, err = _run(hand, name, f"{name}-c", "--options", f"{name}-a", flag, value)
    assert code in (0, 1), err
    saved, over = _options(hand / f"{name}-a"), _options(hand / f"{name}-c")
    assert over[option] == changed != saved[option]
    assert {k: v for k, v in over.items() if k != option} == {
        k: v for k, v in saved.items() if k != option}


def test_either_grasp_target_given_replaces_both_saved_ones(hand: Path) -> None:
    # a pdc target saved, a force target given: the saved pdc target goes (they exclude each other)
    name = "simulate-grasp"
    if not (hand / f"{name}-a" / "options.yaml").is_file():
        _run(hand, name, f"{name}-a", *CASES[name][1])
    code, _, err = _run(hand, name, f"{name}-force", "--options", f"{name}-a",
                        "--target-force", "1.2")
    assert code in (0, 1), err
    opts = _options(hand / f"{name}-force")
    assert (opts["target_force_n"], opts["target_pdc"], opts["seed"]) == (1.2, None, 2)


def test_the_report_given_back_runs_again_the_same(hand: Path) -> None:
    import biotac_calib.report.figures as figures

    argv = ["report", "--coldstart", "cold.bag", "--jobs", "1"]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(figures, "figure_specs", lambda: [])  # the options and results matter here
        code, _, err = _cli(hand, *argv, "-o", "rep-a", "--seed", "2", "--grasp-seeds", "1",
                            "--min-tdc-range", "20", "--fingers", "ff,mf")
        assert code == 0, err
        code, _, err = _cli(hand, *argv, "-o", "rep-b", "--options", "rep-a/options.yaml")
        assert code == 0, err
        code, _, err = _cli(hand, *argv, "-o", "rep-c", "--options", "rep-a", "--grasp-seeds", "2")
        assert code == 0, err
    a, b = _files(hand / "rep-a"), _files(hand / "rep-b")
    assert b["options.yaml"] == a["options.yaml"] and b["results.npz"] == a["results.npz"]
    saved, over = _options(hand / "rep-a"), _options(hand / "rep-c")
    assert (saved["grasp_seeds"], over["grasp_seeds"]) == (1, 2)
    assert {k: v for k, v in over.items() if k != "grasp_seeds"} == {
        k: v for k, v in saved.items() if k != "grasp_seeds"}


def test_the_options_of_another_kind_of_run_are_refused(hand: Path) -> None:
    (hand / "other").mkdir(exist_ok=True)
    (hand / "other" / "options.yaml").write_text(
        "kind: sweep\ntool: biotac-calib\nversion: 0.1.0\noptions: {seed: 1}\n")
    code, _, err = _cli(hand, "fit-pdc", "probe.bag", "-o", "never.yaml", "--options",
                        "other/options.yaml")
    assert code == 2
    assert_one_line_error(err)
    assert "'sweep' run, not of a 'pdc' run" in err
    assert not (hand / "never.yaml").exists()


def test_an_entry_that_is_no_option_is_refused(hand: Path) -> None:
    (hand / "odd").mkdir(exist_ok=True)
    (hand / "odd" / "options.yaml").write_text(
        "kind: pdc\ntool: biotac-calib\nversion: 0.1.0\noptions: {seed: 1, knee_min_n: 1.5}\n")
    code, _, err = _cli(hand, "fit-pdc", "probe.bag", "-o", "never.yaml", "--options", "odd")
    assert code == 2
    assert_one_line_error(err)
    assert "'seed' is not an option of PdcOptions" in err and "odd/options.yaml" in err
    code, _, err = _cli(hand, "fit-pdc", "probe.bag", "-o", "never.yaml", "--options",
                        "no/such/options.yaml")
    assert code == 1
    assert_one_line_error(err)
    assert "does not exist" in err
