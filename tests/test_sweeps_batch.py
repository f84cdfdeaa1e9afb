"""The batched sweep route: ``speed_sweep`` solves each level of its adaptive grid in one
batched moving solve (``_MemoSolver.batch``) and runs the Brent searches of all its maxima side
by side (``_in_lockstep``: the searches' next speeds solved together). Against the route of one
``simulate`` per speed and one search after the other (the route before the batch), the rows,
the number of solves and the refined maxima are the same, so is the verdict."""

from __future__ import annotations

import math
import threading
from types import SimpleNamespace

import numpy as np
import pytest

import rail_dyn as rd
import rail_dyn.sweeps as sweeps
from rail_dyn.dashboard.compute import FILL_TOL, critical_n_speeds
from rail_dyn.dashboard.state import TRACK_MODELS, DashboardState
from rail_dyn.solvers import SolverInputError
from rail_dyn.sweeps import REFINE_TOL, _in_lockstep, _MemoSolver, _refine_brackets


def _sequential(searches_run, searches):
    for go in searches:
        go(searches_run)


def _critical(inputs, monkeypatch=None, old=False):
    kw = dict(coupling=inputs.coupling, f_max=inputs.f_max, n_speeds=critical_n_speeds(inputs),
              fill_tol=FILL_TOL)
    if not old:
        return rd.critical_speed(inputs.soil, inputs.track, inputs.train, **kw)
    with monkeypatch.context() as m:
        # the route before the batch: one simulate per speed, the searches one after the other
        m.setattr(sweeps, "_batch_solver", lambda *a, **k: None)
        m.setattr(sweeps, "_in_lockstep", _sequential)
        return rd.critical_speed(inputs.soil, inputs.track, inputs.train, **kw)


@pytest.mark.parametrize("site, model", [("ledsgaard", "model1"), ("peat_over_sand", "model1"),
                                         ("homogeneous_clay", "model1"),
                                         ("ledsgaard", "model2"), ("winkler", "model1")])
def test_critical_speed_equals_the_per_speed_route(monkeypatch, site, model):
    """The dashboard's critical-speed estimate (``compute.critical``'s call) on three sites,
    Model 2 on Ledsgaard and a Winkler bed."""
    st = DashboardState()
    if site == "winkler":
        st.site.foundation = "winkler"
    else:
        st.site.preset = site
    st.track.model = next(label for label, key in TRACK_MODELS.items() if key == model)
    inputs = st.inputs
    assert inputs.track.__class__.__name__ == ("EulerBernoulliTrack" if model == "model1"
                                               else "Model2Track")
    new, old = _critical(inputs), _critical(inputs, monkeypatch, old=True)
    a, b = old.sweep_table, new.sweep_table
    assert b.attrs["n_solves"] == a.attrs["n_solves"]
    np.testing.assert_array_equal(b.speed, a.speed)
    np.testing.assert_array_equal(b.refined, a.refined)
    for col in ("peak_up", "peak_down", "peak_to_peak", "daf"):
        np.testing.assert_allclose(b[col], a[col], rtol=1e-10, atol=0, err_msg=col)
    assert len(b.attrs["maxima"]) == len(a.attrs["maxima"]) >= 1
    np.testing.assert_allclose(np.array(b.attrs["maxima"]), np.array(a.attrs["maxima"]),
                               rtol=1e-10)
    assert set(b.attrs["warnings"]) == set(a.attrs["warnings"])
    # the verdict: the governing critical speed and its DAF
    assert new.sweep == pytest.approx(old.sweep, rel=1e-10)
    assert new.sweep_daf == pytest.approx(old.sweep_daf, rel=1e-10)
    assert abs(new.sweep - old.sweep) * 3.6 < 0.5


def _memo_peaks(centres, width=0.3, fail_at=None):
    """A _MemoSolver over a sum of analytic resonances (no solver); ``fail_at``: a speed range
    (lo, hi) in which a solve off the 3 m/s grid raises."""
    calls = []

    def solve(_soil, _track, _train, v):
        calls.append(v)
        if fail_at is not None and fail_at[0] < v < fail_at[1] and v % 3.0:
            raise SolverInputError("boom", field="speed")
        p = sum(1.0 / ((v - c) ** 2 + width**2) for c in centres)
        return SimpleNamespace(peak_up=0.0, peak_down=-p, peak_to_peak=p, warnings=())

    run = _MemoSolver(solve, None, None, None, options={}, progress=None)
    run.calls = calls
    return run


def _brackets(run, centres, step=3.0):
    out = []
    for c in centres:
        g = math.floor(c / step) * step
        b = g if abs(g - c) < abs(g + step - c) else g + step
        for s in (b - step, b, b + step):
            run(s)
        out.append((b - step, b, b + step))
    return out


def test_lockstep_searches_take_the_steps_of_sequential_ones(monkeypatch):
    """Four peaks (one on a plateau-free narrow resonance, one broad, one needing the zoom):
    the same speeds solved and the same maxima as the searches one after the other; the
    batched steps are fewer than the solves."""
    centres = [31.2, 47.9, 70.05, 88.6]
    results = {}
    for kind in ("lockstep", "sequential"):
        run = _memo_peaks(centres)
        steps = []
        run.batch = lambda speeds, run=run, steps=steps: steps.append(len(speeds)) or _batch(
            run, speeds)
        brs = _brackets(run, centres)
        brs[2] = (brs[2][0] - 6.0, brs[2][1], brs[2][2] + 6.0)  # a wide bracket: the zoom
        run(brs[2][0]), run(brs[2][2])
        with monkeypatch.context() as m:
            if kind == "sequential":
                m.setattr(sweeps, "_in_lockstep", _sequential)
            found = _refine_brackets(run, brs, tol=REFINE_TOL)
        results[kind] = (found, sorted(run.rows), steps)
    (fl, sl, stl), (fs, ss, sts) = results["lockstep"], results["sequential"]
    assert fl == fs
    assert sl == ss
    for (v, _), c in zip(fl, centres, strict=True):
        assert abs(v - c) < REFINE_TOL
    assert len(stl) < sum(stl) and not sts[1:]  # batched steps (sequential: the zoom only)


def _batch(run, speeds):
    p = np.array([run.solve(None, None, None, float(v)).peak_to_peak for v in speeds])
    return SimpleNamespace(peak_up=np.zeros(p.size), peak_down=-p, peak_to_peak=p,
                           warnings=((),) * p.size)


def test_lockstep_error_ends_every_search_and_is_raised():
    """A failing solve in one bracket: the error reaches the caller, every search thread ends
    (no thread is left waiting)."""
    centres = [31.2, 47.9, 70.05]
    run = _memo_peaks(centres, fail_at=(45.0, 51.0))
    run.batch = lambda speeds: _batch(run, speeds)
    brs = _brackets(run, centres)
    before = threading.active_count()
    with pytest.raises(SolverInputError):
        _refine_brackets(run, brs, tol=REFINE_TOL)
    assert threading.active_count() == before
    assert not [t for t in threading.enumerate() if t.name.startswith("rail_dyn-refine")]


def test_lockstep_search_error_is_raised():
    run = _memo_peaks([40.0])

    def bad(p2p):
        p2p(41.0)
        raise ValueError("search failed")

    def good(p2p):
        for s in (42.0, 43.0, 44.0):
            p2p(s)

    with pytest.raises(ValueError, match="search failed"):
        _in_lockstep(run, [good, bad, good])
    assert not [t for t in threading.enumerate() if t.name.startswith("rail_dyn-refine")]
