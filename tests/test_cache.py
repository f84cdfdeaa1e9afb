"""The shared cache: single flight across threads, byte bound with LRU, counters."""

import threading
import time

import numpy as np

from rail_dyn.cache import BoundedCache


def test_two_threads_same_key_compute_once():
    cache = BoundedCache(10_000_000)
    calls = []

    def slow():
        calls.append(1)
        time.sleep(0.2)
        return np.ones(10)

    results = []
    threads = [threading.Thread(target=lambda: results.append(cache.get_or_compute("k", slow)))
               for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(calls) == 1
    assert all(r is results[0] for r in results)
    s = cache.stats()
    assert s["computations"] == 1 and s["misses"] == 1 and s["hits"] == 3


def test_memory_bound_and_lru_eviction():
    cache = BoundedCache(max_bytes=3 * 8000 + 500)
    for i in range(3):
        cache.get_or_compute(i, lambda: np.zeros(1000))
    cache.get_or_compute(0, lambda: np.zeros(1000))          # touch 0: 1 is now oldest
    cache.get_or_compute(3, lambda: np.zeros(1000))
    s = cache.stats()
    assert s["bytes"] <= s["max_bytes"]
    assert 1 not in cache and 0 in cache and 3 in cache
    assert s["evictions"] == 1


def test_value_larger_than_bound_is_returned_not_stored():
    cache = BoundedCache(max_bytes=100)
    v = cache.get_or_compute("big", lambda: np.zeros(1000))
    assert v.size == 1000 and "big" not in cache


def test_error_is_propagated_and_not_cached():
    cache = BoundedCache(1000)

    def boom():
        raise RuntimeError("no")

    for _ in range(2):
        try:
            cache.get_or_compute("x", boom)
        except RuntimeError:
            pass
    assert cache.stats()["misses"] == 2


def test_environment_variable_sets_bound(monkeypatch):
    monkeypatch.setenv("RAIL_DYN_CACHE_MB", "3")
    assert BoundedCache().max_bytes == 3 * 1024 * 1024
