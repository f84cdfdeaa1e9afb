"""Dashboard latency in the browser (a benchmark, not a test): prints median and p95.

Serves the real app.py (``panel serve``, 4 threads, the default site's cache filled by the
browser tests' setup script) and drives it with Debian's headless Chromium:

- slider → plots: one key press on the speed slider (one throttled release) → every result pane
  of the page carries the new inputs' fingerprint and is "current" (``.rd-fp`` tags);
- layer edit → first pane / every pane: a new c_S of layer 2 (a soil never seen, so its soil
  table is built) → the first pane showing the new inputs (possibly the coarse first result) /
  every pane current with the full result. The server's own computation time of the edit (from
  the status pane) is printed beside it: "every pane − server time" is what the page adds after
  the soil work is done (target ≤ 0.5 s).

Targets (issue 9): slider p95 ≤ 150 ms; layer edit → every pane within 0.5 s of the soil table
being ready. Report ``uptime`` with the figures. Run:
``PYTHONPATH=$PWD .venv/bin/python benchmarks/bench_dashboard.py [--moves 20] [--edits 5]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "ui"))

from playwright.sync_api import sync_playwright  # noqa: E402
from serving import CHROMIUM, CHROMIUM_ARGS, WARM_SETUP, Server  # noqa: E402

JS_TAGS = """() => { const out = [];
  const walk = (root) => root.querySelectorAll('*').forEach(el => {
    if (el.classList && el.classList.contains('rd-fp')) out.push(el);
    if (el.shadowRoot) walk(el.shadowRoot); });
  walk(document);
  return out.map(e => [e.dataset.fp, e.dataset.state]); }"""

JS_WAIT = """([old, mode]) => { const out = [];
  const walk = (root) => root.querySelectorAll('*').forEach(el => {
    if (el.classList && el.classList.contains('rd-fp')) out.push(el);
    if (el.shadowRoot) walk(el.shadowRoot); });
  walk(document);
  if (out.length === 0) return false;
  const fresh = out.filter(e => e.dataset.fp !== old && e.dataset.fp !== '');
  if (mode === 'first') return fresh.length > 0;
  const fp = fresh.length ? fresh[0].dataset.fp : null;
  return fresh.length === out.length && out.every(e => e.dataset.fp === fp
                                                   && e.dataset.state === 'current'); }"""


def p95(xs: list[float]) -> float:
    """95th percentile (nearest rank)."""
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(0.95 * (len(xs) - 1))))]


def status(page) -> dict:  # noqa: ANN001 - a Playwright page
    """The status pane's numbers."""
    return json.loads(page.locator(".rd-status-data").get_attribute("data-status"))


def settle(page) -> dict:  # noqa: ANN001
    """Wait until idle with the latest result on every pane."""
    while True:
        s = status(page)
        tags = page.evaluate(JS_TAGS)
        if not s["busy"] and s["result"] == s["inputs"] and tags and all(
                fp == s["inputs"] and st == "current" for fp, st in tags):
            return s
        page.wait_for_timeout(100)


def edit_cell(page, row: int, field: str, value: str) -> None:  # noqa: ANN001
    """Type ``value`` into a cell of the layer table (a click that lands while the table
    re-renders opens no editor: retried, as in the consistency test)."""
    for _ in range(5):
        cell = page.locator(f".rd-layers .tabulator-row >> nth={row}").locator(
            f'.tabulator-cell[tabulator-field="{field}"]')
        cell.click()
        editor = cell.locator("input")
        try:
            editor.fill(value, timeout=3000)
            editor.press("Enter")
        except Exception:  # noqa: BLE001 - Playwright's timeout: click again
            continue
        if cell.text_content().strip() == value:
            return
    raise RuntimeError(f"could not edit row {row} {field}")


def main() -> None:
    """Run the benchmark and print the figures."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--moves", type=int, default=20)
    ap.add_argument("--edits", type=int, default=5)
    args = ap.parse_args()
    print("load:", os.getloadavg())
    srv = Server("--setup", str(WARM_SETUP), timeout=600.0)
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1500, "height": 1100})
            t0 = time.perf_counter()
            page.goto(srv.url, timeout=300_000)
            page.locator(".rd-verdict").wait_for(timeout=300_000)
            settle(page)
            print(f"first page with every pane: {time.perf_counter() - t0:.1f} s")
            handle = page.locator(".rd-speed .noUi-handle").first
            slider_ms = []
            for i in range(args.moves):
                old = status(page)["inputs"]
                handle.focus()
                t = time.perf_counter()
                page.keyboard.press("ArrowRight" if i % 2 == 0 else "ArrowLeft")
                page.wait_for_function(JS_WAIT, arg=[old, "all"], timeout=60_000,
                                       polling="raf")
                slider_ms.append((time.perf_counter() - t) * 1e3)
                settle(page)
                page.wait_for_timeout(150)
            print(f"slider → every pane: median {statistics.median(slider_ms):.0f} ms, "
                  f"p95 {p95(slider_ms):.0f} ms (n = {len(slider_ms)}; target p95 ≤ 150 ms)")
            first_s, every_s, server_s = [], [], []
            for i in range(args.edits):
                old = status(page)["inputs"]
                t = time.perf_counter()
                edit_cell(page, 1, "cs", f"{38.5 + 0.7 * i:g}")  # a new soil each time
                page.wait_for_function(JS_WAIT, arg=[old, "first"], timeout=600_000,
                                       polling=50)
                first_s.append(time.perf_counter() - t)
                page.wait_for_function(JS_WAIT, arg=[old, "all"], timeout=600_000,
                                       polling=50)
                every_s.append(time.perf_counter() - t)
                s = settle(page)
                server_s.append(s["last_compute_s"] or float("nan"))
            print(f"layer edit → first pane: median {statistics.median(first_s):.2f} s, "
                  f"p95 {p95(first_s):.2f} s")
            print(f"layer edit → every pane: median {statistics.median(every_s):.2f} s, "
                  f"p95 {p95(every_s):.2f} s (n = {len(every_s)})")
            gaps = [e - c for e, c in zip(every_s, server_s, strict=True)]
            print(f"  of which after the server's last computation: median "
                  f"{statistics.median(gaps):.2f} s, p95 {p95(gaps):.2f} s "
                  "(target ≤ 0.5 s after the soil table is ready)")
            browser.close()
    finally:
        srv.stop()
    print("load:", os.getloadavg())


if __name__ == "__main__":
    main()
