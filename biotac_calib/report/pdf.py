"""``report.pdf``: the same document as ``report.html``, made with matplotlib's PDF backend.

No browser at run time: each A4 page is a matplotlib figure on which the blocks of the
document (headings, paragraphs, tables, figures with their captions) are laid out top to
bottom; a block that does not fit starts a new page. No creation date is written, so the same
run gives the same bytes.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

from biotac_calib.report.document import STATUS_TEXT, Document, Table, verdict_value

if TYPE_CHECKING:
    from matplotlib.backends.backend_pdf import PdfPages
    from matplotlib.figure import Figure

PAGE_W, PAGE_H = 8.27, 11.69  # A4, inches
MARGIN = 0.6
LINE = 0.19  # inches per line of 8.5 pt text
PDF_WIDTH_PX = 1000
STATUS_COLOURS = {"pass": "#1a7f37", "attention": "#b35900", "not calibrated": "#57606a",
                  "built-in sensor": "#57606a", "not scored": "#57606a"}


class _Pages:
    """Lays blocks out on A4 pages, top to bottom."""

    def __init__(self, pdf: PdfPages) -> None:
        self.pdf = pdf
        self.fig: Figure | None = None
        self.y = 0.0  # inches from the top of the page

    def _new(self) -> None:
        import matplotlib.pyplot as plt

        self.flush()
        self.fig = plt.figure(figsize=(PAGE_W, PAGE_H))
        self.y = MARGIN

    def flush(self) -> None:
        import matplotlib.pyplot as plt

        if self.fig is not None:
            self.pdf.savefig(self.fig)
            plt.close(self.fig)
            self.fig = None

    def room(self, height: float) -> Figure:
        if self.fig is None or self.y + height > PAGE_H - MARGIN:
            self._new()
        assert self.fig is not None
        return self.fig

    def text(self, text: str, *, size: float = 8.5, weight: str = "normal", width: int = 110,
             color: str = "black") -> None:
        lines = textwrap.wrap(text, width=width) or [""]
        height = len(lines) * LINE * size / 8.5 + 0.08
        fig = self.room(height)
        fig.text(MARGIN / PAGE_W, 1 - self.y / PAGE_H, "\n".join(lines), va="top", ha="left",
                 fontsize=size, weight=weight, color=color, linespacing=1.35)
        self.y += height

    def table(self, t: Table, *, colours: list[str] | None = None) -> None:
        """A table as aligned monospace text (one text per block of rows: matplotlib's table
        artist lays out every cell and costs seconds per page); verdict cells coloured."""
        cells = [[textwrap.shorten(c, 48, placeholder="...") for c in r] for r in t.rows]
        widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h)
                  for i, h in enumerate(t.header)]
        chars = sum(widths) + 2 * (len(widths) - 1)
        size = min(7.0, (PAGE_W - 2 * MARGIN) * 72 / (0.6 * max(chars, 1)))
        line_h = size * 1.45 / 72

        def row(r: list[str]) -> str:
            return "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()

        x = MARGIN / PAGE_W
        for start in range(0, max(len(cells), 1), 45):
            chunk = cells[start:start + 45]
            height = LINE + (len(chunk) + 1) * line_h + 0.15
            fig = self.room(height)
            fig.text(x, 1 - self.y / PAGE_H, t.caption, va="top", fontsize=8.5, weight="bold")
            top = self.y + LINE
            fig.text(x, 1 - top / PAGE_H, row(t.header), va="top", fontsize=size,
                     family="monospace", weight="bold")
            for i, r in enumerate(chunk, start=1):
                fig.text(x, 1 - (top + i * line_h) / PAGE_H, row(r), va="top", fontsize=size,
                         family="monospace")
            if colours is not None and "verdict" in t.header:
                col = t.header.index("verdict")
                offset = sum(widths[:col]) + 2 * col
                for i, (r, colour) in enumerate(zip(chunk, colours[start:], strict=False), 1):
                    fig.text(x + offset * 0.6 * size / 72 / PAGE_W,
                             1 - (top + i * line_h) / PAGE_H, r[col], va="top",
                             fontsize=size, family="monospace", weight="bold", color="white",
                             bbox={"facecolor": colour, "edgecolor": "none", "pad": 0.6})
            self.y = top + (len(chunk) + 1) * line_h + 0.15

    def image(self, png: Path, caption: str) -> None:
        import numpy as np
        from PIL import Image

        with Image.open(png) as im:
            # opaque figures: RGB, no soft mask; at most PDF_WIDTH_PX wide (140 dpi on A4)
            rgb = im.convert("RGB")
            if rgb.width > PDF_WIDTH_PX:
                rgb = rgb.resize((PDF_WIDTH_PX, round(rgb.height * PDF_WIDTH_PX / rgb.width)),
                                 Image.Resampling.BILINEAR)
            img = np.asarray(rgb)
        h_px, w_px = img.shape[:2]
        width = PAGE_W - 2 * MARGIN
        height = min(width * h_px / w_px, PAGE_H - 2 * MARGIN - 0.8)
        width = height * w_px / h_px
        cap = textwrap.wrap(caption, 120)
        fig = self.room(height + len(cap) * LINE + 0.2)
        ax = fig.add_axes((MARGIN / PAGE_W, 1 - (self.y + height) / PAGE_H, width / PAGE_W,
                           height / PAGE_H))
        ax.imshow(img, interpolation="none")  # embedded as is: no resampling
        ax.axis("off")
        self.y += height + 0.05
        fig.text(MARGIN / PAGE_W, 1 - self.y / PAGE_H, "\n".join(cap), va="top", fontsize=7.5,
                 color="#333333")
        self.y += len(cap) * LINE + 0.15


def write_pdf(doc: Document, path: Path) -> Path:
    """Write ``doc`` as a PDF at ``path`` (atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backends.backend_pdf import PdfPages

    from biotac_calib.core.files import atomic_path

    meta: dict[str, Any] = {"Title": doc.title, "Creator": doc.subtitle, "CreationDate": None}
    # fast deflate: the figures are already PNG-compressed once, level 6 costs 3x the time
    with atomic_path(path) as tmp, matplotlib.rc_context({"pdf.compression": 1}), \
            PdfPages(tmp, metadata=meta) as pdf:
        pages = _Pages(pdf)
        pages.text(doc.title, size=16, weight="bold")
        pages.text(doc.subtitle, size=9, color="#555555")
        header = ["part", "deciding figure", "value", "target", "verdict", "what to do"]
        rows = [[v.title, v.figure, verdict_value(v), v.target, STATUS_TEXT[v.status],
                 v.advice or "-"] for v in doc.verdicts]
        pages.table(Table("Verdict per part", header, rows),
                    colours=[STATUS_COLOURS[v.status] for v in doc.verdicts])
        for line in doc.verdicts:
            if line.advice:
                pages.text(f"{line.title}: {line.advice}", size=7.5)
        if doc.inputs:
            pages.text("Inputs: " + "; ".join(doc.inputs), size=7.5)
        for sec in doc.sections:
            title = sec.title + (f"  [{STATUS_TEXT[sec.verdict.status]}]" if sec.verdict else "")
            pages.text(title, size=12, weight="bold")
            if sec.intro:
                pages.text(sec.intro)
            for note in sec.notes:
                pages.text(note, color="#7a4e00")
            for t in sec.tables:
                pages.table(t)
            for i, f in enumerate(sec.figures, 1):
                pages.image(f.png, f"{sec.title} {i}. {f.caption}")
        if doc.missing_figures:
            pages.text("Figures not drawn for these inputs", size=12, weight="bold")
            for k, why in doc.missing_figures:
                pages.text(f"{k}: {why}", size=7.5)
        pages.text("Run", size=12, weight="bold")
        pages.table(doc.steps)
        pages.flush()
    return path
