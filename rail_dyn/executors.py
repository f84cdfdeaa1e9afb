"""Where the independent cases of a study run: threads in this process, or a Dask cluster.

Both executors expose ``run(fn, items, on_done)``: call ``fn(item)`` for every item, hand each
``(item, result)`` to ``on_done`` *in the calling thread* as soon as it finishes (so results are
written by one process only), and on the first failure stop submitting, let the work already in
flight finish (still handed to ``on_done``), then re-raise the failure. The numbers do not depend
on the executor: each case is a pure function of its inputs.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os
import pickle
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from .soil.green import one_blas_thread
from .soil.kernel import use_one_kernel_thread

__all__ = ["ThreadExecutor", "DaskExecutor", "SchedulerUnreachable", "connect", "resolve",
           "small_pages"]

CONNECT_TIMEOUT_S = 3.0
"""Seconds to wait for a Dask scheduler to answer before giving up."""


class SchedulerUnreachable(ValueError):
    """The Dask scheduler address given does not answer."""


@contextlib.contextmanager
def small_pages() -> Iterator[None]:
    """NumPy's ``madvise(MADV_HUGEPAGE)`` on new arrays ≥ 4 MiB off while a study runs, then
    back to what it was (``numpy._core.multiarray._set_madvise_hugepage``: the run-time form of
    NumPy's ``NUMPY_MADVISE_HUGEPAGE=0``; no effect on any value).

    Why: every case builds its own soil table (4 × 2–5 MiB arrays) and a few MiB of ray
    products, each written once into fresh memory. With the kernel's transparent-hugepage
    policy ``madvise`` + ``defrag = madvise`` (this machine's, and a common Linux default) a
    fault on such an array compacts memory synchronously for a 2 MiB page: measured, 40 cases of
    the 200-case bench took 1.84 s of *system* time against 0.35 s with 4 KiB pages (9.15 →
    7.08 CPU-s in all, one thread). A table is read a few hundred times by matrix products that
    stream it, so what huge pages save in TLB misses is small beside that."""
    import numpy as np

    core = getattr(np, "_core", None) or np.core  # NumPy 2 / 1.26
    setter = getattr(core.multiarray, "_set_madvise_hugepage", None)
    if setter is None:  # a NumPy without the switch: nothing to change
        yield
        return
    previous = setter(False)
    try:
        yield
    finally:
        setter(previous)


class ThreadExecutor:
    """In-process threads (default ``max_workers``: the number of CPUs). NumPy/SciPy release the
    GIL in the heavy parts, and threads share the soil cache (rail_dyn.cache) between cases."""

    name = "threads"

    def __init__(self, max_workers: int | None = None) -> None:
        self.max_workers = max_workers or os.cpu_count() or 1

    def run(self, fn: Callable[[Any], Any], items: Iterable[Any],
            on_done: Callable[[Any, Any], None]) -> None:
        items = list(items)
        if not items:
            return
        error: BaseException | None = None
        n_workers = min(self.max_workers, len(items))
        # the workers are the parallelism: each runs its soil kernel on its own thread
        init = use_one_kernel_thread if n_workers > 1 else None
        with small_pages(), one_blas_thread(), cf.ThreadPoolExecutor(
                max_workers=n_workers, initializer=init) as pool:
            futures = {pool.submit(fn, it): it for it in items}
            for fut in cf.as_completed(futures):
                if fut.cancelled():
                    continue
                exc = fut.exception()
                if exc is not None:
                    if error is None:
                        error = exc
                        for other in futures:  # stop what has not started; running ones finish
                            other.cancel()
                    continue
                on_done(futures[fut], fut.result())
        if error is not None:
            raise error


def _call_pickled(fn_blob: bytes, item_blob: bytes) -> Any:
    """Run ``fn(item)`` from their pickles (the Dask task; the soil kernel on the task's own
    thread: the cluster's workers are the parallelism)."""
    use_one_kernel_thread()
    with small_pages(), one_blas_thread():
        return pickle.loads(fn_blob)(pickle.loads(item_blob))


class DaskExecutor:
    """A ``distributed.Client``: one task per case; results gathered as they complete."""

    name = "dask"

    def __init__(self, client: Any) -> None:
        self.client = client

    def run(self, fn: Callable[[Any], Any], items: Iterable[Any],
            on_done: Callable[[Any, Any], None]) -> None:
        from distributed import as_completed

        items = list(items)
        if not items:
            return
        # Items travel as opaque pickles: Dask would otherwise walk into dataclass/tuple
        # arguments looking for tasks and keys.
        blob = pickle.dumps(fn)
        futures = [self.client.submit(_call_pickled, blob, pickle.dumps(it), pure=False)
                   for it in items]
        owner = {f.key: it for f, it in zip(futures, items, strict=True)}
        error: BaseException | None = None
        pending = set(futures)
        for fut in as_completed(futures):
            pending.discard(fut)
            if fut.status == "error":
                if error is None:
                    error = fut.exception()
                    self.client.cancel(list(pending))
                continue
            if fut.status == "cancelled":
                continue
            on_done(owner[fut.key], fut.result())
        if error is not None:
            raise error


def connect(address: str, timeout: float = CONNECT_TIMEOUT_S) -> Any:
    """A ``distributed.Client`` connected to ``address`` (e.g. ``tcp://host:8786``); raises
    :class:`SchedulerUnreachable` if it does not answer within ``timeout`` seconds."""
    try:
        from distributed import Client
    except ImportError as err:  # optional dependency: pip install rail_dyn[dask]
        raise SchedulerUnreachable("Dask is not installed (pip install 'rail_dyn[dask]')") from err
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        raise SchedulerUnreachable(
            f"Dask scheduler {address!r} did not answer within {timeout:g} s "
            f"({type(err).__name__})") from None


def resolve(executor: Any = None) -> ThreadExecutor | DaskExecutor | Any:
    """Executor from what the user gave: None → threads; an int → that many threads; a
    ``distributed.Client`` → Dask; a scheduler address string → connect (short timeout); an
    object with ``run`` → itself."""
    if executor is None:
        return ThreadExecutor()
    if isinstance(executor, bool):
        raise TypeError("executor must be None, an int, a Client or an address")
    if isinstance(executor, int):
        return ThreadExecutor(executor)
    if isinstance(executor, str):
        return DaskExecutor(connect(executor))
    if hasattr(executor, "submit") and hasattr(executor, "scheduler_info"):
        return DaskExecutor(executor)  # a Client (it has a .run too: check it first)
    if isinstance(executor, ThreadExecutor | DaskExecutor) or hasattr(executor, "run"):
        return executor
    raise TypeError(f"unsupported executor {type(executor).__name__}")
