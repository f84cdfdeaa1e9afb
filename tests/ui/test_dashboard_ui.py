"""The dashboard in headless Chromium: load, live updates, edits, errors, exports, sessions.

Every test reads the plotted data back from the page (the Bokeh documents' ColumnDataSources)
instead of trusting "no crash"."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest
from serving import JS_SOURCE_DATA, screenshot_path

pytestmark = [pytest.mark.ui, pytest.mark.timeout(300)]

SNAP = ["x_prime", "u_snapshot"]


def open_app(page, server, errors=None, failed=None):
    if errors is not None:
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
    if failed is not None:
        page.on("requestfailed", lambda r: failed.append(r.url))
    page.goto(server.url, timeout=180_000)
    page.locator(".rd-headline .rd-verdict").wait_for(timeout=180_000)
    settle(page)
    page.wait_for_timeout(500)
    return page


def settle(page, timeout_s=180.0):
    """Wait until the latest inputs' result is on screen (status: idle, result = inputs)."""
    for _ in range(int(timeout_s * 5)):
        s = status(page)
        if not s["busy"] and s["result"] == s["inputs"]:
            return s
        page.wait_for_timeout(200)
    raise TimeoutError("the dashboard did not settle")


def snapshot(page):
    """The train-frame deflection plotted in the Live tab (mm)."""
    data = page.evaluate(JS_SOURCE_DATA, SNAP)
    live = [d for d in data if len(d["x_prime"]) > 2]
    assert live, "no deflection data on the page"
    return live[0]["u_snapshot"]


def headline(page):
    """The numbers behind the headline (JSON in a data attribute; SI units)."""
    return json.loads(page.locator(".rd-verdict").get_attribute("data-result"))


def status(page):
    return json.loads(page.locator(".rd-status-data").get_attribute("data-status"))


def wait_changed(page, before, timeout=30_000):
    page.wait_for_function(
        """([cols, before]) => {
             for (const doc of window.Bokeh.documents) for (const m of doc.all_models) {
               if (!m.data || !m.selected) continue;
               const d = m.data;
               if (cols.every(c => c in d) && d[cols[0]].length > 2) {
                 const u = Array.from(d[cols[1]]);
                 return u.length !== before.length || u.some((v, i) => v !== before[i]);
               }
             }
             return false; }""", arg=[SNAP, before], timeout=timeout)


def move_slider(page, presses=10, key="ArrowRight"):
    handle = page.locator(".rd-speed .noUi-handle").first
    handle.focus()
    for _ in range(presses):
        page.keyboard.press(key)


def edit_cell(page, row: int, field: str, value: str):
    cell = page.locator(f".rd-layers .tabulator-row >> nth={row}").locator(
        f'.tabulator-cell[tabulator-field="{field}"]')
    cell.click()
    editor = cell.locator("input")
    editor.fill(value)
    editor.press("Enter")


def test_page_loads_without_errors_and_screenshot(page, server, tmp_path):
    errors, failed = [], []
    open_app(page, server, errors, failed)
    page.wait_for_timeout(1500)
    assert not failed, f"failed requests: {failed}"
    assert not errors, f"console errors: {errors}"
    assert min(snapshot(page)) < 0  # a downward trough is plotted
    assert "Traceback" not in page.content()
    settle(page)
    page.wait_for_timeout(1000)
    out = screenshot_path(tmp_path)  # assets/dashboard.png only with RD_REFRESH_SCREENSHOT=1
    page.screenshot(path=str(out))
    assert out.stat().st_size > 50_000


def test_speed_slider_changes_plotted_data(page, server):
    open_app(page, server)
    before = snapshot(page)
    head0 = headline(page)
    move_slider(page, 10)
    wait_changed(page, before)
    after = snapshot(page)
    assert after != before
    handle = page.locator(".rd-speed .noUi-handle").first
    for _ in range(200):  # every key press is one throttled update: wait until they settle
        shown = float(handle.get_attribute("aria-valuenow"))
        head1 = headline(page)
        if abs(head1["speed"] * 3.6 - shown) < 0.01 and not status(page)["busy"]:
            break
        page.wait_for_timeout(100)
    page.wait_for_timeout(300)
    after = snapshot(page)
    # the server's speed is the slider's, and it moved up (a headless key press can be dropped
    # by the browser while the page re-renders, so the count of steps is not asserted)
    assert head1["speed"] * 3.6 == pytest.approx(float(handle.get_attribute("aria-valuenow")),
                                                 abs=0.01)
    assert head1["speed"] * 3.6 > head0["speed"] * 3.6 + 0.5
    # the headline peak is parabola-refined between samples: equal to the plot within 1 %
    assert head1["peak_down"] == pytest.approx(min(after) / 1e3, rel=1e-2)


