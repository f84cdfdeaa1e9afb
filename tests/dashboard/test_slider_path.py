"""The slider path's shortcuts (session 13) change when things reach the page, never what it
shows:

- the "updating…" marks of new inputs are deferred; when the result's publication marked the
  panes first, the deferred marks are skipped, and when the result is late they still come;
- a pane's dimming is set on its Bokeh models directly, and a later render of the layout shows
  the same dimming;
- a hidden speed slider (the presenter's) takes the speed when it is shown;
- the speed slider's changes are processed without Panel's 50 ms server-side debounce;
- the live line plots keep a fixed left border, so a speed move cannot change their inner width.
"""

from __future__ import annotations

import re

import holoviews as hv
import numpy as np
import panel as pn
import param
import pytest
from bokeh.document import Document
from bokeh.models import ColumnDataSource, Span
from fakes import Jobs, Later

from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import Computation, DataStore
from rail_dyn.dashboard.views import live
from rail_dyn.dashboard.views.base import STALE_OPACITY, PaneFrame, StoreView
from rail_dyn.dashboard.views.headline import HeadlineView
from rail_dyn.dashboard.views.sidebar import SpeedHandle, SpeedSlider
from rail_dyn.dashboard.views.teaching import TeachingLiveView

hv.extension("bokeh")


@pytest.fixture(autouse=True)
def _reset_panel():
    yield
    pn.state.reset()


class Counting(HeadlineView):
    """The headline view (real panes and tags), counting its mark() calls."""

    def __init__(self, **params) -> None:
        self.marks = 0
        super().__init__(**params)

    def mark(self) -> None:
        self.marks += 1
        super().mark()


def states(view: StoreView) -> set[str]:
    return {re.search(r'data-state="(\w+)"', f.tag.object).group(1) for f in view.frames}


def served_store() -> tuple[DataStore, Later, Jobs, Counting]:
    """A Winkler-bed store (quick to compute) with its first result shown."""
    st = DashboardState(speed_kmh=150.0)
    st.site.param.update(foundation="winkler", winkler_k=5e7)
    later, jobs = Later(), Jobs()
    store = DataStore(st, autostart=False, executor=jobs, defer=later)
    view = Counting(store=store)
    store.submit(st.inputs)
    jobs.run()
    later.run()
    assert states(view) == {"current"}
    return store, later, jobs, view


def test_deferred_marks_are_skipped_when_the_result_came_first():
    store, later, jobs, view = served_store()
    before = view.marks
    store.state.speed_kmh = 151.0  # a speed move: submitted, marks deferred
    assert len(later.queued) == 1 and len(jobs.jobs) == 1
    jobs.run()  # the result is published before the marks' timer
    assert store.result.fingerprint == store.inputs.fingerprint
    assert view.marks == before + 1  # the publication marked the panes
    assert states(view) == {"current"}
    later.run()
    assert view.marks == before + 1  # the deferred marks found nothing to do
    assert states(view) == {"current"}


def test_deferred_marks_come_when_the_result_is_late():
    store, later, jobs, view = served_store()
    before = view.marks
    store.state.speed_kmh = 152.0
    later.run()  # the timer first: the result is still being computed
    assert view.marks == before + 1
    assert states(view) == {"updating"}  # never silently old
    jobs.run()
    assert states(view) == {"current"}
    # a second move: the last marks' state is not this one, so its marks run again
    store.state.speed_kmh = 153.0
    later.run()
    assert states(view) == {"updating"}
    jobs.run()
    later.run()
    assert states(view) == {"current"}


def test_invalid_input_marks_come_after_a_result():
    store, later, jobs, view = served_store()
    store.state.speed_kmh = 154.0
    jobs.run()
    later.run()
    store.state.site.layers.loc[0, "rho"] = 0.0  # invalid: errors change, no submission
    store.state.site.foundation = "layered"
    assert store.state.errors
    later.run()
    assert states(view) == {"invalid"}


