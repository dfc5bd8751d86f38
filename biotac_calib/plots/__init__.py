"""Figures of the thesis, drawn with matplotlib's Agg backend (never a display).

``save_png`` writes a figure atomically and closes it; inside ``figure_formats(("png",
"svg"))`` it also writes the SVG beside the PNG (the report's ``plots/`` has both).
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure


_FORMATS: contextvars.ContextVar[tuple[str, ...]] = contextvars.ContextVar(
    "figure_formats", default=("png",))


@contextlib.contextmanager
def figure_formats(formats: Sequence[str]) -> Iterator[None]:
    """``save_png`` inside the block writes these formats (``png`` always, ``svg``, ``pdf``)
    beside each other, the same stem."""
    token = _FORMATS.set(tuple(dict.fromkeys(("png", *formats))))
    try:
        yield
    finally:
        _FORMATS.reset(token)


DECIMATE_FACTOR = 4
"""A line is thinned when it has more than this many samples per pixel column."""

DENSE_POINTS = 2000
"""Artists with more points than this are embedded as images in the vector formats: a
20,000-point scatter as SVG paths is megabytes that no one zooms into point by point."""


def _m4_indices(x: np.ndarray, y: np.ndarray, buckets: int) -> np.ndarray:
    """Indices that keep a line's look at ``buckets`` pixel columns: the first, last, lowest
    and highest sample of each column (M4 aggregation), and every NaN (the line's breaks)."""
    n = x.size
    finite = np.isfinite(x) & np.isfinite(y)
    idx = np.flatnonzero(finite)
    if idx.size < 2:
        return np.arange(n)
    lo, hi = x[idx[0]], x[idx[-1]]
    if not hi > lo:
        return np.arange(n)
    col = np.minimum(((x[idx] - lo) / (hi - lo) * buckets).astype(np.int64), buckets - 1)
    # x is monotonic, so each column is one run of samples
    start = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    run = np.repeat(np.arange(start.size), np.diff(np.r_[start, idx.size]))
    order = np.lexsort((y[idx], run))
    first_in_order = start  # runs are contiguous, so the sorted runs keep their starts
    last_in_order = np.r_[start[1:], idx.size] - 1
    keep = np.concatenate([idx[start], idx[last_in_order], idx[order[first_in_order]],
                           idx[order[last_in_order]], np.flatnonzero(~finite)])
    return np.unique(keep)


def _decimate_lines(fig: Figure) -> None:
    """Long monotonic-time lines keep only what their pixel columns show (see ``_m4_indices``):
    the same picture, drawn in a fraction of the time."""
    for ax in fig.axes:
        width_px = max(int(ax.bbox.width), 50)
        for line in ax.lines:
            x = np.asarray(line.get_xdata(orig=False), dtype=np.float64)
            if x.size <= DECIMATE_FACTOR * width_px or x.ndim != 1:
                continue
            y = np.asarray(line.get_ydata(orig=False), dtype=np.float64)
            xf = x[np.isfinite(x)]
            if y.shape != x.shape or xf.size < 2 or np.any(np.diff(xf) < 0):
                continue
            keep = _m4_indices(x, y, width_px)
            line.set_data(x[keep], y[keep])


def _rasterize_dense(fig: Figure) -> None:
    for ax in fig.axes:
        if ax.name == "3d":  # mplot3d draws its own depth order and cannot rasterize
            continue
        for coll in ax.collections:
            points = int(np.asarray(coll.get_offsets()).size // 2)
            points += sum(int(np.asarray(p.vertices).shape[0]) for p in coll.get_paths())
            if points > DENSE_POINTS:
                coll.set_rasterized(True)
        for line in ax.lines:
            if np.asarray(line.get_xdata()).size > DENSE_POINTS:
                line.set_rasterized(True)


_CLIP_ID = re.compile(r'id="(p[0-9a-f]{10})"')


def _stable_svg_ids(path: Path) -> None:
    """Number the SVG's clip-path ids in order: matplotlib derives them from the clip box
    objects' addresses, which differ from run to run (same figure, different bytes)."""
    text = path.read_text(encoding="utf-8")
    ids = dict.fromkeys(_CLIP_ID.findall(text))
    for i, old in enumerate(ids):
        text = text.replace(f'"{old}"', f'"clip{i:04d}"').replace(f"#{old})", f"#clip{i:04d})")
    path.write_text(text, encoding="utf-8")


def save_png(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 110) -> Path:
    """Save ``fig`` as PNG at ``path`` atomically (temporary file, then rename) and close it;
    the other formats of ``figure_formats`` beside it. Returns the PNG."""
    import matplotlib.pyplot as plt

    from biotac_calib.core.files import atomic_path

    png = Path(path)
    try:
        _decimate_lines(fig)
        for fmt in _FORMATS.get():
            if fmt != "png":
                _rasterize_dense(fig)
                # the layout is done: the other formats keep the PNG's positions
                fig.set_layout_engine("none")
            target = png if fmt == "png" else png.with_suffix(f".{fmt}")
            # no creation date in the vector formats: the same figure gives the same bytes
            meta = {} if fmt == "png" else {"Date": None} if fmt == "svg" else \
                {"CreationDate": None}
            # a fixed salt: matplotlib's SVG ids are random otherwise
            with atomic_path(target) as tmp, plt.rc_context({"svg.hashsalt": "biotac-calib"}):
                fig.savefig(tmp, format=fmt, dpi=dpi, metadata=meta or None)
                if fmt == "svg":
                    _stable_svg_ids(Path(tmp))
    finally:
        plt.close(fig)
    return png
