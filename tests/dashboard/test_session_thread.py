"""The served dispatcher and deferrer (``views.base``): a worker's publication reaches the Bokeh
document only on the session's thread, in the order it was dispatched.

Why it matters: Bokeh's ``Document.hold``/``unhold`` are not thread-safe against a worker's
``add_next_tick_callback``. A "callback added" event appended by the worker while the session
thread swaps the held events is lost: the callback is registered and never scheduled, the
publication never runs and the page stays "updating…" for good (a CI run of the consistency
test). Here a real Bokeh document with a stand-in session context and a real Tornado loop.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading

import panel as pn
import pytest
from bokeh.document import Document
from panel.io.state import set_curdoc

from rail_dyn.dashboard.views.base import session_deferrer, session_dispatcher


class _Context:
    """Stands in for Bokeh's session context: a served document has one."""


@pytest.fixture
def served(monkeypatch):
    """(document, the calls into its callback manager as (thread id, callback), run the
    event loop's pending callbacks) on a fresh asyncio loop of this thread."""
    loop = asyncio.new_event_loop()
    asyncio.set_event_loop(loop)
    ctx = _Context()
    doc = Document()
    doc._session_context = lambda: ctx
    calls: list[tuple[int, object]] = []
    add = doc.callbacks.add_session_callback

    def recorded(callback_obj, callback, one_shot):
        calls.append((threading.get_ident(), callback_obj))
        return add(callback_obj, callback, one_shot)

    monkeypatch.setattr(doc.callbacks, "add_session_callback", recorded)
    # pn.io.hold on a stand-in context would look for a real server session
    monkeypatch.setattr(pn.io, "hold", lambda *a, **k: contextlib.nullcontext())

    def spin() -> None:
        for _ in range(3):
            loop.run_until_complete(asyncio.sleep(0))

    try:
        yield doc, calls, spin
    finally:
        asyncio.set_event_loop(None)
        loop.close()


def test_a_worker_dispatch_touches_the_document_only_on_the_session_thread(served):
    doc, calls, spin = served
    with set_curdoc(doc):
        dispatch = session_dispatcher()
    main = threading.get_ident()
    ran: list[tuple[int, int]] = []

    def worker() -> None:
        for i in range(40):
            dispatch(lambda i=i: ran.append((i, threading.get_ident())))

    t = threading.Thread(target=worker)
    t.start()
    t.join()
    assert calls == [] and ran == []  # the worker only handed the calls to the event loop
    spin()
    assert [ident for ident, _ in calls] == [main] * 40
    for _, cb in calls:  # Bokeh's session would run them in this order, with the lock
        cb.callback()
    assert ran == [(i, main) for i in range(40)]


def test_a_session_thread_dispatch_runs_at_once(served):
    """Inside the session's own event (Panel: the document is unblocked) ``fn`` runs at once,
    without a hold (a slider's echo must go out with its event)."""
    doc, calls, spin = served
    with set_curdoc(doc):
        dispatch = session_dispatcher()
        ran: list[int] = []
        dispatch(lambda: ran.append(1))
    assert ran == [1] and calls == []


def test_a_closed_session_drops_the_dispatch(served):
    doc, calls, spin = served
    with set_curdoc(doc):
        dispatch = session_dispatcher()
    t = threading.Thread(target=lambda: dispatch(lambda: None))
    t.start()
    t.join()
    doc._session_context = None  # the session ended before the loop ran the hand-over
    spin()
    assert calls == []


def test_the_deferrer_from_a_worker_hands_over_too(served):
    doc, calls, spin = served
    with set_curdoc(doc):
        defer = session_deferrer(delay_s=0.0)
    t = threading.Thread(target=lambda: defer(lambda: None))
    t.start()
    t.join()
    assert calls == []
    spin()
    assert [ident for ident, _ in calls] == [threading.get_ident()]
