"""Dashboard latency: slider release → updated plot in the browser, and server-side update time.

Serves the real app.py (``panel serve``, 4 threads) and drives it with headless Chromium. For
each of 20 speed changes (one key press on the speed slider = one throttled release) it measures

- browser latency: key press → the train-frame deflection data in the page's Bokeh document has
  changed (wall clock, includes the websocket round trip and BokehJS applying the patch);
- server time: the session's own measurement of the update (solver with the soil table cached
  + pushing the new arrays into the plots), read from the status pane.

Targets (issue 6): server ≤ 50 ms, browser ≤ 300 ms. Prints median and p95.
Run: ``.venv/bin/python benchmarks/bench_dashboard.py``.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from playwright.sync_api import sync_playwright  # noqa: E402

from rail_dyn.dashboard.serving import CHROMIUM, CHROMIUM_ARGS, JS_SOURCE_DATA, Server  # noqa: E402

N_MOVES = 20
COLS = ["x_prime", "u_snapshot"]

JS_CHANGED = """([cols, before]) => {
  for (const doc of window.Bokeh.documents) for (const m of doc.all_models) {
    if (!m.data || !m.selected) continue;
    const d = m.data;
    if (cols.every(c => c in d) && d[cols[0]].length > 2) {
      const u = d[cols[1]];
      if (u.length !== before.length) return true;
      for (let i = 0; i < u.length; i++) if (u[i] !== before[i]) return true;
      return false;
    }
  }
  return false; }"""


def _p95(xs):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(0.95 * (len(xs) - 1))))]


def _snapshot(page):
    return [d for d in page.evaluate(JS_SOURCE_DATA, COLS) if len(d[COLS[0]]) > 2][0][COLS[1]]


def _status(page):
    return json.loads(page.locator(".rd-status-json").text_content())


def main() -> None:
    srv = Server("--warm")
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1500, "height": 1100})
            t0 = time.perf_counter()
            page.goto(srv.url)
            page.locator(".rd-headline").get_by_text("peak up").wait_for(timeout=180_000)
            print(f"first page with plots: {time.perf_counter() - t0:.1f} s (cache warmed at "
                  "server start)")
            while _status(page)["busy"]:
                page.wait_for_timeout(200)
            handle = page.locator(".rd-speed .noUi-handle").first
            handle.focus()
            browser_ms, server_ms, event_ms = [], [], []
            inbound_ms, outbound_ms = [], []
            for i in range(N_MOVES):
                before = _snapshot(page)
                updates = _status(page)["updates"]
                key = "ArrowRight" if i % 2 == 0 else "ArrowLeft"
                t = time.perf_counter()
                t_wall = time.time()
                page.keyboard.press(key if i < 10 else "PageUp" if i % 2 else "PageDown")
                page.wait_for_function(JS_CHANGED, arg=[COLS, before], timeout=30_000,
                                       polling="raf")
                browser_ms.append((time.perf_counter() - t) * 1e3)
                for _ in range(100):
                    st = _status(page)
                    if st["updates"] > updates:
                        break
                    page.wait_for_timeout(20)
                server_ms.append(st["last_server_ms"])
                inbound_ms.append((st["last_event_wall"] - t_wall) * 1e3)
                outbound_ms.append(browser_ms[-1] - (st["last_push_wall"] - t_wall) * 1e3)
                event_ms.append(st["last_event_ms"])
                page.wait_for_timeout(150)
            browser.close()
    finally:
        srv.stop()
    print(f"speed changes: {N_MOVES}")
    print(f"server-side update (solver + plot update): median {statistics.median(server_ms):.1f} "
          f"ms, p95 {_p95(server_ms):.1f} ms   (target <= 50 ms)")
    print(f"server, speed event -> plots updated:        median {statistics.median(event_ms):.1f} "
          f"ms, p95 {_p95(event_ms):.1f} ms")
    print(f"key press -> speed event on the server:      median "
          f"{statistics.median(inbound_ms):.1f} ms, p95 {_p95(inbound_ms):.1f} ms")
    print(f"plots pushed -> data changed in the page:   median "
          f"{statistics.median(outbound_ms):.1f} ms, p95 {_p95(outbound_ms):.1f} ms")
    print(f"browser slider-to-plot latency:             median "
          f"{statistics.median(browser_ms):.1f} ms, p95 {_p95(browser_ms):.1f} ms   "
          "(target <= 300 ms)")


if __name__ == "__main__":
    main()
