"""One dashboard session without a server: views render the store's result, errors, finite
runs, exports, lessons, study.

Uses a Winkler bed (no soil table to build) so each test takes about a second."""

from __future__ import annotations

import dataclasses
import html
import re
import time
import tomllib

import holoviews as hv
import numpy as np
import pandas as pd
import panel as pn
import pytest
from bokeh.models import ColumnDataSource
from fakes import wait

from rail_dyn import scenario
from rail_dyn.dashboard.app import TABS, create_app
from rail_dyn.dashboard.lessons import LESSONS
from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.views.base import StoreView


@pytest.fixture(autouse=True)
def _reset_panel():
    yield
    pn.state.reset()


def settle(app):
    store = app.store
    wait(lambda: store.result is not None and not store.busy
         and store.result.fingerprint == store.inputs.fingerprint)
    time.sleep(0.05)  # watchers of the last publish


@pytest.fixture
def app():
    st = DashboardState(speed_kmh=150.0)
    st.site.param.update(foundation="winkler", winkler_k=5e7)
    a = create_app(st)
    a.views["start"]()
    settle(a)
    yield a
    a.views["destroy"](None)


def fingerprints(app):
    """data-fp of every result pane's tag (name → (fp, state))."""
    out = {}
    views = [*app.views["tabs"].values(), app.views["headline"], *app.views["sidebar"]]
    for v in views:
        if not getattr(v, "shown", True):
            continue  # a hidden tab that draws when opened (its tags say "pending")
        for f in v.frames:
            m = re.search(r'data-fp="(\w*)" data-state="(\w+)"', f.tag.object)
            out[f.name] = m.groups()
    return out


def test_tabs_are_an_ordered_list_of_view_classes():
    assert [label for label, _ in TABS][:3] == ["Live", "Animation", "Study"]
    assert all(issubclass(cls, StoreView) for _, cls in TABS)


def test_every_pane_shows_the_fingerprint_of_the_inputs(app):
    fp = app.store.inputs.fingerprint
    tags = fingerprints(app)
    assert {"snapshot", "daf", "peaks", "dispersion", "headline", "speed_info"} <= set(tags)
    assert all(t == (fp, "current") for t in tags.values()), tags
    app.store.state.speed_kmh = 230.0
    settle(app)
    fp2 = app.store.inputs.fingerprint
    assert fp2 != fp
    assert all(t == (fp2, "current") for t in fingerprints(app).values())


def test_hidden_soil_model_tab_is_pending_until_opened(app):
    """The Soil model tab draws only while open: its panes say "pending" (with the older
    inputs' fingerprint) after a change, and are current once the tab is shown."""
    view = app.views["tabs"]["Soil model"]
    assert not view.shown
    app.store.state.speed_kmh = 140.0
    settle(app)
    fp = app.store.inputs.fingerprint
    tags = {f.name: re.search(r'data-fp="(\w*)" data-state="(\w+)"', f.tag.object).groups()
            for f in view.frames}
    assert all(state == "pending" and tag_fp != fp for tag_fp, state in tags.values()), tags
    view.shown = True
    tags = {f.name: re.search(r'data-fp="(\w*)" data-state="(\w+)"', f.tag.object).groups()
            for f in view.frames}
    assert all(t == (fp, "current") for t in tags.values()), tags


def test_winkler_bed_replaces_dispersion_plot_and_disables_layer_table(app):
    live = app.views["tabs"]["Live"]
    assert not live.disp_box.visible and live.winkler_note.visible
    site = app.views["sidebar"][0]
    assert site.table.disabled and site.add.disabled
    app.store.state.site.foundation = "layered"
    assert not site.table.disabled
    settle(app)
    assert live.disp_box.visible and not live.winkler_note.visible


def test_invalid_input_shows_message_marks_plots_and_keeps_the_result(app):
    store = app.store
    res0 = store.result
    st = store.state
    st.train.set_custom_csv(b"x,load\n0,-100\n")
    assert "train" in st.errors and "load" in st.errors["train"]
    assert app.views["notices"].invalid.visible
    assert "not updated: invalid input" in app.views["notices"].invalid.object
    assert all(state == "invalid" for _, state in fingerprints(app).values())
    time.sleep(0.2)
    assert store.result is res0


def test_malformed_train_csv_is_reported_not_ignored(app):
    st = app.store.state
    st.train.set_custom_csv(b"x,load\n0,100\nabc,120\n")
    assert st.train.kind == "custom"
    assert "row 2" in st.errors["train"]
    card = app.views["sidebar"][2]
    assert card.alert.visible and "row 2" in card.alert.object
    st.train.set_custom_csv(b"x" * 1_000_001)
    assert "larger than 1 MB" in st.errors["train"]
    st.train.set_custom_csv(b"x,load\n0,100\n3,120\n")
    assert "train" not in st.errors
    assert st.inputs.train.loads == (100e3, 120e3)


