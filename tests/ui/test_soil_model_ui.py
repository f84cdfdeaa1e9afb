"""The Soil model tab in headless Chromium (Debian /usr/bin/chromium via Playwright): switching
the strain-compatible soil on (the documented Ledsgaard curves) gives a new snapshot whose
strain/G-ratio, DAF and peaks panes all carry the fingerprint of the inputs on screen, with the
strain-compatible state plotted (G/G_max < 1 in the organic clay) and the linear and
strain-compatible curves both drawn; a bad strain ratio is named next to the controls and the
last result stays."""

from __future__ import annotations

import pytest
from serving import JS_SOURCE_DATA, WARM_SETUP, Server

pytestmark = [pytest.mark.ui, pytest.mark.timeout(1800)]


# the browser launch (Debian chromium) comes from tests/ui/conftest.py; a server of its own
@pytest.fixture(scope="module")
def soil_server():
    srv = Server("--setup", str(WARM_SETUP), timeout=400)  # warm-up can take minutes
    yield srv
    srv.stop()


JS_TITLES = """() => {
  const out = [];
  for (const doc of window.Bokeh.documents) for (const m of doc.all_models)
    if (typeof m.text === 'string' && m.type === 'Title') out.push(m.text);
  return out;
}"""

PANES = ("soil_strain", "soil_daf", "soil_peaks")


def fp(page, pane):
    tag = page.locator(f'.rd-fp[data-pane="{pane}"]')
    return tag.get_attribute("data-fp"), tag.get_attribute("data-state")


def wait_current(page, pane, not_fp=None, timeout=900_000):
    """Wait until ``pane`` shows a current result (of a fingerprint other than ``not_fp``)."""
    page.wait_for_function(
        """([pane, old]) => {
             const tags = [];
             const walk = (root) => {
               for (const el of root.querySelectorAll('*')) {
                 if (el.classList && el.classList.contains('rd-fp')
                     && el.dataset.pane === pane) tags.push(el);
                 if (el.shadowRoot) walk(el.shadowRoot);
               }
             };
             walk(document);
             return tags.some(t => t.dataset.state === 'current' && t.dataset.fp !== old);
           }""", arg=[pane, not_fp or ""], timeout=timeout)
    return fp(page, pane)


def test_soil_model_tab_strain_compatible_state_of_the_inputs_on_screen(page, soil_server):
    page.set_default_timeout(300_000)             # a loaded 2-core machine: sessions are slow
    page.goto(soil_server.url, timeout=600_000)
    page.locator(".rd-headline").get_by_text("peak up").wait_for(timeout=600_000)
    linear_fp, _ = wait_current(page, "snapshot")
    page.locator(".bk-tab", has_text="Soil model").click()
    for pane in PANES:                            # the linear result first, same fingerprint
        got, state = wait_current(page, pane)
        assert (got, state) == (linear_fp, "current")
    assert any(t.startswith("Linear soil") for t in page.evaluate(JS_TITLES))
    # switch on with the documented Ledsgaard curves: one new snapshot for every pane
    page.locator(".rd-soil-ledsgaard button").click()
    el_fp, _ = wait_current(page, "soil_strain", not_fp=linear_fp)
    assert el_fp != linear_fp and len(el_fp) == 10
    for pane in PANES:
        assert wait_current(page, pane, not_fp=linear_fp) == (el_fp, "current")
    page.locator(".bk-tab", has_text="Live").click()
    assert wait_current(page, "snapshot", not_fp=linear_fp) == (el_fp, "current")
    page.locator(".bk-tab", has_text="Soil model").click()
    titles = page.evaluate(JS_TITLES)
    assert any(t.startswith("Strain-compatible state at") for t in titles), titles
    ratios = [d["modulus_ratio"] for d in page.evaluate(JS_SOURCE_DATA,
                                                        ["depth", "modulus_ratio"])
              if all(isinstance(v, float) and v == v for v in d["modulus_ratio"])]
    assert ratios, "no G/G_max profile on the page (only the NaN stand-in)"
    g = ratios[-1]
    assert all(0 < r <= 1 for r in g) and min(g) < 0.9   # the organic clay softened
    dafs = page.evaluate(JS_SOURCE_DATA, ["speed", "DAF"])
    assert len([d for d in dafs if len(d["speed"]) > 0]) >= 2   # linear and strain-compatible
    # a bad strain ratio: named next to the controls, the result (and its fingerprint) stays
    box = page.locator(".rd-soil-ratio input")
    box.fill("2")
    box.press("Enter")
    page.locator(".rd-soil-model-error").get_by_text("strain_ratio").wait_for(timeout=60_000)
    page.wait_for_timeout(2000)
    assert fp(page, "soil_strain") == (el_fp, "current")
