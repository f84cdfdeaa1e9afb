"""No legend of the Ground tab covers its data (issue 9): drawn into a Bokeh document as on the
page — the empty first frames, then the published field, histories and PPV of a result, then
more receivers (drawn in place) — each plot's legend sits in the panel below its frame, never in
the frame (Bokeh's ``center``), and lists every drawn entry."""

from __future__ import annotations

import holoviews as hv
import panel as pn
import pytest
from bokeh.document import Document
from bokeh.models import Legend
from fakes import wait

from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import DataStore
from rail_dyn.dashboard.views import inplace
from rail_dyn.dashboard.views.ground import GroundView
from rail_dyn.ground import plots as gplots

hv.extension("bokeh")


@pytest.fixture(autouse=True)
def _reset_panel():
    yield
    pn.state.reset()


@pytest.fixture(scope="module")
def ledsgaard_store():
    """The dashboard's default site at 185 km/h, above its slowest R and S speeds (the field
    shows Mach lines, each with a legend entry)."""
    store = DataStore(DashboardState(speed_kmh=185.0))
    wait(lambda: store.result is not None and not store.busy and not store.result.coarse)
    yield store
    store.close()


def figure(view: GroundView, name: str):
    (plot,) = inplace.drawn_plots(view.panes[name])
    return plot.handles["plot"]


def legend_below(view: GroundView, name: str) -> Legend:
    """The one legend of a drawn Ground plot: below the frame, none over the data."""
    fig = figure(view, name)
    inside = [m for m in fig.center if isinstance(m, Legend) and m.items]
    assert not inside, f"{name}: a legend inside the plot frame covers the data"
    beside = [m for side in ("above", "left", "right") for m in getattr(fig, side)
              if isinstance(m, Legend) and m.items]
    assert not beside, name
    (legend,) = [m for m in fig.below if isinstance(m, Legend)]
    return legend


def labels(legend: Legend) -> list[str]:
    return [item.label.value for item in legend.items
            if item.visible and any(r.visible for r in item.renderers)]


def test_ground_legends_sit_below_the_frames(ledsgaard_store):
    view = GroundView(store=ledsgaard_store)
    doc = Document()
    doc.add_root(view.__panel__().get_root(doc))
    fingerprint = ledsgaard_store.result.fingerprint
    wait(lambda: view.computed is not None and view.computed["fingerprint"] == fingerprint)

    def published() -> bool:
        return len(labels(legend_below(view, "histories"))) == 5

    wait(published, timeout=60)
    field = labels(legend_below(view, "field"))
    assert field[0] == "axles" and [lab[0] for lab in field[1:]] == ["R", "S"]
    assert labels(legend_below(view, "histories")) == [
        f"y = {d} m" for d in (0, 5, 10, 20, 40)]
    assert labels(legend_below(view, "ppv")) == ["PPV", "max 1 s running RMS"]
    for name in view.panes:
        assert legend_below(view, name).orientation == "horizontal", name
    # more receivers than one row holds: the histories' legend wraps into rows of five
    view.distances.value = "0,2.5,5,10,20,40,80"
    wait(lambda: len(view.computed["table"]) == 7)
    wait(lambda: len(labels(legend_below(view, "histories"))) == 7, timeout=60)
    legend = legend_below(view, "histories")
    assert legend.ncols == gplots.RECEIVER_LEGEND_COLUMNS
    assert sorted(labels(legend)) == sorted(
        f"y = {d:g} m" for d in (0, 2.5, 5, 10, 20, 40, 80))
    for name in ("field", "ppv"):
        legend_below(view, name)