def test_editing_cs_updates_wave_table_and_plots(page, server):
    open_app(page, server)
    table = page.locator(".rd-wave-speeds")
    assert "41.0" in table.text_content()
    before = snapshot(page)
    edit_cell(page, 1, "cs", "47")
    shown = page.locator(".rd-wave-speeds").get_by_text("47.0").first
    try:
        shown.wait_for(timeout=15_000)
    except Exception:  # a click that landed while the table re-rendered: edit once more
        edit_cell(page, 1, "cs", "47")
        shown.wait_for(timeout=15_000)
    wait_changed(page, before, timeout=90_000)


def test_invalid_value_shows_message_and_keeps_plots(page, server):
    open_app(page, server)
    before = snapshot(page)
    edit_cell(page, 2, "cs", "-5")
    for _attempt in range(2):  # a click that landed while the table re-rendered: edit again
        for _ in range(75):
            if "site" in status(page)["errors"]:
                break
            page.wait_for_timeout(200)
        else:
            edit_cell(page, 2, "cs", "-5")
            continue
        break
    assert status(page)["errors"]["site"].startswith("Layer 3, c_S")
    msg = page.locator(".rd-site-error").get_by_text("Layer 3, c_S")
    msg.wait_for(timeout=30_000)
    page.wait_for_timeout(1000)
    assert snapshot(page) == before
    assert not page.locator(".rd-compute-error").get_by_text("failed").is_visible()


def _download(page, css: str) -> Path:
    with page.expect_download(timeout=30_000) as info:
        page.locator(f".{css} button, .{css} a").first.click()
    return Path(info.value.path())


def test_csv_and_scenario_downloads(page, server):
    open_app(page, server)
    page.wait_for_timeout(500)
    snap = _download(page, "rd-dl-snapshot").read_text()
    header, *rows = snap.strip().splitlines()
    assert header == "x_prime_m,displacement_mm,displacement_m"   # plotted units, then SI
    mm = [float(r.split(",")[1]) for r in rows]
    si = [float(r.split(",")[2]) for r in rows]
    assert len(rows) > 100 and min(mm) < 0
    assert min(mm) == pytest.approx(min(snapshot(page)), rel=1e-3)
    assert min(si) * 1e3 == pytest.approx(min(mm), rel=1e-9)
    sweep = _download(page, "rd-dl-speed_sweep").read_text().splitlines()
    assert sweep[0].split(",")[:2] == ["speed_kmh", "peak_up_mm"] and len(sweep) > 10
    toml = tomllib.loads(_download(page, "rd-dl-toml").read_text())
    assert toml["site"]["preset"] == "ledsgaard"
    assert toml["speeds_kmh"][0] == 185.0                  # the typed km/h, exactly
    assert toml["track"]["EI"] == 80e6


def test_scenario_upload_restores_state(page, server, tmp_path):
    from rail_dyn import scenario
    from rail_dyn.dashboard.state import DashboardState

    st = DashboardState(speed_kmh=100.0)
    st.site.preset = "homogeneous_clay"
    st.train.kind = "X2000 bogies"
    path = tmp_path / "lesson.toml"
    path.write_text(scenario.dumps(st.to_scenario()))
    open_app(page, server)
    page.locator(".rd-up-toml input[type=file]").set_input_files(str(path))
    page.locator(".rd-headline .rd-num").get_by_text("100 km/h").wait_for(timeout=120_000)
    downloaded = scenario.loads(_download(page, "rd-dl-toml").read_text())
    assert downloaded == scenario.loads(path.read_text())


