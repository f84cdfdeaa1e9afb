"""The HTML report opens offline in Debian's Chromium: zero console errors, zero requests.

Every request that is not the report file itself is blocked (``page.route``) and counted; a
self-contained file makes none. The page must also *show* its content: every plot is a rendered
Bokeh view and the verdict and inputs are on the page.
"""

from __future__ import annotations

from pathlib import Path

import holoviews as hv
import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn import plots
from rail_dyn.dashboard.report import build_report
from rail_dyn.units import kmh_to_ms

hv.extension("bokeh")

JS_RENDERED_PLOTS = """() => {
  const views = Object.values(window.Bokeh.index || {});
  return {docs: window.Bokeh.documents.length, views: views.length,
          roots: window.Bokeh.documents.reduce((n, d) => n + d.roots().length, 0)};
}"""


def open_offline(page, path: Path) -> dict:
    """Open ``path`` with every non-file request blocked; return what went wrong."""
    blocked: list[str] = []
    failed: list[str] = []
    errors: list[str] = []

    def route(r):
        if r.request.url.startswith("file://"):
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("requestfailed", lambda r: failed.append(r.url))
    page.goto(path.as_uri())
    page.wait_for_function("() => window.Bokeh && Object.keys(window.Bokeh.index).length > 0")
    page.wait_for_timeout(500)
    return {"blocked": blocked, "failed": failed, "errors": errors,
            "plots": page.evaluate(JS_RENDERED_PLOTS)}


@pytest.fixture(scope="module")
def engine_report(tmp_path_factory) -> tuple[Path, int]:
    soil = rd.presets.site("ledsgaard")
    track = rd.presets.track("model1")
    train = rd.trains.x2000("axle")
    res = rd.simulate(soil, track, train, kmh_to_ms(185.0), method="moving")
    sweep = rd.speed_sweep(soil, track, train, kmh_to_ms(np.linspace(20, 300, 15)))
    figures = {"Deflection": plots.snapshot_from_result(res),
               "History": plots.history_from_result(res),
               "Peaks": plots.peaks_vs_speed(sweep["speed"], sweep["peak_up"],
                                             sweep["peak_down"], ledsgaard=True),
               "c_S versus depth": plots.cs_versus_depth(soil)}
    text = build_report(title="Ledsgaard 185 km/h", inputs={"Site": [("site", "ledsgaard")]},
                        verdict="VERDICT-SENTENCE", verdict_rows=[("peak", "1 mm")],
                        plots=figures, fingerprint="abc123")
    path = tmp_path_factory.mktemp("report") / "report.html"
    path.write_text(text, encoding="utf-8")
    return path, len(figures)


def test_report_opens_offline_without_errors_or_requests(page, engine_report):
    path, n_plots = engine_report
    seen = open_offline(page, path)
    assert seen["blocked"] == []
    assert seen["failed"] == []
    assert seen["errors"] == []
    assert seen["plots"]["roots"] == n_plots
    body = page.inner_text("body")
    assert "VERDICT-SENTENCE" in body and "ledsgaard" in body and "abc123" in body
    assert f"rail_dyn {rd.__version__}" in body


def test_the_old_export_path_fails_offline(page, tmp_path):
    """The check can fail: Panel's own inline save still links Panel's CDN stylesheets."""
    import io

    import panel as pn

    buf = io.StringIO()
    pn.Column(pn.pane.Markdown("# x"), pn.pane.HoloViews(plots.history([0, 1], [0, 1e-3]))).save(
        buf, resources="inline")
    path = tmp_path / "panel.html"
    path.write_text(buf.getvalue(), encoding="utf-8")
    seen = open_offline(page, path)
    assert seen["blocked"] or seen["failed"] or seen["errors"]
