"""The dashboard's Ground view (rail_dyn/dashboard/views/ground.py) with the real DataStore and
no server: it computes off the store's thread, shows exactly the store's latest complete result
(fingerprint), keeps the last plots on a bad distance list, and says so on a Winkler bed."""

from __future__ import annotations

import time

import holoviews as hv
import numpy as np
import pytest

from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import DataStore
from rail_dyn.dashboard.views.ground import GroundView
from rail_dyn.ground.receivers import receiver_table

hv.extension("bokeh")


def wait(cond, timeout=600.0):
    t_end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > t_end:
            raise TimeoutError
        time.sleep(0.05)


@pytest.fixture(scope="module")
def clay_store():
    st = DashboardState(speed_kmh=150.0)
    st.site.param.update(preset="homogeneous_clay")
    store = DataStore(st)
    wait(lambda: store.result is not None and not store.busy and not store.result.coarse)
    yield store
    store.close()


def test_view_shows_the_ground_field_of_the_latest_result(clay_store):
    view = GroundView(store=clay_store)
    result = clay_store.result
    wait(lambda: view.computed is not None and view.computed["fingerprint"] == result.fingerprint)
    assert all(f.shown is result for f in view.frames)
    view.mark()
    assert all('data-state="current"' in f.tag.object for f in view.frames)
    g = view.computed["response"]
    inputs = result.inputs
    assert g.speed == pytest.approx(inputs.speed) and g.values.shape == (64, 256)
    # the table is that of the engine for the same inputs and distances
    direct = receiver_table(g, [0.0, 5.0, 10.0, 20.0, 40.0])
    assert np.allclose(view.computed["table"]["ppv_m_s"], direct["ppv_m_s"], rtol=1e-12)
    csv = view.csv("receivers").read().splitlines()
    assert csv[0].startswith("y_m,peak_displacement_m,ppv_m_s") and len(csv) == 6
    assert view.csv("field").read().splitlines()[0] == "x_m,y_m,displacement_m"
    # bad distances: message next to the input, the last result stays
    before = view.computed
    view.distances.value = "0,-5"
    assert view.alert.visible and "distances" in view.alert.object
    assert view.computed is before
    # velocity field on request
    view.distances.value = "0,10"
    view.quantity.value = "velocity"
    wait(lambda: view.computed["response"].quantity == "velocity")
    assert not view.alert.visible and len(view.computed["table"]) == 2


def test_view_on_a_winkler_bed_shows_the_note():
    st = DashboardState(speed_kmh=150.0)
    st.site.param.update(foundation="winkler", winkler_k=5e7)
    store = DataStore(st)
    try:
        wait(lambda: store.result is not None and not store.busy)
        view = GroundView(store=store)
        assert view.note.visible and view.computed is None
        assert all(f.shown is store.result for f in view.frames)
    finally:
        store.close()


def test_field_has_a_colour_bar_titled_with_the_shown_quantity(clay_store):
    """Drawn into a document as on the page: the field's colour bar exists (the empty first
    frame once left the plot without one) and names the quantity shown after a switch."""
    from bokeh.document import Document
    from bokeh.models import ColorBar

    from rail_dyn.dashboard.views import inplace

    view = GroundView(store=clay_store)
    doc = Document()
    doc.add_root(view.__panel__().get_root(doc))
    wait(lambda: view.computed is not None
         and view.computed["fingerprint"] == clay_store.result.fingerprint)

    def bar_titles() -> list[str]:
        (plot,) = inplace.drawn_plots(view.panes["field"])
        return [m.title for m in plot.handles["plot"].right if isinstance(m, ColorBar)]

    wait(lambda: any("displacement" in t for t in bar_titles()), timeout=60)
    view.quantity.value = "velocity"
    wait(lambda: view.computed["response"].quantity == "velocity")
    wait(lambda: any("velocity" in t for t in bar_titles()), timeout=60)
    assert len(bar_titles()) == 1
