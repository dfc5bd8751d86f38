"""Figures of the thesis, drawn with matplotlib's Agg backend (never a display).

``save_png`` writes a figure atomically and closes it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def save_png(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 110) -> Path:
    """Save ``fig`` as PNG at ``path`` atomically (temporary file, then rename) and close it."""
    import matplotlib.pyplot as plt

    from biotac_calib.files import atomic_path

    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return Path(path)
