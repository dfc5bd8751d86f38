"""Shared test settings: where ../shared lives, a skip marker for the real recordings, and a
sample cache of the session's own (tests never write to the real home folder)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
PENN = SHARED / "data" / "penn_bolt"

PENN_FILES = {
    "bouncy_foam_01.bag": 4927,
    "cork_01.bag": 4837,
    "glass_bottle_01": 4409,
    "hard_rough_foam_01.mcap": 5130,
    "metal_bar_01": 4259,
}
"""The five real recordings and their message counts (penn_bolt/README.md)."""

needs_penn = pytest.mark.skipif(
    not PENN.is_dir(), reason=f"real recordings not found at {PENN} (../shared is absent)"
)


@pytest.fixture(scope="session", autouse=True)
def sample_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """``$BIOTAC_CALIB_CACHE`` for the whole session: a temporary folder, not ~/.cache.

    Session-scoped because ``biotac_calib.sim.builtin`` generates the built-in samples into it
    deterministically on first use: every test that runs a command without a recording shares
    one generation. A test that needs its own cache sets the variable itself (monkeypatch).

    Under pytest-xdist every worker has its own temporary folder (``popen-gwN``) inside the
    run's; the cache sits in the run's folder instead, so the workers share one generation
    too. That is safe: ``sample_recording`` takes a lock per sample and moves a finished sample
    into place with atomic renames (tested in tests/sim/test_builtin_samples.py).
    """
    if os.environ.get("PYTEST_XDIST_WORKER"):
        folder = tmp_path_factory.getbasetemp().parent / "biotac-calib-cache"
        folder.mkdir(exist_ok=True)
    else:
        folder = tmp_path_factory.mktemp("biotac-calib-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("BIOTAC_CALIB_CACHE", str(folder))
        yield folder