def test_two_sessions_are_independent_and_share_the_soil_table(browser, server):
    ctx1, ctx2 = browser.new_context(), browser.new_context()
    p1 = open_app(ctx1.new_page(), server)
    s1 = status(p1)
    p2 = open_app(ctx2.new_page(), server)
    p2.wait_for_timeout(1000)
    s2 = status(p2)
    # the second session on the same site computed nothing new: all cache hits
    assert s2["cache"]["computations"] == s1["cache"]["computations"]
    assert s2["cache"]["hits"] > s1["cache"]["hits"]
    b1, b2 = snapshot(p1), snapshot(p2)
    assert b1 == b2
    move_slider(p1, 15)
    wait_changed(p1, b1)
    p2.wait_for_timeout(1500)
    assert snapshot(p2) == b2
    ctx1.close()
    ctx2.close()


@pytest.mark.timeout(1200)  # a hang guard: 21 page loads took > 300 s on a loaded machine
def test_memory_returns_after_20_sessions(browser, server):
    """Open and close 20 sessions; the server's RSS must come back within 100 MB of its
    level after the first session (measured: +28…30 MB)."""
    ctx = browser.new_context()
    open_app(ctx.new_page(), server)
    ctx.close()
    server_page_wait = browser.new_context()
    p = server_page_wait.new_page()
    p.wait_for_timeout(3000)
    base = server.rss_mb()
    for _ in range(4):
        ctxs = [browser.new_context() for _ in range(5)]
        for c in ctxs:
            open_app(c.new_page(), server)
        for c in ctxs:
            c.close()
    p.wait_for_timeout(6000)  # unused-session-lifetime 2 s, checked every 0.5 s
    end = server.rss_mb()
    server_page_wait.close()
    print(f"\nserver RSS: {base:.0f} MB before, {end:.0f} MB after 20 sessions "
          f"(+{end - base:.0f} MB)")
    assert end - base < 100.0


JS_ALL_VIEWS = """const allViews = () => { const out = [], seen = new Set();
  const visit = (v) => { if (!v || seen.has(v)) return; seen.add(v); out.push(v);
    for (const c of (v.child_views || [])) visit(c);
    if (v.renderer_views) for (const c of v.renderer_views.values()) visit(c);
    if (v._child_views) for (const c of v._child_views.values()) visit(c); };
  for (const r of Object.values(Bokeh.index)) visit(r);
  return out; };"""
"""JavaScript defining ``allViews()``: every BokehJS view of the page (layouts, plots and their
renderers), parents before children; the page scripts below start with it."""

JS_PLOT_GEOMETRY = """(titleStart) => { """ + JS_ALL_VIEWS + """
  const plot = allViews().find(v => typeof v._actual_paint === 'function' && v.model.title
      && String(v.model.title.text).startsWith(titleStart));
  if (plot === undefined) return null;
  const sheets = [];  // every renderer's position sheet: its width against its box's width
  for (const rv of plot.renderer_views.values()) {
    if (!rv.position || !rv.bbox || !rv.bbox.is_valid) continue;
    const m = /width:\\s*([\\d.]+)px/.exec(rv.position.css);
    if (m) sheets.push([Number(m[1]), rv.bbox.width]);
  }
  return {width: plot.bbox.width, sheets: sheets};
}"""


def test_stylesheet_guard_is_installed_and_plots_follow_a_resize(page, server):
    """rail_dyn.dashboard.bokeh_fixes: BokehJS no longer rewrites a renderer's unchanged
    position sheet at every paint; a changed box is still written (each renderer's sheet
    holds its box's width after the window narrows)."""
    open_app(page, server)
    assert page.evaluate("() => window.__rd_same_stylesheet_guard") is True
    before = page.evaluate(JS_PLOT_GEOMETRY, "Deflection")
    assert before is not None and len(before["sheets"]) >= 4
    assert all(css == pytest.approx(box) for css, box in before["sheets"])
    page.set_viewport_size({"width": 1100, "height": 1000})
    page.wait_for_function(f"""() => {{ const g = ({JS_PLOT_GEOMETRY})('Deflection');
        return g !== null && g.width < {before['width']} - 50; }}""", timeout=30_000)
    page.wait_for_timeout(500)
    after = page.evaluate(JS_PLOT_GEOMETRY, "Deflection")
    assert after["width"] < before["width"] - 50
    assert all(css == pytest.approx(box) for css, box in after["sheets"])
    # the sheets of the renderers that span the plot's width moved with it
    assert max(c for c, _ in after["sheets"]) < max(c for c, _ in before["sheets"]) - 50


