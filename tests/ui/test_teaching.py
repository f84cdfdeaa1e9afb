"""Teaching and measurement tools in headless Chromium, asserting what a user sees.

- Pin: the pinned overlay is on the plot, equals the data shown when it was pinned and carries
  that snapshot's fingerprint — and stays when the inputs (and the live fingerprint) change.
- Lessons: a step changes the inputs on screen (the typed speed, the plotted fingerprint), and
  the clay lesson shows no Ledsgaard measurement markers.
- Presenter mode hides the sidebar and shows the large speed slider.
- The screenshot of the README is made here, from the served app: into the test's temporary
  directory, and into assets/dashboard.png only when ``RD_REFRESH_SCREENSHOT=1`` asks for it
  (a test run leaves the tree clean).
"""

from __future__ import annotations

import numpy as np
import pytest
from serving import JS_SOURCE_DATA, screenshot_path

pytestmark = [pytest.mark.ui, pytest.mark.timeout(400)]

SNAP = ["x_prime", "u_snapshot"]
PINNED = ["x_prime", "u_pinned"]


def poll(page, predicate, timeout_s: float = 240.0, what: str = "condition"):
    """Poll ``predicate()`` (Playwright locators pierce Panel's shadow DOM; page JS does not)."""
    for _ in range(int(timeout_s * 5)):
        value = predicate()
        if value:
            return value
        page.wait_for_timeout(200)
    raise AssertionError(f"{what} not reached in {timeout_s} s")


def settled(page, timeout_s: float = 240.0) -> str:
    """Wait until the Live snapshot pane shows the inputs on screen; return that fingerprint."""
    tag = page.locator(".rd-fp[data-pane='snapshot']").first
    poll(page, lambda: tag.count() and tag.get_attribute("data-state") == "current",
         timeout_s, "snapshot pane current")
    page.wait_for_timeout(300)
    return pane_fp(page, "snapshot")


def typed_speed_is(page, value: float) -> bool:
    box = page.locator(".rd-speed-typed input").first
    try:
        return float(box.input_value()) == value
    except ValueError:
        return False


def pane_fp(page, pane: str) -> str:
    return page.locator(f".rd-fp[data-pane='{pane}']").first.get_attribute("data-fp")


def sources(page, cols: list[str]) -> list[dict]:
    return page.evaluate(JS_SOURCE_DATA, cols)


CDN = "cdn.holoviz.org"


def open_app(page, server) -> list[str]:
    """Open the served app; returns the list its console errors and page errors go to.

    Known, not this file's: the served page asks cdn.holoviz.org for Panel's stylesheets
    (about 67 requests, each a console "Failed to load resource" offline) — the app's resource
    mode, reported to the owner of app.py. Those requests are blocked and left out here; every
    other console error counts."""
    errors: list[str] = []
    cdn_urls: set[str] = set()

    def route(r):
        if CDN in r.request.url:
            cdn_urls.add(r.request.url)
            r.abort("namenotresolved")
        else:
            r.continue_()

    def console(m):
        if m.type == "error" and not (m.text.startswith("Failed to load resource") and cdn_urls):
            errors.append(m.text)

    page.route("**/*", route)
    page.on("console", console)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(server.url, timeout=240_000)
    settled(page)
    return errors


JS_VISIBLE_PINNED = """() => {
  let n = 0;
  for (const doc of window.Bokeh.documents) for (const m of doc.all_models) {
    if (m.data_source && m.glyph && m.visible && m.data_source.data &&
        'u_pinned' in m.data_source.data && m.data_source.data['u_pinned'].length > 2) n++;
  }
  return n;
}"""


def visible_pinned(page) -> int:
    """Number of visible renderers drawing pinned data."""
    return page.evaluate(JS_VISIBLE_PINNED)


def live_snapshot(page) -> dict:
    data = [d for d in sources(page, SNAP) if len(d["x_prime"]) > 2]
    assert data, "no live deflection on the page"
    return data[0]


