"""The freshness marks of a submission: deferred past the hand-over to the worker, coalesced,
and drawn by a tag whose model gets only its text.

- ``DataStore.soon`` runs each asked-for function once, after the event being handled (the
  ``defer`` the app passes: the document's next tick), and a submission's job is with the
  executor before any view has marked its panes "updating…".
- ``TagPane`` shows the same HTML an HTML pane would (escaped in the model, as Panel's pane
  sends it) and sends nothing for an unchanged text.
"""

from __future__ import annotations

import html

import panel as pn
import pytest
from bokeh.document import Document
from fakes import Later

from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import DataStore
from rail_dyn.dashboard.views.base import StoreView, TagPane


@pytest.fixture(autouse=True)
def _reset_panel():
    yield
    pn.state.reset()


class Executor:
    """Records the submitted jobs, runs none."""

    def __init__(self, log: list) -> None:
        self.log = log

    def submit(self, fn) -> None:
        self.log.append("job")


class Marks(StoreView):
    def __init__(self, log: list, **params) -> None:
        super().__init__(**params)
        self.log = log

    def mark(self) -> None:
        self.log.append("mark")


def test_submission_reaches_the_executor_before_the_views_mark():
    log: list = []
    later = Later()
    store = DataStore(DashboardState(), autostart=False, executor=Executor(log), defer=later)
    views = [Marks(log, store=store) for _ in range(3)]
    store.state.speed_kmh = store.state.speed_kmh + 7.0  # a new snapshot → submit
    assert log == ["job"]  # handed over; no mark yet
    assert len(later.queued) == 1  # one deferred call for every view's mark
    later.run()
    assert log == ["job", "mark", "mark", "mark"]
    assert views and later.queued == []


def test_soon_coalesces_equal_calls():
    later = Later()
    store = DataStore(DashboardState(), autostart=False, executor=Executor([]), defer=later)
    calls: list = []
    f = lambda: calls.append("f")  # noqa: E731
    g = lambda: calls.append("g")  # noqa: E731
    store.soon(f)
    store.soon(g)
    store.soon(f)
    assert len(later.queued) == 1
    later.run()
    assert calls == ["f", "g"]
    store.soon(g)  # a later event: deferred again
    later.run()
    assert calls == ["f", "g", "g"]


def test_tag_pane_sends_only_changed_text():
    text = '<div class="rd-fp" data-fp="abc" data-state="current">inputs abc</div>'
    tag = TagPane(text, css_classes=["rd-fp-pane"])
    doc = Document()
    doc.add_root(pn.Column(tag).get_root(doc))
    assert tag.object == text and tag.model.text == html.escape(text)
    events: list = []
    doc.on_change(events.append)
    tag.object = text
    assert events == []
    new = text.replace("current", "updating")
    tag.object = new
    assert [(e.attr, e.new) for e in events] == [("text", html.escape(new))]
    # the same markup Panel's HTML pane would send for it
    ref = pn.pane.HTML(new)
    rdoc = Document()
    model = ref.get_root(rdoc)
    assert model.text == tag.model.text
