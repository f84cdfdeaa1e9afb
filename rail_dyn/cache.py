"""The shared, bounded, thread-safe cache of heavy soil tables (DESIGN §3).

* Keys are hashable tuples built from frozen input objects (profiles, grids, options), so a hit
  is exact — never a hash of a sample of an array.
* Bounded by bytes (default 1 GiB; environment variable ``RAIL_DYN_CACHE_MB``) with LRU eviction.
  The size of a value is measured by :func:`nbytes` (numpy arrays and containers of them).
* Single-flight: when several threads ask for the same missing key, one computes and the others
  wait for its result (two dashboard sessions opening the same site compute its table once).
* Observable: ``stats()`` gives hits, misses, computations, evictions, current bytes.
"""

from __future__ import annotations

import dataclasses
import os
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any

import numpy as np

DEFAULT_MB = 1024


def nbytes(value: Any) -> int:
    """Approximate memory footprint (bytes) of arrays inside ``value``."""
    if isinstance(value, np.ndarray):
        return int(value.nbytes)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return sum(nbytes(getattr(value, f.name)) for f in dataclasses.fields(value)) + 64
    if isinstance(value, dict):
        return sum(nbytes(v) for v in value.values()) + 64
    if isinstance(value, list | tuple):
        return sum(nbytes(v) for v in value) + 64
    return 64


class _Pending:
    def __init__(self) -> None:
        self.event = threading.Event()
        self.value: Any = None
        self.error: BaseException | None = None


class BoundedCache:
    """LRU cache bounded by bytes, thread-safe with single-flight computation."""

    def __init__(self, max_bytes: int | None = None) -> None:
        if max_bytes is None:
            mb = os.environ.get("RAIL_DYN_CACHE_MB", str(DEFAULT_MB))
            try:
                max_bytes = int(float(mb) * 1024 * 1024)
            except ValueError:
                raise ValueError(f"RAIL_DYN_CACHE_MB must be a number of MiB, got {mb!r}") from None
        self.max_bytes = int(max_bytes)
        self._data: OrderedDict[Hashable, tuple[Any, int]] = OrderedDict()
        self._pending: dict[Hashable, _Pending] = {}
        self._lock = threading.Lock()
        self._bytes = 0
        self.hits = self.misses = self.computations = self.evictions = 0

    def get_or_compute(self, key: Hashable, compute: Callable[[], Any]) -> Any:
        """The value for ``key``, computing it with ``compute()`` once if it is missing."""
        with self._lock:
            if key in self._data:
                self._data.move_to_end(key)
                self.hits += 1
                return self._data[key][0]
            pending = self._pending.get(key)
            if pending is None:
                pending = self._pending[key] = _Pending()
                owner = True
                self.misses += 1
            else:
                owner = False
                self.hits += 1  # served by another thread's computation
        if not owner:
            pending.event.wait()
            if pending.error is not None:
                raise pending.error
            return pending.value
        try:
            value = compute()
        except BaseException as err:
            with self._lock:
                del self._pending[key]
            pending.error = err
            pending.event.set()
            raise
        size = nbytes(value)
        with self._lock:
            self.computations += 1
            del self._pending[key]
            if size <= self.max_bytes:
                self._data[key] = (value, size)
                self._bytes += size
                while self._bytes > self.max_bytes and self._data:
                    _, (_, s) = self._data.popitem(last=False)
                    self._bytes -= s
                    self.evictions += 1
        pending.value = value
        pending.event.set()
        return value

    def peek(self, key: Hashable) -> Any | None:
        """The cached value or None, without counting or computing."""
        with self._lock:
            item = self._data.get(key)
            return None if item is None else item[0]

    def __contains__(self, key: Hashable) -> bool:
        with self._lock:
            return key in self._data

    def clear(self) -> None:
        with self._lock:
            self._data.clear()
            self._bytes = 0

    def stats(self) -> dict[str, int]:
        """Counters: hits, misses, computations, evictions, entries, bytes, max_bytes."""
        with self._lock:
            return dict(hits=self.hits, misses=self.misses, computations=self.computations,
                        evictions=self.evictions, entries=len(self._data), bytes=self._bytes,
                        max_bytes=self.max_bytes)


CACHE = BoundedCache()