def test_pin_overlays_the_pinned_case_and_keeps_it(page, server):
    errors = open_app(page, server)
    fp0 = settled(page)
    shown = live_snapshot(page)
    page.locator(".rd-pin button").first.click()
    tag = page.locator(".rd-pinned")
    page.locator(f".rd-pinned[data-fp='{fp0}']").wait_for(timeout=30_000)
    assert tag.first.get_attribute("data-fp") == fp0  # the pin belongs to the shown inputs
    assert fp0 in tag.first.inner_text()
    pinned = [d for d in sources(page, PINNED) if len(d["x_prime"]) > 2]
    assert len(pinned) == 1 and visible_pinned(page) >= 1
    np.testing.assert_allclose(pinned[0]["u_pinned"], shown["u_snapshot"], rtol=1e-6)
    # change the inputs: the live curve moves on, the pinned one stays with the old fingerprint
    page.locator(".rd-speed-typed input").first.fill("120")
    page.locator(".rd-speed-typed input").first.press("Enter")
    poll(page, lambda: pane_fp(page, "snapshot") != fp0, what="new snapshot")
    fp1 = settled(page)
    assert fp1 != fp0
    after = live_snapshot(page)
    assert not np.allclose(after["u_snapshot"][:50], shown["u_snapshot"][:50]) or \
        len(after["u_snapshot"]) != len(shown["u_snapshot"])
    pinned_after = [d for d in sources(page, PINNED) if len(d["x_prime"]) > 2]
    np.testing.assert_allclose(pinned_after[0]["u_pinned"], shown["u_snapshot"], rtol=1e-6)
    assert tag.first.get_attribute("data-fp") == fp0
    # the DAF plot carries the pinned sweep too
    assert [d for d in sources(page, ["v", "daf_pinned"]) if len(d["v"]) > 2]
    page.locator(".rd-unpin button").first.click()
    page.locator(".rd-pinned[data-fp='']").first.wait_for(timeout=30_000)
    # HoloViews hides the glyph of an empty frame (its old data stay in the source): what the
    # user sees is whether a renderer of pinned data is visible.
    poll(page, lambda: not visible_pinned(page), 30, "pinned curve hidden")
    assert errors == []


def test_lesson_steps_change_the_inputs_on_screen(page, server):
    from rail_dyn.dashboard.lessons import LESSONS

    errors = open_app(page, server)
    fp0 = settled(page)
    page.locator(".bk-tab", has_text="Lessons").first.click()
    clay = LESSONS["clay"]
    page.locator(".rd-lesson select").select_option(label=clay.title)
    page.locator(".rd-lesson-counter").get_by_text(f"Step 1 of {len(clay.steps)}").wait_for(
        timeout=30_000)
    poll(page, lambda: typed_speed_is(page, clay.steps[0].speed_kmh), 60, "step 1 speed")
    # the step's input summary is its own pane: it may render a moment after the speed
    poll(page, lambda: "homogeneous_clay" in page.locator(".rd-lesson-inputs div").first
         .inner_text(), 60, "step 1 inputs shown")
    page.locator(".bk-tab", has_text="Live").first.click()
    fp1 = settled(page)
    assert fp1 != fp0
    # the clay lesson shows the clay site's curves, not Ledsgaard's markers
    marks = [d for d in sources(page, ["v", "u_peak"]) if len(d["v"]) > 0 and len(d["v"]) < 8]
    assert marks == []
    page.locator(".bk-tab", has_text="Lessons").first.click()
    page.locator(".rd-lesson-next button").first.click()
    page.locator(".rd-lesson-counter").get_by_text("Step 2 of").wait_for(timeout=30_000)
    poll(page, lambda: typed_speed_is(page, clay.steps[1].speed_kmh), 60, "step 2 speed")
    page.locator(".bk-tab", has_text="Live").first.click()
    fp2 = settled(page)
    assert fp2 not in (fp0, fp1)
    page.locator(".bk-tab", has_text="Lessons").first.click()
    page.locator(".rd-lesson-prev button").first.click()
    poll(page, lambda: typed_speed_is(page, clay.steps[0].speed_kmh), 60, "back to step 1")
    assert errors == []


def test_presenter_mode_hides_the_sidebar_and_shows_a_large_speed_slider(page, server):
    errors = open_app(page, server)
    assert page.locator("#sidebar").is_visible()
    page.locator(".rd-presenter-toggle button").first.click()
    page.wait_for_function("() => document.body.classList.contains('rd-presenter')",
                           timeout=10_000)
    page.locator(".rd-presenter-speed").wait_for(state="visible", timeout=30_000)
    assert not page.locator("#sidebar").is_visible()
    zoom = page.evaluate("() => getComputedStyle(document.querySelector('#main')).zoom")
    assert float(zoom) > 1.2
    page.locator(".rd-presenter-toggle button").first.click()
    page.wait_for_function("() => !document.body.classList.contains('rd-presenter')",
                           timeout=10_000)
    assert page.locator("#sidebar").is_visible()
    assert errors == []


def test_readme_screenshot(page, server, tmp_path):
    """The README's screenshot, made from the served app (Live tab, default site); written to
    assets/dashboard.png only with ``RD_REFRESH_SCREENSHOT=1``."""
    errors = open_app(page, server)
    settled(page)
    page.wait_for_timeout(1000)
    out = screenshot_path(tmp_path)
    page.screenshot(path=str(out), full_page=False)
    assert out.stat().st_size > 50_000
    assert errors == []
