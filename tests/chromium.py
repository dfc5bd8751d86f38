"""Headless Chromium for the report's browser tests: what a page shows, with networking off.

``inspect_page(html)`` copies the page alone into a fresh folder (so a file it refers to beside
itself does not load: the report must be self-contained), appends a small script that, on
``load``, writes the facts the tests check into ``<pre id="__probe">`` as JSON, and reads them
back from ``chromium --headless --dump-dom``. Networking is off: Chromium runs in its own empty
network namespace (``unshare -n``, root) when that works, and always with a proxy and resolver
that lead nowhere, so a page that fetches ``http://...`` shows that image broken
(naturalWidth 0) instead of passing because the machine was online.
"""

from __future__ import annotations

import functools
import html as html_lib
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

ENV_VAR = "BIOTAC_CALIB_CHROMIUM"
CANDIDATES = ("chromium", "chromium-browser", "google-chrome")
PROBE_ID = "__probe"

_PROBE = """
<script>
window.addEventListener("load", function () {
  var imgs = Array.prototype.map.call(document.images, function (im) {
    var src = im.getAttribute("src") || "";
    return {src_kind: src.slice(0, 5) === "data:" ? "data-uri" : "other",
            src: src.length > 80 ? src.slice(0, 80) + "..." : src,
            complete: im.complete, naturalWidth: im.naturalWidth,
            naturalHeight: im.naturalHeight};
  });
  // inline figures: outermost <svg> only (a figure's nested <svg> is part of it)
  var svgs = Array.prototype.filter.call(document.querySelectorAll("svg"), function (s) {
    return !(s.parentElement && s.parentElement.closest("svg"));
  });
  var table = document.getElementById("verdicts");
  var found = !!table && table.tagName === "TABLE";
  // data rows: those with a <td> (a header row of <th> only is not a verdict)
  var rows = found ? Array.prototype.filter.call(table.rows, function (r) {
    return r.querySelector("td") !== null;
  }).length : 0;
  var pre = document.createElement("pre");
  pre.id = "__PROBE_ID__";
  pre.textContent = JSON.stringify({title: document.title, images: imgs,
                                    svg_count: svgs.length,
                                    verdicts: {found: found, rows: rows}});
  document.body.appendChild(pre);
});
</script>
""".replace("__PROBE_ID__", PROBE_ID)


class ChromiumError(RuntimeError):
    """Chromium is missing, did not start, timed out or left no probe (tests skip on it)."""


def find_chromium() -> str | None:
    """The browser to run: ``$BIOTAC_CALIB_CHROMIUM``, else chromium, chromium-browser or
    google-chrome on PATH; None when there is none."""
    given = os.environ.get(ENV_VAR)
    if given:
        return shutil.which(given) or (given if Path(given).is_file() else None)
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


@functools.lru_cache(maxsize=1)
def _unshare_works() -> bool:
    """Whether ``unshare -n`` gives this process an empty network namespace (root, or user
    namespaces allowed)."""
    tool = shutil.which("unshare")
    if tool is None:
        return False
    try:
        return subprocess.run([tool, "-n", "true"], capture_output=True,
                              timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def isolation() -> str:
    """How networking is kept off: ``unshare`` (own namespace + flags) or ``flags`` only."""
    return "unshare" if _unshare_works() else "flags"


def _command(browser: str, profile: Path, *extra: str) -> list[str]:
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--disable-dev-shm-usage", "--mute-audio", "--hide-scrollbars",
             # a proxy that refuses, loopback included (Chromium bypasses the proxy for
             # loopback unless told: measured, a 127.0.0.1 server was reached without it)
             "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=<-loopback>",
             "--host-resolver-rules=MAP * ~NOTFOUND",
             f"--user-data-dir={profile}", *extra]
    prefix = ["unshare", "-n"] if _unshare_works() else []
    return [*prefix, browser, *flags]


def _run(html: Path, extra: list[str], timeout_s: float, *,
         page_text: str | None = None) -> tuple[str, Path]:
    """Run the browser on a copy of ``html`` (or ``page_text``) in a fresh folder; (stdout,
    folder). The caller removes the folder."""
    browser = find_chromium()
    if browser is None:
        raise ChromiumError(f"no chromium found (set {ENV_VAR} or install chromium)")
    folder = Path(tempfile.mkdtemp(prefix="biotac-chromium-"))
    page = folder / "page.html"
    page.write_text(page_text if page_text is not None else html.read_text(encoding="utf-8"),
                    encoding="utf-8")
    cmd = _command(browser, folder / "profile", *extra, page.as_uri())
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s,
                              cwd=folder)
    except subprocess.TimeoutExpired:
        shutil.rmtree(folder, ignore_errors=True)
        raise ChromiumError(f"chromium took more than {timeout_s:g} s on {html}") from None
    except OSError as exc:
        shutil.rmtree(folder, ignore_errors=True)
        raise ChromiumError(f"chromium did not start: {exc}") from None
    if done.returncode != 0:
        shutil.rmtree(folder, ignore_errors=True)
        tail = " | ".join(done.stderr.strip().splitlines()[-3:])
        raise ChromiumError(f"chromium exited {done.returncode} on {html}: {tail}")
    return done.stdout, folder


def inspect_page(html: Path, *, timeout_s: float = 60) -> dict[str, Any]:
    """What Chromium shows of ``html`` (loaded alone, networking off), once ``load`` fired.

    Returns:
        ``title``; ``images``: per ``<img>`` in document order ``src_kind`` (``data-uri`` or
        ``other``), ``src`` (cut at 80 characters), ``complete``, ``naturalWidth``,
        ``naturalHeight`` (0 x 0 for an image that did not decode or load); ``svg_count``:
        outermost inline ``<svg>`` elements; ``verdicts``: ``found`` (an element
        ``id="verdicts"`` that is a ``<table>``) and ``rows`` (its rows holding a ``<td>``);
        ``isolation`` (``unshare`` or ``flags``) and ``seconds`` (the browser's wall time).
    """
    text = Path(html).read_text(encoding="utf-8")
    start = time.perf_counter()
    out, folder = _run(Path(html), ["--dump-dom", "--virtual-time-budget=10000"], timeout_s,
                       page_text=text + _PROBE)
    seconds = time.perf_counter() - start
    shutil.rmtree(folder, ignore_errors=True)
    found = re.search(rf'<pre id="{PROBE_ID}">(.*?)</pre>', out, flags=re.S)
    if found is None:
        raise ChromiumError(f"the probe of {html} did not run (no load event, or scripts "
                            f"blocked); the DOM starts {out[:200]!r}")
    facts: dict[str, Any] = json.loads(html_lib.unescape(found.group(1)))
    facts["isolation"] = isolation()
    facts["seconds"] = round(seconds, 3)
    return facts


def screenshot(html: Path, png: Path, *, width: int = 1280, height: int = 900,
               timeout_s: float = 60) -> Path:
    """A ``width`` x ``height`` PNG of ``html`` as Chromium draws it (loaded alone, networking
    off) at ``png``."""
    png = Path(png).resolve()
    _, folder = _run(Path(html), [f"--screenshot={png}", f"--window-size={width},{height}",
                                  "--virtual-time-budget=10000"], timeout_s)
    shutil.rmtree(folder, ignore_errors=True)
    if not png.is_file():
        raise ChromiumError(f"chromium wrote no screenshot of {html} at {png}")
    return png
