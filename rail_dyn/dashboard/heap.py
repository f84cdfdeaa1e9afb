"""Keep the garbage collector's full passes out of the user's actions (the served app).

CPython's full collection traverses every tracked object that is not frozen. In the served
process that is what the sessions made: one session's page (Panel, Bokeh and HoloViews
objects) and the cached results, ~155,000 objects. A full pass over them took 60–100 ms
(``gc.callbacks``, served, 40 slider moves and 20 layer edits: 4–10 passes per run, 160 ms at
the worst), always on the session thread and so inside a slider move or a layer edit: the
tail of the issue 9 figures. Python schedules these passes by allocation counts, not by what
the user is doing.

The policy here moves that work to the moments when nobody waits:

- **Start-up** (:func:`freeze_startup_heap`): the libraries, compiled kernels and warmed cache
  (~330,000 objects that live as long as the process) are frozen once.
- **Idle pass** (:meth:`HeapKeeper.step`): after :attr:`HeapKeeper.idle_s` without a
  submission or publication by any session's store, and while none computes, one
  ``gc.collect()`` and then
  ``gc.freeze()``. What survived (the pages of open sessions, the cache) joins the permanent
  generation, so Python's own passes during the next actions traverse only what those
  actions made: milliseconds instead of tens of them.
- **Reclaim** (the same method): frozen objects are never collected, so a reference cycle
  that became garbage after it was frozen (a closed session's page, a replaced plot) waits
  for ``gc.unfreeze(); gc.collect(); gc.freeze()``. That costs one pass over the whole heap
  (~150 ms), so it runs only after the longer quiet of :attr:`HeapKeeper.reclaim_idle_s`,
  once a session has closed, or at most every :attr:`HeapKeeper.reclaim_every_s` while
  sessions live. Non-cyclic garbage is freed by reference counting at once, frozen or not.

Python's own automatic collections stay on: nothing here can leave garbage uncollected for
longer than the next reclaim.
"""

from __future__ import annotations

import gc
import logging
import math
import threading
import time
import weakref
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)


def freeze_startup_heap() -> None:
    """Collect, then move every object alive now into the garbage collector's permanent
    generation (``gc.freeze``): call once at server start, before any session (the
    ``--setup`` script ``warm_cache.py``).

    Why: the served process holds ~330,000 tracked objects after start-up (Panel, Bokeh,
    HoloViews, SciPy, numba, the warmed cache) that live as long as the process. Unfrozen,
    a full pass over them paused the session's event loop for 157–253 ms (session 12). Objects
    made by sessions are not frozen here (:class:`HeapKeeper` freezes them at idle time and
    reclaims them after a session closes)."""
    gc.collect()
    gc.freeze()


class HeapKeeper:
    """Runs the garbage collector's full passes at idle time (module docstring).

    ``note_activity()`` is called by every store at a submission and at the end of a
    publication, ``note_session_closed()`` when a session ends; :meth:`step` (one check, run
    every :attr:`poll_s` by :meth:`start`'s thread) does a pass or a reclaim when it is due.
    Nothing is due while a watched store (:meth:`watch`) is busy: a layer edit computes for
    longer than ``idle_s`` between its submission and its publication, and a pass then would
    hold the interpreter lock against its workers. ``clock`` is injectable for tests (seconds,
    monotonic)."""

    def __init__(self, *, idle_s: float = 0.25, reclaim_idle_s: float = 2.0,
                 reclaim_every_s: float = 300.0, poll_s: float = 0.1,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.idle_s, self.reclaim_idle_s = idle_s, reclaim_idle_s
        self.reclaim_every_s, self.poll_s, self.clock = reclaim_every_s, poll_s, clock
        self._lock = threading.Lock()
        now = clock()
        self._active_at = now
        self._dirty = False   # activity since the last pass
        self._closed = False  # a session closed since the last reclaim
        self._reclaimed_at = now
        self._thread: threading.Thread | None = None
        self._stores: weakref.WeakSet = weakref.WeakSet()
        self.passes = 0
        self.reclaims = 0
        self.last_ms = math.nan
        """Duration of the last pass or reclaim (ms)."""
        self.max_ms = 0.0

    # ------------------------------------------------------------------ marks
    def watch(self, store: Any) -> None:
        """No pass while ``store.busy`` (held weakly: a closed session's store goes)."""
        self._stores.add(store)

    def note_activity(self) -> None:
        """A session's store submitted or published: not idle for the next ``idle_s``."""
        with self._lock:
            self._active_at = self.clock()
            self._dirty = True

    def note_session_closed(self) -> None:
        """A session ended: its page is garbage, frozen; reclaim at the next long quiet."""
        with self._lock:
            self._active_at = self.clock()
            self._dirty = self._closed = True

    # ------------------------------------------------------------------ work
    def due(self) -> str | None:
        """'reclaim', 'pass' or None: what :meth:`step` would do now."""
        if any(getattr(store, "busy", False) for store in list(self._stores)):
            return None
        with self._lock:
            now = self.clock()
            quiet = now - self._active_at
            if quiet >= self.reclaim_idle_s and (
                    self._closed or (self._dirty
                                     and now - self._reclaimed_at >= self.reclaim_every_s)):
                return "reclaim"
            if self._dirty and quiet >= self.idle_s:
                return "pass"
            return None

    def step(self) -> str | None:
        """Do the pass or reclaim that is due (:meth:`due`); returns which, or None."""
        what = self.due()
        if what is None:
            return None
        with self._lock:  # activity during the work marks the heap dirty again
            self._dirty = False
            if what == "reclaim":
                self._closed = False
                self._reclaimed_at = self.clock()
        t0 = time.perf_counter()
        if what == "reclaim":
            gc.unfreeze()
        gc.collect()
        gc.freeze()
        ms = 1e3 * (time.perf_counter() - t0)
        self.last_ms, self.max_ms = ms, max(self.max_ms, ms)
        if what == "reclaim":
            self.reclaims += 1
        else:
            self.passes += 1
        log.debug("heap %s: %.1f ms", what, ms)
        return what

    def start(self) -> None:
        """Check every ``poll_s`` on a daemon thread (once per process; the served app's
        ``--setup`` script starts it)."""
        if self._thread is not None:
            return

        def loop() -> None:
            while True:
                time.sleep(self.poll_s)
                try:
                    self.step()
                except Exception:  # never let the heap keeper die silently
                    log.exception("heap keeper step failed")

        self._thread = threading.Thread(target=loop, name="rail_dyn-heap", daemon=True)
        self._thread.start()

    def stats(self) -> dict[str, Any]:
        """Passes, reclaims and their durations (ms), for the status card. (Not the frozen
        count: ``gc.get_freeze_count()`` walks the permanent generation, 5–20 ms.)"""
        return {"passes": self.passes, "reclaims": self.reclaims,
                "last_ms": None if math.isnan(self.last_ms) else round(self.last_ms, 1),
                "max_ms": round(self.max_ms, 1)}


HEAP = HeapKeeper()
"""The process's heap keeper: its thread runs only where :meth:`HeapKeeper.start` was called
(the served app); elsewhere the marks cost a lock and a clock read."""


__all__ = ["HEAP", "HeapKeeper", "freeze_startup_heap"]