def test_dimming_on_the_models_and_in_a_later_render():
    st = DashboardState(speed_kmh=150.0)
    st.site.param.update(foundation="winkler", winkler_k=5e7)
    store = DataStore(st, autostart=False)
    res = Computation(st.inputs).run()
    frame = PaneFrame("demo", pn.pane.Markdown("x"))
    doc = Document()
    model = frame.layout.get_root(doc)
    doc.add_root(model)
    frame.shown = res
    store.param.update(inputs=res.inputs, result=res)
    frame.mark(store)
    assert model.styles.get("opacity") == "1"
    store.param.update(inputs=res.inputs.with_speed(res.inputs.speed + 1.0))
    events: list = []
    doc.on_change(events.append)
    frame.mark(store)
    assert model.styles.get("opacity") == STALE_OPACITY
    assert frame.layout.styles.get("opacity") == STALE_OPACITY
    assert [getattr(e, "attr", None) for e in events].count("styles") == 1
    events.clear()
    frame.mark(store)  # unchanged: nothing to the page
    assert events == []
    other = frame.layout.get_root(Document())  # a tab drawn again: the same dimming
    assert other.styles.get("opacity") == STALE_OPACITY
    store.param.update(inputs=res.inputs)
    frame.mark(store)
    assert model.styles.get("opacity") == other.styles.get("opacity") == "1"


def test_hidden_slider_takes_the_speed_when_shown():
    st = DashboardState(speed_kmh=150.0)
    shown = SpeedSlider(start=5.0, end=500.0, step=1.0, value=150.0)
    hidden = pn.widgets.FloatSlider(start=20.0, end=400.0, step=1.0, value=150.0, visible=False)
    SpeedHandle(shown, st)
    SpeedHandle(hidden, st)
    with param.edit_constant(shown):
        shown.value_throttled = 171.0  # a release of the visible slider
    assert st.speed_kmh == 171.0 and shown.value == 150.0  # (the browser moved it itself)
    assert hidden.value == 150.0  # not pushed while hidden
    st.speed_kmh = 90.0  # typed
    assert shown.value == 90.0 and hidden.value == 150.0
    hidden.visible = True
    assert hidden.value == 90.0  # shown: the speed in use
    st.speed_kmh = 95.0
    assert hidden.value == 95.0  # visible: pushed at once
    hidden.visible = False
    hidden.visible = True
    assert hidden.value == 95.0


class FakeServedDoc:
    """Just enough of a served Bokeh document for Panel's ``_server_change``."""

    session_context = True

    def __init__(self) -> None:
        self.timeouts: list = []
        self.next_ticks: list = []

    def add_timeout_callback(self, cb, ms) -> None:
        self.timeouts.append(ms)

    def add_next_tick_callback(self, cb) -> None:
        self.next_ticks.append(cb)


@pytest.mark.parametrize("attr", ["value", "value_throttled"])
def test_speed_slider_changes_skip_panels_debounce(monkeypatch, attr):
    """Panel holds a browser change for ``_debounce`` ms before processing it, except the
    widget's ``_priority_changes`` (scheduled at once through ``state.execute``). The plain
    slider shows the hold; the speed slider does not wait for it."""
    scheduled: list = []
    monkeypatch.setattr(pn.state, "execute",
                        lambda cb, schedule="auto": scheduled.append(schedule))
    plain, fast = pn.widgets.FloatSlider(), SpeedSlider()
    doc_plain, doc_fast = FakeServedDoc(), FakeServedDoc()
    plain._server_change(doc_plain, "ref", None, attr, 1.0, 2.0)
    assert doc_plain.timeouts == [plain._debounce] and plain._debounce > 0
    fast._server_change(doc_fast, "ref", None, attr, 1.0, 2.0)
    assert doc_fast.timeouts == [] and scheduled == [True]
    pn.state._change_callbacks.clear()


