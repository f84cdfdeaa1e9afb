"""Dashboard latency in the browser (a benchmark, not a test): prints issue 9's figures with
their targets.

Serves the real app.py (``panel serve``, the default site's cache filled by the browser tests'
setup script) and drives it with Debian's headless Chromium:

- slider → every pane: one key press on the speed slider (one throttled release) → every
  result pane of the page carries the new inputs' fingerprint and is "current" (``.rd-fp``
  tags). Target: p95 ≤ 150 ms.
- layer edit: a new c_S of layer 2 (a soil never seen, so its soil table is built) →
  the soil table ready (server: from the submission of the edit until the moving result, which
  builds the table, is computed; status pane ``table_ready_s``), → the first pane showing the
  new inputs (a first result, when the dispersion map is still being computed once the
  critical speed and its refined sweep are known), → every pane current with the complete
  result (dispersion map too). Target: every pane
  within 0.5 s of the soil table being ready ("every pane − table ready"; measured from the
  Enter that commits the edit, so it includes the edit's trip to the server: conservative).

"Every pane current" is detected in the page at the DOM change of a freshness tag (a
``MutationObserver``, :data:`JS_WATCH`) and counted to the paint of the next animation frame
(BokehJS paints the plots there), on the page's clock from the action; until session 14
a DOM walk every 50 ms (and every frame for the slider) detected it up to 50 ms late and cost
the page ~8 ms per walk. ``--root DIR`` serves another checkout's app.py with this detection
(same-window comparisons; run with ``PYTHONPATH=DIR``).

Beside each figure: the CPU seconds the server process spent per action (``/proc``), its
session thread's share (the event loop: widget events, publications, messages) and the
load average, since the machine is shared. A slider move's server split starts before the
submission: when the slider's ``value`` and release (``value_throttled``) events reached the
server (negative ms; the status card's ``split_s``), then the worker, the computation, the
publication on the session thread and every view rendered. Run:
``PYTHONPATH=$PWD .venv/bin/python benchmarks/bench_dashboard.py [--moves 20] [--edits 5]
[--root DIR]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "ui"))

import serving  # noqa: E402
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
"""For ``page.wait_for_function`` (the profiling scripts): the first pane shows other inputs
than ``old`` (``mode`` 'first'), or every pane shows the same new inputs and is current."""

JS_WATCH = """([old]) => { window.__rd_watch = new Promise((resolve) => {
  const t = {first: null, tags: null, all: null, via: null};
  const observers = [], seen = new Set();
  const observe = (root) => { if (seen.has(root)) return; seen.add(root);
    const o = new MutationObserver(onMutations);
    o.observe(root, {subtree: true, childList: true, attributes: true, characterData: true});
    observers.push(o); };
  // the tags: a walk of the document and every shadow root (the first check, and after a
  // new view appeared), else only the roots that held tags at the last walk (a pane's text
  // replaces its tag element, never its shadow root): the walk costs the page ~3 ms on
  // every tag change, before the frame it measures
  let roots = null, walkAgain = true;
  const tags = () => {
    if (!walkAgain && roots !== null
        && roots.every(r => r === document || (r.host && r.host.isConnected))) {
      const out = []; roots.forEach(r => r.querySelectorAll('.rd-fp').forEach(e => out.push(e)));
      return out; }
    const out = [];
    const walk = (root) => root.querySelectorAll('*').forEach(el => {
      if (el.classList && el.classList.contains('rd-fp')) out.push(el);
      if (el.shadowRoot) { observe(el.shadowRoot); walk(el.shadowRoot); } });
    walk(document); walkAgain = false;
    roots = Array.from(new Set(out.map(e => e.getRootNode())));
    return out; };
  const newView = (n) => n.nodeType === 1 && (n.shadowRoot !== null
      || Array.from(n.querySelectorAll('*')).some(e => e.shadowRoot !== null));
  let timer = null;
  const check = (via) => { const now = performance.now(); const out = tags();
    if (out.length === 0 || t.tags !== null) return;
    const fresh = out.filter(e => e.dataset.fp !== old && e.dataset.fp !== '');
    if (fresh.length && t.first === null) t.first = now;
    const fp = fresh.length ? fresh[0].dataset.fp : null;
    if (fresh.length === out.length && out.every(e => e.dataset.fp === fp
                                                 && e.dataset.state === 'current')) {
      t.tags = now; t.via = via; observers.forEach(o => o.disconnect());
      clearInterval(timer);
      // the tags change as BokehJS applies the message; its plots paint in the next
      // animation frame: the wait ends after that frame is painted (rAF, then a task)
      requestAnimationFrame(() => setTimeout(() => { t.all = performance.now(); resolve(t); },
                                             0)); } };
  const touchesTag = (el) => el && el.nodeType === 1 && (el.classList.contains('rd-fp')
      || el.querySelector('.rd-fp') !== null);
  function onMutations(records) {  // only a change of a freshness tag can end the wait
    if (records.some(r => Array.from(r.addedNodes).some(newView))) {
      walkAgain = true; check('mutation'); return; }  // (a new view: its tags may be new)
    if (records.some(r => touchesTag(r.target) || Array.from(r.addedNodes).some(touchesTag)))
      check('mutation'); }
  observe(document); check('start');
  timer = setInterval(() => { walkAgain = true; check('poll'); }, 500); });
  // (a fallback: a root not observed; it walks the whole page)
  return true; }"""
"""Install a watch, before the action, for the moment (the page's clock, ms) the first pane shows
other inputs than ``old`` and every pane is current (JS_WAIT's two conditions), checked at each
DOM change of a freshness tag (a ``MutationObserver`` on the document and every shadow root)
instead of a DOM walk every 50 ms: the same event, without the poll's granularity (up to 50 ms
late) and its cost on the page's main thread (~8 ms per walk, measured); a check reads only
the shadow roots that held the tags at the last walk unless a new view appeared (a walk of the
page cost ~3 ms per tag change, about 6 ms of a move's page time). ``await`` it with
``JS_WATCH_RESULT``: ``{first, tags, all, via}``: ``tags`` when every tag said current (BokehJS
changes them as it applies the message), ``all`` once the next animation frame — in which
BokehJS paints the plots of that message — has been painted (a task queued from
``requestAnimationFrame``): the figures count to ``all``, the pixels on screen, not to the tags
(``via``: 'mutation', or 'start'/'poll' when the state was found by a check at the watch's
start or by the 500 ms fallback poll)."""

JS_WATCH_RESULT = "() => window.__rd_watch"


JS_RECORD_MESSAGES = """(() => { window.__rd_msgs = []; const WS = window.WebSocket;
  window.WebSocket = function(...args) { const ws = new WS(...args);
    ws.addEventListener('message', () => window.__rd_msgs.push(performance.now()));
    return ws; };
  window.WebSocket.prototype = WS.prototype; Object.assign(window.WebSocket, WS); })();"""
"""Init script: the page's clock at every websocket frame the page receives (the browser's
split of a move: server trip until the last frame, then the page until every pane shows)."""


def p95(xs: list[float]) -> float:
    """95th percentile (nearest rank)."""
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(0.95 * (len(xs) - 1))))]


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` and its threads (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def session_thread_cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of the main thread of process ``pid`` (its task ``pid``): the
    served app's event loop, where the session's widget events, the publications (every
    view's update) and the messages to the page are processed."""
    fields = Path(f"/proc/{pid}/task/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def load() -> str:
    """The 1-minute load average, for the figures."""
    return f"load {os.getloadavg()[0]:.1f}"


def stats(xs: list[float], unit: str = "s", scale: float = 1.0, digits: int = 2) -> str:
    """'median X, p95 Y' of ``xs`` ('–' without any, e.g. ``--edits 0``)."""
    if not xs:
        return "–"
    return (f"median {statistics.median(xs) * scale:.{digits}f} {unit}, "
            f"p95 {p95(xs) * scale:.{digits}f} {unit}")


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


def edit_cell(page, row: int, field: str, value: str) -> float:  # noqa: ANN001
    """Type ``value`` into a cell of the layer table (a click that lands while the table
    re-renders opens no editor: retried, as in the consistency test); returns the
    ``time.perf_counter()`` just before the key press that commits the edit (Enter), so that a
    retried click's wait for the editor (3 s) is not counted as the dashboard's time. The page
    keeps its own clock at that Enter (``window.__rd_enter``) and records the websocket frames
    from it on (the browser's split of an edit)."""
    for _ in range(5):
        cell = page.locator(f".rd-layers .tabulator-row >> nth={row}").locator(
            f'.tabulator-cell[tabulator-field="{field}"]')
        cell.click()
        editor = cell.locator("input")
        try:
            editor.fill(value, timeout=3000)
            page.evaluate("() => { window.__rd_msgs = []; "
                          "window.__rd_enter = performance.now(); }")
            t_enter = time.perf_counter()
            editor.press("Enter")
        except Exception:  # noqa: BLE001 - Playwright's timeout: click again
            continue
        try:
            if float(cell.text_content().strip()) == float(value):  # shown rounded: "41"
                return t_enter
        except ValueError:
            continue
    raise RuntimeError(f"could not edit row {row} {field}: the cell shows "
                       f"{cell.text_content()!r}, wanted {value!r}")


def main() -> None:
    """Run the benchmark and print the figures."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--moves", type=int, default=20)
    ap.add_argument("--edits", type=int, default=5)
    ap.add_argument("--root", type=Path, default=None,
                    help="serve the app.py of another checkout (same-window comparisons with "
                         "this benchmark's detection; run with PYTHONPATH set to it too)")
    ap.add_argument("--rows", type=Path, default=None,
                    help="also write every slider move's figures (ms) to this CSV, and every "
                         "layer edit's to FILE-edits.csv: the tail of the distribution, "
                         "action by action")
    args = ap.parse_args()
    print("load:", os.getloadavg(), "cores:", os.cpu_count())
    root = (args.root or ROOT).resolve()
    print("serving:", root / "app.py")
    serving.ROOT = root  # (Server runs panel serve in its ROOT)
    srv = Server("--setup", str(root / WARM_SETUP.relative_to(ROOT)), app=root / "app.py",
                 timeout=600.0)
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1500, "height": 1100})
            page.add_init_script(JS_RECORD_MESSAGES)
            t0 = time.perf_counter()
            page.goto(srv.url, timeout=300_000)
            page.locator(".rd-verdict").wait_for(timeout=300_000)
            settle(page)
            print(f"first page with every pane: {time.perf_counter() - t0:.1f} s")
            handle = page.locator(".rd-speed .noUi-handle").first
            pid = srv.proc.pid
            slider_s, slider_cpu, slider_srv, loads = [], [], [], []
            slider_main: list[float] = []  # session thread CPU-s per move
            split_keys = ("slider_value", "slider_release", "worker_start", "moving_done",
                          "computed", "publication_start", "served")
            slider_split: dict[str, list[float]] = {k: [] for k in split_keys}
            last_msg, after_msg, n_msgs = [], [], []
            paint_gap: list[float] = []  # every tag current → that frame painted (s)
            slider_tags: list[float] = []  # key press → every tag current (s), before the paint
            vias: list[str] = []
            for i in range(args.moves):
                old = status(page)["inputs"]
                handle.focus()
                c = cpu_seconds(pid)
                c_main = session_thread_cpu_seconds(pid)
                page.evaluate(JS_WATCH, [old])
                t_page = page.evaluate("() => { window.__rd_msgs = []; "
                                       "return performance.now(); }")
                page.keyboard.press("ArrowRight" if i % 2 == 0 else "ArrowLeft")
                watch = page.evaluate(JS_WATCH_RESULT)
                vias.append(watch["via"])
                t_done = float(watch["all"])
                paint_gap.append((t_done - float(watch["tags"])) / 1e3)
                slider_s.append((t_done - t_page) / 1e3)
                slider_tags.append((float(watch["tags"]) - t_page) / 1e3)
                msgs = [m for m in page.evaluate("() => window.__rd_msgs") if m <= t_done]
                n_msgs.append(len(msgs))
                if msgs:
                    last_msg.append((msgs[-1] - t_page) / 1e3)
                    after_msg.append((t_done - msgs[-1]) / 1e3)
                settle(page)
                slider_cpu.append(cpu_seconds(pid) - c)
                slider_main.append(session_thread_cpu_seconds(pid) - c_main)
                s = status(page)
                slider_srv.append(s["served_s"] or float("nan"))
                for k in split_keys:
                    v = s.get("split_s", {}).get(k)
                    slider_split[k].append(float("nan") if v is None else v)
                loads.append(os.getloadavg()[0])
                page.wait_for_timeout(150)
            first_s, every_s, table_s, crit_s, map_s, edit_cpu = [], [], [], [], [], []
            computed_s, served_s, pub_s = [], [], []
            edit_main: list[float] = []  # session thread CPU-s per edit
            edit_first_msg, edit_last_msg, edit_after_msg, edit_msgs = [], [], [], []
            edit_paint_gap: list[float] = []
            every_tags: list[float] = []  # Enter → every tag current (s), before the paint
            for i in range(args.edits):
                old = status(page)["inputs"]
                c = cpu_seconds(pid)
                c_main = session_thread_cpu_seconds(pid)
                # a new soil each time (the offset: one never built by an earlier run); the
                # clock starts at the Enter that commits the edit
                page.evaluate(JS_WATCH, [old])
                edit_cell(page, 1, "cs", f"{38.5 + 0.7 * i + 0.1 * (os.getpid() % 7):.1f}")
                watch = page.evaluate(JS_WATCH_RESULT)
                vias.append(watch["via"])
                t_done = float(watch["all"])
                edit_paint_gap.append((t_done - float(watch["tags"])) / 1e3)
                t_enter = float(page.evaluate("() => window.__rd_enter"))
                every_tags.append((float(watch["tags"]) - t_enter) / 1e3)
                first_s.append((float(watch["first"]) - t_enter) / 1e3)
                every_s.append((t_done - t_enter) / 1e3)
                msgs = [m for m in page.evaluate("() => window.__rd_msgs") if m <= t_done]
                edit_msgs.append(len(msgs))
                if msgs:
                    edit_first_msg.append((msgs[0] - t_enter) / 1e3)
                    edit_last_msg.append((msgs[-1] - t_enter) / 1e3)
                    edit_after_msg.append((t_done - msgs[-1]) / 1e3)
                s = settle(page)
                edit_cpu.append(cpu_seconds(pid) - c)
                edit_main.append(session_thread_cpu_seconds(pid) - c_main)
                loads.append(os.getloadavg()[0])
                table_s.append(s["table_ready_s"] if s["table_ready_s"] is not None
                               else float("nan"))
                computed_s.append(s.get("computed_s") or float("nan"))
                served_s.append(s["served_s"] or float("nan"))
                crit_s.append(s["products_s"].get("critical", float("nan")))
                map_s.append(s["products_s"].get("dispersion", float("nan")))
                pub_s.append(s.get("split_s", {}).get("publication_start") or float("nan"))
            if args.rows is not None:
                with open(args.rows, "w") as fh:
                    fh.write("painted,tags,last_frame,frames,server,slider_value,release,"
                             "served,session_cpu\n")
                    for i in range(len(slider_s)):
                        vals = [slider_s[i], slider_tags[i],
                                last_msg[i] if i < len(last_msg) else float("nan"),
                                n_msgs[i] / 1e3, slider_srv[i], slider_split["slider_value"][i],
                                slider_split["slider_release"][i], slider_split["served"][i],
                                slider_main[i]]
                        fh.write(",".join(f"{1e3 * v:.1f}" for v in vals) + "\n")
                edits_csv = args.rows.with_name(f"{args.rows.stem}-edits{args.rows.suffix}")
                with open(edits_csv, "w") as fh:
                    # ms from the Enter (server figures: from the submission)
                    fh.write("every_minus_table,painted,tags,first,table,critical,map,computed,"
                             "publication_start,served,first_frame,last_frame,frames,"
                             "session_cpu\n")
                    for i in range(len(every_s)):
                        vals = [every_s[i] - table_s[i], every_s[i], every_tags[i], first_s[i],
                                table_s[i], crit_s[i], map_s[i], computed_s[i], pub_s[i],
                                served_s[i],
                                edit_first_msg[i] if i < len(edit_first_msg) else float("nan"),
                                edit_last_msg[i] if i < len(edit_last_msg) else float("nan"),
                                edit_msgs[i] / 1e3, edit_main[i]]
                        fh.write(",".join(f"{1e3 * v:.1f}" for v in vals) + "\n")
            gaps = [e - r for e, r in zip(every_s, table_s, strict=True)]
            print(f"\nissue 9 figures ({len(slider_s)} slider moves, {len(every_s)} layer edits; "
                  f"load {min(loads):.1f}–{max(loads):.1f} during the runs)")
            print(f"slider → every pane painted: {stats(slider_s, 'ms', 1e3, 0)}   "
                  f"(target p95 ≤ 150 ms); server {statistics.median(slider_cpu):.2f} CPU-s "
                  "per move")
            print(f"  of which on the server (submission → every view rendered): "
                  f"{stats(slider_srv, 'ms', 1e3, 0)}; the rest is the page (events, Bokeh "
                  "rendering in Chromium) and the release's trip to the server")
            print("  server split, median ms after the submission (slider value / release: "
                  "the slider's events reached the server, before it): " + "; ".join(
                      f"{k.replace('_', ' ')} {1e3 * statistics.median(v):.0f}"
                      for k, v in slider_split.items()))
            print(f"  in the browser (its clock from the key press): last websocket frame "
                  f"{stats(last_msg, 'ms', 1e3, 0)}; last frame → every pane current "
                  f"{stats(after_msg, 'ms', 1e3, 0)}; frames per move "
                  f"{statistics.median(n_msgs) if n_msgs else math.nan:.0f}")
            print(f"layer edit → soil table ready (server): {stats(table_s)}")
            print(f"layer edit → first pane:  {stats(first_s)}")
            print(f"layer edit → every pane painted:  {stats(every_s)}; server "
                  f"{statistics.median(edit_cpu) if edit_cpu else math.nan:.1f} CPU-s per edit")
            print(f"  every pane − soil table ready: {stats(gaps)}   (target ≤ 0.5 s)")
            tag_gaps = [e - r for e, r in zip(every_tags, table_s, strict=True)]
            print(f"  counted to the tags' DOM change instead of the paint (the event of the "
                  f"figures before session 14): every pane − soil table ready "
                  f"{stats(tag_gaps)}; slider → every pane {stats(slider_tags, 'ms', 1e3, 0)}")
            print(f"  server CPU per edit: whole process {stats(edit_cpu, 'CPU-s')}; of it the "
                  f"session thread (event loop: the table's edit event, the marks, the "
                  f"publication, the messages) {stats(edit_main, 'CPU-s', digits=3)}; per "
                  f"slider move: session thread {stats(slider_main, 'CPU-s', digits=3)}")
            print(f"  of which (server wall): critical-speed estimates {stats(crit_s)}; "
                  f"dispersion map {stats(map_s)} (computed beside them)")
            engine = [c - r for c, r in zip(computed_s, table_s, strict=True)]
            publication = [v - c for v, c in zip(served_s, computed_s, strict=True)]
            page_side = [e - v for e, v in zip(every_s, served_s, strict=True)]
            print(f"  split: engine after the table (complete result computed − table ready) "
                  f"{stats(engine)}; publication (every view rendered on the server − "
                  f"computed: queue and views) {stats(publication)}; page (every pane in the "
                  f"browser − served: the edit's trip to the server, the message, Bokeh "
                  f"rendering) {stats(page_side)}")
            print(f"  in the browser (its clock from the Enter): first websocket frame "
                  f"{stats(edit_first_msg)}; last frame {stats(edit_last_msg)}; last frame → "
                  f"every pane current {stats(edit_after_msg)}; "
                  f"frames per edit "
                  f"{statistics.median(edit_msgs) if edit_msgs else math.nan:.0f}")
            print(f"  detection (JS_WATCH): {vias.count('mutation')} of {len(vias)} actions at "
                  f"the DOM change of a tag; others: {sorted(set(vias) - {'mutation'})}; every "
                  f"tag current → that frame painted: moves {stats(paint_gap, 'ms', 1e3, 0)}, "
                  f"edits {stats(edit_paint_gap, 'ms', 1e3, 0)}")
            heap = status(page).get("heap")
            if heap:  # the served app's idle garbage collections (rail_dyn.dashboard.heap)
                print(f"  garbage collector at idle: {heap['passes']} passes and "
                      f"{heap['reclaims']} reclaims, the longest {heap['max_ms']} ms")
            browser.close()
    finally:
        srv.stop()
    print("load:", os.getloadavg())


if __name__ == "__main__":
    main()
