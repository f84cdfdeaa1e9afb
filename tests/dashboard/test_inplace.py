"""A speed change drawn in place (new ColumnDataSource data, framewise ranges and title only)
gives the page exactly what HoloViews' full update gives: same arrays, same axis ranges, same
titles, on every drawn subplot, and it creates no Bokeh model.

Two live views drawn into Bokeh documents see the same results in the same order; in one the
in-place path is switched off."""

from __future__ import annotations

import re

import holoviews as hv
import numpy as np
import panel as pn
import pytest
from bokeh.document import Document
from bokeh.models import ColumnDataSource, Span

from rail_dyn import plots
from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import Computation
from rail_dyn.dashboard.views import inplace
from rail_dyn.dashboard.views.live import LEDSGAARD_NAMES
from rail_dyn.dashboard.views.teaching import TeachingLiveView

hv.extension("bokeh")


@pytest.fixture(autouse=True)
def _reset_panel():
    yield
    pn.state.reset()


def results(speeds_kmh, site="winkler"):
    st = DashboardState(speed_kmh=speeds_kmh[0])
    if site == "winkler":
        st.site.param.update(foundation="winkler", winkler_k=5e7)
    out = []
    for v in speeds_kmh:
        st.speed_kmh = v
        out.append(Computation(st.inputs).run())
    return out


class Drawn:
    """A live view (with the teaching overlays, as on the page) drawn into a document."""

    def __init__(self, store_result, *, in_place: bool) -> None:
        from rail_dyn.dashboard.store import DataStore

        self.store = DataStore(DashboardState(), autostart=False)
        self.view = TeachingLiveView(store=self.store)
        self.doc = Document()
        self.doc.add_root(self.view.__panel__().get_root(self.doc))
        self.in_place = in_place
        self.used = []
        self.show(store_result)

    def show(self, result) -> None:
        if not self.in_place:
            self.view.update_case_in_place = lambda case: False
        else:
            orig = type(self.view).update_case_in_place

            def spy(case, view=self.view):
                ok = orig(view, case)
                self.used.append(ok)
                return ok

            self.view.update_case_in_place = spy
        self.view.render(result)

    def panes(self) -> dict:
        """Per case pane: the data of every source, the x/y ranges and the title."""
        out = {}
        for name in ("snapshot", "history", "spectrum"):
            (plot,) = inplace.drawn_plots(self.view.panes[name])
            fig = plot.handles["plot"]
            sources = [s for s in fig.select({"type": ColumnDataSource})]
            out[name] = {
                "data": sorted(((tuple(sorted(s.data)), tuple(np.asarray(s.data[c]).tolist()
                                                               for c in sorted(s.data)))
                                for s in sources), key=repr),
                "x": (fig.x_range.start, fig.x_range.end),
                "y": (fig.y_range.start, fig.y_range.end),
                "title": fig.title.text}
        return out


def _assert_same_panes(a: dict, b: dict, names, keys: tuple[str, ...]) -> None:
    """Panes ``names`` of two page captures equal in ``keys`` and in their x/y ranges (HoloViews
    pads in the data's float32; 1e-6 of the span is far below a pixel)."""
    for name in names:
        for key in keys:
            assert a[name][key] == b[name][key], (name, key)
        for axis in ("x", "y"):
            span = abs(a[name][axis][1] - a[name][axis][0])
            np.testing.assert_allclose(b[name][axis], a[name][axis], rtol=0,
                                       atol=1e-6 * span, err_msg=f"{name} {axis} range")


@pytest.mark.parametrize("site", ["winkler", "layered"])
def test_in_place_speed_change_equals_the_full_update(site):
    speeds = [150.0, 186.0, 120.0, 187.0] if site == "winkler" else [185.0, 186.0, 160.0]
    res = results(speeds, site)
    full = Drawn(res[0], in_place=False)
    fast = Drawn(res[0], in_place=True)
    models = len(fast.doc.models)
    before = fast.panes()
    for r in res[1:]:
        full.show(r)
        fast.show(r)
        a, b = full.panes(), fast.panes()
        _assert_same_panes(a, b, a, ("data", "title"))
        assert b != before  # the speed changed what is drawn
        before = b
    # the first result replaces the empty placeholders (another structure): full update;
    # every speed change after it is drawn in place
    assert fast.used[0] is False and fast.used[1:] and all(fast.used[1:]), fast.used
    assert len(fast.doc.models) == models  # no new model


