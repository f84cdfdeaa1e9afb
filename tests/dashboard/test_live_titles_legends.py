"""Every live plot shows its title, and no legend covers the data: the DAF, peaks and dispersion
legends sit above the plot frame, outside it.

The live plots are composed maps (``curves * speed marker * pinned case``): HoloViews drops an
overlay's own options when overlays are multiplied, which once left the snapshot, DAF and peaks
plots without a title and put their legends inside the frame, over the peak-up and modal curves.
Drawn into a Bokeh document as on the page, for a result and then a speed change (drawn in
place), and with a pinned case."""

from __future__ import annotations

import holoviews as hv
import panel as pn
import pytest
from bokeh.document import Document
from bokeh.models import Legend

from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import Computation, DataStore
from rail_dyn.dashboard.views import inplace
from rail_dyn.dashboard.views.teaching import TeachingLiveView

hv.extension("bokeh")

TITLES = {
    "snapshot": "Deflection in the train frame at {v} km/h",
    "history": "History at the observation point",
    "spectrum": "Spectrum at the observation point",
    "daf": "Dynamic amplification factor",
    "peaks": "Peak displacement versus speed",
    "dispersion": "Dispersion diagram (dotted: softest layer)",
}
LEGEND_ABOVE = ("daf", "peaks", "dispersion")


@pytest.fixture(autouse=True)
def _reset_panel():
    yield
    pn.state.reset()


@pytest.fixture(scope="module")
def ledsgaard_results():
    st = DashboardState(speed_kmh=185.0)
    first = Computation(st.inputs).run()
    st.speed_kmh = 150.0
    return first, Computation(st.inputs).run()


def figures(view: TeachingLiveView) -> dict:
    out = {}
    for name in TITLES:
        (plot,) = inplace.drawn_plots(view.panes[name])
        out[name] = plot.handles["plot"]
    return out


def check(view: TeachingLiveView, speed_kmh: int) -> None:
    for name, fig in figures(view).items():
        want = TITLES[name].format(v=speed_kmh)
        assert fig.title.text.startswith(want), (name, fig.title.text)
        inside = [m for m in fig.center if isinstance(m, Legend) and m.items]
        assert not inside, f"{name}: a legend inside the plot frame covers the data"
        if name in LEGEND_ABOVE:
            above = [m for m in fig.above if isinstance(m, Legend)]
            assert above and any(i.visible for i in above[0].items), name


def test_titles_and_legends_of_every_live_plot(ledsgaard_results):
    first, second = ledsgaard_results
    view = TeachingLiveView(store=DataStore(DashboardState(), autostart=False))
    doc = Document()
    doc.add_root(view.__panel__().get_root(doc))
    view.render(first)
    check(view, 185)
    view.render(second)  # a speed change: drawn in place
    check(view, 150)
    view.store.result = second
    assert view.pin() is not None
    check(view, 150)