def test_finite_run_with_progress_and_slider_after_run(app):
    store = app.store
    store.state.method = "finite"
    settle(app)
    speed = app.views["sidebar"][3]
    assert not speed.run.disabled
    speed.run.clicks += 1
    assert speed.run.disabled  # disabled while running
    wait(lambda: store.result.finite is not None, timeout=300)
    settle(app)
    res = store.result
    assert res.shown.method == "finite" and res.finite.peak_down < 0
    # default observation point 218 m → Article II's averaging window 201–235 m
    assert res.finite.observation == pytest.approx((201.0, 235.0))
    assert not speed.run.disabled
    # the finite solver's self-check is on the page, with its numbers and any warning
    diag = res.finite.diagnostics
    head = app.views["headline"].html.object
    assert f"{100 * diag.window_residual:.2f} % of the peak" in head
    if diag.steady_state_difference is not None:
        assert f"{100 * diag.steady_state_difference:+.2f} % peak-to-peak" in head
    for text in res.finite.warnings:  # rd.FiniteTrackWarning messages among them
        assert html.escape(text) in head
    # a new speed after Run: a new snapshot without a finite result — never the old peaks
    store.state.speed_kmh = 160.0
    settle(app)
    assert store.result.finite is None and store.result.shown.method == "moving"
    head = app.views["headline"].html.object
    assert "not run for these inputs" in head


def test_exports_csv_html_and_toml_round_trip(app):
    dl = app.views["downloads"]
    res = app.store.result
    snap = pd.read_csv(dl.csv("snapshot"))
    np.testing.assert_allclose(snap["displacement_m"], res.moving.profile)
    sweep = pd.read_csv(dl.csv("speed_sweep"))
    np.testing.assert_allclose(sweep["daf"], res.sweep["daf"])
    html = dl.html().read().decode()
    assert "Bokeh" in html and len(html) > 500_000
    assert not re.search(r'<(script|link)[^>]+(src|href)="(https?:)?//', html)
    text = dl.toml().read()
    assert tomllib.loads(text)["site"]["winkler_k"] == 5e7
    other = create_app(DashboardState())
    odl = other.views["downloads"]
    odl.load(text.encode(), "x.toml")
    assert other.store.state.to_scenario() == scenario.loads(text)
    odl.load(b"speeds = 'fast'", "bad.toml")
    assert odl.alert.visible and "Scenario not loaded" in odl.alert.object
    odl.load(b"#" * 1_000_001, "big.toml")
    assert "larger than 1 MB" in odl.alert.object
    other.views["destroy"](None)


def test_study_gives_one_daf_curve_per_value(app):
    study = app.views["tabs"]["Study"]
    study.values.value = "0.5, 2"
    study.parameter.value = "embankment EI (Model 1)"
    study.run()
    wait(lambda: bool(study.study), timeout=120)
    assert list(study.study) == ["embankment EI (Model 1) = ×0.5",
                                 "embankment EI (Model 1) = ×2"]
    a, b = study.study.values()
    assert len(a) >= 61  # 61 speeds + the refinement around each maximum
    assert a["daf"].iloc[-1] != b["daf"].iloc[-1]


@pytest.mark.parametrize("key", list(LESSONS))
def test_lessons_set_valid_inputs_in_one_snapshot(key):
    a = create_app(DashboardState())
    seen = []
    a.store.state.param.watch(lambda e: seen.append(e.new), "inputs")
    a.views["tabs"]["Lessons"].apply(key)
    assert a.store.state.errors == {} and a.store.state.inputs is not None
    assert len(seen) <= 1
    assert a.store.state.inputs.speed == pytest.approx(LESSONS[key].step(0).scenario.speeds[0])
    a.views["destroy"](None)


def test_a_failed_action_is_shown_on_the_page_and_cleared_by_the_next_inputs(app, caplog):
    """Served, ``create_app`` makes :meth:`Notices.callback_failed` the session's Panel
    exception handler: whatever a widget callback raises (e.g. a param bounds error, which
    names the parameter) is shown in the main area, not only in the server log."""
    notices = app.views["notices"]
    assert not notices.action.visible
    try:
        app.store.state.speed_kmh = 9999.0  # beyond the parameter's bounds: param raises
    except ValueError as err:
        with caplog.at_level("ERROR", logger="rail_dyn.dashboard"):
            notices.callback_failed(err)
    else:
        pytest.fail("param accepted a speed beyond its bounds")
    assert notices.action.visible and "speed_kmh" in notices.action.object
    assert any("speed_kmh" in r.getMessage() for r in caplog.records)
    app.store.state.speed_kmh = 120.0  # the next valid change clears it
    settle(app)
    assert not notices.action.visible


