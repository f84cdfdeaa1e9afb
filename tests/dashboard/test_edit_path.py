"""The layer-edit path: a new site's dispersion map is drawn by data only (no new renderer, no
new legend item, no HoloViews re-render: views/map_update.py) and the page equals a view that
drew that result afresh through HoloViews — the image, every visible curve, the legend texts
with their km/h values, the colour range, the axis ranges (and the reset tool's) and the
title."""

from __future__ import annotations

import holoviews as hv
import numpy as np
import panel as pn
import pytest
from bokeh.models import ColorMapper
from test_inplace import Drawn

from rail_dyn import plots
from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import Computation
from rail_dyn.dashboard.views import inplace
from rail_dyn.dashboard.views.live import GUIDE_SEPARATOR, stable_guide_labels
from rail_dyn.units import ms_to_kmh

hv.extension("bokeh")


@pytest.fixture(autouse=True)
def _reset_panel():
    yield
    pn.state.reset()


def _text(label) -> str:
    return label.get("value") if isinstance(label, dict) else getattr(label, "value", label)


def map_page(drawn) -> dict:
    """What the dispersion pane shows: per visible renderer its glyph type, legend text and
    data; the visible legend texts; colour mapper range; axis ranges; title."""
    (plot,) = inplace.drawn_plots(drawn.view.panes["dispersion"])
    fig = plot.handles["plot"]
    legend_of = {r.id: _text(item.label) for lg in fig.legend for item in lg.items
                 if item.visible for r in item.renderers}
    shown = []
    for r in fig.renderers:
        if not r.visible or not hasattr(r, "data_source"):
            continue
        data = {k: (np.asarray(v[0]).round(12).tolist() if k == "image"
                    else np.asarray(v, float).round(9).tolist())
                for k, v in sorted(r.data_source.data.items())}
        shown.append((type(r.glyph).__name__, legend_of.get(r.id), repr(data)))
    mappers = [(m.low, m.high) for m in fig.select({"type": ColorMapper})]
    return {"renderers": sorted(shown), "n_renderers": len(shown),
            "legend": sorted(_text(i.label) for lg in fig.legend for i in lg.items
                             if i.visible and any(r.visible for r in i.renderers)),
            "mappers": mappers, "x": (fig.x_range.start, fig.x_range.end),
            "y": (fig.y_range.start, fig.y_range.end),
            "reset": (fig.x_range.reset_start, fig.x_range.reset_end, fig.y_range.reset_start,
                      fig.y_range.reset_end), "title": fig.title.text}


def _edits():
    st = DashboardState()
    out = [Computation(st.inputs).run()]
    for cs in (47.3, 36.1, 52.0):  # the softest layer's c_S: every guide's value changes
        df = st.site.layers.copy()
        df.loc[1, "cs"] = cs
        st.site.layers = df
        out.append(Computation(st.inputs).run())
    return out


def test_a_new_sites_map_updates_the_drawn_models_and_equals_a_fresh_render():
    res = _edits()
    live = Drawn(res[0], in_place=True)
    used = []
    orig = type(live.view).update_map_in_place

    def spy(data, speed, view=live.view):
        used.append(orig(view, data, speed))
        return used[-1]

    live.view.update_map_in_place = spy
    (plot,) = inplace.drawn_plots(live.view.panes["dispersion"])
    models = {m.id for m in plot.handles["plot"].references()}
    for r in res[1:]:
        live.show(r)
        fresh = Drawn(r, in_place=True)  # a page that drew this result afresh
        a, b = map_page(live), map_page(fresh)
        assert a["renderers"] == b["renderers"]
        assert a["legend"] == b["legend"] and a["mappers"] == b["mappers"]
        assert a["title"] == b["title"]
        for axis in ("x", "y", "reset"):
            np.testing.assert_allclose(a[axis], b[axis], rtol=1e-9)
        # the legend says the new site's wave speeds, in km/h, as plots.dispersion_diagram
        # labels them
        d = r.dispersion
        labels = [el.label for el in plots.dispersion_diagram(d.k, d.f, d.magnitude,
                                                              modes=d.modes,
                                                              wave_speeds=d.guides)
                  if GUIDE_SEPARATOR in el.label]
        assert len(labels) == len(d.guides) == 3
        for label, c in zip(labels, d.guides.values(), strict=True):
            assert label in a["legend"] and f"{ms_to_kmh(c):.0f} km/h" in label
        # the same Bokeh models: data changed, nothing added (the guides' values changed:
        # before, each such edit added renderers, glyphs, sources and legend items)
        (plot,) = inplace.drawn_plots(live.view.panes["dispersion"])
        assert {m.id for m in plot.handles["plot"].references()} == models
    assert map_page(live) != map_page(Drawn(res[0], in_place=True))  # the edits showed
    assert used == [True] * (len(res) - 1)  # every edit by data only


def test_stable_guide_labels_keeps_everything_but_the_guides_labels():
    res = _edits()[0]
    d = res.dispersion
    diagram = plots.dispersion_diagram(d.k, d.f, d.magnitude, modes=d.modes,
                                       wave_speeds=d.guides)
    stable = stable_guide_labels(diagram)
    old, new = list(diagram), list(stable)
    assert len(old) == len(new)
    guides = 0
    for a, b in zip(old, new, strict=True):
        assert type(a) is type(b) and a.group == b.group
        np.testing.assert_array_equal(a.dimension_values(0), b.dimension_values(0))
        if GUIDE_SEPARATOR in a.label:
            guides += 1
            assert b.label == a.label.split(GUIDE_SEPARATOR)[0]
        else:
            assert b.label == a.label
    assert guides == len(d.guides) == 3
    assert (hv.Store.lookup_options("bokeh", stable, "plot").kwargs
            == hv.Store.lookup_options("bokeh", diagram, "plot").kwargs)
