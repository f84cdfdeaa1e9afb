"""The publication's garbage-collection pause is deferred until its message is sent
(``views.base.gc_deferred``): collection off in the body, back on after it, also when the body
raises, and left off when it was off before."""

from __future__ import annotations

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
