"""Base of every view: the store reference and the freshness tag each result pane carries.

A pane shows data of exactly one snapshot. Its tag holds that snapshot's fingerprint in the DOM
(``<div class="rd-fp" data-pane=… data-fp=… data-state=…>``) and says, visibly, when the
inputs on screen have moved on: "updating…" (dimmed) while the new result is computed, "not
updated: invalid input" while an input is invalid, "first result, refining…" for the
quick first result of a new case (:attr:`~rail_dyn.dashboard.store.CaseResult.pending`).
"""

from __future__ import annotations

import contextlib
import html
import logging
import threading
import weakref
from collections.abc import Callable, Iterator
from typing import Any

import panel as pn
import param
from panel.io.state import set_curdoc
from panel.models import HTML as HTMLModel
from tornado.ioloop import IOLoop

from ..store import CaseResult, DataStore, run_now

log = logging.getLogger("rail_dyn.dashboard")

STALE_OPACITY = "0.45"
"""Opacity of a pane whose data belong to an older snapshot."""

STATE_TEXT = {"current": "inputs {fp}", "updating": "updating… (shows inputs {fp})",
              "invalid": "not updated: invalid input (shows inputs {fp})",
              "coarse": "first result, refining… ({fp})",
              "empty": "computing…",
              "pending": "drawn when this tab is opened (shows inputs {fp})"}
STATE_COLOR = {"current": "#888", "updating": "#b35900", "invalid": "#b00020",
               "coarse": "#b35900", "empty": "#b35900",
               "pending": "#b35900"}


@contextlib.contextmanager
def graph_freeze(doc: Any) -> Iterator[None]:
    """Hold back Bokeh's model-graph recomputation of ``doc`` while the body runs, and run it
    once at the end **only if the model graph changed** (a model property set to a value that
    references models, which Bokeh reports through ``doc.models.invalidate()``, or a root added
    or removed).

    ``doc.models.freeze()`` recomputes at every exit whether or not the graph changed: a walk
    of every model of the page (~650 here, 60–100 ms of server CPU), while a speed change only
    sets numbers and arrays (ColumnDataSource data, range bounds, HTML text), which reference
    no models. Inside the body, nested ``freeze()`` blocks (HoloViews wraps each plot update in
    one) no longer recompute on their own, as with one outer ``freeze()``. Already frozen by
    someone else: that freeze's exit recomputes, nothing to do here."""
    models = doc.models
    if models._freeze_count:  # (Bokeh keeps the freeze depth in this private counter)
        yield
        return
    changed = False
    invalidate = models.invalidate

    def note_change() -> None:
        nonlocal changed
        changed = True
        invalidate()  # frozen: Bokeh does nothing until the count drops to zero

    roots = list(doc.roots)
    models.invalidate = note_change
    models._push_freeze()
    try:
        yield
    finally:
        del models.invalidate  # back to the class's method
        models._freeze_count -= 1
        if models._freeze_count == 0 and (changed or list(doc.roots) != roots):
            models.recompute()


