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
import concurrent.futures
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
    """(document, the calls into its callback manager as (thread id, callback object),
    ``on_loop(fn)``: run ``fn`` on the event loop's thread and return its value, that
    thread's id). The loop runs on a thread of its own, as the server's does: the test's
    thread may have a running loop of its own (Playwright's, in a whole-suite run)."""
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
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

    def on_loop(fn):
        done: concurrent.futures.Future = concurrent.futures.Future()

        def run() -> None:
            try:
                done.set_result(fn())
            except BaseException as err:  # noqa: BLE001 - handed to the test's thread
                done.set_exception(err)

        loop.call_soon_threadsafe(run)
        return done.result(timeout=30)

    on_loop.post = lambda fn: loop.call_soon_threadsafe(fn)  # without waiting for it
    try:
        yield doc, calls, on_loop, thread.ident
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(10)
        loop.close()


def _make(factory, doc, on_loop, **kwargs):
    """The dispatcher or deferrer as ``create_app`` makes it: on the session's thread."""
    def make():
        with set_curdoc(doc):
            return factory(**kwargs)
    return on_loop(make)


def _from_worker(fn) -> None:
    t = threading.Thread(target=fn)
    t.start()
    t.join()


def _drain(on_loop) -> None:
    """Let the loop run what was handed to it (callbacks run in the order they were added)."""
    for _ in range(3):
        on_loop(lambda: None)


def test_a_worker_dispatch_touches_the_document_only_on_the_session_thread(served):
    doc, calls, on_loop, session = served
    dispatch = _make(session_dispatcher, doc, on_loop)
    ran: list[tuple[int, int]] = []
    handed = threading.Event()

    def worker() -> None:
        for i in range(40):
            dispatch(lambda i=i: ran.append((i, threading.get_ident())))
        # nothing of the document was called from this thread
        assert all(ident != threading.get_ident() for ident, _ in calls)
        handed.set()

    _from_worker(worker)
    assert handed.is_set()
    _drain(on_loop)
    assert [ident for ident, _ in calls] == [session] * 40
    on_loop(lambda: [cb.callback() for _, cb in calls])  # as Bokeh's session runs them
    assert ran == [(i, session) for i in range(40)]


def test_a_session_thread_dispatch_runs_at_once(served):
    """Inside the session's own event (Panel: the document is unblocked) ``fn`` runs at once,
    without a hold (a slider's echo must go out with its event)."""
    doc, calls, on_loop, session = served
    dispatch = _make(session_dispatcher, doc, on_loop)
    ran: list[int] = []

    def event() -> None:
        with set_curdoc(doc):
            dispatch(lambda: ran.append(threading.get_ident()))

    on_loop(event)
    assert ran == [session] and calls == []


def test_a_closed_session_drops_the_dispatch(served):
    doc, calls, on_loop, session = served
    dispatch = _make(session_dispatcher, doc, on_loop)
    release = threading.Event()
    on_loop.post(lambda: release.wait(30))  # the session thread is busy meanwhile
    _from_worker(lambda: dispatch(lambda: None))
    doc._session_context = None  # the session ended before the loop ran the hand-over
    release.set()
    _drain(on_loop)
    assert calls == []


def test_the_deferrer_from_a_worker_hands_over_too(served):
    doc, calls, on_loop, session = served
    defer = _make(session_deferrer, doc, on_loop, delay_s=0.0)
    _from_worker(lambda: defer(lambda: None))
    _drain(on_loop)
    assert [ident for ident, _ in calls] == [session]
