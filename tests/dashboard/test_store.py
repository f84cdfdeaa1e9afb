"""The data store without a server: one snapshot → one complete result; newer snapshots
supersede older work as a whole."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from fakes import wait

import rail_dyn as rd
from rail_dyn.dashboard import compute
from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import Computation, DataStore, Inputs


def winkler_state(k=5e7, speed_kmh=150.0) -> DashboardState:
    st = DashboardState(speed_kmh=speed_kmh)
    st.site.param.update(foundation="winkler", winkler_k=k)
    return st


def test_fingerprint_is_content_not_identity():
    a = winkler_state().inputs
    b = winkler_state().inputs
    assert a is not b and a.fingerprint == b.fingerprint
    assert len(a.fingerprint) == 10 and int(a.fingerprint, 16) >= 0
    assert a.with_speed(a.speed + 1e-9).fingerprint != a.fingerprint
    c = Inputs(rd.WinklerFoundation(5.0000001e7), a.track, a.train, a.speed)
    assert c.fingerprint != Inputs(rd.WinklerFoundation(5e7), a.track, a.train,
                                   a.speed).fingerprint


def test_two_quick_snapshots_leave_exactly_the_second_complete_result(monkeypatch):
    """The second snapshot arrives while the first is being computed (its sweep is held back
    on an event); the store must publish the second snapshot's complete result only."""
    st = winkler_state()
    first = st.inputs
    second = Inputs(rd.WinklerFoundation(8e7), first.track, first.train, 42.0)
    gate = threading.Event()
    entered = threading.Event()
    real_sweep = compute.sweep

    def slow_sweep(inputs, crit, **kw):
        if inputs.fingerprint == first.fingerprint:
            entered.set()
            gate.wait(30)
        return real_sweep(inputs, crit, **kw)

    monkeypatch.setattr(compute, "sweep", slow_sweep)
    store = DataStore(st, autostart=False)
    published = []
    store.param.watch(lambda e: published.append(e.new), "result")
    store.submit(first)
    assert entered.wait(60)
    store.submit(second)          # supersedes the first while it is in its sweep
    gate.set()
    wait(lambda: not store.busy)
    assert [r.fingerprint for r in published] == [second.fingerprint]
    res = store.result
    assert res.inputs is second and res.fingerprint == second.fingerprint
    # complete: every quantity belongs to the second snapshot
    assert res.moving.speed == pytest.approx(42.0)
    direct = Computation(second).run()
    assert res.moving.peak_to_peak == pytest.approx(direct.moving.peak_to_peak, rel=1e-12)
    assert res.sweep["daf"].tolist() == pytest.approx(direct.sweep["daf"].tolist(), rel=1e-12)
    assert res.critical == direct.critical
    assert res.dispersion is None  # Winkler bed: no dispersion diagram


def test_repeated_identical_snapshot_computes_once():
    st = winkler_state()
    store = DataStore(st, autostart=False)
    assert store.submit(st.inputs)
    assert not store.submit(winkler_state().inputs)  # same content, other object: ignored
    wait(lambda: store.result is not None and not store.busy)
    assert store.updates == 1
    assert not store.submit(winkler_state().inputs)


def test_speed_change_reuses_sweep_and_critical_speed():
    st = winkler_state()
    store = DataStore(st)
    wait(lambda: store.result is not None and not store.busy)
    r0 = store.result
    st.speed_kmh = 200.0
    wait(lambda: store.result is not r0 and not store.busy)
    r1 = store.result
    assert r1.inputs.speed == pytest.approx(200 / 3.6)
    assert r1.sweep is r0.sweep and r1.critical is r0.critical  # cached: same objects
    assert r1.moving.peak_to_peak != r0.moving.peak_to_peak
    # DAF at the current speed: peak-to-peak over that at the sweep's lowest speed (§2.5)
    assert r1.daf == pytest.approx(r1.moving.peak_to_peak / r1.sweep["peak_to_peak"].iloc[0])


def test_failed_computation_keeps_result_and_reports(monkeypatch, caplog):
    st = winkler_state()
    store = DataStore(st)
    wait(lambda: store.result is not None and not store.busy)
    r0 = store.result

    def boom(*a, **k):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(compute, "run_case", boom)
    with caplog.at_level("ERROR", logger="rail_dyn.dashboard"):
        st.speed_kmh = 222.0
        wait(lambda: bool(store.error))
    assert "failed" in store.error and "solver exploded" not in store.error
    assert store.result is r0
    assert any("solver exploded" in (r.exc_text or str(r.exc_info)) for r in caplog.records)


def test_entry_mode_switch_changes_no_snapshot():
    st = DashboardState()
    fp = st.inputs.fingerprint
    st.site.entry_mode = "E–ν"
    assert st.inputs.fingerprint == fp
    st.site.entry_mode = "c_S–c_P"
    assert st.inputs.fingerprint == fp