def session_dispatcher() -> Callable[[Callable[[], None]], None]:
    """``dispatch(fn)`` that runs ``fn`` on the current session's thread, in call order.

    Served, that is the Bokeh document's event loop, where Panel processes this session's
    widget events (when served without ``--num-threads``) and may change the page's models
    directly: from the event loop ``fn`` runs at once; from any other thread (the workers of
    :data:`~rail_dyn.dashboard.compute.EXECUTOR`) it is handed to the event loop with
    Tornado's thread-safe ``IOLoop.add_callback``, and there queued as a next-tick callback
    of the document (``pn.state.execute``), which runs it with the document lock. ``param``
    objects are not thread-safe, so the input model, the store and the views are only ever
    changed there. Without a session: ``fn`` runs at once.

    Why not ``Document.add_next_tick_callback`` from the worker, as Bokeh's documentation
    allows: while the session thread holds the document (``pn.io.hold``, every publication
    and every widget event), Bokeh appends the worker's "callback added" event to the held
    events, and ``unhold`` swaps that list without a lock. A worker that read the list just
    before the swap appended its event to the discarded one: the callback was registered but
    never scheduled, the publication never ran and the page stayed "updating…" for good (a
    CI failure of the consistency test; offline, 11 of 5,000 events lost against a thread
    that holds and unholds, ``sys.setswitchinterval(1e-6)``). Only the session thread touches
    the document now.

    The dispatcher holds the document weakly, and once the session is destroyed it drops
    ``fn``: the store must not keep its document alive. Panel keeps per-session config (this
    session's exception handler, a method of a view of the store) in a ``WeakKeyDictionary``
    keyed by the document, so a strong reference from the store back to the document kept
    every closed session's page, store and results in memory (+130 MB after 20 sessions)."""
    doc = pn.state.curdoc
    if doc is None or doc.session_context is None:
        return run_now
    doc_ref = weakref.ref(doc)
    session_thread = threading.get_ident()  # create_app runs on the session's thread
    loop = IOLoop.current()  # the server's event loop, which runs this session

    def live_doc() -> Any:
        session_doc = doc_ref()
        if session_doc is None or session_doc.session_context is None:
            return None  # the session is gone: nobody to show the change to
        return session_doc

    def held(session_doc: Any, fn: Callable[[], None]) -> None:
        # One publication changes many views; HoloViews freezes the document's model graph
        # around each plot update, and each unfreeze walks every model of the page (about
        # 100 ms apiece here). One outer freeze leaves at most one walk per publication,
        # and none when the graph did not change (a speed change).
        with graph_freeze(session_doc):
            fn()

    def queue(fn: Callable[[], None]) -> None:
        # On the session thread, for a ``fn`` from a worker (a publication): a next-tick
        # callback (with the document lock), whose events go to the page as one message at
        # the end (``pn.io.hold``, policy "combine"). Without it each pane's change is a
        # message of its own (~40 per slider move, 3–7 ms of session thread each to
        # serialise). Not for ``fn`` run at once inside a widget callback: there the hold
        # would send the events at once (``unlocked``), and with it a slider handle could
        # end on another speed than the one computed.
        session_doc = live_doc()
        if session_doc is None:
            return

        def batched() -> None:
            with pn.io.hold(session_doc):
                held(session_doc, fn)

        with set_curdoc(session_doc):
            pn.state.execute(batched, schedule=True)

    def dispatch(fn: Callable[[], None]) -> None:
        if threading.get_ident() != session_thread:
            loop.add_callback(queue, fn)  # thread-safe; the document is not touched here
            return
        session_doc = live_doc()
        if session_doc is None:
            return
        with set_curdoc(session_doc):
            pn.state.execute(lambda: held(session_doc, fn), schedule="auto")

    return dispatch


MARKS_DELAY_S = 0.05
"""Served, the "updating…" marks of a submission wait this long (s) after it. A speed move's
result is usually published sooner: its publication marks every pane itself, the deferred
marks then find nothing to change and are skipped (:meth:`StoreView._mark_soon`), so the move
costs the page one message less and the publication does not wait behind the marks on the
session thread. A later result (a new soil, a loaded machine) is preceded by the marks, so no
pane stays silently old for longer than this."""


def session_deferrer(delay_s: float = MARKS_DELAY_S) -> Callable[[Callable[[], None]], None]:
    """``defer(fn)``: run ``fn`` on the current session's thread *after* the event being handled,
    ``delay_s`` later (served: ``Document.add_timeout_callback``; ``delay_s`` 0: the next turn
    of the document's event loop, ``Document.add_next_tick_callback``; without a session: at
    once).

    The store hands a submission to its worker before the views mark their panes
    "updating…" (:meth:`~rail_dyn.dashboard.store.DataStore.soon`): the marks then overlap the
    computation instead of delaying its start (they cost ~1 ms per pane on the session
    thread), and with :data:`MARKS_DELAY_S` a quick result needs none. Like
    :func:`session_dispatcher` it holds the document weakly, and the marks of one turn go to
    the page in one message (``pn.io.hold``: they only set text and styles, no new models)."""
    doc = pn.state.curdoc
    if doc is None or doc.session_context is None:
        return run_now
    doc_ref = weakref.ref(doc)
    delay_ms = int(round(delay_s * 1000))
    session_thread = threading.get_ident()
    loop = IOLoop.current()

    def defer(fn: Callable[[], None]) -> None:
        if threading.get_ident() != session_thread:  # the document only from its thread
            loop.add_callback(defer, fn)               # (see session_dispatcher)
            return
        session_doc = doc_ref()
        if session_doc is None or session_doc.session_context is None:
            return

        def held() -> None:
            if session_doc.session_context is None:
                return  # the session closed meanwhile
            with set_curdoc(session_doc), graph_freeze(session_doc), pn.io.hold(session_doc):
                fn()

        if delay_ms > 0:
            session_doc.add_timeout_callback(held, delay_ms)
        else:
            session_doc.add_next_tick_callback(held)

    return defer


