"""The Ground tab in headless Chromium (Debian /usr/bin/chromium via Playwright): for the inputs
on screen, the tab renders the surface-field image of exactly those inputs (its freshness tag
carries the Live plots' fingerprint), with the mirrored, symmetric field, and a bad receiver
distance is named next to its input while the image stays."""

from __future__ import annotations

import pytest
from serving import WARM_SETUP, Server

pytestmark = [pytest.mark.ui, pytest.mark.timeout(1800)]


# the browser launch (Debian chromium) comes from tests/ui/conftest.py; a server of its own
@pytest.fixture(scope="module")
def ground_server():
    srv = Server("--setup", str(WARM_SETUP), timeout=400)  # warm-up can take minutes
    yield srv
    srv.stop()


JS_IMAGE = """() => {
  for (const doc of window.Bokeh.documents) for (const m of doc.all_models) {
    if (!m.data || !m.selected || !('image' in m.data)) continue;
    const img = m.data.image[0];
    if (!img || !img.shape || img.shape[1] !== 256) continue;
    let mx = 0, asym = 0;
    const [ny, nx] = img.shape;
    for (let i = 0; i < ny; i++) for (let j = 0; j < nx; j++) {
      const a = img[i * nx + j], b = img[(ny - 1 - i) * nx + j];
      mx = Math.max(mx, Math.abs(a)); asym = Math.max(asym, Math.abs(a - b));
    }
    return {shape: [ny, nx], max: mx, asym: asym};
  }
  return null;
}"""


def fp(page, pane):
    tag = page.locator(f'.rd-fp[data-pane="{pane}"]')
    return tag.get_attribute("data-fp"), tag.get_attribute("data-state")


def test_ground_tab_renders_the_field_of_the_inputs_on_screen(page, ground_server):
    page.set_default_timeout(300_000)             # a loaded 2-core machine: sessions are slow
    page.goto(ground_server.url, timeout=600_000)
    page.locator(".rd-headline").get_by_text("peak up").wait_for(timeout=600_000)
    # the inputs on screen: the Live plots' fingerprint, read while the Live tab is shown
    page.locator('.rd-fp[data-pane="snapshot"][data-state="current"]').wait_for(
        timeout=600_000)
    live_fp, live_state = fp(page, "snapshot")
    page.locator(".bk-tab", has_text="Ground").click()
    # (the tags live in Panel's shadow DOM: Playwright's locators pierce it, querySelector not)
    page.locator('.rd-fp[data-pane="ground_field"][data-state="current"]').wait_for(
        timeout=600_000)
    ground_fp, ground_state = fp(page, "ground_field")
    assert ground_state == "current" and live_state == "current"
    assert ground_fp == live_fp and len(ground_fp) == 10
    image = None
    for _ in range(100):
        image = page.evaluate(JS_IMAGE)
        if image:
            break
        page.wait_for_timeout(200)
    assert image is not None, "no field image on the page"
    ny, nx = image["shape"]
    assert nx == 256 and ny == 2 * 64 - 1                  # mirrored: −y … y
    assert image["max"] > 0 and image["asym"] <= 1e-6 * image["max"]
    # a bad receiver distance: named next to the input, the image stays
    box = page.locator(".rd-ground-distances input")
    box.fill("0,-5")
    box.press("Enter")
    page.locator(".rd-ground-error").get_by_text("distances").wait_for(timeout=30_000)
    assert page.evaluate(JS_IMAGE)["max"] == pytest.approx(image["max"])
