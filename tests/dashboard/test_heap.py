"""The heap keeper (rail_dyn.dashboard.heap): full collections at idle time, frozen survivors,
and reclaim of what was frozen once a session closes."""

from __future__ import annotations

import gc
import time
import weakref

import pytest

from rail_dyn.dashboard.heap import HEAP, HeapKeeper, freeze_startup_heap
from rail_dyn.dashboard.store import DataStore


class Clock:
    """A settable monotonic clock (s)."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


class Node:
    """A reference cycle's member (weakly referenceable)."""

    def __init__(self) -> None:
        self.me = self


@pytest.fixture
def unfrozen():
    """The test process's heap unfrozen before and after (a frozen heap would keep the other
    tests' garbage from ``gc.collect``)."""
    gc.unfreeze()
    yield
    gc.unfreeze()


def keeper(clock: Clock) -> HeapKeeper:
    return HeapKeeper(idle_s=0.25, reclaim_idle_s=2.0, reclaim_every_s=300.0, clock=clock)


def test_freeze_startup_heap_moves_the_live_heap_out_of_full_collections(unfrozen):
    tracked = len(gc.get_objects())
    freeze_startup_heap()
    assert gc.get_freeze_count() > 0.5 * tracked  # the live heap is frozen
    assert len(gc.get_objects()) < 0.1 * tracked  # a full pass no longer traverses it
    made_after = [[] for _ in range(100)]  # objects made later stay collectable
    assert sum(1 for o in gc.get_objects() if o is made_after[0]) == 1


def test_a_pass_waits_for_idle_after_activity_and_runs_once():
    clock = Clock()
    k = keeper(clock)
    assert k.due() is None  # nothing happened: an idle server does nothing
    k.note_activity()
    clock.now += 0.2
    assert k.due() is None  # 0.2 s < idle_s: a user action may still be in flight
    k.note_activity()  # e.g. the publication of that action
    clock.now += 0.2
    assert k.due() is None  # quiet is counted from the last activity
    clock.now += 0.1
    assert k.due() == "pass"
    gc.unfreeze()
    try:
        assert k.step() == "pass"
        assert k.passes == 1 and k.reclaims == 0
        assert k.step() is None  # once per burst of activity
    finally:
        gc.unfreeze()


def test_nothing_is_due_while_a_watched_store_is_busy():
    class Store:
        busy = True

    clock = Clock()
    k = keeper(clock)
    store = Store()
    k.watch(store)
    k.note_activity()
    clock.now += 10.0
    assert k.due() is None  # computing for longer than idle_s: not idle
    store.busy = False
    assert k.due() == "pass"
    store.busy = True
    k.note_session_closed()
    clock.now += 10.0
    assert k.due() is None
    del store  # held weakly: a closed session's store does not block the keeper
    gc.collect()
    assert k.due() == "reclaim"


def test_a_pass_freezes_the_survivors_so_later_passes_traverse_only_new_objects(unfrozen):
    clock = Clock()
    k = keeper(clock)
    survivor = [object() for _ in range(10)]
    k.note_activity()
    clock.now += 1.0
    k.step()
    assert not any(o is survivor for o in gc.get_objects())  # frozen
    assert len(gc.get_objects()) < 1000
    garbage = weakref.ref(Node())  # a cycle made after the pass: collected as usual
    gc.collect()
    assert garbage() is None


def test_a_frozen_cycle_dropped_later_waits_for_the_reclaim_after_a_session_closed(unfrozen):
    clock = Clock()
    k = keeper(clock)
    node = Node()
    ref = weakref.ref(node)
    k.note_activity()
    clock.now += 1.0
    assert k.step() == "pass"  # node is frozen now
    del node  # the cycle is garbage, but frozen
    k.note_activity()
    clock.now += 1.0
    assert k.step() == "pass"
    assert ref() is not None  # a pass does not collect what is frozen
    k.note_session_closed()
    clock.now += 1.0
    assert k.due() == "pass"  # not yet the long quiet a reclaim needs
    clock.now += 1.5
    assert k.due() == "reclaim"
    assert k.step() == "reclaim"
    assert ref() is None  # reclaimed
    assert k.reclaims == 1
    assert gc.get_freeze_count() > 0  # and the survivors frozen again
    assert k.step() is None


def test_long_lived_sessions_are_reclaimed_at_most_every_reclaim_every_s(unfrozen):
    clock = Clock()
    k = keeper(clock)
    k.note_activity()
    clock.now += 1.0
    assert k.step() == "pass"
    clock.now += 300.0
    k.note_activity()
    clock.now += 2.0
    assert k.step() == "reclaim"  # no session closed, but 5 minutes since the last reclaim
    k.note_activity()
    clock.now += 2.0
    assert k.step() == "pass"


def test_the_store_marks_activity_at_submission_and_publication():
    before = HEAP._active_at
    store = DataStore(autostart=False)
    assert store in HEAP._stores
    HEAP._dirty = False
    store.submit(store.state.inputs)
    assert HEAP._dirty and HEAP._active_at > before
    HEAP._dirty = False
    for _ in range(600):
        if store.result is not None and not store.busy:
            break
        time.sleep(0.05)
    assert store.result is not None and store.result.fingerprint == store.inputs.fingerprint
    assert HEAP._dirty  # the publication marked it too
