"""Every result class gives the ``Result`` protocol (``summary_lines``, ``json_summary``,
``notes``, ``calibration_sections``) and round-trips through ``save`` / ``load``: the loaded
run saves the same bytes and prints the same.

One small report run (every part: cold start, probe session with rig, grasp) holds an
instance of every ``SavedRun`` class; only one figure is drawn (the arrays are what matter).
"""

from __future__ import annotations

import importlib
import json
import pkgutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import biotac_calib
from biotac_calib.core.results import Result, result_notes
from biotac_calib.core.saved_runs import OPTIONS_FILE, RESULTS_FILE, SavedRun
from biotac_calib.report.run import ReportRun
from biotac_calib.sim import scenarios
from biotac_calib_cli.app import main

WRITES_SECTIONS = {"temperature": {"temperature"}, "sweep": {"contact"},
                   "electrodes": {"electrodes"}, "pdc": {"pdc"}, "learned": {"learned"},
                   "report": {"temperature", "contact", "pdc", "learned"}}
"""The kinds of run that put sections into a calibration file, and which (the others: none)."""


@pytest.fixture(scope="module")
def report_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import biotac_calib.report.figures as figures

    root = tmp_path_factory.mktemp("protocol")
    cold = scenarios.coldstart(root / "cold.bag", seed=5, minutes=3.0)
    probe = scenarios.probe(root / "probe.bag", seed=5, presses=40)
    grasp = scenarios.grasp(root / "grasp.bag", seed=5, grasps=2)
    every = figures.figure_specs()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(figures, "figure_specs", lambda: [s for s in every if s.key == "alpha_layout"])
        mp.setenv("SOURCE_DATE_EPOCH", "1700000000")
        code = main(["report", "--coldstart", str(cold.recording), "--probe",
                     str(probe.recording), "--grasp", str(grasp.recording), "--grasp-seeds", "1",
                     "--jobs", "1", "-o", str(root / "rep")])
    assert code == 0
    return root / "rep"


@pytest.fixture(scope="module")
def results(report_folder: Path) -> dict[str, Any]:
    """The report run and each of its parts, by part name."""
    run = ReportRun.load(report_folder)
    return {"report": run, **run.parts()}


def _saved_run_classes() -> set[type]:
    for mod in pkgutil.walk_packages(biotac_calib.__path__, "biotac_calib."):
        importlib.import_module(mod.name)
    out: set[type] = set()
    todo = [SavedRun]
    while todo:
        for sub in todo.pop().__subclasses__():
            todo.append(sub)
            if sub.__module__.startswith("biotac_calib."):
                out.add(sub)
    return out


def _printed(result: Result) -> tuple[list[str], str, list[str], str]:
    """What a result prints, comparable (JSON as text: NaN is not equal to itself)."""
    def text(value: Any) -> str:
        return json.dumps(value, sort_keys=True, default=lambda a: np.asarray(a).tolist())

    return (result.summary_lines(), text(result.json_summary()), result_notes(result),
            text(result.calibration_sections()))


def test_the_report_run_holds_every_result_class(results: dict[str, Any]) -> None:
    assert {type(r) for r in results.values()} == _saved_run_classes()


def test_every_result_gives_the_protocol(results: dict[str, Any]) -> None:
    for name, result in results.items():
        kind = result.KIND
        assert isinstance(result, Result), name
        lines, _, notes, _ = _printed(result)
        assert lines and all(isinstance(x, str) and "\n" not in x for x in lines), name
        assert isinstance(result.json_summary(), dict), name
        assert all(isinstance(n, str) for n in notes), name
        sections = result.calibration_sections()
        assert all(isinstance(s, dict) for s in sections.values()), name
        names = {k for s in sections.values() for k in s}
        assert names == WRITES_SECTIONS.get(kind, set()), name


def test_every_result_round_trips_to_the_same_bytes_and_prints_the_same(
        results: dict[str, Any], tmp_path: Path) -> None:
    for name, result in results.items():
        result.save(tmp_path / name / "a")
        again = type(result).load(tmp_path / name / "a")
        again.save(tmp_path / name / "b")
        for file in (RESULTS_FILE, OPTIONS_FILE):
            assert ((tmp_path / name / "a" / file).read_bytes()
                    == (tmp_path / name / "b" / file).read_bytes()), (name, file)
        assert _printed(again) == _printed(result), name


def test_the_report_folder_saves_the_bytes_it_was_written_with(report_folder: Path,
                                                               results: dict[str, Any],
                                                               tmp_path: Path) -> None:
    results["report"].save(tmp_path)
    assert (tmp_path / RESULTS_FILE).read_bytes() == (report_folder / RESULTS_FILE).read_bytes()


def test_the_old_names_give_what_json_summary_gives(results: dict[str, Any],
                                                    report_folder: Path, tmp_path: Path) -> None:
    from biotac_calib.report.compare_runs import compare_job

    assert results["evaluate"].json_summary() == results["evaluate"].metrics
    assert results["grasp_replay"].json_summary() == results["grasp_replay"].summary
    assert results["replay"].json_summary()["sensors"] == results["replay"].summary
    compared = compare_job([report_folder, report_folder])
    assert isinstance(compared, Result)
    assert compared.json_summary() == compared.to_json()
    assert compared.summary_lines()[-1] == compared.worse_line()
    assert result_notes(compared) == [] and compared.calibration_sections() == {}


def test_a_rendered_report_is_the_report_the_run_wrote(report_folder: Path, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """What a loaded run prints in its tables is in the order the fresh run had (a plain
    mapping of the saved meta comes back sorted: the report orders its rows itself)."""
    import biotac_calib.report.figures as figures
    from biotac_calib.report import render_report

    every = figures.figure_specs()
    monkeypatch.setattr(figures, "figure_specs",
                        lambda: [s for s in every if s.key == "alpha_layout"])
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    render_report(report_folder, tmp_path, jobs=1)
    for name in ("report.html", "report.pdf"):
        assert (tmp_path / name).read_bytes() == (report_folder / name).read_bytes(), name
