"""Lessons, pin, measurements and the speed sweep against a real store (no server)."""

from __future__ import annotations

import holoviews as hv
import numpy as np
import pytest
from fakes import wait

from rail_dyn.dashboard.lessons import LESSONS
from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import DataStore
from rail_dyn.dashboard.views.animation import AnimationView
from rail_dyn.dashboard.views.lessons import LessonsView
from rail_dyn.dashboard.views.measurements import MeasurementsView
from rail_dyn.dashboard.views.teaching import TeachingLiveView

hv.extension("bokeh")


def settled(store):
    wait(lambda: not store.busy and store.result is not None and store.inputs is not None
         and store.result.fingerprint == store.inputs.fingerprint)
    return store.result


@pytest.fixture
def store():
    st = DashboardState(speed_kmh=150.0)
    st.site.param.update(foundation="winkler", winkler_k=5e7)
    s = DataStore(st)
    settled(s)
    yield s
    s.close()


def test_lesson_steps_set_inputs_and_text(store):
    view = LessonsView(store=store)
    view.choose("winkler")
    lesson = LESSONS["winkler"]
    assert store.state.speed_kmh == lesson.steps[0].speed_kmh
    assert store.state.site.foundation == "winkler"
    assert "Step 1 of 2" in view.counter.object and view.prev.disabled
    view.go(1)
    assert store.state.site.foundation == "layered"
    assert store.state.site.preset == "homogeneous_clay"
    assert lesson.steps[1].title in view.text.object and view.next.disabled
    res = settled(store)
    assert res.inputs.soil.name == "homogeneous_clay"


def test_pin_keeps_the_pinned_inputs_data(store):
    live = TeachingLiveView(store=store)
    first = settled(store)
    pin = live.pin()
    assert pin.fingerprint == first.fingerprint and first.fingerprint in pin.label
    np.testing.assert_array_equal(pin.u, first.moving.profile)
    store.state.speed_kmh = 100.0
    second = settled(store)
    assert second.fingerprint != pin.fingerprint
    assert live.pinned is pin  # the pinned case stays while the inputs move on
    frame = live.dm["snapshot"][()]
    curves = [el for el in frame.values() if "u_pinned" in [d.name for d in el.vdims]]
    assert len(curves) == 1 and len(curves[0]) > 2
    live.unpin()
    assert live.pinned is None
    frame = live.dm["snapshot"][()]
    curves = [el for el in frame.values() if "u_pinned" in [d.name for d in el.vdims]]
    assert len(curves[0]) == 0


def test_measurement_upload_and_error(store):
    view = MeasurementsView(store=store)
    tr = view.load(b"t_s,w_mm\n0,-1\n0.1,-2\n", "sensor.csv")
    assert tr is not None and not view.alert.visible
    np.testing.assert_allclose(tr.x_prime, [-0.1 * store.state.speed, 0.0])
    assert view.load(b"t_s,w_mm\n0,-1\n0.1,x\n", "bad.csv") is None
    assert "line 3, column 2 (w_mm)" in view.alert.object
    assert view.trace is tr  # the valid trace stays


def test_speed_sweep_advances_only_after_complete_results(store):
    view = AnimationView(store=store)
    view.sweep_from.value, view.sweep_to.value, view.sweep_step.value = 100.0, 120.0, 10.0
    view.start_sweep()
    assert store.state.speed_kmh == 100.0
    seen = []
    for _ in range(3):
        settled(store)
        seen.append(store.result.inputs.speed)
        view.tick()
    assert np.allclose(np.array(seen) * 3.6, [100.0, 110.0, 120.0])
    assert "finished" in view.sweep_text.object