def freshness(store: DataStore, shown: CaseResult | None) -> str:
    """'current', 'updating', 'invalid', 'coarse' or 'empty' for a pane showing ``shown``."""
    if shown is None:
        return "empty"
    if store.state.errors:
        return "invalid"
    if store.inputs is None or shown.fingerprint != store.inputs.fingerprint:
        return "updating"
    if shown.coarse or shown.pending:
        return "coarse"  # the quick first result: the complete one follows
    return "current"


def page_changes(doc: Any) -> contextlib.AbstractContextManager:
    """Context for setting properties of Bokeh models of ``doc`` directly (not through a Panel
    object): served, ``pn.io.hold(doc)``, which sends the changes to the page itself, as
    Panel does for its own models. Bokeh's session accepts a direct change only while it holds
    the document lock, and Panel runs some widget callbacks without it (a table edit raised
    "_pending_writes should be non-None when we have a document lock"); inside an outer hold
    (a publication) the changes join its message. Without a session: nothing to do."""
    if doc is None or doc.session_context is None:
        return contextlib.nullcontext()
    return pn.io.hold(doc)


class TagPane(pn.viewable.Viewer):
    """A line of HTML whose Bokeh model (Panel's own ``HTML`` model, the one an HTML pane
    draws with) has its ``text`` set directly.

    A freshness tag changes twice per slider move on each of a dozen panes. Through Panel's
    HTML pane every change re-derives the pane's whole property set (design modifiers, new
    stylesheet models) and goes to the page as its own message with them (2–4 ms of session
    thread each, more with the message); setting the model's ``text`` sends that one
    property (~0.02 ms). Panel's model, not Bokeh's ``Div``: in the browser a ``Div``'s new
    text re-runs the layout of the whole page (BokehJS ``LayoutDOMView.rerender``, ~20 ms
    each here), Panel's sets the element's ``innerHTML`` only. ``object`` reads and sets the
    HTML, as on an HTML pane (the model holds it escaped, as Panel's pane sends it)."""

    def __init__(self, text: str, *, css_classes: list[str], margin: Any = (0, 5),
                 sizing_mode: str = "stretch_width") -> None:
        super().__init__()
        self._text = text
        self.model = HTMLModel(text=html.escape(text), css_classes=list(css_classes),
                               margin=margin, sizing_mode=sizing_mode)
        self._pane = pn.pane.Bokeh(self.model, margin=margin, sizing_mode=sizing_mode)

    @property
    def object(self) -> str:
        """The HTML shown."""
        return self._text

    @object.setter
    def object(self, text: str) -> None:
        if text != self._text:  # unchanged text sends nothing to the page
            self._text = text
            with page_changes(self.model.document):
                self.model.text = html.escape(text)

    def __panel__(self) -> Any:
        return self._pane