def test_a_new_structure_falls_back_to_the_full_update():
    """A frame with other elements (here: other dimensions) is declined, nothing is changed."""
    res = results([150.0, 160.0])
    fast = Drawn(res[0], in_place=True)
    view = fast.view
    (plot,) = inplace.drawn_plots(view.panes["history"])
    drawn = view._case_drawn["history"]
    other = drawn.redim(t="time_s")
    assert inplace.plan_update(plot, other, view.case_pipe, drawn) is None
    assert inplace.plan_update(plot, drawn, view.case_pipe, drawn) is not None


def test_the_spectrum_round_axis_is_set_in_place_as_holoviews_sets_it():
    """The spectrum's hard amplitude range (``ylim``: 0 to a round number above the peak) is
    mapped: the in-place path sets the new frame's ylim, steps with the peak and equals the full
    update; a drawn range that is not the drawn frame's ylim is declined."""
    res = results([150.0, 186.0, 120.0, 187.0, 60.0])
    full, fast = Drawn(res[0], in_place=False), Drawn(res[0], in_place=True)
    tops = set()
    for r in res[1:]:
        full.show(r)
        fast.show(r)
        a, b = full.panes(), fast.panes()
        _assert_same_panes(a, b, ["spectrum"], ("data",))
        peak = max(max(values[cols.index("amplitude")], default=0.0)
                   for cols, values in b["spectrum"]["data"] if "amplitude" in cols)
        assert b["spectrum"]["y"] == (0.0, plots.nice_ceiling(peak))
        tops.add(b["spectrum"]["y"][1])
    assert all(fast.used[1:]) and len(tops) >= 2, (fast.used, tops)  # it stepped, in place
    view = fast.view
    (plot,) = inplace.drawn_plots(view.panes["spectrum"])
    drawn = view._case_drawn["spectrum"]
    assert inplace.hard_limits(drawn, "ylim") == (0.0, plot.handles["y_range"].end)
    assert inplace.hard_limits(drawn, "xlim") is None
    assert inplace.plan_update(plot, drawn, view.case_pipe, drawn) is not None
    plot.handles["y_range"].end *= 1.5  # not the frame's hard range: HoloViews decides
    assert inplace.plan_update(plot, drawn, view.case_pipe, drawn) is None


def panes_of(drawn, names):
    """Per pane of ``names``: the data of every source, the x/y ranges and the title."""
    out = {}
    for name in names:
        (plot,) = inplace.drawn_plots(drawn.view.panes[name])
        fig = plot.handles["plot"]
        sources = [s for s in fig.select({"type": ColumnDataSource})]
        spans = sorted(repr(s.location) for s in fig.select({"type": Span}))
        out[name] = {
            "data": sorted(((tuple(sorted(s.data)), tuple(np.asarray(s.data[c]).tolist()
                                                           for c in sorted(s.data)))
                            for s in sources), key=repr),
            "spans": spans,
            "x": (fig.x_range.start, fig.x_range.end),
            "y": (fig.y_range.start, fig.y_range.end),
            "title": fig.title.text,
            # what the legend lists: (label, visible) per item
            "legend": [(repr(item.label), bool(item.visible)) for lg in fig.legend
                       for item in lg.items]}
    return out


