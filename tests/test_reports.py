"""``rail-dyn reproduce article1|article2 --quick``: a self-contained HTML report (no external
resources: it must render offline) plus PNG files; every figure carries the thesis's statement
and values computed at run time; the page renders in headless Chromium without errors."""

from __future__ import annotations

import re
import subprocess
import sys
import threading
import time
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
EXPECTED_PNGS = {
    "article1": [f"article1_fig{n:02d}.png" for n in (7, 8, 9, 10, 11)],
    "article2": [f"article2_fig{n:02d}.png" for n in range(3, 13)],
}


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.loading: list[tuple[str, str]] = []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if tag in ("script", "link", "img", "iframe", "source") and name in ("src", "href"):
                self.loading.append((tag, value or ""))


def loading_tags(text: str) -> list[tuple[str, str]]:
    """(tag, url) of every element that would load a resource."""
    parser = _Tags()
    parser.feed(text)
    return parser.loading


def test_loading_tags_detector_can_fail():
    page = ("<html><head><script src='https://cdn.x/bokeh.js'></script><script>var s = "
            "'<img src=\"a.png\">';</script><link rel=stylesheet href='s.css'></head></html>")
    assert loading_tags(page) == [("script", "https://cdn.x/bokeh.js"), ("link", "s.css")]


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """Both quick reports, generated concurrently through the real command line."""
    base = tmp_path_factory.mktemp("reports")
    t0 = time.perf_counter()
    procs = {a: subprocess.Popen([sys.executable, "-W", "ignore", "-m", "rail_dyn.cli",
                                  "reproduce", a, "--out", str(base / a), "--quick"], cwd=ROOT,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for a in ("article1", "article2")}
    results = {}
    for a, p in procs.items():
        out, err = p.communicate(timeout=600)
        results[a] = (p.returncode, out, err)
    print(f"\nreproduce --quick (both, concurrently): {time.perf_counter() - t0:.1f} s")
    return base, results


@pytest.mark.parametrize("article", ["article1", "article2"])
def test_quick_report_is_self_contained_with_pngs(reports, article):
    base, results = reports
    code, out, err = results[article]
    assert code == 0, err
    html_path = base / article / f"{article}.html"
    assert str(html_path) in out
    text = html_path.read_text(encoding="utf-8")
    # no element of the page loads anything: no external script/css/image (http or a
    # relative file). HTMLParser treats script bodies as data, so strings inside the inlined
    # JavaScript are not mistaken for tags.
    assert loading_tags(text) == []
    # Bokeh's JS is inlined, and there is one rendered figure per section
    assert "Bokeh" in text and len(text) > 1_000_000
    sections = text.count("<h2>")
    assert sections == text.count("class='thesis'") == text.count("class='measured'")
    assert sections >= len(EXPECTED_PNGS[article])
    for name in EXPECTED_PNGS[article]:
        png = base / article / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert png.stat().st_size > 5000, name
    # measured values are numbers computed now, with an honest comparison statement
    assert re.search(r"DAF \d+\.\d\d", text)
    assert "consistent with the thesis" in text or "DIFFERS from the thesis" in text


@pytest.mark.ui
def test_article2_report_renders_in_headless_chromium(reports):
    if not Path(CHROMIUM).exists():
        pytest.fail("Debian chromium is required for the browser check (make chromium)")
    base, results = reports
    assert results["article2"][0] == 0
    url = (base / "article2" / "article2.html").as_uri()
    found: dict = {}
    # Its own thread: pytest-playwright's session Playwright (tests/ui) leaves its asyncio loop
    # set as this thread's running loop, and a second sync Playwright refuses to start there.
    worker = threading.Thread(target=_render_in_chromium, args=(url, found))
    worker.start()
    worker.join(timeout=240)
    assert not worker.is_alive(), "headless Chromium did not finish rendering the report"
    if "error" in found:
        raise found["error"]
    problems, n_roots, n_views = found["problems"], found["n_roots"], found["n_views"]
    assert problems == []
    n_sections = (base / "article2" / "article2.html").read_text().count("<h2>")
    assert n_roots == n_sections and n_views == n_sections


def _render_in_chromium(url: str, found: dict) -> None:
    """Load the report in Debian's headless Chromium; record problems and Bokeh root counts."""
    from playwright.sync_api import sync_playwright

    problems: list[str] = []
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM,
                                        args=["--no-sandbox", "--disable-gpu"])
            page = browser.new_page()
            page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}")
                    if m.type == "error" else None)
            page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
            page.on("requestfailed", lambda r: problems.append(f"failed request: {r.url}"))
            page.on("request", lambda r: problems.append(f"network request: {r.url}")
                    if not r.url.startswith(("file:", "data:", "blob:")) else None)
            page.goto(url, wait_until="load")
            page.wait_for_function("() => window.Bokeh && Bokeh.documents.length > 0",
                                   timeout=60000)
            found["n_roots"] = page.evaluate("() => Bokeh.documents[0].roots().length")
            found["n_views"] = page.evaluate(
                "() => document.querySelectorAll('[data-root-id]').length")
            browser.close()
    except Exception as exc:  # re-raised in the test's thread
        found["error"] = exc
    found["problems"] = problems