class PaneFrame:
    """A result pane with its freshness tag; ``layout`` goes into the page."""

    def __init__(self, name: str, content: Any, **layout: Any) -> None:
        self.name = name
        self.shown: CaseResult | None = None
        self.tag = TagPane(self._tag_html("empty"), css_classes=["rd-fp-pane"])
        self.layout = pn.Column(self.tag, content, css_classes=[f"rd-pane-{name}"], **layout)

    def _tag_html(self, state: str, fp: str | None = None) -> str:
        if fp is None:
            fp = self.shown.fingerprint if self.shown is not None else ""
        text = STATE_TEXT[state].format(fp=fp)
        return (f'<div class="rd-fp" data-pane="{html.escape(self.name)}" data-fp="{fp}" '
                f'data-state="{state}" style="font-size:0.7em;color:{STATE_COLOR[state]}">'
                f"{html.escape(text)}</div>")

    def mark(self, store: DataStore, *, on_screen: bool = True, shows: str | None = None
             ) -> None:
        """Refresh the tag and the dimming for the store's current inputs (``on_screen``
        False: the pane's tab is hidden and draws only when opened, so a pane behind the inputs
        says "pending" rather than "updating…"). ``shows``: the fingerprint of the inputs
        whose content the pane shows, when its view knows it to be another than that of
        ``shown`` (a pane that does not depend on the line speed, its speed mark moved to the
        inputs' speed already: :meth:`~rail_dyn.dashboard.views.live.LiveView.mark`)."""
        if shows is None:
            state = freshness(store, self.shown)
        else:
            state = "coarse" if self.shown is not None and (self.shown.coarse
                                                            or self.shown.pending) else "current"
        if not on_screen and state in ("updating", "empty", "coarse"):
            state = "pending"
        self.tag.object = self._tag_html(state, shows)  # (unchanged: nothing sent)
        self._dim("1" if state == "current" else STALE_OPACITY)

    def _dim(self, opacity: str) -> None:
        """Set the pane's opacity. The layout's ``styles`` parameter takes the value silently
        and each rendered copy's Bokeh model its ``styles`` directly (one property to the page,
        ~0.05 ms): through Panel, a new ``styles`` re-derives the layout's whole property set
        (design modifiers, new stylesheet models; 1–2 ms per pane, twice per slider move on
        each of a dozen panes). A later render of the layout (a tab drawn again) reads the
        parameter, so it shows the same."""
        styles = {**self.layout.styles, "opacity": opacity}
        if self.layout.styles == styles:
            return
        with param.parameterized.discard_events(self.layout):
            self.layout.styles = styles
        for model, _ in list(self.layout._models.values()):
            if model.styles.get("opacity") != opacity:
                with page_changes(model.document):
                    model.styles = {**model.styles, "opacity": opacity}


class StoreView(pn.viewable.Viewer):
    """A view of a :class:`DataStore`: subclasses build ``self._layout`` and the frames of their
    result panes, and implement :meth:`render` (called with each new complete result)."""

    store = param.ClassSelector(class_=DataStore, doc="The session's data store.")

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._marked: tuple | None = None  # the state of the last result's or deferred marks
        self.frames: list[PaneFrame] = []
        self._layout: Any = pn.Column()
        self.store.param.watch(self._on_result, "result")
        self.store.param.watch(self._on_inputs, "inputs")
        self.store.state.param.watch(self._on_inputs, "errors")

    def _on_result(self, event: param.parameterized.Event) -> None:
        # One view failing to show a result must not stop the others: param calls the
        # result's watchers one after another and an exception ends the chain, which left
        # every later pane on the older result. The failed view's panes keep saying
        # "updating…" (they do show older data) and the page says what failed.
        try:
            if event.new is not None:
                self.render(event.new)
        except Exception:
            log.exception("%s failed to show the result %s", type(self).__name__,
                          event.new.fingerprint if event.new is not None else "")
            self.store.error = (f"Showing the new result failed in the "
                                f"{type(self).__name__.removesuffix('View')} view; its panes "
                                "keep the older result (details in the server log).")
        self.mark()
        self._marked = self._mark_state()

    def _mark_state(self) -> tuple:
        """What the freshness marks depend on: the store's inputs and result (the objects), the
        input errors and whether the view is on screen."""
        st = self.store
        return (st.inputs, st.result, tuple(st.state.errors.items()),
                bool(getattr(self, "shown", True)))

    def _on_inputs(self, event: param.parameterized.Event) -> None:
        # after the event being handled (served): the submission reaches the worker first
        self.store.soon(self._mark_soon)

    def _mark_soon(self) -> None:
        """The deferred marks of new inputs; skipped when the view was marked for exactly this
        state already (the result of these inputs was published first and its publication
        marked the panes: :data:`MARKS_DELAY_S`)."""
        now = self._mark_state()
        last = self._marked
        if last is not None and last[0] is now[0] and last[1] is now[1] \
                and last[2:] == now[2:]:
            return
        self.mark()
        self._marked = now

    def render(self, result: CaseResult) -> None:
        """Show ``result`` (every pane of this view: one snapshot)."""

    def mark(self) -> None:
        """Refresh the freshness tags of this view's panes (a view with a ``shown`` parameter
        draws only while its tab is open: its older panes are "pending" meanwhile)."""
        on_screen = bool(getattr(self, "shown", True))
        for frame in self.frames:
            frame.mark(self.store, on_screen=on_screen)

    def __panel__(self) -> Any:
        return self._layout
