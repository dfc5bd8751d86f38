"""A damaged run folder, a path that is no regular file, a write past the file size limit:
each is one ``RecordingError`` (or OSError) naming the file, never numpy's or PyYAML's text.

The run folders here are written by hand with ``save_run`` (a few bytes each); the report run
behind ``render`` is damaged in ``tests/report/test_render_damage.py``.
"""

from __future__ import annotations

import errno
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from builders import assert_one_line_error, run_cli

from biotac_calib.core.errors import RecordingError
from biotac_calib.core.files import StagedOutputs, atomic_path, atomic_write_text
from biotac_calib.core.saved_runs import OPTIONS_FILE, RESULTS_FILE, load_run, save_run


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    save_run(tmp_path / "run", kind="demo", arrays={"a": np.arange(4.0)}, meta={"n": 4},
             options={"k": 1})
    return tmp_path / "run"


def test_an_intact_folder_loads(folder: Path) -> None:
    arrays, meta, options = load_run(folder, kind="demo")
    assert list(arrays) == ["a"] and meta == {"kind": "demo", "n": 4} and options == {"k": 1}


def _object_entry(folder: Path) -> None:
    # an entry of Python objects (numpy would want allow_pickle=True to read it)
    with zipfile.ZipFile(folder / RESULTS_FILE, "a") as zf, zf.open("obj.npy", "w") as fh:
        np.lib.format.write_array(fh, np.array([{"x": 1}], dtype=object), allow_pickle=True)


def _lone_npy(folder: Path) -> None:
    np.save(folder / "x.npy", np.arange(3))
    os.replace(folder / "x.npy", folder / RESULTS_FILE)


def _npz_a_folder(folder: Path) -> None:
    (folder / RESULTS_FILE).unlink()
    (folder / RESULTS_FILE).mkdir()


def _options_a_fifo(folder: Path) -> None:
    (folder / OPTIONS_FILE).unlink()
    os.mkfifo(folder / OPTIONS_FILE)


