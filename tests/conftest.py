"""Shared test settings: where ../shared lives and a skip marker for the real recordings."""

from __future__ import annotations

import os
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
