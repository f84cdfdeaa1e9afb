"""``speed_sweep(refine=True, fill_tol=...)``: the grid solved adaptively (every fourth speed,
then bisected where the DAF curve is not straight) gives the refined maxima of the full grid,
with fewer solves; every row it has is the full sweep's row at that speed; the skipped speeds lie
where the full curve is close to the chord of the adaptive one (≤ 1 % of its maximum)."""

from __future__ import annotations

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.dashboard.compute import FILL_TOL, critical_n_speeds
from rail_dyn.dashboard.state import DashboardState
from rail_dyn.solvers import SolverInputError
from rail_dyn.sweeps import speed_sweep


def _both(inputs):
    kw = dict(coupling=inputs.coupling, f_max=inputs.f_max,
              n_speeds=critical_n_speeds(inputs))
    full = rd.critical_speed(inputs.soil, inputs.track, inputs.train, **kw)
    fill = rd.critical_speed(inputs.soil, inputs.track, inputs.train, fill_tol=FILL_TOL, **kw)
    return full, fill


def _check(full, fill):
    a, b = full.sweep_table, fill.sweep_table
    # fewer solves (the point of it)
    assert b.attrs["n_solves"] < 0.8 * a.attrs["n_solves"]
    # the same refined maxima: every one, same speed and DAF (identical brackets, so equal to
    # round-off), hence the same verdict (the issue asks for within 2 km/h)
    ma, mb = a.attrs["maxima"], b.attrs["maxima"]
    assert len(ma) == len(mb)
    np.testing.assert_allclose(np.array(mb), np.array(ma), rtol=1e-9)
    assert abs(fill.sweep - full.sweep) * 3.6 <= 2.0
    assert fill.sweep == pytest.approx(full.sweep, rel=1e-9)
    assert fill.sweep_daf == pytest.approx(full.sweep_daf, rel=1e-9)
    # the drawn curve's maximum is the refined one
    assert float(b.speed[b.daf.idxmax()]) == pytest.approx(fill.sweep, rel=1e-12)
    # each grid row of the adaptive sweep is a row of the full one, and so are nearly all its
    # refinement's (Brent's path inside a bracket can differ by a step where a maximum sits on
    # a plateau of the two grids); the rows they share are equal (same solver, same reference)
    rows = a.set_index("speed")
    common = b.speed[b.speed.isin(rows.index)]
    assert b.speed[~b.refined].isin(rows.index).all()
    assert common.size >= b.shape[0] - 2 * len(mb)
    np.testing.assert_allclose(b.set_index("speed").loc[common, "daf"],
                               rows.loc[common, "daf"], rtol=1e-12)
    # where the adaptive grid skipped a speed of the full grid, the full curve is close to the
    # adaptive chord: the estimate (from the solved neighbours' curvature) is not a bound, so
    # the test allows 1 % of the maximum (3 px of the 300 px plot; measured: ≤ 0.31 %)
    grid = a[~a.refined]
    chord = np.interp(grid.speed, b.speed, b.peak_to_peak)
    skipped = ~grid.speed.isin(b.speed)
    assert skipped.sum() > 0
    err = np.abs(chord - grid.peak_to_peak)[skipped].max()
    assert err <= 0.01 * a.peak_to_peak.max()


def test_fill_gives_the_full_grids_maxima_ledsgaard_x2000_model1():
    """The dashboard's default (Ledsgaard, X2000 axles, Model 1): five refined maxima, the
    governing one at ≈ 180 km/h (tests/dashboard/test_store.py has the independent figure)."""
    st = DashboardState()
    full, fill = _both(st.inputs)
    _check(full, fill)
    assert len(fill.sweep_table.attrs["maxima"]) >= 3


@pytest.mark.parametrize("site", ["peat_over_sand", "homogeneous_clay"])
def test_fill_gives_the_full_grids_maxima_other_sites(site):
    """A lightly damped narrow peak over sand (six maxima) and a single broad one."""
    st = DashboardState()
    st.site.preset = site
    _check(*_both(st.inputs))


def test_fill_tol_is_checked_and_off_by_default():
    soil = rd.WinklerFoundation(1e7)
    beam = rd.EulerBernoulliTrack(EI=1e8, mass=1e4, width=3.0, loss=0.05)
    train = rd.Train([0.0], [1e5])
    speeds = np.linspace(10.0, 120.0, 23)
    plain = speed_sweep(soil, beam, train, speeds, refine=True)
    assert plain.attrs["n_solves"] >= speeds.size  # every given speed
    filled = speed_sweep(soil, beam, train, speeds, refine=True, fill_tol=1e-3)
    assert filled.attrs["n_solves"] < plain.attrs["n_solves"]
    assert filled.attrs["maxima"][0][0] == pytest.approx(plain.attrs["maxima"][0][0], rel=1e-9)
    for bad in (0.0, 1.0, -1e-3, float("nan"), "0.1", True):
        with pytest.raises(SolverInputError) as err:
            speed_sweep(soil, beam, train, speeds, refine=True, fill_tol=bad)
        assert err.value.field == "fill_tol"
