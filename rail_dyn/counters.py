"""Thread-safe event counters, so tests can prove that a cached path does no work.

One type for every counter of the package: the soil kernel counts evaluated (k, ω) points
(``rail_dyn.soil.kernel.KERNEL_COUNTER``), studies count computed cases
(``rail_dyn.studies.CASE_COUNTER``).

>>> c = Counter("points")
>>> c.add(5); c.add()
>>> c.value, c.calls
(6, 2)
"""

from __future__ import annotations

import threading

__all__ = ["Counter"]


class Counter:
    """A named, thread-safe running total: ``value`` (sum of all ``add(n)``), ``calls``."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._value = 0
        self._calls = 0
        self._lock = threading.Lock()

    def add(self, n: int = 1) -> None:
        """Add ``n`` (≥ 0) to the total and count one call."""
        with self._lock:
            self._value += int(n)
            self._calls += 1

    @property
    def value(self) -> int:
        """The running total."""
        return self._value

    @property
    def calls(self) -> int:
        """How many times :meth:`add` was called."""
        return self._calls

    def reset(self) -> None:
        """Set the total and the call count back to zero."""
        with self._lock:
            self._value = 0
            self._calls = 0

    def __repr__(self) -> str:
        return f"Counter({self.name!r}, value={self._value}, calls={self._calls})"