def test_finite_run_cancel_keeps_moving_result():
    st = winkler_state()
    st.method = "finite"
    store = DataStore(st)
    wait(lambda: store.result is not None and not store.busy)
    assert store.result.finite is None
    assert store.run_finite()
    assert store.finite_running
    assert not store.run_finite()  # Run is refused while running
    wait(lambda: store.progress > 0 or not store.busy, timeout=120)
    store.cancel()
    wait(lambda: not store.busy, timeout=120)
    assert store.result.finite is None and store.result.inputs.fingerprint == st.inputs.fingerprint
    assert store.progress_text == "cancelled"


def test_ledsgaard_verdict_matches_refined_critical_speed():
    """Ledsgaard, X2000 axles, Model 1: the headline's governing critical speed is within
    2 km/h of ``rd.critical_speed(...).sweep`` (refined sweep maximum) on the dashboard's grid,
    and the DAF curve's maximum is within 2 km/h of it (the issue's acceptance criterion)."""
    from rail_dyn.dashboard.compute import critical_n_speeds

    st = DashboardState()
    assert st.site.preset == "ledsgaard" and st.track.model_key == "model1"
    res = Computation(st.inputs).run()
    v = res.verdict
    soil, track, train = rd.presets.site("ledsgaard"), rd.presets.track("model1"), \
        rd.trains.x2000("axle")
    n = critical_n_speeds(st.inputs)
    ref = rd.critical_speed(soil, track, train, coupling="bell", f_max=30.0, n_speeds=n)
    assert abs(v.critical_speed - ref.sweep) * 3.6 <= 2.0
    curve_max = float(res.sweep["speed"].iloc[int(res.sweep["daf"].idxmax())])
    assert abs(curve_max - ref.sweep) * 3.6 <= 2.0
    assert res.sweep["daf"].max() == pytest.approx(ref.sweep_daf, rel=1e-6)
    # an independent figure: a 0.25 km/h brute-force scan (165–195 km/h, moving solver) of the
    # default Model 1 (the thesis's, with EA = 1.015e9 N) peaks at 180.0 km/h, DAF 6.81 (the
    # vertical-only beam: 176.25 km/h, 6.88; the axial DOF stiffens the track)
    assert v.critical_speed * 3.6 == pytest.approx(180.0, abs=1.0)
    assert v.critical_daf == pytest.approx(6.81, abs=0.03)
    # rd.critical_speed's default 60-speed grid, seeded at the track-soil resonance, finds the
    # same (higher) peak as the dashboard's grid: same speed within 1 km/h, same DAF within 0.1 %
    default = rd.critical_speed(soil, track, train, coupling="bell", f_max=30.0)
    assert abs(default.sweep - v.critical_speed) * 3.6 <= 1.0
    assert default.sweep_daf == pytest.approx(v.critical_daf, rel=1e-3)
    # the three estimates, their range and the line speed ratio
    lo, hi = v.estimate_range
    assert lo <= v.critical_speed <= hi
    assert v.ratio == pytest.approx(st.speed / ref.sweep)
    assert v.allowed_speed(0.7) == pytest.approx(0.7 * ref.sweep)
    assert not v.respects(0.7)  # 185 km/h on a ≈ 180 km/h site


def _count_sweeps(monkeypatch) -> list:
    """Record every refined speed sweep: rd.critical_speed's (rail_dyn.dispersion) and the
    dashboard's own (compute.sweep without an estimate)."""
    import rail_dyn.dispersion as dispersion

    calls = []
    inner = dispersion.speed_sweep

    def counted(*args, **kwargs):
        calls.append(kwargs.get("refine"))
        return inner(*args, **kwargs)

    monkeypatch.setattr(dispersion, "speed_sweep", counted)
    monkeypatch.setattr(rd, "speed_sweep", counted)
    return calls


def test_new_case_shows_a_first_result_then_the_complete_one(monkeypatch):
    """A new soil whose dispersion map is still being computed when the critical speed is
    known: the store first publishes the moving result, the critical-speed estimates and their
    refined sweep with the map pending, then the complete result, both for the same snapshot.
    One refined sweep per case: both results draw ``critical.sweep_table`` (the same object),
    whose maximum is the governing critical speed; a speed change afterwards publishes only the
    complete result and sweeps nothing."""
    calls = _count_sweeps(monkeypatch)
    published = []
    first_out = threading.Event()
    inner = compute._dispersion

    def slow_map(inputs):  # the map finishes only after the first result is out
        assert first_out.wait(120)
        return inner(inputs)

    monkeypatch.setattr(compute, "_dispersion", slow_map)
    st = DashboardState()
    df = st.site.layers.copy()
    df.loc[1, "cs"] = 43.7  # a soil no other test builds
    st.site.layers = df
    store = DataStore(st, autostart=False)

    def seen(e):
        published.append(e.new)
        first_out.set()

    store.param.watch(seen, "result")
    store.submit(st.inputs)
    wait(lambda: not store.busy, timeout=600)
    assert [r.pending for r in published] == [("dispersion",), ()]
    assert {r.fingerprint for r in published} == {st.inputs.fingerprint}
    first, full = published
    assert first.dispersion is None and full.dispersion is not None
    assert first.critical is full.critical and full.critical is not None
    assert first.sweep is full.sweep is full.critical.sweep_table  # one sweep, drawn twice
    assert calls == [True]
    assert first.verdict == full.verdict
    assert first.moving.peak_to_peak == full.moving.peak_to_peak
    i = int(np.argmax(full.sweep["daf"]))
    assert float(full.sweep["speed"].iloc[i]) == full.critical.sweep
    assert store.result is full
    assert math.isfinite(store.first_seconds) and store.first_seconds > 0
    assert math.isfinite(store.table_ready_seconds) and store.table_ready_seconds > 0
    published.clear()
    st.speed_kmh = 150.0
    wait(lambda: not store.busy and store.result.fingerprint == st.inputs.fingerprint)
    assert [r.pending for r in published] == [()]
    assert calls == [True]


