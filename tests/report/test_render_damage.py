"""``render`` on a damaged run folder: one line naming the file, exit 1, the folder untouched.

One real report run (small synthetic recordings, one figure drawn: only its ``results.npz``
and ``options.yaml`` matter here) is made once; each test damages a copy of it the way a
disk, an editor or another version would, and renders it. A damage that loading cannot see
(an array of another shape, empty, all NaN) is found by the drawing: render then refuses the
whole run in one line rather than drawing a part of it.
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from builders import assert_one_line_error, run_cli, snapshot

from biotac_calib.core.saved_runs import OPTIONS_FILE, RESULTS_FILE, _write_npz
from biotac_calib.sim import scenarios
from biotac_calib_cli.app import main

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A report run of every part (cold start, probe session with rig, grasp)."""
    import biotac_calib.report.figures as figures

    root = tmp_path_factory.mktemp("render-damage")
    cold = scenarios.coldstart(root / "cold.bag", seed=3, minutes=4.0)
    probe = scenarios.probe(root / "probe.mcap", fmt="mcap", seed=3, presses=40)
    grasp = scenarios.grasp(root / "grasp.bag", seed=3, grasps=3)
    every = figures.figure_specs()
    with pytest.MonkeyPatch.context() as mp:
        # the run's arrays are what is damaged; its own figures are not needed
        mp.setattr(figures, "figure_specs", lambda: [s for s in every if s.key == "alpha_layout"])
        code = main(["report", "--coldstart", str(cold.recording), "--probe",
                     str(probe.recording), "--grasp", str(grasp.recording), "--grasp-seeds", "1",
                     "--jobs", "1", "-o", str(root / "rep")])
    assert code == 0
    return root / "rep"


