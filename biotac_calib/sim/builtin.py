"""Built-in sample recordings: generated deterministically on first use, then cached.

The analysis commands run on these when the user gives no recording. Cache folder:
``$BIOTAC_CALIB_CACHE`` if set, else ``~/.cache/biotac-calib/<version>/``; inside it
``m<MODEL_VERSION>/<kind>.bag`` with ``<kind>.rig.yaml`` and ``<kind>.truth.yaml`` beside it.

Generation is safe under concurrency: each process writes into its own temporary folder in the
cache, then moves the rig, the truth and, last, the recording into place with atomic renames;
a sample is complete when its recording exists. A lock file (``fcntl``, where available) keeps
concurrent first uses from doing the work twice; without it they only race to write the same
bytes.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from biotac_calib import __version__
from biotac_calib.core.errors import UsageError
from biotac_calib.sim.model import MODEL_VERSION

SAMPLE_KINDS = ("coldstart", "probe", "grasp")

SAMPLE_SEED = 0
"""All samples share the hand of seed 0, so a calibration fitted on the cold start applies to
the probe session."""

SAMPLE_SPECS: dict[str, dict[str, Any]] = {  # fields of each scenario's parameters
    "coldstart": {"minutes": 15.0},
    "probe": {"presses": 100},
    "grasp": {"grasps": 12},
}
"""Sizes of the samples. The cold start is 15 minutes, not the thesis' 45: it spans ~470 tdc
counts (34 -> ~43 C, most of the warm-up) in a third of the size (~50 MB instead of 150 MB).
The probe session has 100 presses (~7 minutes, every electrode region about 5 times)."""


def cache_dir() -> Path:
    """The sample cache folder (not created)."""
    env = os.environ.get("BIOTAC_CALIB_CACHE")
    if env:
        return Path(env).expanduser()
    return Path.home() / ".cache" / "biotac-calib" / __version__


def sample_paths(kind: str) -> tuple[Path, Path, Path]:
    """``(recording, rig, truth)`` paths of a sample, whether it exists or not."""
    if kind not in SAMPLE_KINDS:
        raise UsageError(f"unknown sample {kind!r}; choose one of {', '.join(SAMPLE_KINDS)}")
    folder = cache_dir() / f"m{MODEL_VERSION}"
    return folder / f"{kind}.bag", folder / f"{kind}.rig.yaml", folder / f"{kind}.truth.yaml"


def _complete(kind: str) -> bool:
    return all(p.exists() for p in sample_paths(kind))


@contextlib.contextmanager
def _lock(folder: Path, kind: str) -> Iterator[None]:
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on Linux/macOS
        yield
        return
    with open(folder / f".{kind}.lock", "a+b") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def generate_sample(kind: str, folder: Path) -> Path:
    """Write sample ``kind`` as ``folder/<kind>.bag`` (+ rig, truth); returns the recording."""
    from biotac_calib.sim.synth import SCENARIO_TABLE
    from biotac_calib.sim.synth_recording import write_synthesis

    entry = SCENARIO_TABLE[kind]
    # the scenario's parameters own every default; the sample only sets its size and seed
    params = entry.params(seed=SAMPLE_SEED, **SAMPLE_SPECS[kind])
    path = folder / f"{kind}.bag"
    write_synthesis(entry.build(params), path, fmt="bag")
    return path


def sample_recording(kind: str) -> Path:
    """Path of built-in sample recording ``kind`` (``coldstart``, ``probe`` or ``grasp``).

    ``<stem>.rig.yaml`` and ``<stem>.truth.yaml`` lie beside it. The sample is generated on
    first use (a few seconds) into the cache folder, see ``cache_dir``.

    Raises:
        UsageError: Unknown kind.
    """
    rec, rig, truth = sample_paths(kind)
    if _complete(kind):
        return rec
    folder = rec.parent
    folder.mkdir(parents=True, exist_ok=True)
    with _lock(folder, kind):
        if _complete(kind):
            return rec
        tmp = Path(tempfile.mkdtemp(prefix=f".{kind}-", dir=folder))
        try:
            generate_sample(kind, tmp)
            # sidecars first, the recording last: its presence marks a complete sample
            os.replace(tmp / rig.name, rig)
            os.replace(tmp / truth.name, truth)
            os.replace(tmp / rec.name, rec)
        except OSError as exc:
            if exc.filename is not None:
                raise
            # the bag writer's own writes name no file ("File too large", "No space left")
            raise OSError(exc.errno, exc.strerror or str(exc), str(rec)) from exc
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return rec
