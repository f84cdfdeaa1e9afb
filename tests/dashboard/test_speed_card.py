"""The speed card's slider handle always ends on the speed being computed.

The browser's handle and the server's speed are two copies of one input. Bokeh sends only
changes and never echoes a browser's own change back, so the server must push every speed that
did not come from the handle, and must re-send a handle value that may predate such a push.
These tests drive the card's Bokeh model as the browser does (patches from a client ``setter``)
and read what the server sends back (the document's change events with another setter)."""

from __future__ import annotations

import panel as pn
import pytest
from bokeh.document import Document
from bokeh.document.events import ModelChangedEvent

from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import DataStore
from rail_dyn.dashboard.views.sidebar import SpeedCard

CLIENT = object()
"""The browser session (the ``setter`` of the patches it sends)."""


@pytest.fixture(autouse=True)
def _reset_panel():
    yield
    pn.state.reset()


@pytest.fixture
def card():
    st = DashboardState(speed_kmh=150.0)
    st.site.param.update(foundation="winkler", winkler_k=5e7)
    store = DataStore(st, autostart=False)
    yield SpeedCard(store=store)
    store.close()


class Browser:
    """The handle's model in a document; records the values the server sends to the browser."""

    def __init__(self, card: SpeedCard) -> None:
        self.doc = Document()
        self.model = card.slider.get_root(self.doc)
        self.doc.add_root(self.model)
        self.sent: list[float] = []
        self.doc.on_change(self._record)

    def _record(self, event) -> None:
        if (isinstance(event, ModelChangedEvent) and event.model is self.model
                and event.attr == "value" and event.setter is not CLIENT):
            self.sent.append(float(event.new))

    def release(self, value: float) -> None:
        """The user lets go of the handle at ``value`` (km/h): the browser's patch."""
        self.model.set_from_json("value", value, setter=CLIENT)
        self.model.set_from_json("value_throttled", value, setter=CLIENT)

    @property
    def shown(self) -> float:
        """What the handle shows: the last value the server sent after the user's last move
        (``model.value`` once the browser has applied everything it was sent)."""
        return self.sent[-1] if self.sent else float(self.model.value)


def test_a_typed_speed_equal_to_the_last_release_moves_the_handle_back(card):
    """Released at 185, an upload moves the handle to 120, then 185 is typed: the handle must
    show 185 (it stayed at 120 while 185 was computed: the echo compared with the stale
    ``value_throttled`` of the release)."""
    browser = Browser(card)
    st = card.store.state
    browser.release(185.0)
    assert st.speed_kmh == 185.0
    st.speed_kmh = 120.0  # e.g. an uploaded scenario
    assert browser.sent[-1] == 120.0
    st.speed_kmh = 185.0  # typed
    assert browser.sent[-1] == 185.0
    assert card.slider.value == st.speed_kmh == 185.0


def test_a_handle_value_sent_before_a_push_arrived_is_sent_back(card):
    """An upload pushes 160 km/h while the user's arrow key (120 → 121) is on its way: the
    server computes 121, so the browser must end on 121, not on the 160 it receives after its
    own key press (the consistency test's sequence 13)."""
    browser = Browser(card)
    st = card.store.state
    browser.release(120.0)
    n = len(browser.sent)
    st.speed_kmh = 160.0  # the upload's push, still on its way to the browser
    browser.release(121.0)  # the key press, sent while the handle showed 120
    assert st.speed_kmh == 121.0
    assert browser.sent[n:][0] == 160.0
    assert browser.sent[-1] == 121.0, browser.sent  # the last word the browser hears


def test_a_release_long_after_a_push_is_not_echoed(card, monkeypatch):
    """Outside the resync window the handle's own values are not sent back (an echo would
    pull a handle the user is still moving back to an older value)."""
    import rail_dyn.dashboard.views.sidebar as sidebar

    monkeypatch.setattr(sidebar, "SLIDER_RESYNC_S", 0.0)
    browser = Browser(card)
    st = card.store.state
    st.speed_kmh = 160.0
    n = len(browser.sent)
    browser.release(161.0)
    browser.release(162.0)
    assert st.speed_kmh == 162.0
    assert browser.sent[n:] == []


