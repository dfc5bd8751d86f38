"""A report run never loses a user's file: what ``--force`` may replace, and runs that race.

Every case of issue 19 (items 1 and 2) with real files in a temporary folder: a user's files,
an input, the working folder and a symlinked ``-o`` are refused before any work, naming what
would be lost; two runs on one default name both survive (two processes); ``reports/latest``
is never a user's file replaced.
"""

from __future__ import annotations

import contextlib
import io
import multiprocessing
import shutil
from pathlib import Path

import pytest
from builders import assert_error_last, snapshot

from biotac_calib.core.errors import UsageError
from biotac_calib.core.files import StagedRunFolder, point_link
from biotac_calib.report.writer import owns_report_file
from biotac_calib.sim import scenarios
from biotac_calib_cli.app import main

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)


@pytest.fixture(scope="module")
def cold(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("safety")
    return scenarios.coldstart(root / "cold.bag", seed=4, minutes=2.0).recording


@pytest.fixture(autouse=True)
def _no_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    """The folder handling is what these tests check; figures are checked elsewhere."""
    import biotac_calib.report.figures as figures

    monkeypatch.setattr(figures, "figure_specs", lambda: [])


def _run(folder: Path, *argv: str) -> tuple[int, str]:
    """``biotac-calib ARGV`` in ``folder``: (exit code, stderr)."""
    err = io.StringIO()
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            code = main(list(argv))
    return code, err.getvalue()


def _report(cold: Path, *extra: str) -> list[str]:
    return ["report", "--coldstart", str(cold), "--grasp-seeds", "1", *extra]


def test_force_replaces_a_report_run_folder_and_only_its_own_files(cold: Path,
                                                                  tmp_path: Path) -> None:
    code, err = _run(tmp_path, *_report(cold, "-o", "run"))
    assert code == 0, err
    first = snapshot(tmp_path / "run")
    assert "options.yaml" in first and all(owns_report_file(Path(k)) for k, v in first.items()
                                           if v is not None)
    code, err = _run(tmp_path, *_report(cold, "-o", "run", "--force"))
    assert code == 0, err
    assert snapshot(tmp_path / "run").keys() == first.keys()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no .tmp or .old left


@pytest.mark.parametrize("extra", ["precious.txt", "sub/precious.txt", "plots/notes.md",
                                   "lab/my_notes.txt"])
def test_force_refuses_a_run_folder_with_a_users_file(cold: Path, tmp_path: Path,
                                                      extra: str) -> None:
    code, err = _run(tmp_path, *_report(cold, "-o", "run"))
    assert code == 0, err
    (tmp_path / "run" / extra).parent.mkdir(parents=True, exist_ok=True)
    (tmp_path / "run" / extra).write_text("p")
    before = snapshot(tmp_path)
    code, err = _run(tmp_path, *_report(cold, "-o", "run", "--force"))
    assert code == 2
    assert_error_last(err)
    assert extra.split("/")[-1] in err and "would delete" in err
    assert snapshot(tmp_path) == before


def test_force_refuses_a_folder_that_is_not_a_report_run(cold: Path, tmp_path: Path) -> None:
    user = tmp_path / "U"
    (user / "sub").mkdir(parents=True)
    (user / "precious.txt").write_text("p")
    before = snapshot(tmp_path)
    code, err = _run(tmp_path, *_report(cold, "-o", str(user), "--force"))
    assert code == 2
    assert_error_last(err)
    assert "is not a run folder" in err and str(user) in err
    assert snapshot(tmp_path) == before


def test_force_refuses_a_folder_that_holds_an_input(cold: Path, tmp_path: Path) -> None:
    inputs = tmp_path / "I"
    inputs.mkdir()
    shutil.copy(cold, inputs / "cold.bag")
    before = snapshot(tmp_path)
    code, err = _run(tmp_path, "report", "--coldstart", str(inputs / "cold.bag"), "-o",
                     str(inputs), "--force")
    assert code == 2
    assert_error_last(err)
    assert "cold.bag" in err and snapshot(tmp_path) == before


@pytest.mark.parametrize("where", [".", "cwd", "parent"])
def test_force_refuses_the_working_folder_before_any_work(cold: Path, tmp_path: Path,
                                                          where: str) -> None:
    work = tmp_path / "D" / "inner"
    work.mkdir(parents=True)
    (work / "mine.txt").write_text("m")
    out = {".": ".", "cwd": str(work), "parent": str(work.parent)}[where]
    before = snapshot(tmp_path)
    code, err = _run(work, *_report(cold, "-o", out, "--force"))
    assert code == 2
    assert_error_last(err)
    assert "working folder" in err
    assert "read" not in err.split("error:")[0]  # refused before the reading started
    assert snapshot(tmp_path) == before


def test_force_through_a_link_replaces_the_run_it_points_to(cold: Path, tmp_path: Path) -> None:
    code, err = _run(tmp_path, *_report(cold, "-o", "real"))
    assert code == 0, err
    (tmp_path / "link").symlink_to("real")
    code, err = _run(tmp_path, *_report(cold, "-o", "link", "--force"))
    assert code == 0, err
    assert (tmp_path / "link").is_symlink() and (tmp_path / "real" / "options.yaml").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


def test_without_force_an_empty_folder_is_used_and_a_full_one_refused(cold: Path,
                                                                     tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    code, err = _run(tmp_path, *_report(cold, "-o", "empty"))
    assert code == 0, err
    assert (tmp_path / "empty" / "calibration.yaml").is_file()
    code, err = _run(tmp_path, *_report(cold, "-o", "empty"))
    assert code == 2 and "exists; pass --force" in err


def test_a_taken_default_name_gets_the_next_free_one(cold: Path, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import biotac_calib_cli.cmd_report as cmd

    monkeypatch.setattr(cmd, "_default_output", lambda inputs: Path("reports") / "cold-T")
    (tmp_path / "reports" / "cold-T").mkdir(parents=True)
    (tmp_path / "reports" / "cold-T" / "other.txt").write_text("o")
    code, err = _run(tmp_path, *_report(cold))
    assert code == 0, err
    assert (tmp_path / "reports" / "cold-T" / "other.txt").read_text() == "o"
    assert (tmp_path / "reports" / "cold-T-2" / "calibration.yaml").is_file()
    assert (tmp_path / "reports" / "latest").resolve() == (tmp_path / "reports" / "cold-T-2")
    assert "cold-T-2" in err


@pytest.mark.parametrize("kind", ["file", "folder"])
def test_a_users_latest_is_left_as_it_is(cold: Path, tmp_path: Path, kind: str) -> None:
    latest = tmp_path / "reports" / "latest"
    latest.parent.mkdir()
    if kind == "file":
        latest.write_text("mine")
    else:
        latest.mkdir()
        (latest / "a.txt").write_text("mine")
    before = {k: v for k, v in snapshot(latest.parent).items() if k.startswith("latest")}
    code, err = _run(tmp_path, *_report(cold))
    assert code == 0, err
    assert "is not a link biotac-calib made" in err
    after = {k: v for k, v in snapshot(latest.parent).items() if k.startswith("latest")}
    assert after == before and not latest.is_symlink()
    assert len([p for p in latest.parent.iterdir() if p.name.startswith("cold-")]) == 1


def test_point_link_replaces_its_own_link(tmp_path: Path) -> None:
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    assert point_link(tmp_path / "latest", tmp_path / "a") is None
    assert point_link(tmp_path / "latest", tmp_path / "b") is None
    assert (tmp_path / "latest").resolve() == tmp_path / "b"


def _stage_and_commit(target: str, tag: str, barrier: multiprocessing.synchronize.Barrier,
                      results: multiprocessing.queues.Queue[str]) -> None:
    with StagedRunFolder(Path(target), option="-o", replace=False, kind="report",
                         owns=owns_report_file, unique=True) as staged:
        (staged.staging / "options.yaml").write_text(f"kind: report\ntool: biotac-calib\n"
                                                     f"# {tag}\n")
        barrier.wait()  # both runs move into place at the same moment
        results.put(f"{tag} {staged.commit()}")


def test_two_processes_on_one_default_name_both_keep_their_run(tmp_path: Path) -> None:
    ctx = multiprocessing.get_context("fork")
    barrier, results = ctx.Barrier(2), ctx.Queue()
    target = str(tmp_path / "reports" / "grasp-20261222T104849Z")
    procs = [ctx.Process(target=_stage_and_commit, args=(target, tag, barrier, results))
             for tag in ("a", "b")]
    for p in procs:
        p.start()
    for p in procs:
        p.join(30)
    assert [p.exitcode for p in procs] == [0, 0]
    got = dict(results.get(timeout=5).split(" ", 1) for _ in range(2))
    assert sorted(Path(v).name for v in got.values()) == [Path(target).name,
                                                          Path(target).name + "-2"]
    for tag, folder in got.items():
        assert f"# {tag}" in (Path(folder) / "options.yaml").read_text()
    assert not [p for p in (tmp_path / "reports").iterdir() if p.name.startswith(".")]


def test_two_processes_on_one_chosen_folder_one_fails_and_writes_nothing(tmp_path: Path) -> None:
    ctx = multiprocessing.get_context("fork")
    barrier, results = ctx.Barrier(2), ctx.Queue()
    target = tmp_path / "run"

    def claim(tag: str) -> None:
        try:
            with StagedRunFolder(target, option="-o", replace=False, kind="report",
                                 owns=owns_report_file) as staged:
                (staged.staging / "run.log").write_text(tag)
                barrier.wait()
                staged.commit()
                results.put(f"{tag} ok")
        except Exception as exc:
            results.put(f"{tag} {exc}")

    procs = [ctx.Process(target=claim, args=(tag,)) for tag in ("a", "b")]
    for p in procs:
        p.start()
    for p in procs:
        p.join(30)
    got = sorted(results.get(timeout=5) for _ in range(2))
    assert sum(g.endswith(" ok") for g in got) == 1
    assert any("was written by another run" in g for g in got)
    winner = next(g.split()[0] for g in got if g.endswith(" ok"))
    assert (target / "run.log").read_text() == winner
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_an_old_run_that_cannot_be_emptied_is_kept_and_named(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    run = tmp_path / "run"
    (run / "plots" / "temperature").mkdir(parents=True)
    (run / "options.yaml").write_text("kind: report\ntool: biotac-calib\n")
    (run / "plots" / "temperature" / "a.png").write_bytes(b"png")
    with StagedRunFolder(run, option="-o", replace=True, kind="report",
                         owns=owns_report_file) as staged:
        (staged.staging / "options.yaml").write_text("kind: report\ntool: biotac-calib\n# new\n")
        real_unlink = Path.unlink

        def unlink(self: Path, missing_ok: bool = False) -> None:
            if self.name == "a.png":
                raise PermissionError("forced")
            real_unlink(self, missing_ok=missing_ok)

        monkeypatch.setattr(Path, "unlink", unlink)
        assert staged.commit() == run
    assert "# new" in (run / "options.yaml").read_text()
    kept = [p for p in tmp_path.iterdir() if p.name != "run"]
    assert len(kept) == 1 and (kept[0] / "plots" / "temperature" / "a.png").is_file()
    assert len(staged.notes) == 1 and str(kept[0]) in staged.notes[0]


def test_replacing_needs_a_run_of_the_same_kind(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "options.yaml").write_text("kind: evaluate\ntool: biotac-calib\n")
    with pytest.raises(UsageError, match="holds a 'evaluate' run"):
        StagedRunFolder(run, option="-o", replace=True, kind="report", owns=owns_report_file)


def _fake_report_run(folder: Path) -> dict[str, bytes | None]:
    folder.mkdir(parents=True)
    (folder / "options.yaml").write_text("kind: report\ntool: biotac-calib\noptions: {}\n")
    (folder / "results.npz").write_bytes(b"PK of a report")
    (folder / "metrics.json").write_text("{}")
    return snapshot(folder)


def test_another_commands_run_is_not_written_into_a_report_run(cold: Path,
                                                               tmp_path: Path) -> None:
    before = _fake_report_run(tmp_path / "rep")
    argv = ["replay", str(cold), "-o", str(tmp_path / "r.parquet"), "--plot", str(tmp_path / "rep")]
    code, err = _run(tmp_path, *argv)
    assert code == 2
    assert_error_last(err)
    assert "holds a 'report' run" in err and "--force" in err
    assert snapshot(tmp_path / "rep") == before and not (tmp_path / "r.parquet").exists()
    code, err = _run(tmp_path, *argv, "--force")
    assert code == 0, err
    assert "kind: replay" in (tmp_path / "rep" / "options.yaml").read_text()


def test_a_results_file_biotac_calib_did_not_write_is_never_replaced(cold: Path,
                                                                    tmp_path: Path) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "options.yaml").write_text("my: own options\n")
    before = snapshot(mine)
    for extra in ([], ["--force"]):
        code, err = _run(tmp_path, "replay", str(cold), "-o", str(tmp_path / "r.parquet"),
                         "--plot", str(mine), *extra)
        assert code == 2
        assert_error_last(err)
        assert "is not a file of a biotac-calib run" in err and "options.yaml" in err
    assert snapshot(mine) == before