JS_LEGENDS = """() => { """ + JS_ALL_VIEWS + """ const out = [];
  for (const v of allViews()) {
    if (v.model && v.model.type === 'Legend' && Array.isArray(v.entries)) {
      const want = [];
      for (const item of v.model.items)
        for (const label of item.get_labels_list_from_label_prop())
          want.push([String(label), item.visible]);
      const shown = v.entries.map(e => [e.label_el.textContent, !e.el.classList.contains(
        Array.from(e.el.classList).find(c => c.includes('hidden')) || '-none-')]);
      const attached = v.entries.every(e => e.el.parentNode === v.grid_el)
        && v.grid_el.children.length === v.entries.length;
      const painted = v.entries.filter(e => e.item.visible).every(e => {
        const c = e.glyph.canvas, ctx = c.getContext('2d');
        if (!c.width || !c.height) return false;
        const px = ctx.getImageData(0, 0, c.width, c.height).data;
        for (let i = 3; i < px.length; i += 4) if (px[i] > 0) return true;
        return false; });
      out.push({plot: (v.plot_view.model.title && v.plot_view.model.title.text) || '',
                want, shown, attached, painted}); } }
  return out; }"""
"""Every legend of the page: its model's labels and visibility (``want``), what its DOM shows
(``shown``), whether the shown items are the ones in its grid and whether every visible item's
glyph icon has been painted."""


def test_legends_rebuilt_once_per_task_end_on_the_last_state(page, server):
    """rail_dyn.dashboard.bokeh_fixes: a legend's repeated rebuilds within one message are
    replaced by one at its end. After layer edits that change the DAF, peaks and dispersion
    data and the wave-speed labels in one message, every legend shows its model's last labels
    and visibility, in its grid, with its glyph icons painted."""
    open_app(page, server)
    assert page.evaluate("() => window.__rd_legend_items_coalesced") is True
    before = {lg["plot"]: lg["want"] for lg in page.evaluate(JS_LEGENDS)}
    for value in ("47", "39"):
        inputs = status(page)["inputs"]
        edit_cell(page, 1, "cs", value)
        for _ in range(150):  # the edit's snapshot submitted (then its result on screen)
            if status(page)["inputs"] != inputs:
                break
            page.wait_for_timeout(200)
        settle(page)
    page.wait_for_timeout(500)
    legends = page.evaluate(JS_LEGENDS)
    names = {lg["plot"] for lg in legends}
    assert {n for n in names if n.startswith(("Dynamic", "Peak", "Dispersion"))} and len(
        legends) >= 3, names
    for lg in legends:
        assert lg["shown"] == lg["want"], lg["plot"]
        assert lg["attached"] and lg["painted"], lg["plot"]
    after = {lg["plot"]: lg["want"] for lg in legends}
    # the edits changed a legend (the wave-speed guides carry the softest layer's value)
    assert any(after[k] != before.get(k) for k in after), after


JS_RELABEL_IN_ONE_TASK = """async () => { """ + JS_ALL_VIEWS + """
  const legend = allViews().find(v => v.model && v.model.type === 'Legend'
      && Array.isArray(v.entries) && v.entries.length > 0 && v.model.items[0].visible);
  if (legend === undefined) return null;
  let builds = 0; const counted = legend.has_item_background;  // called once per item and build
  legend.has_item_background = function (i, row, col) {
    if (i === 0) builds++; return counted.call(this, i, row, col); };
  const item = legend.model.items[0];
  for (const text of ['rd-test A', 'rd-test B', 'rd-test C']) item.label = {value: text};
  const sync = legend.entries[0].label_el.textContent;
  await new Promise((resolve) => requestAnimationFrame(() => setTimeout(resolve, 0)));
  return {sync, after: legend.entries[0].label_el.textContent, builds,
          attached: legend.entries[0].el.parentNode === legend.grid_el}; }"""
"""Relabel a legend's first item three times in one task; its label right after (the first
rebuild's) and after the next frame, and how many rebuilds it took."""


def test_a_legend_relabelled_three_times_in_one_task_is_built_twice_and_shows_the_last(
        page, server):
    """The legend fix's contract: the first rebuild of a task at once, every repeat replaced
    by one rebuild at the task's end, which shows the last label (BokehJS alone: three
    rebuilds, one per change)."""
    open_app(page, server)
    out = page.evaluate(JS_RELABEL_IN_ONE_TASK)
    assert out is not None
    assert out == {"sync": "rd-test A", "after": "rd-test C", "builds": 2, "attached": True}
