"""Built-in samples: generated once (also concurrently), cached, deterministic."""

from __future__ import annotations

import hashlib
import threading
from pathlib import Path

import pytest

from biotac_calib.core.errors import UsageError
from biotac_calib.sim import builtin
from biotac_calib.sim.grasp_scenario import grasp
from biotac_calib.sim.model import MODEL_VERSION


def test_sample_recording_generated_once_and_concurrently(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("BIOTAC_CALIB_CACHE", str(tmp_path / "cache"))
    monkeypatch.setitem(builtin.SAMPLE_SPECS, "grasp", {"grasps": 2})
    paths: list[Path] = []
    errors: list[BaseException] = []

    def use() -> None:
        try:
            paths.append(builtin.sample_recording("grasp"))
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=use) for _ in range(3)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors and len(set(paths)) == 1
    path = paths[0]
    assert path.parent == tmp_path / "cache" / f"m{MODEL_VERSION}"
    assert path.with_name("grasp.rig.yaml").is_file() and path.with_name("grasp.truth.yaml").is_file()
    assert sorted(p.name for p in path.parent.iterdir() if not p.name.startswith(".")) == [
        "grasp.bag", "grasp.rig.yaml", "grasp.truth.yaml"]
    assert not [p for p in path.parent.iterdir() if p.is_dir()]  # temporary folders are gone
    mtime = path.stat().st_mtime_ns
    assert builtin.sample_recording("grasp") == path and path.stat().st_mtime_ns == mtime
    # deterministic: the cached sample equals a fresh generation with the sample seed
    fresh = grasp(tmp_path / "fresh.bag", seed=builtin.SAMPLE_SEED, grasps=2)
    assert (hashlib.sha256(fresh.recording.read_bytes()).digest()
            == hashlib.sha256(path.read_bytes()).digest())
    with pytest.raises(UsageError):
        builtin.sample_recording("nope")


def test_cache_dir_default(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from biotac_calib import __version__

    monkeypatch.delenv("BIOTAC_CALIB_CACHE", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert builtin.cache_dir() == tmp_path / ".cache" / "biotac-calib" / __version__
