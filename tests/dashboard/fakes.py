"""Stand-ins for the session's timers and the store's worker, shared by the dashboard tests:
they keep what they are given until the test runs it, so a test decides the order."""

from __future__ import annotations

import time
from collections.abc import Callable


def wait(cond: Callable[[], bool], timeout: float = 600.0, poll: float = 0.02) -> None:
    """Poll ``cond`` until it holds; TimeoutError after ``timeout`` s (a bound for a hung
    computation, not a figure: the store's worker threads run at the machine's pace)."""
    t_end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > t_end:
            raise TimeoutError
        time.sleep(poll)


class Later:
    """A ``defer`` that keeps the functions until :meth:`run` (the next tick, or the deferred
    marks' timer)."""

    def __init__(self) -> None:
        self.queued: list = []

    def __call__(self, fn) -> None:
        self.queued.append(fn)

    def run(self) -> None:
        queued, self.queued = self.queued, []
        for fn in queued:
            fn()


class Jobs:
    """An executor that keeps the submitted jobs until :meth:`run` (the worker)."""

    def __init__(self) -> None:
        self.jobs: list = []

    def submit(self, fn) -> None:
        self.jobs.append(fn)

    def run(self) -> None:
        jobs, self.jobs = self.jobs, []
        for fn in jobs:
            fn()
