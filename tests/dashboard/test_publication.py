"""The publication's garbage-collection pause is deferred until its message is sent
(``views.base.gc_deferred``): collection off in the body; back on after it without an event loop,
and served (a running event loop, where Bokeh writes the message after the callback) at the
loop's next callback; also when the body raises; left off when it was off before."""

from __future__ import annotations

import asyncio
import gc

import pytest

from rail_dyn.dashboard.views.base import gc_deferred


def test_collection_is_off_in_the_body_and_on_after_it():
    assert gc.isenabled()
    with gc_deferred():
        assert not gc.isenabled()
    assert gc.isenabled()
    with pytest.raises(RuntimeError), gc_deferred():
        raise RuntimeError("a view failed")
    assert gc.isenabled()


def test_a_collector_disabled_before_stays_disabled():
    gc.disable()
    try:
        with gc_deferred():
            assert not gc.isenabled()
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_served_the_collector_is_back_on_at_the_event_loops_next_callback():
    async def publication_then_write() -> None:
        with gc_deferred():
            assert not gc.isenabled()
        assert not gc.isenabled()  # the callback returned: Bokeh writes the message now
        await asyncio.sleep(0)  # the event loop's next turn
        assert gc.isenabled()
        with pytest.raises(RuntimeError), gc_deferred():
            raise RuntimeError("a view failed")
        await asyncio.sleep(0)
        assert gc.isenabled()

    try:
        asyncio.run(publication_then_write())
    finally:
        gc.enable()