def test_in_place_new_sweep_equals_the_full_update():
    """A layer edit gives the DAF and peaks plots a new sweep of the same structure: drawn by
    data only (new sources, speed marks, ranges), it equals HoloViews' full update, and it
    creates no Bokeh model."""
    st = DashboardState()
    res = [Computation(st.inputs).run()]
    for cs in (47.3, 36.1):  # softer and stiffer second layers (new soils: new sweeps)
        df = st.site.layers.copy()
        df.loc[1, "cs"] = cs
        st.site.layers = df
        res.append(Computation(st.inputs).run())
    full = Drawn(res[0], in_place=False)
    full.view.update_in_place = lambda fns, pipe, data: False
    fast = Drawn(res[0], in_place=True)
    used = []
    orig = type(fast.view).update_in_place

    def spy(fns, pipe, data, view=fast.view):
        ok = orig(view, fns, pipe, data)
        if pipe is view.sweep_pipe:
            used.append(ok)
        return ok

    fast.view.update_in_place = spy
    names = ("daf", "peaks")
    before = panes_of(fast, names)
    models = [{m.id for name in names
               for m in inplace.drawn_plots(fast.view.panes[name])[0].handles["plot"].references()}]
    for r in res[1:]:
        full.show(r)
        fast.show(r)
        models.append({m.id for name in names
                       for m in inplace.drawn_plots(fast.view.panes[name])[0]
                       .handles["plot"].references()})
        a, b = panes_of(full, names), panes_of(fast, names)
        _assert_same_panes(a, b, names, ("data", "spans", "title", "legend"))
        assert b != before
        before = b
    # the preset's plots carry the Ledsgaard measurements (their legend entries): the first
    # edit empties them, and the legend entries go as in HoloViews' update (the plots' hook
    # hide_empty_legend_items, run again in place); both edits are drawn in place
    assert getattr(res[0].inputs.soil, "name", "") in LEDSGAARD_NAMES
    assert getattr(res[1].inputs.soil, "name", "") not in LEDSGAARD_NAMES
    shown = [panes_of(full, names)[name]["legend"] for name in names]
    assert all(any(not vis for _, vis in legend) for legend in shown), shown  # entries hidden
    assert used == [True, True], used
    assert models[2] == models[1] == models[0]  # in place: the same models in both plots


def test_speed_only_inputs_bring_the_speed_free_panes_up_to_date_at_once():
    """New inputs that differ only in the line speed: while their result is computed, the DAF,
    peaks and dispersion panes (whose data do not depend on the speed) get their speed marks
    at the new speed and the new inputs' fingerprint, "current"; the speed-dependent panes say
    "updating…". The result then changes nothing on those three, and the page equals that
    of a view which was shown the result directly (marks moved with the result)."""
    res = results([185.0, 186.0, 160.0], site="layered")
    direct = Drawn(res[0], in_place=True)
    early = Drawn(res[0], in_place=True)
    names = ("daf", "peaks", "dispersion")
    events = []
    early.doc.on_change(events.append)
    for r in res[1:]:
        direct.show(r)  # the result first: its render moves the marks
        direct.store.param.update(inputs=r.inputs)
        # the early view: the inputs first (the store's submission), then the result
        events.clear()
        prev = panes_of(early, names)
        early.store.param.update(inputs=r.inputs)
        for name in names:
            assert tag(early, name) == (r.fingerprint, "current"), name
        for name in ("snapshot", "history", "spectrum"):
            assert tag(early, name)[1] == "updating", name
        assert any(getattr(e, "attr", None) == "location" for e in events)  # marks moved
        moved = panes_of(early, names)
        assert moved != prev  # the speed marks are at the new speed
        early.show(r)
        early.view.mark()
        after = panes_of(early, names)
        assert after == moved  # the result changed nothing on the speed-free panes
        assert after == panes_of(direct, names)
        for name in (*names, "snapshot", "history", "spectrum"):
            assert tag(early, name) == tag(direct, name) == (r.fingerprint, "current"), name


def tag(drawn, name):
    """(fingerprint, state) of pane ``name``'s freshness tag."""
    return re.search(r'data-fp="(\w*)" data-state="(\w+)"',
                     drawn.view.frame[name].tag.object).groups()


def test_other_inputs_mark_the_speed_free_panes_updating():
    """A change that is not only the speed (here f_max, which changes the sweep) leaves the
    DAF, peaks and dispersion panes on their result, marked "updating…"."""
    res = results([185.0], site="layered")
    drawn = Drawn(res[0], in_place=True)
    st = DashboardState(speed_kmh=185.0)
    st.f_max = 25.0
    other = st.inputs
    assert other.case_key() != res[0].inputs.case_key()
    assert not drawn.view._only_speed_differs(res[0].inputs, other)
    assert drawn.view._only_speed_differs(res[0].inputs, res[0].inputs.with_speed(50.0))
    drawn.store.param.update(inputs=other)
    for name in ("daf", "peaks", "dispersion", "snapshot"):
        assert tag(drawn, name) == (res[0].fingerprint, "updating"), name