def _arrays(folder: Path) -> dict[str, np.ndarray]:
    with np.load(folder / RESULTS_FILE, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _edit(change: Callable[[dict[str, np.ndarray]], None]) -> Callable[[Path], None]:
    """A damage that rewrites ``results.npz`` (as ``save_run`` writes it) after ``change``."""
    def damage(folder: Path) -> None:
        arrays = _arrays(folder)
        change(arrays)
        _write_npz(folder / RESULTS_FILE, arrays)
    return damage


def _temperature(fn: Callable[[np.ndarray], np.ndarray]) -> Callable[[Path], None]:
    """Every float array of the temperature fit replaced by ``fn`` of it (the first figures
    drawn: the test fails fast)."""
    def change(arrays: dict[str, np.ndarray]) -> None:
        for key, value in list(arrays.items()):
            if key.startswith("temperature/") and value.dtype.kind == "f" and value.ndim:
                arrays[key] = fn(value)
    return _edit(change)


def _drop(key: str) -> Callable[[Path], None]:
    def change(arrays: dict[str, np.ndarray]) -> None:
        del arrays[key]
    return _edit(change)


def _reshape(key: str) -> Callable[[Path], None]:
    return _edit(lambda arrays: arrays.__setitem__(key, arrays[key][:, 0]))


def _options(text: str) -> Callable[[Path], None]:
    def damage(folder: Path) -> None:
        (folder / OPTIONS_FILE).write_text(text, encoding="utf-8")
    return damage


def _junk(folder: Path) -> None:
    (folder / RESULTS_FILE).write_bytes(b"\x00not a zip\xff" * 64)


def _lone_npy(folder: Path) -> None:
    with open(folder / RESULTS_FILE, "wb") as fh:
        np.save(fh, np.arange(5.0))


def _meta(folder: Path) -> None:
    arrays = _arrays(folder)
    arrays["meta"] = np.array("{not json")
    _write_npz(folder / RESULTS_FILE, arrays)


DAMAGES: dict[str, tuple[Callable[[Path], None], str, str]] = {
    # name: (damage, the file the error names, words of the message)
    "missing npz key": (_drop("evaluate/force_n"), RESULTS_FILE, "damaged or from another"),
    "missing key of a sensor": (_drop("replay/trace/ff/t_s"), RESULTS_FILE, "damaged"),
    "wrong-shaped array": (_reshape("temperature/trace/ff/electrodes"), RESULTS_FILE,
                           "IndexError"),
    "all NaN": (_temperature(lambda v: np.full_like(v, np.nan)), RESULTS_FILE, "damaged"),
    "empty arrays": (_temperature(lambda v: v[:0]), RESULTS_FILE, "damaged"),
    "options.yaml a list": (_options("- kind\n- report\n"), OPTIONS_FILE,
                            "holds a list, not a mapping"),
    "options a list": (_options("kind: report\noptions: [1, 2]\n"), OPTIONS_FILE,
                       "options is a list"),
    "options.yaml python tag": (
        _options("kind: report\noptions: !!python/object/apply:os.system ['echo owned']\n"),
        OPTIONS_FILE, "YAML tag !!python/object/apply:os.system is not allowed"),
    "options.yaml refused option": (_options("kind: report\noptions: {folds: 1}\n"),
                                    OPTIONS_FILE, "folds"),
    "junk results.npz": (_junk, RESULTS_FILE, "is not a biotac-calib results.npz"),
    "a lone .npy": (_lone_npy, RESULTS_FILE, "is not a biotac-calib results.npz"),
    "meta not JSON": (_meta, RESULTS_FILE, "no readable meta entry"),
}


@pytest.mark.parametrize("name", list(DAMAGES))
def test_a_damaged_run_folder_is_one_line_and_left_as_it_was(
        name: str, run_folder: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    damage, named, words = DAMAGES[name]
    folder = tmp_path / "run"
    shutil.copytree(run_folder, folder)
    damage(folder)
    before = snapshot(tmp_path)
    code, out, err = run_cli(["render", str(folder), "--jobs", "1"], capsys)
    assert code == 1, err
    assert_one_line_error(err)
    assert str(folder / named) in err and words in err, err
    assert "Traceback" not in out + err and "pickle" not in (out + err).lower()
    assert out == ""
    assert snapshot(tmp_path) == before  # no figure, no report, no staging folder left


def test_the_undamaged_copy_renders(run_folder: Path, tmp_path: Path,
                                    monkeypatch: pytest.MonkeyPatch,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    """The damages above are what fails: the same copy, undamaged, renders."""
    import biotac_calib.report.figures as figures

    every = figures.figure_specs()
    monkeypatch.setattr(figures, "figure_specs",
                        lambda: [s for s in every if s.key in ("compensation", "all_pdc")])
    folder = tmp_path / "run"
    shutil.copytree(run_folder, folder)
    code, out, err = run_cli(["render", str(folder), "--jobs", "1", "--format", "html"], capsys)
    assert code == 0, err
    assert out.startswith("rendered ")


@pytest.mark.parametrize(("path", "words"), [("/dev/zero", "is not a folder"),
                                             ("nowhere", "does not exist")])
def test_a_run_dir_that_is_no_folder(path: str, words: str, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    given = path if path.startswith("/") else str(tmp_path / path)
    for extra in ([], ["-o", str(tmp_path / "out")]):
        code, _, err = run_cli(["render", given, *extra], capsys)
        assert code == 1, err
        assert_one_line_error(err)
        assert f"{given} {words}" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(not hasattr(resource, "RLIMIT_FSIZE"), reason="no file size limit here")
def test_file_too_large_names_the_file(run_folder: Path, tmp_path: Path) -> None:
    """Past the file size limit (``ulimit -f``) a write fails with EFBIG, which names no file;
    the error names the output being written, at its final place (not its staging copy)."""
    folder = tmp_path / "run"
    shutil.copytree(run_folder, folder)
    before = snapshot(tmp_path)

    def limit() -> None:  # Python ignores SIGXFSZ: the write fails instead of the process
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, resource.getrlimit(
            resource.RLIMIT_FSIZE)[1]))

    env: dict[str, Any] = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-m", "biotac_calib_cli.app", "render", str(folder),
                           "--jobs", "1"], capture_output=True, text=True, env=env,
                          preexec_fn=limit, timeout=300, check=False)
    assert proc.returncode == 1, proc.stderr
    assert_one_line_error(proc.stderr)
    assert "File too large" in proc.stderr
    assert f"error: {folder / 'plots'}/" in proc.stderr  # the figure being written
    assert ".tmp" not in proc.stderr
    assert snapshot(tmp_path) == before