def _truncated(folder: Path) -> None:
    data = (folder / RESULTS_FILE).read_bytes()
    (folder / RESULTS_FILE).write_bytes(data[: len(data) // 2])


@pytest.mark.parametrize(("damage", "named", "words"), [
    (lambda f: (f / RESULTS_FILE).write_bytes(b"junk" * 50), RESULTS_FILE,
     "is not a biotac-calib results.npz (not a numpy zip of arrays)"),
    (_lone_npy, RESULTS_FILE, "is not a biotac-calib results.npz"),
    (_object_entry, RESULTS_FILE, "is not a biotac-calib results.npz"),
    (_truncated, RESULTS_FILE, "is not a biotac-calib results.npz"),
    (lambda f: (f / OPTIONS_FILE).write_text("- a\n- b\n"), OPTIONS_FILE,
     "holds a list, not a mapping"),
    (lambda f: (f / OPTIONS_FILE).write_text("options: 3\n"), OPTIONS_FILE, "options is a int"),
    (lambda f: (f / OPTIONS_FILE).write_text("kind: [unclosed\n"), OPTIONS_FILE,
     "is not valid YAML"),
    (lambda f: (f / OPTIONS_FILE).write_text("k: !!python/object/apply:os.system [x]\n"),
     OPTIONS_FILE, "YAML tag !!python/object/apply:os.system is not allowed (line 1)"),
    (lambda f: (f / OPTIONS_FILE).write_bytes(b"\xff\xfe\x00k"), OPTIONS_FILE,
     "is not a text (YAML) file"),
    (_npz_a_folder, RESULTS_FILE, "is not a regular file"),
    (_options_a_fifo, OPTIONS_FILE, "is not a regular file"),
])
def test_a_damaged_file_is_one_line_naming_it(folder: Path, damage: object, named: str,
                                              words: str) -> None:
    assert callable(damage)
    damage(folder)
    with pytest.raises(RecordingError) as caught:
        load_run(folder, kind="demo")
    message = str(caught.value)
    assert message.startswith(str(folder / named)) and words in message, message
    assert "\n" not in message and "pickle" not in message.lower()


def test_a_folder_that_is_no_folder(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="^/dev/zero is not a folder; "):
        load_run("/dev/zero", kind="demo")
    with pytest.raises(RecordingError, match="results.npz does not exist"):
        load_run(tmp_path / "nowhere", kind="demo")


def test_a_run_of_another_kind_names_the_file(folder: Path) -> None:
    with pytest.raises(RecordingError, match=r"run/results\.npz holds a 'demo' run, not 'sweep'"):
        load_run(folder, kind="sweep")


def test_arrays_that_do_not_rebuild_the_run_are_a_recording_error(tmp_path: Path) -> None:
    """``SavedRun.load`` turns what rebuilding raises into one line naming results.npz."""
    from biotac_calib import api as jobs

    save_run(tmp_path / "t", kind="temperature", arrays={"x": np.zeros(2)}, meta={},
             options={})
    with pytest.raises(RecordingError) as caught:
        jobs.TemperatureFit.load(tmp_path / "t")
    message = str(caught.value)
    assert message.startswith(str(tmp_path / "t" / RESULTS_FILE))
    assert "damaged or from another version" in message
    assert "re-run `biotac-calib fit-temperature`" in message and "\n" not in message


@pytest.mark.parametrize(("argv", "words"), [
    (["replay", "/dev/zero", "-o", "{tmp}/o.csv"],
     "/dev/zero is not a regular file; give a recording file or bag folder"),
    (["replay", "{fifo}", "-o", "{tmp}/o.csv"],
     "fifo.bag is not a regular file; give a recording file or bag folder"),
    (["replay", "{tmp}/nope.bag", "--calibration", "/dev/zero", "-o", "{tmp}/o.csv"],
     "calibration file /dev/zero is not a regular file"),
    (["fit-pdc", "{tmp}/nope.bag", "--rig", "/dev/zero", "-o", "{tmp}/out"],
     "rig file /dev/zero is not a regular file; pass the rig with --rig"),
    (["compare", "/dev/zero", "{tmp}"], "/dev/zero: not a folder"),
])
def test_a_device_or_fifo_is_not_a_regular_file(argv: list[str], words: str, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """Never "does not exist" for a path that exists, and never read (/dev/zero has no end,
    a FIFO blocks)."""
    fifo = tmp_path / "fifo.bag"
    os.mkfifo(fifo)
    code, _, err = run_cli([a.format(tmp=tmp_path, fifo=fifo) for a in argv], capsys)
    assert code == 1, err
    assert_one_line_error(err)
    assert words in err and "does not exist" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fifo.bag"]


def test_a_write_that_names_no_file_is_named_by_its_target(tmp_path: Path) -> None:
    """EFBIG / ENOSPC from a write through an open file carry no file name: the output being
    written is named, at its final place when it is staged."""
    target = tmp_path / "out.txt"
    with pytest.raises(OSError) as caught, atomic_path(target):
        raise OSError(errno.EFBIG, os.strerror(errno.EFBIG))
    assert caught.value.filename == str(target) and caught.value.errno == errno.EFBIG
    assert not target.exists() and list(tmp_path.iterdir()) == []

    with pytest.raises(OSError) as caught, StagedOutputs() as staged:
        plots = staged.folder(tmp_path / "rendered", option="-o")
        with atomic_path(plots / "plots" / "a.png"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert caught.value.filename == str(tmp_path / "rendered" / "plots" / "a.png")
    assert list(tmp_path.iterdir()) == []  # no staging folder left

    def fail(_: str) -> None:
        raise OSError(errno.EFBIG, "File too large")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Path, "write_text", lambda self, text, **kw: fail(text))
        with pytest.raises(OSError) as caught:
            atomic_write_text(tmp_path / "m.json", "{}")
    assert caught.value.filename == str(tmp_path / "m.json")


def test_a_sample_that_cannot_be_written_names_its_file(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """The built-in sample is written by the bag writer, whose EFBIG names no file either."""
    from biotac_calib.sim import builtin

    def too_large(kind: str, folder: Path) -> Path:
        raise OSError(errno.EFBIG, "File too large")

    monkeypatch.setenv("BIOTAC_CALIB_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(builtin, "generate_sample", too_large)
    with pytest.raises(OSError) as caught:
        builtin.sample_recording("coldstart")
    assert caught.value.filename == str(builtin.sample_paths("coldstart")[0])
    assert caught.value.strerror == "File too large"
    assert [p.name for p in builtin.sample_paths("coldstart")[0].parent.iterdir()
            if not p.name.endswith(".lock")] == []