def test_new_case_with_the_map_ready_publishes_once(monkeypatch):
    """When the dispersion map is done by the time the critical speed is, nothing is missing:
    the new case publishes its complete result only (no first result to render twice), with
    one refined sweep."""
    calls = _count_sweeps(monkeypatch)
    inner = compute.critical

    def after_the_map(inputs, **options):  # the critical speed ends after the map
        wait(lambda: ("dashboard.dispersion", inputs.soil, inputs.track, inputs.coupling,
                      float(inputs.f_max)) in compute.CACHE)
        return inner(inputs, **options)

    monkeypatch.setattr(compute, "critical", after_the_map)
    st = DashboardState()
    df = st.site.layers.copy()
    df.loc[1, "cs"] = 44.9  # a soil no other test builds
    st.site.layers = df
    store = DataStore(st, autostart=False)
    published = []
    store.param.watch(lambda e: published.append(e.new), "result")
    store.submit(st.inputs)
    wait(lambda: not store.busy, timeout=600)
    assert [r.pending for r in published] == [()]
    assert published[0].sweep is published[0].critical.sweep_table
    assert calls == [True]
    assert math.isnan(store.first_seconds)


class SessionQueue:
    """A stand-in for the session's event loop: ``dispatch`` queues, ``run`` executes in
    order on the calling (the "session") thread — as ``Document.add_next_tick_callback``."""

    def __init__(self) -> None:
        self.queue: list = []
        self.lock = threading.Lock()

    def dispatch(self, fn) -> None:
        with self.lock:
            self.queue.append(fn)

    def run(self) -> int:
        with self.lock:
            todo, self.queue = self.queue, []
        for fn in todo:
            fn()
        return len(todo)

    def run_until(self, cond, timeout=120.0) -> None:
        t_end = time.monotonic() + timeout
        while True:
            self.run()
            if cond():
                return
            if time.monotonic() > t_end:
                raise TimeoutError
            time.sleep(0.01)


def test_views_see_every_change_on_the_session_thread():
    """Served, the store's workers must never change the store's public parameters
    themselves: param objects are not thread-safe, and the views' watchers (which set Panel
    models and HoloViews streams) would run on a worker thread. Every watcher of the store
    runs on the session thread, in the order of the changes."""
    st = winkler_state()
    session = SessionQueue()
    store = DataStore(st, autostart=False, dispatch=session.dispatch)
    threads, seen = set(), []

    def watcher(*events) -> None:
        threads.add(threading.get_ident())
        seen.extend(e.name for e in events)

    store.param.watch(watcher, ["inputs", "result", "busy"])
    assert store.submit(st.inputs)
    assert seen == []          # queued for the session thread, not set from here directly
    session.run_until(lambda: store.result is not None and not store.busy)
    assert threads == {threading.get_ident()}
    assert seen[0] == "inputs" and seen[-1] == "busy" and "result" in seen
    assert store.result.fingerprint == store.inputs.fingerprint == st.inputs.fingerprint


def test_result_queued_for_publication_is_dropped_when_newer_inputs_arrive():
    """The browser failure of issue 9 in process: a result completes on the worker and waits
    for the session thread; meanwhile the user goes back to the snapshot on screen. The
    queued result must not be published over it (panes stuck "updating…" with busy off),
    and the store must end idle with the on-screen snapshot's result."""
    st = winkler_state()
    session = SessionQueue()
    store = DataStore(st, autostart=False, dispatch=session.dispatch)
    published = []
    store.param.watch(lambda e: published.append(e.new.fingerprint), "result")
    first = st.inputs
    store.submit(first)
    session.run_until(lambda: store.result is not None and not store.busy)
    second = first.with_speed(first.speed + 5.0)
    store.submit(second)
    wait(lambda: store._pending is not None)      # computed, publication queued
    assert store.submit(first)                    # back to the one on screen, before that
    session.run_until(lambda: not store.busy and store.inputs.fingerprint == first.fingerprint)
    assert second.fingerprint not in published
    assert store.result.fingerprint == store.inputs.fingerprint == first.fingerprint
    # and once more, with the queued result being the wanted one: it is published
    store.submit(second)
    wait(lambda: store._pending is not None)
    assert not store.submit(second)               # same snapshot: no second computation
    session.run_until(lambda: not store.busy and store.result.fingerprint == second.fingerprint)
    assert published.count(second.fingerprint) == 1