def test_one_view_failing_to_render_does_not_freeze_the_others(app, monkeypatch):
    """The browser failure of issue 9 (every Live pane and the headline stuck "updating…" after
    a Winkler switch) in process: a view's render raised inside the result's watchers and
    param stopped calling the views after it. Now every other view shows the new result, the
    failed one keeps saying "updating…", and the page names the failure."""
    live = app.views["tabs"]["Live"]

    def broken(result):
        raise TypeError("a render that fails")

    monkeypatch.setattr(live, "render", broken)
    app.store.state.speed_kmh = 171.0
    settle(app)
    fp = app.store.inputs.fingerprint
    tags = fingerprints(app)
    assert tags["headline"] == (fp, "current") and tags["speed_info"] == (fp, "current")
    assert tags["animation"] == (fp, "current")
    assert tags["snapshot"][1] == "updating" and tags["snapshot"][0] != fp
    assert "failed" in app.store.error and app.views["notices"].failed.visible


def test_winkler_switch_hides_the_map_box_not_the_plot_pane(app):
    """Served, toggling the HoloViews pane's own ``visible`` raised in Panel 1.9 (its Bokeh
    stylesheets copied into a str list): the map is hidden through its box."""
    live = app.views["tabs"]["Live"]
    app.store.state.site.foundation = "layered"
    settle(app)
    app.store.state.site.foundation = "winkler"
    settle(app)
    assert live.panes["dispersion"].visible  # never toggled
    assert not live.disp_box.visible and live.winkler_note.visible
    assert all(state == "current" for _, state in fingerprints(app).values())


def _strain_curves(dm, vdim):
    """Curves with value dimension ``vdim`` of the DynamicMap's frame for its streams' data."""
    return [el for el in dm[()].traverse(lambda e: e, [hv.Curve]) if el.vdims[0].name == vdim]


def test_live_daf_and_peaks_draw_the_strain_compatible_sweep_of_the_result(app):
    """Issue 13 on the Live tab: a result with a strain-compatible sweep draws it beside the
    linear curves of the DAF and peaks plots (own value dimensions); a linear result draws
    those curves empty."""
    live = app.views["tabs"]["Live"]
    res = app.store.result
    assert res.soil_model_sweep is None
    for name, vdim in (("daf", "daf_strain"), ("peaks", "u_peak_strain")):
        curves = _strain_curves(live.dm[name], vdim)
        assert curves and all(len(c) == 0 for c in curves)
    sweep = res.sweep
    strain = pd.DataFrame({"speed": sweep["speed"], "daf": 1.5 * sweep["daf"],
                           "peak_up": 2.0 * sweep["peak_up"],
                           "peak_down": 2.0 * sweep["peak_down"]})
    live.render(dataclasses.replace(res, soil_model_sweep=strain))
    (daf_curve,) = _strain_curves(live.dm["daf"], "daf_strain")
    np.testing.assert_allclose(daf_curve.dimension_values(1), 1.5 * sweep["daf"], rtol=1e-6)
    up, down = _strain_curves(live.dm["peaks"], "u_peak_strain")
    np.testing.assert_allclose(up.dimension_values(1), 2e3 * sweep["peak_up"], rtol=1e-6)
    np.testing.assert_allclose(down.dimension_values(1), 2e3 * sweep["peak_down"], rtol=1e-6)
    live.render(res)  # back to the linear result: the strain-compatible curves empty again
    assert all(len(c) == 0 for c in _strain_curves(live.dm["daf"], "daf_strain"))


def test_speed_change_moves_the_marks_in_place_and_resends_no_sweep(app):
    """A speed change (sweep, map and critical speeds unchanged) re-renders neither the DAF nor
    the peaks overlay: only the speed marks' Bokeh spans move, and the sweep pipe sends nothing
    (the lever of the slider target: each overlay re-render cost ~0.2 s of server time)."""
    from bokeh.document import Document
    from bokeh.models import Span

    live = app.views["tabs"]["Live"]
    doc = Document()
    app.server_doc(doc)
    sent = []
    live.sweep_pipe.param.watch(lambda e: sent.append(e), "data")

    def spans(name):
        out = set()
        for plot, _ in live.panes[name]._plots.values():
            out |= {m for m in plot.state.select({"type": Span})}
        return out

    def curve_sources(name):
        (plot, _), *_ = live.panes[name]._plots.values()
        return {id(s) for s in plot.state.select({"type": ColumnDataSource})}

    before = {n: curve_sources(n) for n in ("daf", "peaks")}
    overlay_updates = []
    for name in ("daf", "peaks"):
        for plot, _ in live.panes[name]._plots.values():
            def counted(*a, _orig=plot.update_frame, _name=name, **k):
                overlay_updates.append(_name)
                return _orig(*a, **k)
            plot.update_frame = counted
    app.store.state.speed_kmh = 160.0
    settle(app)
    assert not sent and not overlay_updates, overlay_updates
    for name in ("daf", "peaks"):
        locations = sorted(s.location for s in spans(name) if s.location is not None
                           and np.isfinite(s.location))
        assert locations and locations[-1] == pytest.approx(160.0), (name, locations)
        assert curve_sources(name) == before[name]  # no overlay re-rendered