def test_speed_slider_moves_leave_panels_busy_counter_alone():
    """A plain slider's change counts for Panel's busy state while it is processed; the speed
    slider's do not (no indicator shows it, and the counter cost the session thread ~3 ms per
    move). A speed move still reaches its watchers."""
    seen: dict[str, list] = {"plain": [], "fast": []}
    plain, fast = pn.widgets.FloatSlider(), SpeedSlider()
    for name, w in (("plain", plain), ("fast", fast)):
        def record(*events, name=name):  # (a batch: one call with every event)
            seen[name].extend((e.name, e.new, list(pn.state._busy_counter)) for e in events)
        w.param.watch(record, ["value", "value_throttled"])
    plain._process_events({"value": 2.0, "value_throttled": 2.0})
    fast._process_events({"value": 3.0, "value_throttled": 3.0})
    assert [n for n, _, _ in seen["plain"]] == ["value", "value_throttled"]
    assert all(busy for _, _, busy in seen["plain"])  # counted while processed
    assert [(n, v) for n, v, _ in seen["fast"]] == [("value", 3.0), ("value_throttled", 3.0)]
    assert all(busy == [] for _, _, busy in seen["fast"])
    assert pn.state._busy_counter == []


def test_live_line_plots_have_the_fixed_left_border():
    st = DashboardState(speed_kmh=150.0)
    st.site.param.update(foundation="winkler", winkler_k=5e7)
    store = DataStore(st, autostart=False)
    view = TeachingLiveView(store=store)
    doc = Document()
    doc.add_root(view.__panel__().get_root(doc))
    view.render(Computation(st.inputs).run())
    for name in ("snapshot", "history", "spectrum", "daf", "peaks"):
        figs = [p.handles["plot"] for p, _ in view.panes[name]._plots.values()]
        assert figs, name
        for fig in figs:
            assert fig.min_border_left == live.AXIS_BORDER_PX, name


def _speed_free_panes(view, names=("daf", "peaks", "dispersion")) -> dict:
    """Per pane: every source's data, every Span's location, the axis ranges."""
    out = {}
    for name in names:
        for plot, _ in view.panes[name]._plots.values():
            fig = plot.handles["plot"]
            out[name] = {
                "data": sorted(((tuple(sorted(s.data)), tuple(np.asarray(s.data[c]).tolist()
                                                               for c in sorted(s.data)))
                                for s in fig.select({"type": ColumnDataSource})), key=repr),
                "spans": sorted(repr(s.location) for s in fig.select({"type": Span})),
                "x": (fig.x_range.start, fig.x_range.end),
                "y": (fig.y_range.start, fig.y_range.end)}
    return out


def test_speed_marks_moved_by_data_equal_holoviews_update():
    """The speed marks of the DAF, peaks and dispersion plots moved by data only (Span location,
    the speed line's source) give the page what HoloViews' ``update_frame`` of their subplots
    gives, for every speed of a sequence (one outside the sweep's range: the full event)."""
    st = DashboardState(speed_kmh=185.0)
    speeds = (186.0, 150.0, 151.0, 320.0, 90.0)
    res = [Computation(st.inputs).run()]
    for v in speeds:
        st.speed_kmh = v
        res.append(Computation(st.inputs).run())
    views, moved = [], []
    for by_data in (True, False):
        store = DataStore(DashboardState(), autostart=False)
        view = TeachingLiveView(store=store)
        doc = Document()
        doc.add_root(view.__panel__().get_root(doc))
        if by_data:
            orig = view._move_mark_in_place

            def spy(*args, orig=orig):
                ok = orig(*args)
                moved.append(ok)
                return ok

            view._move_mark_in_place = spy
        else:
            view._move_mark_in_place = lambda *args: False
        view.render(res[0])
        views.append(view)
    for r in res[1:]:
        for view in views:
            view.store.param.update(inputs=r.inputs)  # the marks move ahead of the result
            view.mark()
        a, b = (_speed_free_panes(v) for v in views)
        assert a == b, r.inputs.speed
        for view in views:
            view.render(r)
            view.mark()
        assert _speed_free_panes(views[0]) == _speed_free_panes(views[1]) == a
    # the data route was taken (the VLines and the speed line) but where the speed line was
    # still the empty one of the first draw: filling it changes its legend (HoloViews)
    assert len(moved) >= 3 * len(speeds) - 3 and all(moved[3:]), moved
