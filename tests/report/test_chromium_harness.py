"""The headless Chromium harness (tests/chromium.py) the report's browser test stands on: it must
tell a decoded image from a broken one, find the verdict table, and keep the network off."""

from __future__ import annotations

import base64
import functools
import http.server
import io
import threading
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import chromium
import pytest
from chromium import ChromiumError, find_chromium, inspect_page, screenshot

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)


def _png_data_uri() -> str:
    """A small matplotlib figure as a PNG data URI (a real image of known size)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2.0, 1.5), dpi=50)
    ax.plot([0, 1, 2], [0, 1, 0])
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


PAGE = """<!doctype html>
<html><head><meta charset="utf-8"><title>probe page</title></head>
<body>
<h1>harness</h1>
<img id="good" alt="good" src="{good}">
<img id="broken" alt="broken" src="data:image/png;base64,AAAA">
<img id="remote" alt="remote" src="http://example.com/x.png">
<svg width="40" height="40"><svg><circle cx="20" cy="20" r="10"/></svg></svg>
<table id="verdicts">
<thead><tr><th>part</th><th>status</th></tr></thead>
<tbody><tr><td>temperature</td><td>pass</td></tr><tr><td>contact</td><td>attention</td></tr>
<tr><td>force</td><td>not calibrated</td></tr></tbody>
</table>
</body></html>
"""


@pytest.fixture(scope="module")
def page(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if find_chromium() is None:
        pytest.skip("no chromium found: set BIOTAC_CALIB_CHROMIUM or install chromium")
    path = tmp_path_factory.mktemp("chromium") / "page.html"
    path.write_text(PAGE.format(good=_png_data_uri()), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def facts(page: Path) -> dict[str, object]:
    try:
        return inspect_page(page)
    except ChromiumError as exc:
        pytest.skip(f"chromium does not start here: {exc}")


def test_images_tables_and_title_are_seen(facts: dict[str, object]) -> None:
    images = facts["images"]
    assert isinstance(images, list) and len(images) == 3
    good, broken, _ = images
    assert good["src_kind"] == "data-uri" and good["complete"]
    # the figure is 2 x 1.5 in at 50 dpi
    assert (good["naturalWidth"], good["naturalHeight"]) == (100, 75)
    assert broken["src_kind"] == "data-uri" and broken["naturalWidth"] == 0
    assert facts["verdicts"] == {"found": True, "rows": 3}
    assert facts["svg_count"] == 1  # the nested <svg> is part of its figure
    assert facts["title"] == "probe page"


def test_the_network_is_off(facts: dict[str, object]) -> None:
    remote = facts["images"][2]  # type: ignore[index]
    assert remote["src_kind"] == "other" and remote["src"] == "http://example.com/x.png"
    assert remote["naturalWidth"] == 0 and remote["naturalHeight"] == 0
    assert facts["isolation"] in ("unshare", "flags")


@pytest.fixture
def local_png_url(tmp_path: Path) -> Iterator[str]:
    """A PNG served on 127.0.0.1 (which this machine reaches even when it is offline)."""
    (tmp_path / "x.png").write_bytes(base64.b64decode(_png_data_uri().split(",", 1)[1]))

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args: object) -> None:
            pass

    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(tmp_path)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/x.png"
    finally:
        server.shutdown()
        thread.join()


@pytest.mark.parametrize("mode", ["as found", "flags only"])
def test_even_loopback_is_off(mode: str, tmp_path: Path, page: Path, local_png_url: str,
                              monkeypatch: pytest.MonkeyPatch) -> None:
    # the control: the server answers this process; Chromium's proxy would bypass it unless
    # told not to, so the flags alone must keep it out too
    with urllib.request.urlopen(local_png_url, timeout=5) as answer:
        assert answer.read()[:8] == b"\x89PNG\r\n\x1a\n"
    if mode == "flags only":
        monkeypatch.setattr(chromium, "_unshare_works", lambda: False)
    other = tmp_path / "local.html"
    other.write_text(f'<html><body><img src="{local_png_url}"></body></html>', encoding="utf-8")
    facts = inspect_page(other)
    assert facts["isolation"] == ("flags" if mode == "flags only" else chromium.isolation())
    assert facts["images"][0]["naturalWidth"] == 0


def test_a_page_without_the_table_says_so(tmp_path: Path, page: Path) -> None:
    other = tmp_path / "plain.html"
    other.write_text("<html><body><div id='verdicts'>not a table</div></body></html>",
                     encoding="utf-8")
    start = time.perf_counter()
    facts = inspect_page(other)
    assert time.perf_counter() - start < 10  # a few seconds at most (measured ~1 s)
    assert facts["verdicts"] == {"found": False, "rows": 0}
    assert facts["images"] == [] and facts["svg_count"] == 0 and facts["title"] == ""


def test_screenshot_is_a_png_of_the_window(tmp_path: Path, page: Path) -> None:
    png = screenshot(page, tmp_path / "shot.png", width=800, height=600)
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (width, height) == (800, 600)