class EventLoop:
    """A served session's document as far as the handle uses it: callbacks scheduled on the
    event loop run only when :meth:`run` says so (a loop held up by other work)."""

    def __init__(self) -> None:
        self.timeouts: list = []
        self.ticks: list = []

    def add_timeout_callback(self, fn, ms):  # noqa: ANN001, ANN201 - Bokeh's signature
        self.timeouts.append((ms, fn))

    def add_next_tick_callback(self, fn):  # noqa: ANN001, ANN201
        self.ticks.append(fn)

    def run(self) -> None:
        """The loop comes back: due timeouts, then the next-tick callbacks they scheduled."""
        timeouts, self.timeouts = self.timeouts, []
        for _, fn in timeouts:
            fn()
        ticks, self.ticks = self.ticks, []
        for fn in ticks:
            fn()


def test_served_the_window_stays_open_until_the_loop_ran_its_closing_callback(card,
                                                                              monkeypatch):
    """Served, the resend window closes by a callback the push scheduled, not by the clock at
    the release: a release handled after a server held up for longer than the window (its
    closing callback not run yet) is still sent back; after the callback it is not."""
    import rail_dyn.dashboard.views.sidebar as sidebar

    loop = EventLoop()
    monkeypatch.setattr(sidebar, "served_document", lambda: loop)
    monkeypatch.setattr(sidebar, "SLIDER_RESYNC_S", 0.0)  # the clock alone would say: closed
    browser = Browser(card)
    st = card.store.state
    st.speed_kmh = 160.0  # the push
    assert [ms for ms, _ in loop.timeouts] == [0]
    n = len(browser.sent)
    browser.release(161.0)  # arrived before the loop ran the closing callback
    assert st.speed_kmh == 161.0
    assert browser.sent[-1] == 161.0 and len(browser.sent) > n
    loop.run()  # the window closes
    n = len(browser.sent)
    browser.release(162.0)
    assert st.speed_kmh == 162.0
    assert browser.sent[n:] == []


def test_served_a_later_push_keeps_its_window_open(card, monkeypatch):
    """The closing callback of an older push leaves a newer push's window open."""
    import rail_dyn.dashboard.views.sidebar as sidebar

    loop = EventLoop()
    monkeypatch.setattr(sidebar, "served_document", lambda: loop)
    browser = Browser(card)
    st = card.store.state
    st.speed_kmh = 160.0
    first = loop.timeouts.pop()
    st.speed_kmh = 170.0
    loop.timeouts.insert(0, first)
    first[1]()  # the first push's timeout; its next tick is queued
    for fn in loop.ticks:
        fn()
    loop.ticks.clear()
    n = len(browser.sent)
    browser.release(171.0)
    assert browser.sent[n:] and browser.sent[-1] == 171.0


def test_served_an_echo_keeps_the_window_open_for_the_releases_sent_before_it_arrived(
        card, monkeypatch):
    """A typed 120 km/h, then arrow keys 119, 118, 117, 116: the echoes of 119 and 118 reach
    the browser after its handle is at 116 and pull it back, so the releases 117 and 116 (sent
    before those echoes arrived) must be echoed too, even when the push's own window has
    closed meanwhile. Otherwise the handle stays at 118 while 116 is computed (the consistency
    test's seed 2, sequence 3: "the speed handle shows 118 km/h but the typed line speed is
    116 km/h" for 120 s). An echo is a push: it opens a window of its own."""
    import rail_dyn.dashboard.views.sidebar as sidebar

    loop = EventLoop()
    monkeypatch.setattr(sidebar, "served_document", lambda: loop)
    browser = Browser(card)
    st = card.store.state
    st.speed_kmh = 120.0  # typed: the push
    browser.release(119.0)
    browser.release(118.0)
    _, close_push = loop.timeouts.pop(0)  # the push's window closes, the echoes' windows not
    close_push()
    for fn in loop.ticks:
        fn()
    loop.ticks.clear()
    browser.release(117.0)
    browser.release(116.0)
    assert st.speed_kmh == 116.0
    assert browser.sent[-1] == 116.0, browser.sent  # the last word the browser hears
